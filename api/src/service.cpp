// The use cases behind the HTTP routes: CRUD on the team database with validation, trims and
// sweeps on stored or inline vehicles (recorded as runs), runs, the error-code-to-status mapping.
#include "pitlane/api/service.hpp"
#include "pitlane/api/stability_json.hpp"
#include "pitlane/solver/stability.hpp"
#include "pitlane/api/optimize_json.hpp"
#include "pitlane/solver/optimize.hpp"

#include <charconv>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <mutex>
#include <set>

#include "pitlane/api/reference.hpp"
#include "service_internal.hpp"

#ifndef PITLANE_VERSION
#define PITLANE_VERSION "0.0.0"
#endif

namespace pitlane::api {

using namespace detail;

int http_status(std::string_view code) {
  struct Entry {
    std::string_view code;
    int status;
  };
  static constexpr Entry kTable[] = {
      {codes::bad_request, 400},          {codes::request_timeout, 408},   {codes::length_required, 411},
      {codes::uri_too_long, 414},         {codes::range_not_satisfiable, 416},
      {codes::header_too_large, 431},     {codes::client_closed, 499},     {codes::deadline_exceeded, 503},
      {codes::malformed_json, 400},       {codes::json_too_deep, 400},     {codes::empty_body, 400},
      {codes::invalid_query, 400},        {codes::invalid_header, 400},    {codes::unauthorized, 401},
      {codes::forbidden, 403},            {codes::not_found, 404},         {codes::method_not_allowed, 405},
      {codes::not_acceptable, 406},       {codes::conflict, 409},          {codes::in_use, 409},
      {codes::pin_limit, 409},            {codes::pinned_by_setup, 409},
      {codes::payload_too_large, 413},    {codes::unsupported_media_type, 415},
      {codes::no_equilibrium, 422},       {codes::version_required, 428},  {codes::internal, 500},
      {codes::not_implemented, 501},      {codes::unavailable, 503},       {"unknown_parameter", 422},
      {"no_trim", 422},                   {"no_speed", 422},               {"unsupported_condition", 422},
      {"unknown_input", 422},             {"unknown_output", 422},         {"singular_response", 422},
      {"rigid_coordinate", 422},          {"unsupported", 422},            {"unsupported_vehicle", 422},
  };
  for (const auto& e : kTable)
    if (e.code == code) return e.status;
  if (code.starts_with("invalid_")) return 422;
  return 500;
}

std::string_view http_title(int status) {
  switch (status) {
    case 200: return "OK";
    case 201: return "Created";
    case 204: return "No Content";
    case 400: return "Bad Request";
    case 401: return "Unauthorized";
    case 403: return "Forbidden";
    case 404: return "Not Found";
    case 405: return "Method Not Allowed";
    case 406: return "Not Acceptable";
    case 408: return "Request Timeout";
    case 409: return "Conflict";
    case 411: return "Length Required";
    case 413: return "Content Too Large";
    case 414: return "URI Too Long";
    case 415: return "Unsupported Media Type";
    case 416: return "Range Not Satisfiable";
    case 422: return "Unprocessable Content";
    case 428: return "Precondition Required";
    case 431: return "Request Header Fields Too Large";
    case 499: return "Client Closed Request";
    case 500: return "Internal Server Error";
    case 501: return "Not Implemented";
    case 503: return "Service Unavailable";
    default: return status < 500 ? "Client Error" : "Server Error";
  }
}

std::expected<json, Failure> parse_body(std::string_view text, int max_depth) {
  if (text.find_first_not_of(" \t\r\n") == std::string_view::npos)
    return std::unexpected(failure(codes::empty_body, "the request body is empty; a JSON object is expected"));
  // nlohmann's parser recurses per level: refuse deep nesting before it sees the text.
  int depth = 0;
  bool in_string = false, escaped = false;
  for (char c : text) {
    if (in_string) {
      if (escaped) escaped = false;
      else if (c == '\\') escaped = true;
      else if (c == '"') in_string = false;
    } else if (c == '"') {
      in_string = true;
    } else if (c == '[' || c == '{') {
      if (++depth > max_depth)
        return std::unexpected(failure(codes::json_too_deep, "the JSON nests deeper than " + std::to_string(max_depth) +
                                                                 " levels of arrays and objects"));
    } else if (c == ']' || c == '}') {
      --depth;
    }
  }
  auto j = parse_json(text);
  if (!j) return std::unexpected(Failure{j.error(), json::object()});
  return std::move(*j);
}

Failure from_storage(const storage::Error& e, std::string_view pointer) {
  switch (e.code) {
    case storage::ErrorCode::not_found: return failure(codes::not_found, e.message);
    case storage::ErrorCode::conflict: {
      Failure f = failure(codes::conflict, e.message);
      f.extra["current_version"] = e.current_version;
      return f;
    }
    case storage::ErrorCode::in_use: return failure(codes::in_use, e.message);
    case storage::ErrorCode::invalid:
      return failure(codes::invalid_reference, e.message, {{std::string(pointer), e.message}});
    case storage::ErrorCode::database: break;
  }
  return failure(codes::internal, "storage: " + e.message);
}

namespace {

Outcome ok(json body, std::optional<std::int64_t> version = std::nullopt) {
  Reply r;
  r.body = std::move(body);
  r.version = version;
  return r;
}

Outcome created(json body, std::string location, std::int64_t version) {
  Reply r;
  r.body = std::move(body);
  r.created = true;
  r.location = std::move(location);
  r.version = version;
  return r;
}

std::unexpected<Failure> fail_with(Failure f) { return std::unexpected(std::move(f)); }

// The version an update names: If-Match wins; else the body's "version"; else the client must say.
std::expected<std::int64_t, Failure> expected_version(std::optional<std::int64_t> if_match,
                                                      std::optional<std::int64_t> body_version, const char* what) {
  if (if_match && body_version && *if_match != *body_version)
    return std::unexpected(failure(codes::invalid_request,
                                   "If-Match names version " + std::to_string(*if_match) + " but the body's version is " +
                                       std::to_string(*body_version),
                                   {{"/version", "differs from If-Match"}}));
  if (if_match) return *if_match;
  if (body_version) return *body_version;
  return std::unexpected(failure(codes::version_required,
                                 std::string("replacing a ") + what +
                                     " needs the version it was read at: a \"version\" member or an If-Match header, "
                                     "so that an edit made meanwhile is never overwritten",
                                 {{"/version", "is missing"}}));
}


// The result as stored with the run: the response itself, or a summary when it is very large
// (a big sweep), so the log stays a log.
std::string stored_result(const std::string& text, const std::vector<TrimResult>& trims, std::size_t limit) {
  if (text.size() <= limit) return text;
  json statuses = json::object();
  for (const auto& t : trims) {
    const std::string s(status_code(t.status));
    statuses[s] = statuses.value(s, 0) + 1;
  }
  return json{{"truncated", true}, {"bytes", text.size()}, {"points", trims.size()}, {"statuses", statuses}}.dump();
}

std::string trims_status(const std::vector<TrimResult>& trims) {
  for (const auto& t : trims)
    if (!t.ok()) return std::string(codes::no_equilibrium);
  return "ok";
}

}  // namespace

Service::Service(storage::Database& db, ServiceLimits limits) : db_(db), limits_(limits) {}

json Service::limits_json() const {
  const auto& l = limits_;
  return {{"json", {{"max_depth", l.max_json_depth}}},
          {"ids", {{"max", kMaxId}, {"note", "ids and versions are whole numbers from 1 to 2^53 - 1"}}},
          {"trim", {{"max_conditions", l.max_conditions}, {"max_seconds", l.max_trim_seconds}}},
          {"sweep", {{"max_points", l.max_sweep_points}, {"max_values_per_axis", 1001}}},
          {"optimize",
           {{"max_conditions", l.max_optimize_conditions},
            {"max_independents", l.max_optimize_independents},
            {"max_targets", l.max_optimize_measures},
            {"max_constraints", l.max_optimize_measures},
            {"max_holds", l.max_optimize_measures},
            {"max_mode_limits", l.max_optimize_mode_limits},
            {"max_iterations", l.max_optimize_iterations},
            {"max_seconds", l.max_optimize_seconds}}},
          {"track",
           {{"max_conditions", l.max_conditions}, {"max_targets", l.max_track_measures}, {"max_constraints", l.max_track_measures}}},
          {"simulate",
           {{"max_duration_s", l.max_simulated_seconds},
            {"max_samples", l.max_simulation_samples},
            {"max_values", l.max_simulation_values},
            {"max_seconds", l.max_simulate_seconds}}},
          {"runs",
           {{"max_stored_result_bytes", l.max_stored_result_bytes},
            {"max_age_seconds", l.runs_max_age_seconds},
            {"max_bytes", l.runs_max_bytes},
            {"max_pinned_bytes", l.runs_max_bytes / 2}}}};
}

// ---- meta -------------------------------------------------------------------------------------

Outcome Service::health() {
  auto v = db_.schema_version();
  if (!v) return fail_with(failure(codes::unavailable, "the database does not answer"));
  return ok({{"status", "ok"}, {"database", "ok"}, {"schema_version", *v}});
}

Outcome Service::version() {
  return ok({{"name", "pitlane-server"},
             {"version", PITLANE_VERSION},
             {"api", "v1"},
             {"schema_version", storage::latest_schema_version()},
             {"units", "SI: m, kg, s, N, N/m, rad"}});
}

Outcome Service::openapi() {
  Reply r;
  static const std::string text = openapi_document().dump();
  r.text = text;
  return r;
}

Outcome Service::quantities() {
  json list = json::array();
  for (const auto& q : quantity_table())
    list.push_back({{"name", std::string(q.name)}, {"unit", unit_symbol(q.unit)}, {"definition", std::string(q.definition)}});
  return ok({{"quantities", list}});
}

// ---- vehicles ---------------------------------------------------------------------------------

Outcome Service::list_vehicles() {
  auto rows = db_.list_vehicles();
  if (!rows) return fail_with(from_storage(rows.error()));
  json list = json::array();
  for (const auto& r : *rows) list.push_back(vehicle_summary(r));
  return ok({{"vehicles", list}});
}

Outcome Service::create_vehicle(std::string_view body) {
  auto doc = parse_body(body, limits_.max_json_depth);
  if (!doc) return fail_with(doc.error());
  Issues issues;
  auto in = read_vehicle_body(*doc, "", issues);
  if (!issues.empty() || !in) return fail_with(issues.failure());
  auto row = db_.create_vehicle({in->description.name, in->document});
  if (!row) return fail_with(from_storage(row.error()));
  return created(vehicle_json(*row), "/vehicles/" + std::to_string(row->id), row->version);
}

Outcome Service::get_vehicle(std::int64_t id) {
  auto row = db_.get_vehicle(id);
  if (!row) return fail_with(from_storage(row.error()));
  return ok(vehicle_json(*row), row->version);
}

Outcome Service::replace_vehicle(std::int64_t id, std::string_view body, std::optional<std::int64_t> if_match) {
  auto doc = parse_body(body, limits_.max_json_depth);
  if (!doc) return fail_with(doc.error());
  Issues issues;
  auto in = read_vehicle_body(*doc, "", issues);
  if (in && in->id && *in->id != id) issues.add("invalid_vehicle", "/id", "is " + std::to_string(*in->id) + ", not the id in the URL");
  if (!issues.empty() || !in) return fail_with(issues.failure());
  auto version = expected_version(if_match, in->version, "vehicle");
  if (!version) return fail_with(version.error());
  // Setups of the vehicle must stay valid: a replaced vehicle that drops an adjustable a setup
  // uses would leave that setup unusable.
  auto setups = db_.list_setups(id);
  if (!setups) return fail_with(from_storage(setups.error()));
  for (const auto& s : *setups) {
    Issues setup_issues;
    const json values = parse_stored(s.values_json);
    Setup setup;
    if (values.is_object())
      for (auto it = values.begin(); it != values.end(); ++it)
        if (it->is_number()) setup[it.key()] = it->get<double>();
    build_with_setup(in->description, setup, "/values", SetupMode::pit_lane, setup_issues);
    if (!setup_issues.empty()) {
      Failure f = setup_issues.failure();
      std::vector<Issue> out;
      for (const auto& i : f.error.issues)
        out.push_back({"", "setup " + std::to_string(s.id) + " ('" + s.name + "') " + i.path + ": " + i.message});
      return fail_with(failure("invalid_vehicle",
                               "the new vehicle would make setup " + std::to_string(s.id) + " ('" + s.name +
                                   "') invalid; change or delete the setup first",
                               std::move(out)));
    }
  }
  auto row = db_.update_vehicle(id, *version, {in->description.name, in->document});
  if (!row) return fail_with(from_storage(row.error()));
  return ok(vehicle_json(*row), row->version);
}

Outcome Service::delete_vehicle(std::int64_t id, std::optional<std::int64_t> if_match) {
  auto r = db_.delete_vehicle(id, if_match);
  if (!r) return fail_with(from_storage(r.error()));
  return ok({{"deleted", {{"vehicle_id", id}}}});
}

Outcome Service::vehicle_adjustables(std::int64_t id) {
  auto m = stored_model(id, std::nullopt);
  if (!m) return fail_with(m.error());
  VehicleDescription d = (*m)->model.description;
  std::map<std::string, ParameterInfo> info;
  for (auto& p : list_parameters(d)) info[p.path] = p;
  json list = json::array();
  for (const auto& a : d.adjustables) {
    json e = {{"path", a.path}, {"label", a.label}, {"min", a.min}, {"max", a.max}};
    if (a.step > 0) e["step"] = a.step;
    if (!a.values.empty()) e["values"] = a.values;
    auto it = info.find(a.path);
    e["unit"] = it != info.end() ? unit_symbol(it->second.unit) : "1";
    if (auto v = get_parameter(d, a.path)) e["value"] = *v;
    list.push_back(e);
  }
  return ok({{"vehicle_id", id}, {"vehicle_version", *(*m)->vehicle_version}, {"adjustables", list}});
}

// ---- setups -----------------------------------------------------------------------------------

Outcome Service::list_setups(std::int64_t vehicle_id) {
  auto rows = db_.list_setups(vehicle_id);
  if (!rows) return fail_with(from_storage(rows.error()));
  json list = json::array();
  for (const auto& r : *rows) list.push_back(setup_json(r));
  return ok({{"setups", list}});
}

Outcome Service::create_setup(std::int64_t vehicle_id, std::string_view body, const Caller& caller) {
  auto doc = parse_body(body, limits_.max_json_depth);
  if (!doc) return fail_with(doc.error());
  auto base = stored_model(vehicle_id, std::nullopt);
  if (!base) return fail_with(base.error());
  Issues issues;
  auto in = read_setup_body(*doc, "", &(*base)->model.description, issues);
  if (in && in->vehicle_id && *in->vehicle_id != vehicle_id)
    issues.add("invalid_setup", "/vehicle_id", "is " + std::to_string(*in->vehicle_id) + ", not the vehicle in the URL");
  if (!issues.empty() || !in) return fail_with(issues.failure());
  if (!doc->contains("author")) in->fields.author = caller.name;
  auto row = db_.create_setup(vehicle_id, in->fields);
  if (!row) return fail_with(from_storage(row.error(), "/parent_id"));
  return created(setup_json(*row), "/setups/" + std::to_string(row->id), row->version);
}

Outcome Service::get_setup(std::int64_t id) {
  auto row = db_.get_setup(id);
  if (!row) return fail_with(from_storage(row.error()));
  return ok(setup_json(*row), row->version);
}

Outcome Service::replace_setup(std::int64_t id, std::string_view body, std::optional<std::int64_t> if_match,
                               const Caller& caller) {
  auto doc = parse_body(body, limits_.max_json_depth);
  if (!doc) return fail_with(doc.error());
  auto current = db_.get_setup(id);
  if (!current) return fail_with(from_storage(current.error()));
  auto base = stored_model(current->vehicle_id, std::nullopt);
  if (!base) return fail_with(base.error());
  Issues issues;
  auto in = read_setup_body(*doc, "", &(*base)->model.description, issues);
  if (in && in->id && *in->id != id) issues.add("invalid_setup", "/id", "is " + std::to_string(*in->id) + ", not the id in the URL");
  if (in && in->vehicle_id && *in->vehicle_id != current->vehicle_id)
    issues.add("invalid_setup", "/vehicle_id", "a setup cannot move to another vehicle (create one there instead)");
  if (!issues.empty() || !in) return fail_with(issues.failure());
  auto version = expected_version(if_match, in->version, "setup");
  if (!version) return fail_with(version.error());
  if (!in->parent_given) in->fields.parent_id = current->parent_id;  // omitted: unchanged
  if (!doc->contains("author")) in->fields.author = caller.name.empty() ? current->author : caller.name;
  auto row = db_.update_setup(id, *version, in->fields);
  if (!row) return fail_with(from_storage(row.error(), "/parent_id"));
  return ok(setup_json(*row), row->version);
}

Outcome Service::delete_setup(std::int64_t id, std::optional<std::int64_t> if_match) {
  auto r = db_.delete_setup(id, if_match);
  if (!r) return fail_with(from_storage(r.error()));
  return ok({{"deleted", {{"setup_id", id}}}});
}

Outcome Service::setup_history(std::int64_t id) {
  auto rows = db_.setup_history(id);
  if (!rows) return fail_with(from_storage(rows.error()));
  json list = json::array();
  for (const auto& r : *rows) list.push_back(setup_json(r));
  return ok({{"setup_id", id}, {"history", list}});
}

Outcome Service::setup_diff(std::int64_t id, std::int64_t other) {
  auto a = db_.get_setup(id);
  if (!a) return fail_with(from_storage(a.error()));
  auto b = db_.get_setup(other);
  if (!b) return fail_with(from_storage(b.error()));
  auto va = stored_model(a->vehicle_id, std::nullopt);
  if (!va) return fail_with(va.error());
  auto vb = stored_model(b->vehicle_id, std::nullopt);
  if (!vb) return fail_with(vb.error());
  const json xa = parse_stored(a->values_json), xb = parse_stored(b->values_json);
  std::set<std::string> paths;
  for (const json* x : {&xa, &xb})
    if (x->is_object())
      for (auto it = x->begin(); it != x->end(); ++it) paths.insert(it.key());
  VehicleDescription da = (*va)->model.description, db = (*vb)->model.description;
  std::map<std::string, Unit> units;
  for (auto& p : list_parameters(da)) units[p.path] = p.unit;
  // A value a setup does not override is the vehicle's own: the diff compares what is set.
  auto effective = [](const json& values, const VehicleDescription& d, const std::string& path) -> std::pair<json, std::string> {
    if (values.is_object() && values.contains(path) && values[path].is_number()) return {values[path], "setup"};
    auto v = get_parameter(d, path);
    return {v ? json(*v) : json(nullptr), "vehicle"};
  };
  json differences = json::array(), same = json::array();
  for (const auto& p : paths) {
    auto [from, from_source] = effective(xa, da, p);
    auto [to, to_source] = effective(xb, db, p);
    if (from == to) {
      same.push_back(p);
      continue;
    }
    std::string label = p;  // one label per adjustable: the vehicle's, as the page and the CLI show it
    for (const auto& a : db.adjustables)
      if (a.path == p && !a.label.empty()) label = a.label;
    json d = {{"path", p}, {"unit", units.count(p) ? unit_symbol(units[p]) : "1"}, {"label", label}, {"from", from}, {"to", to},
              {"from_source", from_source}, {"to_source", to_source}};
    if (from.is_number() && to.is_number()) d["change"] = to.get<double>() - from.get<double>();
    differences.push_back(d);
  }
  auto brief = [](const storage::SetupRow& r) {
    return json{{"id", r.id}, {"name", r.name}, {"vehicle_id", r.vehicle_id}, {"version", r.version}};
  };
  return ok({{"from", brief(*a)},
             {"to", brief(*b)},
             {"same_vehicle", a->vehicle_id == b->vehicle_id},
             {"differences", differences},
             {"unchanged", same}});
}

// ---- tracks -----------------------------------------------------------------------------------

Outcome Service::list_tracks() {
  auto rows = db_.list_tracks();
  if (!rows) return fail_with(from_storage(rows.error()));
  json list = json::array();
  for (const auto& r : *rows) list.push_back(track_json(r));
  return ok({{"tracks", list}});
}

Outcome Service::create_track(std::string_view body) {
  auto doc = parse_body(body, limits_.max_json_depth);
  if (!doc) return fail_with(doc.error());
  Issues issues;
  auto in = read_track_body(*doc, "", limits_, issues);
  if (!issues.empty() || !in) return fail_with(issues.failure());
  auto row = db_.create_track(in->fields);
  if (!row) return fail_with(from_storage(row.error()));
  return created(track_json(*row), "/tracks/" + std::to_string(row->id), row->version);
}

Outcome Service::get_track(std::int64_t id) {
  auto row = db_.get_track(id);
  if (!row) return fail_with(from_storage(row.error()));
  return ok(track_json(*row), row->version);
}

Outcome Service::replace_track(std::int64_t id, std::string_view body, std::optional<std::int64_t> if_match) {
  auto doc = parse_body(body, limits_.max_json_depth);
  if (!doc) return fail_with(doc.error());
  Issues issues;
  auto in = read_track_body(*doc, "", limits_, issues);
  if (in && in->id && *in->id != id) issues.add(codes::invalid_track, "/id", "is " + std::to_string(*in->id) + ", not the id in the URL");
  if (!issues.empty() || !in) return fail_with(issues.failure());
  auto version = expected_version(if_match, in->version, "track");
  if (!version) return fail_with(version.error());
  auto row = db_.update_track(id, *version, in->fields);
  if (!row) return fail_with(from_storage(row.error()));
  return ok(track_json(*row), row->version);
}

Outcome Service::delete_track(std::int64_t id, std::optional<std::int64_t> if_match) {
  auto r = db_.delete_track(id, if_match);
  if (!r) return fail_with(from_storage(r.error()));
  return ok({{"deleted", {{"track_id", id}}}});
}

// ---- models for computing ---------------------------------------------------------------------

std::expected<std::shared_ptr<const Service::Resolved>, Failure> Service::stored_model(
    std::int64_t vehicle_id, std::optional<std::int64_t> setup_id) {
  // Read before the versions: an edit committed meanwhile makes the entry stored below stale.
  const std::uint64_t edits = db_.edit_count();
  const auto current_key = std::make_pair(vehicle_id, setup_id.value_or(0));
  {
    std::lock_guard lock(cache_mutex_);
    if (auto it = current_.find(current_key); it != current_.end() && it->second.first == edits) return it->second.second;
  }
  auto remember = [&](const std::shared_ptr<const Resolved>& r) {  // cache_mutex_ held
    if (current_.size() >= 64) current_.clear();
    current_[current_key] = {edits, r};
  };
  auto vversion = db_.vehicle_version(vehicle_id);
  if (!vversion) return std::unexpected(from_storage(vversion.error()));
  std::optional<storage::SetupRow> setup;
  if (setup_id) {
    auto s = db_.get_setup(*setup_id);
    if (!s) return std::unexpected(from_storage(s.error()));
    setup = std::move(*s);
  }
  auto key = std::make_tuple(vehicle_id, *vversion, setup_id.value_or(0), setup ? setup->version : 0);
  std::uint64_t generation = 0;
  {
    std::lock_guard lock(cache_mutex_);
    if (auto it = cache_.find(key); it != cache_.end()) {
      remember(it->second);
      return it->second;
    }
    generation = cache_generation_;
  }
  auto row = db_.get_vehicle(vehicle_id);
  if (!row) return std::unexpected(from_storage(row.error()));
  std::get<1>(key) = row->version;  // it may have changed since the version was read
  const json doc = parse_stored(row->document);
  auto description = vehicle_from_json(doc);
  if (!description) {
    Failure f = failure(codes::internal, "stored vehicle " + std::to_string(vehicle_id) + " no longer reads: " +
                                             description.error().message);
    return std::unexpected(f);
  }
  Setup values;
  if (setup) {
    const json x = parse_stored(setup->values_json);
    if (x.is_object())
      for (auto it = x.begin(); it != x.end(); ++it)
        if (it->is_number()) values[it.key()] = it->get<double>();
  }
  Issues issues;
  auto model = build_with_setup(*description, values, "/values", SetupMode::pit_lane, issues);
  if (!model) {
    Failure f = issues.failure("stored setup " + std::to_string(setup_id.value_or(0)) + " does not apply to vehicle " +
                               std::to_string(vehicle_id) + " version " + std::to_string(row->version));
    return std::unexpected(f);
  }
  auto resolved = std::make_shared<Resolved>(std::move(*model), vehicle_id, row->version, setup_id,
                                                      setup ? std::optional<std::int64_t>(setup->version) : std::nullopt);
  std::lock_guard lock(cache_mutex_);
  if (generation != cache_generation_) return std::shared_ptr<const Resolved>(resolved);
  if (cache_.size() >= 64) cache_.clear();  // a handful of bikes and setups is the working set
  cache_[key] = resolved;
  remember(resolved);
  return std::shared_ptr<const Resolved>(resolved);
}

std::expected<std::shared_ptr<const Service::Resolved>, Failure> Service::resolve(const json& req) {
  Issues issues;
  const bool inline_vehicle = req.contains("vehicle"), inline_setup = req.contains("setup");
  auto vehicle_id = read_id(req, "vehicle_id", "", codes::invalid_request, issues, false);
  auto setup_id = read_id(req, "setup_id", "", codes::invalid_request, issues, false);
  SetupMode mode = SetupMode::pit_lane;
  if (auto m = read_string(req, "setup_mode", "", codes::invalid_request, issues, false)) {
    if (*m == "development") mode = SetupMode::development;
    else if (*m != "pit_lane") issues.add(codes::invalid_request, "/setup_mode", "must be \"pit_lane\" or \"development\"");
  }
  if (inline_vehicle && req.contains("vehicle_id"))
    issues.add(codes::invalid_request, "/vehicle_id", "give either an inline vehicle or a vehicle_id, not both");
  if (inline_setup && req.contains("setup_id"))
    issues.add(codes::invalid_request, "/setup_id", "give either an inline setup or a setup_id, not both");
  if (inline_vehicle && req.contains("setup_id"))
    issues.add(codes::invalid_request, "/setup_id", "a stored setup applies to its stored vehicle: use vehicle_id");
  if (!inline_vehicle && !req.contains("vehicle_id") && !req.contains("setup_id"))
    issues.add(codes::invalid_request, "/vehicle_id", "is missing: give vehicle_id, setup_id or an inline vehicle");
  if (!issues.empty()) return std::unexpected(issues.failure());

  // An inline setup is read on its vehicle (its units converted with the vehicle's own data).
  Setup inline_values;
  auto read_inline = [&](const VehicleDescription& v) -> std::optional<Failure> {
    auto s = setup_from_json(req["setup"], v, "/setup");
    if (!s) return Failure{s.error(), json::object()};
    inline_values = *s;
    return std::nullopt;
  };
  const std::string values_at = inline_setup && req["setup"].contains("values") ? "/setup/values" : "/setup";

  if (inline_vehicle) {
    auto v = vehicle_from_json(req["vehicle"], "/vehicle");
    if (!v) return std::unexpected(Failure{v.error(), json::object()});
    Issues implausible;
    check_plausible(*v, "/vehicle", implausible);
    if (!implausible.empty()) return std::unexpected(implausible.failure());
    if (!inline_setup) {
      auto m = build_model(*v);
      if (!m) {
        Issues bad;
        for (const auto& i : m.error().issues) bad.add("invalid_vehicle", pointer_from_path(i.path, "/vehicle"), i.message);
        return std::unexpected(bad.failure(m.error().message));
      }
      return std::make_shared<const Resolved>(std::move(*m), std::nullopt, std::nullopt, std::nullopt, std::nullopt);
    }
    if (auto bad = read_inline(*v)) return std::unexpected(*bad);
    auto m = build_with_setup(*v, inline_values, values_at, mode, issues);
    if (!m) return std::unexpected(issues.failure());
    return std::make_shared<const Resolved>(std::move(*m), std::nullopt, std::nullopt, std::nullopt, std::nullopt);
  }

  if (setup_id) {
    auto s = db_.get_setup(*setup_id);
    if (!s) {
      if (s.error().code == storage::ErrorCode::not_found)
        return std::unexpected(failure(codes::invalid_reference, s.error().message, {{"/setup_id", s.error().message}}));
      return std::unexpected(from_storage(s.error()));
    }
    if (vehicle_id && *vehicle_id != s->vehicle_id)
      return std::unexpected(failure(codes::invalid_reference, "setup " + std::to_string(*setup_id) + " belongs to vehicle " +
                                                                   std::to_string(s->vehicle_id),
                                     {{"/setup_id", "belongs to vehicle " + std::to_string(s->vehicle_id)}}));
    vehicle_id = s->vehicle_id;
  }
  auto stored = stored_model(*vehicle_id, setup_id);
  if (!stored) {
    Failure f = stored.error();
    if (f.error.code == codes::not_found) {
      f.error.code = codes::invalid_reference;
      f.error.issues = {{"/vehicle_id", f.error.message}};
    }
    return std::unexpected(f);
  }
  if (!inline_setup) return *stored;
  if (auto bad = read_inline((*stored)->model.description)) return std::unexpected(*bad);
  auto m = build_with_setup((*stored)->model.description, inline_values, values_at, mode, issues);
  if (!m) return std::unexpected(issues.failure());
  return std::make_shared<const Resolved>(std::move(*m), (*stored)->vehicle_id, (*stored)->vehicle_version, std::nullopt, std::nullopt);
}

// ---- compute ----------------------------------------------------------------------------------

namespace {

// The solver's should_stop for a computation whose client may leave: true once the client is
// gone, asked of the connection at most every `every`-th call (a poll(2) each; a sweep asks
// before each of its points). `stopped` remembers that it said so.
struct ClientStop {
  const Interrupt& interrupt;
  int every = 1;
  bool stopped = false;
  int calls = 0;
  std::function<bool()> hook() {
    return [this] {
      if (!stopped && ++calls % every == 0 && interrupt.gone()) stopped = true;
      return stopped;
    };
  }
};

}  // namespace

Outcome Service::trim(std::string_view body, const Interrupt& interrupt) {
  auto doc = parse_body(body, limits_.max_json_depth);
  if (!doc) return fail_with(doc.error());
  const json& req = *doc;
  if (!req.is_object()) return fail_with(failure(codes::invalid_request, "the request must be a JSON object", {{"", "must be an object"}}));
  Issues issues;
  check_keys(req, {"vehicle", "vehicle_id", "setup", "setup_id", "setup_mode", "conditions", "track_id", "points"}, "",
             codes::invalid_request, issues);
  auto track_id = read_id(req, "track_id", "", codes::invalid_request, issues, false);
  // "points": true adds each converged trim's key points (for drawings, the web page's).
  bool with_points = false;
  if (auto p = req.find("points"); p != req.end()) {
    if (p->is_boolean()) with_points = p->get<bool>();
    else issues.add(codes::invalid_request, "/points", "must be true or false, not " + type_name(*p));
  }
  std::vector<Condition> conditions;
  if (auto cs = req.find("conditions"); cs != req.end()) {
    if (!cs->is_array() || cs->empty()) {
      issues.add(codes::invalid_request, "/conditions", "must be a non-empty array of conditions");
    } else if (cs->size() > limits_.max_conditions) {
      issues.add(codes::invalid_request, "/conditions",
                 "has " + std::to_string(cs->size()) + " conditions; at most " + std::to_string(limits_.max_conditions) +
                     " per request (a sweep covers grids)");
    } else {
      for (std::size_t i = 0; i < cs->size(); ++i) {
        auto c = condition_from_json((*cs)[i], "/conditions/" + std::to_string(i));
        if (!c) issues.add_error(c.error());
        else conditions.push_back(*c);
      }
    }
  } else if (!track_id) {
    issues.add(codes::invalid_request, "/conditions", "is missing (or give track_id to trim a track's conditions)");
  }
  if (!issues.empty()) return fail_with(issues.failure());
  if (track_id) {
    auto t = db_.get_track(*track_id);
    if (!t) {
      if (t.error().code == storage::ErrorCode::not_found)
        return fail_with(failure(codes::invalid_reference, t.error().message, {{"/track_id", t.error().message}}));
      return fail_with(from_storage(t.error()));
    }
    if (!req.contains("conditions")) conditions = track_conditions(*t);
    if (conditions.empty())
      return fail_with(failure(codes::invalid_request, "track " + std::to_string(*track_id) + " has no conditions",
                               {{"/track_id", "names a track without conditions"}}));
    // A track stored before tracks were limited may have more: the same limit as a request's.
    if (conditions.size() > limits_.max_conditions)
      return fail_with(failure(codes::invalid_request,
                               "track " + std::to_string(*track_id) + " has " + std::to_string(conditions.size()) +
                                   " conditions; a trim takes at most " + std::to_string(limits_.max_conditions),
                               {{"/track_id", "names a track with more conditions than a trim takes"}}));
  }
  auto resolved = resolve(req);
  if (!resolved) return fail_with(resolved.error());
  if (interrupt.gone()) return fail_with(failure(codes::client_closed, "the client left before its trim started"));

  const auto start = std::chrono::steady_clock::now();
  const auto deadline = start + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                    std::chrono::duration<double>(limits_.max_trim_seconds));
  std::vector<TrimResult> trims;
  trims.reserve(conditions.size());
  for (std::size_t i = 0; i < conditions.size(); ++i) {
    // Between conditions: the deadline, and (every 8, a poll each) whether the client is still there.
    if (std::chrono::steady_clock::now() > deadline)
      return fail_with(failure(codes::deadline_exceeded,
                               "the trims took longer than the server's " + shortest(limits_.max_trim_seconds) + " s; " +
                                   std::to_string(i) + " of " + std::to_string(conditions.size()) +
                                   " conditions were solved (nothing was recorded): ask for fewer conditions"));
    if (i % 8 == 7 && interrupt.gone())
      return fail_with(failure(codes::client_closed, "the client left after " + std::to_string(i) + " of " +
                                                         std::to_string(conditions.size()) + " trims"));
    trims.push_back(solve_trim((*resolved)->model, conditions[i]));
  }
  const double duration = seconds_since(start);

