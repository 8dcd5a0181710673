// Engineering units for people (mm, deg, km/h, g): display factors and input parsing.
#pragma once

#include <string>
#include <string_view>

#include "pitlane/solver/error.hpp"
#include "pitlane/solver/vehicle.hpp"

namespace pitlane::api {

struct DisplayUnit {
  std::string_view symbol;
  double factor;  // display value = SI value * factor
};

// The unit a quantity of this SI unit is shown in (m -> mm, rad -> deg, N/m -> N/mm, ...).
DisplayUnit display_unit(Unit si);
// Ratios shown in percent where that reads better (grip usage, slip ratio).
DisplayUnit display_unit_for(std::string_view quantity, Unit si);

// A value in its display unit with four significant digits or so ("1410", "89.30", "0.000", never
// "-0.000"). (Not `si_value`: <signal.h>, which gtest includes, defines that as a macro.)
std::string format_display(std::string_view quantity, Unit si_unit, double value);

enum class InputKind { speed, acceleration, plain };
// Parses "60", "216km/h", "-0.8g", "-8m/s2": a number with an optional unit suffix; returns SI.
Result<double> parse_with_unit(std::string_view text, InputKind kind);

}  // namespace pitlane::api
