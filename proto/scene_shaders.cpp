// Compiling a scene's shader references (scene_shaders.h).
#include "proto/scene_shaders.h"

#include <algorithm>

#include "shaders/lang/stock_library.h"

namespace relief::scene {
namespace {

/// The shader slots of an object, in the order check_shaders reports them.
enum class Slot { kDisplacement, kSurface };
constexpr Slot kSlots[] = {Slot::kDisplacement, Slot::kSurface};

const char* slot_name(Slot slot) {
  return slot == Slot::kDisplacement ? "displacement" : "surface";
}

/// The lights a surface shader sees: ambient ones are folded into `ambient`.
int non_ambient_lights(const Scene& s) {
  int lights = 0;
  for (const Light& l : s.lights) lights += l.type != "ambient";
  return lights;
}

/// The error check_shaders reports for the object at `path`: the first
/// error diagnostic's position, or the whole text when there is none.
ShaderError shader_error(std::string path, const ShaderCompileError& e) {
  ShaderError err;
  err.path = std::move(path);
  err.text = e.what();
  if (const lang::Diagnostic* d = e.diagnostics.first_error()) {
    err.file = d->file;
    err.message = d->message;
    err.line = static_cast<int>(d->line);
    err.column = static_cast<int>(d->column);
  } else {
    err.message = e.what();
  }
  return err;
}

}  // namespace

shading::CompiledShader compile_ref(const Scene& s, const ShaderRef& ref, const char* fallback,
                                    int lights, const Matrix4& to_object) {
  shading::CompileOptions co;
  co.lights = lights;
  co.unit_normal = true;  // every base shape binds a unit N
  for (const auto& [k, v] : ref.params) co.params[k] = shading::ParamValue{v.v, v.text};
  co.to_space["object"] = to_object;
  co.to_space["shader"] = to_object;
  std::string file = "builtin.sl", source = fallback;
  if (!ref.shader.empty()) {
    const ShaderSource& src = s.shaders.at(ref.shader);
    file = src.file;
    source = src.source;
  }
  lang::Diagnostics d;
  auto sh = shading::compile_shader(file, source, lang::stock_library(), d, co);
  if (!sh) throw ShaderCompileError(d);
  return *sh;
}

std::vector<ShaderError> check_shaders(const Scene& s) {
  std::vector<ShaderError> out;
  const int lights = non_ambient_lights(s);
  for (std::size_t i = 0; i < s.objects.size(); ++i) {
    const Object& o = s.objects[i];
    Matrix4 to_object = inverse4(o.transform.matrix());
    for (Slot slot : kSlots) {
      const ShaderRef& ref = slot == Slot::kDisplacement ? o.displacement : o.surface;
      if (ref.shader.empty()) continue;
      try {
        compile_ref(s, ref, "", slot == Slot::kDisplacement ? 0 : lights, to_object);
      } catch (const ShaderCompileError& e) {
        out.push_back(shader_error("objects[" + std::to_string(i) + "]." + slot_name(slot), e));
      }
    }
  }
  return out;
}

}  // namespace relief::scene