  const StaticLoads& at_rest = (*resolved)->at_rest();  // a wheel near lifting is judged against these
  const std::string status = trims_status(trims);
  storage::RunRow run = (*resolved)->run(storage::RunKind::trim, status, body, duration, track_id);
  // {"trims": [...]}: trim_to_json's text, written in one pass without the tree.
  std::string text = trims_json(trims, at_rest, with_points);
  run.result_json = stored_result(text, trims, limits_.max_stored_result_bytes);
  // On disk before the reply: an acknowledged run survives a crash (group commit: one fsync for
  // every run queued meanwhile).
  const auto recorded = db_.record_run_durably(std::move(run));
  if (!recorded) return fail_with(from_storage(recorded.error()));
  const std::int64_t run_id = *recorded;

  // A failed trim is an answer, as in the CLI: 200 with each trim's own status and message; the
  // reply's "status" says whether all converged, "failed" how many did not. The stored result is
  // the trims; the reply adds the run's id and the summary (spliced: no second dump).
  std::size_t failed = 0;
  for (const auto& t : trims) failed += t.ok() ? 0 : 1;
  Reply r;
  r.text = "{\"run_id\":" + std::to_string(run_id) + ",\"status\":\"" + status + "\",\"failed\":" + std::to_string(failed) +
           "," + text.substr(1);
  r.run_id = run_id;
  return r;
}

