// The per-request deadline, header limits and stop-aware connection loop (see connection.hpp).
#include "connection.hpp"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>

namespace pitlane::server {

namespace {

thread_local ConnectionStream* t_connection = nullptr;

constexpr std::chrono::milliseconds kSlice{100};          // how often a wait looks at the stop signal
constexpr std::chrono::milliseconds kStopGrace{1500};     // a reply being written when the stop comes
constexpr std::chrono::milliseconds kLinger{1000};
constexpr std::size_t kLingerBytes = 64u << 20;
constexpr std::size_t kBufferSize = 16u << 10;
constexpr std::size_t kOutBufferSize = 16u << 10;
constexpr std::size_t kLoggedRequestLine = 200;

int poll_ms(Clock::time_point until) {
  const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(until - Clock::now());
  return static_cast<int>(std::clamp(left, std::chrono::milliseconds(1), kSlice).count());
}

std::string address_text(const sockaddr_storage& a, int& port) {
  char host[INET6_ADDRSTRLEN] = "";
  port = -1;
  if (a.ss_family == AF_INET) {
    const auto& v4 = reinterpret_cast<const sockaddr_in&>(a);
    inet_ntop(AF_INET, &v4.sin_addr, host, sizeof host);
    port = ntohs(v4.sin_port);
  } else if (a.ss_family == AF_INET6) {
    const auto& v6 = reinterpret_cast<const sockaddr_in6&>(a);
    inet_ntop(AF_INET6, &v6.sin6_addr, host, sizeof host);
    port = ntohs(v6.sin6_port);
  }
  return host;
}

}  // namespace

ConnectionStream* current_connection() { return t_connection; }

ConnectionStream::ConnectionStream(int fd, const ConnectionLimits& limits, const StopSignal& stop)
    : fd_(fd), limits_(limits), stop_signal_(stop), buf_(kBufferSize) {
  out_.reserve(kOutBufferSize);
}

bool ConnectionStream::is_readable() const {
  if (pos_ < len_) return true;
  pollfd p{fd_, POLLIN, 0};
  return ::poll(&p, 1, 0) > 0;
}

bool ConnectionStream::is_writable() const {
  if (write_failed_) return false;
  pollfd p{fd_, POLLOUT, 0};
  return ::poll(&p, 1, 0) >= 0;
}

ssize_t ConnectionStream::fill() {
  pos_ = len_ = 0;
  // A reply still buffered goes out before the wait for more of the request (an interim
  // "100 Continue", or a reply the client must read before it sends on).
  if (!out_.empty()) (void)flush();
  for (;;) {
    if (stop_signal_.stopping) {
      stop_ = ReadStop::stopping;
      return -1;
    }
    if (Clock::now() >= deadline_) {
      stop_ = ReadStop::deadline;
      return -1;
    }
    // What has arrived is taken at once; poll(2) only when nothing has (one system call a read).
    const ssize_t n = ::recv(fd_, buf_.data(), buf_.size(), MSG_DONTWAIT);
    if (n > 0) {
      len_ = static_cast<std::size_t>(n);
      return n;
    }
    if (n == 0) {
      stop_ = ReadStop::closed;
      return 0;
    }
    if (errno == EINTR) continue;
    if (errno != EAGAIN && errno != EWOULDBLOCK) {
      stop_ = ReadStop::error;
      return -1;
    }
    pollfd p{fd_, POLLIN, 0};
    const int r = ::poll(&p, 1, poll_ms(deadline_));
    if (r < 0 && errno != EINTR) {
      stop_ = ReadStop::error;
      return -1;
    }
  }
}

bool ConnectionStream::account_headers(const char* data, std::size_t n) {
  for (std::size_t i = 0; i < n; ++i) {
    if (header_lines_ == 0 && request_line_.size() < kLoggedRequestLine && data[i] != '\r' && data[i] != '\n')
      request_line_ += data[i];
    if (data[i] == '\n') {
      ++header_lines_;
      line_length_ = 0;
    } else {
      longest_line_ = std::max(longest_line_, ++line_length_);
    }
  }
  header_bytes_ += n;
  if (header_bytes_ > limits_.max_header_bytes) {
    stop_ = ReadStop::header_too_large;
    return false;
  }
  // The request line, the header lines and the blank line that ends them.
  if (header_lines_ > limits_.max_headers + 2) {
    stop_ = ReadStop::too_many_headers;
    return false;
  }
  return true;
}

ssize_t ConnectionStream::read(char* ptr, std::size_t size) {
  if (stop_ != ReadStop::none) return stop_ == ReadStop::closed ? 0 : -1;
  if (pos_ == len_) {
    const ssize_t n = fill();
    if (n <= 0) return n;
  }
  const std::size_t n = std::min(size, len_ - pos_);
  if (in_headers_ && !account_headers(buf_.data() + pos_, n)) return -1;
  std::memcpy(ptr, buf_.data() + pos_, n);
  pos_ += n;
  request_bytes_ += n;
  return static_cast<ssize_t>(n);
}

ssize_t ConnectionStream::write(const char* ptr, std::size_t size) {
  if (write_failed_) return -1;
  if (!write_deadline_) {
    write_started_ = Clock::now();
    write_deadline_ = write_started_ + limits_.write_timeout;
  }
  // httplib writes a reply's status line and headers, then its body: buffered, they leave in one
  // send(2) (one segment, one wake-up of the client) when the reply is complete (flush), before
  // the next read, or when the buffer is full.
  if (out_.size() + size <= kOutBufferSize) {
    out_.append(ptr, size);
  } else {
    if (!flush()) return -1;
    if (size <= kOutBufferSize) out_.append(ptr, size);
    else if (!send_all(ptr, size)) return -1;
  }
  response_bytes_ += size;
  return static_cast<ssize_t>(size);
}

bool ConnectionStream::flush() {
  if (out_.empty()) return !write_failed_;
  const bool ok = send_all(out_.data(), out_.size());
  out_.clear();
  return ok;
}

bool ConnectionStream::send_all(const char* ptr, std::size_t size) {
  if (write_failed_) return false;
  if (!write_deadline_) {
    write_started_ = Clock::now();
    write_deadline_ = write_started_ + limits_.write_timeout;
  }
  std::size_t sent = 0;
  while (sent < size) {
    Clock::time_point until = *write_deadline_;
    // Stopping: a reply computed during the stop is still written, but a slow reader gets only
    // kStopGrace from the stop or from the reply's first byte, whichever is later.
    if (stop_signal_.stopping)
      until = std::min(until, std::max(write_started_, Clock::time_point(Clock::duration(stop_signal_.since.load()))) + kStopGrace);
    if (Clock::now() >= until) {
      write_failed_ = true;
      return false;
    }
    // Sent at once when the socket has room (the usual case); poll(2) only when it has none.
    const ssize_t n = ::send(fd_, ptr + sent, size - sent, MSG_NOSIGNAL | MSG_DONTWAIT);
    if (n > 0) {
      sent += static_cast<std::size_t>(n);
      continue;
    }
    if (n < 0 && errno == EINTR) continue;
    if (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK) {
      write_failed_ = true;
      return false;
    }
    pollfd p{fd_, POLLOUT, 0};
    const int r = ::poll(&p, 1, poll_ms(until));
    if (r < 0 && errno != EINTR) {
      write_failed_ = true;
      return false;
    }
  }
  return true;
}

// httplib asks for both addresses with every request (REMOTE_ADDR, LOCAL_ADDR...): looked up once
// a connection, they stay what they were.
void ConnectionStream::get_remote_ip_and_port(std::string& ip, int& port) const {
  if (!remote_known_) {
    sockaddr_storage a{};
    socklen_t len = sizeof a;
    if (::getpeername(fd_, reinterpret_cast<sockaddr*>(&a), &len) == 0) remote_ip_ = address_text(a, remote_port_);
    remote_known_ = true;
  }
  ip = remote_ip_;
  port = remote_port_;
}

void ConnectionStream::get_local_ip_and_port(std::string& ip, int& port) const {
  if (!local_known_) {
    sockaddr_storage a{};
    socklen_t len = sizeof a;
    if (::getsockname(fd_, reinterpret_cast<sockaddr*>(&a), &len) == 0) local_ip_ = address_text(a, local_port_);
    local_known_ = true;
  }
  ip = local_ip_;
  port = local_port_;
}

bool ConnectionStream::wait_for_request(std::chrono::milliseconds idle) {
  if (!flush()) return false;
  if (pos_ < len_) return true;
  const auto until = Clock::now() + idle;
  while (!stop_signal_.stopping && Clock::now() < until) {
    pollfd p{fd_, POLLIN, 0};
    const int r = ::poll(&p, 1, poll_ms(until));
    if (r > 0) return true;
    if (r < 0 && errno != EINTR) return false;
  }
  return false;
}

void ConnectionStream::begin_request() {
  deadline_ = Clock::now() + limits_.request_timeout;
  write_deadline_.reset();
  in_headers_ = true;
  header_bytes_ = header_lines_ = line_length_ = longest_line_ = 0;
  request_bytes_ = response_bytes_ = 0;
  request_line_.clear();
  close_after_ = linger_ = false;
  request_ = nullptr;
}

void ConnectionStream::headers_done(httplib::Request& req) {
  in_headers_ = false;
  request_ = &req;
  // Ranges are ignored (RFC 9110 allows it): httplib would cut a JSON reply to the range asked.
  req.ranges.clear();
}

void ConnectionStream::close_after_reply(bool linger) {
  close_after_ = true;
  linger_ = linger_ || linger;
  if (request_) {
    // httplib writes "Connection: close" when the request says so.
    request_->headers.erase("Connection");
    request_->headers.emplace("Connection", "close");
  }
}

void ConnectionStream::linger_close() {
  (void)flush();
  ::shutdown(fd_, SHUT_WR);
  // A client that sends its whole body before it reads (most do) reads the reply once it is done:
  // its body is dropped until then, within the request's deadline and kLingerBytes.
  const auto until = std::max(Clock::now() + kLinger, deadline_);
  std::size_t dropped = 0;
  char scratch[16384];
  while (dropped < kLingerBytes && !stop_signal_.stopping && Clock::now() < until) {
    pollfd p{fd_, POLLIN, 0};
    const int r = ::poll(&p, 1, poll_ms(until));
    if (r < 0 && errno != EINTR) break;
    if (r <= 0) continue;
    const ssize_t n = ::recv(fd_, scratch, sizeof scratch, MSG_DONTWAIT);
    if (n == 0) break;
    if (n < 0) {
      if (errno == EINTR || errno == EAGAIN || errno == EWOULDBLOCK) continue;
      break;
    }
    dropped += static_cast<std::size_t>(n);
  }
}

bool ConnectionStream::client_gone() const {
  if (pos_ < len_) return false;
  pollfd p{fd_, POLLIN | POLLRDHUP, 0};
  if (::poll(&p, 1, 0) <= 0) return false;
  if (p.revents & (POLLERR | POLLHUP | POLLRDHUP)) return true;
  char c;
  return ::recv(fd_, &c, 1, MSG_PEEK | MSG_DONTWAIT) == 0;
}

bool Server::process_and_close_socket(int sock) {
  if (nodelay_) {
    int one = 1;
    ::setsockopt(sock, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
  }
  ConnectionStream conn(sock, limits_, stop_);
  t_connection = &conn;
  bool ok = false;
  for (std::size_t served = 0; served < limits_.max_requests; ++served) {
    if (stop_.stopping || svr_sock_ == INVALID_SOCKET) break;
    // A new connection that says nothing is closed as soon as a slow request would be.
    const auto idle = served == 0 ? std::min(limits_.keep_alive_timeout, limits_.request_timeout) : limits_.keep_alive_timeout;
    if (!conn.wait_for_request(idle)) break;
    conn.begin_request();
    bool connection_closed = false;
    ok = process_request(conn, served + 1 == limits_.max_requests, connection_closed,
                         [&conn](httplib::Request& req) { conn.headers_done(req); });
    // Nothing written and the request unread (a deadline or a limit during the request line):
    // the handler may still say why, before the connection is closed.
    if (!ok && conn.response_bytes() == 0 && conn.request_bytes() > 0 && unread_) unread_(conn);
    if (!conn.flush()) break;  // the reply (normally sent already, by the logger's flush)
    if (!ok || connection_closed || conn.closing() || conn.read_stop() != ReadStop::none) break;
  }
  if (conn.lingering() && !stop_.stopping) conn.linger_close();
  (void)conn.flush();
  t_connection = nullptr;
  ::shutdown(sock, SHUT_RDWR);
  ::close(sock);
  return ok;
}

}  // namespace pitlane::server
