// Manoeuvres in time against what is independent of the integration: the trim (an equilibrium of
// the same equations) held without input; small perturbations about a trim growing or decaying at
// the eigenvalues of the linearisation (projected on the left eigenvectors, computed here with
// Eigen from the linearised A); a braking manoeuvre settling on the trims of its conditions; the
// rider controller reaching the trim of a steady turn; events and failures as typed answers.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <complex>

#include "pitlane/solver/dynamics.hpp"
#include "pitlane/solver/simulate.hpp"
#include "pitlane/solver/stability.hpp"
#include "support.hpp"

namespace pitlane::test {
namespace {

Manoeuvre steady(double speed, double ay, double duration) {
  Manoeuvre mv;
  mv.initial = condition(speed, 0.0, ay, 0.5, 0.0);
  mv.duration = duration;
  return mv;
}

double max_drift(const SimulationResult& r, int from, int to) {
  double worst = 0.0;
  for (const auto& x : r.states)
    for (int i = from; i < to; ++i)
      worst = std::max(worst, std::abs(x[i] - r.states.front()[i]) / std::max(1.0, std::abs(r.states.front()[i])));
  return worst;
}

// The reference bike, and the same with every optional coordinate (the structure's compliance and the
// rider's upper body: support.hpp's with_compliance), which the manoeuvres integrate too.
std::vector<std::pair<const char*, VehicleDescription>> reference_and_compliant() {
  return {{"reference", reference_vehicle()}, {"compliant", with_compliance(reference_vehicle())}};
}

TEST(Simulate, ATrimIsHeldWithoutInputs) {
  for (const auto& [name, v] : reference_and_compliant()) {
    const Model m = model_of(v);
    const StateLayout L = state_layout(m);
    SimulationOptions o;
    o.record_states = true;
    o.output_step = 0.01;
    for (const auto& [speed, ay] : {std::pair{40.0, 0.0}, std::pair{30.0, 6.0}}) {
      auto r = simulate(m, steady(speed, ay, 2.0), o);
      ASSERT_TRUE(r.has_value()) << name << ": " << r.error().message;
      ASSERT_EQ(r->status, "ok") << name << ": " << r->message;
      // Every variable the motion depends on (all but x, y, yaw and the distance) stays put.
      EXPECT_LT(max_drift(*r, L.first_dynamic(), L.size), 1e-6) << name << ", " << speed << " m/s, ay " << ay;
      EXPECT_LT(max_drift(*r, L.size + 1, L.size + 2), 1e-6) << name;
      // And the travelled distance is the speed times the time.
      EXPECT_NEAR(r->states.back()[L.size], speed * 2.0, 1e-5 * speed * 2.0) << name;
    }
  }
}

// The state deviation from a trim projected on a mode's left eigenvector, z = w^T (x - x0),
// evolves as exp(lambda t) while the motion stays linear.
void perturbations_evolve_at_the_eigenvalues(const VehicleDescription& vehicle);

TEST(Simulate, SmallPerturbationsEvolveAtTheEigenvalues) {
  for (const auto& [name, v] : reference_and_compliant()) {
    SCOPED_TRACE(name);
    perturbations_evolve_at_the_eigenvalues(v);
  }
}

void perturbations_evolve_at_the_eigenvalues(const VehicleDescription& vehicle) {
  const Model m = model_of(vehicle);
  const StateLayout L = state_layout(m);
  // The equilibrium to 1e-12 rather than the trim's default 1e-9: the bounce's start decays to
  // ~1e-7 of a state's scale in the window measured, and an equilibrium off by the default
  // tolerance's state error (its residual through the stiff tyres' and springs' Jacobian) would
  // offset the projection by a few per cent of that.
  TrimOptions exact;
  exact.tolerance = 1e-12;
  const TrimResult trim = solved(m, condition(40.0, 0.0, 0.0), exact);
  auto lin = linearise(m, trim);
  ASSERT_TRUE(lin.has_value());
  const int n = lin->n;
  Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> A(lin->a.data(), n, n);
  Eigen::EigenSolver<Eigen::MatrixXd> es(A);
  const Eigen::MatrixXcd V = es.eigenvectors();
  const Eigen::MatrixXcd W = V.inverse();  // rows: left eigenvectors, W V = I
  auto modes = modes_at(m, trim);
  ASSERT_TRUE(modes.has_value());
  int checked = 0;
  for (const Mode& mode : *modes) {
    if (mode.name != "weave" && mode.name != "wobble" && mode.name != "bounce") continue;
    const std::complex<double> lambda(mode.re, mode.im);
    int k = 0;
    for (int i = 1; i < n; ++i)
      if (std::abs(es.eigenvalues()[i] - lambda) < std::abs(es.eigenvalues()[k] - lambda)) k = i;
    // Start on the mode: x0 + eps Re(v), with eps small enough to stay linear.
    const Eigen::VectorXcd v = V.col(k) / V.col(k).cwiseAbs().maxCoeff();
    std::vector<double> x0 = lin->state, x = x0;
    const double eps = 1e-5;
    for (int i = 0; i < n; ++i) x[L.first_dynamic() + i] += eps * v[i].real();
    const double period = mode.im > 0 ? 2 * M_PI / mode.im : 1.0 / std::abs(mode.re);
    SimulationOptions o;
    o.record_states = true;
    o.output_step = period / 40.0;
    o.relative_tolerance = 1e-9;
    o.absolute_tolerance = 1e-13;
    o.max_step = 0.0;
    auto r = simulate_free(m, x, lin->inputs, 1.5 * period, o);
    ASSERT_TRUE(r.has_value()) << r.error().message;
    ASSERT_EQ(r->status, "ok") << r->message;
    auto z = [&](std::size_t sample) {
      std::complex<double> s = 0.0;
      for (int i = 0; i < n; ++i) s += W(k, i) * (r->states[sample][L.first_dynamic() + i] - x0[L.first_dynamic() + i]);
      return s;
    };
    // A quarter of a period in, then one period later, or sooner where the mode has decayed by e^4
    // (the bounce, damped 0.86, by e^10 in a period: its remaining 1e-10 of the start would be the
    // integrator's tolerances, not the mode).
    const std::size_t a = 10;
    const std::size_t b = a + std::min<std::size_t>(40, static_cast<std::size_t>(4.0 / (std::abs(mode.re) * o.output_step)));
    // Growth from the modulus, frequency from the phase unwrapped sample by sample.
    const double dt = r->time[b] - r->time[a];
    const double re = std::log(std::abs(z(b)) / std::abs(z(a))) / dt;
    double phase = 0.0;
    for (std::size_t i = a; i < b; ++i) phase += std::arg(z(i + 1) / z(i));
    const double im = std::abs(phase) / dt;
    EXPECT_NEAR(re, mode.re, 0.02 * std::abs(lambda)) << mode.name;
    if (mode.im > 0) {
      EXPECT_NEAR(im, mode.im, 0.02 * mode.im) << mode.name;
    }
    ++checked;
  }
  EXPECT_GE(checked, 3);
}

void braking_settles_on_the_trims(const VehicleDescription& vehicle) {
  const Model m = model_of(vehicle);
  const Manoeuvre mv = braking_50_to_25();
  SimulationOptions o;
  o.output_step = 0.01;
  auto r = simulate(m, mv, o);
  ASSERT_TRUE(r.has_value()) << r.error().message;
  ASSERT_EQ(r->status, "ok") << r->message;
  const auto& speed = *r->signal("speed");
  const auto& travel = *r->signal("front_travel");
  const auto& shock = *r->signal("rear_shock_travel");
  const auto& front = *r->signal("front_load");
  const auto& rear = *r->signal("rear_load");
  const double weight = m.total_mass * m.gravity;
  // 1.5 s into the braking (the transient of its start is over) and on to its end.
  for (double t : {2.0, 3.0, 4.0}) {
    const std::size_t i = static_cast<std::size_t>(std::lround(t / o.output_step));
    const TrimResult tr = solved(m, condition(speed[i], -6.0, 0.0, 0.7, 0.0));
    EXPECT_NEAR(travel[i], tr[Q::front_travel], 1e-3) << "at " << t << " s";
    EXPECT_NEAR(shock[i], tr[Q::rear_shock_travel], 1e-3) << "at " << t << " s";
    EXPECT_NEAR(front[i], tr[Q::front_load], 0.01 * weight) << "at " << t << " s";
    EXPECT_NEAR(rear[i], tr[Q::rear_load], 0.01 * weight) << "at " << t << " s";
  }
  // The speed follows the plan: 25 m/s reached at 0.5 + 25/6 s, then held.
  EXPECT_NEAR(speed[static_cast<std::size_t>(std::lround(3.0 / o.output_step))], 50.0 - 6.0 * 2.5, 0.3);
  EXPECT_NEAR(speed.back(), 25.0, 0.3);
}

// The compliant vehicle too: its structure's static deflection under the braking loads is the
// linearisation point's.
TEST(Simulate, StraightBrakingSettlesOnTheTrims) {
  for (const auto& [name, v] : reference_and_compliant()) {
    SCOPED_TRACE(name);
    braking_settles_on_the_trims(v);
  }
}

TEST(Simulate, TheRiderReachesTheTrimOfASteadyTurn) {
  const Model m = model_of(reference_vehicle());
  Manoeuvre mv = steady(30.0, 0.0, 15.0);
  mv.lateral.kind = LateralPlan::Kind::lateral_acceleration;
  mv.lateral.lateral_acceleration = {{0.0, 1.0, 3.0}, {0.0, 0.0, 6.0}};
  SimulationOptions o;
  o.output_step = 0.01;
  auto r = simulate(m, mv, o);
  ASSERT_TRUE(r.has_value()) << r.error().message;
  ASSERT_EQ(r->status, "ok") << r->message;
  const TrimResult tr = solved(m, condition(r->signal("speed")->back(), 0.0, 6.0));
  EXPECT_NEAR(r->signal("roll")->back(), tr[Q::roll], 0.005);
  EXPECT_NEAR(r->signal("steer")->back(), tr[Q::steer], 0.002);
  EXPECT_NEAR(r->signal("front_load")->back(), tr[Q::front_load], 0.01 * m.total_mass * m.gravity);
}

// Without a rider the reference bike is not self-stable at any speed (modes_at: below about 5.5 m/s
// an oscillating capsize-weave pair grows, above it the capsize, a real root, does: 0.67 /s at
// 8 m/s), so a push makes it fall over; once the weave has died the lean grows at the capsize's
// eigenvalue. (A vehicle with a self-stable speed range recovers there: the benchmark bicycle below.)
TEST(Simulate, AVehicleWithoutARiderFallsOverAtTheCapsizeRate) {
  const Model m = model_of(reference_vehicle());
  for (double speed : {3.0, 8.0}) {
    Manoeuvre mv = steady(speed, 0.0, 10.0);
    mv.rider.roll_gain = mv.rider.roll_rate_gain = mv.rider.roll_integral_gain = 0.0;
    mv.pulses.push_back({0.5, 0.2, 5.0});
    SimulationOptions o;
    o.output_step = 0.01;
    auto r = simulate(m, mv, o);
    ASSERT_TRUE(r.has_value()) << r.error().message;
    EXPECT_EQ(r->status, "capsize") << r->message;
    EXPECT_LT(r->time.back(), 10.0);
    if (speed < 5.0) continue;
    auto modes = modes_at(m, solved(m, mv.initial));
    ASSERT_TRUE(modes.has_value());
    double capsize = std::nan(""), weave_damping = std::nan("");
    for (const Mode& md : *modes) {
      if (md.name == "capsize") capsize = md.re;
      if (md.name == "weave") weave_damping = md.damping_ratio;
    }
    ASSERT_GT(capsize, 0.0);
    ASSERT_GT(weave_damping, 0.3);  // the weave dies within a second
    // The growth of the lean from 0.1 to 0.3 rad (still nearly linear), against the eigenvalue.
    const auto& roll = *r->signal("roll");
    std::size_t i1 = 0, i2 = 0;
    for (std::size_t i = 0; i < roll.size(); ++i) {
      if (!i1 && std::abs(roll[i]) >= 0.1) i1 = i;
      if (!i2 && std::abs(roll[i]) >= 0.3) i2 = i;
    }
    ASSERT_GT(i2, i1);
    const double rate = std::log(std::abs(roll[i2] / roll[i1])) / (r->time[i2] - r->time[i1]);
    EXPECT_NEAR(rate, capsize, 0.05 * capsize) << "at " << speed << " m/s";
  }
}

TEST(Simulate, ABumpLiftsTheFrontWheelAndTheEventsSayWhen) {
  const Model m = model_of(reference_vehicle());
  Manoeuvre mv = steady(30.0, 0.0, 1.5);
  mv.road.push_back({RoadInput::Wheel::front, RoadInput::Shape::bump, 10.0, 0.06, 0.3, 0.0, {}});
  auto r = simulate(m, mv, {});
  ASSERT_TRUE(r.has_value()) << r.error().message;
  ASSERT_EQ(r->status, "ok") << r->message;
  double lifted = -1, landed = -1;
  for (const SimulationEvent& e : r->events) {
    if (e.kind == "front_wheel_lifted" && lifted < 0) lifted = e.time;
    if (e.kind == "front_wheel_landed" && landed < 0 && lifted >= 0) landed = e.time;
  }
  // The front wheel meets the bump at 10 m, a third of a second in.
  EXPECT_GT(lifted, 10.0 / 30.0);
  EXPECT_LT(lifted, 10.0 / 30.0 + 0.3);
  EXPECT_GT(landed, lifted);
  // Where the events say the wheel was off, the recorded load is about zero.
  const auto& load = *r->signal("front_load");
  const std::size_t mid = static_cast<std::size_t>(std::lround(0.5 * (lifted + landed) / 1e-3));
  EXPECT_LT(load[mid], 1.0);
}

TEST(Simulate, BadManoeuvresAreRefusedNamingTheField) {
  const Model m = model_of(reference_vehicle());
  Manoeuvre mv = steady(40.0, 0.0, -1.0);
  LongitudinalPhase p;
  p.acceleration = -5.0;
  p.until_speed = 60.0;  // braking never reaches a higher speed
  mv.longitudinal = {p};
  mv.road.push_back({RoadInput::Wheel::front, RoadInput::Shape::sine, 1.0, 0.01, 5.0, 0.0, {}});
  auto r = simulate(m, mv, {});
  ASSERT_FALSE(r.has_value());
  EXPECT_EQ(r.error().code, "invalid_manoeuvre");
  std::vector<std::string> paths;
  for (const Issue& i : r.error().issues) paths.push_back(i.path);
  EXPECT_NE(std::find(paths.begin(), paths.end(), "duration"), paths.end());
  EXPECT_NE(std::find(paths.begin(), paths.end(), "longitudinal/0/until_speed"), paths.end());
  EXPECT_NE(std::find(paths.begin(), paths.end(), "road/0/wavelength"), paths.end());
}

}  // namespace
}  // namespace pitlane::test

