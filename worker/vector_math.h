// The renderer's vector helpers beyond shaders/range/vec3.h: the exact
// normalization the renderer has always used (images depend on its rounding),
// and the conversion of an indexable triple (a mesh's floats) to Vec3<double>.
#pragma once

#include <cmath>

#include "shaders/range/vec3.h"

namespace relief::render {

/// a * (1 / |a|), or a itself when |a| is 0. Not Vec3's normalize (the
/// inversesqrt of a sum of squares), which rounds differently: every image
/// relief has rendered used this one.
inline Vec3<double> unit_or_zero(const Vec3<double>& a) {
  double length = std::sqrt(dot(a, a));
  return length > 0 ? a * (1 / length) : a;
}

/// Any indexable triple (three floats of a mesh array, say) as a Vec3<double>.
template <class Triple>
Vec3<double> vec3_of(const Triple& t) {
  return {t[0], t[1], t[2]};
}

}  // namespace relief::render
