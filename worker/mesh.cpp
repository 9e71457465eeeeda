// Triangle meshes (mesh.h): Assimp in a child process, then checks, welding,
// normals and the triangles' base surfaces here.
#include "worker/mesh.h"

#include <assimp/postprocess.h>
#include <assimp/scene.h>
#include <fcntl.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <assimp/Importer.hpp>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <stdexcept>
#include <unordered_map>

namespace relief::render {

namespace {

/// Coordinates past this magnitude are refused (the scene format's limit).
constexpr double kMaxMeshCoordinate = 1e9;
/// A PLY element takes at least this many bytes of the file (ASCII: a digit
/// and a newline; binary: one byte); a header that declares more elements
/// than the file can hold is refused before any importer runs.
constexpr std::uint64_t kMinPlyElementBytes = 1;
/// The child's answer starts with this tag, then the counts.
constexpr std::uint32_t kReplyOk = 0x4d455348u;  // "MESH"
constexpr std::uint32_t kReplyError = 0x4552524fu;

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

std::string extension_of(const std::string& name) {
  auto dot = name.find_last_of('.');
  auto slash = name.find_last_of('/');
  if (dot == std::string::npos || (slash != std::string::npos && dot < slash)) return "";
  return lower(name.substr(dot + 1));
}

[[noreturn]] void fail(const std::string& name, const std::string& what) {
  throw std::runtime_error(name + ": " + what);
}

/// A PLY header's "element NAME COUNT" lines against the bytes after it.
void check_ply_header(const std::string& bytes, const std::string& name) {
  auto end = bytes.find("end_header");
  if (bytes.compare(0, 3, "ply") != 0 || end == std::string::npos)
    fail(name, "not a PLY file (no \"ply\" ... \"end_header\" header)");
  std::istringstream header(bytes.substr(0, end));
  std::string line;
  const std::uint64_t body = bytes.size() - end;
  while (std::getline(header, line)) {
    std::istringstream ls(line);
    std::string word, element;
    double count = 0;
    if (!(ls >> word) || word != "element") continue;
    if (!(ls >> element >> count) || !(count >= 0))
      fail(name, "bad PLY header line '" + line + "'");
    if (count * kMinPlyElementBytes > static_cast<double>(body))
      fail(name, "the header declares " + std::to_string(static_cast<std::uint64_t>(count)) + " " +
                     element + " elements but the file holds " + std::to_string(body) +
                     " bytes after it");
  }
}

// ----- the child: Assimp, answering on a pipe

struct Writer {
  int fd;
  bool ok = true;
  void raw(const void* p, std::size_t n) {
    const char* c = static_cast<const char*>(p);
    while (ok && n > 0) {
      ssize_t w = ::write(fd, c, n);
      if (w < 0 && errno == EINTR) continue;
      if (w <= 0) {
        ok = false;
        return;
      }
      c += w;
      n -= static_cast<std::size_t>(w);
    }
  }
  void u32(std::uint32_t x) { raw(&x, sizeof x); }
  void u64(std::uint64_t x) { raw(&x, sizeof x); }
  void f32(float x) { raw(&x, sizeof x); }
};

void child_error(Writer& w, const std::string& msg) {
  w.u32(kReplyError);
  w.u64(msg.size());
  w.raw(msg.data(), msg.size());
}

/// Reads the model, writes: tag, vertex count, triangle count, flags
/// (normals, uvs), skipped non-triangle faces, then per vertex xyz (float),
/// normals, uvs, then per triangle three indices.
void child_import(const std::string& bytes, const std::string& ext, const MeshLimits& lim,
                  Writer& w) {
  Assimp::Importer importer;
  // Points and lines are dropped by the importer's sort; polygons become
  // triangles; normals are ours (the crease rule), never Assimp's.
  importer.SetPropertyInteger(AI_CONFIG_PP_SBP_REMOVE,
                              aiPrimitiveType_POINT | aiPrimitiveType_LINE);
  const unsigned flags = aiProcess_Triangulate | aiProcess_JoinIdenticalVertices |
                         aiProcess_SortByPType | aiProcess_PreTransformVertices |
                         aiProcess_ValidateDataStructure;
  const aiScene* sc = importer.ReadFileFromMemory(bytes.data(), bytes.size(), flags, ext.c_str());
  if (!sc) return child_error(w, importer.GetErrorString());
  std::uint64_t verts = 0, tris = 0, skipped = 0;
  bool normals = true, uvs = true;
  for (unsigned m = 0; m < sc->mNumMeshes; ++m) {
    const aiMesh* me = sc->mMeshes[m];
    if (!(me->mPrimitiveTypes & aiPrimitiveType_TRIANGLE)) continue;
    verts += me->mNumVertices;
    for (unsigned f = 0; f < me->mNumFaces; ++f) {
      if (me->mFaces[f].mNumIndices == 3)
        ++tris;
      else
        ++skipped;
    }
    normals &= me->HasNormals();
    uvs &= me->HasTextureCoords(0);
  }
  if (verts > lim.max_vertices)
    return child_error(
        w, std::to_string(verts) + " vertices; the limit is " + std::to_string(lim.max_vertices));
  if (tris > lim.max_triangles)
    return child_error(
        w, std::to_string(tris) + " triangles; the limit is " + std::to_string(lim.max_triangles));
  w.u32(kReplyOk);
  w.u64(verts);
  w.u64(tris);
  w.u32((normals ? 1u : 0u) | (uvs ? 2u : 0u));
  w.u64(skipped);
  for (unsigned m = 0; m < sc->mNumMeshes; ++m) {
    const aiMesh* me = sc->mMeshes[m];
    if (!(me->mPrimitiveTypes & aiPrimitiveType_TRIANGLE)) continue;
    for (unsigned i = 0; i < me->mNumVertices; ++i) {
      const aiVector3D& p = me->mVertices[i];
      w.f32(p.x), w.f32(p.y), w.f32(p.z);
      if (normals) {
        const aiVector3D& n = me->mNormals[i];
        w.f32(n.x), w.f32(n.y), w.f32(n.z);
      }
      if (uvs) {
        const aiVector3D& t = me->mTextureCoords[0][i];
        w.f32(t.x), w.f32(t.y);
      }
    }
  }
  std::uint64_t base = 0;
  for (unsigned m = 0; m < sc->mNumMeshes; ++m) {
    const aiMesh* me = sc->mMeshes[m];
    if (!(me->mPrimitiveTypes & aiPrimitiveType_TRIANGLE)) continue;
    for (unsigned f = 0; f < me->mNumFaces; ++f) {
      const aiFace& face = me->mFaces[f];
      if (face.mNumIndices != 3) continue;
      for (int k = 0; k < 3; ++k) w.u64(base + face.mIndices[k]);
    }
    base += me->mNumVertices;
  }
}

// ----- the parent: reading the answer

struct Reader {
  const std::string& b;
  std::size_t at = 0;
  bool ok = true;
  template <class X>
  X get() {
    X x{};
    if (at + sizeof x > b.size()) {
      ok = false;
      return x;
    }
    std::memcpy(&x, b.data() + at, sizeof x);
    at += sizeof x;
    return x;
  }
};

struct RawMesh {
  std::vector<Vec3<double>> P, N;
  std::vector<std::array<double, 2>> st;
  std::vector<std::array<std::uint64_t, 3>> tris;
  std::uint64_t skipped = 0;
};

std::string read_all(int fd, std::uint64_t limit, bool& over) {
  std::string out;
  char buf[1 << 16];
  over = false;
  for (;;) {
    ssize_t r = ::read(fd, buf, sizeof buf);
    if (r < 0 && errno == EINTR) continue;
    if (r <= 0) break;
    if (out.size() + static_cast<std::size_t>(r) > limit) {
      over = true;
      break;
    }
    out.append(buf, static_cast<std::size_t>(r));
  }
  return out;
}

void limit_resource(int resource, rlim_t value) {
  struct rlimit r;
  r.rlim_cur = value;
  r.rlim_max = value;
  ::setrlimit(resource, &r);
}

RawMesh import_in_child(const std::string& bytes, const std::string& name, const std::string& ext,
                        const MeshLimits& lim) {
  int fds[2];
  if (::pipe(fds) != 0)
    fail(name, std::string("cannot start the importer: ") + std::strerror(errno));
  pid_t pid = ::fork();
  if (pid < 0) {
    ::close(fds[0]);
    ::close(fds[1]);
    fail(name, std::string("cannot start the importer: ") + std::strerror(errno));
  }
  if (pid == 0) {
    ::close(fds[0]);
    limit_resource(RLIMIT_AS, lim.importer_memory_bytes);
    limit_resource(RLIMIT_CPU, static_cast<rlim_t>(lim.importer_cpu_seconds));
    limit_resource(RLIMIT_CORE, 0);
    // The importer's own complaints (an assertion's message) would go to
    // the worker's log as noise: the answer says what failed.
    int devnull = ::open("/dev/null", O_WRONLY);
    if (devnull >= 0) ::dup2(devnull, 2);
    Writer w{fds[1]};
    try {
      child_import(bytes, ext, lim, w);
    } catch (const std::bad_alloc&) {
      child_error(w, "the importer ran out of memory (over " +
                         std::to_string(lim.importer_memory_bytes >> 20) + " MiB)");
    } catch (const std::exception& e) {
      child_error(w, e.what());
    } catch (...) {
      child_error(w, "the importer failed");
    }
    ::close(fds[1]);
    ::_exit(w.ok ? 0 : 1);
  }
  ::close(fds[1]);
  // What the child may send: its counts are within the limits.
  const std::uint64_t reply_limit =
      64 + lim.max_vertices * 8 * sizeof(float) + lim.max_triangles * 3 * sizeof(std::uint64_t);
  bool over = false;
  std::string reply = read_all(fds[0], reply_limit, over);
  ::close(fds[0]);
  if (over) ::kill(pid, SIGKILL);
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  if (over) fail(name, "the importer's answer is over its limit");
  if (WIFSIGNALED(status)) {
    int sig = WTERMSIG(status);
    fail(name, std::string("the importer could not read the file: it ") +
                   (sig == SIGXCPU   ? "ran past its CPU limit"
                    : sig == SIGKILL ? "was killed (out of memory?)"
                                     : "crashed (" + std::string(strsignal(sig)) + ")"));
  }
  Reader r{reply};
  std::uint32_t tag = r.get<std::uint32_t>();
  if (tag == kReplyError) {
    std::uint64_t n = r.get<std::uint64_t>();
    std::string msg = n <= reply.size() - r.at ? reply.substr(r.at, n) : "";
    fail(name,
         "cannot read the model: " + (msg.empty() ? std::string("the importer failed") : msg));
  }
  if (tag != kReplyOk || !r.ok) fail(name, "the importer failed without an answer");
  RawMesh m;
  std::uint64_t verts = r.get<std::uint64_t>(), tris = r.get<std::uint64_t>();
  std::uint32_t flags = r.get<std::uint32_t>();
  m.skipped = r.get<std::uint64_t>();
  if (!r.ok || verts > lim.max_vertices || tris > lim.max_triangles)
    fail(name, "the importer's answer is malformed");
  const bool normals = flags & 1u, uvs = flags & 2u;
  const std::uint64_t need = verts * (3 + (normals ? 3 : 0) + (uvs ? 2 : 0)) * sizeof(float) +
                             tris * 3 * sizeof(std::uint64_t);
  if (reply.size() - r.at != need) fail(name, "the importer's answer is malformed");
  m.P.resize(verts);
  if (normals) m.N.resize(verts);
  if (uvs) m.st.resize(verts);
  for (std::uint64_t i = 0; i < verts; ++i) {
    for (int k = 0; k < 3; ++k) m.P[i][k] = r.get<float>();
    if (normals)
      for (int k = 0; k < 3; ++k) m.N[i][k] = r.get<float>();
    if (uvs)
      for (int k = 0; k < 2; ++k) m.st[i][k] = r.get<float>();
  }
  m.tris.resize(tris);
  for (auto& t : m.tris)
    for (int k = 0; k < 3; ++k) t[k] = r.get<std::uint64_t>();
  return m;
}

bool finite3(const Vec3<double>& v) {
  return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z);
}

std::string vec_str(const Vec3<double>& v) {
  std::ostringstream s;
  s << "(" << v.x << ", " << v.y << ", " << v.z << ")";
  return s.str();
}

/// Welded vertex ids: vertices at the same position are one (the importer
/// splits them where normals or UVs differ; the crease rule and the
/// manifold checks look at positions).
std::vector<std::uint32_t> weld(const std::vector<Vec3<double>>& P) {
  struct Key {
    double x, y, z;
    bool operator==(const Key& o) const { return x == o.x && y == o.y && z == o.z; }
  };
  struct Hash {
    std::size_t operator()(const Key& k) const {
      auto h = [](double d) {
        std::uint64_t b;
        std::memcpy(&b, &d, sizeof b);
        return b * 0x9E3779B97F4A7C15ull;
      };
      return h(k.x) ^ (h(k.y) >> 1) ^ (h(k.z) << 1);
    }
  };
  std::unordered_map<Key, std::uint32_t, Hash> ids;
  std::vector<std::uint32_t> id(P.size());
  for (std::size_t i = 0; i < P.size(); ++i) {
    // -0 and 0 weld: the key holds +0 for both.
    Key k{P[i].x == 0 ? 0.0 : P[i].x, P[i].y == 0 ? 0.0 : P[i].y, P[i].z == 0 ? 0.0 : P[i].z};
    id[i] = ids.emplace(k, static_cast<std::uint32_t>(i)).first->second;
  }
  return id;
}

}  // namespace

