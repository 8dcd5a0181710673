// Routes, access control, request checks, problem+json and the access log on cpp-httplib.
#include "http_server.hpp"

#include <arpa/inet.h>
#include <httplib.h>
#include <sys/stat.h>

#include <atomic>
#include <charconv>
#include <chrono>
#include <climits>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <thread>

#include "connection.hpp"

namespace pitlane::server {

namespace {

using api::json;
using api::Outcome;

// What the access log and the error pages need of the request being served. httplib serves a
// connection's requests one after another on one worker thread, from the pre-routing handler to
// the logger, so a thread-local is the request's own.
struct RequestState {
  bool active = false;
  std::string id;
  std::chrono::steady_clock::time_point start;
  std::string user;
  std::string internal_detail;  // the cause of a 500, for the log only
};
thread_local RequestState t_request;

std::string process_prefix() {
  std::random_device rd;
  char buf[16];
  std::snprintf(buf, sizeof buf, "%06x", static_cast<unsigned>(rd()) & 0xffffffu);
  return buf;
}

std::string new_request_id() {
  static const std::string prefix = process_prefix();
  static std::atomic<std::uint64_t> counter{0};
  return prefix + "-" + std::to_string(++counter);
}

// A client may bring its own id (a proxy's, a script's) if it is short and plain.
bool acceptable_request_id(const std::string& id) {
  if (id.empty() || id.size() > 64) return false;
  for (char c : id)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_' || c == '.')) return false;
  return true;
}

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

std::string trim(std::string_view s) {
  const auto a = s.find_first_not_of(" \t");
  if (a == std::string_view::npos) return "";
  const auto b = s.find_last_not_of(" \t");
  return std::string(s.substr(a, b - a + 1));
}

// The media type of a Content-Type or Accept item, lower case, without parameters.
std::string media_type(std::string_view value) {
  const auto semi = value.find(';');
  return lower(trim(value.substr(0, semi)));
}

std::string iso_now() { return storage::now_iso8601(); }

// An entity tag of a version: "3". Appends, not "\"" + ...: GCC 12 warns falsely (-Wrestrict).
std::string etag(std::int64_t version) {
  std::string s(1, '"');
  s += std::to_string(version);
  s += '"';
  return s;
}

struct Context {
  const httplib::Request& req;
  std::string_view body;  // the request's body, read (within its limit) before the handler runs
  std::vector<std::int64_t> ids;
  std::optional<std::int64_t> if_match;
  api::Caller caller;
  bool csv = false;
  api::Interrupt interrupt;   // the client is gone: a computation stops
  const json* limits = nullptr;  // GET /limits
};

using Handler = std::function<Outcome(api::Service&, Context&)>;

struct Route {
  RouteInfo info;
  std::vector<std::string> segments;
  Handler handler;
};

std::vector<std::string> split_path(std::string_view path) {
  std::vector<std::string> out;
  if (path.empty()) return out;
  std::size_t start = path.front() == '/' ? 1 : 0;
  while (true) {
    const auto slash = path.find('/', start);
    out.emplace_back(path.substr(start, slash == std::string_view::npos ? std::string_view::npos : slash - start));
    if (slash == std::string_view::npos) break;
    start = slash + 1;
  }
  return out;
}

std::vector<Route> build_routes() {
  const auto viewer = std::optional<Role>(Role::viewer);
  const auto engineer = std::optional<Role>(Role::engineer);
  const auto admin = std::optional<Role>(Role::admin);
  const std::optional<Role> open;
  std::vector<Route> r;
  auto add = [&](const char* method, const char* pattern, std::optional<Role> role, bool body, Handler h) {
    r.push_back({RouteInfo{method, pattern, role, body}, split_path(pattern), std::move(h)});
  };
  add("GET", "/health", open, false, [](api::Service& s, Context&) { return s.health(); });
  add("GET", "/version", open, false, [](api::Service& s, Context&) { return s.version(); });
  add("GET", "/openapi.json", open, false, [](api::Service& s, Context&) { return s.openapi(); });
  add("GET", "/limits", open, false, [](api::Service&, Context& c) {
    api::Reply r;
    r.body = *c.limits;
    return api::Outcome(std::move(r));
  });
  add("GET", "/quantities", viewer, false, [](api::Service& s, Context&) { return s.quantities(); });

  add("GET", "/vehicles", viewer, false, [](api::Service& s, Context&) { return s.list_vehicles(); });
  add("POST", "/vehicles", engineer, true, [](api::Service& s, Context& c) { return s.create_vehicle(c.body); });
  add("GET", "/vehicles/{id}", viewer, false, [](api::Service& s, Context& c) { return s.get_vehicle(c.ids[0]); });
  add("PUT", "/vehicles/{id}", engineer, true,
      [](api::Service& s, Context& c) { return s.replace_vehicle(c.ids[0], c.body, c.if_match); });
  add("DELETE", "/vehicles/{id}", admin, false,
      [](api::Service& s, Context& c) { return s.delete_vehicle(c.ids[0], c.if_match); });
  add("GET", "/vehicles/{id}/adjustables", viewer, false,
      [](api::Service& s, Context& c) { return s.vehicle_adjustables(c.ids[0]); });
  add("GET", "/vehicles/{id}/setups", viewer, false, [](api::Service& s, Context& c) { return s.list_setups(c.ids[0]); });
  add("POST", "/vehicles/{id}/setups", engineer, true,
      [](api::Service& s, Context& c) { return s.create_setup(c.ids[0], c.body, c.caller); });

  add("GET", "/setups/{id}", viewer, false, [](api::Service& s, Context& c) { return s.get_setup(c.ids[0]); });
  add("PUT", "/setups/{id}", engineer, true,
      [](api::Service& s, Context& c) { return s.replace_setup(c.ids[0], c.body, c.if_match, c.caller); });
  add("DELETE", "/setups/{id}", admin, false, [](api::Service& s, Context& c) { return s.delete_setup(c.ids[0], c.if_match); });
  add("GET", "/setups/{id}/history", viewer, false, [](api::Service& s, Context& c) { return s.setup_history(c.ids[0]); });
  add("GET", "/setups/{id}/diff/{other}", viewer, false,
      [](api::Service& s, Context& c) { return s.setup_diff(c.ids[0], c.ids[1]); });

  add("GET", "/tracks", viewer, false, [](api::Service& s, Context&) { return s.list_tracks(); });
  add("POST", "/tracks", engineer, true, [](api::Service& s, Context& c) { return s.create_track(c.body); });
  add("GET", "/tracks/{id}", viewer, false, [](api::Service& s, Context& c) { return s.get_track(c.ids[0]); });
  add("PUT", "/tracks/{id}", engineer, true,
      [](api::Service& s, Context& c) { return s.replace_track(c.ids[0], c.body, c.if_match); });
  add("DELETE", "/tracks/{id}", admin, false, [](api::Service& s, Context& c) { return s.delete_track(c.ids[0], c.if_match); });
  // Computing is a viewer's right; saving the result as a setup (save_as) needs the engineer's.
  add("POST", "/tracks/{id}/optimize", viewer, true,
      [](api::Service& s, Context& c) { return s.optimize(c.body, c.caller, c.ids[0], c.interrupt); });

  add("POST", "/trim", viewer, true, [](api::Service& s, Context& c) { return s.trim(c.body, c.interrupt); });
  add("POST", "/sweep", viewer, true, [](api::Service& s, Context& c) { return s.sweep(c.body, c.csv, c.interrupt); });
  add("POST", "/optimize", viewer, true, [](api::Service& s, Context& c) { return s.optimize(c.body, c.caller, std::nullopt, c.interrupt); });
  add("POST", "/modes", viewer, true, [](api::Service& s, Context& c) { return s.modes(c.body, c.interrupt); });
  add("POST", "/frf", viewer, true, [](api::Service& s, Context& c) { return s.frf(c.body); });

  add("GET", "/runs", viewer, false, [](api::Service& s, Context& c) {
    api::QueryParams q(c.req.params.begin(), c.req.params.end());
    return s.list_runs(q);
  });
  add("GET", "/runs/{id}", viewer, false, [](api::Service& s, Context& c) { return s.get_run(c.ids[0]); });
  // Pinning keeps a run from retention: an engineer's write (no body).
  add("POST", "/runs/{id}/pin", engineer, false, [](api::Service& s, Context& c) { return s.pin_run(c.ids[0], true); });
  add("DELETE", "/runs/{id}/pin", engineer, false, [](api::Service& s, Context& c) { return s.pin_run(c.ids[0], false); });
  add("GET", "/export", viewer, false, [](api::Service& s, Context& c) {
    api::QueryParams q(c.req.params.begin(), c.req.params.end());
    return s.export_database(q);
  });
  add("POST", "/import", admin, true, [](api::Service& s, Context& c) { return s.import_database(c.body); });
  // Manoeuvres in time (last: the fuzz corpus picks routes by their index).
  add("POST", "/simulate", viewer, true, [](api::Service& s, Context& c) { return s.simulate(c.body, c.csv, c.interrupt); });
  add("POST", "/chatter", viewer, true, [](api::Service& s, Context& c) { return s.chatter(c.body, c.interrupt); });
  add("GET", "/manoeuvres", viewer, false, [](api::Service& s, Context&) { return s.manoeuvres(); });
  return r;
}

const std::vector<Route>& route_table() {
  static const std::vector<Route> table = build_routes();
  return table;
}

// "3", W/"3" or 3: the version the client read. "*" (any) is no condition.
std::expected<std::optional<std::int64_t>, api::Failure> parse_if_match(const std::string& header) {
  std::string v = trim(header);
  if (v.empty() || v == "*") return std::optional<std::int64_t>();
  if (v.rfind("W/", 0) == 0) v = v.substr(2);
  if (v.size() >= 2 && v.front() == '"' && v.back() == '"') v = v.substr(1, v.size() - 2);
  std::int64_t n = 0;
  auto [end, ec] = std::from_chars(v.data(), v.data() + v.size(), n);
  if (ec != std::errc() || end != v.data() + v.size() || n < 1)
    return std::unexpected(api::failure(api::codes::invalid_header,
                                        "If-Match must name one version, as the ETag gives it (\"3\"), not '" + header + "'"));
  return std::optional<std::int64_t>(n);
}

}  // namespace

bool is_loopback(const std::string& address) {
  if (address == "localhost") return true;
  in_addr v4{};
  if (inet_pton(AF_INET, address.c_str(), &v4) == 1) return (ntohl(v4.s_addr) >> 24) == 127;
  in6_addr v6{};
  if (inet_pton(AF_INET6, address.c_str(), &v6) == 1) return IN6_IS_ADDR_LOOPBACK(&v6);
  return false;
}

const std::vector<RouteInfo>& HttpServer::routes() {
  static const std::vector<RouteInfo> infos = [] {
    std::vector<RouteInfo> out;
    for (const auto& r : route_table()) out.push_back(r.info);
    return out;
  }();
  return infos;
}

namespace {

// The access log quotes what clients send: every byte outside printable ASCII, the quote and the
// percent sign as %XX, and the space that separates the fields unless the field is quoted (a %0a
// in a URL must not start a forged log line, a %20 not shift its fields).
void append_log_safe(std::string& out, std::string_view s, bool quoted = false) {
  static constexpr char kHex[] = "0123456789ABCDEF";
  for (char ch : s) {
    const auto b = static_cast<unsigned char>(ch);
    if (b < 0x20 || (b == 0x20 && !quoted) || b >= 0x7f || b == '"' || b == '%') {
      out += '%';
      out += kHex[b >> 4];
      out += kHex[b & 15];
    } else {
      out += ch;
    }
  }
}

bool under_api(std::string_view path) { return path == "/api" || path.starts_with("/api/"); }

// How a request's body is framed, from its headers (httplib has not read any of it).
struct BodyInput {
  enum class Kind { none, length, chunked, given, invalid } kind = Kind::none;
  std::uint64_t length = 0;             // Content-Length (UINT64_MAX: more digits than that)
  const std::string* given = nullptr;   // a body already read (HttpServer::handle, the fuzzer)
  std::string error;                    // why the framing is invalid
  bool present() const {
    return (kind == Kind::length && length > 0) || kind == Kind::chunked || (kind == Kind::given && !given->empty());
  }
};

BodyInput framing_of(const httplib::Request& req) {
  BodyInput in;
  const std::size_t te_count = req.get_header_value_count("Transfer-Encoding");
  const std::size_t cl_count = req.get_header_value_count("Content-Length");
  if (te_count > 0) {
    if (cl_count > 0) {
      in.kind = BodyInput::Kind::invalid;
      in.error = "a request with both Content-Length and Transfer-Encoding is ambiguous; send one of them";
      return in;
    }
    const std::string te = lower(trim(req.get_header_value("Transfer-Encoding")));
    if (te_count > 1 || te != "chunked") {
      in.kind = BodyInput::Kind::invalid;
      in.error = "Transfer-Encoding '" + api::printable(req.get_header_value("Transfer-Encoding")) +
                 "' is not supported: send Content-Length, or Transfer-Encoding: chunked";
      return in;
    }
    in.kind = BodyInput::Kind::chunked;
    return in;
  }
  if (cl_count == 0) return in;
  std::string first;
  for (std::size_t i = 0; i < cl_count; ++i) {
    const std::string v = trim(req.get_header_value("Content-Length", i));
    if (i == 0) first = v;
    if (v != first || v.empty() || v.find_first_not_of("0123456789") != std::string::npos) {
      in.kind = BodyInput::Kind::invalid;
      in.error = "Content-Length must be one whole number of bytes, not '" + api::printable(v) + "'";
      return in;
    }
  }
  in.kind = BodyInput::Kind::length;
  const std::string digits = first.substr(std::min(first.find_first_not_of('0'), first.size()));
  in.length = digits.size() > 18 ? UINT64_MAX : (digits.empty() ? 0 : std::stoull(digits));
  return in;
}

const char* content_type_of(const std::filesystem::path& file) {
  const std::string ext = lower(file.extension().string());
  if (ext == ".html" || ext == ".htm") return "text/html; charset=utf-8";
  if (ext == ".js" || ext == ".mjs") return "text/javascript; charset=utf-8";
  if (ext == ".css") return "text/css; charset=utf-8";
  if (ext == ".json" || ext == ".map") return "application/json";
  if (ext == ".svg") return "image/svg+xml";
  if (ext == ".png") return "image/png";
  if (ext == ".jpg" || ext == ".jpeg") return "image/jpeg";
  if (ext == ".ico") return "image/x-icon";
  if (ext == ".txt") return "text/plain; charset=utf-8";
  if (ext == ".woff2") return "font/woff2";
  return "application/octet-stream";
}

// One media range of an Accept header: type/subtype and its q (1 when not said; 0: not acceptable).
struct MediaRange {
  std::string type;
  double q = 1.0;
  std::size_t order = 0;
};

std::vector<MediaRange> accept_ranges(std::string_view accept) {
  std::vector<MediaRange> out;
  std::size_t start = 0;
  while (start <= accept.size()) {
    const auto comma = accept.find(',', start);
    const std::string_view item = accept.substr(start, comma == std::string_view::npos ? std::string_view::npos : comma - start);
    MediaRange m;
    m.type = media_type(item);
    m.order = out.size();
    // Parameters: only q matters here ("q=0.5"; a malformed q counts as 1, as if it were absent).
    std::size_t semi = item.find(';');
    while (semi != std::string_view::npos) {
      const auto next = item.find(';', semi + 1);
      const std::string param = lower(trim(item.substr(semi + 1, next == std::string_view::npos ? std::string_view::npos : next - semi - 1)));
      if (param.starts_with("q=")) {
        double q = 1.0;
        const char* b = param.data() + 2;
        auto [end, ec] = std::from_chars(b, param.data() + param.size(), q);
        if (ec == std::errc() && end == param.data() + param.size() && q >= 0.0 && q <= 1.0) m.q = q;
      }
      semi = next;
    }
    if (!m.type.empty()) out.push_back(m);
    if (comma == std::string_view::npos) break;
    start = comma + 1;
  }
  return out;
}

// The q an Accept header gives `type` ("text/csv"): that of the most specific range matching it
// (exact, then type/*, then */*); -1 when none matches. `order` is that range's place.
double quality(const std::vector<MediaRange>& ranges, std::string_view type, std::size_t& order) {
  const std::string family = std::string(type.substr(0, type.find('/'))) + "/*";
  int best = -1;
  double q = -1.0;
  for (const auto& r : ranges) {
    const int specificity = r.type == type ? 3 : r.type == family ? 2 : r.type == "*/*" ? 1 : 0;
    if (specificity > best && specificity > 0) {
      best = specificity;
      q = r.q;
      order = r.order;
    }
  }
  return q;
}

}  // namespace

struct HttpServer::Impl {
  api::Service& service;
  ServerOptions options;
  std::shared_ptr<const TokenTable> tokens;
  LogSink log;
  StopSignal stop_signal;
  Server http;
  std::string web_root;  // the web directory, canonical (symlinks resolved), or empty
  json limits;           // GET /limits
  // httplib's stop() does nothing before listen has started, and listen then runs forever: these
  // two let stop() wait for it (see HttpServer::stop).
  std::atomic<bool> stop_requested{false}, serving{false};

