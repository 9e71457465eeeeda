// Lowering of the noise family (see lowerer.h): noise, snoise, pnoise and
// cellnoise over 1 to 4 coordinates, to one opcode per dimension and kind
// (4-D composed of 3-D ones), with float or triple results.
#include <algorithm>
#include <cmath>

#include "shaders/compile/lowerer.h"

namespace relief::shading::detail {
namespace {

/// Offsets of the three channels of triple-valued noise: far apart in
/// noise space, so that the channels are decorrelated.
constexpr double kChannelOffset[3][3] = {{0, 0, 0}, {31.416, 47.853, 12.793}, {101.7, 73.1, 59.3}};

}  // namespace

/// The position is the scalar coordinates of the (float | point | point,
/// float) arguments; pnoise's periods follow them, as many.
Value Lowerer::noise_call(const Expr& e, const std::vector<Value>& a) {
  bool periodic = e.builtin == BuiltinId::kPnoise;
  std::size_t npos = periodic ? a.size() / 2 : a.size();
  std::vector<Reg> p;
  for (std::size_t i = 0; i < npos; ++i)
    for (Reg r : a[i].r) p.push_back(r);
  std::uint32_t imm = periodic ? noise_periods(e, a, npos) : 0;
  // The period along w (checked constant by noise_periods).
  double pw = periodic && p.size() == 4 ? b_.constant_value(a.back().r.back()) : 1.0;
  auto at = [&](const std::vector<Reg>& q) {
    return q.size() == 4 ? noise4_at(e.builtin, q, imm, pw) : noise_at(e.builtin, q, imm);
  };
  if (!lang::is_triple(e.type)) return scalar(at(p));
  Value v;
  for (int c = 0; c < 3; ++c) {
    std::vector<Reg> q = p;
    for (std::size_t j = 0; j < q.size() && j < 3; ++j)
      q[j] = op(Op::kAdd, q[j], k(kChannelOffset[c][j]));
    v.r.push_back(at(q));
  }
  return v;
}

/// 4-D noise, noise(point, float) and its kin: the fourth axis w is a quintic
/// blend between two 3-D noises, one per integer step of w, each at its own
/// offset in noise space (256 times a cellnoise of the step, one per axis),
/// so that the noise is C2 in all four coordinates and lies in the 3-D
/// noise's range; a uniform w (a frame's time) costs two 3-D lookups. It is
/// made of the tape's operations, so every domain's bound is the
/// composition's; the final clamp to the 3-D range changes no value (the
/// blend is convex) but keeps range bounds from widening past it. cellnoise
/// shifts the 3-D cell by whole numbers drawn from the step, so it stays
/// constant on each unit cell of the four coordinates. pnoise's period along
/// w (rounded to an integer >= 1, as the others) wraps the step.
Reg Lowerer::noise4_at(BuiltinId id, const std::vector<Reg>& q, std::uint32_t imm, double pw) {
  Reg fw = op(Op::kFloor, q[3]);
  auto step_offset = [&](Reg step, int axis) { return op(Op::kCellnoise2, step, k(0.5 + axis)); };
  if (id == BuiltinId::kCellnoise) {
    std::vector<Reg> s(3);
    for (int j = 0; j < 3; ++j)
      s[j] = op(Op::kAdd, q[j], op(Op::kFloor, op(Op::kMul, step_offset(fw, j), k(65536.0))));
    return noise_at(id, s, imm);
  }
  Reg steps[2] = {fw, op(Op::kAdd, fw, k(1.0))};
  if (id == BuiltinId::kPnoise) {
    pw = std::isfinite(pw) && pw >= 1.0 ? std::min(std::round(pw), 0x1p60) : 1.0;
    for (Reg& s : steps) s = op(Op::kMod, s, k(pw));
  }
  Reg n[2];
  for (int i = 0; i < 2; ++i) {
    std::vector<Reg> s(3);
    for (int j = 0; j < 3; ++j)
      s[j] = op(Op::kAdd, q[j], op(Op::kMul, step_offset(steps[i], j), k(256.0)));
    n[i] = noise_at(id, s, imm);
  }
  Reg t = op(Op::kSub, q[3], fw);
  Reg fade =
      op(Op::kMul, op(Op::kMul, op(Op::kMul, t, t), t),
         op(Op::kAdd, op(Op::kMul, t, op(Op::kSub, op(Op::kMul, t, k(6.0)), k(15.0))), k(10.0)));
  fade = op(Op::kClamp, fade, k(0.0), k(1.0));
  Reg blend = op(Op::kAdd, n[0], op(Op::kMul, fade, op(Op::kSub, n[1], n[0])));
  return op(Op::kClamp, blend, k(id == BuiltinId::kSnoise ? -1.0 : 0.0), k(1.0));
}

/// random(): cellnoise on a lattice of 2^20 cells per unit of the surface
/// parameters (u, v), so the value depends only on where the sample lies on
/// the surface: the same image whatever the threads, tiles or workers. Each
/// call site gets its own lattice offset, so two calls differ. Under ranges
/// it is cellnoise's bound over the cells the range covers (its full range
/// [0, 1] once that is many cells), and discontinuous.
Value Lowerer::random_call(const Expr& e, const std::vector<Value>&) {
  constexpr double kCells = 1048576.0;
  const double site = 0.5 + static_cast<double>(random_calls_++) * 7.0;
  Reg u = read(global(GlobalId::kU), e.loc)[0], v = read(global(GlobalId::kV), e.loc)[0];
  Reg x = op(Op::kMul, u, k(kCells)), y = op(Op::kMul, v, k(kCells));
  auto channel = [&](int c) {
    return op(Op::kCellnoise3, op(Op::kAdd, x, k(kChannelOffset[c][0])),
              op(Op::kAdd, y, k(kChannelOffset[c][1])), k(site + kChannelOffset[c][2]));
  };
  if (!lang::is_triple(e.type)) return scalar(channel(0));
  Value val;
  for (int c = 0; c < 3; ++c) val.r.push_back(channel(c));
  return val;
}

/// pnoise's periods (operands `from` on), which must be constants, as
/// immediates; returns the index of the first.
std::uint32_t Lowerer::noise_periods(const Expr& e, const std::vector<Value>& a, std::size_t from) {
  std::vector<double> per;
  for (std::size_t i = from; i < a.size(); ++i)
    for (Reg r : a[i].r) {
      if (!b_.is_constant(r)) throw LowerError{e.loc, "pnoise periods must be constants"};
      per.push_back(b_.constant_value(r));
    }
  std::uint32_t imm = b_.immediate(per.empty() ? 1.0 : per[0]);
  for (std::size_t i = 1; i < per.size(); ++i) b_.immediate(per[i]);
  return imm;
}

/// One noise value at a position of 1 to 3 coordinates.
Reg Lowerer::noise_at(BuiltinId id, const std::vector<Reg>& q, std::uint32_t imm) {
  static const Op kOps[4][3] = {{Op::kNoise1, Op::kNoise2, Op::kNoise3},
                                {Op::kSnoise1, Op::kSnoise2, Op::kSnoise3},
                                {Op::kPnoise1, Op::kPnoise2, Op::kPnoise3},
                                {Op::kCellnoise1, Op::kCellnoise2, Op::kCellnoise3}};
  int row = id == BuiltinId::kNoise    ? 0
            : id == BuiltinId::kSnoise ? 1
            : id == BuiltinId::kPnoise ? 2
                                       : 3;
  std::size_t d = q.size();
  return op(kOps[row][d - 1], q[0], d > 1 ? q[1] : tape::kNoReg, d > 2 ? q[2] : tape::kNoReg, imm);
}

}  // namespace relief::shading::detail
