// The repositories of the team database: connection pool, migrations, optimistic versioning, the
// group-committing run log, whole-database snapshot and replace.
#include "pitlane/storage/database.hpp"

#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <ctime>
#include <deque>
#include <atomic>
#include <mutex>
#include <thread>
#include <utility>

#include <zlib.h>

#include "run_journal.hpp"
#include "sqlite.hpp"

namespace pitlane::storage {

using detail::encode_run_record;
using detail::RunJournal;
using detail::Connection;
using detail::Statement;
using detail::Transaction;

std::string_view code_name(ErrorCode code) {
  switch (code) {
    case ErrorCode::not_found: return "not_found";
    case ErrorCode::conflict: return "conflict";
    case ErrorCode::in_use: return "in_use";
    case ErrorCode::invalid: return "invalid";
    case ErrorCode::database: return "database";
  }
  return "database";
}

std::string_view kind_name(RunKind kind) {
  switch (kind) {
    case RunKind::trim: return "trim";
    case RunKind::sweep: return "sweep";
    case RunKind::optimize: return "optimize";
    case RunKind::modes: return "modes";
    case RunKind::frf: return "frf";
    case RunKind::simulate: return "simulate";
    case RunKind::chatter: return "chatter";
  }
  return "trim";
}

std::optional<RunKind> kind_from_name(std::string_view name) {
  if (name == "trim") return RunKind::trim;
  if (name == "sweep") return RunKind::sweep;
  if (name == "optimize") return RunKind::optimize;
  if (name == "modes") return RunKind::modes;
  if (name == "frf") return RunKind::frf;
  if (name == "simulate") return RunKind::simulate;
  if (name == "chatter") return RunKind::chatter;
  return std::nullopt;
}

namespace {
std::string iso8601(std::chrono::system_clock::time_point now);
}

std::string now_iso8601() { return iso8601(std::chrono::system_clock::now()); }

std::string deflate_text(std::string_view text) {
  uLongf size = compressBound(static_cast<uLong>(text.size()));
  std::string out(size, '\0');
  if (compress2(reinterpret_cast<Bytef*>(out.data()), &size, reinterpret_cast<const Bytef*>(text.data()),
                static_cast<uLong>(text.size()), 6) != Z_OK)
    return {};
  out.resize(size);
  return out;
}

Result<std::string> inflate_text(std::string_view stream, std::size_t expected_bytes) {
  auto bad = [](const char* why) {
    return std::unexpected(Error{ErrorCode::invalid, std::string("a deflated result ") + why, 0});
  };
  if (expected_bytes > (std::size_t{1} << 31)) return bad("claims more than 2 GiB");
  std::string out(expected_bytes, '\0');
  z_stream z{};
  if (inflateInit(&z) != Z_OK) return bad("cannot be inflated (zlib)");
  z.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(stream.data()));
  z.avail_in = static_cast<uInt>(stream.size());
  z.next_out = reinterpret_cast<Bytef*>(out.data());
  z.avail_out = static_cast<uInt>(out.size());
  int rc = inflate(&z, Z_FINISH);
  if (rc == Z_BUF_ERROR && z.avail_out == 0) {
    // Full output: is there more than claimed?
    unsigned char probe;
    z.next_out = &probe;
    z.avail_out = 1;
    rc = inflate(&z, Z_FINISH);
    inflateEnd(&z);
    return rc == Z_STREAM_END && z.avail_out == 1 ? Result<std::string>(std::move(out))
                                                  : bad("is longer than its result_bytes");
  }
  const bool whole = rc == Z_STREAM_END && z.avail_out == 0 && z.avail_in == 0;
  const bool short_out = rc == Z_STREAM_END && z.avail_out != 0;
  inflateEnd(&z);
  if (whole) return out;
  if (short_out) return bad("is shorter than its result_bytes");
  return bad("is not a whole zlib stream");
}

namespace {
std::string iso8601(std::chrono::system_clock::time_point now) {
  const auto ms = std::chrono::duration_cast<std::chrono::milliseconds>(now.time_since_epoch()).count();
  const std::time_t secs = static_cast<std::time_t>(ms / 1000);
  // The date and time to the second, kept per thread for the second it names: gmtime_r and
  // snprintf once a second rather than for every run and access log line.
  thread_local std::time_t cached_secs = -1;
  thread_local char cached[64];
  if (ms < 0) {  // before 1970 (a retention age of a century): as it always was
    std::tm tm{};
    gmtime_r(&secs, &tm);
    char buf[64];
    std::snprintf(buf, sizeof buf, "%04d-%02d-%02dT%02d:%02d:%02d.%03dZ", tm.tm_year + 1900, tm.tm_mon + 1, tm.tm_mday,
                  tm.tm_hour, tm.tm_min, tm.tm_sec, static_cast<int>(ms % 1000));
    return buf;
  }
  if (secs != cached_secs) {
    std::tm tm{};
    gmtime_r(&secs, &tm);
    std::snprintf(cached, sizeof cached, "%04d-%02d-%02dT%02d:%02d:%02d.", tm.tm_year + 1900, tm.tm_mon + 1, tm.tm_mday,
                  tm.tm_hour, tm.tm_min, tm.tm_sec);
    cached_secs = secs;
  }
  const int milli = static_cast<int>(ms % 1000);
  std::string out(cached);
  out += static_cast<char>('0' + milli / 100);
  out += static_cast<char>('0' + milli / 10 % 10);
  out += static_cast<char>('0' + milli % 10);
  out += 'Z';
  return out;
}
}  // namespace

