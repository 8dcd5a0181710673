// Changes of the adjustables in workshop terms ("+2.8 mm of preload at 9.5 N/mm", "fork 3.2 mm
// higher in the clamps"): one wording for the CLI's table and the server's optimisation results.
#pragma once

#include <string>

#include "pitlane/solver/vehicle.hpp"

namespace pitlane::api {

// The change of `path` from `before` (on the base vehicle `base`) to `after` (on `after_vehicle`,
// the optimised one, whose spring rates may have changed too), SI values. Preload is said as a
// length: the force over the rate. "unchanged" for no change; "" where there is no workshop term.
std::string workshop(const VehicleDescription& base, const VehicleDescription& after_vehicle, const std::string& path,
                     double before, double after);

}  // namespace pitlane::api
