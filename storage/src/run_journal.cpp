#include "run_journal.hpp"

#include <fcntl.h>
#include <unistd.h>
#include <zlib.h>

#include <algorithm>
#include <bit>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <optional>

namespace pitlane::storage::detail {
namespace {

constexpr char kMagic[4] = {'P', 'L', 'R', 'J'};
constexpr std::size_t kHeader = 12;
constexpr std::uint32_t kMaxPayload = 1u << 30;

void put_u32(std::string& out, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) out.push_back(static_cast<char>((v >> (8 * i)) & 0xff));
}
void put_i64(std::string& out, std::int64_t value) {
  const auto v = static_cast<std::uint64_t>(value);
  for (int i = 0; i < 8; ++i) out.push_back(static_cast<char>((v >> (8 * i)) & 0xff));
}
void put_bytes(std::string& out, std::string_view s) {
  put_i64(out, static_cast<std::int64_t>(s.size()));
  out.append(s);
}
void put_optional(std::string& out, const std::optional<std::int64_t>& v) {
  put_i64(out, v ? 1 : 0);
  put_i64(out, v.value_or(0));
}

std::uint32_t get_u32(const char* p) {
  std::uint32_t v = 0;
  for (int i = 0; i < 4; ++i) v |= static_cast<std::uint32_t>(static_cast<unsigned char>(p[i])) << (8 * i);
  return v;
}

// Reads the payload's fields in order; any overrun makes the record unreadable.
class Reader {
 public:
  explicit Reader(std::string_view data) : data_(data) {}
  bool ok() const { return ok_; }
  std::int64_t i64() {
    if (data_.size() - at_ < 8) return fail();
    std::uint64_t v = 0;
    for (int i = 0; i < 8; ++i) v |= static_cast<std::uint64_t>(static_cast<unsigned char>(data_[at_ + i])) << (8 * i);
    at_ += 8;
    return static_cast<std::int64_t>(v);
  }
  std::string bytes() {
    const std::int64_t n = i64();
    if (!ok_ || n < 0 || static_cast<std::uint64_t>(n) > data_.size() - at_) return fail(), std::string();
    std::string s(data_.substr(at_, static_cast<std::size_t>(n)));
    at_ += static_cast<std::size_t>(n);
    return s;
  }
  std::optional<std::int64_t> optional() {
    const std::int64_t has = i64(), v = i64();
    return has ? std::optional(v) : std::nullopt;
  }
  bool at_end() const { return at_ == data_.size(); }

 private:
  std::int64_t fail() {
    ok_ = false;
    at_ = data_.size();
    return 0;
  }
  std::string_view data_;
  std::size_t at_ = 0;
  bool ok_ = true;
};

std::optional<RunRow> decode(std::string_view payload) {
  Reader in(payload);
  RunRow r;
  r.id = in.i64();
  const std::int64_t kind = in.i64();
  if (kind < 0 || kind > static_cast<std::int64_t>(RunKind::frf)) return std::nullopt;
  r.kind = static_cast<RunKind>(kind);
  r.status = in.bytes();
  r.request_json = in.bytes();
  r.result_json = in.bytes();
  r.duration_s = std::bit_cast<double>(in.i64());
  r.created_at = in.bytes();
  r.vehicle_id = in.optional();
  r.vehicle_version = in.optional();
  r.setup_id = in.optional();
  r.setup_version = in.optional();
  r.track_id = in.optional();
  r.model_version = in.bytes();
  const std::int64_t pinned = in.i64();
  std::string pin = in.bytes();
  if (pinned) r.pin = std::move(pin);
  r.result_deflated = in.bytes();
  r.result_bytes = in.i64();
  r.stored_bytes = in.i64();
  if (!in.ok() || !in.at_end()) return std::nullopt;
  return r;
}

Error io_error(const std::string& what) { return Error{ErrorCode::database, what + ": " + std::strerror(errno), 0}; }

}  // namespace

// The payload starts with the id: encoded without it (before the id is known, outside the
// queue's lock), the record is completed by set_record_id with the CRC of the id's 8 bytes
// combined with that of the rest (crc32_combine), the same CRC as of the whole payload.
PendingRecord encode_run_record_without_id(const RunRow& r) {
  PendingRecord out;
  std::string& record = out.bytes;
  record.reserve(kHeader + 256 + r.request_json.size() + r.result_json.size() + r.result_deflated.size());
  record.append(kMagic, 4);
  put_u32(record, 0);  // the payload's length
  put_u32(record, 0);  // its CRC
  put_i64(record, 0);  // the id
  put_i64(record, static_cast<std::int64_t>(r.kind));
  put_bytes(record, r.status);
  put_bytes(record, r.request_json);
  put_bytes(record, r.result_json);
  put_i64(record, std::bit_cast<std::int64_t>(r.duration_s));
  put_bytes(record, r.created_at);
  put_optional(record, r.vehicle_id);
  put_optional(record, r.vehicle_version);
  put_optional(record, r.setup_id);
  put_optional(record, r.setup_version);
  put_optional(record, r.track_id);
  put_bytes(record, r.model_version);
  put_i64(record, r.pin ? 1 : 0);
  put_bytes(record, r.pin.value_or(""));
  put_bytes(record, r.result_deflated);
  put_i64(record, r.result_bytes);
  put_i64(record, r.stored_bytes);
  const std::size_t payload = record.size() - kHeader;
  const std::uint32_t length = static_cast<std::uint32_t>(payload);
  for (int i = 0; i < 4; ++i) record[4 + i] = static_cast<char>((length >> (8 * i)) & 0xff);
  const std::size_t rest = payload - 8;
  out.rest_crc = static_cast<std::uint32_t>(
      crc32(0L, reinterpret_cast<const Bytef*>(record.data() + kHeader + 8), static_cast<uInt>(rest)));
  out.rest_length = rest;
  return out;
}

