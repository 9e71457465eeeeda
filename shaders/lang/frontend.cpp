// compile_frontend: preprocess -> parse -> check -> ShaderInfo.
#include "shaders/lang/frontend.h"

#include <set>

#include "shaders/lang/checker.h"
#include "shaders/lang/parser.h"
#include "shaders/lang/preprocessor.h"

namespace relief::lang {

const ParamInfo* ShaderInfo::find_param(std::string_view param) const {
  for (const ParamInfo& p : params) {
    if (p.name == param) return &p;
  }
  return nullptr;
}

namespace {

ShaderInfo summarize(const Program& program) {
  const ShaderDecl& sh = *program.shader;
  ShaderInfo info;
  info.kind = sh.kind;
  info.name = sh.name;
  for (const ParamDecl& p : sh.params) {
    ParamInfo pi;
    pi.name = p.name;
    pi.type = p.type;
    pi.detail = p.detail;
    pi.is_output = p.is_output;
    pi.decl = &p;
    pi.symbol = p.symbol;
    pi.array_size = p.array_length;
    if (p.default_value && p.array_length >= 0) {
      if (p.default_value->kind == ExprKind::kArrayInit) {
        std::vector<ConstValue> elements;
        for (const ExprPtr& el : p.default_value->operands) {
          std::optional<ConstValue> c = fold_constant(*el);
          if (!c) break;
          elements.push_back(*c);
        }
        if (elements.size() == p.default_value->operands.size()) pi.default_elements = elements;
      }
    } else if (p.default_value) {
      pi.default_value = fold_constant(*p.default_value);
    }
    info.params.push_back(std::move(pi));
  }
  // Globals touched directly, plus through every function reachable from the
  // shader body (and from parameter defaults, which are checked as part of it).
  info.reads = sh.reads;
  info.writes = sh.writes;
  std::set<const FunctionDecl*> seen;
  std::vector<const FunctionDecl*> work;
  for (const FunctionDecl::CallSite& c : sh.calls) work.push_back(c.callee);
  while (!work.empty()) {
    const FunctionDecl* f = work.back();
    work.pop_back();
    if (!seen.insert(f).second) continue;
    info.reads |= f->reads;
    info.writes |= f->writes;
    for (const FunctionDecl::CallSite& c : f->calls) work.push_back(c.callee);
  }
  for (const auto& f : program.functions) {
    if (seen.count(f.get())) info.functions.push_back(f.get());
  }
  return info;
}

}  // namespace

std::optional<CheckedProgram> compile_frontend(std::string_view file_name, std::string_view source,
                                               const VirtualFiles& includes, Diagnostics& diags,
                                               const Limits& limits) {
  CheckedProgram result;
  std::size_t errors_before = diags.error_count();
  if (source.size() > limits.max_source_bytes) {
    // Keep only the first line, for the message's source line.
    std::uint32_t file = result.sources.add(std::string(file_name),
                                            source.substr(0, source.find('\n')).substr(0, 200));
    diags.error(result.sources, SourceLoc{file, 1, 1, 0},
                "source too large (" + std::to_string(source.size()) + " bytes, limit " +
                    std::to_string(limits.max_source_bytes) + ")");
    return std::nullopt;
  }
  std::uint32_t main_file = result.sources.add(std::string(file_name), source);
  std::vector<Token> tokens = preprocess(result.sources, main_file, includes, diags, limits);
  if (diags.saturated()) return std::nullopt;
  result.program = parse(tokens, result.sources, diags, limits);
  if (diags.error_count() != errors_before) return std::nullopt;
  if (!check(*result.program, result.sources, main_file, diags)) return std::nullopt;
  if (diags.error_count() != errors_before) return std::nullopt;
  result.info = summarize(*result.program);
  return result;
}

}  // namespace relief::lang
