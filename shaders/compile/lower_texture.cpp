// Lowering of texture() (see lowerer.h): one Op::kTexture per channel read,
// each with a slot (the map the caller's resolver bound to the file name, the
// channel and the call's options). Options must be uniform: after the
// instance's parameters are folded, each is a constant.
#include <cmath>

#include "shaders/compile/lowerer.h"

namespace relief::shading::detail {

Value Lowerer::texture_call(const Expr& e, const std::vector<Value>& a) {
  const std::string& name = a[0].text;
  // texture(name, ...) or texture(name, s, t, ...): the options start at the
  // first string after the name.
  std::size_t opt0 = 1;
  Reg s = tape::kNoReg, t = tape::kNoReg;
  if (a.size() >= 3 && e.operands[1]->type != Type::kString) {
    s = a[1][0];
    t = a[2][0];
    opt0 = 3;
  } else {
    s = read(global(GlobalId::kS), e.loc)[0];
    t = read(global(GlobalId::kT), e.loc)[0];
  }
  texture::Slot slot;
  slot.name = name;
  std::string error;
  if (!name.empty() && opt_.textures && !opt_.textures(name, slot, error)) {
    throw LowerError{e.operands[0]->loc, "texture '" + name + "': " + error};
  }
  int first_channel = 0;
  auto constant = [&](std::size_t i, const std::string& option) {
    Reg r = a[i][0];
    if (!b_.is_constant(r)) {
      throw LowerError{e.operands[i]->loc,
                       "the texture option '" + option +
                           "' must be uniform (a constant once the parameters are set)"};
    }
    return b_.constant_value(r);
  };
  for (std::size_t i = opt0; i + 1 < a.size(); i += 2) {
    const std::string& option = e.operands[i]->text;
    auto wrap = [&](texture::Wrap& w) {
      if (!texture::parse_wrap(a[i + 1].text, w)) {
        throw LowerError{e.operands[i + 1]->loc, "unknown texture wrap mode '" + a[i + 1].text +
                                                     "'; expected periodic, black or clamp"};
      }
    };
    if (option == "blur") {
      slot.options.sblur = slot.options.tblur = constant(i + 1, option);
    } else if (option == "sblur") {
      slot.options.sblur = constant(i + 1, option);
    } else if (option == "tblur") {
      slot.options.tblur = constant(i + 1, option);
    } else if (option == "fill") {
      slot.options.fill = constant(i + 1, option);
    } else if (option == "wrap") {
      wrap(slot.options.swrap);
      slot.options.twrap = slot.options.swrap;
    } else if (option == "swrap") {
      wrap(slot.options.swrap);
    } else if (option == "twrap") {
      wrap(slot.options.twrap);
    } else if (option == "firstchannel") {
      double c = constant(i + 1, "channel");
      if (!(c >= 0.0 && c < 1024.0) || c != std::floor(c)) {
        throw LowerError{
            e.operands[i + 1]->loc,
            "a texture channel must be an integer in [0, 1024), not " + std::to_string(c)};
      }
      first_channel = static_cast<int>(c);
    }
    // width, swidth, twidth, filter, samples, lerp: accepted for
    // compatibility; the lookup has no derivative-sized footprint (see
    // docs/shading-language.md).
  }
  for (double b : {slot.options.sblur, slot.options.tblur}) {
    if (!(b >= 0.0) || !std::isfinite(b)) {
      throw LowerError{e.loc, "texture blur must be finite and >= 0"};
    }
  }
  const int n = e.type == Type::kColor ? 3 : 1;
  Value v;
  for (int c = 0; c < n; ++c) {
    if (name.empty()) {
      v.r.push_back(k(0.0));  // RSL: no texture reads 0
      continue;
    }
    texture::Slot sc = slot;
    sc.channel = first_channel + c;
    v.r.push_back(op(Op::kTexture, s, t, tape::kNoReg, b_.texture(std::move(sc))));
  }
  return v;
}

/// textureinfo(name, item, v): "channels" (a float) and "type" (a string,
/// "texture") of a texture the scene binds; 1 and v set. A name the scene
/// cannot bind (empty, missing, unreadable, or a check without textures), an
/// item not supported ("resolution" is a float[2], and arrays are not outputs
/// of built-ins; the matrices) or an output of the wrong type: 0, and v is
/// left alone.
Value Lowerer::textureinfo(const Expr& e, const std::vector<Value>& a) {
  const std::string& name = a[0].text;
  const std::string& item = a[1].text;
  const Type out = e.operands[2]->type;
  texture::Slot slot;
  std::string error;
  if (name.empty() || !opt_.textures || !opt_.textures(name, slot, error) || !slot.map)
    return scalar(k(0.0));
  if (item == "channels" && out == Type::kFloat) {
    assign(*e.operands[2], scalar(k(double(slot.map->channels()))));
    return scalar(k(1.0));
  }
  if (item == "type" && out == Type::kString) {
    Value v;
    v.text = "texture";
    assign(*e.operands[2], v);
    return scalar(k(1.0));
  }
  return scalar(k(0.0));
}

}  // namespace relief::shading::detail