void set_record_id(PendingRecord& record, std::int64_t id) {
  char* p = record.bytes.data();
  const auto v = static_cast<std::uint64_t>(id);
  for (int i = 0; i < 8; ++i) p[kHeader + i] = static_cast<char>((v >> (8 * i)) & 0xff);
  const uLong id_crc = crc32(0L, reinterpret_cast<const Bytef*>(p + kHeader), 8);
  const auto crc = static_cast<std::uint32_t>(crc32_combine(id_crc, record.rest_crc, static_cast<z_off_t>(record.rest_length)));
  for (int i = 0; i < 4; ++i) p[8 + i] = static_cast<char>((crc >> (8 * i)) & 0xff);
}

std::string encode_run_record(const RunRow& r) {
  PendingRecord record = encode_run_record_without_id(r);
  set_record_id(record, r.id);
  return std::move(record.bytes);
}

RunJournal::~RunJournal() {
  if (fd_ >= 0) ::close(fd_);
}

Result<std::vector<RunRow>> RunJournal::read_all(std::vector<std::uint64_t>& segments) const {
  namespace fs = std::filesystem;
  segments.clear();
  const fs::path base(base_);
  fs::path dir = base.parent_path();
  if (dir.empty()) dir = ".";
  const std::string prefix = base.filename().string();
  std::error_code ec;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    if (name.size() <= prefix.size() || name.compare(0, prefix.size(), prefix) != 0) continue;
    const std::string number = name.substr(prefix.size());
    if (number.size() > 19 || !std::all_of(number.begin(), number.end(), [](char c) { return c >= '0' && c <= '9'; }))
      continue;
    segments.push_back(std::stoull(number));
  }
  if (ec) return std::unexpected(Error{ErrorCode::database, "cannot list the run journal's folder: " + ec.message(), 0});
  std::sort(segments.begin(), segments.end());
  std::vector<RunRow> runs;
  for (const std::uint64_t n : segments) {
    std::ifstream in(name(n), std::ios::binary);
    if (!in) return std::unexpected(io_error("cannot read the run journal '" + name(n) + "'"));
    const std::string data((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    std::size_t at = 0;
    while (data.size() - at >= kHeader && std::memcmp(data.data() + at, kMagic, 4) == 0) {
      const std::uint32_t length = get_u32(data.data() + at + 4), crc = get_u32(data.data() + at + 8);
      if (length > kMaxPayload || data.size() - at - kHeader < length) break;  // cut short
      const std::string_view payload(data.data() + at + kHeader, length);
      if (crc32(0L, reinterpret_cast<const Bytef*>(payload.data()), static_cast<uInt>(payload.size())) != crc) break;
      auto run = decode(payload);
      if (!run) break;
      runs.push_back(std::move(*run));
      at += kHeader + length;
    }
  }
  return runs;
}

void RunJournal::remove(const std::vector<std::uint64_t>& segments) const {
  for (const std::uint64_t n : segments) ::unlink(name(n).c_str());
}

Result<void> RunJournal::start(std::uint64_t n) {
  const int fd = ::open(name(n).c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_APPEND | O_CLOEXEC, 0644);
  if (fd < 0) return std::unexpected(io_error("cannot create the run journal '" + name(n) + "'"));
  if (fd_ >= 0) ::close(fd_);
  fd_ = fd;
  current_ = n;
  size_ = 0;
  return {};
}

Result<void> RunJournal::append(const std::string& record) {
  if (fd_ < 0) return std::unexpected(Error{ErrorCode::database, "the run journal is not open", 0});
  std::size_t done = 0;
  while (done < record.size()) {
    const ssize_t n = ::write(fd_, record.data() + done, record.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      const Error e = io_error("cannot append to the run journal '" + name(current_) + "'");
      // A partial record would hide every later one from the reading at open: cut it off.
      if (done > 0 && ::ftruncate(fd_, size_) != 0) {
        ::close(fd_);
        fd_ = -1;
      }
      return std::unexpected(e);
    }
    done += static_cast<std::size_t>(n);
  }
  size_ += static_cast<std::int64_t>(record.size());
  return {};
}

Result<std::uint64_t> RunJournal::rotate() {
  const std::uint64_t last = current_;
  if (auto r = start(current_ + 1); !r) return std::unexpected(r.error());
  return last;
}

void RunJournal::remove_up_to(std::uint64_t n) {
  for (; oldest_ <= n; ++oldest_) ::unlink(name(oldest_).c_str());
}

}  // namespace pitlane::storage::detail
