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
  rend->add_flag("--all-hits", ro.all_hits,
                 "study mode: no pruning beyond the closest hit (same image, more work)");
  rend->add_flag("-q,--quiet", ro.quiet, "print nothing on success");
  return rend;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"relief: direct ray tracing of procedural displacement"};
  app.require_subcommand(1);
  relief::cli::ShaderToolOptions o;
  int rc = 0;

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
  CLI::App* check = shader->add_subcommand("check", "check a shader; exit 1 on errors");
  common(check);
  CLI::App* eval = shader->add_subcommand("eval", "displaced P and N at (u, v)");
  common(eval);
  shaped(eval);
  eval->add_option("--u", o.u, "u")->required();
  eval->add_option("--v", o.v, "v")->required();
  CLI::App* bounds = shader->add_subcommand("bounds", "box of the displaced P over a cell");
  common(bounds);
  shaped(bounds);
  bounds->add_option("--u", o.u, "U0:U1")->required();
  bounds->add_option("--v", o.v, "V0:V1")->required();
  bounds->add_option("--domain", o.domain, "affine, reduced-affine (default) or interval");

  relief::cli::RenderToolOptions ro;
  CLI::App* rend = add_render_command(app, ro);

  // The farm: submit, status, fetch, cancel (cli/farm_cmd.h).
  relief::cli::FarmOptions fo;
  relief::cli::SubmitOptions so;
  std::string job_id, fetch_out, fetch_png;
  auto farm = [&](CLI::App* c) {
    c->add_option("--coordinator", fo.coordinator,
                  "coordinator URL (default: env RELIEF_COORDINATOR or http://127.0.0.1:7878)");
    c->add_option("--token", fo.token, "client token (default: env RELIEF_CLIENT_TOKEN)");
    c->add_flag("-q,--quiet", fo.quiet, "no progress bar or messages");
  };
  CLI::App* submit = app.add_subcommand("submit", "submit a scene to the farm; prints the job id");
  farm(submit);
  submit->add_option("scene", so.scene, "scene file (.json)")->required();
  submit->add_flag("--wait", so.wait, "wait for the job, with a progress bar on a terminal");
  submit->add_option("-o,--output", so.out, "when done, download the EXR here (implies --wait)");
  submit->add_option("--png", so.png, "when done, download the PNG preview here (implies --wait)");
  submit->add_option("--priority", so.priority, "higher runs first");
  submit->add_option("--name", so.name, "job name for listings");
  CLI::App* status = app.add_subcommand("status", "the farm's jobs, or one job");
  farm(status);
  status->add_option("job", job_id, "job id (default: list every job)");
  status->add_flag("--json", fo.json, "print the coordinator's JSON");
  CLI::App* fetch = app.add_subcommand("fetch", "download a job's image (partial while running)");
  farm(fetch);
  fetch->add_option("job", job_id, "job id")->required();
  fetch->add_option("-o,--output", fetch_out, "output EXR");
  fetch->add_option("--png", fetch_png, "output PNG preview");
  CLI::App* cancel = app.add_subcommand("cancel", "cancel a job");
  farm(cancel);
  cancel->add_option("job", job_id, "job id")->required();

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  if (check->parsed()) rc = relief::cli::shader_check(o, std::cout, std::cerr);
  if (eval->parsed()) rc = relief::cli::shader_eval(o, std::cout, std::cerr);
  if (bounds->parsed()) rc = relief::cli::shader_bounds(o, std::cout, std::cerr);
  if (rend->parsed()) rc = relief::cli::render_command(ro, std::cout, std::cerr);
  if (submit->parsed()) rc = relief::cli::submit_command(fo, so, std::cout, std::cerr);
  if (status->parsed()) rc = relief::cli::status_command(fo, job_id, std::cout, std::cerr);
  if (fetch->parsed())
    rc = relief::cli::fetch_command(fo, job_id, fetch_out, fetch_png, std::cout, std::cerr);
  if (cancel->parsed()) rc = relief::cli::cancel_command(fo, job_id, std::cout, std::cerr);
  return rc;
}