namespace detail {

double seconds_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

std::string shortest(double v) {
  char buf[64];
  auto [end, ec] = std::to_chars(buf, buf + sizeof buf, v);
  return ec == std::errc() ? std::string(buf, end) : std::string("nan");
}

std::expected<json, Failure> parse_object(std::string_view body, int max_depth) {
  auto doc = parse_body(body, max_depth);
  if (doc && !doc->is_object())
    return std::unexpected(failure(codes::invalid_request, "the request must be a JSON object", {{"", "must be an object"}}));
  return doc;
}

Outcome recorded_reply(storage::Database& db, storage::RunRow run, const std::string& text) {
  const auto recorded = db.record_run_durably(std::move(run));
  if (!recorded) return std::unexpected(from_storage(recorded.error()));
  Reply r;
  r.text = "{\"run_id\":" + std::to_string(*recorded) + "," + text.substr(1);
  r.run_id = *recorded;
  return r;
}

}  // namespace detail

namespace {

// A speed as a number or {"from", "to", "step"} (m/s), expanded; issues at `at`.
std::vector<double> speeds_from(const json& req, const char* key, std::string_view code, Issues& issues,
                                std::size_t limit) {
  const std::string at = std::string("/") + key;
  auto it = req.find(key);
  if (it == req.end()) {
    issues.add(code, at, "is missing: a speed in m/s, or {\"from\", \"to\", \"step\"}");
    return {};
  }
  if (it->is_number()) return {it->get<double>()};
  if (!it->is_object()) {
    issues.add(code, at, "must be a number or {\"from\", \"to\", \"step\"}, not " + type_name(*it));
    return {};
  }
  check_keys(*it, {"from", "to", "step"}, at, code, issues);
  auto from = read_number(*it, "from", at, code, issues, true);
  auto to = read_number(*it, "to", at, code, issues, true);
  auto step = read_number(*it, "step", at, code, issues, true);
  if (!from || !to || !step) return {};
  if (!(*step > 0.0)) {
    issues.add(code, at + "/step", "must be above 0 m/s");
    return {};
  }
  if (*to < *from) {
    issues.add(code, at + "/to", "must not be below from");
    return {};
  }
  const double count = std::floor((*to - *from) / *step + 1e-9) + 1.0;
  if (count > static_cast<double>(limit)) {
    issues.add(code, at, "gives " + std::to_string(static_cast<long long>(count)) + " speeds; at most " +
                             std::to_string(limit) + " per request");
    return {};
  }
  std::vector<double> v;
  for (int i = 0; i < static_cast<int>(count); ++i) v.push_back(*from + i * *step);
  return v;
}

}  // namespace

