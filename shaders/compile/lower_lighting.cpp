// Lowering of lights (see lowerer.h): the illuminance loop of surface
// shaders, unrolled over the scene's lights; illuminate and solar in light
// shaders; and the lighting built-ins ambient, diffuse, specular and phong.
#include "shaders/compile/lowerer.h"

namespace relief::shading::detail {

/// Light i's inputs: L (from the surface point to the light) and Cl (its
/// colour, shadowed), component by component.
void Lowerer::light_inputs(int light, Value& L, Value& Cl) {
  for (int c = 0; c < 3; ++c) {
    L.r.push_back(input("L" + std::to_string(light), c));
    Cl.r.push_back(input("Cl" + std::to_string(light), c));
  }
}

/// The body once per light, with L and Cl bound; with an axis and angle,
/// only where L lies inside the cone.
void Lowerer::illuminance(const Stmt& s) {
  for (int i = 0; i < opt_.lights; ++i) {
    Value L, Cl;
    light_inputs(i, L, Cl);
    write(s.light_L, L);
    write(s.light_Cl, Cl);
    Reg cond = k(1.0);
    if (s.axis && s.angle) {
      Value axis = expr(*s.axis);
      Reg ang = expr(*s.angle)[0];
      Reg cosang = op(Op::kCos, ang);
      Reg d = dot(normalize(L), normalize(axis));
      cond = op(Op::kLe, cosang, d);
    }
    branch(
        cond, [&] { stmt(*s.body); }, [] {});
    env_.erase(s.light_L);
    env_.erase(s.light_Cl);
  }
}

/// L runs from the light to the surface point: Ps - from for illuminate, the
/// axis for solar.
void Lowerer::illuminate_or_solar(const Stmt& s) {
  Value L;
  if (s.kind == StmtKind::kIlluminate) {
    L = map2(Op::kSub, read(global(GlobalId::kPs), s.loc), expr(*s.position));
  } else {
    L = s.axis ? expr(*s.axis) : triple(k(0.0), k(0.0), k(1.0));
  }
  if (const Symbol* ls = program_global(GlobalId::kL)) write(ls, L);
  if (s.body) stmt(*s.body);
}

/// ambient(), or the sum over the lights in front of the surface of Cl
/// times the weight of diffuse, specular or phong.
Value Lowerer::lighting(const Expr& e, const std::vector<Value>& a) {
  Value sum = broadcast(k(0.0));
  if (e.builtin == BuiltinId::kAmbient) {
    return triple(input("ambient", 0), input("ambient", 1), input("ambient", 2));
  }
  for (int i = 0; i < opt_.lights; ++i) {
    Value L, Cl;
    light_inputs(i, L, Cl);
    Value nl = normalize(L);
    Value n = normalize(a[0]);
    Reg w = light_weight(e.builtin, nl, n, a);
    // Lights behind the surface do not contribute.
    Reg front = op(Op::kLt, k(0.0), dot(nl, n));
    w = op(Op::kSelect, front, w, k(0.0));
    sum = map2(Op::kAdd, sum, scale(Cl, w));
  }
  return sum;
}

/// One light's weight, given the normalized L and N.
Reg Lowerer::light_weight(BuiltinId id, const Value& nl, const Value& n,
                          const std::vector<Value>& a) {
  if (id == BuiltinId::kDiffuse) return op(Op::kMax, k(0.0), dot(nl, n));
  if (id == BuiltinId::kSpecular) {
    // Blinn: (N.H)^(1/roughness), H = normalize(L + V).
    Value h = normalize(map2(Op::kAdd, nl, normalize(a[1])));
    Reg nh = op(Op::kMax, k(0.0), dot(n, h));
    return op(Op::kPow, nh, op(Op::kDiv, k(1.0), a[2][0]));
  }
  // Phong: (R.V)^size, R = reflect(-L, N).
  Value ml = map1(Op::kNeg, nl);
  Reg d = dot(ml, n);
  Value r = map2(Op::kSub, ml, scale(n, op(Op::kAdd, d, d)));
  Reg rv = op(Op::kMax, k(0.0), dot(r, normalize(a[1])));
  return op(Op::kPow, rv, a[2][0]);
}

}  // namespace relief::shading::detail
