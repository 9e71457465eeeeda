// The abstract syntax tree of a shader program, before and after type checking.
//
// The tree is deliberately plain: one Expr struct and one Stmt struct, each with
// a kind tag and the fields that kind uses (listed below), owned through
// unique_ptr. The parser fills in syntax; the checker (checker.h) fills in
// `type`, resolves names and calls, and rewrites the tree into a canonical form
// that a lowering pass can translate without re-deriving any typing rule:
//
//  * every implicit conversion is an explicit kConvert node, so the operands of
//    + - * / % == != and of ?: have the same type as each other (except `.`
//    and `^`, whose operands are both triples, and && || !, whose operands are
//    scalars);
//  * tuples `(x, y, z)` and casts `point "space" (...)` become kConstruct;
//  * every call names its built-in (id + overload) or user function, and its
//    arguments are already converted to the parameter types;
//  * every variable reference points to its Symbol.
//
// Expr fields by kind (all kinds: kind, loc, type, depth):
//   kNumber     number
//   kString     text (decoded contents)
//   kVariable   text (name), symbol
//   kUnary      unary_op, operands[0]            (-x: float/triple; !x: bool)
//   kIncDec     unary_op (kPreInc...kPostDec), operands[0] = kVariable (float)
//   kBinary     binary_op, operands[0..1]
//   kTernary    operands[0] = condition (scalar), [1] then, [2] else
//   kAssign     assign_op, operands[0] = kVariable target, [1] value. After
//               checking, value has the target's type; `x op= y` means
//               `x = x op y`.
//   kCall       text (name), operands = arguments; builtin + overload for a
//               built-in (function == nullptr), or function for a user call.
//               Output arguments (setxcomp, user `output` params) are
//               kVariable nodes.
//   kConstruct  target (triple type), space ("" = current), operands: 3 floats
//               (x, y, z), 1 float (all three components), or, with a space, 1
//               triple of the target type (taken as given in that space).
//   kConvert    target == type; operands[0] of another type. Conversions:
//               bool->float, float->triple (broadcast), bool->triple,
//               spatial triple -> spatial triple (tag only).
//   kTuple      parser only: (a, b, c); the checker turns it into kConstruct.
//   kCast       parser only: `type ["space"] expr`; the checker turns it into
//               kConstruct, kConvert, or the operand itself.
//   kIndex      operands[0] = kVariable naming an array, [1] = the index
//               (float); type = the element type. An element read, or (as
//               the target of kAssign / kIncDec / an output argument) written.
//   kArrayInit  `{a, b, c}`: operands = the elements, each converted to the
//               element type; array_size = their count. Only as the
//               initializer of an array declaration or parameter default.
//
// An expression that names a whole array (a kVariable of an array symbol, a
// kArrayInit) has array_size >= 0 and type = the element type; the checker
// allows it only where an array is meant: indexed, as an array argument, as
// the value of an array assignment or initialization.
//
// Stmt fields by kind (all kinds: kind, loc):
//   kBlock        stmts
//   kDecl         decl_type, detail, declarators (each: name, loc, init or null,
//                 symbol). is_extern: `extern type name;` (names a global).
//   kExpr         expr
//   kIf           expr (condition), then_stmt, else_stmt (may be null)
//   kWhile        expr (condition), body
//   kFor          init (kDecl/kExpr stmt or null), expr (condition or null =
//                 true), step (or null), body
//   kBreak, kContinue
//   kReturn       expr (or null)
//   kIlluminance  category (string, "" if none), position, axis and angle (both
//                 null for the illuminance(P) form), body. Inside, L and Cl are
//                 readable (light_L, light_Cl symbols).
//   kIlluminate   position, axis, angle (axis/angle may be null), body
//   kSolar        axis, angle (both may be null), body
//   kEmpty        a lone ';'
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "shaders/lang/builtins.h"
#include "shaders/lang/globals.h"
#include "shaders/lang/source.h"
#include "shaders/lang/types.h"

