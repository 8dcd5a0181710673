// Regression tests of findings reported against the solver (optimize.cpp, trim.cpp), kept after
// their fix.
#include <gtest/gtest.h>

#include <chrono>

#include "pitlane/solver/optimize.hpp"
#include "support.hpp"

namespace pitlane::test {
namespace {

// optimize() honoured time_limit inside Ipopt, but not in the snapping to settable hardware that
// followed (fixed: the snapping and the re-optimisation stop at the limit): 7 stepped independents give 2^7 = 128 combinations, each re-solving every condition, so
// 400 conditions cost ~1.1 s under a 0.05 s limit on the project's machine (22 times the limit),
// growing with the number of conditions. A client can make a request run as long as it likes.
TEST(ReproducerOptimize, TimeLimitBoundsTheSnappingToSettableValues) {
  OptimizationRequest req;
  for (int i = 0; i < 400; ++i) {
    Condition c = condition(20.0 + 0.1 * i, -3.0 + 0.005 * i, 2.0);
    c.name = "c" + std::to_string(i);
    req.conditions.push_back(c);
  }
  auto ind = [](const char* path, double min, double max) {
    Independent x;
    x.path = path;
    x.min = min;
    x.max = max;
    return x;
  };
  // Continuous in the request; the vehicle's adjustables give their steps.
  req.independents = {ind("fork.spring.stiffness", 10000, 40000), ind("fork.offset_x", 0.02, 0.05),
                      ind("fork.offset_z", 0.44, 0.56),          ind("shock.spring.stiffness", 70000, 130000),
                      ind("transmission.pinion_x", 0.04, 0.12),  ind("transmission.pinion_z", -0.03, 0.03),
                      ind("rear_linkage.rod_length", 0.09, 0.107), ind("fork.spring.preload", 0, 2000)};
  Target t1, t2;
  t1.condition = "c0";
  t1.quantity = "normal_trail";
  t1.value = 0.09;
  t2.condition = "c100";
  t2.quantity = "front_travel";
  t2.value = 0.05;
  req.targets = {t1, t2};
  req.time_limit = 0.05;
  req.max_iterations = 3;
  // What the optimiser must spend whatever its limit: the trims before and after at every condition.
  // Measured, so that the bound holds in a sanitizer build (10-20 times slower) as in a release one.
  const Model m = model_of(reference_vehicle());
  const auto b0 = std::chrono::steady_clock::now();
  for (const Condition& c : req.conditions) (void)solve_trim(m, c);
  const double one_pass = std::chrono::duration<double>(std::chrono::steady_clock::now() - b0).count();
  const auto t0 = std::chrono::steady_clock::now();
  auto r = optimize(reference_vehicle(), req);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_TRUE(r.has_value()) << r.error().message;
  // Generous: twice the limit, and ten passes over the conditions for the trims it must solve (the
  // first with sensitivities, after, after continuous: about five passes under ASan, on one core);
  // the overrun was 128 passes.
  EXPECT_LT(wall, 2 * req.time_limit + 10 * one_pass)
      << "status " << status_code(r->status) << ", reported time " << r->time << " s, one pass over the conditions "
      << one_pass << " s";
}

}  // namespace
}  // namespace pitlane::test
