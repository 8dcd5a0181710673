// pitlane_load: a small HTTP/1.1 load client for pitlane-server on loopback. Keep-alive
// connections each send one request after another (one write per request) and time every answer;
// prints p50/p90/p99 latency and throughput. Bounded in requests and seconds; loopback only.
// With --get/--post (repeatable) each connection cycles through that mix of requests instead.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <thread>
#include <vector>

namespace {

struct Options {
  std::string host = "127.0.0.1";
  int port = 8080;
  int connections = 1;
  long requests = 2000;     // in all, across connections
  double max_seconds = 10;  // whichever comes first
  long warmup = 200;        // per run, not timed
  std::string path = "/api/v1/trim";
  std::string body = R"({"vehicle_id":1,"conditions":[{"speed":60,"ax":-8,"ay":0,"front_brake_share":1}]})";
  std::string token;
  struct Item {
    std::string method, path, body;
  };
  std::vector<Item> mix;  // empty: POST path with body
};

using Clock = std::chrono::steady_clock;

int connect_to(const Options& o) {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  if (fd < 0) return -1;
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<uint16_t>(o.port));
  inet_pton(AF_INET, o.host.c_str(), &addr.sin_addr);
  if (connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) {
    close(fd);
    return -1;
  }
  int one = 1;
  setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
  return fd;
}

// Sends one request and reads its response; returns the status, or -1 on a broken connection.
int exchange(int fd, const std::string& request, std::string& buffer) {
  for (std::size_t sent = 0; sent < request.size();) {
    const ssize_t n = send(fd, request.data() + sent, request.size() - sent, MSG_NOSIGNAL);
    if (n <= 0) return -1;
    sent += static_cast<std::size_t>(n);
  }
  buffer.clear();
  std::size_t header_end = std::string::npos, need = 0;
  char chunk[65536];
  for (;;) {
    const ssize_t n = recv(fd, chunk, sizeof chunk, 0);
    if (n <= 0) return -1;
    buffer.append(chunk, static_cast<std::size_t>(n));
    if (header_end == std::string::npos) {
      header_end = buffer.find("\r\n\r\n");
      if (header_end == std::string::npos) continue;
      std::size_t length = 0;
      const auto cl = buffer.find("Content-Length: ");
      if (cl != std::string::npos && cl < header_end) length = std::strtoul(buffer.c_str() + cl + 16, nullptr, 10);
      need = header_end + 4 + length;
    }
    if (buffer.size() >= need) break;
  }
  return std::atoi(buffer.c_str() + 9);  // "HTTP/1.1 200"
}

struct RunResult {
  std::vector<double> latencies_us;
  long errors = 0;
  double seconds = 0;
  int first_error = 0;  // the status of the first error (-1: a broken connection)
};

std::string render(const Options& o, const Options::Item& item) {
  std::string request = item.method + " " + item.path + " HTTP/1.1\r\nHost: " + o.host + "\r\n";
  if (!o.token.empty()) request += "Authorization: Bearer " + o.token + "\r\n";
  if (item.method == "GET") return request + "\r\n";
  return request + "Content-Type: application/json\r\nContent-Length: " + std::to_string(item.body.size()) + "\r\n\r\n" + item.body;
}

