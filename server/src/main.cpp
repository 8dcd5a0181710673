// pitlane-server: the team database and the trim service over HTTP/JSON (see server/README.md).
#include <CLI/CLI.hpp>
#include <pthread.h>
#include <signal.h>
#include <sys/uio.h>
#include <unistd.h>

#include <atomic>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <mutex>
#include <thread>

#include "auth.hpp"
#include "http_server.hpp"
#include "pitlane/api/service.hpp"
#include "pitlane/storage/database.hpp"

namespace {

using namespace pitlane;

constexpr int kExitOk = 0;
constexpr int kExitUsage = 1;
constexpr int kExitFailure = 2;

std::mutex g_log_mutex;

// One line at a time on stderr, whole, whatever the threads.
void log_line(const std::string& line) {
  iovec parts[2] = {{const_cast<char*>(line.data()), line.size()}, {const_cast<char*>("\n"), 1}};
  std::lock_guard lock(g_log_mutex);
  (void)!::writev(STDERR_FILENO, parts, 2);
}

void log_error(const Error& e) {
  std::string s = "pitlane-server: " + e.message;
  for (const auto& i : e.issues) s += "\n  " + (i.path.empty() ? "" : i.path + ": ") + i.message;
  log_line(s);
}

std::size_t parse_size(const std::string& text) {
  // "1048576", "1MiB", "512KiB"
  std::size_t pos = 0;
  const unsigned long long n = std::stoull(text, &pos);
  const std::string unit = text.substr(pos);
  if (unit.empty() || unit == "B") return n;
  if (unit == "KiB" || unit == "K") return n << 10;
  if (unit == "MiB" || unit == "M") return n << 20;
  if (unit == "GiB" || unit == "G") return n << 30;
  throw CLI::ValidationError("size", "'" + text + "': a size is bytes, or with KiB, MiB, GiB");
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"pitlane-server: the team database and trim service over HTTP/JSON (API under /api/v1)"};
  app.set_version_flag("--version", std::string("pitlane-server ") + PITLANE_VERSION);
  server::ServerOptions options;
  std::string db_path = "./pitlane.db", tokens_path, web_dir, max_body = "1MiB", max_import_body = "32MiB";
  std::string new_token_name, role = "viewer";
  bool hash_token = false;
  api::ServiceLimits limits;
  std::string runs_max_bytes = "12MiB";
  double runs_max_age_days = 365;
  bool fsync_runs = false;
  app.add_option("--db", db_path, "SQLite database file; created and seeded with the reference bike when new")->capture_default_str();
  app.add_option("--bind", options.bind, "address to listen on; without --tokens only a loopback address")->capture_default_str();
  app.add_option("--port", options.port, "TCP port; 0 picks a free one (printed)")->capture_default_str()->check(CLI::Range(0, 65535));
  app.add_option("--threads", options.threads, "worker threads; an open keep-alive connection holds one")
      ->capture_default_str()
      ->check(CLI::Range(1, 1024));
  app.add_option("--tokens", tokens_path, "tokens file (lines 'NAME ROLE sha256:HEX'): bearer tokens with roles viewer, engineer, admin");
#ifdef PITLANE_DEFAULT_WEB_DIR
  const std::string default_web_dir = PITLANE_DEFAULT_WEB_DIR;
#else
  const std::string default_web_dir;
#endif
  app.add_option("--web", web_dir,
                 "directory of static files served at / (default: the pit-lane page staged by the build, " +
                     (default_web_dir.empty() ? std::string("none") : default_web_dir) + ")")
      ->check(CLI::ExistingDirectory);
  app.add_option("--max-body", max_body, "largest request body, except POST /import (413 beyond)")->capture_default_str();
  app.add_option("--max-import-body", max_import_body, "largest POST /import body")->capture_default_str();
  app.add_option("--runs-max-age-days", runs_max_age_days,
                 "runs older than this are deleted (pinned ones kept); 0 keeps them whatever their age")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 36500.0));
  app.add_option("--runs-max-bytes", runs_max_bytes,
                 "the run log's size: the oldest unpinned runs are deleted beyond it; at most 3/8 of --max-import-body, so "
                 "that an export always imports")
      ->capture_default_str();
  app.add_flag("--fsync-runs", fsync_runs,
               "wait for an fsync before answering a computation (its run then survives a power loss too; by default "
               "it survives a crash or SIGKILL of the server). Edits always wait for one");
  app.add_option("--max-json-depth", limits.max_json_depth, "deepest nesting of a JSON body")->capture_default_str()->check(CLI::Range(2, 512));
  app.add_option("--max-sweep-points", limits.max_sweep_points, "most points of one sweep")->capture_default_str();
  app.add_option("--max-trim-seconds", limits.max_trim_seconds, "longest a trim request may solve (503 beyond)")
      ->capture_default_str()
      ->check(CLI::Range(0.01, 3600.0));
  app.add_option("--max-simulate-seconds", limits.max_simulate_seconds,
                 "longest a simulation (POST /simulate, /chatter) may compute (503 beyond)")
      ->capture_default_str()
      ->check(CLI::Range(0.1, 3600.0));
  app.add_option("--max-optimize-seconds", limits.max_optimize_seconds,
                 "longest an optimisation may take from its arrival, its wait for the optimiser included")
      ->capture_default_str()
      ->check(CLI::Range(0.05, 3600.0));
  app.add_option("--keep-alive-timeout", options.keep_alive_timeout_s, "seconds an idle connection is kept open")
      ->capture_default_str()
      ->check(CLI::Range(0.1, 600.0));
  app.add_option("--request-timeout", options.request_timeout_s,
                 "seconds a client has to send a whole request (request line, headers and body: a deadline, not a timeout per read)")
      ->capture_default_str()
      ->check(CLI::Range(0.1, 3600.0));
  app.add_option("--max-headers", options.max_headers, "most header lines of a request (431 beyond)")->capture_default_str()->check(CLI::Range(8, 10000));
  app.add_option("--max-header-bytes", options.max_header_bytes, "largest request line and headers together, in bytes (431 beyond)")
      ->capture_default_str()
      ->check(CLI::Range(1024, 1 << 20));
  app.add_option("--new-token", new_token_name,
                 "print a tokens-file line for a new random token of NAME (with --role) on stdout, the token on stderr, and exit");
  app.add_option("--role", role, "role of --new-token / --hash-token: viewer, engineer or admin")->capture_default_str();
  app.add_flag("--hash-token", hash_token, "read a token (at least 16 characters) on stdin, print its tokens-file line for NAME=--new-token or 'user', and exit");
  try {
    app.parse(argc, argv);
    options.max_body = parse_size(max_body);
    options.max_import_body = parse_size(max_import_body);
    limits.runs_max_bytes = static_cast<std::int64_t>(runs_max_bytes == "0" ? 0 : parse_size(runs_max_bytes));
    limits.runs_max_age_seconds = static_cast<std::int64_t>(runs_max_age_days * 86400.0);
    // An export writes a large result as base64 of its deflated bytes (4/3 of what the log holds):
    // a log of 3/8 of the import limit exports in half of it, the rest for vehicles, setups, tracks.
    if (limits.runs_max_bytes == 0 || limits.runs_max_bytes > static_cast<std::int64_t>(options.max_import_body) / 8 * 3)
      throw std::runtime_error("--runs-max-bytes must be from 1 to 3/8 of --max-import-body (" +
                               std::to_string(options.max_import_body / 8 * 3) +
                               " bytes), so that an export of this server always imports into one with the same limits");
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? kExitOk : kExitUsage;
  } catch (const std::exception& e) {
    std::cerr << "pitlane-server: " << e.what() << "\n";
    return kExitUsage;
  }

  if (!new_token_name.empty() || hash_token) {
    auto r = server::role_from_name(role);
    if (!r) {
      std::cerr << "pitlane-server: --role must be viewer, engineer or admin\n";
      return kExitUsage;
    }
    const std::string name = new_token_name.empty() ? "user" : new_token_name;
    if (name.find_first_of(" \t\n") != std::string::npos) {
      std::cerr << "pitlane-server: a token's name is one word\n";
      return kExitUsage;
    }
    std::string token;
    if (hash_token) {
      std::getline(std::cin, token);
      if (token.size() < 16) {
        std::cerr << "pitlane-server: a token needs at least 16 characters\n";
        return kExitUsage;
      }
    } else {
      auto t = server::random_token();
      if (!t) {
        log_error(t.error());
        return kExitFailure;
      }
      token = *t;
      std::cerr << "token for " << name << " (" << role << "): " << token << "\n"
                << "(give it to " << name << "; the tokens file keeps only its hash)\n";
    }
    std::cout << server::token_line(name, *r, token) << "\n";
    return kExitOk;
  }

  std::shared_ptr<const server::TokenTable> tokens;
  if (!tokens_path.empty()) {
    auto t = server::TokenTable::load(tokens_path);
    if (!t) {
      log_error(t.error());
      return kExitFailure;
    }
    tokens = std::make_shared<const server::TokenTable>(std::move(*t));
  } else if (!server::is_loopback(options.bind)) {
    log_line("pitlane-server: refusing to listen on " + options.bind +
             " without --tokens: open access is for loopback only (127.0.0.1, ::1). Create a tokens file with "
             "--new-token NAME --role ROLE and start with --tokens FILE.");
    return kExitUsage;
  }
  if (web_dir.empty() && !default_web_dir.empty()) {
    // The page the build staged; a server copied elsewhere without it serves the API alone.
    std::error_code ec;
    if (std::filesystem::is_regular_file(std::filesystem::path(default_web_dir) / "index.html", ec)) web_dir = default_web_dir;
    else log_line("pitlane-server: no web page at " + default_web_dir + " (give --web DIR): serving the API only");
  }
  if (!web_dir.empty()) options.web_dir = web_dir;

  // Signals are taken by one thread with sigwait; every other thread, started after this, has them
  // blocked, so a SIGTERM never interrupts a request half-way.
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);
  signal(SIGPIPE, SIG_IGN);  // a client that hangs up mid-response is not a reason to die

  storage::Options db_options;
  db_options.retention = {limits.runs_max_age_seconds, limits.runs_max_bytes};
  db_options.fsync_runs = fsync_runs;
  db_options.on_background_error = [](const std::string& message) { log_line("pitlane-server: " + message); };
  auto db = storage::Database::open(db_path, db_options);
  if (!db) {
    log_line("pitlane-server: " + db.error().message);
    return kExitFailure;
  }
  int exit_code = kExitOk;
  {
    api::Service service(**db, limits);
    auto seeded = service.seed_if_new();
    if (!seeded) {
      log_error(seeded.error().error);
      return kExitFailure;
    }
    if (*seeded)
      log_line("pitlane-server: new database " + db_path +
               ": seeded with the reference bike (vehicle 1), the seed paper's reference setup (setup 1) and its four "
               "cases as tracks 1-4 (one case each)");

    server::HttpServer http(service, options, tokens, log_line);
    auto port = http.bind();
    if (!port) {
      log_error(port.error());
      return kExitFailure;
    }
    const std::string host = options.bind.find(':') != std::string::npos ? "[" + options.bind + "]" : options.bind;
    log_line("pitlane-server " + std::string(PITLANE_VERSION) + ": listening on http://" + host + ":" +
             std::to_string(*port) + "/ (API http://" + host + ":" + std::to_string(*port) + "/api/v1, database " +
             db_path + ", " + (tokens ? std::to_string(tokens->size()) + " token(s) from " + tokens_path : "open access on loopback") +
             ", " + std::to_string(options.threads) + " threads)");

    std::atomic<bool> signalled{false};
    std::thread waiter([&] {
      int sig = 0;
      sigwait(&signals, &sig);
      signalled = true;
      log_line(std::string("pitlane-server: ") + (sig == SIGINT ? "SIGINT" : "SIGTERM") +
               ": stopping; requests in flight finish first");
      http.stop();
    });
    http.serve();
    // serve() also returns if listening fails: wake the waiter so it can be joined.
    if (!signalled) pthread_kill(waiter.native_handle(), SIGTERM);
    waiter.join();
  }
  db->reset();  // commits the queued runs and closes the database
  log_line("pitlane-server: database closed; bye");
  return exit_code;
}
