// Setups (pit-lane and development), parameter paths, conditions, unit-suffixed input and the trim
// JSON: what the api accepts, what it refuses, and where it says the problem is.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include "pitlane/api/codec.hpp"
#include "pitlane/api/units.hpp"
#include "test_support.hpp"

namespace pitlane {
namespace {

using api::json;
using test::describe;
using test::has_issue;
using test::reference_vehicle;

double param(const VehicleDescription& v, const std::string& path) {
  auto r = get_parameter(v, path);
  EXPECT_TRUE(r) << path << ": " << describe(r.error());
  return r ? *r : std::nan("");
}

Error setup_refused(const Setup& setup, SetupMode mode = SetupMode::pit_lane) {
  auto r = apply_setup(reference_vehicle(), setup, mode);
  EXPECT_FALSE(r) << "the setup was accepted";
  if (r) return Error{};
  EXPECT_EQ(r.error().code, "invalid_setup");
  return r.error();
}

// --- setup documents ----------------------------------------------------------------------------

TEST(api_setup_json, values_object_beside_name_and_notes) {
  auto s = api::setup_from_json(json::parse(R"({"name": "wet", "notes": "softer",
      "values": {"fork.spring.preload": 250, "transmission.pinion_teeth": 15}})"));
  ASSERT_TRUE(s) << describe(s.error());
  EXPECT_EQ(s->size(), 2u);
  EXPECT_DOUBLE_EQ(s->at("fork.spring.preload"), 250.0);
  EXPECT_DOUBLE_EQ(s->at("transmission.pinion_teeth"), 15.0);
}

TEST(api_setup_json, flat_object) {
  auto s = api::setup_from_json(json::parse(R"({"shock.spring.stiffness": 100000.0})"));
  ASSERT_TRUE(s) << describe(s.error());
  ASSERT_EQ(s->size(), 1u);
  EXPECT_DOUBLE_EQ(s->at("shock.spring.stiffness"), 100000.0);
  auto empty = api::setup_from_json(json::object());
  ASSERT_TRUE(empty);
  EXPECT_TRUE(empty->empty());
}

TEST(api_setup_json, non_numbers_are_refused_at_their_pointer) {
  auto r = api::setup_from_json(json::parse(R"({"values": {"fork.spring.preload": "250", "rider.mass": true}})"),
                                "/setup");
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, "invalid_setup");
  EXPECT_TRUE(has_issue(r.error(), "/setup/values/fork.spring.preload", "must be a number, not a string"));
  EXPECT_TRUE(has_issue(r.error(), "/setup/values/rider.mass", "not a boolean"));

  auto flat = api::setup_from_json(json::parse(R"({"fork.spring.preload": null})"));
  ASSERT_FALSE(flat);
  EXPECT_TRUE(has_issue(flat.error(), "/fork.spring.preload", "not null"));

  auto values = api::setup_from_json(json::parse(R"({"values": [1, 2]})"));
  ASSERT_FALSE(values);
  EXPECT_TRUE(has_issue(values.error(), "/values", "must be an object"));

