// Changes of the adjustables in workshop terms (see workshop.hpp).
#include "pitlane/api/workshop.hpp"

#include <cmath>
#include <cstdio>

namespace pitlane::api {

namespace {

template <class... A>
std::string format(const char* f, A... a) {
  char buf[160];
  std::snprintf(buf, sizeof buf, f, a...);
  return buf;
}

}  // namespace

std::string workshop(const VehicleDescription& v, const VehicleDescription& after_v, const std::string& path,
                     double before, double after) {
  const double d = after - before;
  if (std::abs(d) < 1e-12) return "unchanged";
  auto preload = [&](double k0, double k1) {
    if (!(k0 > 0 && k1 > 0)) return std::string();
    const double mm = 1e3 * (after / k1 - before / k0);
    return k0 == k1 ? format("%+.1f mm of preload at %.1f N/mm", mm, k1 * 1e-3)
                    : format("%+.1f mm of preload (%.1f mm on the new %.1f N/mm spring)", mm, 1e3 * after / k1, k1 * 1e-3);
  };
  if (path == "fork.spring.preload") return preload(v.fork.spring.stiffness, after_v.fork.spring.stiffness);
  if (path == "shock.spring.preload") return preload(v.shock.spring.stiffness, after_v.shock.spring.stiffness);
  if (path == "fork.spring.stiffness")
    return format("fit %.1f N/mm springs in each leg (%.1f N/mm together)", after * 0.5e-3, after * 1e-3);
  if (path == "shock.spring.stiffness") return format("fit a %.1f N/mm shock spring", after * 1e-3);
  if (path == "fork.offset_z")
    return d < 0 ? format("fork %.1f mm higher in the clamps (legs slid up, front lower)", -1e3 * d)
                 : format("fork %.1f mm lower in the clamps (front higher)", 1e3 * d);
  if (path == "fork.offset_x") return format("%+.1f mm of triple-clamp offset", 1e3 * d);
  if (path == "rear_linkage.rod_length") return format("rod %+.1f mm", 1e3 * d);
  if (path == "transmission.pinion_x") return format("pinion %.1f mm %s", 1e3 * std::abs(d), d > 0 ? "forward" : "back");
  if (path == "transmission.pinion_z") return format("pinion %.1f mm %s", 1e3 * std::abs(d), d > 0 ? "up" : "down");
  return "";
}

}  // namespace pitlane::api