namespace {

Error not_found(std::string what, Id id) {
  return Error{ErrorCode::not_found, what + " " + std::to_string(id) + " does not exist", 0};
}

Error conflict(std::string what, Id id, std::int64_t expected, std::int64_t current) {
  return Error{ErrorCode::conflict,
               what + " " + std::to_string(id) + " is at version " + std::to_string(current) + ", not " +
                   std::to_string(expected) + ": it was changed since it was read",
               current};
}

// ---- SQL: constants only; every value is bound. ---------------------------------------------

constexpr char kUserVersion[] = "PRAGMA user_version";
constexpr char kSeedPending[] = "SELECT value = 'pending' FROM meta WHERE key = 'seed'";
constexpr char kSeedDone[] = "UPDATE meta SET value = 'done' WHERE key = 'seed'";
constexpr char kDeferForeignKeys[] = "PRAGMA defer_foreign_keys = ON";
constexpr char kForeignKeyCheck[] = "PRAGMA foreign_key_check";

constexpr char kListVehicles[] = "SELECT id, name, '', version, created_at, updated_at FROM vehicles ORDER BY id";
constexpr char kListVehiclesFull[] =
    "SELECT id, name, document, version, created_at, updated_at FROM vehicles ORDER BY id";
constexpr char kGetVehicle[] = "SELECT id, name, document, version, created_at, updated_at FROM vehicles WHERE id = ?1";
constexpr char kVehicleVersion[] = "SELECT version FROM vehicles WHERE id = ?1";
constexpr char kInsertVehicle[] =
    "INSERT INTO vehicles (name, document, version, created_at, updated_at) VALUES (?1, ?2, 1, ?3, ?3)";
constexpr char kUpdateVehicle[] =
    "UPDATE vehicles SET name = ?1, document = ?2, version = version + 1, updated_at = ?3 "
    "WHERE id = ?4 AND version = ?5";
constexpr char kDeleteVehicle[] = "DELETE FROM vehicles WHERE id = ?1";
constexpr char kCountSetupsOfVehicle[] = "SELECT COUNT(*) FROM setups WHERE vehicle_id = ?1";
constexpr char kImportVehicle[] =
    "INSERT INTO vehicles (id, name, document, version, created_at, updated_at) VALUES (?1, ?2, ?3, ?4, ?5, ?6)";

constexpr char kListSetups[] =
    "SELECT id, vehicle_id, parent_id, name, notes, author, values_json, version, created_at, updated_at "
    "FROM setups WHERE vehicle_id = ?1 ORDER BY id";
constexpr char kListAllSetups[] =
    "SELECT id, vehicle_id, parent_id, name, notes, author, values_json, version, created_at, updated_at "
    "FROM setups ORDER BY id";
constexpr char kGetSetup[] =
    "SELECT id, vehicle_id, parent_id, name, notes, author, values_json, version, created_at, updated_at "
    "FROM setups WHERE id = ?1";
constexpr char kSetupVehicleAndParent[] = "SELECT vehicle_id, parent_id, version FROM setups WHERE id = ?1";
constexpr char kInsertSetup[] =
    "INSERT INTO setups (vehicle_id, parent_id, name, notes, author, values_json, version, created_at, updated_at) "
    "VALUES (?1, ?2, ?3, ?4, ?5, ?6, 1, ?7, ?7)";
constexpr char kUpdateSetup[] =
    "UPDATE setups SET parent_id = ?1, name = ?2, notes = ?3, author = ?4, values_json = ?5, version = version + 1, "
    "updated_at = ?6 WHERE id = ?7 AND version = ?8";
constexpr char kDeleteSetup[] = "DELETE FROM setups WHERE id = ?1";
constexpr char kCountChildren[] = "SELECT COUNT(*) FROM setups WHERE parent_id = ?1";
constexpr char kImportSetup[] =
    "INSERT INTO setups (id, vehicle_id, parent_id, name, notes, author, values_json, version, created_at, "
    "updated_at) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10)";

constexpr char kListTracks[] =
    "SELECT id, name, notes, conditions_json, targets_json, constraints_json, version, created_at, updated_at "
    "FROM tracks ORDER BY id";
constexpr char kGetTrack[] =
    "SELECT id, name, notes, conditions_json, targets_json, constraints_json, version, created_at, updated_at "
    "FROM tracks WHERE id = ?1";
constexpr char kTrackVersion[] = "SELECT version FROM tracks WHERE id = ?1";
constexpr char kInsertTrack[] =
    "INSERT INTO tracks (name, notes, conditions_json, targets_json, constraints_json, version, created_at, "
    "updated_at) VALUES (?1, ?2, ?3, ?4, ?5, 1, ?6, ?6)";
constexpr char kUpdateTrack[] =
    "UPDATE tracks SET name = ?1, notes = ?2, conditions_json = ?3, targets_json = ?4, constraints_json = ?5, "
    "version = version + 1, updated_at = ?6 WHERE id = ?7 AND version = ?8";
constexpr char kDeleteTrack[] = "DELETE FROM tracks WHERE id = ?1";
constexpr char kImportTrack[] =
    "INSERT INTO tracks (id, name, notes, conditions_json, targets_json, constraints_json, version, created_at, "
    "updated_at) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9)";

constexpr char kNextRunId[] = "SELECT COALESCE(MAX(id), 0) + 1 FROM runs";
constexpr char kRunExists[] = "SELECT 1 FROM runs WHERE id = ?1";
// References to rows deleted while the run waited in the queue become null instead of failing
// the whole group commit.
constexpr char kInsertRun[] =
    "INSERT INTO runs (id, kind, status, request_json, result_json, duration_s, created_at, vehicle_id, "
    "vehicle_version, setup_id, setup_version, track_id, model_version, result_deflated, result_bytes, stored_bytes, "
    "pin) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, "
    "(SELECT id FROM vehicles WHERE id = ?8), ?9, (SELECT id FROM setups WHERE id = ?10), ?11, "
    "(SELECT id FROM tracks WHERE id = ?12), ?13, ?14, ?15, ?16, ?17)";
constexpr char kImportRun[] =
    "INSERT INTO runs (id, kind, status, request_json, result_json, duration_s, created_at, vehicle_id, "
    "vehicle_version, setup_id, setup_version, track_id, model_version, result_deflated, result_bytes, stored_bytes, "
    "pin) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13, ?14, ?15, ?16, ?17)";
#define PITLANE_RUN_COLUMNS \
  "id, kind, status, request_json, result_json, duration_s, created_at, vehicle_id, vehicle_version, setup_id, " \
  "setup_version, track_id, model_version, result_deflated, result_bytes, stored_bytes, pin"
constexpr char kListRuns[] =
    "SELECT id, kind, status, '', '', duration_s, created_at, vehicle_id, vehicle_version, setup_id, setup_version, "
    "track_id, model_version, NULL, result_bytes, stored_bytes, pin FROM runs WHERE (?1 IS NULL OR id < ?1) AND "
    "(?2 IS NULL OR kind = ?2) AND (?3 IS NULL OR vehicle_id = ?3) AND (?4 IS NULL OR setup_id = ?4) AND "
    "(?5 IS NULL OR track_id = ?5) AND (?7 IS NULL OR (pin IS NOT NULL) = ?7) ORDER BY id DESC LIMIT ?6";
constexpr char kListRunsFull[] =
    "SELECT " PITLANE_RUN_COLUMNS " FROM runs WHERE (?1 IS NULL OR id < ?1) AND (?2 IS NULL OR kind = ?2) AND "
    "(?3 IS NULL OR vehicle_id = ?3) AND (?4 IS NULL OR setup_id = ?4) AND (?5 IS NULL OR track_id = ?5) "
    "AND (?7 IS NULL OR (pin IS NOT NULL) = ?7) ORDER BY id DESC LIMIT ?6";
constexpr char kAllRuns[] = "SELECT " PITLANE_RUN_COLUMNS " FROM runs ORDER BY id";
constexpr char kGetRun[] = "SELECT " PITLANE_RUN_COLUMNS " FROM runs WHERE id = ?1";
constexpr char kGetRunBrief[] =
    "SELECT id, kind, status, '', '', duration_s, created_at, vehicle_id, vehicle_version, setup_id, setup_version, "
    "track_id, model_version, NULL, result_bytes, stored_bytes, pin FROM runs WHERE id = ?1";
#undef PITLANE_RUN_COLUMNS
// On the run writer's connection only (see Options::fsync_runs); edits keep synchronous = FULL.
constexpr char kRunsWithoutFsync[] = "PRAGMA synchronous = NORMAL";
// The run writer's page cache (SQLite's default is 2 MB): the log's table, its indexes and the
// retention's deletes touch more than that, and every miss is a read of the file.
constexpr char kRunWriterCache[] = "PRAGMA cache_size = -32768";
constexpr char kRunsAreSized[] = "SELECT COUNT(*) FROM pragma_table_info('runs') WHERE name = 'stored_bytes'";
constexpr char kSetPin[] = "UPDATE runs SET pin = ?1 WHERE id = ?2";
constexpr char kRunTotals[] =
    "SELECT COUNT(*), COALESCE(SUM(stored_bytes), 0), COUNT(pin), COALESCE(SUM(CASE WHEN pin IS NULL THEN 0 ELSE "
    "stored_bytes END), 0) FROM runs";
// Retention: the unpinned runs older than a time, and the oldest unpinned ones beyond a size.
// Age: the oldest unpinned runs in id order (the order they were created in) up to the first one
// young enough; no index on created_at (one page less to write in every commit of a trim).
constexpr char kOldestUnpinnedAged[] = "SELECT id, stored_bytes, created_at FROM runs WHERE pin IS NULL AND id < ?1 ORDER BY id";
constexpr char kOldestUnpinned[] = "SELECT id, stored_bytes FROM runs WHERE pin IS NULL AND id < ?1 ORDER BY id";
constexpr char kDeleteUnpinnedUpTo[] = "DELETE FROM runs WHERE pin IS NULL AND id <= ?1";

constexpr char kDeleteAllRuns[] = "DELETE FROM runs";
constexpr char kDeleteAllSetups[] = "DELETE FROM setups";
constexpr char kDeleteAllTracks[] = "DELETE FROM tracks";
constexpr char kDeleteAllVehicles[] = "DELETE FROM vehicles";
// AUTOINCREMENT's high-water marks start again from the imported rows: a mark left at INT64_MAX
// by an earlier import would otherwise make every later insert fail ("database or disk is full").
constexpr char kResetSequences[] = "DELETE FROM sqlite_sequence";

// ---- rows ------------------------------------------------------------------------------------

VehicleRow read_vehicle(const Statement& s) {
  return VehicleRow{s.integer(0), s.text(1), s.text(2), s.integer(3), s.text(4), s.text(5)};
}

SetupRow read_setup(const Statement& s) {
  SetupRow r;
  r.id = s.integer(0);
  r.vehicle_id = s.integer(1);
  r.parent_id = s.optional_integer(2);
  r.name = s.text(3);
  r.notes = s.text(4);
  r.author = s.text(5);
  r.values_json = s.text(6);
  r.version = s.integer(7);
  r.created_at = s.text(8);
  r.updated_at = s.text(9);
  return r;
}

TrackRow read_track(const Statement& s) {
  TrackRow r;
  r.id = s.integer(0);
  r.name = s.text(1);
  r.notes = s.text(2);
  r.conditions_json = s.text(3);
  r.targets_json = s.text(4);
  r.constraints_json = s.text(5);
  r.version = s.integer(6);
  r.created_at = s.text(7);
  r.updated_at = s.text(8);
  return r;
}

RunRow read_run(const Statement& s) {
  RunRow r;
  r.id = s.integer(0);
  r.kind = kind_from_name(s.text(1)).value_or(RunKind::trim);
  r.status = s.text(2);
  r.request_json = s.text(3);
  r.result_json = s.text(4);
  r.duration_s = s.real(5);
  r.created_at = s.text(6);
  r.vehicle_id = s.optional_integer(7);
  r.vehicle_version = s.optional_integer(8);
  r.setup_id = s.optional_integer(9);
  r.setup_version = s.optional_integer(10);
  r.track_id = s.optional_integer(11);
  r.model_version = s.text(12);
  r.result_deflated = s.blob(13);
  r.result_bytes = s.integer(14);
  r.stored_bytes = s.integer(15);
  if (!s.is_null(16)) r.pin = s.text(16);
  return r;
}

// A run read for a client: its result inflated.
Result<RunRow> inflated(RunRow r) {
  if (r.result_deflated.empty()) return r;
  auto text = inflate_text(r.result_deflated, static_cast<std::size_t>(r.result_bytes));
  if (!text) return std::unexpected(text.error());
  r.result_json = std::move(*text);
  r.result_deflated.clear();
  return r;
}

// Deflates a large result and counts what the run takes in the log.
void compact(RunRow& r) {
  if (r.result_deflated.empty()) {
    r.result_bytes = static_cast<std::int64_t>(r.result_json.size());
    if (r.result_json.size() >= kDeflateFrom) {
      r.result_deflated = deflate_text(r.result_json);
      r.result_json.clear();
    }
  }
  const std::size_t result = r.result_deflated.empty() ? r.result_json.size() : r.result_deflated.size();
  r.stored_bytes = static_cast<std::int64_t>(r.request_json.size() + result + 512);  // + the row's other columns, and their JSON in an export
}

void bind_run(Statement& s, const RunRow& r) {
  s.bind(1, r.id)
      .bind(2, kind_name(r.kind))
      .bind(3, r.status)
      .bind_unowned(4, r.request_json)
      .bind_unowned(5, r.result_json)
      .bind(6, r.duration_s)
      .bind(7, r.created_at)
      .bind(8, r.vehicle_id)
      .bind(9, r.vehicle_version)
      .bind(10, r.setup_id)
      .bind(11, r.setup_version)
      .bind(12, r.track_id)
      .bind(13, r.model_version)
      .bind_blob(14, r.result_deflated)
      .bind(15, r.result_bytes)
      .bind(16, r.stored_bytes);
  if (r.pin) s.bind(17, *r.pin);
  else s.bind_null(17);
}

// Runs a query and collects its rows with `read`.
template <class Row, class Bind>
Result<std::vector<Row>> collect(Connection& c, const char* sql, Bind&& bind, Row (*read)(const Statement&)) {
  auto s = c.prepare(sql);
  if (!s) return std::unexpected(s.error());
  bind(*s);
  std::vector<Row> rows;
  int rc;
  while ((rc = s->step()) == SQLITE_ROW) rows.push_back(read(*s));
  if (rc != SQLITE_DONE) return std::unexpected(detail::sqlite_error(c.handle(), "query failed"));
  return rows;
}

// The one row of a query by id, or not_found.
template <class Row>
Result<Row> one(Connection& c, const char* sql, Id id, Row (*read)(const Statement&), const char* what) {
  auto s = c.prepare(sql);
  if (!s) return std::unexpected(s.error());
  s->bind(1, id);
  const int rc = s->step();
  if (rc == SQLITE_ROW) return read(*s);
  if (rc == SQLITE_DONE) return std::unexpected(not_found(what, id));
  return std::unexpected(detail::sqlite_error(c.handle(), "query failed"));
}

// A single integer of a query with one id parameter; nullopt when there is no row.
Result<std::optional<std::int64_t>> scalar(Connection& c, const char* sql, Id id) {
  auto s = c.prepare(sql);
  if (!s) return std::unexpected(s.error());
  s->bind(1, id);
  const int rc = s->step();
  if (rc == SQLITE_ROW) return std::optional<std::int64_t>(s->integer(0));
  if (rc == SQLITE_DONE) return std::optional<std::int64_t>();
  return std::unexpected(detail::sqlite_error(c.handle(), "query failed"));
}

// After an UPDATE ... WHERE version = ? that changed nothing: which of the two it was.
Error stale_or_missing(Connection& c, const char* version_sql, const char* what, Id id, std::int64_t expected) {
  auto v = scalar(c, version_sql, id);
  if (!v) return v.error();
  if (!*v) return not_found(what, id);
  return conflict(what, id, expected, **v);
}

// Checks an optional expected version before a delete; the row must exist.
Result<void> check_version(Connection& c, const char* version_sql, const char* what, Id id,
                           std::optional<std::int64_t> expected) {
  auto v = scalar(c, version_sql, id);
  if (!v) return std::unexpected(v.error());
  if (!*v) return std::unexpected(not_found(what, id));
  if (expected && **v != *expected) return std::unexpected(conflict(what, id, *expected, **v));
  return {};
}

constexpr char kSetupVersion[] = "SELECT version FROM setups WHERE id = ?1";

}  // namespace

