// Scene format v1 (docs/scene-format.md): loading and
// validation. Every error names the JSON path of what is wrong, e.g.
// "objects[2].shape.radius: must be > 0". Shader files named by `path` are
// read relative to the scene file and kept as source, so a job can ship the
// scene with every shader inline.
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "shaders/range/texture_bounds.h"
#include "shaders/range/transform.h"
#include "shaders/range/vec3.h"

namespace relief::scene {

/// Points, directions, scales and colors: the renderer's Vec3 in double.
using Vec3 = relief::Vec3<double>;

/// Hard limits: past them a scene is refused, not rendered slowly.
struct Limits {
  int max_resolution = 16384;  ///< width and height
  long max_pixels = 64l << 20;
  int max_spp = 1024;
  int min_tile = 4, max_tile = 1024;
  int max_objects = 10000;
  int max_lights = 256;
  std::size_t max_shader_bytes = 1 << 20;
  /// Nesting of JSON arrays and objects, checked before anything walks the
  /// document (a scene needs 5 levels, a job body 6).
  int max_json_depth = 64;
};

/// Largest magnitude of a position, a length, a translation or a rotation
/// angle: far past any scene, and far short of where a ray's float
/// coordinates stop being valid for Embree (about 1.8e18).
constexpr double kMaxCoordinate = 1e9;
/// A transform's scale component: at most this large...
constexpr double kMaxScale = 1e6;
/// ...and at least this small in magnitude (0 is refused as it is).
constexpr double kMinScale = 1e-9;
/// Largest magnitude of a light's intensity and color components and of a
/// shader parameter's numbers.
constexpr double kMaxValue = 1e30;

struct Camera {
  Vec3 eye{0, 0, 5}, look_at{0, 0, 0}, up{0, 1, 0};
  double fov_deg = 40;
  int width = 512, height = 512, spp = 1;
};

struct RenderSettings {
  double tolerance_px = 0.5;
  std::string bounds = "reduced-affine";  ///< affine | reduced-affine | interval
  std::string geometry = "direct";        ///< direct | tessellate
  int tessellation = 256;
  long long cache_bytes = 2097152;     ///< -1: unlimited
  std::string cache_policy = "clock";  ///< paper | clock
  std::string ray_order = "hilbert";   ///< scanline | morton | hilbert (within a tile)
  int tile = 32;
  bool shadows = true;
};

struct ShaderSource {
  std::string name;
  std::string file;  ///< for messages: the path, or "<name>.sl" for inline source
  std::string source;
  /// Headers the source may #include, by name (on top of the stock library):
  /// the *.h files beside a `path`, or the job's inline "includes".
  std::map<std::string, std::string, std::less<>> includes = {};
};

struct Light {
  std::string type;  ///< distant | point | ambient
  Vec3 from{0, 0, 0}, to{0, 0, -1};
  double intensity = 1;
  Vec3 color{1, 1, 1};
};

/// A parameter value: numbers (1 or 3) or a string.
struct Param {
  std::vector<double> v;
  std::string text;
};

struct ShaderRef {
  std::string shader;  ///< key into Scene::shaders; empty: none
  std::map<std::string, Param> params;
  /// What the shader's attribute() calls find: its object's "attributes",
  /// set by the scene reader.
  std::map<std::string, Param> attributes;
};
/// The most attributes an object may carry, and the longest name.
constexpr std::size_t kMaxAttributes = 256;
constexpr std::size_t kMaxAttributeName = 256;

struct Transform {
  Vec3 translate{0, 0, 0};
  std::array<double, 4> rotate{0, 0, 0, 1};  ///< degrees, axis
  Vec3 scale{1, 1, 1};
  /// object-to-world, row-major 4x4: scale, then rotate, then translate
  Matrix4 matrix() const;
};

struct Shape {
  std::string type;  ///< patch | sphere | disk | cylinder | mesh
  std::array<Vec3, 4> P{{{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1, 0}}};
  double radius = 1, zmin = -1, zmax = 1, height = 0, thetamax = 360;
  /// mesh: the model file (OBJ or PLY), relative to the scene's folder; on
  /// a farm job the blob that holds it (SHA-256 hex) and its size.
  std::string file, blob;
  std::uint64_t bytes = 0;
  /// mesh: normals the file lacks are computed, smooth within this angle.
  double crease_angle = 180;
};
/// The longest mesh file name a scene may give.
constexpr std::size_t kMaxMeshFileName = 1024;

struct Object {
  std::string name;
  /// User attributes ("attributes": {"user:layer": 2}), as RIB Attribute
  /// gives them: attribute("user:layer", x) in the object's shaders.
  std::map<std::string, Param> attributes;
  Shape shape;
  Transform transform;
  ShaderRef displacement, surface;
};

// ---- frame sequences (docs/scene-format.md, "Frames and keyframes")

/// A scene's frame range: "frames": {"start": 1, "end": 24, "step": 1}.
struct Frames {
  int start = 1, end = 1, step = 1;
  double fps = 24;  ///< the shader global `time` of frame N is N / fps
  /// The frames in order: start, start + step, ... up to end.
  std::vector<int> list() const;
  int count() const { return (end - start) / step + 1; }
  bool contains(int frame) const {
    return frame >= start && frame <= end && (frame - start) % step == 0;
  }
};
/// The most frames a scene may have.
constexpr int kMaxFrames = 100000;
/// Frame numbers are within [-kMaxFrameNumber, kMaxFrameNumber].
constexpr int kMaxFrameNumber = 1000000;
/// An entry of "textures" (docs/scene-format.md): the options of a texture
/// file a shader names, and on a farm job the blob that holds its bytes.
struct TextureRef {
  std::string blob;         ///< SHA-256 hex of the file; empty: a local file
  std::uint64_t bytes = 0;  ///< the blob's size
  std::string wrap;         ///< default wrap mode: "" (periodic), periodic, black, clamp
};

/// Binds a texture() file name while a shader compiles (see
/// shading::CompileOptions::textures).
using TextureResolver =
    std::function<bool(const std::string& name, texture::Slot& slot, std::string& error)>;

struct Scene {
  Camera camera;
  RenderSettings render;
  std::map<std::string, ShaderSource> shaders;
  std::vector<Light> lights;
  std::vector<Object> objects;
  std::vector<std::string> outputs{"rgba", "z", "n", "cost"};
  /// The scene's frame range, when it has one.
  std::optional<Frames> frames;
  /// The frame this Scene was evaluated at (keyframes resolved): the one
  /// asked for, else frames->start; nullopt for a scene with neither.
  std::optional<int> frame;
  /// The shader global `time`: frame / fps, 0 without a frame.
  double time = 0;
  /// "textures", by the file name the shaders use.
  std::map<std::string, TextureRef> textures;
  /// The folder texture names resolve against: the scene file's (empty for
  /// a farm job, whose textures come as blobs).
  std::string base_dir;
  /// Set by whoever renders (worker/texture.h); unset, lookups read 0.
  TextureResolver texture_resolver;
  /// A farm job's blobs (mesh files) by SHA-256: the local file that holds
  /// one (a worker's blob cache); it throws when the blob cannot be had.
  /// Unset: a scene whose meshes name a blob cannot be rendered.
  std::function<std::string(const std::string& sha256)> blob_path;
};

/// Largest texture entries a scene may list, and the longest name.
constexpr int kMaxTextures = 256;
constexpr std::size_t kMaxTextureName = 1024;

struct Error {
  std::string path;     ///< JSON path, e.g. "objects[2].shape.radius"
  std::string message;  ///< e.g. "must be > 0"
  std::string to_string() const { return path.empty() ? message : path + ": " + message; }
};

/// Checks JSON text before any recursive walk of it (SAX, no document
/// built): its nesting is within `limits.max_json_depth`, no object has a
/// key twice, every number is finite (`1e999` is refused, not taken as
/// infinity) and the syntax is right. False, with errors named by JSON
/// path, when it is not. parse_scene calls it first; a server that parses a
/// body itself calls it before it does.
bool check_json(const std::string& json_text, std::vector<Error>& errors,
                const Limits& limits = {});

/// Parses and validates scene JSON. `base_dir` resolves shader paths (empty:
/// paths are refused, as for a farm job, which must carry sources inline).
/// Collects every error it can; nullopt when there is any.
std::optional<Scene> parse_scene(const std::string& json_text, const std::string& base_dir,
                                 std::vector<Error>& errors, const Limits& limits = {});
std::optional<Scene> load_scene(const std::string& path, std::vector<Error>& errors,
                                const Limits& limits = {});
/// parse_scene at one frame: every keyframed value ({"keys": [...]}) takes
/// its value at `frame`, and `time` is frame / fps. nullopt: the scene's
/// start frame (or no frame, when it has no "frames").
std::optional<Scene> parse_scene_at(const std::string& json_text, const std::string& base_dir,
                                    std::optional<int> frame, std::vector<Error>& errors,
                                    const Limits& limits = {});

/// A scene file's text and the folder its shader paths resolve against
/// ("." for a bare file name: an empty folder means "no paths", as for a
/// farm job). False, with an error, when the file cannot be read.
bool read_scene_file(const std::string& path, std::string& text, std::string& base_dir,
                     std::vector<Error>& errors);

}  // namespace relief::scene
