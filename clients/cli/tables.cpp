// The tables people read, in engineering units (mm, deg, N, %, km/h, g), printed from the JSON of
// trims and optimisation results as the api codecs write it (SI): the in-process commands encode
// their results with the same codecs, and a server's replies are that JSON, so both paths share
// these printers.
#include <fmt/format.h>

#include <cmath>

#include "cli.hpp"
#include "pitlane/api/units.hpp"

namespace pitlane::cli {

std::string text(const json& j, const char* key) {
  auto it = j.find(key);
  return it != j.end() && it->is_string() ? it->get<std::string>() : std::string();
}

std::string csv_cell(const std::string& s) {
  if (s.find_first_of(",\"\n\r") == std::string::npos) return s;
  std::string out = "\"";
  for (char c : s) out += c == '"' ? std::string("\"\"") : std::string(1, c);
  return out + "\"";
}

Unit quantity_unit(const std::string& name) {
  const auto q = quantity_by_name(name);
  return q ? quantity_table()[static_cast<int>(*q)].unit : Unit::none;
}

namespace {

double number(const json& j, const char* key, double fallback = std::nan("")) {
  auto it = j.find(key);
  return it != j.end() && it->is_number() ? it->get<double>() : fallback;
}


// The array or object at `key`, or an empty one (a reference: no copy of a trim's quantities).
const json& array_of(const json& r, const char* key) {
  static const json empty = json::array();
  auto it = r.find(key);
  return it != r.end() && it->is_array() ? *it : empty;
}
const json& object_of(const json& r, const char* key) {
  static const json empty = json::object();
  auto it = r.find(key);
  return it != r.end() && it->is_object() ? *it : empty;
}

// A quantity of a trim's "quantities" in its display unit ("-" when the trim has none).
std::string quantity_cell(const json& trim, Q q) {
  const auto& info = quantity_table()[static_cast<int>(q)];
  const json& qs = object_of(trim, "quantities");
  auto it = qs.find(std::string(info.name));
  if (it == qs.end() || !it->is_number()) return "-";
  return api::format_display(info.name, info.unit, it->get<double>());
}

std::string quantity_label(Q q, std::string_view open = " [", std::string_view close = "]") {
  const auto& info = quantity_table()[static_cast<int>(q)];
  const auto du = api::display_unit_for(info.name, info.unit);
  return std::string(info.name) + (du.symbol.empty() ? "" : std::string(open) + std::string(du.symbol) + std::string(close));
}

void print_condition(const json& c) {
  const double speed = number(c, "speed", 0), ax = number(c, "ax", 0), ay = number(c, "ay", 0);
  const std::string name = text(c, "name");
  fmt::print("condition   speed {:.2f} m/s ({:.1f} km/h), ax {:.2f} m/s^2 ({:.3f} g), ay {:.2f} m/s^2 ({:.3f} g)\n", speed,
             speed * 3.6, ax, ax / 9.80665, ay, ay / 9.80665);
  fmt::print("            front brake share {:.2f}, engine brake share {:.2f}{}\n", number(c, "front_brake_share", 0.5),
             number(c, "engine_brake_share", 0.0), name.empty() ? "" : ", name '" + name + "'");
}

}  // namespace

void print_trim_table(std::string_view vehicle_name, const json& t) {
  fmt::print("vehicle     {}\n", vehicle_name);
  print_condition(object_of(t, "condition"));
  const std::string status = text(t, "status");
  if (status != "ok") {
    fmt::print("status      {}\n            {}\n", status, text(t, "message"));
    return;
  }
  fmt::print("status      ok ({} Newton steps, {} exact Jacobians, scaled residual {:.1e})\n", t.value("iterations", 0),
             t.value("jacobians", 0), number(t, "residual"));
  if (t.contains("flags") && t["flags"].is_array() && !t["flags"].empty()) {
    std::string f;
    for (const auto& s : t["flags"]) f += (f.empty() ? "" : ", ") + (s.is_string() ? s.get<std::string>() : s.dump());
    fmt::print("flags       {}\n", f);
  }
  struct Group {
    const char* title;
    std::vector<Q> items;
  };
  const std::vector<Group> groups = {
      {"geometry", {Q::wheelbase, Q::caster, Q::normal_trail, Q::trail, Q::squat_angle, Q::transfer_angle,
                    Q::anti_squat_ratio, Q::cog_height}},
      {"attitude", {Q::pitch, Q::roll, Q::steer, Q::yaw, Q::pivot_height}},
      {"suspension", {Q::front_travel, Q::rear_shock_travel, Q::rear_wheel_travel, Q::swingarm_angle,
                      Q::front_spring_force, Q::rear_spring_force, Q::front_stop_force, Q::rear_stop_force}},
      {"tyres", {Q::front_load, Q::rear_load, Q::front_longitudinal_force, Q::rear_longitudinal_force,
                 Q::front_lateral_force, Q::rear_lateral_force, Q::front_camber, Q::rear_camber, Q::front_sideslip,
                 Q::rear_sideslip, Q::front_slip_ratio, Q::rear_slip_ratio, Q::front_grip_usage, Q::rear_grip_usage}},
      {"drive and controls", {Q::chain_tension, Q::chain_tension_lower, Q::drive_torque, Q::front_brake_torque,
                              Q::rear_brake_torque, Q::steering_torque}},
  };
  for (const auto& g : groups) {
    fmt::print("\n{}\n", g.title);
    for (Q q : g.items) fmt::print("  {:<32} {:>10}\n", quantity_label(q), quantity_cell(t, q));
  }
}

void print_sweep_table(std::string_view vehicle_name, double speed, const json& trims) {
  const std::vector<Q> cols = {Q::front_travel, Q::rear_shock_travel, Q::wheelbase, Q::normal_trail, Q::caster,
                               Q::squat_angle, Q::roll, Q::front_load, Q::rear_load};
  fmt::print("vehicle {}, speed {:.2f} m/s ({:.1f} km/h)\n\n", vehicle_name, speed, speed * 3.6);
  std::string head = fmt::format("{:>9} {:>9} {:<15}", "ax[m/s2]", "ay[m/s2]", "status");
  for (Q q : cols) head += fmt::format(" {:>22}", quantity_label(q, "[", "]"));
  fmt::print("{}\n", head);
  for (const auto& r : trims) {
    const json& c = object_of(r, "condition");
    std::string line = fmt::format("{:>9.2f} {:>9.2f} {:<15}", number(c, "ax", 0), number(c, "ay", 0), text(r, "status"));
    for (Q q : cols) line += fmt::format(" {:>22}", text(r, "status") == "ok" ? quantity_cell(r, q) : "-");
    fmt::print("{}\n", line);
  }
}

Unit unit_of(VehicleDescription& v, const std::string& path) {
  for (const auto& p : list_parameters(v))
    if (p.path == path) return p.unit;
  return Unit::none;
}

void print_optimize_table(const VehicleDescription& base, const json& r) {
  VehicleDescription vehicle = base;  // for the parameters' units

  fmt::print("status      {} ({} Ipopt iterations, {:.1f} ms)\n            {}\n", text(r, "status"), r.value("iterations", 0),
             number(r, "time", 0) * 1e3, text(r, "message"));
  fmt::print("\nindependents{:>38} {:>12} {:>12}\n", "initial", "optimized", "settable");
  for (const auto& i : array_of(r, "independents")) {
    const std::string path = text(i, "path");
    const Unit u = unit_of(vehicle, path);
    const auto du = api::display_unit(u);
    const std::string label = path + (du.symbol.empty() ? "" : " [" + std::string(du.symbol) + "]");
    fmt::print("  {:<36} {:>12} {:>12} {:>12}   {}\n", label, api::format_display(path, u, number(i, "initial")),
               api::format_display(path, u, number(i, "optimized")), api::format_display(path, u, number(i, "settable")),
               text(i, "workshop"));
  }
  // Targets and holds aim at a value (the head of its column: "target", "held at"); constraints
  // have bounds.
  auto measures = [&](const char* title, const json& ms, const char* value_head) {
    if (ms.empty()) return;
    const bool target = value_head != nullptr;
    fmt::print("\n{:<12}{:>38} {:>12} {:>12}\n", title, "initial", "achieved", target ? value_head : "bounds");
    for (const auto& m : ms) {
      const std::string quantity = text(m, "quantity");
      const Unit u = quantity_unit(quantity);
      const auto du = api::display_unit_for(quantity, u);
      const std::string label =
          quantity + " @ " + text(m, "condition") + (du.symbol.empty() ? "" : " [" + std::string(du.symbol) + "]");
      std::string goal;
      if (target) goal = api::format_display(quantity, u, number(m, "value"));
      else goal = (m.contains("min") ? api::format_display(quantity, u, number(m, "min")) : "") + ".." +
                  (m.contains("max") ? api::format_display(quantity, u, number(m, "max")) : "");
      fmt::print("  {:<36} {:>12} {:>12} {:>12}   {}\n", label, api::format_display(quantity, u, number(m, "initial")),
                 api::format_display(quantity, u, number(m, "achieved")), goal,
                 m.value("satisfied", false) ? "ok" : "not met");
    }
  };
  measures("targets", array_of(r, "targets"), "target");
  measures("constraints", array_of(r, "constraints"), nullptr);
  measures("holds", array_of(r, "holds"), "held at");
  const json& sens = array_of(r, "sensitivities");
  if (!sens.empty()) fmt::print("\nsensitivities at the optimum\n");
  for (const auto& s : sens) {
    const std::string path = text(s, "path"), quantity = text(s, "quantity");
    const Unit pu = unit_of(vehicle, path);
    const auto pdu = api::display_unit(pu);
    const Unit qu = quantity_unit(quantity);
    const auto qdu = api::display_unit_for(quantity, qu);
    // per display unit of the parameter: d(display q) / d(display p)
    const double per = number(s, "value") * qdu.factor / pdu.factor;
    fmt::print("  +1 {} of {} gives {:+.4g} {} of {} at {}\n", pdu.symbol.empty() ? "unit" : std::string(pdu.symbol), path,
               per, qdu.symbol, quantity, text(s, "condition"));
  }
}

}  // namespace pitlane::cli