namespace relief::lang {

struct FunctionDecl;

enum class SymbolKind : std::uint8_t {
  kGlobal,     ///< a shader global (global), or L/Cl inside illuminance
  kConstant,   ///< PI (constant)
  kParam,      ///< a shader parameter (index = position in the parameter list)
  kFuncParam,  ///< a user function parameter (function, index); by reference
  kLocal,      ///< a local variable of the shader or of a user function (function)
};

/// A named value. Owned by Program::symbols; AST nodes point at it.
struct Symbol {
  SymbolKind kind = SymbolKind::kLocal;
  std::string name;
  Type type = Type::kError;
  Detail detail = Detail::kDefault;
  bool is_output = false;  ///< declared `output`
  bool writable = true;
  GlobalId global = GlobalId::kCount;  ///< for kGlobal
  double constant = 0.0;               ///< for kConstant
  int index = -1;                      ///< parameter position for kParam / kFuncParam
  /// -1: not an array; n > 0: an array of n elements of `type`; 0: a function
  /// parameter declared `type name[]`, which takes an array of any length.
  int array_size = -1;
  const FunctionDecl* function = nullptr;  ///< owner, for kFuncParam and function locals
  SourceLoc loc;                           ///< declaration (invalid for globals)
  std::uint32_t id = 0;                    ///< unique within a Program
};

enum class UnaryOp : std::uint8_t { kNeg, kNot, kPreInc, kPreDec, kPostInc, kPostDec };
enum class BinaryOp : std::uint8_t {
  kAdd,
  kSub,
  kMul,    ///< componentwise for triples
  kDiv,    ///< componentwise for triples
  kMod,    ///< floats only (fmod semantics of RSL mod())
  kDot,    ///< `.`: dot product of two triples, float result
  kCross,  ///< `^`: cross product of two spatial triples, vector result
  kEq,
  kNe,
  kLt,
  kLe,
  kGt,
  kGe,
  kAnd,
  kOr,
};
enum class AssignOp : std::uint8_t { kAssign, kAdd, kSub, kMul, kDiv };

std::string_view op_spelling(UnaryOp op);
std::string_view op_spelling(BinaryOp op);
std::string_view op_spelling(AssignOp op);
/// The binary operator a compound assignment applies (kAdd for +=); kAssign has none.
BinaryOp compound_op(AssignOp op);

enum class ExprKind : std::uint8_t {
  kNumber,
  kString,
  kVariable,
  kUnary,
  kIncDec,
  kBinary,
  kTernary,
  kAssign,
  kCall,
  kConstruct,
  kConvert,
  kTuple,
  kCast,
  kIndex,
  kArrayInit,
};

struct Expr;
using ExprPtr = std::unique_ptr<Expr>;

struct Expr {
  ExprKind kind = ExprKind::kNumber;
  SourceLoc loc;
  Type type = Type::kError;  ///< resolved by the checker
  int depth = 1;             ///< height of this subtree (bounded by Limits::max_expr_depth)

  double number = 0.0;
  std::string text;
  UnaryOp unary_op = UnaryOp::kNeg;
  BinaryOp binary_op = BinaryOp::kAdd;
  AssignOp assign_op = AssignOp::kAssign;
  std::vector<ExprPtr> operands;

  Symbol* symbol = nullptr;  ///< kVariable

  BuiltinId builtin = BuiltinId::kCount;  ///< kCall of a built-in
  int overload = -1;                      ///< index into builtin(builtin).overloads
  FunctionDecl* function = nullptr;       ///< kCall of a user function

  Type target = Type::kError;  ///< kConstruct / kConvert / kCast
  std::string space;           ///< kConstruct / kCast: coordinate or color space, "" = none
  bool has_space = false;      ///< kCast: a space string was written
  /// kConvert written as a cast (`vector(Cs)`): it may take a colour to a
  /// spatial triple and back, which no implicit conversion does.
  bool explicit_cast = false;
  /// A whole array (see the top of this file): its length (0: a function's
  /// `name[]` parameter, whose length each inlined call knows); -1 otherwise.
  int array_size = -1;
};

enum class StmtKind : std::uint8_t {
  kBlock,
  kDecl,
  kExpr,
  kIf,
  kWhile,
  kFor,
  kBreak,
  kContinue,
  kReturn,
  kIlluminance,
  kIlluminate,
  kSolar,
  kEmpty,
  kFunction,  ///< a nested function definition (RSL allows them in any block)
};

struct Stmt;
struct FunctionDecl;
using StmtPtr = std::unique_ptr<Stmt>;

struct Declarator {
  std::string name;
  SourceLoc loc;
  ExprPtr init;           ///< may be null
  bool is_array = false;  ///< `name[size]` or `name[]`
  ExprPtr array_size;     ///< the size expression (a constant); null for `name[]`
  Symbol* symbol = nullptr;
};

struct Stmt {
  StmtKind kind = StmtKind::kEmpty;
  SourceLoc loc;
  SourceLoc end_loc;  ///< kBlock: the closing '}'

