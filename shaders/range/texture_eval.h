// texture() in every value type: the point lookup in float and double, the
// bilinear derivatives in Dual (chain rule through s and t), and the min-max
// bound in the range domains (an enclosure taken as centre plus error by the
// affine forms). Used by the tape evaluator for Op::kTexture.
#pragma once

#include <algorithm>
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
    if constexpr (is_affine_form<T>::value) {
      // Where the texel differences bound the gradient: centre + gradient's
      // midpoint times (s - sc, t - tc), its radius times the box's radius
      // as error. Kept when narrower than the min-max bound: it carries the
      // texture's slope in the cell's symbols, which the intersector's
      // flat-cell rule and the split axis read.
      Linear l;
      if (slot.map->linear(slot.channel, si, ti, slot.options, l)) {
        const double gs = 0.5 * (l.gs.lo + l.gs.hi), gt = 0.5 * (l.gt.lo + l.gt.hi);
        const double rgs = fp::up(std::max(l.gs.hi - gs, gs - l.gs.lo));
        const double rgt = fp::up(std::max(l.gt.hi - gt, gt - l.gt.lo));
        const double rs = fp::up(std::max(l.sc - si.lo, si.hi - l.sc));
        const double rt = fp::up(std::max(l.tc - ti.lo, ti.hi - l.tc));
        const double e = fp::up(fp::up(fp::up(rgs * rs) + fp::up(rgt * rt)) + l.pad);
        T lin = T(l.centre) + T(gs) * (s - T(l.sc)) + T(gt) * (t - T(l.tc)) +
                T::from_interval(Interval(-e, e));
        Interval lr = range_of(lin);
        if (lr.hi - lr.lo < r.hi - r.lo) return lin;
      }
    }
    return T::from_interval(r);
  } else {
    if (!slot.map) return T(0.0);
    double ds = 0.0, dt = 0.0;
    double v = slot.map->sample_grad(slot.channel, s.v, t.v, slot.options, ds, dt);
    return T(v, ds * s.du + dt * t.du, ds * s.dv + dt * t.dv);
  }
}

}  // namespace relief::texture