  static ConnectionLimits connection_limits(const ServerOptions& o) {
    ConnectionLimits l;
    auto ms = [](double s) { return std::chrono::milliseconds(static_cast<long long>(std::max(0.001, s) * 1000.0)); };
    l.request_timeout = ms(o.request_timeout_s);
    l.write_timeout = ms(o.write_timeout_s);
    l.keep_alive_timeout = ms(o.keep_alive_timeout_s);
    l.max_header_bytes = o.max_header_bytes;
    l.max_headers = o.max_headers;
    return l;
  }

  Impl(api::Service& s, ServerOptions o, std::shared_ptr<const TokenTable> t, LogSink l)
      : service(s), options(std::move(o)), tokens(std::move(t)), log(std::move(l)),
        http(connection_limits(options), stop_signal) {
    if (options.web_dir) {
      std::error_code ec;
      const auto canonical = std::filesystem::canonical(*options.web_dir, ec);
      if (!ec) web_root = canonical.string();
    }
    const ConnectionLimits& c = http.limits();
    limits = service.limits_json();
    limits["http"] = {
        {"max_body_bytes", options.max_body},
        {"max_import_body_bytes", options.max_import_body},
        {"max_header_bytes", c.max_header_bytes},
        {"max_headers", c.max_headers},
        {"max_header_line_bytes", c.max_header_line},
        {"max_request_line_bytes", 8192},
        {"request_timeout_s", options.request_timeout_s},
        {"write_timeout_s", options.write_timeout_s},
        {"keep_alive_timeout_s", options.keep_alive_timeout_s},
        {"max_requests_per_connection", c.max_requests},
        {"threads", options.threads},
    };
  }

