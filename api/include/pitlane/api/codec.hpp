// JSON codecs of the solver's types: vehicles, setups, conditions, trims. Errors carry JSON pointers.
#pragma once

#include <nlohmann/json.hpp>

#include "pitlane/api/flags.hpp"
#include <string>
#include <string_view>

#include "pitlane/solver/error.hpp"
#include "pitlane/solver/model.hpp"
#include "pitlane/solver/trim.hpp"

namespace pitlane::api {

using nlohmann::json;

// "fork.spring.stiffness" -> "/fork/spring/stiffness" (with ~ and / escaped as RFC 6901 says).
std::string pointer_from_path(std::string_view dotted, std::string_view prefix = "");

// One token of a JSON pointer, escaped as RFC 6901 says ("a/b" -> "a~1b").
std::string escape_token(std::string_view token);
// The text with every byte that is not part of well-formed UTF-8 written as <0xNN>: for messages
// that quote what a client sent (a message with such bytes could not be serialised as JSON).
std::string printable(std::string_view text);
// "a number", "a string", ... for messages about a value of the wrong type.
std::string type_name(const json& j);

// Parses JSON text; errors: "malformed_json" with the line and column.
Result<json> parse_json(std::string_view text);

// Vehicle documents (schema version 1). Errors: "invalid_vehicle", every issue with its pointer
// (relative to the document, under `prefix` when the vehicle is nested in a request).
Result<VehicleDescription> vehicle_from_json(const json& doc, std::string_view prefix = "");
json vehicle_to_json(const VehicleDescription& vehicle);
// The vehicle as a file people read: indented, fields in the schema's order.
std::string vehicle_to_text(const VehicleDescription& vehicle);

// A setup document: {"values": {path: number}} (name, notes and the like are allowed beside it)
// or a plain {path: number} object. Only reads the values; apply_setup checks them.
Result<Setup> setup_from_json(const json& doc, std::string_view prefix = "");
// The same on a vehicle, with workshop units: each value a number (SI), a string with its unit
// ("12 mm", "9.5N/mm", "24.5 deg", "16 teeth") or {"value": 12, "unit": "mm"}; converted to SI with
// the parameter's own data (mm of spring preload through that spring's rate, the setup's own rate
// if it sets one, else the vehicle's). A bare number outside an adjustable's range that would fit
// in the workshop unit is refused with the hint ("504 is outside [0.44, 0.56] m; did you mean
// 504 mm?"). Errors: "invalid_setup", pointers at each value.
Result<Setup> setup_from_json(const json& doc, const VehicleDescription& vehicle, std::string_view prefix = "");
// The SI factor of `unit` for a parameter of SI unit `si` ("mm" for m: 0.001); NaN when the unit does
// not fit. The units accepted for a parameter of this SI unit, for messages ("m, mm, cm").
double unit_factor(Unit si, std::string_view unit);
std::string accepted_units(Unit si);

// Applies a setup, mapping the issues onto `prefix` + "/values/<path>" pointers.
Result<VehicleDescription> apply_setup_json(const VehicleDescription& vehicle, const Setup& setup,
                                            std::string_view values_pointer, SetupMode mode = SetupMode::pit_lane);

Result<Condition> condition_from_json(const json& doc, std::string_view prefix = "");
json condition_to_json(const Condition& condition);

// With `with_points` (POST /trim with "points": true), a converged trim also carries "points": the key points of the trimmed vehicle
// in the road frame, each [x, y, z] in m (TrimPoints; for drawings), "steer_axis" a unit vector;
// shock_top/shock_bottom and rocker_pivot/rod_rocker/rod_mount only where the vehicle has them.
json trim_to_json(const TrimResult& trim, bool with_points = false);
// The same with every warning flag (flags.hpp): a wheel near lifting is judged against `at_rest`,
// the wheels' static loads of the same vehicle (the overload above judges only the grip).
json trim_to_json(const TrimResult& trim, const StaticLoads& at_rest, bool with_points = false);
// trim_to_json(trim, at_rest, with_points).dump(), the same text, written in one pass without the
// tree (the server's trims and sweeps: most of a reply's cost was building and freeing the tree).
void append_trim_json(std::string& out, const TrimResult& trim, const StaticLoads& at_rest, bool with_points = false);
// {"trims": [...]} of the trims, as json{{"trims", [trim_to_json(...)...]}}.dump() writes it.
std::string trims_json(const std::vector<TrimResult>& trims, const StaticLoads& at_rest, bool with_points = false);
// The CSV of trims, as the server's sweep and the CLI write it: speed, ax, ay, status, iterations,
// every quantity (SI), flags (';'-separated, as trim_to_json's) and the message.
std::string trims_to_csv(const std::vector<TrimResult>& trims, const StaticLoads& at_rest = {});

// The error as the body the CLI prints and the server returns (problem+json fields but the HTTP ones).
json error_to_json(const Error& error);

}  // namespace pitlane::api
