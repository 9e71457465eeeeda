// The farm client commands (farm_cmd.h): submit and wait with a progress bar,
// status tables, image downloads, cancel, and error replies made readable.
#include "cli/farm_cmd.h"

#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <nlohmann/json.hpp>
#include <ostream>
#include <set>
#include <sstream>
#include <thread>

#include "http/client.h"
#include "proto/job.h"
#include "proto/scene_shaders.h"
#include "worker/mesh.h"

namespace relief::cli {
namespace {

using json = nlohmann::json;

constexpr long kConnectTimeoutMs = 3000;
/// Submitting uploads the whole scene with its shaders inline.
constexpr long kSubmitTimeoutMs = 60000;
constexpr long kStatusPollTimeoutMs = 10000;
/// How long --wait keeps asking a coordinator that does not answer.
constexpr auto kCoordinatorAwayLimit = std::chrono::minutes(5);
constexpr auto kCoordinatorAwayRetry = std::chrono::milliseconds(500);
/// How much of a reply that is not a JSON error goes into a message.
constexpr std::size_t kPlainErrorBodyChars = 300;
constexpr std::size_t kBadReplyChars = 200;
/// The progress bar's width in characters (the '=' run below has as many).
constexpr int kBarWidth = 30;
constexpr const char* kBarFill = "==============================";

http::Client client(const FarmOptions& f) {
  http::Client c(f.coordinator, f.token);
  c.connect_timeout_ms = kConnectTimeoutMs;
  return c;
}

std::string fmt_eta(double s) {
  if (!(s >= 0)) return "-";
  char b[32];
  if (s < 60)
    std::snprintf(b, sizeof b, "%.0fs", s);
  else if (s < 3600)
    std::snprintf(b, sizeof b, "%dm%02ds", static_cast<int>(s) / 60, static_cast<int>(s) % 60);
  else
    std::snprintf(b, sizeof b, "%dh%02dm", static_cast<int>(s) / 3600,
                  (static_cast<int>(s) / 60) % 60);
  return b;
}

int num(const json& j, const char* k) {
  return j.contains(k) && j[k].is_number() ? j[k].get<int>() : 0;
}
double dnum(const json& j, const char* k, double d = 0) {
  return j.contains(k) && j[k].is_number() ? j[k].get<double>() : d;
}
std::string str(const json& j, const char* k) {
  return j.contains(k) && j[k].is_string() ? j[k].get<std::string>() : "";
}

// Reports a failed request; returns the exit status.
int fail(std::ostream& err, const http::Response& r, const std::string& what,
         const std::string& scene_json = "") {
  if (r.transport_failed())
    err << "error: " << what << ": cannot reach the coordinator: " << r.error << "\n";
  else
    err << "error: " << what << ": " << describe_error(r.status, r.body, scene_json);
  return 1;
}

/// One image (a frame's when `frame` is set): `route` is image.exr or
/// image.png under the job (or under its frame).
int download_image(const http::Client& c, const std::string& id, std::optional<int> frame,
                   const std::string& name, const std::string& path, std::string& complete,
                   bool quiet, std::ostream& out, std::ostream& err) {
  const std::string route =
      "/v1/jobs/" + id + (frame ? "/frames/" + std::to_string(*frame) : std::string()) + "/" + name;
  auto r = c.download(route, path);
  if (!r.ok()) return fail(err, r, "fetching " + route);
  if (complete.empty() || r.header("x-relief-complete") == "false")
    complete = r.header("x-relief-complete");
  if (!quiet) out << "wrote " << path << "\n";
  return 0;
}

int download_images(const http::Client& c, const std::string& id, const std::string& exr,
                    const std::string& png, bool quiet, std::ostream& out, std::ostream& err) {
  // A frame sequence is written as OUT.NNNN.exr, one file per frame.
  auto s = c.get("/v1/jobs/" + id);
  if (!s.ok()) return fail(err, s, "status of " + id);
  const json j = json::parse(s.body, nullptr, false);
  std::vector<std::optional<int>> frames{std::nullopt};
  if (j.is_object() && dnum(j, "frame_step") > 0) {
    frames.clear();
    const int step = static_cast<int>(dnum(j, "frame_step"));
    for (int f = static_cast<int>(dnum(j, "frame_start")); f <= dnum(j, "frame_end"); f += step)
      frames.push_back(f);
  }
  std::string complete;
  for (const std::optional<int>& f : frames) {
    if (!exr.empty()) {
      const std::string path = f ? frame_path(exr, *f) : exr;
      if (int rc = download_image(c, id, f, "image.exr", path, complete, quiet, out, err))
        return rc;
    }
    if (!png.empty()) {
      const std::string path = f ? frame_path(png, *f) : png;
      if (int rc = download_image(c, id, f, "image.png", path, complete, quiet, out, err))
        return rc;
    }
  }
  if (complete == "false") err << "warning: job " << id << " is not done: the image is partial\n";
  return 0;
}

}  // namespace

std::string frame_path(const std::string& path, int frame) {
  char num[16];
  std::snprintf(num, sizeof num, "%04d", frame);
  const std::size_t slash = path.find_last_of('/');
  const std::size_t dot = path.find_last_of('.');
  if (dot == std::string::npos || (slash != std::string::npos && dot < slash) ||
      dot == (slash == std::string::npos ? 0 : slash + 1))
    return path + "." + num;
  return path.substr(0, dot) + "." + num + path.substr(dot);
}

FarmOptions resolve(FarmOptions o) {
  if (o.coordinator.empty()) {
    const char* e = std::getenv("RELIEF_COORDINATOR");
    o.coordinator = e && *e ? e : "http://127.0.0.1:7878";
  }
  if (o.token.empty()) {
    if (const char* t = std::getenv("RELIEF_CLIENT_TOKEN")) o.token = t;
  }
  return o;
}

namespace {

/// The fields of the coordinator's JSON error body {"error": {...}}.
struct ErrorBody {
  std::string code, message, file, path, text;
  int line = 0, column = 0;  ///< shader errors only (1-based)
};

ErrorBody error_body(const json& e) {
  ErrorBody b;
  b.code = str(e, "code");
  b.message = str(e, "message");
  b.file = str(e, "file");
  b.path = str(e, "path");
  b.text = str(e, "text");
  b.line = num(e, "line");
  b.column = num(e, "column");
  return b;
}

// The source line `line` of the scene's inline shader that `file` names (the
// file names the shader, or its path), with a caret under `column`; empty
// when the scene has no such shader or line.
std::string source_caret(const std::string& scene_json, const std::string& file, int line,
                         int column) {
  std::ostringstream o;
  auto s = json::parse(scene_json, nullptr, false);
  if (!s.is_object() || !s.contains("shaders") || !s["shaders"].is_object()) return "";
  for (const auto& [name, sh] : s["shaders"].items()) {
    if (!sh.is_object() || !sh.contains("source") || !sh["source"].is_string()) continue;
    if (!file.empty() && file != name && file.find(name) == std::string::npos) continue;
    std::istringstream src(sh["source"].get<std::string>());
    std::string l;
    for (int i = 1; std::getline(src, l); ++i) {
      if (i != line) continue;
      o << "  " << l << "\n  " << std::string(std::max(0, column - 1), ' ') << "^\n";
      break;
    }
    break;
  }
  return o.str();
}

// file:line:column: error: message, the source line with a caret (the
// coordinator's, or found in the scene), and the status.
std::string describe_shader_error(long status, const ErrorBody& e, const std::string& scene_json) {
  std::ostringstream o;
  // The coordinator's message may carry the location already.
  std::string loc = ":" + std::to_string(e.line) + ":" + std::to_string(e.column) + ":";
  if (e.message.find(loc) != std::string::npos)
    o << e.message << (e.message.ends_with("\n") ? "" : "\n");
  else
    o << (e.file.empty() ? "<shader>" : e.file) << ":" << e.line << ":" << e.column
      << ": error: " << e.message << "\n";
  if (!e.text.empty() && e.text.find('^') != std::string::npos) {
    o << e.text << (e.text.back() == '\n' ? "" : "\n");
  } else if (e.message.find('^') == std::string::npos) {
    // The coordinator sent no caret: find the source line in the scene.
    o << source_caret(scene_json, e.file, e.line, e.column);
  }
  o << "(HTTP " << status << " " << e.code << ")\n";
  return o.str();
}

}  // namespace

std::string describe_error(long status, const std::string& body, const std::string& scene_json) {
  auto j = json::parse(body, nullptr, false);
  if (!j.is_object() || !j.contains("error") || !j["error"].is_object()) {
    return "HTTP " + std::to_string(status) +
           (body.empty() ? "" : ": " + body.substr(0, kPlainErrorBodyChars)) + "\n";
  }
  ErrorBody e = error_body(j["error"]);
  if (e.line > 0) return describe_shader_error(status, e, scene_json);
  std::ostringstream o;
  o << "HTTP " << status << " " << e.code << ": " << (e.path.empty() ? "" : e.path + ": ")
    << e.message << "\n";
  return o.str();
}

namespace {

// The job body POST /v1/jobs takes: the scene with every shader inline, and
// the job's name and priority when given. nullopt (reported) when the scene
// does not load.
std::optional<std::string> job_body(const SubmitOptions& o, std::ostream& err) {
  std::vector<scene::Error> errors;
  // Absolute: job::inline_scene_file takes an empty folder (a bare file
  // name's parent) to mean "no paths allowed".
  std::error_code ec;
  auto abs = std::filesystem::absolute(o.scene, ec);
  auto text = job::inline_scene_file(ec ? o.scene : abs.string(), errors);
  if (!text) {
    for (const auto& e : errors) err << o.scene << ": " << e.to_string() << "\n";
    return std::nullopt;
  }
  auto doc = json::parse(*text, nullptr, false);
  if (!doc.is_object()) {
    err << o.scene << ": not a JSON object\n";
    return std::nullopt;
  }
  if (!o.name.empty() || o.priority) {
    json jobj = json::object();
    if (!o.name.empty()) jobj["name"] = o.name;
    if (o.priority) jobj["priority"] = *o.priority;
    doc["job"] = jobj;
  }
  return doc.dump();
}

// PUT /v1/blobs/{sha256} of `bytes`, unless this submission sent it already
// (`sent`); false (reported as uploading `what`) when the upload fails.
bool upload_blob(const http::Client& c, const std::string& sha, const std::string& bytes,
                 const std::string& what, std::set<std::string>& sent, std::ostream& err) {
  if (!sent.insert(sha).second) return true;
  http::Request r = c.request("PUT", "/v1/blobs/" + sha);
  r.body = bytes;
  r.content_type = "application/octet-stream";
  r.timeout_ms = kSubmitTimeoutMs * 10;
  http::Response res = http::perform(r);
  if (res.ok()) return true;
  fail(err, res, "uploading " + what);
  return false;
}

// The texture files the scene's shaders name: each shader compiled as the
// coordinator will compile it, with a resolver that only records the names.
std::set<std::string> referenced_textures(const std::string& job_json) {
  std::vector<scene::Error> errors;
  auto s = scene::parse_scene(job_json, "", errors);
  std::set<std::string> names;
  if (!s) return names;  // the coordinator reports what is wrong
  s->texture_resolver = [&names](const std::string& name, texture::Slot&, std::string&) {
    names.insert(name);
    return true;
  };
  scene::check_shaders(*s);
  return names;
}

// Uploads every texture a shader names (PUT /v1/blobs/{sha256}, once per
// content) and lists it under "textures" as {"blob", "bytes"} beside its
// options; entries no shader reads are dropped, so that nothing else ships.
// False (reported) when a file cannot be read or an upload fails.
bool upload_textures(const http::Client& c, const SubmitOptions& o, json& doc, std::ostream& err) {
  std::set<std::string> names = referenced_textures(doc.dump());
  json old =
      doc.contains("textures") && doc["textures"].is_object() ? doc["textures"] : json::object();
  json textures = json::object();
  std::error_code ec;
  auto dir = std::filesystem::absolute(o.scene, ec).parent_path();
  std::set<std::string> sent;
  for (const std::string& name : names) {
    std::filesystem::path p(name);
    if (p.is_relative()) p = dir / p;
    std::ifstream in(p, std::ios::binary);
    std::ostringstream ss;
    ss << in.rdbuf();
    if (!in) {
      err << o.scene << ": textures." << name << ": cannot read '" << p.string() << "'\n";
      return false;
    }
    const std::string bytes = ss.str();
    const std::string sha = job::sha256_hex(bytes);
    if (!upload_blob(c, sha, bytes, "texture " + name, sent, err)) return false;
    json entry = old.contains(name) && old[name].is_object() ? old[name] : json::object();
    entry["blob"] = sha;
    entry["bytes"] = bytes.size();
    textures[name] = entry;
  }
  if (textures.empty()) {
    doc.erase("textures");
  } else {
    doc["textures"] = textures;
  }
  return true;
}

// Uploads every mesh file an object names (PUT /v1/blobs/{sha256}, once per
// content) after reading it as the workers will (a malformed, empty or
// oversized model is refused here, at submission), and gives its shape the
// blob's "blob" and "bytes". False (reported) when a file cannot be read, is
// not a model relief can render, or an upload fails.
bool upload_meshes(const http::Client& c, const SubmitOptions& o, json& doc, std::ostream& err) {
  if (!doc.contains("objects") || !doc["objects"].is_array()) return true;
  std::error_code ec;
  auto dir = std::filesystem::absolute(o.scene, ec).parent_path();
  std::set<std::string> sent;
  json& objects = doc["objects"];
  for (std::size_t i = 0; i < objects.size(); ++i) {
    if (!objects[i].is_object() || !objects[i].contains("shape")) continue;
    json& shape = objects[i]["shape"];
    if (!shape.is_object() || shape.value("type", json()) != "mesh") continue;
    if (!shape.contains("file") || !shape["file"].is_string()) continue;  // the coordinator says
    const std::string where = "objects[" + std::to_string(i) + "].shape.file";
    const std::string name = shape["file"].get<std::string>();
    std::filesystem::path p(name);
    if (p.is_relative()) p = dir / p;
    render::MeshOptions mo;
    if (shape.contains("crease_angle") && shape["crease_angle"].is_number())
      mo.crease_angle_deg = shape["crease_angle"].get<double>();
    std::string bytes;
    try {
      std::ifstream in(p, std::ios::binary);
      std::ostringstream ss;
      ss << in.rdbuf();
      if (!in) throw std::runtime_error(name + ": cannot read '" + p.string() + "'");
      bytes = ss.str();
      render::load_mesh(bytes, name, mo);
    } catch (const std::exception& e) {
      err << o.scene << ": " << where << ": " << e.what() << "\n";
      return false;
    }
    const std::string sha = job::sha256_hex(bytes);
    if (!upload_blob(c, sha, bytes, "mesh " + name, sent, err)) return false;
    shape["blob"] = sha;
    shape["bytes"] = bytes.size();
  }
  return true;
}

// Submits the job; its id, or nullopt (reported).
std::optional<std::string> post_job(const http::Client& c, const std::string& body,
                                    const std::string& scene_path, std::ostream& err) {
  auto r = c.post("/v1/jobs", body, "application/json", kSubmitTimeoutMs);
  if (r.status != 201 && r.status != 200) {
    fail(err, r, "submitting " + scene_path, body);
    return std::nullopt;
  }
  auto st = json::parse(r.body, nullptr, false);
  std::string id = st.is_object() ? str(st, "id") : "";
  if (id.empty()) {
    err << "error: the coordinator's reply has no job id: " << r.body.substr(0, kBadReplyChars)
        << "\n";
    return std::nullopt;
  }
  return id;
}

void draw_progress_bar(const json& j, const std::string& state) {
  int done = num(j, "tiles_done"), total = num(j, "tiles_total");
  int w = kBarWidth * done / std::max(total, 1);
  std::fprintf(stderr, "\r[%.*s%*s] %d/%d tiles  %d workers  ETA %s  %-9s", w, kBarFill,
               kBarWidth - w, "", done, total, num(j, "workers"),
               fmt_eta(dnum(j, "eta_s", -1)).c_str(), state.c_str());
  std::fflush(stderr);
}

bool finished(const std::string& state) {
  return state == "done" || state == "failed" || state == "cancelled";
}

// Polls the job until it finishes, with a progress bar on a terminal, riding
// out a coordinator restart; 0 when it is done, else 1 (reported).
int wait_for_job(const http::Client& c, const std::string& id, const FarmOptions& f,
                 std::ostream& err) {
  bool bar = !f.quiet && isatty(fileno(stderr));
  auto away_since = std::chrono::steady_clock::now();
  bool away = false;
  for (;;) {
    auto s = c.get("/v1/jobs/" + id, kStatusPollTimeoutMs);
    if (s.transport_failed() || s.status >= 500) {
      // The coordinator restarts without losing jobs: keep asking a while.
      auto now = std::chrono::steady_clock::now();
      if (!away) {
        away = true;
        away_since = now;
        if (!f.quiet) err << (bar ? "\n" : "") << "coordinator unavailable; waiting...\n";
      } else if (now - away_since > kCoordinatorAwayLimit) {
        return fail(err, s, "waiting for " + id);
      }
      std::this_thread::sleep_for(kCoordinatorAwayRetry);
      continue;
    }
    away = false;
    if (!s.ok()) return fail(err, s, "waiting for " + id);
    auto j = json::parse(s.body, nullptr, false);
    if (!j.is_object()) {
      err << "error: unreadable job status\n";
      return 1;
    }
    std::string state = str(j, "state");
    if (bar) draw_progress_bar(j, state);
    if (finished(state)) {
      if (bar) std::fprintf(stderr, "\n");
      if (state == "done") return 0;
      err << "error: job " << id << " " << state
          << (str(j, "error").empty() ? "" : ": " + str(j, "error")) << "\n";
      return 1;
    }
    std::this_thread::sleep_for(std::chrono::duration<double>(f.poll_s));
  }
}

}  // namespace

int submit_command(const FarmOptions& f0, const SubmitOptions& o, std::ostream& out,
                   std::ostream& err) {
  FarmOptions f = resolve(f0);
  std::optional<std::string> body = job_body(o, err);
  if (!body) return 1;
  auto c = client(f);
  json doc = json::parse(*body);
  if (!upload_meshes(c, o, doc, err)) return 1;
  if (!upload_textures(c, o, doc, err)) return 1;
  body = doc.dump();
  std::optional<std::string> id = post_job(c, *body, o.scene, err);
  if (!id) return 1;
  out << *id << std::endl;
  bool wait = o.wait || !o.out.empty() || !o.png.empty();
  if (!wait) return 0;
  if (int rc = wait_for_job(c, *id, f, err); rc != 0) return rc;
  return download_images(c, *id, o.out, o.png, f.quiet, out, err);
}

int status_command(const FarmOptions& f0, const std::string& job, std::ostream& out,
                   std::ostream& err) {
  FarmOptions f = resolve(f0);
  auto c = client(f);
  auto r = c.get(job.empty() ? "/v1/jobs" : "/v1/jobs/" + job);
  if (!r.ok()) return fail(err, r, job.empty() ? "listing jobs" : "job " + job);
  if (f.json) {
    out << r.body << (r.body.ends_with("\n") ? "" : "\n");
    return 0;
  }
  auto j = json::parse(r.body, nullptr, false);
  if (!j.is_object()) {
    err << "error: unreadable reply\n";
    return 1;
  }
  if (!job.empty()) {
    out << "id:        " << str(j, "id") << "\n"
        << "name:      " << str(j, "name") << "\n"
        << "state:     " << str(j, "state") << "\n"
        << "priority:  " << num(j, "priority") << "\n"
        << "size:      " << num(j, "width") << "x" << num(j, "height") << "\n"
        << "tiles:     " << num(j, "tiles_done") << "/" << num(j, "tiles_total") << " done, "
        << num(j, "tiles_running") << " running, " << num(j, "tiles_queued") << " queued\n"
        << "progress:  " << std::fixed << std::setprecision(1) << 100 * dnum(j, "progress") << "%\n"
        << "eta:       " << fmt_eta(dnum(j, "eta_s", -1)) << "\n"
        << "workers:   " << num(j, "workers") << "\n";
    if (!str(j, "error").empty()) out << "error:     " << str(j, "error") << "\n";
    return 0;
  }
  char line[256];
  std::snprintf(line, sizeof line, "%-24s %-10s %8s %11s %7s %7s  %s\n", "ID", "STATE", "PROGRESS",
                "TILES", "WORKERS", "ETA", "NAME");
  out << line;
  if (j.contains("jobs") && j["jobs"].is_array()) {
    for (const auto& k : j["jobs"]) {
      std::string tiles =
          std::to_string(num(k, "tiles_done")) + "/" + std::to_string(num(k, "tiles_total"));
      std::snprintf(line, sizeof line, "%-24s %-10s %7.1f%% %11s %7d %7s  %s\n",
                    str(k, "id").c_str(), str(k, "state").c_str(), 100 * dnum(k, "progress"),
                    tiles.c_str(), num(k, "workers"), fmt_eta(dnum(k, "eta_s", -1)).c_str(),
                    str(k, "name").c_str());
      out << line;
    }
  }
  return 0;
}

int fetch_command(const FarmOptions& f0, const std::string& job, const std::string& exr,
                  const std::string& png, std::ostream& out, std::ostream& err) {
  FarmOptions f = resolve(f0);
  if (exr.empty() && png.empty()) {
    err << "error: fetch wants -o OUT.exr and/or --png OUT.png\n";
    return 2;
  }
  return download_images(client(f), job, exr, png, f.quiet, out, err);
}

int cancel_command(const FarmOptions& f0, const std::string& job, std::ostream& out,
                   std::ostream& err) {
  FarmOptions f = resolve(f0);
  auto r = client(f).del("/v1/jobs/" + job);
  if (!r.ok()) return fail(err, r, "cancelling " + job);
  auto j = json::parse(r.body, nullptr, false);
  std::string state = j.is_object() ? str(j, "state") : "";
  if (!f.quiet) out << job << " " << (state.empty() ? "cancelled" : state) << "\n";
  return 0;
}

}  // namespace relief::cli