  auto not_object = api::setup_from_json(json::array());
  ASSERT_FALSE(not_object);
  EXPECT_EQ(not_object.error().code, "invalid_setup");
}

// --- applying setups in the pit lane ------------------------------------------------------------

TEST(api_setup_apply, valid_values_change_the_vehicle_and_only_the_copy) {
  const VehicleDescription ref = reference_vehicle();
  const pitlane::Setup setup = {{"fork.spring.stiffness", 22000.0},  // on the 1000 N/m grid
                       {"fork.spring.preload", 123.4},      // continuous
                       {"fork.offset_x", 0.0345},           // 0.5 mm grid from 20 mm
                       {"transmission.pinion_teeth", 15.0},  // in the catalogue
                       {"rear_linkage.rod_length", 0.0950},  // on the 0.5 mm grid
                       {"rider.mass", 45.0}};               // the range's end is settable
  auto r = apply_setup(ref, setup);
  ASSERT_TRUE(r) << describe(r.error());
  for (const auto& [path, value] : setup) EXPECT_DOUBLE_EQ(param(*r, path), value) << path;
  EXPECT_EQ(r->transmission.pinion_teeth, 15);
  EXPECT_DOUBLE_EQ(param(ref, "fork.spring.stiffness"), 20000.0);
  EXPECT_TRUE(build_model(*r)) << describe(build_model(*r).error());
}

TEST(api_setup_apply, unknown_or_non_adjustable_path_is_refused) {
  EXPECT_TRUE(has_issue(setup_refused({{"fork.spring.stifness", 20000.0}}), "fork.spring.stifness",
                        "not an adjustable"));
  // A real parameter, but not one the pit lane may change.
  EXPECT_TRUE(has_issue(setup_refused({{"frame.mass", 150.0}}), "frame.mass", "not an adjustable"));
}

TEST(api_setup_apply, out_of_range_is_refused_with_the_range) {
  EXPECT_TRUE(has_issue(setup_refused({{"fork.spring.stiffness", 41000.0}}), "fork.spring.stiffness",
                        "outside the range [10000, 40000]"));
  EXPECT_TRUE(has_issue(setup_refused({{"fork.spring.preload", -1.0}}), "fork.spring.preload", "outside the range"));
  EXPECT_TRUE(has_issue(setup_refused({{"transmission.pinion_teeth", 18.0}}), "transmission.pinion_teeth",
                        "outside the range [14, 17]"));
}

TEST(api_setup_apply, off_step_and_off_catalogue_values_name_the_nearest) {
  EXPECT_TRUE(has_issue(setup_refused({{"fork.spring.stiffness", 20500.0}}), "fork.spring.stiffness",
                        "cannot be set: the nearest available value is 2"));
  EXPECT_TRUE(has_issue(setup_refused({{"fork.spring.stiffness", 20400.0}}), "fork.spring.stiffness",
                        "nearest available value is 20000"));
  EXPECT_TRUE(has_issue(setup_refused({{"transmission.pinion_teeth", 15.5}}), "transmission.pinion_teeth",
                        "cannot be set"));
  EXPECT_TRUE(has_issue(setup_refused({{"transmission.sprocket_teeth", 40.2}}), "transmission.sprocket_teeth",
                        "nearest available value is 40"));
}

TEST(api_setup_apply, non_finite_values_are_refused) {
  EXPECT_TRUE(has_issue(setup_refused({{"fork.spring.preload", std::nan("")}}), "fork.spring.preload", "finite"));
  EXPECT_TRUE(has_issue(setup_refused({{"rider.mass", std::numeric_limits<double>::infinity()}}), "rider.mass",
                        "finite"));
}

TEST(api_setup_apply, every_bad_value_is_reported) {
  const Error e = setup_refused({{"fork.spring.stiffness", 20500.0},
                                 {"transmission.pinion_teeth", 18.0},
                                 {"fork.spring.stifness", 1.0},
                                 {"fork.spring.preload", 100.0}});  // this one is fine
  EXPECT_EQ(e.issues.size(), 3u) << describe(e);
  EXPECT_NE(e.message.find("3 invalid values"), std::string::npos) << e.message;
}

TEST(api_setup_apply, json_issues_point_into_the_values_object) {
  auto r = api::apply_setup_json(reference_vehicle(), {{"fork.spring.stiffness", 20500.0}, {"odd/path", 1.0}},
                                 "/setup/values");
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, "invalid_setup");
  EXPECT_TRUE(has_issue(r.error(), "/setup/values/fork.spring.stiffness", "cannot be set"));
  EXPECT_TRUE(has_issue(r.error(), "/setup/values/odd~1path", "not an adjustable"));

  auto flat = api::apply_setup_json(reference_vehicle(), {{"transmission.pinion_teeth", 18.0}}, "/values");
  ASSERT_FALSE(flat);
  EXPECT_TRUE(has_issue(flat.error(), "/values/transmission.pinion_teeth", "outside the range"));

  auto ok = api::apply_setup_json(reference_vehicle(), {{"shock.spring.preload", 1200.0}}, "/values");
  ASSERT_TRUE(ok) << describe(ok.error());
  EXPECT_DOUBLE_EQ(ok->shock.spring.preload, 1200.0);
}

