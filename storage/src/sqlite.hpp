// Thin RAII over the SQLite C API: connections with a prepared-statement cache, bound statements,
// transactions. Private to storage/.
#pragma once

#include <sqlite3.h>

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <unordered_map>

#include "pitlane/storage/database.hpp"

namespace pitlane::storage::detail {

Error sqlite_error(sqlite3* db, std::string_view what);

class Connection;

// A cached prepared statement in use; resets and clears its bindings when it goes out of scope so
// the next user of the connection finds it clean. Parameters are 1-based, as in SQLite.
class Statement {
 public:
  Statement(Connection& connection, sqlite3_stmt* stmt) : connection_(&connection), stmt_(stmt) {}
  Statement(Statement&& other) noexcept : connection_(other.connection_), stmt_(other.stmt_) { other.stmt_ = nullptr; }
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;
  ~Statement();

  Statement& bind(int i, std::int64_t value);
  Statement& bind(int i, int value) { return bind(i, static_cast<std::int64_t>(value)); }
  Statement& bind(int i, double value);
  Statement& bind(int i, std::string_view text);
  Statement& bind(int i, const std::string& text) { return bind(i, std::string_view(text)); }
  Statement& bind(int i, const char* text) { return bind(i, std::string_view(text)); }
  // Not copied (SQLITE_STATIC): `text` must stay as it is until the statement is reset.
  Statement& bind_unowned(int i, std::string_view text);
  Statement& bind(int i, std::optional<std::int64_t> value);
  Statement& bind_null(int i);
  Statement& bind_blob(int i, std::string_view bytes);  // NULL when empty

  // SQLITE_ROW, SQLITE_DONE or an error code (the message is on the connection).
  int step();
  // Steps to completion; an error becomes a storage Error.
  Result<void> run();

  std::int64_t integer(int column) const { return sqlite3_column_int64(stmt_, column); }
  double real(int column) const { return sqlite3_column_double(stmt_, column); }
  std::string text(int column) const;
  std::string blob(int column) const;
  std::optional<std::int64_t> optional_integer(int column) const;
  bool is_null(int column) const { return sqlite3_column_type(stmt_, column) == SQLITE_NULL; }

 private:
  Connection* connection_;
  sqlite3_stmt* stmt_;
};

class Connection {
 public:
  static Result<std::unique_ptr<Connection>> open(const std::string& path, int busy_timeout_ms);
  ~Connection();
  Connection(const Connection&) = delete;
  Connection& operator=(const Connection&) = delete;

  // `sql` must be a string constant: the cache is keyed on its address, and SQL is never built
  // from values (they are bound).
  Result<Statement> prepare(const char* sql);
  // Runs a constant script of several statements (migrations), each prepared in turn.
  Result<void> run_script(std::string_view sql);
  Result<void> run(const char* sql);  // one constant statement without parameters

  sqlite3* handle() const { return db_; }
  int changes() const { return sqlite3_changes(db_); }

 private:
  explicit Connection(sqlite3* db) : db_(db) {}
  sqlite3* db_;
  std::unordered_map<const char*, sqlite3_stmt*> cache_;
};

// BEGIN IMMEDIATE (or DEFERRED for reads) on construction, ROLLBACK unless commit() succeeded.
class Transaction {
 public:
  enum class Mode { read, write };
  static Result<Transaction> begin(Connection& connection, Mode mode);
  Transaction(Transaction&& other) noexcept : connection_(other.connection_), open_(other.open_) { other.open_ = false; }
  Transaction(const Transaction&) = delete;
  Transaction& operator=(const Transaction&) = delete;
  ~Transaction();
  Result<void> commit();

 private:
  explicit Transaction(Connection& connection) : connection_(&connection) {}
  Connection* connection_;
  bool open_ = true;
};

}  // namespace pitlane::storage::detail