std::uint64_t TriangleMesh::bytes() const {
  return P.size() * sizeof(Vec3<double>) + tris.size() * sizeof(tris[0]) +
         corner_N.size() * sizeof(Vec3<double>) + corner_st.size() * sizeof(corner_st[0]) +
         face_N.size() * sizeof(Vec3<double>);
}

std::shared_ptr<const TriangleMesh> load_mesh(const std::string& bytes, const std::string& name,
                                              const MeshOptions& opt) {
  const MeshLimits& lim = opt.limits;
  const std::string ext = extension_of(name);
  if (ext != "obj" && ext != "ply")
    fail(name, "a mesh file must be OBJ or PLY (.obj, .ply), not '" + ext + "'");
  if (bytes.empty()) fail(name, "the file is empty");
  if (bytes.size() > lim.max_file_bytes)
    fail(name, "the file is " + std::to_string(bytes.size()) + " bytes; the limit is " +
                   std::to_string(lim.max_file_bytes));
  if (!(opt.crease_angle_deg >= 0 && opt.crease_angle_deg <= 180))
    fail(name, "crease_angle must be in [0, 180] degrees");
  if (ext == "ply") check_ply_header(bytes, name);
  RawMesh raw = import_in_child(bytes, name, ext, lim);

  auto mesh = std::make_shared<TriangleMesh>();
  TriangleMesh& m = *mesh;
  for (std::size_t i = 0; i < raw.P.size(); ++i) {
    if (!finite3(raw.P[i])) fail(name, "vertex " + std::to_string(i) + " is " + vec_str(raw.P[i]));
    for (int k = 0; k < 3; ++k)
      if (!(std::fabs(raw.P[i][k]) <= kMaxMeshCoordinate))
        fail(name, "vertex " + std::to_string(i) + " " + vec_str(raw.P[i]) +
                       " is past the coordinate limit 1e9");
  }
  const std::vector<std::uint32_t> id = weld(raw.P);
  m.P = raw.P;
  std::uint64_t dropped = 0, zero_area = 0;
  for (const auto& t : raw.tris) {
    for (int k = 0; k < 3; ++k)
      if (t[k] >= raw.P.size())
        fail(name,
             "a face names vertex " + std::to_string(t[k]) + " of " + std::to_string(raw.P.size()));
    // A triangle with a repeated corner is a segment: its displaced surface
    // is the displaced edge, which its neighbours hold.
    if (id[t[0]] == id[t[1]] || id[t[1]] == id[t[2]] || id[t[0]] == id[t[2]]) {
      ++dropped;
      continue;
    }
    m.tris.push_back({static_cast<std::uint32_t>(t[0]), static_cast<std::uint32_t>(t[1]),
                      static_cast<std::uint32_t>(t[2])});
  }
  if (m.tris.empty()) fail(name, "the model has no triangle (points, lines or empty faces only)");
  const std::size_t nt = m.tris.size();
  // Face normals, with twice the area as the weight.
  std::vector<Vec3<double>> area_n(nt);
  m.face_N.resize(nt);
  for (std::size_t f = 0; f < nt; ++f) {
    const auto& t = m.tris[f];
    area_n[f] = cross(m.P[t[1]] - m.P[t[0]], m.P[t[2]] - m.P[t[0]]);
    double len = length(area_n[f]);
    if (len > 0 && std::isfinite(len)) {
      m.face_N[f] = area_n[f] / len;
    } else {
      ++zero_area;
    }
  }
  // Manifold checks on welded edges.
  std::map<std::pair<std::uint32_t, std::uint32_t>, int> edges;
  for (const auto& t : m.tris)
    for (int k = 0; k < 3; ++k) {
      std::uint32_t a = id[t[k]], b = id[t[(k + 1) % 3]];
      ++edges[{std::min(a, b), std::max(a, b)}];
    }
  std::uint64_t boundary = 0, nonmanifold = 0;
  for (const auto& [e, n] : edges) {
    if (n == 1) ++boundary;
    if (n > 2) ++nonmanifold;
  }
  // Corner normals: the file's (where finite and not zero), else computed.
  m.file_normals = !raw.N.empty();
  std::vector<std::vector<std::uint32_t>> around;  // welded vertex -> faces
  auto faces_around = [&]() -> const std::vector<std::vector<std::uint32_t>>& {
    if (around.empty()) {
      around.resize(m.P.size());
      for (std::size_t f = 0; f < nt; ++f)
        for (int k = 0; k < 3; ++k)
          around[id[m.tris[f][k]]].push_back(static_cast<std::uint32_t>(f));
    }
    return around;
  };
  const double cos_crease = std::cos(opt.crease_angle_deg * M_PI / 180.0);
  std::uint64_t computed = 0, unresolved = 0;
  m.corner_N.resize(3 * nt);
  for (std::size_t f = 0; f < nt; ++f)
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t vi = m.tris[f][k];
      Vec3<double> n;
      if (m.file_normals && finite3(raw.N[vi]) && length(raw.N[vi]) > 0) {
        n = normalize(raw.N[vi]);
      } else {
        ++computed;
        for (std::uint32_t g : faces_around()[id[vi]])
          if (opt.crease_angle_deg >= 180 || dot(m.face_N[g], m.face_N[f]) >= cos_crease)
            n = n + area_n[g];
        double len = length(n);
        if (len > 0 && std::isfinite(len)) {
          n = n / len;
        } else {
          // Faces around the vertex cancel (or have no area): its own face's
          // (zero for a face of no area: filled below).
          n = m.face_N[f];
          ++unresolved;
        }
      }
      m.corner_N[3 * f + k] = n;
    }
  // A corner still without a normal (on faces of no area alone) takes its
  // triangle's other corners' mean; a triangle with none at all has no
  // direction to displace along and is left out.
  std::uint64_t no_normal = 0;
  std::size_t kept = 0;
  for (std::size_t f = 0; f < nt; ++f) {
    Vec3<double> c[3] = {m.corner_N[3 * f], m.corner_N[3 * f + 1], m.corner_N[3 * f + 2]};
    bool fill = false;
    for (int k = 0; k < 3; ++k) fill |= !(length(c[k]) > 0);
    if (fill) {
      Vec3<double> sum = c[0] + c[1] + c[2];
      double len = length(sum);
      if (!(len > 0) || !std::isfinite(len)) {
        ++no_normal;
        continue;
      }
      for (int k = 0; k < 3; ++k)
        if (!(length(c[k]) > 0)) c[k] = sum / len;
    }
    m.tris[kept] = m.tris[f];
    m.face_N[kept] = m.face_N[f];
    for (int k = 0; k < 3; ++k) m.corner_N[3 * kept + k] = c[k];
    ++kept;
  }
  m.tris.resize(kept);
  m.face_N.resize(kept);
  m.corner_N.resize(3 * kept);
  if (m.tris.empty()) fail(name, "no triangle of the model has a normal (every face has no area)");
  m.has_st = !raw.st.empty();
  if (m.has_st) {
    m.corner_st.resize(3 * kept);
    for (std::size_t f = 0; f < kept; ++f)
      for (int k = 0; k < 3; ++k) {
        auto st = raw.st[m.tris[f][k]];
        if (!std::isfinite(st[0]) || !std::isfinite(st[1])) st = {0, 0};
        m.corner_st[3 * f + k] = st;
      }
  }
  auto note = [&](std::uint64_t n, const std::string& what) {
    if (n > 0) m.notes.push_back(name + ": " + std::to_string(n) + " " + what);
  };
  note(raw.skipped, "faces that are not triangles after triangulation were left out");
  note(dropped, "triangles with a repeated corner were left out");
  note(zero_area, "triangles have no area (kept: their displaced surface may not be empty)");
  note(nonmanifold, "edges are shared by more than two triangles (non-manifold)");
  note(unresolved, "corners have no normal from the faces around them (their face's is used)");
  note(no_normal, "triangles of no area with no normal at any corner were left out");
  if (m.file_normals && computed > 0)
    note(computed, "corners had no usable normal in the file and were given a computed one");
  return mesh;
}