struct Database::Impl {
  std::string path;
  Options options;

  std::mutex pool_mutex;
  std::condition_variable pool_cv;
  std::vector<std::unique_ptr<Connection>> idle;
  int open_connections = 0;
  // One writer at a time in this process: SQLite allows one anyway, and waiting here is cheaper
  // and fairer than its busy handler's sleeps.
  std::mutex write_mutex;

  // The run log.
  std::mutex runs_mutex;
  std::condition_variable work_cv, progress_cv, resume_cv;
  std::deque<RunRow> queue;
  Id next_run_id = 1;
  std::uint64_t enqueued = 0, processed = 0;
  // The last batches that could not be committed, as [first, end) positions in the queue's order
  // with the reason: a durable record_run learns whether its own run was among them.
  struct FailedBatch {
    std::uint64_t first, end;
    std::string message;
  };
  std::deque<FailedBatch> failed;
  bool stopping = false, paused = false, committing = false;
  std::unique_ptr<Connection> writer_connection;
  std::thread writer;
  // Where acknowledged runs wait for their commit (see run_journal.hpp); null with fsync_runs,
  // where a reply waits for its run's commit and fsync. `journal_keeps_all` after a failed
  // commit: its runs are in the journal, which then keeps every segment for the next open.
  std::unique_ptr<RunJournal> journal;
  bool journal_keeps_all = false;
  // Acknowledged runs waiting for the writer, at most: a request past it waits for the commit
  // (the log falls behind only when the disk does).
  static constexpr std::size_t kMaxQueuedRuns = 8192, kHelpFrom = 64;
  static constexpr std::int64_t kSegmentBytes = 4 << 20;
  // Sizes of the log, kept by the writer (under write_mutex) for retention.
  std::int64_t stored_bytes = 0, pinned_bytes = 0, pruned = 0;
  Id next_run_id_snapshot = 1;
  std::chrono::steady_clock::time_point last_age_check{};

  // The checkpointer: copies the write-ahead log into the database file in its own thread, on its
  // own connection, a few times a second when something was committed (connections never
  // checkpoint inside a commit: see Connection::open). `log_dirty` is set by every commit.
  std::atomic<bool> log_dirty{false};
  // Counts the committed edits (every write() transaction: vehicles, setups, tracks, imports).
  std::atomic<std::uint64_t> edits{0};
  std::mutex checkpoint_mutex;
  std::condition_variable checkpoint_cv;
  bool stop_checkpoints = false;
  std::unique_ptr<Connection> checkpoint_connection;
  std::thread checkpointer;

  // A connection for the duration of one operation.
  class Lease {
   public:
    Lease(Impl& impl, std::unique_ptr<Connection> c) : impl_(&impl), c_(std::move(c)) {}
    Lease(Lease&& o) noexcept : impl_(o.impl_), c_(std::move(o.c_)) {}
    Lease(const Lease&) = delete;
    ~Lease() {
      if (!c_) return;
      std::lock_guard lock(impl_->pool_mutex);
      impl_->idle.push_back(std::move(c_));
      impl_->pool_cv.notify_one();
    }
    Connection& operator*() { return *c_; }

