// A thin RAII layer over SQLite for the coordinator's store: one connection,
// prepared statements with positional binds, and IMMEDIATE transactions that
// roll back unless committed. Errors throw DbError (the HTTP layer turns any
// escaped exception into a 500, never a crash).
#pragma once

#include <cstdint>
#include <stdexcept>
#include <string>
#include <string_view>

struct sqlite3;
struct sqlite3_stmt;

namespace relief::coordinator {

struct DbError : std::runtime_error {
  explicit DbError(const std::string& what, int sqlite_code = 0)
      : std::runtime_error(what), code(sqlite_code) {}
  int code;  ///< SQLite's primary result code; 0 when not from SQLite
  /// The disk (or the store's size cap) is full, or writing to it failed:
  /// the coordinator goes read-only rather than failing every call.
  bool storage_failed() const;
};

class Db;

/// One prepared statement. bind() indices are 1-based (SQLite's); col()
/// indices 0-based. step() returns true while there is a row.
class Stmt {
 public:
  Stmt(Db& db, std::string_view sql);
  ~Stmt();
  Stmt(const Stmt&) = delete;
  Stmt& operator=(const Stmt&) = delete;

  Stmt& bind(int i, std::int64_t v);
  Stmt& bind(int i, int v) { return bind(i, static_cast<std::int64_t>(v)); }
  Stmt& bind(int i, double v);
  Stmt& bind(int i, std::string_view text);
  Stmt& bind(int i, const char* text) { return bind(i, std::string_view(text)); }
  Stmt& bind(int i, const std::string& text) { return bind(i, std::string_view(text)); }
  Stmt& bind_blob(int i, std::string_view bytes);
  Stmt& bind_null(int i);

  bool step();
  /// Runs a statement that returns no rows.
  void run();
  void reset();

  std::int64_t i64(int c) const;
  int i32(int c) const { return static_cast<int>(i64(c)); }
  double f64(int c) const;
  std::string text(int c) const;
  std::string blob(int c) const;
  bool is_null(int c) const;

 private:
  Db& db_;
  sqlite3_stmt* st_ = nullptr;
};

class Db {
 public:
  explicit Db(const std::string& path);
  ~Db();
  Db(const Db&) = delete;
  Db& operator=(const Db&) = delete;

  void exec(const std::string& sql);
  std::int64_t changes() const;
  sqlite3* handle() { return db_; }
  [[noreturn]] void fail(const std::string& what) const;

 private:
  sqlite3* db_ = nullptr;
};

/// BEGIN IMMEDIATE ... COMMIT; rolls back in the destructor unless commit()
/// ran, so an exception anywhere leaves nothing half-written.
class Txn {
 public:
  explicit Txn(Db& db);
  ~Txn();
  Txn(const Txn&) = delete;
  Txn& operator=(const Txn&) = delete;
  void commit();

 private:
  Db& db_;
  bool done_ = false;
};

}  // namespace relief::coordinator
