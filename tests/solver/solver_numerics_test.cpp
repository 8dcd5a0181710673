// The solver's numerics: exact Jacobian against finite differences, convergence, warm starts,
// sweeps, and the typed failure answers.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "equilibrium.hpp"
#include "support.hpp"
#include "tire.hpp"

namespace pitlane::test {
namespace {

// Central differences with a relative step; away from the model's few kinks (drive/brake switch at
// zero effort, spring rate breaks, bump-stop contact, a tyre's load at tire::kMinLoad, below which its
// forces scale with the load), which random states near a trim avoid.
void expect_jacobian_matches(const Model& m, const Condition& c, const TrimState& x) {
  const ResidualJacobian rj = evaluate_residual(m, c, x);
  const auto r0 = evaluate_residual_only(m, c, x);
  for (int i = 0; i < kUnknowns; ++i) EXPECT_NEAR(rj.residual[i], r0[i], 1e-13 * std::max(1.0, std::abs(r0[i])));
  for (int k = 0; k < kUnknowns; ++k) {
    const double h = 1e-6 * std::max(1.0, std::abs(x[k]));
    TrimState xp = x, xm = x;
    xp[k] += h;
    xm[k] -= h;
    const auto rp = evaluate_residual_only(m, c, xp), rm = evaluate_residual_only(m, c, xm);
    for (int i = 0; i < kUnknowns; ++i) {
      const double fd = (rp[i] - rm[i]) / (2 * h);
      const double exact = rj.jacobian[i * kUnknowns + k];
      // relative 1e-6, with an absolute floor for entries that are zero up to round-off
      EXPECT_NEAR(exact, fd, 1e-6 * std::max(std::abs(exact), std::abs(fd)) + 1e-8)
          << "d r" << i << " / d x" << k << " at speed " << c.speed << " ax " << c.ax << " ay " << c.ay;
    }
  }
}

TEST(Jacobian, MatchesCentralDifferencesAtRandomStates) {
  const Model m = model_of(reference_vehicle());
  std::mt19937 rng(20261212);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  const std::vector<Condition> conditions = {condition(0, 0, 0), condition(60, -8, 0, 1.0),
                                             condition(30, 5, 6), condition(45, -4, -5, 0.8, 0.4),
                                             condition(20, 2, 8)};
  for (const Condition& c : conditions) {
    const TrimResult base = solved(m, c);
    for (int n = 0; n < 6; ++n) {
      TrimState x = base.state;
      // Perturb every unknown by a realistic amount: mm, tens of mrad, slips of 1e-3, torques.
      // A state that puts a tyre's load within 5 N of tire::kMinLoad is drawn again: there the
      // forces change their law (continuously, with a kink in the load), and a central difference
      // across the kink measures neither side's slope. (5 mm of pivot height and 30 mrad of pitch
      // move the reference bike's rear load by ~1 kN on its 210 kN/m tyre: one state of this seed
      // came to 50.08 N.)
      const double d[kUnknowns] = {0.005, 0.03, 0.01, 0.01, 0.01, 0.005, 0.01, 0.002, 0.002, 5.0, 50.0};
      for (int draws = 0;; ++draws) {
        ASSERT_LT(draws, 20) << "no state away from the tyres' low-load kink";
        x = base.state;
        for (int i = 0; i < kUnknowns; ++i) x[i] += d[i] * unit(rng);
        std::array<double, kUnknowns> r{};
        eq::Outputs<double> o;
        eq::equilibrium(m, c, x, r, &o, x[u_effort] >= 0 ? 1.0 : -1.0);
        if (std::abs(o.front_load - tire::kMinLoad) > 5.0 && std::abs(o.rear_load - tire::kMinLoad) > 5.0) break;
      }
      if (std::abs(x[u_effort]) < 60.0) x[u_effort] = base.state[u_effort] >= 0 ? 100.0 : -100.0;
      expect_jacobian_matches(m, c, x);
    }
  }
}

TEST(Jacobian, MatchesForDirectAndCurveMountedShocks) {
  VehicleDescription direct = reference_vehicle();
  direct.shock.mount = ShockMount::direct;
  direct.has_rear_linkage = false;
  direct.shock.frame_mount = {-0.10, 0.25};
  direct.shock.swingarm_mount = {-0.30, 0.02};
  direct.shock.length = 0.36;
  direct.shock.spring.stiffness = 60000.0;
  direct.adjustables.clear();
  VehicleDescription curve = reference_vehicle();
  curve.shock.mount = ShockMount::curve;
  curve.has_rear_linkage = false;
  curve.shock.curve = {0.33, -0.40, -0.5};
  curve.shock.curve_axle_z = -0.09;
  curve.adjustables.clear();
  for (const VehicleDescription& v : {direct, curve}) {
    const Model m = model_of(v);
    const Condition c = condition(30, 3, 4);
    const TrimResult t = solved(m, c);
    TrimState x = t.state;
    x[u_swingarm_angle] += 0.01;
    x[u_roll] += 0.02;
    expect_jacobian_matches(m, c, x);
  }
}

TEST(Convergence, ResidualBelowToleranceAndQuadraticTail) {
  const Model m = model_of(reference_vehicle());
  for (const Condition& c : {condition(0, 0, 0), condition(60, -8, 0, 1.0), condition(30, 5, 6), condition(40, 0, 9)}) {
    const TrimResult t = solved(m, c);
    EXPECT_LT(t.residual, 1e-9);
    EXPECT_LE(t.jacobians, 8) << "speed " << c.speed << " ax " << c.ax << " ay " << c.ay;
    const auto r = evaluate_residual_only(m, c, t.state);
    for (double e : r) EXPECT_LT(std::abs(e), 1e-9);
  }
}

TEST(Convergence, WarmStartFromANeighbourTakesFewIterations) {
  const Model m = model_of(reference_vehicle());
  const TrimResult a = solved(m, condition(40, -4.0, 3.0, 0.8));
  const TrimResult b = solve_trim(m, condition(40, -4.1, 3.0, 0.8), {}, &a.state);
  ASSERT_TRUE(b.ok());
  EXPECT_LE(b.jacobians, 2);
  EXPECT_LE(b.iterations, 5);
  const TrimResult cold = solved(m, condition(40, -4.1, 3.0, 0.8));
  for (int i = 0; i < kQuantityCount; ++i)
    EXPECT_NEAR(b.quantities[i], cold.quantities[i], agreement(m, i, cold.quantities[i]));
}

// The model's seed (its trim at rest linearised) starts a straight-running trim's chord and
// Broyden steps in place of an exact Jacobian; the answers are those of exact Jacobians from the
// estimate, within the solver's tolerance, and a steady straight run needs no Jacobian of its own.
TEST(Convergence, TheSeedAtRestGivesTheTrimsOfExactJacobians) {
  const Model m = model_of(reference_vehicle());
  ASSERT_NE(m.trim_seed, nullptr);
  Model exact = m;
  exact.trim_seed = nullptr;
  for (const Condition& c : {condition(0, 0, 0), condition(40, 0, 0), condition(20, 3, 0), condition(60, -8, 0, 1.0),
                             condition(50, -6, 0, 0.5, 0.3), condition(30, 5, 6)}) {
    SCOPED_TRACE("speed " + std::to_string(c.speed) + " ax " + std::to_string(c.ax) + " ay " + std::to_string(c.ay));
    const TrimResult seeded = solved(m, c), plain = solved(exact, c);
    EXPECT_LT(seeded.residual, 1e-9);
    for (int i = 0; i < kQuantityCount; ++i)
      EXPECT_NEAR(seeded.quantities[i], plain.quantities[i], agreement(m, i, plain.quantities[i])) << quantity_table()[i].name;
    if (c.ay == 0.0 && c.ax == 0.0) EXPECT_EQ(seeded.jacobians, 0);
    EXPECT_LE(seeded.jacobians, plain.jacobians);
  }
}

TEST(Sweep, ContinuationGivesTheSameTrimsAsColdSolves) {
  const Model m = model_of(reference_vehicle());
  Condition base = condition(35, 0, 0, 0.9);
  const auto rows = solve_sweep(m, base, {-6, 4, 2}, {0, 6, 3});
  ASSERT_EQ(rows.size(), 6u * 3u);
  for (const auto& r : rows) {
    const TrimResult cold = solve_trim(m, r.condition);
    ASSERT_EQ(r.status, cold.status) << r.condition.ax << " " << r.condition.ay;
    if (!r.ok()) continue;
    for (int i = 0; i < kQuantityCount; ++i)
      EXPECT_NEAR(r.quantities[i], cold.quantities[i], agreement(m, i, cold.quantities[i]));
  }
}

// should_stop is asked before every point, and a sweep it stops returns no rows.
TEST(Sweep, ShouldStopIsAskedBeforeEachPointAndEndsTheSweep) {
  const Model m = model_of(reference_vehicle());
  TrimOptions o;
  int asked = 0;
  o.should_stop = [&] { return ++asked > 5; };
  EXPECT_TRUE(solve_sweep(m, condition(35, 0, 0, 0.9), {-6, 4, 2}, {0, 6, 3}, o).empty());
  EXPECT_EQ(asked, 6);
  int never = 0;
  o.should_stop = [&] { return ++never < 0; };
  EXPECT_EQ(solve_sweep(m, condition(35, 0, 0, 0.9), {-6, 4, 2}, {0, 6, 3}, o).size(), 18u);
  EXPECT_EQ(never, 18);
}

// Across the friction limit (half the braking on the rear tyre): every row's status, and every
// converged row's trim, is the one a cold, single trim gives.
TEST(Sweep, AcrossTheFrictionLimitStatusesMatchColdSolves) {
  const Model m = model_of(reference_vehicle());
  const auto rows = solve_sweep(m, condition(40, 0, 0, 0.5), {-9, 6, 1.5}, {0, 8, 0.8});
  int failed = 0;
  for (const auto& r : rows) {
    const TrimResult cold = solve_trim(m, r.condition);
    EXPECT_EQ(r.status, cold.status) << "ax " << r.condition.ax << " ay " << r.condition.ay << ": " << cold.message;
    if (!r.ok()) {
      ++failed;
      continue;
    }
    EXPECT_NEAR(r[Q::front_travel], cold[Q::front_travel], 1e-7);
  }
  EXPECT_GT(failed, 5);  // the grid does cross the limit
}

TEST(Sweep, AxisValuesIncludeBothEnds) {
  EXPECT_EQ(axis_values({-8, 5, 1}).size(), 14u);
  EXPECT_DOUBLE_EQ(axis_values({-8, 5, 1}).back(), 5.0);
  EXPECT_EQ(axis_values({0, 1, 0.1}).size(), 11u);
  EXPECT_EQ(axis_values({3, 3, 0}).size(), 1u);
  EXPECT_EQ(axis_values({5, -5, 2.5}).size(), 5u);
}

// The light front tyre cannot spin its wheel up with the bike a little before the front lifts: the
// first limit reached is that slip (docs/model.md, "Limits"; limits_test.cpp checks where).
TEST(Failures, StrongAccelerationSlipsTheLightFrontBeforeTheWheelie) {
  const Model m = model_of(reference_vehicle());
  const TrimResult t = solve_trim(m, condition(30, 15, 0));
  EXPECT_EQ(t.status, TrimStatus::friction_limit) << t.message;
  ASSERT_TRUE(t.limit.has_value());
  EXPECT_EQ(t.limit->kind, LimitKind::slip);
  EXPECT_EQ(t.limit->wheel, "front");
  EXPECT_NE(t.message.find("front wheel lifting"), std::string::npos) << t.message;
  EXPECT_NE(t.message.find("ax 15.00"), std::string::npos);  // names the condition
}

TEST(Failures, HardFrontBrakingIsAStoppie) {
  const Model m = model_of(reference_vehicle());
  const TrimResult t = solve_trim(m, condition(20, -14, 0, 1.0));
  EXPECT_TRUE(t.status == TrimStatus::stoppie || t.status == TrimStatus::friction_limit) << t.message;
  // Below the limit it trims, with the rear nearly unloaded.
  const TrimResult ok = solved(m, condition(20, -9, 0, 1.0));
  EXPECT_LT(ok[Q::rear_load], 0.25 * total_weight(m));
}

TEST(Failures, LateralAccelerationBeyondGripIsAFrictionLimit) {
  const Model m = model_of(reference_vehicle());
  const TrimResult t = solve_trim(m, condition(30, 0, 15));
  EXPECT_EQ(t.status, TrimStatus::friction_limit) << t.message;
  EXPECT_NE(t.message.find("ay 15.00"), std::string::npos);
}

// Walking pace at full lean: a turn of 1.78 m radius, which the model (no steering lock) does not
// solve. The answer says so, with the radius, instead of only "no equilibrium found".
TEST(Failures, ATurnTooTightForTheModelSaysSo) {
  const Model m = model_of(reference_vehicle());
  const TrimResult t = solve_trim(m, condition(4, 0, 9));
  ASSERT_EQ(t.status, TrimStatus::no_convergence) << t.message;
  EXPECT_NE(t.message.find("radius (speed^2/ay) is 1.78 m"), std::string::npos) << t.message;
  EXPECT_NE(t.message.find("no steering lock"), std::string::npos) << t.message;
  // A wide turn at the same lean solves.
  EXPECT_EQ(solve_trim(m, condition(30, 0, 9)).status, TrimStatus::ok);
}

TEST(Failures, InvalidConditionsAreRefusedBeforeSolving) {
  const Model m = model_of(reference_vehicle());
  for (const Condition& c : {condition(0, 0, 3), condition(-1, 0, 0), condition(30, std::nan(""), 0),
                             condition(30, 0, 0, 1.5), condition(30, 0, std::numeric_limits<double>::infinity()),
                             condition(30, 1e6, 0)}) {
    const TrimResult t = solve_trim(m, c);
    EXPECT_EQ(t.status, TrimStatus::invalid_condition) << t.message;
    EXPECT_EQ(t.iterations, 0);
    EXPECT_FALSE(t.message.empty());
  }
}

TEST(Flags, TopOutUnderHardBrakingIsFlaggedNotAFailure) {
  const Model m = model_of(reference_vehicle());
  const TrimResult t = solved(m, condition(60, -11, 0, 1.0));
  EXPECT_LT(t[Q::rear_shock_travel], 0.0);
  EXPECT_LT(t[Q::rear_stop_force], 0.0);
  EXPECT_NE(std::find(t.flags.begin(), t.flags.end(), "rear_topped_out"), t.flags.end());
}

TEST(Flags, BottomingIsCarriedByTheBumpStop) {
  VehicleDescription v = reference_vehicle();
  v.fork.spring.stiffness = 9000.0;
  v.fork.spring.preload = 0.0;
  v.fork.spring.air.present = false;
  v.adjustables.clear();
  const Model m = model_of(v);
  const TrimResult t = solved(m, condition(50, -9, 0, 1.0));
  EXPECT_GT(t[Q::front_travel], v.fork.stroke - v.fork.stops.bottoming_clearance);
  EXPECT_GT(t[Q::front_stop_force], 0.0);
  EXPECT_NE(std::find(t.flags.begin(), t.flags.end(), "front_bottomed"), t.flags.end());
}

}  // namespace
}  // namespace pitlane::test
