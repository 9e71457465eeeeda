// `relief shader check|eval|bounds`: compile a shader file and evaluate it at
// a point or over a cell of a base surface.
#pragma once

#include <iosfwd>
#include <map>
#include <string>
#include <vector>

namespace relief::cli {

struct ShaderToolOptions {
  std::string file;
  std::vector<std::string> include_dirs;  ///< *.h files there may be #included
  std::vector<std::string> params;        ///< NAME=VALUE
  std::string shape = "patch";
  double radius = 1.0, zmin = -1.0, zmax = 1.0, height = 0.0, thetamax = 360.0;
  std::string u = "0.5", v = "0.5";  ///< eval: a value; bounds: U0:U1
  std::string domain = "reduced-affine";
  bool json = false;
};

/// Each returns the process exit status: 0 ok, 1 shader errors, 2 usage.
int shader_check(const ShaderToolOptions& o, std::ostream& out, std::ostream& err);
int shader_eval(const ShaderToolOptions& o, std::ostream& out, std::ostream& err);
int shader_bounds(const ShaderToolOptions& o, std::ostream& out, std::ostream& err);

}  // namespace relief::cli