TEST(api_setup_apply, development_mode_allows_any_numeric_parameter) {
  const VehicleDescription ref = reference_vehicle();
  auto r = apply_setup(ref, {{"frame.mass", 150.0}, {"fork.spring.stiffness", 20500.0}, {"wheels.front.radius", 0.31}},
                       SetupMode::development);
  ASSERT_TRUE(r) << describe(r.error());
  EXPECT_DOUBLE_EQ(param(*r, "frame.mass"), 150.0);
  EXPECT_DOUBLE_EQ(param(*r, "fork.spring.stiffness"), 20500.0);
  EXPECT_DOUBLE_EQ(r->front_wheel.radius, 0.31);

  // Beyond an adjustable's range: the development vehicle must still build (its range grows).
  auto wide = apply_setup(ref, {{"fork.spring.stiffness", 50000.0}, {"rider.mass", 30.0}}, SetupMode::development);
  ASSERT_TRUE(wide) << describe(wide.error());
  EXPECT_DOUBLE_EQ(wide->fork.spring.stiffness, 50000.0);
  EXPECT_TRUE(build_model(*wide)) << describe(build_model(*wide).error());
  EXPECT_DOUBLE_EQ(find_adjustable(*wide, "fork.spring.stiffness")->max, 50000.0);
  EXPECT_DOUBLE_EQ(find_adjustable(*wide, "rider.mass")->min, 30.0);

  const Error e = setup_refused({{"frame.mas", 150.0}, {"frame", 1.0}, {"name", 2.0}}, SetupMode::development);
  EXPECT_TRUE(has_issue(e, "frame.mas", "not a numeric parameter"));
  EXPECT_TRUE(has_issue(e, "frame", "not a numeric parameter"));
  EXPECT_TRUE(has_issue(e, "name", "not a numeric parameter"));
  EXPECT_TRUE(has_issue(setup_refused({{"transmission.pinion_teeth", 15.5}}, SetupMode::development),
                        "transmission.pinion_teeth", "whole number"));
}

// --- parameters and adjustables -----------------------------------------------------------------

TEST(api_parameters, design_paths_are_parameters) {
  VehicleDescription v = reference_vehicle();
  const auto params = list_parameters(v);
  auto has = [&](const std::string& p) {
    return std::any_of(params.begin(), params.end(), [&](const ParameterInfo& i) { return i.path == p; });
  };
  for (const char* p : {"fork.spring.preload", "fork.spring.stiffness", "fork.offset_x", "fork.offset_z",
                        "shock.spring.preload", "shock.spring.stiffness", "transmission.pinion_x",
                        "transmission.pinion_z", "rear_linkage.rod_length", "fork.spring.air.volume"})
    EXPECT_TRUE(has(p)) << p;
  EXPECT_FALSE(has("schema_version"));
  EXPECT_FALSE(has("shock.spring.progressive.coefficients"));  // absent section, absent paths
  EXPECT_DOUBLE_EQ(param(v, "rear_linkage.rod_length"), v.rear_linkage.rod_length);
  EXPECT_DOUBLE_EQ(param(v, "fork.offset_z"), v.fork.offset_z);
  EXPECT_EQ(get_parameter(v, "fork.spring").error().code, "unknown_parameter");
}

TEST(api_parameters, integer_parameter_refuses_fractions) {
  VehicleDescription v = reference_vehicle();
  auto r = set_parameter(v, "transmission.pinion_teeth", 15.5);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, "invalid_parameter");
  EXPECT_TRUE(has_issue(r.error(), "transmission.pinion_teeth", "whole number"));
  EXPECT_EQ(v.transmission.pinion_teeth, 16);
  ASSERT_TRUE(set_parameter(v, "transmission.pinion_teeth", 15.0));
  EXPECT_EQ(v.transmission.pinion_teeth, 15);
  EXPECT_EQ(set_parameter(v, "fork.spring.preload", std::nan("")).error().code, "invalid_parameter");
  EXPECT_EQ(set_parameter(v, "fork.spring.preloud", 1.0).error().code, "unknown_parameter");
}