  void begin_request(const httplib::Request& req) {
    t_request = RequestState{};
    t_request.active = true;
    t_request.start = std::chrono::steady_clock::now();
    const std::string given = req.get_header_value("X-Request-Id");
    t_request.id = acceptable_request_id(given) ? given : new_request_id();
  }

  static void common_headers(httplib::Response& res) {
    if (t_request.id.empty()) t_request.id = new_request_id();
    res.set_header("X-Request-Id", t_request.id);
    res.set_header("Cache-Control", "no-store");
    res.set_header("X-Content-Type-Options", "nosniff");
  }

  void problem(httplib::Response& res, const api::Failure& f) {
    if (t_request.id.empty()) t_request.id = new_request_id();  // the body names the same id as the header
    const int status = api::http_status(f.error.code);
    std::string detail = f.error.message;
    if (status == 500) {
      // Internals stay in the log; the client gets the request id to quote.
      t_request.internal_detail = f.error.message;
      detail = "an internal error occurred; the server's log has the details under request id " + t_request.id;
    }
    json errors = json::array();
    if (status != 500)
      for (const auto& i : f.error.issues) errors.push_back({{"pointer", i.path}, {"message", i.message}});
    json body = {{"type", "urn:pitlane:problem:" + f.error.code},
                 {"title", std::string(api::http_title(status))},
                 {"status", status},
                 {"detail", detail},
                 {"code", f.error.code},
                 {"errors", errors},
                 {"request_id", t_request.id}};
    if (f.extra.is_object() && status != 500)
      for (auto it = f.extra.begin(); it != f.extra.end(); ++it)
        if (!body.contains(it.key())) body[it.key()] = *it;
    if (f.error.code == api::codes::conflict && f.extra.contains("current_version"))
      res.set_header("ETag", etag(f.extra["current_version"].get<std::int64_t>()));
    if (status == 401) res.set_header("WWW-Authenticate", "Bearer realm=\"pitlane\"");
    res.status = status;
    common_headers(res);
    // A message that quotes the client's bytes is escaped where it is made; should one slip through
    // with bytes that are not UTF-8, they become U+FFFD rather than an exception and a 500.
    res.set_content(body.dump(-1, ' ', false, json::error_handler_t::replace), "application/problem+json");
  }

