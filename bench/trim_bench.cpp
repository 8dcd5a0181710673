// Timings of the trim solver on the reference bike: cold trims, warm-started sweep points, one
// exact Jacobian, one residual, a 101 x 101 sweep.
#include <benchmark/benchmark.h>

#include "pitlane/api/codec.hpp"
#include "support.hpp"
#include "pitlane/api/reference.hpp"
#include "pitlane/api/optimize_json.hpp"
#include "pitlane/solver/optimize.hpp"

#include <fstream>
#include <sstream>

namespace {

using namespace pitlane;

using bench::reference_model;

Condition cond(double speed, double ax, double ay, double share = 1.0) {
  Condition c;
  c.speed = speed;
  c.ax = ax;
  c.ay = ay;
  c.front_brake_share = share;
  return c;
}

// From the design-attitude estimate, no neighbour: the four conditions of the paper's calibration.
void BM_TrimCold(benchmark::State& state) {
  const Model& m = reference_model();
  const Condition cs[] = {cond(0, 0, 0), cond(60, -8, 0), cond(50, -8, 0), cond(30, 5, 6, 0.5)};
  const Condition& c = cs[state.range(0)];
  int iterations = 0, jacobians = 0;
  for (auto _ : state) {
    TrimResult t = solve_trim(m, c);
    iterations = t.iterations;
    jacobians = t.jacobians;
    benchmark::DoNotOptimize(t.quantities);
  }
  state.counters["steps"] = iterations;
  state.counters["jacobians"] = jacobians;
}
BENCHMARK(BM_TrimCold)->DenseRange(0, 3)->Unit(benchmark::kMicrosecond);

// A trim's reply text (POST /trim of one condition): the nlohmann tree dumped (state 0), and the
// same text written in one pass (state 1, what the server does).
void BM_TrimJson(benchmark::State& state) {
  const Model& m = reference_model();
  const std::vector<TrimResult> trims{solve_trim(m, cond(60, -8, 0))};
  const api::StaticLoads at_rest{1500.0, 1500.0};
  std::size_t bytes = 0;
  for (auto _ : state) {
    std::string text;
    if (state.range(0) == 0) {
      api::json list = api::json::array();
      for (const auto& t : trims) list.push_back(api::trim_to_json(t, at_rest));
      text = api::json{{"trims", std::move(list)}}.dump();
    } else {
      text = api::trims_json(trims, at_rest);
    }
    bytes = text.size();
    benchmark::DoNotOptimize(text);
  }
  state.counters["bytes"] = static_cast<double>(bytes);
}
BENCHMARK(BM_TrimJson)->DenseRange(0, 1)->Unit(benchmark::kMicrosecond);

// A sweep point warm-started from its neighbour 0.1 m/s^2 away.
void BM_TrimWarm(benchmark::State& state) {
  const Model& m = reference_model();
  const TrimResult neighbour = solve_trim(m, cond(40, -4.0, 3.0));
  const Condition c = cond(40, -4.1, 3.0);
  int iterations = 0, jacobians = 0;
  for (auto _ : state) {
    TrimResult t = solve_trim(m, c, {}, &neighbour.state);
    iterations = t.iterations;
    jacobians = t.jacobians;
    benchmark::DoNotOptimize(t.quantities);
  }
  state.counters["steps"] = iterations;
  state.counters["jacobians"] = jacobians;
}
BENCHMARK(BM_TrimWarm)->Unit(benchmark::kMicrosecond);

// The cost of one point of a sweep: 101 converging conditions in a row, each warm-started (state
// and Jacobian) from its neighbour 0.1 m/s^2 away. Time per point.
void BM_SweepPointWarm(benchmark::State& state) {
  const Model& m = reference_model();
  int jacobians = 0, iterations = 0;
  for (auto _ : state) {
    auto rows = solve_sweep(m, cond(40, 0, 3.0, 0.8), {-8, 2, 0.1}, {3, 3, 0});
    jacobians = iterations = 0;
    for (const auto& r : rows) {
      jacobians += r.jacobians;
      iterations += r.iterations;
    }
    benchmark::DoNotOptimize(rows.data());
  }
  state.SetItemsProcessed(state.iterations() * 101);
  state.counters["jacobians_per_point"] = jacobians / 101.0;
  state.counters["steps_per_point"] = iterations / 101.0;
}
BENCHMARK(BM_SweepPointWarm)->Unit(benchmark::kMicrosecond);

void BM_Jacobian(benchmark::State& state) {
  const Model& m = reference_model();
  const Condition c = cond(30, 5, 6, 0.5);
  const TrimResult t = solve_trim(m, c);
  for (auto _ : state) benchmark::DoNotOptimize(evaluate_residual(m, c, t.state));
}
BENCHMARK(BM_Jacobian)->Unit(benchmark::kMicrosecond);

void BM_Residual(benchmark::State& state) {
  const Model& m = reference_model();
  const Condition c = cond(30, 5, 6, 0.5);
  const TrimResult t = solve_trim(m, c);
  for (auto _ : state) benchmark::DoNotOptimize(evaluate_residual_only(m, c, t.state));
}
BENCHMARK(BM_Residual)->Unit(benchmark::kMicrosecond);

// 101 x 101 grid at 40 m/s: ax -10..10, ay 0..10 m/s^2, continuation from neighbours; failed
// points (wheelie, friction limit) included.
void BM_Sweep101x101(benchmark::State& state) {
  const Model& m = reference_model();
  for (auto _ : state) {
    auto rows = solve_sweep(m, cond(40, 0, 0, 0.8), {-10, 10, 0.2}, {0, 10, 0.1});
    benchmark::DoNotOptimize(rows.data());
  }
}
BENCHMARK(BM_Sweep101x101)->Unit(benchmark::kMillisecond)->Iterations(3);

// The seed paper's four cases (data/cases/), each a full optimisation from the reference setup.
void BM_PaperCase(benchmark::State& state) {
  const int k = static_cast<int>(state.range(0));
  std::ifstream in(std::string(PITLANE_DATA_DIR) + "/cases/case" + std::to_string(k) + ".json");
  std::stringstream s;
  s << in.rdbuf();
  auto doc = api::parse_json(s.str());
  auto req = api::optimization_request_from_json(*doc, "", {"vehicle", "setup"});
  const VehicleDescription& v = reference_model().description;
  int iterations = 0;
  for (auto _ : state) {
    auto r = optimize(v, *req);
    iterations = r->iterations;
    benchmark::DoNotOptimize(r->independents.data());
  }
  state.counters["ipopt_iterations"] = iterations;
}
BENCHMARK(BM_PaperCase)->DenseRange(1, 4)->Unit(benchmark::kMillisecond);

// Six independents, five conditions, six targets (from a known setup, so reachable).
void BM_Optimize6x5(benchmark::State& state) {
  const VehicleDescription& v = reference_model().description;
  VehicleDescription known = v;
  (void)set_parameter(known, "fork.spring.preload", 400.0);
  (void)set_parameter(known, "shock.spring.preload", 1300.0);
  (void)set_parameter(known, "fork.offset_z", 0.495);
  (void)set_parameter(known, "fork.offset_x", 0.036);
  (void)set_parameter(known, "transmission.pinion_z", 0.005);
  (void)set_parameter(known, "rear_linkage.rod_length", 0.100);
  const Model mk = *build_model(known);
  OptimizationRequest req;
  const Condition cs[5] = {cond(0, 0, 0), cond(60, -8, 0), cond(40, -5, 4, 0.8), cond(30, 5, 6, 0.5), cond(45, 0, 7, 0.5)};
  const char* names[5] = {"static", "braking", "trail braking", "exit", "apex"};
  for (int i = 0; i < 5; ++i) {
    Condition c = cs[i];
    c.name = names[i];
    req.conditions.push_back(c);
  }
  auto at = [&](int i, Q q) { return solve_trim(mk, req.conditions[i])[q]; };
  req.targets = {{"static", "front_travel", at(0, Q::front_travel)}, {"static", "rear_shock_travel", at(0, Q::rear_shock_travel)},
                 {"braking", "normal_trail", at(1, Q::normal_trail)}, {"trail braking", "caster", at(2, Q::caster)},
                 {"exit", "squat_angle", at(3, Q::squat_angle)}, {"apex", "wheelbase", at(4, Q::wheelbase)}};
  req.independents = {{"fork.spring.preload", 0, 2000}, {"shock.spring.preload", 0, 3000}, {"fork.offset_z", 0.44, 0.56},
                      {"fork.offset_x", 0.02, 0.05}, {"transmission.pinion_z", -0.03, 0.03}, {"rear_linkage.rod_length", 0.09, 0.107}};
  int iterations = 0;
  std::string status;
  for (auto _ : state) {
    auto r = optimize(v, req);
    iterations = r->iterations;
    status = std::string(status_code(r->status));
    benchmark::DoNotOptimize(r->independents.data());
  }
  state.counters["ipopt_iterations"] = iterations;
  state.SetLabel(status);
}
BENCHMARK(BM_Optimize6x5)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
