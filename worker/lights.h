// The scene's lights, parsed once into a typed form: the kind as an enum, the
// colour times the intensity, and a distant light's direction resolved at
// construction, so shading a sample compares no strings. Ambient lights sum
// into one term; the others keep the scene's order, which numbers them for
// the surface shader (L0, Cl0, L1, ...).
#pragma once

#include <string>
#include <vector>

#include "proto/scene.h"
#include "shaders/range/vec3.h"

namespace relief::render {

enum class LightKind { kDistant, kPoint, kAmbient };

/// A light the surface shader sees (distant or point).
struct Light {
  LightKind kind = LightKind::kDistant;
  Vec3<double> position;   ///< point: where it is
  Vec3<double> direction;  ///< distant: towards the light (from - to)
  Vec3<double> radiance;   ///< color * intensity

  /// L at surface point P: towards the light, not normalized (a point
  /// light's length is its distance).
  Vec3<double> toward(const Vec3<double>& P) const {
    return kind == LightKind::kPoint ? position - P : direction;
  }
  /// Cl for L = toward(P): a point light falls off with the squared distance.
  Vec3<double> color_for(const Vec3<double>& L) const;
  /// A shadow ray's end along L: a point light stands at L's end (t = 1),
  /// a distant one at infinity.
  double shadow_tmax() const;
};

struct SceneLights {
  explicit SceneLights(const std::vector<scene::Light>& lights = {});

  std::vector<Light> direct;      ///< every non-ambient light, in scene order
  Vec3<double> ambient{0, 0, 0};  ///< the ambient lights' sum
};

/// The scene's light type name as a kind; anything else than "point" and
/// "ambient" is distant (scene validation admits nothing else).
LightKind light_kind(const std::string& type);

}  // namespace relief::render
