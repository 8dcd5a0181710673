// libFuzzer target: the HTTP request handling of JSON bodies. Each input is one request to the
// real HttpServer (routing, tokens and roles, body size and Content-Type checks, If-Match, Accept,
// the service's use cases, storage, problem+json), answered through HttpServer::handle on a real
// SQLite database, without a socket (httplib's own request-line parsing is not ours to fuzz).
//
// Input: byte 0 picks the route (every route of the API, a path outside it, an unknown one under
// it); byte 1 the caller and headers (bits 0-1: admin, viewer or no token, or a wrong one; bits
// 2-3: Content-Type application/json, application/merge-patch+json, text/plain or none; bit 4:
// If-Match "1"; bit 5: Accept text/csv; bit 6: the route's path with another method); byte 2 the
// ids in the path (1..4, or 0, a negative, a 20-digit or a non-numeric one); the rest is the body
// (for GET /runs also read as a query string a=b&c=d).
//
// Properties, each an abort (so that libFuzzer keeps the input): never a 5xx (an internal error is
// a bug here: one process, one thread, a sound database); a 4xx is a problem+json document whose
// status is the response's, with a code, a request id and errors that each carry a pointer and a
// message; a 2xx JSON body parses. Every 2000 inputs the database is put back to the seed (POST
// /import of its first export), so that the rows the inputs create do not pile up.
#include <httplib.h>
#include <stdlib.h>
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>

#include "auth.hpp"
#include "fuzz_support.hpp"
#include "http_server.hpp"
#include "pitlane/api/service.hpp"
#include "pitlane/storage/database.hpp"

using namespace pitlane;
using api::json;
namespace fs = std::filesystem;

namespace {

constexpr char kAdminToken[] = "fuzz-admin-token";
constexpr char kViewerToken[] = "fuzz-viewer-token";

struct World {
  std::string dir;
  std::unique_ptr<storage::Database> db;
  std::unique_ptr<api::Service> service;
  std::unique_ptr<server::HttpServer> http;
  std::string seed_export;
  std::uint64_t inputs = 0;

  World() {
    // tmpfs where there is one: the database's fsyncs then cost nothing.
    const fs::path base = fs::exists("/dev/shm") ? fs::path("/dev/shm") : fs::temp_directory_path();
    std::string tmpl = (base / "pitlane-fuzz-http-XXXXXX").string();
    if (!mkdtemp(tmpl.data())) fuzz::broken("cannot make a temporary folder in " + base.string());
    dir = tmpl;
    auto opened = storage::Database::open(dir + "/fuzz.db");
    if (!opened) fuzz::broken("cannot open the database: " + opened.error().message);
    db = std::move(*opened);
    // Small limits: one input must cost milliseconds, not the seconds a 101 x 101 sweep may take.
    api::ServiceLimits limits;
    limits.max_conditions = 16;
    limits.max_sweep_points = 64;
    limits.max_optimize_seconds = 0.05;
    service = std::make_unique<api::Service>(*db, limits);
    if (auto s = service->seed_if_new(); !s) fuzz::broken("cannot seed: " + s.error().error.message);
    auto exported = service->export_database();
    if (!exported) fuzz::broken("cannot export the seed: " + exported.error().error.message);
    seed_export = exported->text ? *exported->text : exported->body.dump();

    const std::string tokens_text = server::token_line("fuzz-admin", server::Role::admin, kAdminToken) + "\n" +
                                    server::token_line("fuzz-viewer", server::Role::viewer, kViewerToken) + "\n";
    auto tokens = server::TokenTable::parse(tokens_text);
    if (!tokens) fuzz::broken("cannot parse the tokens: " + tokens.error().message);
    server::ServerOptions options;
    options.max_body = 64u << 10;
    options.max_import_body = 256u << 10;
    http = std::make_unique<server::HttpServer>(*service, options,
                                                std::make_shared<const server::TokenTable>(std::move(*tokens)), nullptr);
    std::atexit([] { std::error_code ec; fs::remove_all(world().dir, ec); });
  }

