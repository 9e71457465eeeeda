// texture() in every value type: the point lookup in float and double, the
// bilinear derivatives in Dual (chain rule through s and t), and the min-max
// bound in the range domains (an enclosure taken as centre plus error by the
// affine forms). Used by the tape evaluator for Op::kTexture.
#pragma once

#include <type_traits>

#include "shaders/range/range.h"
#include "shaders/range/texture_bounds.h"

namespace relief::texture {

template <class T>
T lookup(const Slot& slot, const T& s, const T& t) {
  if constexpr (std::is_floating_point_v<T>) {
    if (!slot.map) return T(0);
    return static_cast<T>(slot.map->sample(slot.channel, double(s), double(t), slot.options));
  } else if constexpr (is_range_domain_v<T>) {
    Interval si = range_of(s), ti = range_of(t);
    if (!slot.map) return T::from_interval(Interval(0.0, 0.0, si.flags | ti.flags));
    Interval r = slot.map->bounds(slot.channel, si, ti, slot.options);
    return T::from_interval(r);
  } else {
    if (!slot.map) return T(0.0);
    double ds = 0.0, dt = 0.0;
    double v = slot.map->sample_grad(slot.channel, s.v, t.v, slot.options, ds, dt);
    return T(v, ds * s.du + dt * t.du, ds * s.dv + dt * t.dv);
  }
}

}  // namespace relief::texture
