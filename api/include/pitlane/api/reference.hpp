// The reference bike, embedded at build time so every binary works without a data folder.
#pragma once

#include <string_view>

namespace pitlane::api {

std::string_view reference_vehicle_json();

}  // namespace pitlane::api
