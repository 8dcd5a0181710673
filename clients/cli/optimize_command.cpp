// `pitlane optimize` and `pitlane calibrate`: read a request, run the optimiser, print the before ->
// after table in workshop terms (or the result JSON), and for calibration write the vehicle.
#include <fmt/format.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>

#include "cli.hpp"
#include "pitlane/api/codec.hpp"
#include "pitlane/api/optimize_json.hpp"
#include "pitlane/api/reference.hpp"
#include "pitlane/api/units.hpp"
#include "pitlane/solver/optimize.hpp"

namespace pitlane::cli {

namespace {

using api::json;

// The request's vehicle and setup: a path (relative to the request file) or an inline object.
Result<LoadedVehicle> request_vehicle(const json& doc, const std::filesystem::path& dir) {
  std::string vehicle_path, setup_path;
  LoadedVehicle out;
  if (auto it = doc.find("vehicle"); it != doc.end()) {
    if (it->is_string()) {
      vehicle_path = (dir / it->get<std::string>()).string();
    } else if (it->is_object()) {
      auto v = api::vehicle_from_json(*it, "/vehicle");
      if (!v) return std::unexpected(v.error());
      out.vehicle = *v;
    } else {
      return fail("invalid_request", "the request's vehicle must be a file name or a vehicle object",
                  {{"/vehicle", "must be a string or an object"}});
    }
  }
  const bool inline_vehicle = doc.contains("vehicle") && doc["vehicle"].is_object();
  if (!inline_vehicle) {
    auto loaded = load_vehicle(vehicle_path, "");
    if (!loaded) return std::unexpected(loaded.error());
    out.vehicle = loaded->vehicle;
  }
  if (auto it = doc.find("setup"); it != doc.end()) {
    json setup_doc;
    std::string pointer = "/setup";
    if (it->is_string()) {
      setup_path = (dir / it->get<std::string>()).string();
      auto text = read_file(setup_path);
      if (!text) return std::unexpected(text.error());
      auto parsed = api::parse_json(*text);
      if (!parsed) return std::unexpected(parsed.error());
      setup_doc = *parsed;
      pointer = "";
    } else {
      setup_doc = *it;
    }
    auto setup = api::setup_from_json(setup_doc, pointer);
    if (!setup) return std::unexpected(setup.error());
    auto applied = api::apply_setup_json(out.vehicle, *setup, pointer + (setup_doc.contains("values") ? "/values" : ""));
    if (!applied) return std::unexpected(applied.error());
    out.vehicle = *applied;
    out.overrides = *setup;
  }
  return out;
}

Unit unit_of(VehicleDescription& v, const std::string& path) {
  for (const auto& p : list_parameters(v))
    if (p.path == path) return p.unit;
  return Unit::none;
}

// A change in workshop terms, where the hardware makes it one. Preload as a length: the force over
// the rate, before (base vehicle) and after (the optimised one, whose rate may have changed too).
std::string workshop(const VehicleDescription& v, const VehicleDescription& after_v, const std::string& path,
                     double before, double after) {
  const double d = after - before;
  if (std::abs(d) < 1e-12) return "unchanged";
  auto preload = [&](double k0, double k1) {
    if (!(k0 > 0 && k1 > 0)) return std::string();
    const double mm = 1e3 * (after / k1 - before / k0);
    return k0 == k1 ? fmt::format("{:+.1f} mm of preload at {:.1f} N/mm", mm, k1 * 1e-3)
                    : fmt::format("{:+.1f} mm of preload ({:.1f} mm on the new {:.1f} N/mm spring)", mm, 1e3 * after / k1,
                                  k1 * 1e-3);
  };
  if (path == "fork.spring.preload") return preload(v.fork.spring.stiffness, after_v.fork.spring.stiffness);
  if (path == "shock.spring.preload") return preload(v.shock.spring.stiffness, after_v.shock.spring.stiffness);
  if (path == "fork.spring.stiffness")
    return fmt::format("fit {:.1f} N/mm springs in each leg ({:.1f} N/mm together)", after * 0.5e-3, after * 1e-3);
  if (path == "shock.spring.stiffness") return fmt::format("fit a {:.1f} N/mm shock spring", after * 1e-3);
  if (path == "fork.offset_z")
    return d < 0 ? fmt::format("fork {:.1f} mm higher in the clamps (legs slid up, front lower)", -1e3 * d)
                 : fmt::format("fork {:.1f} mm lower in the clamps (front higher)", 1e3 * d);
  if (path == "fork.offset_x") return fmt::format("{:+.1f} mm of triple-clamp offset", 1e3 * d);
  if (path == "rear_linkage.rod_length") return fmt::format("rod {:+.1f} mm", 1e3 * d);
  if (path == "transmission.pinion_x") return fmt::format("pinion {:.1f} mm {}", 1e3 * std::abs(d), d > 0 ? "forward" : "back");
  if (path == "transmission.pinion_z") return fmt::format("pinion {:.1f} mm {}", 1e3 * std::abs(d), d > 0 ? "up" : "down");
  return "";
}

void print_table(VehicleDescription& vehicle, const OptimizationResult& r) {
  fmt::print("status      {} ({} iterations, {:.1f} ms)\n            {}\n", status_code(r.status), r.iterations, r.time * 1e3,
             r.message);
  fmt::print("\nindependents{:>38} {:>12} {:>12}\n", "initial", "optimized", "settable");
  for (const auto& i : r.independents) {
    const Unit u = unit_of(vehicle, i.path);
    const auto du = api::display_unit(u);
    const std::string label = i.path + (du.symbol.empty() ? "" : " [" + std::string(du.symbol) + "]");
    fmt::print("  {:<36} {:>12} {:>12} {:>12}   {}\n", label, api::format_display(i.path, u, i.initial), api::format_display(i.path, u, i.optimized),
               api::format_display(i.path, u, i.settable), workshop(vehicle, r.optimized_vehicle, i.path, i.initial, i.settable));
  }
  auto measures = [&](const char* title, const std::vector<MeasureResult>& ms, bool target) {
    if (ms.empty()) return;
    fmt::print("\n{}{:>38} {:>12} {:>12}\n", title, "initial", "achieved", target ? "target" : "bounds");
    for (const auto& m : ms) {
      const auto q = quantity_by_name(m.quantity);
      const Unit u = q ? quantity_table()[static_cast<int>(*q)].unit : Unit::none;
      const auto du = api::display_unit_for(m.quantity, u);
      const std::string label = m.quantity + " @ " + m.condition + (du.symbol.empty() ? "" : " [" + std::string(du.symbol) + "]");
      std::string goal;
      if (target) goal = api::format_display(m.quantity, u, m.value);
      else goal = (std::isfinite(m.min) ? api::format_display(m.quantity, u, m.min) : "") + ".." + (std::isfinite(m.max) ? api::format_display(m.quantity, u, m.max) : "");
      fmt::print("  {:<36} {:>12} {:>12} {:>12}   {}\n", label, api::format_display(m.quantity, u, m.initial),
                 api::format_display(m.quantity, u, m.achieved_settable), goal, m.satisfied ? "ok" : "not met");
    }
  };
  measures("targets", r.targets, true);
  measures("constraints", r.constraints, false);
  if (!r.sensitivities.empty()) fmt::print("\nsensitivities at the optimum\n");
  for (const auto& s : r.sensitivities) {
    const Unit pu = unit_of(vehicle, s.path);
    const auto pdu = api::display_unit(pu);
    const auto q = quantity_by_name(s.quantity);
    const Unit qu = q ? quantity_table()[static_cast<int>(*q)].unit : Unit::none;
    const auto qdu = api::display_unit_for(s.quantity, qu);
    // per display unit of the parameter: d(display q) / d(display p)
    const double per = s.value * qdu.factor / pdu.factor;
    fmt::print("  +1 {} of {} gives {:+.4g} {} of {} at {}\n", pdu.symbol.empty() ? "unit" : std::string(pdu.symbol), s.path, per,
               qdu.symbol, s.quantity, s.condition);
  }
}

}  // namespace

int run_optimize(const std::string& request_path, bool as_json, bool calibrate, const std::string& write_path) {
  auto text = read_file(request_path);
  if (!text) {
    print_error(text.error(), as_json);
    return kExitRefused;
  }
  auto doc = api::parse_json(*text);
  if (!doc) {
    Error e = doc.error();
    e.message = "'" + request_path + "': " + e.message;
    print_error(e, as_json);
    return kExitRefused;
  }
  const auto dir = std::filesystem::path(request_path).parent_path();
  auto vehicle = request_vehicle(*doc, dir);
  if (!vehicle) {
    print_error(vehicle.error(), as_json);
    return kExitRefused;
  }
  auto request = api::optimization_request_from_json(*doc, "", {"vehicle", "setup"});
  if (!request) {
    print_error(request.error(), as_json);
    return kExitRefused;
  }
  if (calibrate && !doc->contains("mode")) request->mode = SetupMode::development;
  auto result = optimize(vehicle->vehicle, *request);
  if (!result) {
    Error e = result.error();
    for (auto& i : e.issues)
      if (!i.path.empty() && i.path[0] != '/') i.path = api::pointer_from_path(i.path);
    print_error(e, as_json);
    return kExitRefused;
  }
  if (as_json) std::cout << api::optimization_result_to_json(*result).dump(2) << "\n";
  else print_table(vehicle->vehicle, *result);
  if (!write_path.empty()) {
    std::ofstream out(write_path, std::ios::binary | std::ios::trunc);
    out << api::vehicle_to_text(result->optimized_vehicle);
    if (!out) {
      print_error(Error{"cannot_write_file", "cannot write '" + write_path + "'", {}}, as_json);
      return kExitRefused;
    }
    if (!as_json) fmt::print("\nwrote {}\n", write_path);
  }
  // The closest setup (targets unreachable, a limit reached) is an answer; no setup at all is not.
  const bool answer = result->status != OptimizationStatus::trim_failed &&
                      result->status != OptimizationStatus::constraints_infeasible;
  return answer ? kExitOk : kExitRefused;
}

}  // namespace pitlane::cli
