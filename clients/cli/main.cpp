// pitlane: the command-line client. Trims and sweeps in-process on a vehicle file (or the embedded
// reference bike), printed as tables in engineering units, or as JSON / CSV for scripts.
#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <sstream>

#include "pitlane/api/codec.hpp"
#include "pitlane/api/reference.hpp"
#include "pitlane/api/units.hpp"
#include "cli.hpp"

namespace {

using namespace pitlane;
using namespace pitlane::cli;
using api::json;

Result<Model> load_model(const std::string& vehicle_path, const std::string& setup_path) {
  auto v = cli::load_vehicle(vehicle_path, setup_path);
  if (!v) return std::unexpected(v.error());
  return cli::build(v->vehicle, v->overrides);
}

struct ConditionArgs {
  std::string speed = "0", ax = "0", ay = "0";
  double front_brake_share = 0.5, engine_brake_share = 0.0;
  std::string name;
};

Result<double> parse_arg(const std::string& text, api::InputKind kind, const char* flag) {
  auto v = api::parse_with_unit(text, kind);
  if (!v) return fail("invalid_argument", std::string(flag) + ": " + v.error().message, {{flag, v.error().message}});
  return v;
}

void print_condition(const Condition& c) {
  fmt::print("condition   speed {:.2f} m/s ({:.1f} km/h), ax {:.2f} m/s^2 ({:.3f} g), ay {:.2f} m/s^2 ({:.3f} g)\n", c.speed,
             c.speed * 3.6, c.ax, c.ax / 9.80665, c.ay, c.ay / 9.80665);
  fmt::print("            front brake share {:.2f}, engine brake share {:.2f}{}\n", c.front_brake_share,
             c.engine_brake_share, c.name.empty() ? "" : ", name '" + c.name + "'");
}

void print_trim_table(const Model& model, const TrimResult& t) {
  fmt::print("vehicle     {}\n", model.description.name);
  print_condition(t.condition);
  if (!t.ok()) {
    fmt::print("status      {}\n            {}\n", status_code(t.status), t.message);
    return;
  }
  fmt::print("status      ok ({} Newton steps, {} exact Jacobians, scaled residual {:.1e})\n", t.iterations, t.jacobians,
             t.residual);
  if (!t.flags.empty()) {
    std::string f;
    for (const auto& s : t.flags) f += (f.empty() ? "" : ", ") + s;
    fmt::print("flags       {}\n", f);
  }
  const auto& table = quantity_table();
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
    for (Q q : g.items) {
      const auto& info = table[static_cast<int>(q)];
      const auto du = api::display_unit_for(info.name, info.unit);
      const std::string label = std::string(info.name) + (du.symbol.empty() ? "" : " [" + std::string(du.symbol) + "]");
      fmt::print("  {:<32} {:>10}\n", label, api::format_display(info.name, info.unit, t[q]));
    }
  }
}