   private:
    Impl* impl_;
    std::unique_ptr<Connection> c_;
  };

  Result<Lease> acquire() {
    std::unique_lock lock(pool_mutex);
    pool_cv.wait(lock, [&] { return !idle.empty() || open_connections < options.max_read_connections; });
    if (!idle.empty()) {
      auto c = std::move(idle.back());
      idle.pop_back();
      return Lease(*this, std::move(c));
    }
    ++open_connections;
    lock.unlock();
    auto c = Connection::open(path, options.busy_timeout_ms);
    if (!c) {
      lock.lock();
      --open_connections;
      pool_cv.notify_one();
      return std::unexpected(c.error());
    }
    return Lease(*this, std::move(*c));
  }

  // Runs `f(connection)` in a write transaction, committed when f succeeds.
  template <class F>
  auto write(F&& f) -> decltype(f(std::declval<Connection&>())) {
    auto lease = acquire();
    if (!lease) return std::unexpected(lease.error());
    std::lock_guard lock(write_mutex);
    auto tx = Transaction::begin(**lease, Transaction::Mode::write);
    if (!tx) return std::unexpected(tx.error());
    auto r = f(**lease);
    if (!r) return r;
    if (auto c = tx->commit(); !c) return std::unexpected(c.error());
    log_dirty.store(true, std::memory_order_relaxed);
    edits.fetch_add(1, std::memory_order_release);
    return r;
  }

  // Runs `f(connection)` on a pooled connection; `consistent` wraps it in a read transaction.
  template <class F>
  auto read(F&& f, bool consistent = false) -> decltype(f(std::declval<Connection&>())) {
    auto lease = acquire();
    if (!lease) return std::unexpected(lease.error());
    if (!consistent) return f(**lease);
    auto tx = Transaction::begin(**lease, Transaction::Mode::read);
    if (!tx) return std::unexpected(tx.error());
    auto r = f(**lease);
    if (!r) return r;
    if (auto c = tx->commit(); !c) return std::unexpected(c.error());
    return r;
  }

  Result<void> insert_runs(const std::vector<RunRow>& batch) {
    std::lock_guard lock(write_mutex);
    Connection& c = *writer_connection;
    auto tx = Transaction::begin(c, Transaction::Mode::write);
    if (!tx) return std::unexpected(tx.error());
    std::int64_t added = 0, added_pinned = 0;
    for (const RunRow& r : batch) {
      auto s = c.prepare(kInsertRun);
      if (!s) return std::unexpected(s.error());
      bind_run(*s, r);
      if (auto ok = s->run(); !ok) return ok;
      added += r.stored_bytes;
      if (r.pin) added_pinned += r.stored_bytes;
    }
    auto pruned_now = prune(c, batch.empty() ? next_run_id_snapshot : batch.front().id, stored_bytes + added);
    if (!pruned_now) return std::unexpected(pruned_now.error());
    if (auto r = tx->commit(); !r) return r;
    log_dirty.store(true, std::memory_order_relaxed);
    stored_bytes += added - pruned_now->second;
    pinned_bytes += added_pinned;
    pruned += pruned_now->first;
    return {};
  }

  // Deletes what the retention policy leaves out, in the caller's transaction (write_mutex held):
  // unpinned runs older than max_age, then the oldest unpinned ones while the log is over
  // max_bytes; never a run from `keep_from` on (the batch being written). Returns (runs, bytes).
  Result<std::pair<std::int64_t, std::int64_t>> prune(Connection& c, Id keep_from, std::int64_t total) {
    std::int64_t runs = 0, bytes = 0;
    const Retention& keep = options.retention;
    // By age: at most once a second (a trim's commit should not pay for it every time).
    const auto now = std::chrono::steady_clock::now();
    if (keep.max_age_seconds > 0 && now - last_age_check >= std::chrono::seconds(1)) {
      last_age_check = now;
      const std::string at = iso8601(std::chrono::system_clock::now() - std::chrono::seconds(keep.max_age_seconds));
      std::int64_t n = 0, b = 0;
      std::optional<Id> last;
      {
        auto q = c.prepare(kOldestUnpinnedAged);
        if (!q) return std::unexpected(q.error());
        q->bind(1, keep_from);
        while (q->step() == SQLITE_ROW && q->text(2) < at) {
          last = q->integer(0);
          b += q->integer(1);
          ++n;
        }
      }
      if (last) {
        auto d = c.prepare(kDeleteUnpinnedUpTo);
        if (!d) return std::unexpected(d.error());
        d->bind(1, *last);
        if (auto r = d->run(); !r) return std::unexpected(r.error());
        runs += n;
        bytes += b;
      }
    }
    // By size: past max_bytes, down to a 32nd below it, so that the deletes come a few hundred
    // trims apart rather than in every commit (the log never passes max_bytes).
    if (keep.max_bytes > 0 && total - bytes > keep.max_bytes) {
      std::int64_t excess = total - bytes - (keep.max_bytes - keep.max_bytes / 32), n = 0, b = 0;
      std::optional<Id> last;
      {
        auto q = c.prepare(kOldestUnpinned);
        if (!q) return std::unexpected(q.error());
        q->bind(1, keep_from);
        int rc;
        while (b < excess && (rc = q->step()) == SQLITE_ROW) {
          last = q->integer(0);
          b += q->integer(1);
          ++n;
        }
      }
      if (last) {
        auto d = c.prepare(kDeleteUnpinnedUpTo);
        if (!d) return std::unexpected(d.error());
        d->bind(1, *last);
        if (auto r = d->run(); !r) return std::unexpected(r.error());
        runs += n;
        bytes += b;
      }
    }
    return std::pair{runs, bytes};
  }

  Result<void> read_totals(Connection& c) {
    auto q = c.prepare(kRunTotals);
    if (!q) return std::unexpected(q.error());
    if (q->step() != SQLITE_ROW) return std::unexpected(detail::sqlite_error(c.handle(), "cannot count the runs"));
    stored_bytes = q->integer(1);
    pinned_bytes = q->integer(3);
    return {};
  }

  // Commits the runs a crash left in the journal (those not in the database yet), then removes
  // the segments and opens the next one for appends.
  Result<void> replay_journal(Connection& c) {
    std::vector<std::uint64_t> segments;
    auto runs = journal->read_all(segments);
    if (!runs) return std::unexpected(runs.error());
    if (!runs->empty()) {
      std::lock_guard lock(write_mutex);
      auto tx = Transaction::begin(c, Transaction::Mode::write);
      if (!tx) return std::unexpected(tx.error());
      for (const RunRow& r : *runs) {
        auto exists = c.prepare(kRunExists);
        if (!exists) return std::unexpected(exists.error());
        exists->bind(1, r.id);
        if (exists->step() == SQLITE_ROW) continue;  // committed before the crash
        auto s = c.prepare(kInsertRun);
        if (!s) return std::unexpected(s.error());
        bind_run(*s, r);
        if (auto ok = s->run(); !ok) return ok;
      }
      if (auto ok = tx->commit(); !ok) return ok;
    }
    journal->remove(segments);
    return journal->open_at(segments.empty() ? 0 : segments.back() + 1);
    // (The runs of the segment in use when the process stops are committed: ~Database removes it.)
  }

  // Queues a run for the writer (`lock` holds runs_mutex): its id, and its position in the queue's
  // order (what `processed` counts).
  std::pair<Id, std::uint64_t> enqueue_run(RunRow run, std::unique_lock<std::mutex>& lock) {
    resume_cv.wait(lock, [&] { return !paused; });
    run.id = next_run_id++;
    if (run.created_at.empty()) run.created_at = now_iso8601();
    const Id id = run.id;
    const std::uint64_t position = enqueued++;
    queue.push_back(std::move(run));
    return {id, position};
  }

