// The trim's key points in its JSON (what the web page draws) checked against the trim's own
// quantities, and the workshop wording of optimisation results that the CLI and the server share.
#include <gtest/gtest.h>

#include <cmath>

#include "pitlane/api/codec.hpp"
#include "pitlane/api/optimize_json.hpp"
#include "pitlane/api/workshop.hpp"
#include "test_support.hpp"

namespace pitlane {
namespace {

using api::json;
using test::describe;
using test::reference_vehicle;

std::array<double, 3> at(const json& pts, const char* name) {
  EXPECT_TRUE(pts.contains(name)) << name;
  if (!pts.contains(name)) return {NAN, NAN, NAN};
  return {pts[name][0].get<double>(), pts[name][1].get<double>(), pts[name][2].get<double>()};
}
double dist(const std::array<double, 3>& a, const std::array<double, 3>& b) {
  return std::hypot(a[0] - b[0], a[1] - b[1], a[2] - b[2]);
}

json trimmed(const Model& model, double speed, double ax, double ay) {
  Condition c;
  c.speed = speed;
  c.ax = ax;
  c.ay = ay;
  c.front_brake_share = 1.0;
  const TrimResult t = solve_trim(model, c);
  EXPECT_TRUE(t.ok()) << status_code(t.status) << ": " << t.message;
  return api::trim_to_json(t, true);
}

TEST(api_trim_points, points_agree_with_the_quantities) {
  auto model = build_model(reference_vehicle());
  ASSERT_TRUE(model) << describe(model.error());
  for (const auto& [speed, ax] : {std::pair{0.0, 0.0}, std::pair{60.0, -8.0}, std::pair{30.0, 5.0}}) {
    SCOPED_TRACE("speed " + std::to_string(speed) + " ax " + std::to_string(ax));
    const json j = trimmed(*model, speed, ax, 0.0);
    ASSERT_TRUE(j.contains("points"));
    const json& p = j["points"];
    const json& q = j["quantities"];
    const auto fc = at(p, "front_contact"), rc = at(p, "rear_contact");
    EXPECT_NEAR(fc[2], 0.0, 1e-6);
    EXPECT_NEAR(rc[2], 0.0, 1e-6);
    EXPECT_NEAR(dist(fc, rc), q["wheelbase"].get<double>(), 1e-6);
    EXPECT_NEAR(at(p, "cog")[2], q["cog_height"].get<double>(), 1e-6);
    EXPECT_NEAR(at(p, "pivot")[2], q["pivot_height"].get<double>(), 1e-6);
    // Caster from the steering axis, normal trail as the contact's distance from the axis line.
    const auto ax_u = at(p, "steer_axis"), head = at(p, "steering_head");
    EXPECT_NEAR(std::hypot(ax_u[0], ax_u[1], ax_u[2]), 1.0, 1e-9);
    EXPECT_NEAR(std::atan2(-ax_u[0], ax_u[2]), q["caster"].get<double>(), 1e-6);
    const std::array<double, 3> r{fc[0] - head[0], fc[1] - head[1], fc[2] - head[2]};
    const double along = r[0] * ax_u[0] + r[1] * ax_u[1] + r[2] * ax_u[2];
    const double perp = std::sqrt(std::max(0.0, r[0] * r[0] + r[1] * r[1] + r[2] * r[2] - along * along));
    EXPECT_NEAR(perp, q["normal_trail"].get<double>(), 1e-6);
    // The shock's eyes are its trimmed length apart: extended length less its travel.
    const double shock_length = reference_vehicle().shock.length;
    EXPECT_NEAR(dist(at(p, "shock_top"), at(p, "shock_bottom")), shock_length - q["rear_shock_travel"].get<double>(), 1e-6);
    // The rod keeps its length between the rocker and its mount.
    EXPECT_NEAR(dist(at(p, "rod_rocker"), at(p, "rod_mount")), reference_vehicle().rear_linkage.rod_length, 1e-6);
    EXPECT_NEAR(dist(at(p, "pivot"), at(p, "rear_axle")), reference_vehicle().swingarm.length, 1e-6);
  }
}

TEST(api_trim_points, braking_moves_the_front_down) {
  auto model = build_model(reference_vehicle());
  ASSERT_TRUE(model) << describe(model.error());
  const json s = trimmed(*model, 0.0, 0.0, 0.0), b = trimmed(*model, 60.0, -8.0, 0.0);
  EXPECT_LT(at(b["points"], "steering_head")[2], at(s["points"], "steering_head")[2] - 0.01);
}

TEST(api_trim_points, only_on_request_and_only_for_converged_trims) {
  auto model = build_model(reference_vehicle());
  ASSERT_TRUE(model) << describe(model.error());
  Condition c;
  EXPECT_FALSE(api::trim_to_json(solve_trim(*model, c)).contains("points"));
  c.ax = 15.0;  // a wheelie: no attitude to draw
  const TrimResult w = solve_trim(*model, c);
  ASSERT_FALSE(w.ok());
  EXPECT_FALSE(api::trim_to_json(w, true).contains("points"));
}

TEST(api_workshop, preload_as_a_length_and_fork_position_in_the_clamps) {
  const VehicleDescription v = reference_vehicle();
  const double k = v.fork.spring.stiffness;
  // +2.8 mm of compression at the fork's rate.
  EXPECT_EQ(api::workshop(v, v, "fork.spring.preload", 400.0, 400.0 + 0.0028 * k),
            "+2.8 mm of preload at " + [&] { char b[32]; std::snprintf(b, sizeof b, "%.1f", k * 1e-3); return std::string(b); }() + " N/mm");
  EXPECT_EQ(api::workshop(v, v, "fork.offset_z", 0.300, 0.2968), "fork 3.2 mm higher in the clamps (legs slid up, front lower)");
  EXPECT_EQ(api::workshop(v, v, "fork.offset_z", 0.300, 0.302), "fork 2.0 mm lower in the clamps (front higher)");
  EXPECT_EQ(api::workshop(v, v, "rear_linkage.rod_length", 0.1, 0.1005), "rod +0.5 mm");
  EXPECT_EQ(api::workshop(v, v, "transmission.pinion_z", 0.0, -0.002), "pinion 2.0 mm down");
  EXPECT_EQ(api::workshop(v, v, "shock.spring.stiffness", 95000.0, 100000.0), "fit a 100.0 N/mm shock spring");
  EXPECT_EQ(api::workshop(v, v, "shock.spring.preload", 997.0, 997.0), "unchanged");
  // A new spring: the preload length is on the new rate.
  VehicleDescription soft = v, stiffer = v;
  soft.shock.spring.stiffness = 95000.0;  // 950 N on it: 10.0 mm
  stiffer.shock.spring.stiffness = 100000.0;  // 1000 N on it: 10.0 mm too
  EXPECT_EQ(api::workshop(soft, stiffer, "shock.spring.preload", 950.0, 1000.0),
            "+0.0 mm of preload (10.0 mm on the new 100.0 N/mm spring)");
  EXPECT_EQ(api::workshop(v, v, "rider.mass", 72.0, 75.0), "");
}

TEST(api_workshop, optimisation_result_carries_it_per_independent) {
  const VehicleDescription v = reference_vehicle();
  OptimizationResult r;
  r.optimized_vehicle = v;
  IndependentResult a;
  a.path = "fork.offset_z";
  a.initial = 0.300;
  a.optimized = 0.2969;
  a.settable = 0.2968;
  IndependentResult b;
  b.path = "shock.spring.preload";
  b.initial = b.optimized = b.settable = 997.0;
  r.independents = {a, b};
  const json j = api::optimization_result_to_json(r, v);
  ASSERT_EQ(j["independents"].size(), 2u);
  EXPECT_EQ(j["independents"][0]["workshop"], "fork 3.2 mm higher in the clamps (legs slid up, front lower)");
  EXPECT_EQ(j["independents"][1]["workshop"], "unchanged");
  EXPECT_FALSE(api::optimization_result_to_json(r)["independents"][0].contains("workshop"));
}

}  // namespace
}  // namespace pitlane