Outcome Service::modes(std::string_view body, const Interrupt& interrupt) {
  auto doc = parse_object(body, limits_.max_json_depth);
  if (!doc) return fail_with(doc.error());
  const json& req = *doc;
  Issues issues;
  const std::string_view code = codes::invalid_request;
  check_keys(req, {"vehicle", "vehicle_id", "setup", "setup_id", "setup_mode", "conditions", "speed", "ax", "ay",
                   "front_brake_share", "engine_brake_share"},
             "", code, issues);
  std::vector<Condition> conditions;
  if (auto cs = req.find("conditions"); cs != req.end()) {
    if (req.contains("speed")) issues.add(code, "/speed", "give either conditions or a speed (range), not both");
    if (!cs->is_array() || cs->empty()) {
      issues.add(code, "/conditions", "must be a non-empty array of conditions");
    } else if (cs->size() > limits_.max_modes_points) {
      issues.add(code, "/conditions", "has " + std::to_string(cs->size()) + " conditions; at most " +
                                          std::to_string(limits_.max_modes_points) + " per request");
    } else {
      for (std::size_t i = 0; i < cs->size(); ++i) {
        auto c = condition_from_json((*cs)[i], "/conditions/" + std::to_string(i));
        if (!c) issues.add_error(c.error());
        else conditions.push_back(*c);
      }
    }
  } else {
    Condition base;
    if (auto v = read_number(req, "ax", "", code, issues, false)) base.ax = *v;
    if (auto v = read_number(req, "ay", "", code, issues, false)) base.ay = *v;
    if (auto v = read_number(req, "front_brake_share", "", code, issues, false)) base.front_brake_share = *v;
    if (auto v = read_number(req, "engine_brake_share", "", code, issues, false)) base.engine_brake_share = *v;
    for (double v : speeds_from(req, "speed", code, issues, limits_.max_modes_points)) {
      Condition c = base;
      c.speed = v;
      for (const Issue& i : validate_condition(c)) issues.add(code, "/" + i.path, i.message);
      conditions.push_back(c);
    }
  }
  if (!issues.empty()) return fail_with(issues.failure());
  auto resolved = resolve(req);
  if (!resolved) return fail_with(resolved.error());
  const auto start = std::chrono::steady_clock::now();
  ClientStop stop{interrupt};
  const std::vector<ModesPoint> points = stability_map((*resolved)->model, conditions, stop.hook());
  if (stop.stopped)
    return fail_with(failure(codes::client_closed, "the client left during its stability map (nothing was recorded)"));
  const double duration = seconds_since(start);
  bool all_ok = true;
  for (const ModesPoint& p : points) all_ok = all_ok && p.code == "ok";
  std::string text = modes_to_json(points).dump();
  storage::RunRow run = (*resolved)->run(storage::RunKind::modes, all_ok ? "ok" : "partial", body, duration, std::nullopt);
  run.result_json = text.size() <= limits_.max_stored_result_bytes ? text : std::string("{\"summarised\":true}");
  return recorded_reply(db_, std::move(run), text);
}