namespace pitlane::test {
namespace {

// The Whipple benchmark bicycle (Meijaard et al. 2007), coasting: self-stable between its weave
// speed (4.29 m/s) and its capsize speed (6.02 m/s). A push on the bars dies away at 5 m/s; at
// 3 m/s, below the weave speed, the oscillation grows until the bicycle falls.
TEST(Simulate, TheBenchmarkBicycleRecoversFromAPushOnlyInsideItsSelfStableSpeeds) {
  const Model m = model_of(vehicle_file("benchmark-bicycle.json"));
  Manoeuvre mv;
  mv.initial.speed = 5.0;
  mv.duration = 30.0;  // the capsize root at 5 m/s decays slowly (about -0.3 1/s)
  mv.pulses.push_back({0.2, 0.2, 2.0});
  SimulationOptions o;
  o.output_step = 0.01;
  auto stable = simulate(m, mv, o);
  ASSERT_TRUE(stable.has_value()) << stable.error().message;
  ASSERT_EQ(stable->status, "ok") << stable->message;
  const auto& roll = *stable->signal("roll");
  double early = 0.0, late = 0.0;
  for (std::size_t i = 0; i < roll.size(); ++i) {
    if (stable->time[i] < 3.0) early = std::max(early, std::abs(roll[i]));
    if (stable->time[i] > 27.0) late = std::max(late, std::abs(roll[i]));
  }
  EXPECT_GT(early, 1e-3);
  EXPECT_LT(late, 0.01 * early);
  mv.initial.speed = 3.0;
  mv.duration = 30.0;
  auto falls = simulate(m, mv, o);
  ASSERT_TRUE(falls.has_value()) << falls.error().message;
  EXPECT_EQ(falls->status, "capsize") << falls->message;
  // A speed plan is refused: the idealisation coasts.
  mv.longitudinal.push_back({});
  auto refused = simulate(m, mv, o);
  ASSERT_FALSE(refused.has_value());
  EXPECT_EQ(refused.error().code, "unsupported");
}

}  // namespace
}  // namespace pitlane::test

