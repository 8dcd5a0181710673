// The run journal: where an acknowledged run waits for its SQLite commit. Private to storage/.
//
// A run is acknowledged once its record is appended to the journal (one write(2) of the record:
// the kernel holds it, so it survives a crash or SIGKILL of the server, not a power loss); the
// run writer thread then commits the queued runs to the database in large group commits, off
// every request's path. The journal is a sequence of segment files next to the database,
// "<db>-runs.<n>": appends go to the current segment; a group commit that finds it past a few MiB
// starts a new one when it takes the queue (every record of the older segments is then in that
// batch or an earlier one), and once its transaction is committed the older segments are removed.
// A failed commit keeps its segments and every later one for the next open. At open, the records
// of any segment left by a crash are committed (those whose id is already in the database were
// committed before the crash) and the segments removed.
//
// A record: "PLRJ", the payload's length (u32, little-endian), its CRC-32, the payload (the
// RunRow's fields, each an i64 or a length-prefixed byte string). A record cut short by a crash
// in the middle of its write, or with a wrong CRC, ends the segment's reading: it was never
// acknowledged (its write had not returned).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "pitlane/storage/database.hpp"

namespace pitlane::storage::detail {

std::string encode_run_record(const RunRow& run);
// The same record encoded before its run has an id (outside the queue's lock), then completed.
struct PendingRecord {
  std::string bytes;
  std::uint32_t rest_crc = 0;   // of the payload after the id
  std::size_t rest_length = 0;
};
PendingRecord encode_run_record_without_id(const RunRow& run);
void set_record_id(PendingRecord& record, std::int64_t id);

class RunJournal {
 public:
  explicit RunJournal(std::string db_path) : base_(std::move(db_path) + "-runs.") {}
  ~RunJournal();
  RunJournal(const RunJournal&) = delete;
  RunJournal& operator=(const RunJournal&) = delete;

  // The records of the segments present (in segment order), and the segments' numbers.
  Result<std::vector<RunRow>> read_all(std::vector<std::uint64_t>& segments) const;
  // Removes the given segments (after their records were committed).
  void remove(const std::vector<std::uint64_t>& segments) const;
  // The file of segment n.
  std::string name_of(std::uint64_t n) const { return name(n); }
  // Opens segment `n` for appends (the one after the last present); the first segment kept.
  Result<void> open_at(std::uint64_t n) {
    oldest_ = n;
    return start(n);
  }
  // Appends one encoded record to the current segment (one write; a short write is repaired by
  // cutting the segment back). Errors: database (the disk is full, ...).
  Result<void> append(const std::string& record);
  // Starts the next segment; returns the number of the last one, which holds no more appends.
  Result<std::uint64_t> rotate();
  // Removes every segment up to and including n.
  void remove_up_to(std::uint64_t n);
  std::uint64_t current() const { return current_; }
  std::int64_t size() const { return size_; }  // of the current segment

 private:
  std::string name(std::uint64_t n) const { return base_ + std::to_string(n); }
  Result<void> start(std::uint64_t n);
  std::string base_;
  int fd_ = -1;
  std::uint64_t current_ = 0, oldest_ = 0;
  std::int64_t size_ = 0;
};

}  // namespace pitlane::storage::detail