Outcome Service::frf(std::string_view body) {
  auto doc = parse_object(body, limits_.max_json_depth);
  if (!doc) return fail_with(doc.error());
  const json& req = *doc;
  Issues issues;
  const std::string_view code = codes::invalid_request;
  check_keys(req, {"vehicle", "vehicle_id", "setup", "setup_id", "setup_mode", "condition", "input", "output", "from",
                   "to", "points"},
             "", code, issues);
  std::optional<Condition> condition;
  if (auto c = req.find("condition"); c == req.end()) {
    issues.add(code, "/condition", "is missing: the condition to linearise at");
  } else if (auto parsed = condition_from_json(*c, "/condition"); !parsed) {
    issues.add_error(parsed.error());
  } else {
    condition = *parsed;
  }
  const auto input = read_string(req, "input", "", code, issues, true);
  const auto output = read_string(req, "output", "", code, issues, true);
  const double from = read_number(req, "from", "", code, issues, false).value_or(0.1);
  const double to = read_number(req, "to", "", code, issues, false).value_or(30.0);
  const double count = read_number(req, "points", "", code, issues, false).value_or(200.0);
  if (!(from > 0.0)) issues.add(code, "/from", "must be above 0 Hz (the frequencies are spaced logarithmically)");
  if (!(to > from)) issues.add(code, "/to", "must be above from");
  if (!(count >= 2.0 && count <= limits_.max_frf_frequencies && count == std::floor(count)))
    issues.add(code, "/points", "must be a whole number from 2 to " + std::to_string(limits_.max_frf_frequencies));
  if (input) {
    bool known = false;
    std::string all;
    for (const char* n : kDynamicInputNames) {
      known = known || *input == n;
      all += (all.empty() ? "" : ", ") + std::string(n);
    }
    if (!known) issues.add(code, "/input", "'" + printable(*input) + "' is not an input; one of " + all);
  }
  if (!issues.empty()) return fail_with(issues.failure());
  auto resolved = resolve(req);
  if (!resolved) return fail_with(resolved.error());
  const Model& model = (*resolved)->model;
  const std::vector<std::string> outputs = frf_outputs(model);
  // A coordinate the vehicle declares rigid is no output either; frequency_response says why.
  const StateLayout layout = state_layout(model);
  const std::vector<int> locked = locked_states(layout);
  const bool locked_output = std::any_of(locked.begin(), locked.end(), [&](int i) { return layout.names[i] == *output; });
  if (!locked_output && std::find(outputs.begin(), outputs.end(), *output) == outputs.end()) {
    std::string all;
    for (const auto& n : outputs) all += (all.empty() ? "" : ", ") + n;
    return fail_with(failure(code, "'" + printable(*output) + "' is not an output of this vehicle",
                             {{"/output", "one of " + all}}));
  }
  const auto start = std::chrono::steady_clock::now();
  const TrimResult trim = linearisation_point(model, *condition);
  if (!trim.ok())
    return fail_with(failure(codes::no_equilibrium, "no equilibrium to linearise at: " + trim.message,
                             {{"/condition", std::string(status_code(trim.status)) + ": " + trim.message}}));
  auto pts = frequency_response(model, trim, *input, *output, log_frequencies(from, to, static_cast<int>(count)));
  if (!pts) {
    std::vector<Issue> at;
    for (const Issue& i : pts.error().issues)
      at.push_back({i.path == "input" || i.path == "output" ? "/" + i.path : "/condition/" + i.path, i.message});
    return fail_with(failure(pts.error().code, pts.error().message, std::move(at)));
  }
  const double duration = seconds_since(start);
  std::string text = frf_to_json(trim.condition, *input, *output, *pts).dump();
  storage::RunRow run = (*resolved)->run(storage::RunKind::frf, "ok", body, duration, std::nullopt);
  run.result_json = text;
  return recorded_reply(db_, std::move(run), text);
}