  void reply(httplib::Response& res, api::Reply r) {
    res.status = r.created ? 201 : 200;
    if (r.version) res.set_header("ETag", etag(*r.version));
    if (r.created) res.set_header("Location", "/api/v1" + r.location);
    if (r.run_id) res.set_header("X-Run-Id", std::to_string(*r.run_id));
    common_headers(res);
    if (r.text) res.set_content(std::move(*r.text), r.content_type);
    else res.set_content(r.body.dump(), r.content_type);
  }

  // Which representation of a sweep the client accepts: the one with the higher q (RFC 9110
  // 12.5.1: a type takes the q of the most specific range that matches it; q=0 refuses it); on a
  // tie, the one whose range comes first; JSON when the header is absent.
  std::expected<bool, api::Failure> wants_csv(const httplib::Request& req) {
    const std::string accept = req.get_header_value("Accept");
    if (trim(accept).empty()) return false;
    const auto ranges = accept_ranges(accept);
    std::size_t json_order = 0, csv_order = 0;
    const double json_q = quality(ranges, "application/json", json_order);
    const double csv_q = quality(ranges, "text/csv", csv_order);
    if (json_q <= 0.0 && csv_q <= 0.0)
      return std::unexpected(api::failure(api::codes::not_acceptable,
                                          "a sweep or a simulation is served as application/json or text/csv, and '" + api::printable(accept) +
                                              "' accepts neither"));
    if (csv_q != json_q) return csv_q > json_q;
    return csv_order < json_order;
  }

