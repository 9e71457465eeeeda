// relief: the user CLI. Thin: parses flags and calls into relief_cli.
#include <CLI/CLI.hpp>
#include <iostream>

#include "cli/farm_cmd.h"
#include "cli/render_cmd.h"
#include "cli/shader_cmd.h"

namespace {

/// `relief render`: its flags into `ro` (cli/render_cmd.h).
CLI::App* add_render_command(CLI::App& app, relief::cli::RenderToolOptions& ro) {
  CLI::App* rend = app.add_subcommand("render", "render a scene locally into an EXR");
  rend->add_option("scene", ro.scene, "scene file (.json)")->required();
  rend->add_option("-o,--output", ro.out, "output EXR")->required();
  rend->add_option("--png", ro.png, "also write a tone-mapped sRGB preview");
  rend->add_option("--stats", ro.stats, "write statistics JSON");
  rend->add_option("--bounds", ro.bounds, "affine, reduced-affine or interval");
  rend->add_option("--geometry", ro.geometry, "direct or tessellate");
  rend->add_option("--tessellation", ro.tessellation, "N for an N x N grid");
  rend->add_option("--tolerance", ro.tolerance, "tolerance in pixel footprints");
  rend->add_option("--cache", ro.cache, "box-cache budget in bytes, or unlimited");
  rend->add_option("--cache-policy", ro.cache_policy, "box-cache eviction: paper or clock");
  rend->add_option("--ray-order", ro.ray_order, "rays within a tile: scanline, morton or hilbert");
  rend->add_option("--threads", ro.threads, "render threads (default: all cores)");
  rend->add_option("--spp", ro.spp, "samples per pixel");
  rend->add_option("--crop", ro.crop, "X0,Y0,X1,Y1 (X1, Y1 exclusive)");
  rend->add_option("--frame", ro.frame,
                   "render the scene at frame N (keyframes, the shader global time)");
  rend->add_flag("--all-hits", ro.all_hits,
                 "study mode: no pruning beyond the closest hit (same image, more work)");
  rend->add_flag("-q,--quiet", ro.quiet, "print nothing on success");
  return rend;
}

/// `relief shader check|eval|bounds`: their flags into `o` (cli/shader_cmd.h).
struct ShaderCommands {
  CLI::App *check, *eval, *bounds;
};
ShaderCommands add_shader_commands(CLI::App& app, relief::cli::ShaderToolOptions& o) {
  CLI::App* shader = app.add_subcommand("shader", "compile and evaluate shaders");
  shader->require_subcommand(1);
  auto common = [&](CLI::App* c) {
    c->add_option("file", o.file, "shader source (.sl)")->required();
    c->add_option("-I,--include", o.include_dirs, "directory of job headers (*.h)");
    c->add_option("--param", o.params, "NAME=VALUE (a number, x,y,z, or a string)");
  };
  auto shaped = [&](CLI::App* c) {
    c->add_option("--shape", o.shape, "patch (default, the unit patch), sphere, disk, cylinder");
    c->add_option("--radius", o.radius, "sphere, disk, cylinder radius");
    c->add_option("--zmin", o.zmin, "sphere, cylinder");
    c->add_option("--zmax", o.zmax, "sphere, cylinder");
    c->add_option("--height", o.height, "disk height");
    c->add_option("--thetamax", o.thetamax, "sweep in degrees");
    c->add_flag("--json", o.json, "print JSON");
  };
  ShaderCommands cmd{};
  cmd.check = shader->add_subcommand("check", "check a shader; exit 1 on errors");
  common(cmd.check);
  cmd.eval = shader->add_subcommand("eval", "displaced P and N at (u, v)");
  common(cmd.eval);
  shaped(cmd.eval);
  cmd.eval->add_option("--u", o.u, "u")->required();
  cmd.eval->add_option("--v", o.v, "v")->required();
  cmd.bounds = shader->add_subcommand("bounds", "box of the displaced P over a cell");
  common(cmd.bounds);
  shaped(cmd.bounds);
  cmd.bounds->add_option("--u", o.u, "U0:U1")->required();
  cmd.bounds->add_option("--v", o.v, "V0:V1")->required();
  cmd.bounds->add_option("--domain", o.domain, "affine, reduced-affine (default) or interval");
  return cmd;
}

/// The farm's commands and what they read (cli/farm_cmd.h).
struct FarmCommands {
  relief::cli::FarmOptions fo;
  relief::cli::SubmitOptions so;
  std::string job_id, fetch_out, fetch_png;
  CLI::App *submit = nullptr, *status = nullptr, *fetch = nullptr, *cancel = nullptr;
};
void add_farm_commands(CLI::App& app, FarmCommands& f) {
  auto farm = [&](CLI::App* c) {
    c->add_option("--coordinator", f.fo.coordinator,
                  "coordinator URL (default: env RELIEF_COORDINATOR or http://127.0.0.1:7878)");
    c->add_option("--token", f.fo.token, "client token (default: env RELIEF_CLIENT_TOKEN)");
    c->add_flag("-q,--quiet", f.fo.quiet, "no progress bar or messages");
  };
  f.submit = app.add_subcommand("submit", "submit a scene to the farm; prints the job id");
  farm(f.submit);
  f.submit->add_option("scene", f.so.scene, "scene file (.json)")->required();
  f.submit->add_flag("--wait", f.so.wait, "wait for the job, with a progress bar on a terminal");
  f.submit->add_option("-o,--output", f.so.out,
                       "when done, download the EXR here (implies --wait)");
  f.submit->add_option("--png", f.so.png,
                       "when done, download the PNG preview here (implies --wait)");
  f.submit->add_option("--priority", f.so.priority, "higher runs first");
  f.submit->add_option("--name", f.so.name, "job name for listings");
  f.status = app.add_subcommand("status", "the farm's jobs, or one job");
  farm(f.status);
  f.status->add_option("job", f.job_id, "job id (default: list every job)");
  f.status->add_flag("--json", f.fo.json, "print the coordinator's JSON");
  f.fetch = app.add_subcommand("fetch", "download a job's image (partial while running)");
  farm(f.fetch);
  f.fetch->add_option("job", f.job_id, "job id")->required();
  f.fetch->add_option("-o,--output", f.fetch_out, "output EXR");
  f.fetch->add_option("--png", f.fetch_png, "output PNG preview");
  f.cancel = app.add_subcommand("cancel", "cancel a job");
  farm(f.cancel);
  f.cancel->add_option("job", f.job_id, "job id")->required();
}

}  // namespace

int main(int argc, char** argv) {
  namespace cli = relief::cli;
  CLI::App app{"relief: direct ray tracing of procedural displacement"};
  app.require_subcommand(1);
  cli::ShaderToolOptions o;
  const ShaderCommands shader = add_shader_commands(app, o);
  cli::RenderToolOptions ro;
  CLI::App* rend = add_render_command(app, ro);
  FarmCommands f;
  add_farm_commands(app, f);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  std::ostream &out = std::cout, &err = std::cerr;
  if (shader.check->parsed()) return cli::shader_check(o, out, err);
  if (shader.eval->parsed()) return cli::shader_eval(o, out, err);
  if (shader.bounds->parsed()) return cli::shader_bounds(o, out, err);
  if (rend->parsed()) return cli::render_command(ro, out, err);
  if (f.submit->parsed()) return cli::submit_command(f.fo, f.so, out, err);
  if (f.status->parsed()) return cli::status_command(f.fo, f.job_id, out, err);
  if (f.fetch->parsed())
    return cli::fetch_command(f.fo, f.job_id, f.fetch_out, f.fetch_png, out, err);
  if (f.cancel->parsed()) return cli::cancel_command(f.fo, f.job_id, out, err);
  return 0;
}