RunResult run(const Options& o) {
  std::vector<std::string> requests;
  if (o.mix.empty()) requests.push_back(render(o, {"POST", o.path, o.body}));
  for (const auto& item : o.mix) requests.push_back(render(o, item));
  std::atomic<int> first_error{0};

  std::atomic<long> issued{0};
  std::vector<std::vector<double>> per(o.connections);
  std::vector<long> errors(o.connections, 0);
  std::atomic<int> ready{0};
  std::atomic<bool> go{false};
  Clock::time_point start, deadline;
  std::vector<std::thread> threads;
  for (int c = 0; c < o.connections; ++c)
    threads.emplace_back([&, c] {
      const int fd = connect_to(o);
      std::string buffer;
      if (fd < 0) {
        ++errors[c];
        ++ready;
        return;
      }
      std::size_t k = static_cast<std::size_t>(c) % requests.size();  // connections start at different items
      for (long i = 0; i < o.warmup / o.connections + 1; ++i) exchange(fd, requests[static_cast<std::size_t>(i) % requests.size()], buffer);
      ++ready;
      while (!go) std::this_thread::yield();
      per[c].reserve(static_cast<std::size_t>(o.requests / o.connections + 16));
      while (issued.fetch_add(1) < o.requests && Clock::now() < deadline) {
        const auto t0 = Clock::now();
        const int status = exchange(fd, requests[k], buffer);
        const auto t1 = Clock::now();
        k = (k + 1) % requests.size();
        if (status < 200 || status > 299) {
          ++errors[c];
          int none = 0;
          first_error.compare_exchange_strong(none, status == 0 ? -1 : status);
          if (status < 0) break;
          continue;
        }
        per[c].push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
      }
      close(fd);
    });
  while (ready < o.connections) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  start = Clock::now();
  deadline = start + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(o.max_seconds));
  go = true;
  for (auto& t : threads) t.join();
  RunResult r;
  r.seconds = std::chrono::duration<double>(Clock::now() - start).count();
  for (int c = 0; c < o.connections; ++c) {
    r.latencies_us.insert(r.latencies_us.end(), per[c].begin(), per[c].end());
    r.errors += errors[c];
  }
  std::sort(r.latencies_us.begin(), r.latencies_us.end());
  r.first_error = first_error;
  return r;
}

double percentile(const std::vector<double>& sorted, double p) {
  if (sorted.empty()) return 0;
  const std::size_t i = std::min(sorted.size() - 1, static_cast<std::size_t>(p * static_cast<double>(sorted.size())));
  return sorted[i];
}

void usage() {
  std::fprintf(stderr,
               "usage: pitlane_load --port N [--connections N] [--requests N] [--seconds S] [--warmup N]\n"
               "                    [--path /api/v1/trim] [--body JSON] [--token T] [--host 127.0.0.1]\n"
               "                    [--get PATH]... [--post PATH JSON]...   (a mix, cycled through)\n"
               "POSTs the body on N keep-alive connections to a server on loopback; prints latency percentiles\n"
               "and throughput. The host must be a 127.x.x.x address.\n");
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) {
        usage();
        std::exit(1);
      }
      return argv[++i];
    };
    if (a == "--port") o.port = std::stoi(next());
    else if (a == "--host") o.host = next();
    else if (a == "--connections") o.connections = std::max(1, std::stoi(next()));
    else if (a == "--requests") o.requests = std::stol(next());
    else if (a == "--seconds") o.max_seconds = std::stod(next());
    else if (a == "--warmup") o.warmup = std::stol(next());
    else if (a == "--path") o.path = next();
    else if (a == "--body") o.body = next();
    else if (a == "--token") o.token = next();
    else if (a == "--get") o.mix.push_back({"GET", next(), ""});
    else if (a == "--post") {
      const std::string path = next();
      o.mix.push_back({"POST", path, next()});
    }
    else {
      usage();
      return 1;
    }
  }
  in_addr addr{};
  if (inet_pton(AF_INET, o.host.c_str(), &addr) != 1 || (ntohl(addr.s_addr) >> 24) != 127) {
    std::fprintf(stderr, "pitlane_load: %s is not a loopback address; this client loads loopback only\n", o.host.c_str());
    return 1;
  }
  o.requests = std::min(o.requests, 10'000'000L);
  o.max_seconds = std::min(o.max_seconds, 120.0);
  const RunResult r = run(o);
  const double n = static_cast<double>(r.latencies_us.size());
  const std::string what = o.mix.empty() ? "POST " + o.path : "a mix of " + std::to_string(o.mix.size()) + " requests";
  std::printf("%s: %d connection(s), %zu answers in %.2f s, %ld errors\n", what.c_str(), o.connections,
              r.latencies_us.size(), r.seconds, r.errors);
  if (r.errors) std::printf("  first error: %s %d\n", r.first_error < 0 ? "connection" : "status", r.first_error);
  std::printf("  throughput %.0f requests/s\n", n / r.seconds);
  std::printf("  latency p50 %.0f us, p90 %.0f us, p99 %.0f us, max %.0f us\n", percentile(r.latencies_us, 0.5),
              percentile(r.latencies_us, 0.9), percentile(r.latencies_us, 0.99),
              r.latencies_us.empty() ? 0.0 : r.latencies_us.back());
  return r.errors == 0 && !r.latencies_us.empty() ? 0 : 2;
}
