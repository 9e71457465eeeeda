// Lowering of built-in calls (see lowerer.h). Most built-ins are one opcode
// applied component by component: those are a table. The rest (several forms,
// several opcodes, derivatives) each have a named function here, and the noise
// and lighting families have files of their own.
#include <algorithm>
#include <array>

#include "shaders/compile/lowerer.h"

namespace relief::shading::detail {
namespace {

/// A built-in that is one opcode applied component by component to its
/// operands; the opcode's arity (tape::arity) is the built-in's.
struct OneToOne {
  BuiltinId id;
  Op op;
  bool derivative;  ///< needs the Dual evaluation (CompiledShader::uses_derivatives)
};

constexpr std::array kOneToOne = {
    OneToOne{BuiltinId::kSqrt, Op::kSqrt, false},
    OneToOne{BuiltinId::kInverseSqrt, Op::kInverseSqrt, false},
    OneToOne{BuiltinId::kExp, Op::kExp, false},
    OneToOne{BuiltinId::kSin, Op::kSin, false},
    OneToOne{BuiltinId::kCos, Op::kCos, false},
    OneToOne{BuiltinId::kTan, Op::kTan, false},
    OneToOne{BuiltinId::kAsin, Op::kAsin, false},
    OneToOne{BuiltinId::kAcos, Op::kAcos, false},
    OneToOne{BuiltinId::kRadians, Op::kRadians, false},
    OneToOne{BuiltinId::kDegrees, Op::kDegrees, false},
    OneToOne{BuiltinId::kAbs, Op::kAbs, false},
    OneToOne{BuiltinId::kSign, Op::kSign, false},
    OneToOne{BuiltinId::kFloor, Op::kFloor, false},
    OneToOne{BuiltinId::kCeil, Op::kCeil, false},
    OneToOne{BuiltinId::kRound, Op::kRound, false},
    OneToOne{BuiltinId::kPow, Op::kPow, false},
    OneToOne{BuiltinId::kMod, Op::kMod, false},
    OneToOne{BuiltinId::kStep, Op::kStep, false},
    OneToOne{BuiltinId::kSmoothstep, Op::kSmoothstep, false},
    OneToOne{BuiltinId::kClamp, Op::kClamp, false},
    OneToOne{BuiltinId::kMix, Op::kMix, false},
};

const OneToOne* one_to_one_of(BuiltinId id) {
  auto it = std::find_if(kOneToOne.begin(), kOneToOne.end(),
                         [&](const OneToOne& d) { return d.id == id; });
  return it == kOneToOne.end() ? nullptr : &*it;
}

}  // namespace

Value Lowerer::call(const Expr& e) {
  if (const OneToOne* d = one_to_one_of(e.builtin)) {
    std::vector<Value> a = lower_args(e);
    if (d->derivative) derivs_ = true;
    return one_to_one(d->op, a);
  }
  if (BuiltinLowering lower = special_lowering(e.builtin)) return (this->*lower)(e, lower_args(e));
  throw LowerError{e.loc, "built-in '" + std::string(lang::builtin(e.builtin).name) +
                              "' is not supported by the lowering"};
}

Lowerer::BuiltinLowering Lowerer::special_lowering(BuiltinId id) {
  struct Special {
    BuiltinId id;
    BuiltinLowering lower;
  };
  static const std::array kSpecial = {
      Special{BuiltinId::kLog, &Lowerer::log_call},
      Special{BuiltinId::kTexture, &Lowerer::texture_call},
      Special{BuiltinId::kTextureinfo, &Lowerer::textureinfo},
      Special{BuiltinId::kAttribute, &Lowerer::attribute},
      Special{BuiltinId::kAtan, &Lowerer::atan_call},
      Special{BuiltinId::kMin, &Lowerer::min_max},
      Special{BuiltinId::kMax, &Lowerer::min_max},
      Special{BuiltinId::kFilterstep, &Lowerer::filterstep},
      Special{BuiltinId::kSpline, &Lowerer::spline},
      Special{BuiltinId::kArraylength, &Lowerer::arraylength},
      Special{BuiltinId::kXcomp, &Lowerer::component},
      Special{BuiltinId::kYcomp, &Lowerer::component},
      Special{BuiltinId::kZcomp, &Lowerer::component},
      Special{BuiltinId::kComp, &Lowerer::component},
      Special{BuiltinId::kSetxcomp, &Lowerer::set_component},
      Special{BuiltinId::kSetycomp, &Lowerer::set_component},
      Special{BuiltinId::kSetzcomp, &Lowerer::set_component},
      Special{BuiltinId::kSetcomp, &Lowerer::set_component},
      Special{BuiltinId::kDot, &Lowerer::dot_call},
      Special{BuiltinId::kCross, &Lowerer::cross_call},
      Special{BuiltinId::kLength, &Lowerer::length_call},
      Special{BuiltinId::kNormalize, &Lowerer::normalize_call},
      Special{BuiltinId::kDistance, &Lowerer::distance},
      Special{BuiltinId::kFaceforward, &Lowerer::faceforward},
      Special{BuiltinId::kReflect, &Lowerer::reflect},
      Special{BuiltinId::kRefract, &Lowerer::refract},
      Special{BuiltinId::kPtlined, &Lowerer::ptlined},
      Special{BuiltinId::kRotate, &Lowerer::rotate},
      Special{BuiltinId::kTransform, &Lowerer::transform_call},
      Special{BuiltinId::kVtransform, &Lowerer::transform_call},
      Special{BuiltinId::kNtransform, &Lowerer::transform_call},
      Special{BuiltinId::kDu, &Lowerer::du_dv},
      Special{BuiltinId::kDv, &Lowerer::du_dv},
      Special{BuiltinId::kDeriv, &Lowerer::deriv},
      Special{BuiltinId::kCalculatenormal, &Lowerer::calculatenormal},
      Special{BuiltinId::kArea, &Lowerer::area},
      Special{BuiltinId::kNoise, &Lowerer::noise_call},
      Special{BuiltinId::kSnoise, &Lowerer::noise_call},
      Special{BuiltinId::kPnoise, &Lowerer::noise_call},
      Special{BuiltinId::kCellnoise, &Lowerer::noise_call},
      Special{BuiltinId::kRandom, &Lowerer::random_call},
      Special{BuiltinId::kCtransform, &Lowerer::ctransform},
      Special{BuiltinId::kAmbient, &Lowerer::lighting},
      Special{BuiltinId::kDiffuse, &Lowerer::lighting},
      Special{BuiltinId::kSpecular, &Lowerer::lighting},
      Special{BuiltinId::kPhong, &Lowerer::lighting},
  };
  for (const Special& s : kSpecial)
    if (s.id == id) return s.lower;
  return nullptr;
}

std::vector<Value> Lowerer::lower_args(const Expr& e) {
  std::vector<Value> a;
  for (const auto& o : e.operands) a.push_back(expr(*o));
  return a;
}

Value Lowerer::one_to_one(Op o, const std::vector<Value>& a) {
  switch (tape::arity(o)) {
    case 1:
      return map1(o, a[0]);
    case 2:
      return map2(o, a[0], a[1]);
    default:
      return map3(o, a[0], a[1], a[2]);
  }
}

// ---- math ----

/// log(x), or log(x, base) as log x / log base.
Value Lowerer::log_call(const Expr&, const std::vector<Value>& a) {
  if (a.size() == 2) return scalar(op(Op::kDiv, op(Op::kLog, a[0][0]), op(Op::kLog, a[1][0])));
  return map1(Op::kLog, a[0]);
}

/// atan(y_over_x), or atan(y, x).
Value Lowerer::atan_call(const Expr&, const std::vector<Value>& a) {
  if (a.size() == 2) return scalar(op(Op::kAtan2, a[0][0], a[1][0]));
  return map1(Op::kAtan, a[0]);
}

/// min and max of two or more: folded from the left.
Value Lowerer::min_max(const Expr& e, const std::vector<Value>& a) {
  Value r = a[0];
  for (std::size_t i = 1; i < a.size(); ++i)
    r = map2(e.builtin == BuiltinId::kMin ? Op::kMin : Op::kMax, r, a[i]);
  return r;
}

/// Box-filtered step over the filter width (given, or from derivatives).
Value Lowerer::filterstep(const Expr& e, const std::vector<Value>& a) {
  Reg w;
  if (a.size() > 2) {
    w = a[2][0];
  } else {
    derivs_ = true;
    Reg du = read(global(GlobalId::kDu), e.loc)[0], dv = read(global(GlobalId::kDv), e.loc)[0];
    w = op(Op::kAdd, op(Op::kAbs, op(Op::kMul, derivative(a[1][0], 0), du)),
           op(Op::kAbs, op(Op::kMul, derivative(a[1][0], 1), dv)));
  }
  Reg t = op(Op::kAdd, op(Op::kDiv, op(Op::kSub, a[1][0], a[0][0]), w), k(0.5));
  return scalar(op(Op::kClamp, t, k(0.0), k(1.0)));
}

/// One Catmull-Rom segment through knots[segment .. segment + 3] at local
/// parameter x in [0, 1]:
/// 0.5 * (2p1 + (-p0+p2)x + (2p0-5p1+4p2-p3)x^2 + (-p0+3p1-3p2+p3)x^3).
Value Lowerer::catmull_rom(const std::vector<Value>& kn, std::size_t sidx, Reg x) {
  Value seg;
  const Value &p0 = kn[sidx], &p1 = kn[sidx + 1], &p2 = kn[sidx + 2], &p3 = kn[sidx + 3];
  Reg x2 = op(Op::kSqr, x), x3 = op(Op::kMul, x2, x);
  for (std::size_t c = 0; c < p1.r.size(); ++c) {
    Reg c1 = op(Op::kSub, p2[c], p0[c]);
    Reg c2 = op(Op::kAdd, op(Op::kSub, op(Op::kMul, p0[c], k(2.0)), op(Op::kMul, p1[c], k(5.0))),
                op(Op::kSub, op(Op::kMul, p2[c], k(4.0)), p3[c]));
    Reg c3 = op(Op::kAdd, op(Op::kSub, op(Op::kMul, p1[c], k(3.0)), p0[c]),
                op(Op::kSub, p3[c], op(Op::kMul, p2[c], k(3.0))));
    Reg v = op(Op::kAdd, op(Op::kMul, p1[c], k(2.0)), op(Op::kMul, c1, x));
    v = op(Op::kAdd, v, op(Op::kAdd, op(Op::kMul, c2, x2), op(Op::kMul, c3, x3)));
    seg.r.push_back(op(Op::kMul, v, k(0.5)));
  }
  return seg;
}

/// One segment of a cubic spline in RenderMan's matrix form:
/// [x^3 x^2 x 1] M [p0 p1 p2 p3]^T / scale, in Horner form. M holds integers
/// and `scale` divides once at the end, so no inexact constant enters.
Value Lowerer::cubic_segment(const std::vector<Value>& kn, std::size_t first,
                             const double (&m)[4][4], double scale, Reg x) {
  Value seg;
  for (std::size_t c = 0; c < kn[first].r.size(); ++c) {
    Reg coef[4];
    for (int row = 0; row < 4; ++row) {
      Reg sum = tape::kNoReg;
      for (int j = 0; j < 4; ++j) {
        if (m[row][j] == 0) continue;
        Reg term = m[row][j] == 1 ? kn[first + j][c] : op(Op::kMul, kn[first + j][c], k(m[row][j]));
        sum = sum == tape::kNoReg ? term : op(Op::kAdd, sum, term);
      }
      coef[row] = sum == tape::kNoReg ? k(0.0) : sum;
    }
    Reg v = coef[0];
    for (int row = 1; row < 4; ++row) v = op(Op::kAdd, op(Op::kMul, v, x), coef[row]);
    seg.r.push_back(scale == 1 ? v : op(Op::kDiv, v, k(scale)));
  }
  return seg;
}

/// spline([basis,] t, knots...): every segment is evaluated, and selects
/// keep the one t falls in (segment i from t * segments >= i on).
Value Lowerer::spline(const Expr& e, const std::vector<Value>& args) {
  // spline(x, knots[]) and spline(basis, x, knots[]): the array's elements
  // are the knots.
  std::vector<Value> expanded;
  const bool array = !e.operands.empty() && e.operands.back()->array_size >= 0;
  if (array) {
    expanded.assign(args.begin(), args.end() - 1);
    const Type t = e.operands.back()->type;
    const std::size_t w = width_of(t);
    for (std::size_t i = 0; i < elements_of(args.back(), t); ++i) {
      Value knot;
      knot.r.assign(args.back().r.begin() + static_cast<std::ptrdiff_t>(i * w),
                    args.back().r.begin() + static_cast<std::ptrdiff_t>((i + 1) * w));
      expanded.push_back(std::move(knot));
    }
  }
  const std::vector<Value>& a = array ? expanded : args;
  std::size_t first = a[0].r.empty() ? 1 : 0;  // a string basis comes first
  std::string basis = first ? a[0].text : "catmull-rom";
  Reg t = op(Op::kClamp, a[first][0], k(0.0), k(1.0));
  std::vector<Value> kn(a.begin() + first + 1, a.end());
  bool linear = basis == "linear";
  // RenderMan's basis matrices (RiBezierBasis & co.), times `scale`, and
  // each basis's step between segments.
  static const double kBezier[4][4] = {{-1, 3, -3, 1}, {3, -6, 3, 0}, {-3, 3, 0, 0}, {1, 0, 0, 0}};
  static const double kBspline[4][4] = {{-1, 3, -3, 1}, {3, -6, 3, 0}, {-3, 0, 3, 0}, {1, 4, 1, 0}};
  static const double kHermite[4][4] = {{2, 1, -2, 1}, {-3, -2, 3, -1}, {0, 1, 0, 0}, {1, 0, 0, 0}};
  const double(*matrix)[4][4] = basis == "bezier"    ? &kBezier
                                : basis == "bspline" ? &kBspline
                                : basis == "hermite" ? &kHermite
                                                     : nullptr;
  const double scale = basis == "bspline" ? 6.0 : 1.0;
  const std::size_t step = basis == "bezier" ? 3 : basis == "hermite" ? 2 : 1;
  if (!linear && kn.size() < 4) throw LowerError{e.loc, basis + " spline needs 4 knots"};
  if (matrix && (kn.size() - 4) % step != 0) {
    throw LowerError{e.loc, "a " + basis + " spline needs 4 + " + std::to_string(step) +
                                "n knots, not " + std::to_string(kn.size())};
  }
  std::size_t nseg = linear ? kn.size() - 1 : (kn.size() - 4) / step + 1;
  Reg ts = op(Op::kMul, t, k(double(nseg)));
  Value r;
  for (std::size_t sidx = 0; sidx < nseg; ++sidx) {
    Reg x = op(Op::kSub, ts, k(double(sidx)));  // local parameter in [0,1]
    Value seg = linear   ? map3(Op::kMix, kn[sidx], kn[sidx + 1], scalar(x))
                : matrix ? cubic_segment(kn, sidx * step, *matrix, scale, x)
                         : catmull_rom(kn, sidx, x);
    if (sidx == 0) {
      r = seg;
      continue;
    }
    Reg in = op(Op::kLe, k(double(sidx)), ts);
    Value sel;
    for (std::size_t c = 0; c < seg.r.size(); ++c)
      sel.r.push_back(op(Op::kSelect, in, seg[c], r[c]));
    r = sel;
  }
  return r;
}

/// arraylength(a): a constant, also for a function's `name[]` parameter
/// (each inlined call knows its argument's length).
Value Lowerer::arraylength(const Expr& e, const std::vector<Value>& a) {
  return scalar(k(static_cast<double>(elements_of(a[0], e.operands[0]->type))));
}

// ---- components ----

/// xcomp, ycomp, zcomp, and comp (a varying index selects among the three).
Value Lowerer::component(const Expr& e, const std::vector<Value>& a) {
  switch (e.builtin) {
    case BuiltinId::kXcomp:
      return scalar(a[0][0]);
    case BuiltinId::kYcomp:
      return scalar(a[0][1]);
    case BuiltinId::kZcomp:
      return scalar(a[0][2]);
    default:
      break;
  }
  Reg i = a[1][0];
  if (!b_.is_constant(i)) {
    return scalar(op(Op::kSelect, op(Op::kEq, i, k(0.0)), a[0][0],
                     op(Op::kSelect, op(Op::kEq, i, k(1.0)), a[0][1], a[0][2])));
  }
  int c = static_cast<int>(b_.constant_value(i));
  return scalar(a[0][std::clamp(c, 0, 2)]);
}

/// setxcomp & co.: the variable gets the triple with one component replaced.
Value Lowerer::set_component(const Expr& e, const std::vector<Value>& a) {
  Value v = a[0];
  v.r.resize(3, v.r.empty() ? k(0.0) : v.r[0]);
  if (e.builtin == BuiltinId::kSetcomp) {
    Reg i = a[1][0];
    if (!b_.is_constant(i)) throw LowerError{e.loc, "setcomp index must be a constant"};
    v.r[std::clamp(static_cast<int>(b_.constant_value(i)), 0, 2)] = a[2][0];
  } else {
    int c = e.builtin == BuiltinId::kSetxcomp ? 0 : e.builtin == BuiltinId::kSetycomp ? 1 : 2;
    v.r[c] = a[1][0];
  }
  assign(*e.operands[0], v);
  return Value{};
}

// ---- geometry ----

Value Lowerer::dot_call(const Expr&, const std::vector<Value>& a) {
  return scalar(dot(a[0], a[1]));
}

Value Lowerer::cross_call(const Expr&, const std::vector<Value>& a) { return cross(a[0], a[1]); }

Value Lowerer::length_call(const Expr&, const std::vector<Value>& a) {
  return scalar(op(Op::kSqrt, length_sq(a[0])));
}

Value Lowerer::normalize_call(const Expr&, const std::vector<Value>& a) {
  if (opt_.unit_normal && prog_.info.kind == lang::ShaderKind::kDisplacement &&
      is_global_input(a[0], "N"))
    return a[0];
  return normalize(a[0]);
}

Value Lowerer::distance(const Expr&, const std::vector<Value>& a) {
  return scalar(op(Op::kSqrt, length_sq(map2(Op::kSub, a[0], a[1]))));
}

/// N flipped to face against I (against Nref when given).
Value Lowerer::faceforward(const Expr&, const std::vector<Value>& a) {
  const Value& nref = a.size() > 2 ? a[2] : a[0];
  Reg front = op(Op::kLt, dot(a[1], nref), k(0.0));
  Value r;
  for (int c = 0; c < 3; ++c) r.r.push_back(op(Op::kSelect, front, a[0][c], op(Op::kNeg, a[0][c])));
  return r;
}

Value Lowerer::reflect(const Expr&, const std::vector<Value>& a) {
  Reg d = dot(a[0], a[1]);
  return map2(Op::kSub, a[0], scale(a[1], op(Op::kAdd, d, d)));
}

/// eta^2 (1 - (I.N)^2) past 1 is total internal reflection: 0.
Value Lowerer::refract(const Expr&, const std::vector<Value>& a) {
  Reg in = dot(a[0], a[1]), eta = a[2][0];
  Reg kk =
      op(Op::kSub, k(1.0), op(Op::kMul, op(Op::kSqr, eta), op(Op::kSub, k(1.0), op(Op::kSqr, in))));
  Reg ok = op(Op::kLe, k(0.0), kk);
  Reg f = op(Op::kAdd, op(Op::kMul, eta, in), op(Op::kSqrt, op(Op::kMax, kk, k(0.0))));
  Value r = map2(Op::kSub, scale(a[0], eta), scale(a[1], f));
  for (Reg& c : r.r) c = op(Op::kSelect, ok, c, k(0.0));
  return r;
}

/// Distance from point Q to the segment P0-P1.
Value Lowerer::ptlined(const Expr&, const std::vector<Value>& a) {
  Value d = map2(Op::kSub, a[1], a[0]), w = map2(Op::kSub, a[2], a[0]);
  Reg t = op(Op::kClamp, op(Op::kDiv, dot(w, d), length_sq(d)), k(0.0), k(1.0));
  Value q = map2(Op::kSub, w, scale(d, t));
  return scalar(op(Op::kSqrt, length_sq(q)));
}

/// rotate(Q, angle, P0, P1): Q turned by `angle` radians about the axis
/// through P0 and P1 (right-handed about P1 - P0), by Rodrigues' formula:
/// with k the unit axis and w = Q - P0, P0 + w cos a + (k x w) sin a +
/// k (k . w)(1 - cos a). Composed of the tape's operations, so its range
/// bounds are theirs: sound in every domain. P0 = P1 has no axis: NaN.
Value Lowerer::rotate(const Expr&, const std::vector<Value>& a) {
  const Value& q = a[0];
  Reg angle = a[1][0];
  Value axis = normalize(map2(Op::kSub, a[3], a[2]));
  Value w = map2(Op::kSub, q, a[2]);
  Reg c = op(Op::kCos, angle), sn = op(Op::kSin, angle);
  Reg along = op(Op::kMul, dot(axis, w), op(Op::kSub, k(1.0), c));
  Value kw = cross(axis, w);
  Value r;
  for (int i = 0; i < 3; ++i) {
    Reg t = op(Op::kAdd, op(Op::kMul, w[i], c), op(Op::kMul, kw[i], sn));
    r.r.push_back(op(Op::kAdd, a[2][i], op(Op::kAdd, t, op(Op::kMul, axis[i], along))));
  }
  return r;
}

/// transform, vtransform, ntransform: ([from,] to, value).
Value Lowerer::transform_call(const Expr& e, const std::vector<Value>& a) {
  Type t = e.builtin == BuiltinId::kTransform    ? Type::kPoint
           : e.builtin == BuiltinId::kVtransform ? Type::kVector
                                                 : Type::kNormal;
  if (a.size() == 2) return transform("current", a[0].text, a[1], t);
  return transform(a[0].text, a[1].text, a[2], t);
}

/// ctransform([from,] to, color): only between "rgb" and itself so far; the
/// hsv and hsl conversions have no range bounds yet, and say so.
/// ctransform([from,] to, c): through rgb, between "rgb", "hsv" and "hsl"
/// (hue, saturation and value or lightness, each in [0, 1], the hue a fraction
/// of a turn), as RenderMan defines them. Composed of the tape's operations
/// (floor, min, max, select), so the bounds are theirs: where a range
/// straddles a branch (a hue sector, a grey colour) the select takes the hull
/// of both sides.
Value Lowerer::ctransform(const Expr& e, const std::vector<Value>& a) {
  const std::string from = a.size() == 3 ? a[0].text : "rgb";
  const std::string to = a.size() == 3 ? a[1].text : a[0].text;
  for (const std::string& space : {from, to}) {
    if (space != "rgb" && space != "hsv" && space != "hsl") {
      throw LowerError{e.loc, "ctransform() to or from colour space '" + space +
                                  "' is not supported (only \"rgb\", \"hsv\" and \"hsl\")"};
    }
  }
  Value c = a.back();
  if (from == to) return c;
  if (from == "hsv") c = hsv_to_rgb(c);
  if (from == "hsl") c = hsl_to_rgb(c);
  if (to == "hsv") c = rgb_to_hsv(c, false);
  if (to == "hsl") c = rgb_to_hsv(c, true);
  return c;
}

/// The rgb of hue sector i (0 to 5, from floor(6 h)) with the three levels
/// hi >= mid values: the usual table, as a chain of selects on i.
Value Lowerer::hue_sectors(Reg i, Reg hi, Reg lo, Reg rising, Reg falling) {
  // Sector:   0        1        2        3        4        5
  // rgb:  hi,ri,lo fa,hi,lo lo,hi,ri lo,fa,hi ri,lo,hi hi,lo,fa
  const Reg table[6][3] = {{hi, rising, lo},  {falling, hi, lo}, {lo, hi, rising},
                           {lo, falling, hi}, {rising, lo, hi},  {hi, lo, falling}};
  Value r;
  for (int ch = 0; ch < 3; ++ch) {
    Reg v = table[5][ch];
    for (int s = 4; s >= 0; --s) v = op(Op::kSelect, op(Op::kLt, i, k(s + 1.0)), table[s][ch], v);
    r.r.push_back(v);
  }
  return r;
}

Value Lowerer::hsv_to_rgb(const Value& c) {
  Reg h6 = op(Op::kMul, op(Op::kMod, c[0], k(1.0)), k(6.0));
  Reg i = op(Op::kFloor, h6), f = op(Op::kSub, h6, i);
  Reg sat = c[1], val = c[2];
  Reg lo = op(Op::kMul, val, op(Op::kSub, k(1.0), sat));
  Reg falling = op(Op::kMul, val, op(Op::kSub, k(1.0), op(Op::kMul, sat, f)));
  Reg rising = op(Op::kMul, val, op(Op::kSub, k(1.0), op(Op::kMul, sat, op(Op::kSub, k(1.0), f))));
  return hue_sectors(i, val, lo, rising, falling);
}

Value Lowerer::hsl_to_rgb(const Value& c) {
  // Chroma (1 - |2 l - 1|) s; the levels l + chroma / 2 and l - chroma / 2.
  Reg h6 = op(Op::kMul, op(Op::kMod, c[0], k(1.0)), k(6.0));
  Reg i = op(Op::kFloor, h6), f = op(Op::kSub, h6, i);
  Reg light = c[2];
  Reg chroma = op(
      Op::kMul,
      op(Op::kSub, k(1.0), op(Op::kAbs, op(Op::kSub, op(Op::kMul, light, k(2.0)), k(1.0)))), c[1]);
  Reg lo = op(Op::kSub, light, op(Op::kMul, chroma, k(0.5)));
  Reg hi = op(Op::kAdd, lo, chroma);
  Reg rising = op(Op::kAdd, lo, op(Op::kMul, chroma, f));
  Reg falling = op(Op::kSub, hi, op(Op::kMul, chroma, f));
  return hue_sectors(i, hi, lo, rising, falling);
}

/// rgb to hsv (or, lightness, to hsl): hue from the largest channel (0 for
/// a grey), saturation 0 where there is no chroma.
Value Lowerer::rgb_to_hsv(const Value& c, bool hsl) {
  Reg r = c[0], g = c[1], b = c[2];
  Reg mx = op(Op::kMax, r, op(Op::kMax, g, b)), mn = op(Op::kMin, r, op(Op::kMin, g, b));
  Reg d = op(Op::kSub, mx, mn);
  Reg grey = op(Op::kLe, d, k(0.0));
  Reg safe = op(Op::kSelect, grey, k(1.0), d);  // no division by a zero chroma
  Reg hr = op(Op::kMod, op(Op::kDiv, op(Op::kSub, g, b), safe), k(6.0));
  Reg hg = op(Op::kAdd, op(Op::kDiv, op(Op::kSub, b, r), safe), k(2.0));
  Reg hb = op(Op::kAdd, op(Op::kDiv, op(Op::kSub, r, g), safe), k(4.0));
  Reg h6 = op(Op::kSelect, op(Op::kEq, mx, r), hr, op(Op::kSelect, op(Op::kEq, mx, g), hg, hb));
  Reg hue = op(Op::kSelect, grey, k(0.0), op(Op::kDiv, h6, k(6.0)));
  Value out;
  out.r.push_back(hue);
  if (!hsl) {
    Reg s = op(Op::kSelect, op(Op::kLe, mx, k(0.0)), k(0.0),
               op(Op::kDiv, d, op(Op::kSelect, op(Op::kLe, mx, k(0.0)), k(1.0), mx)));
    out.r.push_back(s);
    out.r.push_back(mx);
    return out;
  }
  Reg light = op(Op::kMul, op(Op::kAdd, mx, mn), k(0.5));
  Reg denom = op(Op::kSub, k(1.0), op(Op::kAbs, op(Op::kSub, op(Op::kMul, light, k(2.0)), k(1.0))));
  Reg flat = op(Op::kOr, grey, op(Op::kLe, denom, k(0.0)));
  Reg s = op(Op::kSelect, flat, k(0.0), op(Op::kDiv, d, op(Op::kSelect, flat, k(1.0), denom)));
  out.r.push_back(s);
  out.r.push_back(light);
  return out;
}

// ---- derivatives ----

/// Du(x) and Dv(x), component by component.
Value Lowerer::du_dv(const Expr& e, const std::vector<Value>& a) {
  derivs_ = true;
  Value r;
  for (Reg x : a[0].r) r.r.push_back(derivative(x, e.builtin == BuiltinId::kDu ? 0 : 1));
  return r;
}

/// d num / d den: Du(num) / Du(den) + Dv(num) / Dv(den), each term only
/// where den varies along its axis (so Deriv(P, s) on a patch, where s does
/// not vary along v, is dP/du rather than infinite).
Value Lowerer::deriv(const Expr&, const std::vector<Value>& a) {
  derivs_ = true;
  Value r;
  Reg den[2] = {derivative(a[1][0], 0), derivative(a[1][0], 1)};
  for (std::size_t c = 0; c < a[0].r.size(); ++c) {
    Reg sum = k(0.0);
    for (int axis = 0; axis < 2; ++axis) {
      if (b_.is_constant(den[axis]) && b_.constant_value(den[axis]) == 0.0) continue;
      Reg term = op(Op::kDiv, derivative(a[0][c], axis), den[axis]);
      sum = op(Op::kAdd, sum, op(Op::kSelect, op(Op::kNe, den[axis], k(0.0)), term, k(0.0)));
    }
    r.r.push_back(sum);
  }
  return r;
}

Value Lowerer::calculatenormal(const Expr&, const std::vector<Value>& a) {
  derivs_ = true;
  return cross(map1(Op::kDu, a[0]), map1(Op::kDv, a[0]));
}

/// The area of the micropolygon: |dP/du du x dP/dv dv|.
Value Lowerer::area(const Expr& e, const std::vector<Value>& a) {
  derivs_ = true;
  Reg du = read(global(GlobalId::kDu), e.loc)[0], dv = read(global(GlobalId::kDv), e.loc)[0];
  Value pu, pv;
  for (Reg x : a[0].r) {
    pu.r.push_back(derivative(x, 0));
    pv.r.push_back(derivative(x, 1));
  }
  Value c = cross(scale(pu, du), scale(pv, dv));
  return scalar(op(Op::kSqrt, length_sq(c)));
}

/// attribute(name, v): the object's attribute `name` (CompileOptions::attributes)
/// when it exists and fits v's type (a string; a number for a float; 1 or 3
/// numbers for a triple): v set, 1. Otherwise 0, and v is left alone.
Value Lowerer::attribute(const Expr& e, const std::vector<Value>& a) {
  auto it = opt_.attributes.find(a[0].text);
  if (it == opt_.attributes.end()) return scalar(k(0.0));
  const ParamValue& p = it->second;
  const Type out = e.operands[1]->type;
  Value v;
  if (out == Type::kString) {
    if (!p.v.empty()) return scalar(k(0.0));
    v.text = p.text;
  } else if (out == Type::kFloat && p.v.size() == 1) {
    v = scalar(k(p.v[0]));
  } else if (lang::is_triple(out) && p.v.size() == 1) {
    v = broadcast(k(p.v[0]));
  } else if (lang::is_triple(out) && p.v.size() == 3) {
    for (double x : p.v) v.r.push_back(k(x));
  } else {
    return scalar(k(0.0));
  }
  assign(*e.operands[1], v);
  return scalar(k(1.0));
}

}  // namespace relief::shading::detail