  // Group commit: everything queued while the previous commit was on its way goes into the next
  // transaction, so the log keeps up with any request rate at one commit per batch. The committer
  // is whoever finds no commit under way: a thread waiting for its own run (record_run_durably)
  // commits the queue itself, without a hand-over to the writer thread and back (two context
  // switches a trim); the writer thread commits what record_run queued without waiting.
  // `lock` holds runs_mutex; released during the commit.
  void commit_queue(std::unique_lock<std::mutex>& lock) {
    committing = true;
    std::vector<RunRow> batch(std::make_move_iterator(queue.begin()), std::make_move_iterator(queue.end()));
    queue.clear();
    const std::uint64_t first = processed, end = processed + batch.size();
    // Past kSegmentBytes, later appends go to a new segment: every record of the older ones is in
    // this batch or an earlier one (or in a failed one, kept), and they go once it is committed.
    // (A new file per batch would cost an open and an unlink per run on one connection.)
    std::optional<std::uint64_t> journaled_up_to;
    if (journal && journal->size() >= kSegmentBytes) {
      if (auto last = journal->rotate()) journaled_up_to = *last;
      else if (options.on_background_error)  // appends continue in the old segment; removed later
        options.on_background_error("storage: " + last.error().message);
    }
    lock.unlock();
    auto r = insert_runs(batch);
    if (!r) {
      // One retry: a transient failure (a lock held by another process past the busy timeout).
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
      r = insert_runs(batch);
    }
    if (!r && options.on_background_error)
      options.on_background_error("storage: " + std::to_string(batch.size()) +
                                  " run(s) could not be recorded: " + r.error().message +
                                  (journal ? " (they stay in the run journal; the next start commits them)" : ""));
    if (journal && !r) journal_keeps_all = true;
    if (journal && r && journaled_up_to && !journal_keeps_all) journal->remove_up_to(*journaled_up_to);
    lock.lock();
    if (!r) {
      failed.push_back({first, end, r.error().message});
      if (failed.size() > 64) failed.pop_front();
    }
    processed = end;
    committing = false;
    progress_cv.notify_all();
    if (!queue.empty() || stopping) work_cv.notify_one();
  }

  // A passive checkpoint waits for nobody: writers append to the log meanwhile. Under a steady
  // stream of commits the log is then never wholly copied when the next writer starts, and it
  // would only grow (SQLite starts it again from its beginning only then): past
  // kCheckpointRestartPages, a second checkpoint holds off this process's writers (write_mutex)
  // for the rest of the copy, and the next commit starts the log from its beginning.
  static constexpr int kCheckpointRestartPages = 4096;  // 16 MiB of 4 KiB pages
  void checkpointer_loop() {
    std::unique_lock lock(checkpoint_mutex);
    for (;;) {
      checkpoint_cv.wait_for(lock, std::chrono::milliseconds(200), [&] { return stop_checkpoints; });
      if (stop_checkpoints) return;
      if (!log_dirty.exchange(false, std::memory_order_relaxed)) continue;
      lock.unlock();
      sqlite3* db = checkpoint_connection->handle();
      int log_pages = 0, copied = 0;
      int rc = sqlite3_wal_checkpoint_v2(db, nullptr, SQLITE_CHECKPOINT_PASSIVE, &log_pages, &copied);
      if (rc == SQLITE_OK && log_pages > kCheckpointRestartPages) {
        std::lock_guard writers(write_mutex);
        rc = sqlite3_wal_checkpoint_v2(db, nullptr, SQLITE_CHECKPOINT_PASSIVE, &log_pages, &copied);
      }
      // SQLITE_BUSY: another process's checkpoint or writer; the next round tries again.
      if (rc != SQLITE_OK && rc != SQLITE_BUSY && options.on_background_error)
        options.on_background_error("storage: checkpoint failed: " + std::string(sqlite3_errmsg(db)));
      lock.lock();
    }
  }

  void writer_loop() {
    std::unique_lock lock(runs_mutex);
    for (;;) {
      work_cv.wait(lock, [&] { return (stopping && !committing) || (!queue.empty() && !committing); });
      if (queue.empty()) break;  // stopping, and everything is written
      commit_queue(lock);
    }
  }

  Result<void> migrate(Connection& c) {
    auto current = [&]() -> Result<int> {
      auto s = c.prepare(kUserVersion);
      if (!s) return std::unexpected(s.error());
      if (s->step() != SQLITE_ROW) return std::unexpected(detail::sqlite_error(c.handle(), "cannot read user_version"));
      return static_cast<int>(s->integer(0));
    };
    std::lock_guard lock(write_mutex);
    auto tx = Transaction::begin(c, Transaction::Mode::write);  // one process migrates at a time
    if (!tx) return std::unexpected(tx.error());
    auto v = current();
    if (!v) return std::unexpected(v.error());
    const int latest = options.migrations.empty() ? 0 : options.migrations.back().version;
    if (*v > latest)
      return std::unexpected(Error{ErrorCode::database,
                                   "the database '" + path + "' has schema version " + std::to_string(*v) +
                                       ", newer than this build reads (" + std::to_string(latest) + ")",
                                   0});
    if (auto r = tx->commit(); !r) return r;
    for (const Migration& m : options.migrations) {
      if (m.version <= *v) continue;
      auto step = Transaction::begin(c, Transaction::Mode::write);
      if (!step) return std::unexpected(step.error());
      auto now = current();  // another process may have migrated meanwhile
      if (!now) return std::unexpected(now.error());
      if (*now >= m.version) continue;
      if (auto r = c.run_script(m.sql); !r) {
        Error e = r.error();
        e.message = "migration to schema version " + std::to_string(m.version) + " failed: " + e.message;
        return std::unexpected(e);
      }
      auto after = current();
      if (!after) return std::unexpected(after.error());
      if (*after != m.version)
        return std::unexpected(Error{ErrorCode::database,
                                     "migration " + std::to_string(m.version) + " did not set user_version to " +
                                         std::to_string(m.version),
                                     0});
      if (auto r = step->commit(); !r) return r;
    }
    return {};
  }
};

Database::Database(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}

Database::~Database() {
  {
    std::lock_guard lock(impl_->runs_mutex);
    impl_->stopping = true;
    impl_->paused = false;
  }
  impl_->work_cv.notify_all();
  impl_->resume_cv.notify_all();
  if (impl_->writer.joinable()) impl_->writer.join();
  // Everything queued is committed: the journal's last (empty) segment goes too, unless a failed
  // commit left runs in it for the next start.
  if (impl_->journal && !impl_->journal_keeps_all) impl_->journal->remove_up_to(impl_->journal->current());
  {
    std::lock_guard lock(impl_->checkpoint_mutex);
    impl_->stop_checkpoints = true;
  }
  impl_->checkpoint_cv.notify_all();
  if (impl_->checkpointer.joinable()) impl_->checkpointer.join();
  // Connections close with the Impl; the last one checkpoints the write-ahead log into the file.
}

const std::string& Database::path() const { return impl_->path; }

std::uint64_t Database::edit_count() const { return impl_->edits.load(std::memory_order_acquire); }

Result<std::unique_ptr<Database>> Database::open(const std::string& path, Options options) {
  auto impl = std::make_unique<Impl>();
  impl->path = path;
  impl->options = std::move(options);
  if (impl->options.max_read_connections < 1) impl->options.max_read_connections = 1;
  auto writer = Connection::open(path, impl->options.busy_timeout_ms);
  if (!writer) return std::unexpected(writer.error());
  if (auto r = impl->migrate(**writer); !r) return std::unexpected(r.error());
  if (!impl->options.fsync_runs) {
    impl->journal = std::make_unique<RunJournal>(path);
    if (auto r = impl->replay_journal(**writer); !r) return std::unexpected(r.error());
  }
  {
    auto next = (*writer)->prepare(kNextRunId);
    if (!next) return std::unexpected(next.error());
    if (next->step() != SQLITE_ROW) return std::unexpected(detail::sqlite_error((*writer)->handle(), "cannot read the runs"));
    impl->next_run_id = next->integer(0);
  }
  // A schema before 3 (only a test's own migrations stop there) has no sizes to keep.
  bool sized = false;
  {
    auto q = (*writer)->prepare(kRunsAreSized);
    if (!q) return std::unexpected(q.error());
    sized = q->step() == SQLITE_ROW && q->integer(0) > 0;
  }
  if (sized) {
    if (auto r = impl->read_totals(**writer); !r) return std::unexpected(r.error());
    // Retention at open: a server restarted with a smaller log keeps to it at once.
    auto tx = Transaction::begin(**writer, Transaction::Mode::write);
    if (!tx) return std::unexpected(tx.error());
    auto p = impl->prune(**writer, impl->next_run_id, impl->stored_bytes);
    if (!p) return std::unexpected(p.error());
    if (auto c = tx->commit(); !c) return std::unexpected(c.error());
    if (auto r = impl->read_totals(**writer); !r) return std::unexpected(r.error());
    impl->pruned = p->first;
  }
  if (!impl->options.fsync_runs)
    if (auto r = (*writer)->run(kRunsWithoutFsync); !r) return std::unexpected(r.error());
  if (auto r = (*writer)->run(kRunWriterCache); !r) return std::unexpected(r.error());
  auto checkpointing = Connection::open(path, impl->options.busy_timeout_ms);
  if (!checkpointing) return std::unexpected(checkpointing.error());
  impl->checkpoint_connection = std::move(*checkpointing);
  impl->log_dirty = true;  // the migrations and the retention at open
  impl->writer_connection = std::move(*writer);
  Impl* raw = impl.get();
  impl->writer = std::thread([raw] { raw->writer_loop(); });
  impl->checkpointer = std::thread([raw] { raw->checkpointer_loop(); });
  return std::unique_ptr<Database>(new Database(std::move(impl)));
}