TEST(api_parameters, nearest_settable_on_a_step_grid) {
  const VehicleDescription v = reference_vehicle();
  const Adjustable* k = find_adjustable(v, "fork.spring.stiffness");  // 10000..40000 step 1000
  ASSERT_NE(k, nullptr);
  EXPECT_DOUBLE_EQ(nearest_settable(*k, 20400.0), 20000.0);
  EXPECT_DOUBLE_EQ(nearest_settable(*k, 20600.0), 21000.0);
  EXPECT_DOUBLE_EQ(nearest_settable(*k, 5000.0), 10000.0);
  EXPECT_DOUBLE_EQ(nearest_settable(*k, 1e9), 40000.0);
  const Adjustable* x = find_adjustable(v, "fork.offset_x");  // 0.020..0.050 step 0.0005
  ASSERT_NE(x, nullptr);
  EXPECT_NEAR(nearest_settable(*x, 0.03456), 0.0345, 1e-12);
  // Continuous: only clamped.
  const Adjustable* p = find_adjustable(v, "fork.spring.preload");
  ASSERT_NE(p, nullptr);
  EXPECT_DOUBLE_EQ(nearest_settable(*p, 123.4), 123.4);
  EXPECT_DOUBLE_EQ(nearest_settable(*p, -5.0), 0.0);
  // A step that does not divide the range: the grid point past max is not settable.
  const Adjustable odd{"fork.spring.preload", 0.0, 10.0, 4.0, {}, ""};
  EXPECT_DOUBLE_EQ(nearest_settable(odd, 10.0), 8.0);
  EXPECT_DOUBLE_EQ(nearest_settable(odd, 5.0), 4.0);
  EXPECT_EQ(find_adjustable(v, "frame.mass"), nullptr);
}

TEST(api_parameters, nearest_settable_in_a_catalogue) {
  const VehicleDescription v = reference_vehicle();
  const Adjustable* t = find_adjustable(v, "transmission.pinion_teeth");  // 14, 15, 16, 17
  ASSERT_NE(t, nullptr);
  EXPECT_DOUBLE_EQ(nearest_settable(*t, 15.4), 15.0);
  EXPECT_DOUBLE_EQ(nearest_settable(*t, 15.6), 16.0);
  EXPECT_DOUBLE_EQ(nearest_settable(*t, 30.0), 17.0);
  EXPECT_DOUBLE_EQ(nearest_settable(*t, 0.0), 14.0);
  const Adjustable springs{"shock.spring.stiffness", 70000.0, 130000.0, 0.0, {80000.0, 95000.0, 110000.0}, ""};
  EXPECT_DOUBLE_EQ(nearest_settable(springs, 100000.0), 95000.0);
  EXPECT_DOUBLE_EQ(nearest_settable(springs, 104000.0), 110000.0);
}

// --- conditions ---------------------------------------------------------------------------------

Error condition_refused(const json& doc, std::string_view prefix = "") {
  auto r = api::condition_from_json(doc, prefix);
  EXPECT_FALSE(r) << "the condition was accepted: " << doc.dump();
  if (r) return Error{};
  EXPECT_EQ(r.error().code, "invalid_condition");
  return r.error();
}

TEST(api_condition_json, reads_fields_and_defaults_and_round_trips) {
  auto c = api::condition_from_json(json::parse(R"({"name": "T1 entry", "speed": 40, "ax": -8, "ay": 3.5,
      "front_brake_share": 0.8})"));
  ASSERT_TRUE(c) << describe(c.error());
  EXPECT_EQ(c->name, "T1 entry");
  EXPECT_DOUBLE_EQ(c->speed, 40.0);
  EXPECT_DOUBLE_EQ(c->ax, -8.0);
  EXPECT_DOUBLE_EQ(c->ay, 3.5);
  EXPECT_DOUBLE_EQ(c->front_brake_share, 0.8);
  EXPECT_DOUBLE_EQ(c->engine_brake_share, 0.0);
  auto again = api::condition_from_json(api::condition_to_json(*c));
  ASSERT_TRUE(again);
  EXPECT_EQ(api::condition_to_json(*again), api::condition_to_json(*c));

  auto minimal = api::condition_from_json(json::parse(R"({"speed": 0})"));
  ASSERT_TRUE(minimal);
  EXPECT_DOUBLE_EQ(minimal->front_brake_share, 0.5);
}