Outcome Service::optimize(std::string_view body, const Caller& caller, std::optional<std::int64_t> track_id,
                          const Interrupt& interrupt) {
  // The deadline runs from the request's arrival: the wait for the optimiser counts.
  const auto arrived = std::chrono::steady_clock::now();
  const auto deadline = arrived + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                      std::chrono::duration<double>(limits_.max_optimize_seconds));
  auto doc = parse_body(body, limits_.max_json_depth);
  if (!doc) return fail_with(doc.error());
  json req = *doc;
  if (!req.is_object()) return fail_with(failure(codes::invalid_request, "the request must be a JSON object", {{"", "must be an object"}}));
  if (track_id) {
    auto t = db_.get_track(*track_id);
    if (!t) return fail_with(from_storage(t.error()));
    if (!req.contains("conditions")) req["conditions"] = parse_stored(t->conditions_json);
    if (!req.contains("targets")) req["targets"] = parse_stored(t->targets_json);
    if (!req.contains("constraints")) req["constraints"] = parse_stored(t->constraints_json);
  }
  {
    // Its size, before anything is read: each evaluation solves every condition with the
    // sensitivities of every measure to every independent.
    Issues issues;
    auto count = [&](const char* key, std::size_t most, const char* what) {
      auto it = req.find(key);
      if (it != req.end() && it->is_array() && it->size() > most)
        issues.add(codes::invalid_request, std::string("/") + key,
                   "has " + std::to_string(it->size()) + " " + what + "; an optimisation takes at most " + std::to_string(most));
    };
    count("conditions", limits_.max_optimize_conditions, "conditions");
    count("independents", limits_.max_optimize_independents, "independents");
    count("targets", limits_.max_optimize_measures, "targets");
    count("constraints", limits_.max_optimize_measures, "constraints");
    count("hold", limits_.max_optimize_measures, "holds");
    count("mode_limits", limits_.max_optimize_mode_limits, "mode limits");
    if (auto it = req.find("max_iterations"); it != req.end() && it->is_number() && it->get<double>() > limits_.max_optimize_iterations)
      issues.add(codes::invalid_request, "/max_iterations",
                 "at most " + std::to_string(limits_.max_optimize_iterations) + " (the wall time is capped anyway)");
    if (!issues.empty()) {
      Failure f = issues.failure();
      if (track_id)
        for (auto& i : f.error.issues)
          if (i.path == "/conditions" || i.path == "/targets" || i.path == "/constraints")
            i.message += " (track " + std::to_string(*track_id) + " fills it when the request leaves it out)";
      return fail_with(std::move(f));
    }
  }
  // The vehicle first: values with units are read on it (mm of preload through its rates).
  auto resolved = resolve(req);
  if (!resolved) return fail_with(resolved.error());
  auto request = optimization_request_from_json(req, "", {"vehicle", "vehicle_id", "setup", "setup_id", "setup_mode", "save_as"},
                                                &(*resolved)->model.description);
  if (!request) return fail_with(Failure{request.error(), json::object()});
  // save_as: {"name", "notes"} of the setup to store.
  std::optional<std::string> save_name;
  std::string save_notes;
  if (auto it = req.find("save_as"); it != req.end()) {
    Issues issues;
    if (!it->is_object() || !it->contains("name") || !(*it)["name"].is_string() || (*it)["name"].get<std::string>().empty())
      issues.add(codes::invalid_request, "/save_as", "must be an object {\"name\": ..., \"notes\": ...} with a name");
    else if (it->contains("notes") && !(*it)["notes"].is_string())
      issues.add(codes::invalid_request, "/save_as/notes", "must be a string");
    if (!issues.empty()) return fail_with(issues.failure());
    if (!caller.may_write)
      return fail_with(failure(codes::forbidden, "saving the result as a setup needs the engineer role"));
    save_name = (*it)["name"].get<std::string>();
    save_notes = it->value("notes", std::string());
  }
  if (save_name && !(*resolved)->vehicle_id)
    return fail_with(failure(codes::invalid_request, "save_as needs a stored vehicle (vehicle_id or setup_id), not an inline one",
                             {{"/save_as", "the vehicle is inline: there is nowhere to store the setup"}}));

  // One optimisation at a time in the server: the optimiser serialises its Ipopt solves itself
  // (MUMPS keeps global state), and whole optimisations queued one behind the other keep the
  // trims and reads of other clients responsive under load rather than sharing the cores with
  // several half-done optimisations. The wait is bounded by the deadline, and a client that left
  // while it waited is not computed for.
  static std::timed_mutex one_at_a_time;
  std::unique_lock lock(one_at_a_time, std::defer_lock);
  while (!lock.try_lock_for(std::chrono::milliseconds(50))) {
    if (interrupt.gone()) return fail_with(failure(codes::client_closed, "the client left while its optimisation waited"));
    if (std::chrono::steady_clock::now() >= deadline)
      return fail_with(failure(codes::deadline_exceeded,
                               "the optimiser was busy with others for the whole " + shortest(limits_.max_optimize_seconds) +
                                   " s an optimisation may take; try again"));
  }
  if (interrupt.gone()) return fail_with(failure(codes::client_closed, "the client left before its optimisation started"));
  const auto start = std::chrono::steady_clock::now();
  // The optimiser stops at its time limit and then reports on the best setup found (snapping,
  // the report's trims and sensitivities: an evaluation or two of every condition); the limit is
  // what is left of the deadline less a reserve for that, so that the reply leaves by the deadline.
  const double left = std::chrono::duration<double>(deadline - start).count();
  const double reserve = std::max(0.05, 0.1 * limits_.max_optimize_seconds);
  if (left < 2 * reserve)
    return fail_with(failure(codes::deadline_exceeded,
                             "the optimiser was busy with others for nearly all of the " + shortest(limits_.max_optimize_seconds) +
                                 " s an optimisation may take; try again"));
  request->time_limit = std::min(request->time_limit, left - reserve);
  ClientStop stop{interrupt};
  request->should_stop = stop.hook();
  auto result = pitlane::optimize((*resolved)->model.description, *request);
  lock.unlock();
  request->should_stop = nullptr;  // `stop` ends with this scope
  if (stop.stopped)
    return fail_with(failure(codes::client_closed, "the client left during its optimisation (nothing was recorded)"));
  const double duration = seconds_since(start);
  if (!result) {
    Error e = result.error();
    for (auto& i : e.issues)
      if (!i.path.empty() && i.path[0] != '/') i.path = pointer_from_path(i.path);
    if (e.code == "invalid_request" || e.code == "invalid_vehicle") e.code = codes::invalid_request;
    return fail_with(Failure{e, json::object()});
  }
  json out = optimization_result_to_json(*result, (*resolved)->model.description, *request);

  storage::RunRow run =
      (*resolved)->run(storage::RunKind::optimize, std::string(status_code(result->status)), body, duration, track_id);

  if (save_name) {
    // The new setup: the base setup's values with the settable independents over them.
    json values = json::object();
    if ((*resolved)->setup_id)
      if (auto base = db_.get_setup(*(*resolved)->setup_id)) values = parse_stored(base->values_json);
    if (req.contains("setup") && req["setup"].is_object()) {
      const json& inl = req["setup"].contains("values") ? req["setup"]["values"] : req["setup"];
      for (auto it = inl.begin(); it != inl.end(); ++it) values[it.key()] = *it;
    }
    for (const auto& i : result->independents) values[i.path] = i.settable;
    storage::SetupFields fields;
    fields.parent_id = (*resolved)->setup_id;
    fields.name = *save_name;
    fields.notes = save_notes.empty() ? "optimised: " + result->message : save_notes;
    fields.author = caller.name;
    fields.values_json = values.dump();
    auto row = db_.create_setup(*(*resolved)->vehicle_id, fields);
    if (!row) return fail_with(from_storage(row.error(), "/save_as"));
    out["saved_setup_id"] = row->id;
    run.pin = "setup";  // the record of how the saved setup was found: retention keeps it
    out["saved_setup_version"] = row->version;
  }
  std::string text = out.dump();
  run.result_json = text.size() > limits_.max_stored_result_bytes ? json{{"status", run.status}, {"summarised", true}}.dump() : text;
  // On disk before the reply: an acknowledged run survives a crash (group commit: one fsync for
  // every run queued meanwhile).
  const auto recorded = db_.record_run_durably(std::move(run));
  if (!recorded) return fail_with(from_storage(recorded.error()));
  const std::int64_t run_id = *recorded;
  Reply r;
  r.text = "{\"run_id\":" + std::to_string(run_id) + "," + text.substr(1);
  r.run_id = run_id;
  return r;
}