Result<int> Database::schema_version() {
  return impl_->read([](Connection& c) -> Result<int> {
    auto s = c.prepare(kUserVersion);
    if (!s) return std::unexpected(s.error());
    if (s->step() != SQLITE_ROW) return std::unexpected(detail::sqlite_error(c.handle(), "cannot read user_version"));
    return static_cast<int>(s->integer(0));
  });
}

Result<bool> Database::seed_pending() {
  return impl_->read([](Connection& c) -> Result<bool> {
    auto s = c.prepare(kSeedPending);
    if (!s) return std::unexpected(s.error());
    const int rc = s->step();
    if (rc == SQLITE_ROW) return s->integer(0) != 0;
    if (rc == SQLITE_DONE) return false;
    return std::unexpected(detail::sqlite_error(c.handle(), "cannot read the seed state"));
  });
}

// ---- vehicles ---------------------------------------------------------------------------------

Result<std::vector<VehicleRow>> Database::list_vehicles(bool with_documents) {
  return impl_->read([&](Connection& c) {
    return collect<VehicleRow>(c, with_documents ? kListVehiclesFull : kListVehicles, [](Statement&) {}, read_vehicle);
  });
}

Result<VehicleRow> Database::get_vehicle(Id id) {
  return impl_->read([&](Connection& c) { return one<VehicleRow>(c, kGetVehicle, id, read_vehicle, "vehicle"); });
}

Result<std::int64_t> Database::vehicle_version(Id id) {
  return impl_->read([&](Connection& c) -> Result<std::int64_t> {
    auto v = scalar(c, kVehicleVersion, id);
    if (!v) return std::unexpected(v.error());
    if (!*v) return std::unexpected(not_found("vehicle", id));
    return **v;
  });
}

Result<VehicleRow> Database::create_vehicle(const VehicleFields& f) {
  return impl_->write([&](Connection& c) -> Result<VehicleRow> {
    auto s = c.prepare(kInsertVehicle);
    if (!s) return std::unexpected(s.error());
    s->bind(1, f.name).bind(2, f.document).bind(3, now_iso8601());
    if (auto r = s->run(); !r) return std::unexpected(r.error());
    return one<VehicleRow>(c, kGetVehicle, sqlite3_last_insert_rowid(c.handle()), read_vehicle, "vehicle");
  });
}

Result<VehicleRow> Database::update_vehicle(Id id, std::int64_t expected_version, const VehicleFields& f) {
  return impl_->write([&](Connection& c) -> Result<VehicleRow> {
    auto s = c.prepare(kUpdateVehicle);
    if (!s) return std::unexpected(s.error());
    s->bind(1, f.name).bind(2, f.document).bind(3, now_iso8601()).bind(4, id).bind(5, expected_version);
    if (auto r = s->run(); !r) return std::unexpected(r.error());
    if (c.changes() == 0) return std::unexpected(stale_or_missing(c, kVehicleVersion, "vehicle", id, expected_version));
    return one<VehicleRow>(c, kGetVehicle, id, read_vehicle, "vehicle");
  });
}

Result<void> Database::delete_vehicle(Id id, std::optional<std::int64_t> expected_version) {
  return impl_->write([&](Connection& c) -> Result<void> {
    if (auto r = check_version(c, kVehicleVersion, "vehicle", id, expected_version); !r) return r;
    auto n = scalar(c, kCountSetupsOfVehicle, id);
    if (!n) return std::unexpected(n.error());
    if (n->value_or(0) > 0)
      return std::unexpected(Error{ErrorCode::in_use,
                                   "vehicle " + std::to_string(id) + " has " + std::to_string(**n) +
                                       " setup(s); delete them first",
                                   0});
    auto s = c.prepare(kDeleteVehicle);
    if (!s) return std::unexpected(s.error());
    s->bind(1, id);
    return s->run();
  });
}

// ---- setups -----------------------------------------------------------------------------------

Result<std::vector<SetupRow>> Database::list_setups(Id vehicle_id) {
  return impl_->read(
      [&](Connection& c) -> Result<std::vector<SetupRow>> {
        auto v = scalar(c, kVehicleVersion, vehicle_id);
        if (!v) return std::unexpected(v.error());
        if (!*v) return std::unexpected(not_found("vehicle", vehicle_id));
        return collect<SetupRow>(c, kListSetups, [&](Statement& s) { s.bind(1, vehicle_id); }, read_setup);
      },
      true);
}

Result<SetupRow> Database::get_setup(Id id) {
  return impl_->read([&](Connection& c) { return one<SetupRow>(c, kGetSetup, id, read_setup, "setup"); });
}

namespace {

// The parent must be a setup of the same vehicle, and (for an existing setup) not the setup itself
// or one of its descendants: a history is a tree.
Result<void> check_parent(Connection& c, Id vehicle_id, std::optional<Id> parent_id, std::optional<Id> self) {
  if (!parent_id) return {};
  Id at = *parent_id;
  for (int depth = 0; depth < 100000; ++depth) {
    auto s = c.prepare(kSetupVehicleAndParent);
    if (!s) return std::unexpected(s.error());
    s->bind(1, at);
    const int rc = s->step();
    if (rc == SQLITE_DONE) {
      if (at == *parent_id)
        return std::unexpected(Error{ErrorCode::invalid, "the parent setup " + std::to_string(at) + " does not exist", 0});
      return {};
    }
    if (rc != SQLITE_ROW) return std::unexpected(detail::sqlite_error(c.handle(), "query failed"));
    if (at == *parent_id && s->integer(0) != vehicle_id)
      return std::unexpected(Error{ErrorCode::invalid,
                                   "the parent setup " + std::to_string(at) + " belongs to vehicle " +
                                       std::to_string(s->integer(0)) + ", not " + std::to_string(vehicle_id),
                                   0});
    if (self && at == *self)
      return std::unexpected(
          Error{ErrorCode::invalid, "setup " + std::to_string(*self) + " cannot descend from itself", 0});
    auto next = s->optional_integer(1);
    if (!next) return {};
    at = *next;
  }
  return {};
}

}  // namespace

Result<SetupRow> Database::create_setup(Id vehicle_id, const SetupFields& f) {
  return impl_->write([&](Connection& c) -> Result<SetupRow> {
    auto v = scalar(c, kVehicleVersion, vehicle_id);
    if (!v) return std::unexpected(v.error());
    if (!*v) return std::unexpected(not_found("vehicle", vehicle_id));
    if (auto r = check_parent(c, vehicle_id, f.parent_id, std::nullopt); !r) return std::unexpected(r.error());
    auto s = c.prepare(kInsertSetup);
    if (!s) return std::unexpected(s.error());
    s->bind(1, vehicle_id)
        .bind(2, f.parent_id)
        .bind(3, f.name)
        .bind(4, f.notes)
        .bind(5, f.author)
        .bind(6, f.values_json)
        .bind(7, now_iso8601());
    if (auto r = s->run(); !r) return std::unexpected(r.error());
    return one<SetupRow>(c, kGetSetup, sqlite3_last_insert_rowid(c.handle()), read_setup, "setup");
  });
}