std::string csv_escape(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string out = "\"";
  for (char c : s) out += c == '"' ? std::string("\"\"") : std::string(1, c);
  return out + "\"";
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"pitlane: trim of a racing motorcycle from its equilibrium equations"};
  app.set_version_flag("--version", std::string("pitlane ") + PITLANE_VERSION);
  app.require_subcommand(1);

  std::string vehicle_path, setup_path;
  ConditionArgs cond;
  bool as_json = false, as_csv = false;

  auto add_common = [&](CLI::App* sub) {
    sub->add_option("--vehicle", vehicle_path, "vehicle JSON file (default: the embedded reference bike)");
    sub->add_option("--setup", setup_path, "setup JSON file: {\"values\": {parameter path: value}}");
    sub->add_option("--front-brake-share", cond.front_brake_share, "share of braking on the front brake, 0..1")
        ->capture_default_str();
    sub->add_option("--engine-brake-share", cond.engine_brake_share,
                    "share of rear braking done by the engine through the chain, 0..1")
        ->capture_default_str();
  };

  CLI::App* trim = app.add_subcommand("trim", "trim at one condition");
  add_common(trim);
  trim->add_option("--speed", cond.speed, "speed: m/s, or with a unit: 216km/h")->required();
  trim->add_option("--ax", cond.ax, "longitudinal acceleration: m/s^2, or -0.8g")->required();
  trim->add_option("--ay", cond.ay, "lateral acceleration, > 0 turning left: m/s^2, or 0.6g")->required();
  trim->add_option("--name", cond.name, "a name for the condition");
  trim->add_flag("--json", as_json, "print the trim as JSON (SI units)");

  std::string ax_range, ay_range;
  CLI::App* sweep = app.add_subcommand("sweep", "trims over a grid of ax and ay at one speed");
  add_common(sweep);
  sweep->add_option("--speed", cond.speed, "speed: m/s, or with a unit: 216km/h")->required();
  sweep->add_option("--ax", ax_range, "FROM:TO:STEP in m/s^2 (or g suffix on each), or one value")->required();
  sweep->add_option("--ay", ay_range, "FROM:TO:STEP in m/s^2 (or g suffix on each), or one value")->required();
  auto* fmt_group = sweep->add_option_group("format");
  fmt_group->add_flag("--csv", as_csv, "CSV, one row per condition (SI units)");
  fmt_group->add_flag("--json", as_json, "JSON {\"trims\": [...]} (SI units)");
  fmt_group->require_option(0, 1);

  std::string request_path, write_path;
  CLI::App* optimize = app.add_subcommand("optimize", "find the setup that reaches target trims (Ipopt)");
  optimize->add_option("--request", request_path, "optimisation request JSON (see data/cases/)")->required();
  optimize->add_flag("--json", as_json, "print the result as JSON (SI units)");
  CLI::App* calibrate = app.add_subcommand("calibrate", "fit model parameters to measured trims");
  calibrate->add_option("--request", request_path, "calibration request JSON (see data/calibration/)")->required();
  calibrate->add_option("--write", write_path, "write the calibrated vehicle to this file");
  calibrate->add_flag("--json", as_json, "print the result as JSON (SI units)");

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? kExitOk : kExitUsage;
  }

  if (optimize->parsed() || calibrate->parsed())
    return run_optimize(request_path, as_json, calibrate->parsed(), write_path);

  auto model = load_model(vehicle_path, setup_path);
  if (!model) {
    print_error(model.error(), as_json);
    return kExitRefused;
  }

  auto speed = parse_arg(cond.speed, api::InputKind::speed, "--speed");
  if (!speed) {
    print_error(speed.error(), as_json);
    return kExitUsage;
  }
  Condition base;
  base.name = cond.name;
  base.speed = *speed;
  base.front_brake_share = cond.front_brake_share;
  base.engine_brake_share = cond.engine_brake_share;

  if (trim->parsed()) {
    auto ax = parse_arg(cond.ax, api::InputKind::acceleration, "--ax");
    auto ay = parse_arg(cond.ay, api::InputKind::acceleration, "--ay");
    if (!ax || !ay) {
      print_error(!ax ? ax.error() : ay.error(), as_json);
      return kExitUsage;
    }
    base.ax = *ax;
    base.ay = *ay;
    const TrimResult t = solve_trim(*model, base);
    if (as_json) std::cout << api::trim_to_json(t).dump(2) << "\n";
    else print_trim_table(*model, t);
    return t.ok() ? kExitOk : kExitRefused;
  }

  // sweep
  auto parse_range = [&](const std::string& text, const char* flag) -> Result<SweepAxis> {
    std::vector<std::string> parts;
    std::stringstream ss(text);
    for (std::string p; std::getline(ss, p, ':');) parts.push_back(p);
    if (parts.size() != 1 && parts.size() != 3)
      return fail("invalid_argument", std::string(flag) + " takes FROM:TO:STEP or one value, not '" + text + "'");
    std::vector<double> v;
    for (const auto& p : parts) {
      auto x = parse_arg(p, api::InputKind::acceleration, flag);
      if (!x) return std::unexpected(x.error());
      v.push_back(*x);
    }
    if (v.size() == 1) return SweepAxis{v[0], v[0], 0.0};
    if (v[2] == 0.0 && v[0] != v[1]) return fail("invalid_argument", std::string(flag) + ": the step must not be zero");
    const double n = v[2] == 0.0 ? 0.0 : std::floor((v[1] - v[0]) / v[2] + 1e-9);
    if (n < 0) return fail("invalid_argument", std::string(flag) + ": the step goes away from TO");
    if (n > 1000) return fail("invalid_argument", std::string(flag) + ": more than 1001 values; use a larger step");
    return SweepAxis{v[0], v[1], v[2]};
  };
  auto ax = parse_range(ax_range, "--ax");
  auto ay = parse_range(ay_range, "--ay");
  if (!ax || !ay) {
    print_error(!ax ? ax.error() : ay.error(), as_json);
    return kExitUsage;
  }
  if (auto issues = validate_condition(base); !issues.empty()) {
    print_error(Error{"invalid_condition", "invalid condition", issues}, as_json);
    return kExitUsage;
  }
  const std::vector<TrimResult> rows = solve_sweep(*model, base, *ax, *ay);
  const auto& table = quantity_table();
  if (as_json) {
    json trims = json::array();
    for (const auto& r : rows) trims.push_back(api::trim_to_json(r));
    std::cout << json{{"trims", trims}}.dump(2) << "\n";
  } else if (as_csv) {
    std::string out = "speed,ax,ay,status,iterations";
    for (const auto& q : table) out += "," + std::string(q.name);
    out += ",message\n";
    for (const auto& r : rows) {
      out += fmt::format("{},{},{},{},{}", r.condition.speed, r.condition.ax, r.condition.ay, status_code(r.status),
                         r.iterations);
      for (int i = 0; i < kQuantityCount; ++i) out += r.ok() ? fmt::format(",{:.10g}", r.quantities[i]) : ",";
      out += "," + csv_escape(r.message) + "\n";
    }
    std::fwrite(out.data(), 1, out.size(), stdout);
  } else {
    const std::vector<Q> cols = {Q::front_travel, Q::rear_shock_travel, Q::wheelbase, Q::normal_trail, Q::caster,
                                 Q::squat_angle, Q::roll, Q::front_load, Q::rear_load};
    fmt::print("vehicle {}, speed {:.2f} m/s ({:.1f} km/h)\n\n", model->description.name, base.speed, base.speed * 3.6);
    std::string head = fmt::format("{:>9} {:>9} {:<15}", "ax[m/s2]", "ay[m/s2]", "status");
    for (Q q : cols) {
      const auto& info = table[static_cast<int>(q)];
      const auto du = api::display_unit_for(info.name, info.unit);
      head += fmt::format(" {:>22}", std::string(info.name) + "[" + std::string(du.symbol) + "]");
    }
    fmt::print("{}\n", head);
    for (const auto& r : rows) {
      std::string line = fmt::format("{:>9.2f} {:>9.2f} {:<15}", r.condition.ax, r.condition.ay, status_code(r.status));
      for (Q q : cols) {
        const auto& info = table[static_cast<int>(q)];
        line += fmt::format(" {:>22}", r.ok() ? api::format_display(info.name, info.unit, r[q]) : "-");
      }
      fmt::print("{}\n", line);
    }
  }
  return kExitOk;
}