Outcome Service::sweep(std::string_view body, bool csv, const Interrupt& interrupt) {
  auto doc = parse_body(body, limits_.max_json_depth);
  if (!doc) return fail_with(doc.error());
  const json& req = *doc;
  if (!req.is_object()) return fail_with(failure(codes::invalid_request, "the request must be a JSON object", {{"", "must be an object"}}));
  Issues issues;
  const std::string_view code = codes::invalid_sweep;
  check_keys(req, {"vehicle", "vehicle_id", "setup", "setup_id", "setup_mode", "speed", "ax", "ay", "front_brake_share",
                   "engine_brake_share", "name"},
             "", code, issues);
  Condition base;
  if (auto v = read_number(req, "speed", "", code, issues, true)) base.speed = *v;
  if (auto v = read_number(req, "front_brake_share", "", code, issues, false)) base.front_brake_share = *v;
  if (auto v = read_number(req, "engine_brake_share", "", code, issues, false)) base.engine_brake_share = *v;
  if (auto v = read_string(req, "name", "", code, issues, false)) base.name = *v;
  std::size_t points = 1;
  auto axis = [&](const char* key) {
    SweepAxis a{0.0, 0.0, 0.0};
    auto it = req.find(key);
    const std::string at = std::string("/") + key;
    if (it == req.end()) {
      issues.add(code, at, "is missing: a number, or {\"from\", \"to\", \"step\"} in m/s^2");
      return a;
    }
    if (it->is_number()) {
      a.from = a.to = it->get<double>();
      return a;
    }
    if (!it->is_object()) {
      issues.add(code, at, "must be a number or {\"from\", \"to\", \"step\"}, not " + type_name(*it));
      return a;
    }
    check_keys(*it, {"from", "to", "step"}, at, code, issues);
    auto from = read_number(*it, "from", at, code, issues, true);
    auto to = read_number(*it, "to", at, code, issues, true);
    auto step = read_number(*it, "step", at, code, issues, false);
    if (!from || !to) return a;
    a.from = *from;
    a.to = *to;
    a.step = step.value_or(0.0);
    if (a.step == 0.0 && a.from != a.to) {
      issues.add(code, at + "/step", "must not be zero when from and to differ");
      return a;
    }
    const double n = a.step == 0.0 ? 0.0 : std::floor((a.to - a.from) / a.step + 1e-9);
    if (n < 0) {
      issues.add(code, at + "/step", "goes away from \"to\"");
      return a;
    }
    if (n > 1000) {
      issues.add(code, at + "/step", "gives more than 1001 values; use a larger step");
      return a;
    }
    points *= static_cast<std::size_t>(n) + 1;
    return a;
  };
  const SweepAxis ax = axis("ax"), ay = axis("ay");
  if (issues.empty() && points > limits_.max_sweep_points)
    issues.add(code, "/ax", "the grid has " + std::to_string(points) + " points; at most " +
                                std::to_string(limits_.max_sweep_points) + " per request");
  if (issues.empty()) {
    Condition check = base;
    for (const auto& i : validate_condition(check))
      if (i.path != "ax" && i.path != "ay") issues.add(code, "/" + i.path, i.message);
  }
  if (!issues.empty()) return fail_with(issues.failure());
  auto resolved = resolve(req);
  if (!resolved) return fail_with(resolved.error());
  // One call of the solver (continuation across the grid), bounded by the number of points.
  if (interrupt.gone()) return fail_with(failure(codes::client_closed, "the client left before its sweep started"));

  const auto start = std::chrono::steady_clock::now();
  ClientStop stop{interrupt, 8};
  TrimOptions sweep_options;
  sweep_options.should_stop = stop.hook();
  const std::vector<TrimResult> rows = solve_sweep((*resolved)->model, base, ax, ay, sweep_options);
  if (stop.stopped) return fail_with(failure(codes::client_closed, "the client left during its sweep (nothing was recorded)"));
  const double duration = seconds_since(start);

  const StaticLoads& at_rest = (*resolved)->at_rest();
  const std::string json_text = trims_json(rows, at_rest);  // trim_to_json's text, without the tree
  // A sweep answers whatever its rows: failed points are rows with their status.
  storage::RunRow run = (*resolved)->run(storage::RunKind::sweep, "ok", body, duration, std::nullopt);
  run.result_json = stored_result(json_text, rows, limits_.max_stored_result_bytes);
  // On disk before the reply: an acknowledged run survives a crash (group commit: one fsync for
  // every run queued meanwhile).
  const auto recorded = db_.record_run_durably(std::move(run));
  if (!recorded) return fail_with(from_storage(recorded.error()));
  const std::int64_t run_id = *recorded;

  Reply r;
  r.run_id = run_id;  // X-Run-Id: the CSV has no place for it
  if (csv) {
    r.text = trims_to_csv(rows, at_rest);
    r.content_type = "text/csv; charset=utf-8";
  } else {
    r.text = "{\"run_id\":" + std::to_string(run_id) + "," + json_text.substr(1);
  }
  return r;
}