  // ---- the body -------------------------------------------------------------------------------

  // A reply given without reading the body the client announced: the connection is closed after
  // it (the unread bytes would otherwise be read as the next request).
  static void leave_body_unread(ConnectionStream* conn, const BodyInput& body) {
    if (conn && body.present()) conn->close_after_reply(true);
  }

  api::Failure read_failure(ConnectionStream& conn) {
    conn.close_after_reply(false);
    switch (conn.read_stop()) {
      case ReadStop::deadline:
        return api::failure(api::codes::request_timeout,
                            "the request did not arrive within " + shortest_seconds(options.request_timeout_s) +
                                " s (headers and body together)");
      case ReadStop::stopping: return api::failure(api::codes::unavailable, "the server is stopping");
      default: return api::failure(api::codes::client_closed, "the client closed the connection before its body arrived");
    }
  }

  static std::string shortest_seconds(double s) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%g", s);
    return buf;
  }

  api::Failure too_large(std::uint64_t bytes, std::size_t limit, bool chunked) {
    return api::failure(api::codes::payload_too_large,
                        chunked ? "the chunked body passed " + std::to_string(limit) + " bytes, the most this route takes"
                                : "the body has " + (bytes == UINT64_MAX ? std::string("more than 10^18") : std::to_string(bytes)) +
                                      " bytes; this route takes at most " + std::to_string(limit));
  }

  // Reads the body as announced, within `limit`: a Content-Length over it is refused before a byte
  // is read, a chunked body as soon as it passes it. Failures close the connection after the reply.
  std::expected<std::string, api::Failure> read_body(ConnectionStream* conn, const BodyInput& in, std::size_t limit) {
    using Kind = BodyInput::Kind;
    if (in.kind == Kind::given) {
      if (in.given->size() > limit) return std::unexpected(too_large(in.given->size(), limit, false));
      return *in.given;
    }
    if (in.kind == Kind::none || !conn) return std::string();
    if (in.kind == Kind::length) {
      if (in.length > limit) {
        conn->close_after_reply(true);
        return std::unexpected(too_large(in.length, limit, false));
      }
      std::string out(static_cast<std::size_t>(in.length), '\0');
      std::size_t got = 0;
      while (got < out.size()) {
        const ssize_t n = conn->read(out.data() + got, out.size() - got);
        if (n <= 0) return std::unexpected(read_failure(*conn));
        got += static_cast<std::size_t>(n);
      }
      return out;
    }
    // Chunked: size line (hex, optional extensions), data, CRLF; a zero size ends it, then trailers.
    auto bad = [&](const std::string& why) {
      conn->close_after_reply(true);
      return std::unexpected(api::failure(api::codes::bad_request, "the chunked body is malformed: " + why));
    };
    auto line = [&](std::string& out, bool& ok) {
      out.clear();
      char c;
      for (;;) {
        const ssize_t n = conn->read(&c, 1);
        if (n <= 0) {
          ok = false;
          return false;
        }
        if (c == '\n') break;
        if (out.size() >= 4096) return false;
        out += c;
      }
      if (!out.empty() && out.back() == '\r') out.pop_back();
      return true;
    };
    std::string out, text;
    for (int chunks = 0;; ++chunks) {
      bool ok = true;
      if (!line(text, ok)) return ok ? bad("a chunk-size line is longer than 4096 bytes") : std::unexpected(read_failure(*conn));
      const std::string size_text = trim(text.substr(0, text.find(';')));
      std::uint64_t size = 0;
      auto [end, ec] = std::from_chars(size_text.data(), size_text.data() + size_text.size(), size, 16);
      if (size_text.empty() || ec != std::errc() || end != size_text.data() + size_text.size())
        return bad("'" + api::printable(size_text.substr(0, 40)) + "' is not a chunk size (hexadecimal)");
      if (size == 0) {
        for (int trailers = 0;; ++trailers) {
          if (!line(text, ok)) return ok ? bad("a trailer is longer than 4096 bytes") : std::unexpected(read_failure(*conn));
          if (text.empty()) return out;
          if (trailers >= 100) return bad("more than 100 trailers");
        }
      }
      if (size > limit || out.size() + size > limit) {
        conn->close_after_reply(true);
        return std::unexpected(too_large(0, limit, true));
      }
      const std::size_t at = out.size();
      out.resize(at + static_cast<std::size_t>(size));
      for (std::size_t got = 0; got < size;) {
        const ssize_t n = conn->read(out.data() + at + got, static_cast<std::size_t>(size) - got);
        if (n <= 0) return std::unexpected(read_failure(*conn));
        got += static_cast<std::size_t>(n);
      }
      if (!line(text, ok)) return ok ? bad("a chunk is longer than its size") : std::unexpected(read_failure(*conn));
      if (!text.empty()) return bad("a chunk is longer than its size");
    }
  }

  // ---- static files ---------------------------------------------------------------------------

