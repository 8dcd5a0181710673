// Shared pieces of the pitlane CLI's commands: exit codes, error printing, loading vehicles and setups.
#pragma once

#include <string>

#include "pitlane/solver/error.hpp"
#include "pitlane/solver/model.hpp"

namespace pitlane::cli {

inline constexpr int kExitOk = 0;
inline constexpr int kExitUsage = 1;
inline constexpr int kExitRefused = 2;

void print_error(const Error& e, bool as_json);
Result<std::string> read_file(const std::string& path);

struct LoadedVehicle {
  VehicleDescription vehicle;  // with the setup applied
  Setup overrides;             // the setup's values
};
// The vehicle from a file (empty: the embedded reference bike) with a setup file applied.
Result<LoadedVehicle> load_vehicle(const std::string& vehicle_path, const std::string& setup_path);
// Builds the model; errors caused by a setup value point into the setup ("/values/<path>").
Result<Model> build(const VehicleDescription& vehicle, const Setup& overrides);

int run_optimize(const std::string& request_path, bool as_json, bool calibrate, const std::string& write_path);

}  // namespace pitlane::cli