std::shared_ptr<const TriangleMesh> load_mesh_file(const std::string& path, const std::string& name,
                                                   const MeshOptions& opt) {
  std::ifstream in(path, std::ios::binary);
  if (!in) fail(name, "cannot read '" + path + "'");
  in.seekg(0, std::ios::end);
  std::streamoff size = in.tellg();
  if (size < 0) fail(name, "cannot read '" + path + "'");
  if (static_cast<std::uint64_t>(size) > opt.limits.max_file_bytes)
    fail(name, "the file is " + std::to_string(size) + " bytes; the limit is " +
                   std::to_string(opt.limits.max_file_bytes));
  in.seekg(0);
  std::string bytes(static_cast<std::size_t>(size), '\0');
  in.read(bytes.data(), size);
  if (!in) fail(name, "cannot read '" + path + "'");
  return load_mesh(bytes, name, opt);
}

std::shared_ptr<const TriangleMesh> MeshCache::get(const std::string& path, const std::string& name,
                                                   const MeshOptions& opt) {
  std::error_code ec;
  auto size = std::filesystem::file_size(path, ec);
  auto mtime = std::filesystem::last_write_time(path, ec);
  if (ec) fail(name, "cannot read '" + path + "'");
  std::ostringstream key;
  key.precision(17);
  key << path << "|" << size << "|" << mtime.time_since_epoch().count() << "|"
      << opt.crease_angle_deg << "|" << name;
  {
    std::lock_guard<std::mutex> lock(mu_);
    auto it = by_key_.find(key.str());
    if (it != by_key_.end()) {
      lru_.splice(lru_.begin(), lru_, it->second);
      return it->second->mesh;
    }
  }
  // Read outside the lock: two threads may both read a new file once.
  auto mesh = load_mesh_file(path, name, opt);
  std::lock_guard<std::mutex> lock(mu_);
  ++loads_;
  auto it = by_key_.find(key.str());
  if (it != by_key_.end()) return it->second->mesh;
  lru_.push_front(Entry{key.str(), mesh});
  by_key_[key.str()] = lru_.begin();
  bytes_ += mesh->bytes();
  while (bytes_ > budget_ && lru_.size() > 1) {
    bytes_ -= lru_.back().mesh->bytes();
    by_key_.erase(lru_.back().key);
    lru_.pop_back();
  }
  return mesh;
}

std::uint64_t MeshCache::loads() const {
  std::lock_guard<std::mutex> lock(mu_);
  return loads_;
}

MeshCache& MeshCache::process() {
  static MeshCache cache;
  return cache;
}

geo::ShapeParams triangle_shape(const TriangleMesh& m, std::size_t t) {
  geo::ShapeParams s;
  s.type = geo::ShapeParams::Type::kTriangle;
  const auto& tri = m.tris[t];
  s.corners = {m.P[tri[0]], m.P[tri[1]], m.P[tri[0]], m.P[tri[2]]};
  for (int k = 0; k < 3; ++k) {
    s.normals[k] = m.corner_N[3 * t + k];
    s.st[k] = m.has_st ? m.corner_st[3 * t + k] : std::array<double, 2>{0, 0};
  }
  s.face_normal = m.face_N[t];
  return s;
}

}  // namespace relief::render