Result<SetupRow> Database::update_setup(Id id, std::int64_t expected_version, const SetupFields& f) {
  return impl_->write([&](Connection& c) -> Result<SetupRow> {
    auto current = one<SetupRow>(c, kGetSetup, id, read_setup, "setup");
    if (!current) return std::unexpected(current.error());
    if (current->version != expected_version)
      return std::unexpected(conflict("setup", id, expected_version, current->version));
    if (auto r = check_parent(c, current->vehicle_id, f.parent_id, id); !r) return std::unexpected(r.error());
    auto s = c.prepare(kUpdateSetup);
    if (!s) return std::unexpected(s.error());
    s->bind(1, f.parent_id)
        .bind(2, f.name)
        .bind(3, f.notes)
        .bind(4, f.author)
        .bind(5, f.values_json)
        .bind(6, now_iso8601())
        .bind(7, id)
        .bind(8, expected_version);
    if (auto r = s->run(); !r) return std::unexpected(r.error());
    if (c.changes() == 0) return std::unexpected(stale_or_missing(c, kSetupVersion, "setup", id, expected_version));
    return one<SetupRow>(c, kGetSetup, id, read_setup, "setup");
  });
}

Result<void> Database::delete_setup(Id id, std::optional<std::int64_t> expected_version) {
  return impl_->write([&](Connection& c) -> Result<void> {
    if (auto r = check_version(c, kSetupVersion, "setup", id, expected_version); !r) return r;
    auto n = scalar(c, kCountChildren, id);
    if (!n) return std::unexpected(n.error());
    if (n->value_or(0) > 0)
      return std::unexpected(Error{ErrorCode::in_use,
                                   "setup " + std::to_string(id) + " is the parent of " + std::to_string(**n) +
                                       " setup(s): deleting it would cut their history",
                                   0});
    auto s = c.prepare(kDeleteSetup);
    if (!s) return std::unexpected(s.error());
    s->bind(1, id);
    return s->run();
  });
}

Result<std::vector<SetupRow>> Database::setup_history(Id id) {
  return impl_->read(
      [&](Connection& c) -> Result<std::vector<SetupRow>> {
        std::vector<SetupRow> chain;
        std::optional<Id> at = id;
        while (at) {
          for (const auto& seen : chain)
            if (seen.id == *at) return chain;  // a cycle: only a hand-edited file has one
          auto row = one<SetupRow>(c, kGetSetup, *at, read_setup, "setup");
          if (!row) {
            if (row.error().code == ErrorCode::not_found && !chain.empty()) return chain;
            return std::unexpected(row.error());
          }
          at = row->parent_id;
          chain.push_back(std::move(*row));
        }
        return chain;
      },
      true);
}

// ---- tracks -----------------------------------------------------------------------------------

Result<std::vector<TrackRow>> Database::list_tracks() {
  return impl_->read([&](Connection& c) { return collect<TrackRow>(c, kListTracks, [](Statement&) {}, read_track); });
}

Result<TrackRow> Database::get_track(Id id) {
  return impl_->read([&](Connection& c) { return one<TrackRow>(c, kGetTrack, id, read_track, "track"); });
}

Result<TrackRow> Database::create_track(const TrackFields& f) {
  return impl_->write([&](Connection& c) -> Result<TrackRow> {
    auto s = c.prepare(kInsertTrack);
    if (!s) return std::unexpected(s.error());
    s->bind(1, f.name)
        .bind(2, f.notes)
        .bind(3, f.conditions_json)
        .bind(4, f.targets_json)
        .bind(5, f.constraints_json)
        .bind(6, now_iso8601());
    if (auto r = s->run(); !r) return std::unexpected(r.error());
    return one<TrackRow>(c, kGetTrack, sqlite3_last_insert_rowid(c.handle()), read_track, "track");
  });
}

Result<TrackRow> Database::update_track(Id id, std::int64_t expected_version, const TrackFields& f) {
  return impl_->write([&](Connection& c) -> Result<TrackRow> {
    auto s = c.prepare(kUpdateTrack);
    if (!s) return std::unexpected(s.error());
    s->bind(1, f.name)
        .bind(2, f.notes)
        .bind(3, f.conditions_json)
        .bind(4, f.targets_json)
        .bind(5, f.constraints_json)
        .bind(6, now_iso8601())
        .bind(7, id)
        .bind(8, expected_version);
    if (auto r = s->run(); !r) return std::unexpected(r.error());
    if (c.changes() == 0) return std::unexpected(stale_or_missing(c, kTrackVersion, "track", id, expected_version));
    return one<TrackRow>(c, kGetTrack, id, read_track, "track");
  });
}

Result<void> Database::delete_track(Id id, std::optional<std::int64_t> expected_version) {
  return impl_->write([&](Connection& c) -> Result<void> {
    if (auto r = check_version(c, kTrackVersion, "track", id, expected_version); !r) return r;
    auto s = c.prepare(kDeleteTrack);
    if (!s) return std::unexpected(s.error());
    s->bind(1, id);
    return s->run();
  });
}

// ---- runs -------------------------------------------------------------------------------------

Id Database::record_run(RunRow run) {
  compact(run);  // in the caller's thread: the writer stays free to commit
  std::unique_lock lock(impl_->runs_mutex);
  const Id id = impl_->enqueue_run(std::move(run), lock).first;
  impl_->work_cv.notify_one();
  return id;
}

Result<Id> Database::record_run_durably(RunRow run) {
  compact(run);
  if (impl_->journal) {
    // Encoded before the lock (all but the id, which the queue gives): the lock is held for the
    // id, the append and the queueing only.
    if (run.created_at.empty()) run.created_at = now_iso8601();
    detail::PendingRecord record = detail::encode_run_record_without_id(run);
    std::unique_lock lock(impl_->runs_mutex);
    // Acknowledged once its record is in the journal; the writer commits it with the others.
    // The writer thread gets a share of the CPU like any request thread, and under load its
    // share is too small: past kHelpFrom queued runs, the request that finds no commit under way
    // commits the queue itself, and past kMaxQueuedRuns a request waits for that.
    while (impl_->queue.size() >= Impl::kMaxQueuedRuns) {
      if (!impl_->committing) impl_->commit_queue(lock);
      else impl_->progress_cv.wait(lock);
    }
    const auto enqueued = impl_->enqueue_run(std::move(run), lock);
    detail::set_record_id(record, enqueued.first);
    if (impl_->journal->append(record.bytes)) {
      if (impl_->queue.size() >= Impl::kHelpFrom && !impl_->committing) impl_->commit_queue(lock);
      else impl_->work_cv.notify_one();
      return enqueued.first;
    }
    // The journal cannot take it (a full disk): wait for the commit instead, as with fsync_runs.
    const std::uint64_t position = enqueued.second;
    while (impl_->processed <= position) {
      if (!impl_->committing && !impl_->queue.empty()) impl_->commit_queue(lock);
      else impl_->progress_cv.wait(lock);
    }
    for (const auto& f : impl_->failed)
      if (position >= f.first && position < f.end)
        return std::unexpected(Error{ErrorCode::database, "the run could not be recorded: " + f.message, 0});
    return enqueued.first;
  }
  std::unique_lock lock(impl_->runs_mutex);
  // Not a structured binding: clang 14 (the fuzz build's compiler) cannot capture one in a lambda.
  const auto enqueued = impl_->enqueue_run(std::move(run), lock);
  const Id id = enqueued.first;
  const std::uint64_t position = enqueued.second;
  // Commit it here unless a commit is under way (then it goes into the next one, which the first
  // waiter to wake takes).
  while (impl_->processed <= position) {
    if (!impl_->committing && !impl_->queue.empty()) impl_->commit_queue(lock);
    else impl_->progress_cv.wait(lock);
  }
  for (const auto& f : impl_->failed)
    if (position >= f.first && position < f.end)
      return std::unexpected(Error{ErrorCode::database, "the run could not be recorded: " + f.message, 0});
  return id;
}

Result<void> Database::flush_runs() {
  std::unique_lock lock(impl_->runs_mutex);
  const std::uint64_t target = impl_->enqueued;
  impl_->progress_cv.wait(lock, [&] { return impl_->processed >= target; });
  return {};
}