  static World& world();
};

World& World::world() {
  static World* w = new World();  // never destroyed: libFuzzer exits from inside its loop
  return *w;
}

std::string path_of(const std::string& pattern, std::uint8_t id_byte) {
  static const char* const odd_ids[] = {"0", "-1", "99999999999999999999", "abc", "1.5", ""};
  const std::string id = id_byte < 200 ? std::to_string(1 + id_byte % 4) : odd_ids[id_byte % 6];
  std::string out = "/api/v1";
  std::size_t i = 0;
  while (i < pattern.size()) {
    if (pattern[i] == '{') {
      out += id;
      i = pattern.find('}', i) + 1;
    } else {
      out += pattern[i++];
    }
  }
  return out;
}

void check_problem(const httplib::Response& res, const std::string& where) {
  const std::string type = res.get_header_value("Content-Type");
  fuzz::require(type == "application/problem+json", where + ": a " + std::to_string(res.status) + " that is " + type);
  auto doc = api::parse_json(res.body);
  fuzz::require(doc.has_value() && doc->is_object(), where + ": a problem that is not a JSON object: " + res.body);
  fuzz::require(doc->value("status", 0) == res.status, where + ": the problem's status is not the response's");
  fuzz::require(!doc->value("code", std::string()).empty(), where + ": a problem without a code");
  fuzz::require(!doc->value("request_id", std::string()).empty(), where + ": a problem without a request id");
  fuzz::require(doc->contains("errors") && (*doc)["errors"].is_array(), where + ": a problem without errors[]");
  for (const auto& e : (*doc)["errors"]) {
    fuzz::require(e.is_object() && e.contains("pointer") && e["pointer"].is_string(), where + ": an error without a pointer");
    const std::string p = e["pointer"].get<std::string>();
    fuzz::require(p.empty() || p.front() == '/', where + ": a pointer that is not a JSON pointer: " + p);
    fuzz::require(!e.value("message", std::string()).empty(), where + ": an error without a message");
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 3) return 0;
  World& w = World::world();
  if (++w.inputs % 2000 == 0) {
    auto restored = w.service->import_database(w.seed_export);
    if (!restored) fuzz::broken("cannot put the seed back: " + restored.error().error.message);
  }
  const auto& routes = server::HttpServer::routes();
  const std::uint8_t pick = data[0], flags = data[1], id = data[2];

  httplib::Request req;
  const std::size_t r = pick % (routes.size() + 2);
  if (r < routes.size()) {
    req.method = routes[r].method;
    req.path = path_of(routes[r].pattern, id);
    if (flags & 0x40) req.method = routes[r].method == "GET" ? "POST" : (routes[r].method == "POST" ? "PATCH" : "GET");
  } else {
    req.method = flags & 0x40 ? "GET" : "POST";
    req.path = r == routes.size() ? "/../etc/passwd" : "/api/v1/nowhere/" + std::to_string(id);
  }
  req.body.assign(reinterpret_cast<const char*>(data + 3), size - 3);

  switch (flags & 0x3) {
    case 0: req.set_header("Authorization", std::string("Bearer ") + kAdminToken); break;
    case 1: req.set_header("Authorization", std::string("Bearer ") + kViewerToken); break;
    case 2: break;
    default: req.set_header("Authorization", "Bearer not-a-token"); break;
  }
  static const char* const types[] = {"application/json", "application/merge-patch+json; charset=utf-8", "text/plain", nullptr};
  if (const char* t = types[(flags >> 2) & 0x3]) req.set_header("Content-Type", t);
  if (flags & 0x10) req.set_header("If-Match", "\"1\"");
  if (flags & 0x20) req.set_header("Accept", "text/csv");
  if (req.path == "/api/v1/runs") {
    std::size_t start = 0;
    while (start < req.body.size()) {
      std::size_t amp = req.body.find('&', start);
      if (amp == std::string::npos) amp = req.body.size();
      const std::string pair = req.body.substr(start, amp - start);
      const std::size_t eq = pair.find('=');
      req.params.emplace(pair.substr(0, eq), eq == std::string::npos ? "" : pair.substr(eq + 1));
      start = amp + 1;
    }
  }

  httplib::Response res;
  w.http->handle(req, res);
  const std::string where = req.method + " " + req.path;
  fuzz::require(res.status >= 200 && res.status < 500, where + ": status " + std::to_string(res.status) + ": " + res.body);
  if (res.status >= 400) {
    check_problem(res, where);
  } else if (res.get_header_value("Content-Type").starts_with("application/json")) {
    auto doc = api::parse_json(res.body);
    fuzz::require(doc.has_value(), where + ": a " + std::to_string(res.status) + " whose JSON does not parse");
  }
  return 0;
}