TEST(api_condition_json, refusals_carry_their_pointer) {
  EXPECT_TRUE(has_issue(condition_refused(json::parse(R"({"ax": 1})")), "/speed", "is missing"));
  EXPECT_TRUE(has_issue(condition_refused(json::parse(R"({"speed": 10, "spead": 10})")), "/spead", "not a known field"));
  EXPECT_TRUE(has_issue(condition_refused(json::parse(R"({"speed": "10"})")), "/speed", "must be a number, not a string"));
  EXPECT_TRUE(has_issue(condition_refused(json::parse(R"({"speed": 10, "name": 3})")), "/name", "must be a string"));
  EXPECT_TRUE(has_issue(condition_refused(json::parse(R"({"speed": 0, "ay": 3})")), "/ay", "needs a speed above zero"));
  EXPECT_TRUE(has_issue(condition_refused(json::parse(R"({"speed": -1})")), "/speed", "must not be negative"));
  EXPECT_TRUE(has_issue(condition_refused(json::parse(R"({"speed": 10, "front_brake_share": 1.5})")),
                        "/front_brake_share", "between 0 and 1"));
  EXPECT_TRUE(has_issue(condition_refused(json::parse(R"({"speed": 10, "engine_brake_share": -0.1})")),
                        "/engine_brake_share", "between 0 and 1"));
  EXPECT_TRUE(has_issue(condition_refused(json::array()), "", "must be an object"));
}

TEST(api_condition_json, nested_condition_and_several_problems) {
  const Error e = condition_refused(json::parse(R"({"ax": "fast", "front_brake_shar": 0.5})"), "/conditions/2");
  EXPECT_TRUE(has_issue(e, "/conditions/2/speed", "is missing"));
  EXPECT_TRUE(has_issue(e, "/conditions/2/ax", "must be a number"));
  EXPECT_TRUE(has_issue(e, "/conditions/2/front_brake_shar", "not a known field"));
  EXPECT_EQ(e.issues.size(), 3u) << describe(e);
  const Error both = condition_refused(json::parse(R"({"speed": 0, "ay": 2, "front_brake_share": 2})"));
  EXPECT_TRUE(has_issue(both, "/ay", "speed above zero"));
  EXPECT_TRUE(has_issue(both, "/front_brake_share", "between 0 and 1"));
}

// --- unit-suffixed input ------------------------------------------------------------------------

double parsed(std::string_view text, api::InputKind kind) {
  auto r = api::parse_with_unit(text, kind);
  EXPECT_TRUE(r) << "'" << text << "': " << (r ? "" : r.error().message);
  return r ? *r : std::nan("");
}

TEST(api_units, numbers_with_units_become_si) {
  using api::InputKind;
  EXPECT_NEAR(parsed("216km/h", InputKind::speed), 60.0, 1e-12);
  EXPECT_NEAR(parsed("216 km/h", InputKind::speed), 60.0, 1e-12);
  EXPECT_NEAR(parsed("60m/s", InputKind::speed), 60.0, 1e-12);
  EXPECT_NEAR(parsed("100mph", InputKind::speed), 44.704, 1e-12);
  EXPECT_NEAR(parsed("-0.8g", InputKind::acceleration), -7.84532, 1e-12);
  EXPECT_NEAR(parsed("+1.2g", InputKind::acceleration), 1.2 * 9.80665, 1e-12);
  EXPECT_DOUBLE_EQ(parsed("-8", InputKind::acceleration), -8.0);
  EXPECT_DOUBLE_EQ(parsed("8 m/s2", InputKind::acceleration), 8.0);
  EXPECT_DOUBLE_EQ(parsed("8m/s^2", InputKind::acceleration), 8.0);
  EXPECT_DOUBLE_EQ(parsed("0.75", InputKind::plain), 0.75);
  EXPECT_DOUBLE_EQ(parsed("1e2", InputKind::speed), 100.0);
}