// ---- runs -------------------------------------------------------------------------------------

Outcome Service::list_runs(const QueryParams& query) {
  storage::RunQuery q;
  std::vector<Issue> bad;
  auto number = [&](const std::string& name, const std::string& text, std::int64_t lo, std::int64_t hi) -> std::optional<std::int64_t> {
    std::int64_t v = 0;
    auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
    if (ec != std::errc() || end != text.data() + text.size() || v < lo || v > hi) {
      bad.push_back({"", name + " must be a whole number from " + std::to_string(lo) + " to " + std::to_string(hi) +
                             " (got '" + printable(text) + "')"});
      return std::nullopt;
    }
    return v;
  };
  for (const auto& [name, value] : query) {
    if (name == "limit") {
      if (auto v = number(name, value, 1, 1000)) q.limit = static_cast<int>(*v);
    } else if (name == "before") {
      q.before_id = number(name, value, 1, kMaxId);
    } else if (name == "vehicle_id") {
      q.vehicle_id = number(name, value, 1, kMaxId);
    } else if (name == "setup_id") {
      q.setup_id = number(name, value, 1, kMaxId);
    } else if (name == "track_id") {
      q.track_id = number(name, value, 1, kMaxId);
    } else if (name == "pinned") {
      if (value == "true") q.pinned = true;
      else if (value == "false") q.pinned = false;
      else bad.push_back({"", "pinned must be true or false (got '" + printable(value) + "')"});
    } else if (name == "kind") {
      q.kind = storage::kind_from_name(value);
      if (!q.kind) bad.push_back({"", "kind must be trim, sweep, optimize, modes, frf, simulate or chatter (got '" + printable(value) + "')"});
    } else {
      bad.push_back({"", "'" + printable(name) + "' is not a parameter of this route (limit, before, kind, vehicle_id, setup_id, track_id, pinned)"});
    }
  }
  if (!bad.empty()) return fail_with(failure(codes::invalid_query, bad[0].message, bad));
  auto rows = db_.list_runs(q);
  if (!rows) return fail_with(from_storage(rows.error()));
  json list = json::array();
  for (const auto& r : *rows) list.push_back(run_summary(r));
  json next = rows->size() == static_cast<std::size_t>(q.limit) && !rows->empty() ? json(rows->back().id) : json(nullptr);
  return ok({{"runs", list}, {"next_before", next}});
}

Outcome Service::get_run(std::int64_t id) {
  auto row = db_.get_run(id);
  if (!row) return fail_with(from_storage(row.error()));
  return ok(run_json(*row));
}

// ---- export, import, seed ---------------------------------------------------------------------

Outcome Service::pin_run(std::int64_t id, bool pin) {
  auto before = db_.get_run(id);
  if (!before) return fail_with(from_storage(before.error()));
  if (!pin && before->pin == "setup")
    return fail_with(failure(codes::pinned_by_setup,
                             "run " + std::to_string(id) + " is the optimization that saved a setup; its pin stays"));
  if (pin && !before->pin && limits_.runs_max_bytes > 0) {
    auto stats = db_.run_log_stats();
    if (!stats) return fail_with(from_storage(stats.error()));
    const std::int64_t budget = limits_.runs_max_bytes / 2;
    if (stats->pinned_bytes + before->stored_bytes > budget)
      return fail_with(failure(codes::pin_limit, "pinned runs take " + std::to_string(stats->pinned_bytes) +
                                                     " bytes; pinning run " + std::to_string(id) + " (" +
                                                     std::to_string(before->stored_bytes) + ") would pass " +
                                                     std::to_string(budget) + ", half of --runs-max-bytes: unpin some first"));
  }
  std::optional<std::string> value;
  if (pin) value = before->pin ? *before->pin : std::string("user");
  auto row = db_.pin_run(id, value);
  if (!row) return fail_with(from_storage(row.error()));
  return ok(run_summary(*row));
}

Outcome Service::export_database(const QueryParams& query) {
  bool with_runs = true;
  for (const auto& [name, value] : query) {
    if (name == "runs" && (value == "true" || value == "false")) with_runs = value == "true";
    else if (name == "runs")
      return fail_with(failure(codes::invalid_query, "runs must be true or false (got '" + printable(value) + "')",
                               {{"", "runs must be true or false"}}));
    else
      return fail_with(failure(codes::invalid_query, "'" + printable(name) + "' is not a parameter of this route (runs)",
                               {{"", "unknown parameter"}}));
  }
  auto snap = db_.snapshot(with_runs);
  if (!snap) return fail_with(from_storage(snap.error()));
  Reply r;
  r.text = database_document(*snap).dump();
  return r;
}

Outcome Service::import_database(std::string_view body) {
  auto doc = parse_body(body, limits_.max_json_depth);
  if (!doc) return fail_with(doc.error());
  auto snap = read_database_document(*doc, limits_);
  if (!snap) return fail_with(snap.error());
  if (auto r = db_.replace_all(*snap); !r) return fail_with(from_storage(r.error()));
  {
    std::lock_guard lock(cache_mutex_);
    cache_.clear();  // ids now name other rows, perhaps at the same versions
    current_.clear();
    ++cache_generation_;
  }
  return ok({{"imported",
              {{"vehicles", snap->vehicles.size()},
               {"setups", snap->setups.size()},
               {"tracks", snap->tracks.size()},
               {"runs", snap->runs.size()}}}});
}

std::expected<bool, Failure> Service::seed_if_new() {
  auto pending = db_.seed_pending();
  if (!pending) return std::unexpected(from_storage(pending.error()));
  if (!*pending) return false;
  auto snap = read_database_document(seed_document(), limits_);
  if (!snap) return std::unexpected(snap.error());
  if (auto r = db_.replace_all(*snap); !r) return std::unexpected(from_storage(r.error()));
  return true;
}

}  // namespace pitlane::api
