// The scene's lights in typed form (lights.h).
#include "worker/lights.h"

#include <algorithm>

#include "worker/intersect.h"
#include "worker/vector_math.h"

namespace relief::render {
namespace {

/// Keeps a point light at its own position finite (no 1/0).
constexpr double kMinSquaredDistance = 1e-300;

}  // namespace

LightKind light_kind(const std::string& type) {
  if (type == "ambient") return LightKind::kAmbient;
  if (type == "point") return LightKind::kPoint;
  return LightKind::kDistant;
}

Vec3<double> Light::color_for(const Vec3<double>& L) const {
  if (kind != LightKind::kPoint) return radiance;
  return radiance * (1.0 / std::max(dot(L, L), kMinSquaredDistance));
}

double Light::shadow_tmax() const { return kind == LightKind::kPoint ? 1.0 : kUnlimitedT; }

SceneLights::SceneLights(const std::vector<scene::Light>& lights) {
  for (const scene::Light& l : lights) {
    Light light;
    light.kind = light_kind(l.type);
    light.radiance = l.color * l.intensity;
    if (light.kind == LightKind::kAmbient) {
      ambient = ambient + light.radiance;
      continue;
    }
    light.position = l.from;
    light.direction = l.from - l.to;
    direct.push_back(light);
  }
}

}  // namespace relief::render
