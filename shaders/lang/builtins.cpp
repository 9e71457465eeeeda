// The built-in table. Each overload is written as a compact signature string,
// expanded once at first use:
//   "float(float,float)"      result(params)
//   "output T"                 an output parameter, "[T]" an optional trailing one,
//   "T..."                     a variadic tail: one or more T
//   "space" / "basis"          a string naming a coordinate space / spline basis
//   "T[]"                      a whole array of T, any length
// Generic markers expand to one overload per type (the same type everywhere
// the marker occurs in the signature):
//   @ float point vector normal color     # point vector normal
//   $ point vector normal color           % point vector color
#include "shaders/lang/builtins.h"

#include <array>
#include <cstdlib>
#include <initializer_list>
#include <stdexcept>

namespace relief::lang {
namespace {

struct Entry {
  BuiltinId id;
  std::string_view name;
  std::uint32_t flags;
  std::initializer_list<std::string_view> signatures;
};

constexpr std::uint32_t P = kPure;
constexpr std::uint32_t PD = kPure | kDiscontinuous;

// The one table. Order must follow BuiltinId (checked at build time of the table).
const Entry kEntries[] = {
    {BuiltinId::kSqrt, "sqrt", P, {"float(float)"}},
    {BuiltinId::kInverseSqrt, "inversesqrt", P, {"float(float)"}},
    {BuiltinId::kPow, "pow", P, {"float(float,float)"}},
    {BuiltinId::kExp, "exp", P, {"float(float)"}},
    {BuiltinId::kLog, "log", P, {"float(float)", "float(float,float)"}},
    {BuiltinId::kSin, "sin", P, {"float(float)"}},
    {BuiltinId::kCos, "cos", P, {"float(float)"}},
    {BuiltinId::kTan, "tan", P, {"float(float)"}},
    {BuiltinId::kAsin, "asin", P, {"float(float)"}},
    {BuiltinId::kAcos, "acos", P, {"float(float)"}},
    {BuiltinId::kAtan, "atan", P, {"float(float)", "float(float,float)"}},
    {BuiltinId::kRadians, "radians", P, {"float(float)"}},
    {BuiltinId::kDegrees, "degrees", P, {"float(float)"}},
    {BuiltinId::kAbs, "abs", P, {"float(float)"}},
    {BuiltinId::kSign, "sign", PD, {"float(float)"}},
    {BuiltinId::kMin, "min", P, {"@(@,@...)"}},
    {BuiltinId::kMax, "max", P, {"@(@,@...)"}},
    {BuiltinId::kFloor, "floor", PD, {"float(float)"}},
    {BuiltinId::kCeil, "ceil", PD, {"float(float)"}},
    {BuiltinId::kRound, "round", PD, {"float(float)"}},
    {BuiltinId::kMod, "mod", PD, {"float(float,float)"}},
    {BuiltinId::kStep, "step", PD, {"float(float,float)"}},
    {BuiltinId::kSmoothstep, "smoothstep", P, {"float(float,float,float)"}},
    {BuiltinId::kFilterstep, "filterstep", P, {"float(float,float,[float])"}},
    {BuiltinId::kClamp, "clamp", P, {"@(@,@,@)"}},
    {BuiltinId::kMix, "mix", P, {"@(@,@,float)"}},
    {BuiltinId::kSpline,
     "spline",
     P,
     {"@(float,@,@,@,@...)", "@(basis,float,@,@,@,@...)", "@(float,@[])", "@(basis,float,@[])"}},
    {BuiltinId::kXcomp, "xcomp", P, {"float(#)"}},
    {BuiltinId::kYcomp, "ycomp", P, {"float(#)"}},
    {BuiltinId::kZcomp, "zcomp", P, {"float(#)"}},
    {BuiltinId::kComp, "comp", P, {"float($,float)"}},
    {BuiltinId::kSetxcomp, "setxcomp", 0, {"void(output #,float)"}},
    {BuiltinId::kSetycomp, "setycomp", 0, {"void(output #,float)"}},
    {BuiltinId::kSetzcomp, "setzcomp", 0, {"void(output #,float)"}},
    {BuiltinId::kSetcomp, "setcomp", 0, {"void(output $,float,float)"}},
    {BuiltinId::kDot, "dot", P, {"float(vector,vector)"}},
    {BuiltinId::kCross, "cross", P, {"vector(vector,vector)"}},
    {BuiltinId::kLength, "length", P, {"float(vector)"}},
    {BuiltinId::kNormalize, "normalize", P, {"#(#)"}},
    {BuiltinId::kDistance, "distance", P, {"float(point,point)"}},
    {BuiltinId::kFaceforward, "faceforward", P, {"#(#,vector,[vector])"}},
    {BuiltinId::kReflect, "reflect", P, {"vector(vector,vector)"}},
    {BuiltinId::kRefract, "refract", P, {"vector(vector,vector,float)"}},
    {BuiltinId::kPtlined, "ptlined", P, {"float(point,point,point)"}},
    {BuiltinId::kTransform, "transform", P, {"#(space,#)", "#(space,space,#)"}},
    {BuiltinId::kVtransform,
     "vtransform",
     P,
     {"vector(space,vector)", "vector(space,space,vector)"}},
    {BuiltinId::kNtransform,
     "ntransform",
     P,
     {"normal(space,normal)", "normal(space,space,normal)"}},
    {BuiltinId::kDu, "Du", P | kDerivative, {"@(@)"}},
    {BuiltinId::kDv, "Dv", P | kDerivative, {"@(@)"}},
    {BuiltinId::kDeriv, "Deriv", P | kDerivative, {"@(@,float)"}},
    {BuiltinId::kArea, "area", P | kDerivative, {"float(point)"}},
    {BuiltinId::kCalculatenormal, "calculatenormal", P | kDerivative, {"normal(point)"}},
    {BuiltinId::kNoise,
     "noise",
     P | kNoise,
     {"float(float)", "float(float,float)", "float(point)", "float(point,float)", "%(float)",
      "%(float,float)", "%(point)", "%(point,float)"}},
    {BuiltinId::kSnoise,
     "snoise",
     P | kNoise,
     {"float(float)", "float(float,float)", "float(point)", "float(point,float)", "%(float)",
      "%(float,float)", "%(point)", "%(point,float)"}},
    {BuiltinId::kPnoise,
     "pnoise",
     P | kNoise,
     {"float(float,float)", "float(float,float,float,float)", "float(point,point)",
      "float(point,float,point,float)", "%(float,float)", "%(float,float,float,float)",
      "%(point,point)", "%(point,float,point,float)"}},
    {BuiltinId::kCellnoise,
     "cellnoise",
     PD | kNoise,
     {"float(float)", "float(float,float)", "float(point)", "float(point,float)", "%(float)",
      "%(float,float)", "%(point)", "%(point,float)"}},
    {BuiltinId::kAmbient, "ambient", P | kSurfaceOnly, {"color()"}},
    {BuiltinId::kDiffuse, "diffuse", P | kSurfaceOnly, {"color(normal)"}},
    {BuiltinId::kSpecular, "specular", P | kSurfaceOnly, {"color(normal,vector,float)"}},
    {BuiltinId::kPhong, "phong", P | kSurfaceOnly, {"color(normal,vector,float)"}},
    // s and t default to the globals; texture(name[channel], ...) arrives
    // with its channel as a trailing "firstchannel" option (the parser).
    {BuiltinId::kTexture,
     "texture",
     P,
     {"float(string,[options...])", "float(string,float,float,[options...])",
      "color(string,[options...])", "color(string,float,float,[options...])"}},
    {BuiltinId::kCtransform,
     "ctransform",
     P,
     {"color(string,color)", "color(string,string,color)"}},
    // Not pure: two calls give different values (at the same point, too).
    {BuiltinId::kRandom, "random", kDiscontinuous | kNoise, {"float()", "%()"}},
    {BuiltinId::kArraylength, "arraylength", P, {"float(@[])", "float(string[])"}},
    {BuiltinId::kRotate, "rotate", P, {"point(point,float,point,point)"}},
    // Queries answered at compile time: 1 and the output set, or 0 and the
    // output left alone (docs/shading-language.md).
    {BuiltinId::kAttribute,
     "attribute",
     0,
     {"float(string,output @)", "float(string,output string)"}},
    {BuiltinId::kTextureinfo,
     "textureinfo",
     0,
     {"float(string,string,output @)", "float(string,string,output string)"}},
};

[[noreturn]] void bad(std::string_view sig) {
  throw std::logic_error("malformed built-in signature: " + std::string(sig));
}

std::vector<Type> marker_types(char marker) {
  switch (marker) {
    case '@':
      return {Type::kFloat, Type::kPoint, Type::kVector, Type::kNormal, Type::kColor};
    case '#':
      return {Type::kPoint, Type::kVector, Type::kNormal};
    case '$':
      return {Type::kPoint, Type::kVector, Type::kNormal, Type::kColor};
    case '%':
      return {Type::kPoint, Type::kVector, Type::kColor};
    default:
      return {};
  }
}

Type parse_type(std::string_view word, std::string_view sig, ParamClass& cls) {
  if (word == "float") return Type::kFloat;
  if (word == "point") return Type::kPoint;
  if (word == "vector") return Type::kVector;
  if (word == "normal") return Type::kNormal;
  if (word == "color") return Type::kColor;
  if (word == "string") return Type::kString;
  if (word == "void") return Type::kVoid;
  if (word == "space") {
    cls = ParamClass::kSpace;
    return Type::kString;
  }
  if (word == "basis") {
    cls = ParamClass::kBasis;
    return Type::kString;
  }
  if (word == "options") {
    cls = ParamClass::kOptions;
    return Type::kString;
  }
  bad(sig);
}

// Parses a signature with no generic markers left.
BuiltinOverload parse_signature(std::string_view sig) {
  BuiltinOverload o;
  std::size_t open = sig.find('(');
  if (open == std::string_view::npos || sig.back() != ')') bad(sig);
  ParamClass ignored = ParamClass::kValue;
  o.result = parse_type(sig.substr(0, open), sig, ignored);
  o.variadic = false;
  std::string_view list = sig.substr(open + 1, sig.size() - open - 2);
  std::size_t optional_from = std::string_view::npos;
  while (!list.empty()) {
    std::size_t comma = list.find(',');
    std::string_view item = list.substr(0, comma);
    list = comma == std::string_view::npos ? std::string_view{} : list.substr(comma + 1);
    BuiltinParam p;
    if (item.size() > 2 && item.front() == '[' && item.back() == ']') {
      item = item.substr(1, item.size() - 2);
      if (optional_from == std::string_view::npos) optional_from = o.params.size();
    } else if (optional_from != std::string_view::npos) {
      bad(sig);  // a required parameter after an optional one
    }
    if (item.size() > 3 && item.substr(item.size() - 3) == "...") {
      item.remove_suffix(3);
      if (!list.empty()) bad(sig);
      o.variadic = true;
    }
    if (item.substr(0, 7) == "output ") {
      item.remove_prefix(7);
      p.cls = ParamClass::kOutput;
    }
    bool array = item.size() > 2 && item.substr(item.size() - 2) == "[]";
    if (array) item.remove_suffix(2);
    p.type = parse_type(item, sig, p.cls);
    if (array) p.cls = ParamClass::kArray;
    o.params.push_back(p);
  }
  o.min_args = optional_from == std::string_view::npos ? o.params.size() : optional_from;
  return o;
}

void expand(std::string sig, std::vector<BuiltinOverload>& out) {
  for (char marker : {'@', '#', '$', '%'}) {
    if (sig.find(marker) == std::string::npos) continue;
    for (Type t : marker_types(marker)) {
      std::string s;
      for (char c : sig) s += c == marker ? std::string(type_name(t)) : std::string(1, c);
      expand(s, out);
    }
    return;
  }
  out.push_back(parse_signature(sig));
}

std::vector<Builtin> build_table() {
  std::vector<Builtin> table;
  for (const Entry& e : kEntries) {
    if (static_cast<std::size_t>(e.id) != table.size()) {
      throw std::logic_error("built-in table out of BuiltinId order at " + std::string(e.name));
    }
    Builtin b{e.id, e.name, e.flags, {}};
    for (std::string_view sig : e.signatures) expand(std::string(sig), b.overloads);
    table.push_back(std::move(b));
  }
  if (table.size() != static_cast<std::size_t>(BuiltinId::kCount)) {
    throw std::logic_error("built-in table is missing entries");
  }
  return table;
}

const std::vector<Builtin>& table() {
  static const std::vector<Builtin> kTable = build_table();
  return kTable;
}

constexpr std::array<std::string_view, 5> kSpaces = {"current", "object", "shader", "world",
                                                     "camera"};
constexpr std::array<std::string_view, 3> kColorSpaces = {"rgb", "hsv", "hsl"};
constexpr std::array<std::string_view, 14> kTextureOptions = {
    "blur", "sblur", "tblur", "width", "swidth",  "twidth",       "filter",
    "fill", "wrap",  "swrap", "twrap", "samples", "firstchannel", "lerp"};
constexpr std::array<std::string_view, 5> kBases = {"catmull-rom", "linear", "bspline", "bezier",
                                                    "hermite"};

}  // namespace

std::string BuiltinOverload::signature(std::string_view name) const {
  std::string s = std::string(type_name(result)) + " " + std::string(name) + "(";
  for (std::size_t i = 0; i < params.size(); ++i) {
    if (i) s += ", ";
    const BuiltinParam& p = params[i];
    bool optional = i >= min_args;
    if (optional) s += "[";
    if (p.cls == ParamClass::kOutput) s += "output ";
    if (p.cls == ParamClass::kSpace) {
      s += "string space";
    } else if (p.cls == ParamClass::kBasis) {
      s += "string basis";
    } else if (p.cls == ParamClass::kOptions) {
      s += "\"option\", value";
    } else if (p.cls == ParamClass::kArray) {
      s += std::string(type_name(p.type)) + "[]";
    } else {
      s += type_name(p.type);
    }
    if (optional) s += "]";
    if (variadic && i + 1 == params.size()) s += "...";
  }
  return s + ")";
}

std::span<const Builtin> all_builtins() { return table(); }

const Builtin& builtin(BuiltinId id) { return table().at(static_cast<std::size_t>(id)); }

const Builtin* find_builtin(std::string_view name) {
  for (const Builtin& b : table()) {
    if (b.name == name) return &b;
  }
  return nullptr;
}

std::span<const std::string_view> coordinate_spaces() { return kSpaces; }
std::span<const std::string_view> color_spaces() { return kColorSpaces; }
std::span<const std::string_view> spline_bases() { return kBases; }
std::span<const std::string_view> texture_options() { return kTextureOptions; }
bool texture_option_is_string(std::string_view name) {
  return name == "filter" || name == "wrap" || name == "swrap" || name == "twrap";
}

}  // namespace relief::lang