  // A file of the web directory, never anything outside it: no "." or ".." segment, no control
  // character or backslash, and the path with its symlinks resolved must still lie inside.
  bool serve_static(const httplib::Request& req, httplib::Response& res) {
    const std::string_view path = req.path;
    if (web_root.empty() || path.empty() || path.front() != '/') return false;
    for (char c : path)
      if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f || c == '\\') return false;
    std::string rel(path.substr(1));
    if (rel.empty() || rel.back() == '/') rel += "index.html";
    for (const auto& segment : split_path(rel))
      if (segment.empty() || segment == "." || segment == "..") return false;
    char resolved[PATH_MAX];
    const std::string candidate = web_root + "/" + rel;
    if (!::realpath(candidate.c_str(), resolved)) return false;
    const std::string real = resolved;
    if (!real.starts_with(web_root + "/")) return false;
    struct stat st {};
    if (::stat(real.c_str(), &st) != 0 || !S_ISREG(st.st_mode) || st.st_size > (64 << 20)) return false;
    std::ifstream in(real, std::ios::binary);
    if (!in) return false;
    std::ostringstream data;
    data << in.rdbuf();
    res.status = 200;
    if (t_request.id.empty()) t_request.id = new_request_id();
    res.set_header("X-Request-Id", t_request.id);
    res.set_header("X-Content-Type-Options", "nosniff");
    res.set_header("Cache-Control", "no-cache");
    res.set_content(data.str(), content_type_of(real));
    return true;
  }

  // ---- requests -------------------------------------------------------------------------------

  // Every request of a connection comes here from httplib (its pre-routing handler) once its
  // headers are read, before any of its body: the body is read here, within the route's limit,
  // only once the route, the token and the content type allow it.
  void serve_request(const httplib::Request& req, httplib::Response& res) {
    ConnectionStream* conn = current_connection();
    BodyInput body = framing_of(req);
    if (body.kind == BodyInput::Kind::invalid) {
      if (conn) conn->close_after_reply(true);
      return problem(res, api::failure(api::codes::bad_request, body.error));
    }
    if ((req.method == "GET" || req.method == "HEAD") && !under_api(req.path)) {
      leave_body_unread(conn, body);
      if (serve_static(req, res)) return;
    }
    dispatch(req, res, body, conn);
  }

  void dispatch(const httplib::Request& req, httplib::Response& res, const BodyInput& body, ConnectionStream* conn) {
    try {
      dispatch_checked(req, res, body, conn);
    } catch (const std::exception& e) {
      problem(res, api::failure(api::codes::internal, std::string("exception: ") + e.what()));
    } catch (...) {
      problem(res, api::failure(api::codes::internal, "unknown exception"));
    }
  }

  void dispatch_checked(const httplib::Request& req, httplib::Response& res, const BodyInput& body, ConnectionStream* conn) {
    constexpr std::string_view kRoot = "/api/v1";
    const std::string_view path = req.path;
    if (!path.starts_with(kRoot) || (path.size() > kRoot.size() && path[kRoot.size()] != '/')) {
      leave_body_unread(conn, body);
      if (path == "/" && (req.method == "GET" || req.method == "HEAD")) {
        reply(res, api::Reply{{{"name", "pitlane"}, {"api", "/api/v1"}, {"openapi", "/api/v1/openapi.json"},
                               {"health", "/api/v1/health"}}, std::nullopt, "application/json", false, "", std::nullopt, std::nullopt});
        return;
      }
      return problem(res, api::failure(api::codes::not_found, "no such route: " + api::printable(path) + " (the API is under /api/v1)"));
    }
    const auto segments = split_path(path.substr(kRoot.size()));
    const Route* match = nullptr;
    std::vector<std::int64_t> ids;
    std::string allow;
    for (const auto& route : route_table()) {
      if (route.segments.size() != segments.size()) continue;
      std::vector<std::int64_t> found;
      bool same = true;
      for (std::size_t i = 0; i < segments.size() && same; ++i) {
        const std::string& p = route.segments[i];
        if (!p.empty() && p.front() == '{') {
          std::int64_t n = 0;
          const std::string& s = segments[i];
          auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), n);
          same = !s.empty() && ec == std::errc() && end == s.data() + s.size() && n >= 1;
          found.push_back(n);
        } else {
          same = p == segments[i];
        }
      }
      if (!same) continue;
      const std::string method = req.method == "HEAD" ? "GET" : req.method;
      if (route.info.method == method) {
        match = &route;
        ids = std::move(found);
        break;
      }
      allow += (allow.empty() ? "" : ", ") + route.info.method;
    }
    if (!match) {
      leave_body_unread(conn, body);
      if (!allow.empty()) {
        res.set_header("Allow", allow);
        api::Failure f = api::failure(api::codes::method_not_allowed,
                                      req.method + " is not allowed on " + api::printable(path) + "; allowed: " + allow);
        f.extra["allow"] = allow;
        return problem(res, f);
      }
      return problem(res, api::failure(api::codes::not_found, "no such route: " + api::printable(path)));
    }

    Context ctx{req, {}, std::move(ids), std::nullopt, {}, false, {}, &limits};
    // The token before the body: a write without a valid token is refused before a byte of it is read.
    if (tokens && match->info.role) {
      const std::string auth = req.get_header_value("Authorization");
      if (auth.empty()) {
        leave_body_unread(conn, body);
        return problem(res, api::failure(api::codes::unauthorized,
                                         "this server needs a bearer token: send 'Authorization: Bearer <token>'"));
      }
      const auto space = auth.find(' ');
      const std::string scheme = lower(auth.substr(0, space));
      const TokenEntry* who = scheme == "bearer" && space != std::string::npos ? tokens->find(trim(auth.substr(space + 1))) : nullptr;
      if (!who) {
        leave_body_unread(conn, body);
        return problem(res, api::failure(api::codes::unauthorized, "the bearer token is not valid"));
      }
      t_request.user = who->name;
      ctx.caller.name = who->name;
      ctx.caller.may_write = static_cast<int>(who->role) >= static_cast<int>(Role::engineer);
      if (static_cast<int>(who->role) < static_cast<int>(*match->info.role)) {
        leave_body_unread(conn, body);
        return problem(res, api::failure(api::codes::forbidden,
                                         who->name + " is a " + std::string(role_name(who->role)) + "; " + req.method + " " +
                                             match->info.pattern + " needs the " +
                                             std::string(role_name(*match->info.role)) + " role"));
      }
    }
    std::string text;
    if (match->info.body) {
      const std::size_t limit = match->info.pattern == "/import" ? options.max_import_body : options.max_body;
      if (body.kind == BodyInput::Kind::none)
        return problem(res, api::failure(api::codes::length_required,
                                         req.method + " " + match->info.pattern +
                                             " takes a JSON body: send it with its Content-Length (or Transfer-Encoding: chunked)"));
      if (body.kind == BodyInput::Kind::length && body.length > limit) {
        leave_body_unread(conn, body);
        return problem(res, too_large(body.length, limit, false));
      }
      const std::string type = media_type(req.get_header_value("Content-Type"));
      const bool json_type = type == "application/json" || (type.starts_with("application/") && type.ends_with("+json"));
      if (!json_type && !(type.empty() && !body.present())) {
        leave_body_unread(conn, body);
        return problem(res, api::failure(api::codes::unsupported_media_type,
                                         "the body must be application/json" +
                                             (type.empty() ? std::string(" (no Content-Type was sent)") : ", not " + api::printable(type))));
      }
      auto read = read_body(conn, body, limit);
      if (!read) return problem(res, read.error());
      text = std::move(*read);
      ctx.body = body.kind == BodyInput::Kind::given ? std::string_view(*body.given) : std::string_view(text);
    } else {
      leave_body_unread(conn, body);  // a body on a route without one is not read
    }
    if (req.method == "PUT" || req.method == "DELETE") {
      auto v = parse_if_match(req.get_header_value("If-Match"));
      if (!v) return problem(res, v.error());
      ctx.if_match = *v;
    }
    if (match->info.pattern == "/sweep" || match->info.pattern == "/simulate") {
      auto csv = wants_csv(req);
      if (!csv) return problem(res, csv.error());
      ctx.csv = *csv;
    }
    if (conn) ctx.interrupt.client_gone = [conn] { return conn->client_gone(); };
    auto outcome = match->handler(service, ctx);
    if (outcome) return reply(res, std::move(*outcome));
    if (conn && outcome.error().error.code == api::codes::client_closed) conn->close_after_reply(false);
    problem(res, outcome.error());
  }

  // ---- what httplib answers itself ------------------------------------------------------------

  // The failure for a request httplib could not read: the stream knows why it stopped.
  api::Failure unread_failure(const ConnectionStream* conn, int httplib_status) {
    const ReadStop stop = conn ? conn->read_stop() : ReadStop::none;
    const ConnectionLimits& l = http.limits();
    if (stop == ReadStop::deadline)
      return api::failure(api::codes::request_timeout, "the request line and headers did not arrive within " +
                                                           shortest_seconds(options.request_timeout_s) + " s");
    if (stop == ReadStop::header_too_large && conn && conn->header_lines() == 0)
      return api::failure(api::codes::uri_too_long, "the request line is longer than " + std::to_string(l.max_header_bytes) + " bytes");
    if (stop == ReadStop::header_too_large)
      return api::failure(api::codes::header_too_large, "the request line and headers pass " + std::to_string(l.max_header_bytes) + " bytes");
    if (stop == ReadStop::too_many_headers)
      return api::failure(api::codes::header_too_large, "the request has more than " + std::to_string(l.max_headers) + " header lines");
    if (stop == ReadStop::stopping) return api::failure(api::codes::unavailable, "the server is stopping");
    if (httplib_status == 414) return api::failure(api::codes::uri_too_long, "the request URI is longer than 8192 bytes");
    if (conn && conn->in_headers() && conn->longest_header_line() > l.max_header_line)
      return api::failure(api::codes::header_too_large, "a header line is longer than " + std::to_string(l.max_header_line) + " bytes");
    switch (httplib_status) {
      case 416: return api::failure(api::codes::range_not_satisfiable, "the Range header cannot be read (this API ignores ranges)");
      case 413: return api::failure(api::codes::payload_too_large, "the body is too large");
      case 404: return api::failure(api::codes::not_found, "no such route");
      case 500: return api::failure(api::codes::internal, "httplib reported an internal error");
      default: return api::failure(api::codes::bad_request, "the request line or a header could not be parsed");
    }
  }

  // Errors httplib answers itself (a malformed request line, too long a URI or header line, a
  // malformed Range): the same problem format, the same status in line and body, a request id.
  httplib::Server::HandlerResponse http_error(const httplib::Request& req, httplib::Response& res) {
    if (!res.body.empty()) return httplib::Server::HandlerResponse::Unhandled;  // one of ours
    if (!t_request.active) begin_request(req);
    ConnectionStream* conn = current_connection();
    const api::Failure f = unread_failure(conn, res.status);
    problem(res, f);
    // The rest of the request is not read: a client still sending it (a limit passed) gets a
    // moment to finish and read the reply rather than a reset.
    if (conn) conn->close_after_reply(f.error.code != api::codes::request_timeout);
    res.set_header("Connection", "close");
    return httplib::Server::HandlerResponse::Handled;
  }

  // A request httplib gave up on before its request line ended (its deadline passed, or the line
  // passed the header limit): a reply written on the stream itself, then the connection closes.
  void unread_reply(ConnectionStream& conn) {
    const ReadStop stop = conn.read_stop();
    if (stop != ReadStop::deadline && stop != ReadStop::header_too_large && stop != ReadStop::too_many_headers) return;
    t_request = RequestState{};
    t_request.active = true;
    t_request.start = std::chrono::steady_clock::now();
    httplib::Response res;
    problem(res, unread_failure(&conn, 400));
    std::string out = "HTTP/1.1 " + std::to_string(res.status) + " " + std::string(api::http_title(res.status)) + "\r\n";
    for (const auto& [k, v] : res.headers) out += k + ": " + v + "\r\n";
    out += "Content-Length: " + std::to_string(res.body.size()) + "\r\nConnection: close\r\n\r\n" + res.body;
    (void)conn.write(out.data(), out.size());
    if (stop != ReadStop::deadline) conn.close_after_reply(true);
    httplib::Request req;
    req.method = "-";
    req.path = conn.request_line();
    access_log(req, res);
  }

  // httplib calls its logger once the reply is written: the reply leaves first (the connection
  // buffers it, see ConnectionStream::write), then the line is formatted into a buffer the thread
  // keeps, and written with one call of the sink.
  void access_log(const httplib::Request& req, const httplib::Response& res) {
    if (ConnectionStream* conn = current_connection()) (void)conn->flush();
    thread_local std::string line;
    line.clear();
    line += iso_now();
    line += ' ';
    if (req.method.empty()) line += '-';
    else append_log_safe(line, req.method);
    line += ' ';
    if (req.path.empty()) line += '-';
    else append_log_safe(line, req.path);
    line += ' ';
    char number[32];
    auto [end, ec] = std::to_chars(number, number + sizeof number, res.status);
    line.append(number, ec == std::errc() ? end : number);
    line += ' ';
    if (t_request.active) {
      // Milliseconds with three decimals, from whole microseconds (rounded).
      const auto us = (std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now() - t_request.start).count() + 500) / 1000;
      auto [e, c] = std::to_chars(number, number + sizeof number, us / 1000);
      line.append(number, c == std::errc() ? e : number);
      const int frac = static_cast<int>(us % 1000);
      line += '.';
      line += static_cast<char>('0' + frac / 100);
      line += static_cast<char>('0' + frac / 10 % 10);
      line += static_cast<char>('0' + frac % 10);
      line += "ms";
    } else {
      line += '-';
    }
    line += " id=";
    if (t_request.id.empty()) line += '-';
    else append_log_safe(line, t_request.id);
    if (!t_request.user.empty()) {
      line += " user=";
      append_log_safe(line, t_request.user);
    }
    if (!t_request.internal_detail.empty()) {
      line += " error=\"";
      append_log_safe(line, t_request.internal_detail, true);
      line += '"';
    }
    if (log) log(line);
    t_request = RequestState{};
  }

  void install() {
    const int threads = std::max(1, options.threads);
    http.new_task_queue = [threads] { return new httplib::ThreadPool(static_cast<size_t>(threads)); };
    http.set_payload_max_length(std::max(options.max_body, options.max_import_body));
    http.set_tcp_nodelay(true);
    // What the Keep-Alive header of a reply says (the connection loop applies them).
    http.set_keep_alive_max_count(http.limits().max_requests);
    http.set_keep_alive_timeout(static_cast<time_t>(std::ceil(options.keep_alive_timeout_s)));
    http.set_unread_handler([this](ConnectionStream& conn) { unread_reply(conn); });
    http.set_pre_routing_handler([this](const httplib::Request& req, httplib::Response& res) {
      begin_request(req);
      serve_request(req, res);
      return httplib::Server::HandlerResponse::Handled;
    });
    http.set_error_handler(httplib::Server::HandlerWithResponse(
        [this](const httplib::Request& req, httplib::Response& res) { return http_error(req, res); }));
    http.set_exception_handler([this](const httplib::Request&, httplib::Response& res, std::exception_ptr) {
      problem(res, api::failure(api::codes::internal, "unhandled exception"));
    });
    http.set_logger([this](const httplib::Request& req, const httplib::Response& res) { access_log(req, res); });
  }
};