TEST(api_units, bad_units_and_garbage_are_refused) {
  using api::InputKind;
  auto code = [](std::string_view text, InputKind kind) {
    auto r = api::parse_with_unit(text, kind);
    return r ? std::string("accepted ") + std::to_string(*r) : r.error().code;
  };
  EXPECT_EQ(code("8 furlongs", InputKind::speed), "invalid_unit");
  EXPECT_EQ(code("8g", InputKind::speed), "invalid_unit");         // an acceleration unit for a speed
  EXPECT_EQ(code("60km/h", InputKind::acceleration), "invalid_unit");
  EXPECT_EQ(code("0.5g", InputKind::plain), "invalid_unit");
  EXPECT_EQ(code("8 m/s2 more", InputKind::acceleration), "invalid_unit");
  EXPECT_EQ(code("fast", InputKind::speed), "invalid_number");
  EXPECT_EQ(code("", InputKind::speed), "invalid_number");
  EXPECT_EQ(code("km/h", InputKind::speed), "invalid_number");
  EXPECT_EQ(code("nan", InputKind::plain), "invalid_number");
  EXPECT_EQ(code("inf", InputKind::speed), "invalid_number");
  EXPECT_EQ(code("1e400", InputKind::speed), "invalid_number");
  EXPECT_EQ(code("+-8", InputKind::acceleration), "invalid_number");  // one sign only
  EXPECT_EQ(code("++8", InputKind::acceleration), "invalid_number");
  auto r = api::parse_with_unit("8 furlongs", InputKind::speed);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("km/h"), std::string::npos) << "the message lists the units a speed takes";
}

TEST(api_units, display_units) {
  EXPECT_EQ(api::display_unit(Unit::m).symbol, "mm");
  EXPECT_DOUBLE_EQ(api::display_unit(Unit::m).factor, 1000.0);
  EXPECT_NEAR(api::display_unit(Unit::rad).factor * std::numbers::pi, 180.0, 1e-12);
  EXPECT_EQ(api::display_unit(Unit::n_per_m).symbol, "N/mm");
  EXPECT_EQ(api::display_unit_for("front_grip_usage", Unit::none).symbol, "%");
  EXPECT_EQ(api::display_unit_for("front_travel", Unit::m).symbol, "mm");
}

// --- trims as JSON ------------------------------------------------------------------------------

TEST(api_trim_json, static_trim_has_every_quantity) {
  auto model = build_model(reference_vehicle());
  ASSERT_TRUE(model) << describe(model.error());
  Condition c;
  c.name = "static";
  const TrimResult t = solve_trim(*model, c);
  ASSERT_TRUE(t.ok()) << status_code(t.status) << ": " << t.message;
  const json j = api::trim_to_json(t);
  EXPECT_EQ(j["status"], "ok");
  EXPECT_EQ(j["condition"]["name"], "static");
  EXPECT_DOUBLE_EQ(j["condition"]["speed"].get<double>(), 0.0);
  ASSERT_TRUE(j["quantities"].is_object());
  EXPECT_EQ(j["quantities"].size(), static_cast<size_t>(kQuantityCount));
  for (const auto& q : quantity_table()) {
    const std::string name(q.name);
    ASSERT_TRUE(j["quantities"].contains(name)) << name;
    ASSERT_TRUE(j["quantities"][name].is_number()) << name;
    EXPECT_TRUE(std::isfinite(j["quantities"][name].get<double>())) << name;
  }
  // At rest the tyres carry the weight.
  const double weight = model->total_mass * model->gravity;
  EXPECT_NEAR(j["quantities"]["front_load"].get<double>() + j["quantities"]["rear_load"].get<double>(), weight,
              1e-3 * weight);
  EXPECT_TRUE(j["residual"].is_number());
  EXPECT_TRUE(j["flags"].is_array());
  EXPECT_GE(j["iterations"].get<int>(), 0);
}

TEST(api_trim_json, refused_condition_has_status_and_no_quantities) {
  auto model = build_model(reference_vehicle());
  ASSERT_TRUE(model) << describe(model.error());
  Condition c;
  c.speed = 0.0;
  c.ay = 3.0;
  const TrimResult t = solve_trim(*model, c);
  EXPECT_EQ(t.status, TrimStatus::invalid_condition);
  const json j = api::trim_to_json(t);
  EXPECT_EQ(j["status"], "invalid_condition");
  ASSERT_TRUE(j["quantities"].is_object());
  EXPECT_TRUE(j["quantities"].empty());
  EXPECT_NE(j["message"].get<std::string>().find("ay"), std::string::npos) << j["message"];
  EXPECT_DOUBLE_EQ(j["condition"]["ay"].get<double>(), 3.0);
}

}  // namespace
}  // namespace pitlane
