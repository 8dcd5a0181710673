// The SQLite wrappers: opening with the durability settings, the statement cache, transactions.
#include "sqlite.hpp"

#include <memory>

namespace pitlane::storage::detail {

Error sqlite_error(sqlite3* db, std::string_view what) {
  std::string message(what);
  if (db) {
    message += ": ";
    message += sqlite3_errmsg(db);
    message += " (sqlite " + std::to_string(sqlite3_extended_errcode(db)) + ")";
  }
  return Error{ErrorCode::database, std::move(message), 0};
}

Statement::~Statement() {
  if (stmt_) {
    sqlite3_reset(stmt_);
    sqlite3_clear_bindings(stmt_);
  }
}

Statement& Statement::bind(int i, std::int64_t value) {
  sqlite3_bind_int64(stmt_, i, value);
  return *this;
}
Statement& Statement::bind(int i, double value) {
  sqlite3_bind_double(stmt_, i, value);
  return *this;
}
Statement& Statement::bind(int i, std::string_view text) {
  // SQLITE_TRANSIENT: SQLite copies, so temporaries may be bound.
  sqlite3_bind_text64(stmt_, i, text.data(), text.size(), SQLITE_TRANSIENT, SQLITE_UTF8);
  return *this;
}
Statement& Statement::bind_unowned(int i, std::string_view text) {
  sqlite3_bind_text64(stmt_, i, text.data(), text.size(), SQLITE_STATIC, SQLITE_UTF8);
  return *this;
}
Statement& Statement::bind(int i, std::optional<std::int64_t> value) {
  if (value) return bind(i, *value);
  return bind_null(i);
}
Statement& Statement::bind_null(int i) {
  sqlite3_bind_null(stmt_, i);
  return *this;
}
Statement& Statement::bind_blob(int i, std::string_view bytes) {
  if (bytes.empty()) return bind_null(i);
  sqlite3_bind_blob64(stmt_, i, bytes.data(), bytes.size(), SQLITE_TRANSIENT);
  return *this;
}

int Statement::step() { return sqlite3_step(stmt_); }

Result<void> Statement::run() {
  int rc;
  while ((rc = sqlite3_step(stmt_)) == SQLITE_ROW) {
  }
  if (rc != SQLITE_DONE) return std::unexpected(sqlite_error(connection_->handle(), "statement failed"));
  return {};
}

std::string Statement::text(int column) const {
  const auto* p = reinterpret_cast<const char*>(sqlite3_column_text(stmt_, column));
  const int n = sqlite3_column_bytes(stmt_, column);
  return p ? std::string(p, static_cast<size_t>(n)) : std::string();
}

std::string Statement::blob(int column) const {
  const auto* p = static_cast<const char*>(sqlite3_column_blob(stmt_, column));
  const int n = sqlite3_column_bytes(stmt_, column);
  return p ? std::string(p, static_cast<size_t>(n)) : std::string();
}

std::optional<std::int64_t> Statement::optional_integer(int column) const {
  if (is_null(column)) return std::nullopt;
  return integer(column);
}

Result<std::unique_ptr<Connection>> Connection::open(const std::string& path, int busy_timeout_ms) {
  sqlite3* db = nullptr;
  // NOMUTEX: each connection is used by one thread at a time (the pool guarantees it).
  const int flags = SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_NOMUTEX;
  if (sqlite3_open_v2(path.c_str(), &db, flags, nullptr) != SQLITE_OK) {
    Error e = sqlite_error(db, "cannot open the database '" + path + "'");
    sqlite3_close(db);
    return std::unexpected(e);
  }
  std::unique_ptr<Connection> c(new Connection(db));
  sqlite3_extended_result_codes(db, 1);
  sqlite3_busy_timeout(db, busy_timeout_ms);
  // WAL: readers never block the writer; synchronous=FULL: a commit is on disk when it returns
  // (a pit laptop loses power); foreign keys are per connection and off by default in SQLite.
  for (const char* pragma : {"PRAGMA journal_mode = WAL", "PRAGMA synchronous = FULL", "PRAGMA foreign_keys = ON"}) {
    if (auto r = c->run(pragma); !r) return std::unexpected(r.error());
  }
  // No checkpoint inside a commit: SQLite's automatic one (every 1000 pages of log) runs in the
  // committing thread and waits for an fsync of the database file, and every run queued behind
  // that commit waited with it. Database's checkpointer thread checkpoints instead (and the last
  // connection to close checkpoints whatever is left).
  sqlite3_wal_autocheckpoint(db, 0);
  // journal_mode reports what it got: a file system without shared memory stays in DELETE mode.
  auto mode = c->prepare("PRAGMA journal_mode");
  if (!mode) return std::unexpected(mode.error());
  if (mode->step() != SQLITE_ROW || mode->text(0) != "wal")
    return std::unexpected(Error{ErrorCode::database, "the database '" + path + "' cannot use write-ahead logging", 0});
  return c;
}

Connection::~Connection() {
  for (auto& [sql, stmt] : cache_) sqlite3_finalize(stmt);
  sqlite3_close_v2(db_);
}

Result<Statement> Connection::prepare(const char* sql) {
  auto it = cache_.find(sql);
  if (it == cache_.end()) {
    sqlite3_stmt* stmt = nullptr;
    if (sqlite3_prepare_v3(db_, sql, -1, SQLITE_PREPARE_PERSISTENT, &stmt, nullptr) != SQLITE_OK)
      return std::unexpected(sqlite_error(db_, "cannot prepare a statement"));
    it = cache_.emplace(sql, stmt).first;
  }
  return Statement(*this, it->second);
}

Result<void> Connection::run(const char* sql) {
  auto s = prepare(sql);
  if (!s) return std::unexpected(s.error());
  return s->run();
}

Result<void> Connection::run_script(std::string_view sql) {
  const char* p = sql.data();
  const char* end = sql.data() + sql.size();
  while (p < end) {
    sqlite3_stmt* stmt = nullptr;
    const char* tail = nullptr;
    if (sqlite3_prepare_v2(db_, p, static_cast<int>(end - p), &stmt, &tail) != SQLITE_OK)
      return std::unexpected(sqlite_error(db_, "cannot prepare a migration statement"));
    if (stmt) {  // null for whitespace or a comment at the end
      int rc;
      while ((rc = sqlite3_step(stmt)) == SQLITE_ROW) {
      }
      sqlite3_finalize(stmt);
      if (rc != SQLITE_DONE) return std::unexpected(sqlite_error(db_, "a migration statement failed"));
    }
    p = tail;
  }
  return {};
}

Result<Transaction> Transaction::begin(Connection& connection, Mode mode) {
  // IMMEDIATE takes the write lock at once: a deferred transaction that later writes can fail
  // with SQLITE_BUSY without the busy handler being able to help.
  auto r = connection.run(mode == Mode::write ? "BEGIN IMMEDIATE" : "BEGIN DEFERRED");
  if (!r) return std::unexpected(r.error());
  return Transaction(connection);
}

Transaction::~Transaction() {
  if (open_) (void)connection_->run("ROLLBACK");
}

Result<void> Transaction::commit() {
  auto r = connection_->run("COMMIT");
  if (r) open_ = false;  // a failed COMMIT (deferred foreign keys) leaves the transaction open
  return r;
}

}  // namespace pitlane::storage::detail
