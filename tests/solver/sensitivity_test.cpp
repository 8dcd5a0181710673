// Exact sensitivities of trims to parameters against central finite differences of re-solved trims.
#include <gtest/gtest.h>

#include <cmath>

#include "pitlane/solver/sensitivity.hpp"
#include "support.hpp"

namespace pitlane::test {
namespace {

// The finite differences re-solve the trim to 1e-13 so that their noise stays below the check.
TrimResult tight(const Model& m, const Condition& c, const TrimState* warm = nullptr) {
  TrimOptions opt;
  opt.tolerance = 1e-13;
  return solve_trim(m, c, opt, warm);
}

TEST(Sensitivity, MatchesFiniteDifferencesOfResolvedTrims) {
  const VehicleDescription v = reference_vehicle();
  const Model m = model_of(v);
  const std::vector<std::string> paths = {
      "fork.spring.preload", "fork.spring.stiffness", "fork.offset_x", "fork.offset_z", "shock.spring.preload",
      "shock.spring.stiffness", "transmission.pinion_x", "transmission.pinion_z", "rear_linkage.rod_length",
      "rider.mass", "frame.cg.x", "steering_head.rake", "front_wheel_placeholder"};
  const std::vector<std::string> real(paths.begin(), paths.end() - 1);
  for (const Condition& c : {condition(0, 0, 0), condition(60, -8, 0, 1.0), condition(30, 5, 6, 0.5)}) {
    const TrimResult t = tight(m, c);
    ASSERT_TRUE(t.ok()) << t.message;
    auto s = trim_sensitivity(m, t, real);
    ASSERT_TRUE(s.has_value()) << s.error().message;
    ASSERT_EQ(s->quantity.size(), real.size());
    for (size_t k = 0; k < real.size(); ++k) {
      const double p = *get_parameter(v, real[k]);
      const double dp = std::max(std::abs(p), 1e-2) * 1e-4;
      VehicleDescription up = v, down = v;
      up.adjustables.clear();
      down.adjustables.clear();
      ASSERT_TRUE(set_parameter(up, real[k], p + dp));
      ASSERT_TRUE(set_parameter(down, real[k], p - dp));
      const TrimResult tu = tight(model_of(up), c, &t.state), td = tight(model_of(down), c, &t.state);
      ASSERT_TRUE(tu.ok() && td.ok());
      for (int q = 0; q < kQuantityCount; ++q) {
        const double fd = (tu.quantities[q] - td.quantities[q]) / (2 * dp);
        const double exact = s->quantity[k][q];
        // Compared as the change a 1% (or 1e-4 absolute) step of the parameter would make.
        const double step = std::max(std::abs(p), 1e-2) * 1e-2;
        EXPECT_NEAR(exact * step, fd * step, 1e-6 * std::abs(t.quantities[q]) + 1e-4 * std::abs(fd * step) + 1e-10)
            << "d " << quantity_table()[q].name << " / d " << real[k] << " at speed " << c.speed << " ax " << c.ax
            << " ay " << c.ay;
      }
    }
  }
  // A path that is not a parameter, and an integer one, have no derivative.
  const TrimResult t = tight(m, condition(0, 0, 0));
  EXPECT_EQ(trim_sensitivity(m, t, {"front_wheel_placeholder"}).error().code, "unknown_parameter");
  EXPECT_EQ(trim_sensitivity(m, t, {"transmission.pinion_teeth"}).error().code, "unknown_parameter");
}

}  // namespace
}  // namespace pitlane::test