Result<std::vector<RunRow>> Database::list_runs(const RunQuery& q) {
  if (auto f = flush_runs(); !f) return std::unexpected(f.error());
  auto rows = impl_->read([&](Connection& c) {
    return collect<RunRow>(
        c, q.with_bodies ? kListRunsFull : kListRuns,
        [&](Statement& s) {
          s.bind(1, q.before_id);
          if (q.kind) s.bind(2, kind_name(*q.kind));
          else s.bind_null(2);
          s.bind(3, q.vehicle_id).bind(4, q.setup_id).bind(5, q.track_id).bind(6, static_cast<std::int64_t>(q.limit));
          if (q.pinned) s.bind(7, static_cast<std::int64_t>(*q.pinned ? 1 : 0));
          else s.bind_null(7);
        },
        read_run);
  });
  if (!rows) return rows;
  for (auto& r : *rows) {
    auto x = inflated(std::move(r));
    if (!x) return std::unexpected(x.error());
    r = std::move(*x);
  }
  return rows;
}

Result<RunRow> Database::get_run(Id id) {
  if (auto f = flush_runs(); !f) return std::unexpected(f.error());
  auto row = impl_->read([&](Connection& c) { return one<RunRow>(c, kGetRun, id, read_run, "run"); });
  if (!row) return row;
  return inflated(std::move(*row));
}

Result<RunRow> Database::pin_run(Id id, std::optional<std::string> pin) {
  if (auto f = flush_runs(); !f) return std::unexpected(f.error());
  auto lease = impl_->acquire();
  if (!lease) return std::unexpected(lease.error());
  // The writer's sizes are kept under write_mutex: take it for the whole change.
  std::lock_guard lock(impl_->write_mutex);
  Connection& c = **lease;
  auto tx = Transaction::begin(c, Transaction::Mode::write);
  if (!tx) return std::unexpected(tx.error());
  auto before = one<RunRow>(c, kGetRunBrief, id, read_run, "run");
  if (!before) return before;
  auto s = c.prepare(kSetPin);
  if (!s) return std::unexpected(s.error());
  if (pin) s->bind(1, *pin);
  else s->bind_null(1);
  s->bind(2, id);
  if (auto r = s->run(); !r) return std::unexpected(r.error());
  if (auto r = tx->commit(); !r) return std::unexpected(r.error());
  impl_->log_dirty.store(true, std::memory_order_relaxed);
  const bool was = before->pin.has_value(), is = pin.has_value();
  if (was != is) impl_->pinned_bytes += is ? before->stored_bytes : -before->stored_bytes;
  before->pin = std::move(pin);
  return before;
}

Result<RunLogStats> Database::run_log_stats() {
  if (auto f = flush_runs(); !f) return std::unexpected(f.error());
  auto totals = impl_->read([&](Connection& c) -> Result<RunLogStats> {
    auto q = c.prepare(kRunTotals);
    if (!q) return std::unexpected(q.error());
    if (q->step() != SQLITE_ROW) return std::unexpected(detail::sqlite_error(c.handle(), "cannot count the runs"));
    return RunLogStats{q->integer(0), q->integer(1), q->integer(2), q->integer(3), 0};
  });
  if (!totals) return totals;
  std::lock_guard lock(impl_->write_mutex);
  totals->pruned = impl_->pruned;
  return totals;
}

// ---- whole database ---------------------------------------------------------------------------

Result<Snapshot> Database::snapshot(bool with_runs) {
  if (auto f = flush_runs(); !f) return std::unexpected(f.error());
  return impl_->read(
      [&](Connection& c) -> Result<Snapshot> {
        Snapshot snap;
        auto v = c.prepare(kUserVersion);
        if (!v) return std::unexpected(v.error());
        if (v->step() == SQLITE_ROW) snap.schema_version = static_cast<int>(v->integer(0));
        auto none = [](Statement&) {};
        auto vehicles = collect<VehicleRow>(c, kListVehiclesFull, none, read_vehicle);
        if (!vehicles) return std::unexpected(vehicles.error());
        auto setups = collect<SetupRow>(c, kListAllSetups, none, read_setup);
        if (!setups) return std::unexpected(setups.error());
        auto tracks = collect<TrackRow>(c, kListTracks, none, read_track);
        if (!tracks) return std::unexpected(tracks.error());
        snap.vehicles = std::move(*vehicles);
        snap.setups = std::move(*setups);
        snap.tracks = std::move(*tracks);
        if (with_runs) {
          auto runs = collect<RunRow>(c, kAllRuns, none, read_run);
          if (!runs) return std::unexpected(runs.error());
          snap.runs = std::move(*runs);
        }
        return snap;
      },
      true);
}

Result<void> Database::replace_all(const Snapshot& snap) {
  // Hold the run log still: nothing queued before is lost, nothing queued during the replace gets
  // an id the snapshot also uses.
  {
    std::unique_lock lock(impl_->runs_mutex);
    impl_->resume_cv.wait(lock, [&] { return !impl_->paused; });
    impl_->paused = true;
    impl_->progress_cv.wait(lock, [&] { return impl_->processed >= impl_->enqueued; });
  }
  auto result = impl_->write([&](Connection& c) -> Result<void> {
    if (auto r = c.run(kDeferForeignKeys); !r) return r;
    for (const char* sql : {kDeleteAllRuns, kDeleteAllSetups, kDeleteAllTracks, kDeleteAllVehicles, kResetSequences})
      if (auto r = c.run(sql); !r) return r;
    for (const auto& v : snap.vehicles) {
      auto s = c.prepare(kImportVehicle);
      if (!s) return std::unexpected(s.error());
      s->bind(1, v.id).bind(2, v.name).bind(3, v.document).bind(4, v.version).bind(5, v.created_at).bind(6, v.updated_at);
      if (auto r = s->run(); !r) return r;
    }
    for (const auto& x : snap.setups) {
      auto s = c.prepare(kImportSetup);
      if (!s) return std::unexpected(s.error());
      s->bind(1, x.id)
          .bind(2, x.vehicle_id)
          .bind(3, x.parent_id)
          .bind(4, x.name)
          .bind(5, x.notes)
          .bind(6, x.author)
          .bind(7, x.values_json)
          .bind(8, x.version)
          .bind(9, x.created_at)
          .bind(10, x.updated_at);
      if (auto r = s->run(); !r) return r;
    }
    for (const auto& t : snap.tracks) {
      auto s = c.prepare(kImportTrack);
      if (!s) return std::unexpected(s.error());
      s->bind(1, t.id)
          .bind(2, t.name)
          .bind(3, t.notes)
          .bind(4, t.conditions_json)
          .bind(5, t.targets_json)
          .bind(6, t.constraints_json)
          .bind(7, t.version)
          .bind(8, t.created_at)
          .bind(9, t.updated_at);
      if (auto r = s->run(); !r) return r;
    }
    for (const auto& given : snap.runs) {
      RunRow r = given;
      compact(r);
      auto s = c.prepare(kImportRun);
      if (!s) return std::unexpected(s.error());
      bind_run(*s, r);
      if (auto ok = s->run(); !ok) return ok;
    }
    // Name the broken reference rather than let COMMIT fail with "FOREIGN KEY constraint failed".
    {
      auto s = c.prepare(kForeignKeyCheck);
      if (!s) return std::unexpected(s.error());
      if (s->step() == SQLITE_ROW)
        return std::unexpected(Error{ErrorCode::invalid,
                                     "a row of " + s->text(0) + " (rowid " + std::to_string(s->integer(1)) +
                                         ") refers to a missing row of " + s->text(2),
                                     0});
    }
    return c.run(kSeedDone);
  });
  if (result && impl_->journal) {
    // Every journaled run is committed or (a failed commit's) belongs to the replaced log.
    std::lock_guard lock(impl_->runs_mutex);
    if (auto last = impl_->journal->rotate()) impl_->journal->remove_up_to(*last);
    impl_->journal_keeps_all = false;
  }
  if (result) {
    // The imported log's sizes; retention applies from the next commit.
    std::lock_guard wlock(impl_->write_mutex);
    if (auto t = impl_->read_totals(*impl_->writer_connection); !t) result = std::unexpected(t.error());
  }
  {
    std::lock_guard lock(impl_->runs_mutex);
    if (result) {
      Id next = 1;
      for (const auto& r : snap.runs) next = std::max(next, r.id + 1);
      impl_->next_run_id = next;
    }
    impl_->paused = false;
  }
  impl_->resume_cv.notify_all();
  if (!result && result.error().code == ErrorCode::database &&
      result.error().message.find("constraint") != std::string::npos)
    result.error().code = ErrorCode::invalid;  // duplicate ids, a CHECK: the snapshot's fault
  return result;
}

}  // namespace pitlane::storage
