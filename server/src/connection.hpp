// The server's own connection handling on cpp-httplib: a socket stream that gives each request a
// total deadline (httplib's read timeout is per read, so a client sending a byte every few seconds
// held a thread for ever), bounds the request line and headers, writes each response within a
// total deadline, notices a stop at once, and tells a computation whether its client is still there.
#pragma once

#include <httplib.h>

#include <atomic>
#include <chrono>
#include <cstddef>
#include <functional>
#include <optional>
#include <string>
#include <vector>

namespace pitlane::server {

using Clock = std::chrono::steady_clock;

struct ConnectionLimits {
  std::chrono::milliseconds request_timeout{10000};    // the request line, headers and body, in total
  std::chrono::milliseconds write_timeout{10000};      // one response, in total
  std::chrono::milliseconds keep_alive_timeout{5000};  // the wait for a connection's next request
  std::size_t max_header_bytes = 32u << 10;            // request line and headers together
  std::size_t max_headers = 100;                       // header lines
  std::size_t max_header_line = 8192;                  // httplib's CPPHTTPLIB_HEADER_MAX_LENGTH (built into the library)
  std::size_t max_requests = 10000;                    // per connection
};

// Shared by the server and its connections: set once by stop().
struct StopSignal {
  std::atomic<bool> stopping{false};
  std::atomic<Clock::rep> since{0};  // Clock ticks of the stop, for the grace of replies being written
  void raise() {
    since = Clock::now().time_since_epoch().count();
    stopping = true;
  }
};

// Why reading a request stopped early.
enum class ReadStop {
  none,
  deadline,           // the request did not arrive within the request timeout
  header_too_large,   // more than max_header_bytes before the blank line
  too_many_headers,   // more than max_headers header lines
  stopping,           // the server is stopping
  closed,             // the client closed the connection
  error,              // a socket error
};

class ConnectionStream final : public httplib::Stream {
 public:
  ConnectionStream(int fd, const ConnectionLimits& limits, const StopSignal& stop);

  bool is_readable() const override;
  bool is_writable() const override;
  ssize_t read(char* ptr, std::size_t size) override;
  ssize_t write(const char* ptr, std::size_t size) override;
  // Sends what write() buffered (false: the reply could not be written within its deadline).
  bool flush();
  void get_remote_ip_and_port(std::string& ip, int& port) const override;
  void get_local_ip_and_port(std::string& ip, int& port) const override;
  int socket() const override { return fd_; }

  // Waits up to `idle` for the first byte of the next request (false: idle, closed or stopping).
  bool wait_for_request(std::chrono::milliseconds idle);
  // A new request starts: its deadline runs from now; the request line and headers are counted.
  void begin_request();
  // httplib has parsed the headers (its setup_request hook): what follows is the body.
  void headers_done(httplib::Request& req);
  bool in_headers() const { return in_headers_; }

  ReadStop read_stop() const { return stop_; }
  // The longest line of the request line and headers so far (httplib refuses one over 8192 as 400).
  std::size_t longest_header_line() const { return longest_line_; }
  std::size_t header_lines() const { return header_lines_; }  // lines ended so far (0: still the request line)
  std::size_t request_bytes() const { return request_bytes_; }
  std::size_t response_bytes() const { return response_bytes_; }
  // The request line as far as it was read, for the log of a request httplib never parsed.
  const std::string& request_line() const { return request_line_; }
  Clock::time_point deadline() const { return deadline_; }

  // The request being served (set by headers_done): its headers may be edited before the reply.
  httplib::Request* request() const { return request_; }

  // The connection is closed after this reply: part of the request (a body) was left unread, or
  // its framing cannot be trusted. `linger`: read and drop what the client still sends for a
  // moment before closing, so that it receives the reply rather than a reset.
  void close_after_reply(bool linger);
  bool closing() const { return close_after_; }
  bool lingering() const { return linger_; }
  // After the last reply: shut down the sending side and drop what arrives until the client
  // closes, the request's deadline (at least a second) or 64 MiB, then the caller closes the socket.
  void linger_close();

  // Whether the client has gone (closed or shut down its side), without waiting: a long
  // computation stops for a client that left. A pipelined request already read counts as present.
  bool client_gone() const;

 private:
  ssize_t fill();
  bool send_all(const char* ptr, std::size_t size);
  bool account_headers(const char* data, std::size_t n);

  int fd_;
  const ConnectionLimits& limits_;
  const StopSignal& stop_signal_;
  std::vector<char> buf_;
  std::size_t pos_ = 0, len_ = 0;
  std::string out_;  // written, not sent yet (at most kOutBufferSize)
  mutable std::string remote_ip_, local_ip_;
  mutable int remote_port_ = -1, local_port_ = -1;
  mutable bool remote_known_ = false, local_known_ = false;

  Clock::time_point deadline_{};
  std::optional<Clock::time_point> write_deadline_;
  Clock::time_point write_started_{};
  bool in_headers_ = false;
  std::size_t header_bytes_ = 0, header_lines_ = 0, line_length_ = 0, longest_line_ = 0;
  std::size_t request_bytes_ = 0, response_bytes_ = 0;
  std::string request_line_;
  ReadStop stop_ = ReadStop::none;
  bool write_failed_ = false;
  bool close_after_ = false, linger_ = false;
  httplib::Request* request_ = nullptr;
};

// The connection whose request this thread is serving (null outside a connection, e.g. in the
// fuzzer's direct calls).
ConnectionStream* current_connection();

// httplib's Server with its per-connection loop replaced (process_and_close_socket is virtual):
// the loop runs on ConnectionStream, calls httplib's request processing (process_request, a
// protected member) for each request, and ends at once when the server stops.
class Server final : public httplib::Server {
 public:
  // Called when a request could not be read at all (httplib gave up before replying: a deadline
  // or a size limit during the request line): may write a reply with the stream.
  using UnreadHandler = std::function<void(ConnectionStream&)>;

  Server(ConnectionLimits limits, StopSignal& stop) : limits_(limits), stop_(stop) {}
  void set_unread_handler(UnreadHandler h) { unread_ = std::move(h); }
  void set_tcp_nodelay_on_accept(bool on) { nodelay_ = on; }
  const ConnectionLimits& limits() const { return limits_; }

 private:
  bool process_and_close_socket(int sock) override;

  ConnectionLimits limits_;
  StopSignal& stop_;
  UnreadHandler unread_;
  bool nodelay_ = true;
};

}  // namespace pitlane::server