HttpServer::HttpServer(api::Service& service, ServerOptions options, std::shared_ptr<const TokenTable> tokens, LogSink log)
    : impl_(std::make_unique<Impl>(service, std::move(options), std::move(tokens), std::move(log))) {
  impl_->install();
}

HttpServer::~HttpServer() = default;

Result<int> HttpServer::bind() {
  const auto& o = impl_->options;
  if (o.port == 0) {
    const int port = impl_->http.bind_to_any_port(o.bind);
    if (port <= 0) return fail("cannot_bind", "cannot listen on " + o.bind + " (any port)");
    return port;
  }
  if (!impl_->http.bind_to_port(o.bind, o.port))
    return fail("cannot_bind", "cannot listen on " + o.bind + ":" + std::to_string(o.port) + " (in use, or not an address of this machine)");
  return o.port;
}

void HttpServer::handle(const httplib::Request& req, httplib::Response& res) {
  impl_->begin_request(req);
  BodyInput body;
  body.kind = BodyInput::Kind::given;
  body.given = &req.body;
  impl_->dispatch(req, res, body, nullptr);
  impl_->access_log(req, res);
}

void HttpServer::serve() {
  impl_->serving = true;
  if (!impl_->stop_requested) impl_->http.listen_after_bind();
  impl_->serving = false;
}

void HttpServer::stop() {
  impl_->stop_requested = true;
  impl_->stop_signal.raise();  // idle and half-read connections close at once
  // serve() either sees the request and does not listen, or is listening (or about to): then wait
  // until httplib says it runs, so that its stop() has something to stop.
  while (impl_->serving && !impl_->http.is_running()) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  impl_->http.stop();
}

}  // namespace pitlane::server