namespace pitlane::test {
namespace {

// The rider's default law closed around the linearised equations (A x + B tau, tau = K_phi roll +
// K_rate roll rate + K_i integral of roll): every closed-loop eigenvalue decays from 10 to 45 m/s
// on the reference bike, every speed where its own wobble is damped (modes_at). From about 48 m/s
// the wobble grows open loop (damping ratio -0.010 at 50 m/s), and the closed loop's growing root
// there is that wobble: a roll law through the bars steers the capsize and the weave, not the wobble.
TEST(Simulate, TheDefaultRiderIsStableOnTheReferenceBike) {
  const Model m = model_of(reference_vehicle());
  const RiderGains k;
  for (double speed : {10.0, 20.0, 30.0, 40.0, 45.0, 50.0}) {
    const TrimResult t = solved(m, condition(speed, 0.0, 0.0));
    auto open = modes_at(m, t);
    ASSERT_TRUE(open.has_value());
    const Mode* wobble = nullptr;
    for (const Mode& md : *open)
      if (md.name == "wobble") wobble = &md;
    ASSERT_NE(wobble, nullptr) << "at " << speed << " m/s";
    EXPECT_EQ(wobble->damping_ratio > 0.0, speed <= 45.0) << "the open-loop wobble at " << speed << " m/s: " << wobble->damping_ratio;
    auto lin = linearise(m, t);
    ASSERT_TRUE(lin.has_value());
    const int n = lin->n;
    int roll = -1, rate = -1;
    for (int i = 0; i < n; ++i) {
      if (lin->states[i] == "roll") roll = i;
      if (lin->states[i] == "roll_rate_x") rate = i;  // w_x = -d(roll)/dt
    }
    ASSERT_GE(roll, 0);
    ASSERT_GE(rate, 0);
    Eigen::MatrixXd a = Eigen::MatrixXd::Zero(n + 1, n + 1);
    Eigen::VectorXd b = Eigen::VectorXd::Zero(n + 1);
    for (int i = 0; i < n; ++i) {
      for (int j = 0; j < n; ++j) a(i, j) = lin->a[i * n + j];
      b[i] = lin->b[i * kDynamicInputs + 0];
    }
    a(n, roll) = 1.0;  // the integral of the roll error
    Eigen::RowVectorXd gain = Eigen::RowVectorXd::Zero(n + 1);
    gain[roll] = k.roll_gain;
    gain[rate] = -k.roll_rate_gain;
    gain[n] = k.roll_integral_gain;
    const Eigen::MatrixXd closed = a + b * gain;
    const Eigen::VectorXcd ev = Eigen::EigenSolver<Eigen::MatrixXd>(closed).eigenvalues();
    if (wobble->damping_ratio > 0.0) {
      EXPECT_LT(ev.real().maxCoeff(), 0.0) << "at " << speed << " m/s";
    } else {
      for (int i = 0; i < ev.size(); ++i) {  // each growing root is the wobble's
        if (ev[i].real() >= 0.0) {
          EXPECT_NEAR(std::abs(ev[i].imag()), wobble->im, 0.1 * wobble->im) << "at " << speed << " m/s";
        }
      }
    }
  }
}

}  // namespace
}  // namespace pitlane::test
