// Command-line values with units, shared by the in-process commands and those run on a server:
// conditions (--speed 216km/h --ax -0.8g) and sweep ranges (FROM:TO:STEP).
#include <cmath>
#include <sstream>

#include "cli.hpp"

namespace pitlane::cli {

Result<double> parse_arg(const std::string& text, api::InputKind kind, const char* flag) {
  auto v = api::parse_with_unit(text, kind);
  if (!v) return fail("invalid_argument", std::string(flag) + ": " + v.error().message, {{flag, v.error().message}});
  return v;
}

Result<SweepAxis> parse_range(const std::string& text, const char* flag) {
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
}

Result<Condition> condition_from_args(const ConditionArgs& args, bool with_accelerations) {
  auto speed = parse_arg(args.speed, api::InputKind::speed, "--speed");
  if (!speed) return std::unexpected(speed.error());
  Condition c;
  c.name = args.name;
  c.speed = *speed;
  c.front_brake_share = args.front_brake_share;
  c.engine_brake_share = args.engine_brake_share;
  if (!with_accelerations) return c;
  auto ax = parse_arg(args.ax, api::InputKind::acceleration, "--ax");
  if (!ax) return std::unexpected(ax.error());
  auto ay = parse_arg(args.ay, api::InputKind::acceleration, "--ay");
  if (!ay) return std::unexpected(ay.error());
  c.ax = *ax;
  c.ay = *ay;
  return c;
}

}  // namespace pitlane::cli