  std::vector<StmtPtr> stmts;  ///< kBlock

  Type decl_type = Type::kError;  ///< kDecl
  Detail detail = Detail::kDefault;
  bool is_extern = false;
  std::vector<Declarator> declarators;

  ExprPtr expr;                  ///< kExpr, kReturn value, condition of kIf / kWhile / kFor
  StmtPtr then_stmt, else_stmt;  ///< kIf
  StmtPtr init;                  ///< kFor
  ExprPtr step;                  ///< kFor
  StmtPtr body;                  ///< loops, illuminance, illuminate, solar

  std::string category;           ///< kIlluminance
  ExprPtr position, axis, angle;  ///< kIlluminance, kIlluminate, kSolar
  std::vector<ExprPtr> args;      ///< parser only: the raw (...) of illuminance & co.
  Symbol* light_L = nullptr;      ///< kIlluminance: L inside the body
  Symbol* light_Cl = nullptr;     ///< kIlluminance: Cl inside the body

  FunctionDecl* function = nullptr;  ///< kFunction: the definition (owned by Program)
};

/// A parameter of a shader or user function.
struct ParamDecl {
  std::string name;
  SourceLoc loc;
  Type type = Type::kError;
  Detail detail = Detail::kDefault;
  bool is_output = false;
  bool is_array = false;  ///< `name[size]` or `name[]`
  ExprPtr array_size;     ///< the size expression (a constant); null for `name[]`
  /// Resolved by the checker: -1 not an array, n > 0, or 0 for a function's
  /// `name[]` (any length).
  int array_length = -1;
  ExprPtr default_value;  ///< required for shader parameters, absent for functions
  Symbol* symbol = nullptr;
};

/// A user function, inlined at each call by the lowering.
struct FunctionDecl {
  std::string name;
  SourceLoc loc;
  Type return_type = Type::kVoid;
  std::vector<ParamDecl> params;
  StmtPtr body;  ///< kBlock
  /// Defined inside another function's (or the shader's) body: visible only
  /// there, and its `extern` declarations may name the enclosing variables.
  bool nested = false;

  // Filled in by the checker.
  struct CallSite {
    FunctionDecl* callee;
    SourceLoc loc;
  };
  std::vector<CallSite> calls;  ///< user functions this one calls directly
  GlobalSet reads, writes;      ///< globals it touches directly
};

struct ShaderDecl {
  ShaderKind kind = ShaderKind::kDisplacement;
  std::string name;
  SourceLoc loc;
  std::vector<ParamDecl> params;
  StmtPtr body;  ///< kBlock

  // Filled in by the checker.
  std::vector<FunctionDecl::CallSite> calls;
  GlobalSet reads, writes;  ///< directly in the body
};

/// A parsed (and, after check(), checked) program: user functions in source
/// order and the one shader. Owns every Symbol.
struct Program {
  std::vector<std::unique_ptr<FunctionDecl>> functions;
  std::unique_ptr<ShaderDecl> shader;
  std::vector<std::unique_ptr<Symbol>> symbols;

  Symbol* new_symbol();
};

/// An S-expression rendering for tests and debugging, e.g.
/// "(+:point (var:point P) (convert:point (var:float Km)))". With
/// `with_types` false the ":type" suffixes are left out.
std::string dump(const Expr& e, bool with_types = true);
std::string dump(const Stmt& s, bool with_types = true);

}  // namespace relief::lang
