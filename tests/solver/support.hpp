// Shared helpers of the solver tests: the reference bike and the idealised variants the closed forms need.
#pragma once

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <sstream>

#include "pitlane/api/codec.hpp"
#include "pitlane/solver/model.hpp"
#include "pitlane/solver/simulate.hpp"
#include "pitlane/solver/trim.hpp"

namespace pitlane::test {

// A vehicle of data/vehicles/ by its file name.
inline VehicleDescription vehicle_file(const std::string& name) {
  std::ifstream in(std::string(PITLANE_DATA_DIR) + "/vehicles/" + name);
  std::stringstream s;
  s << in.rdbuf();
  auto doc = api::parse_json(s.str());
  EXPECT_TRUE(doc.has_value());
  auto v = api::vehicle_from_json(*doc);
  EXPECT_TRUE(v.has_value()) << (v ? "" : v.error().message);
  return *v;
}

inline VehicleDescription reference_vehicle() { return vehicle_file("reference-sport.json"); }

inline Model model_of(const VehicleDescription& v) {
  auto m = build_model(v);
  EXPECT_TRUE(m.has_value()) << (m ? "" : m.error().message + (m.error().issues.empty() ? "" : ": " + m.error().issues[0].path + " " + m.error().issues[0].message));
  return *m;
}

// How closely two converged trims of the same condition (a warm start and a cold one, say) must
// agree in quantity i: 1e-7 of its size, but for forces and torques of the size of the weight
// (1 m lever), not of their own: Newton stops on a residual scaled by the loads, so a small force
// (a -16 N rolling resistance) is as exact in newtons as a large one, not in relative terms.
inline double agreement(const Model& m, int i, double value) {
  const double weight = m.total_mass * 9.81;
  const Unit u = quantity_table()[static_cast<size_t>(i)].unit;
  const double scale = (u == Unit::n || u == Unit::n_m) ? weight : 1.0;
  return 1e-7 * std::max({1.0, std::abs(value), scale});
}

// No aerodynamics, no rolling resistance, no wheel spin inertia: the assumptions of the textbook forms.
inline VehicleDescription ideal(VehicleDescription v) {
  v.aero.cda = 0.0;
  v.aero.cla = 0.0;
  v.front_tire.rolling_resistance = 0.0;
  v.rear_tire.rolling_resistance = 0.0;
  v.front_wheel.spin_inertia = 0.0;
  v.rear_wheel.spin_inertia = 0.0;
  return v;
}

// Springs and tyres a thousand times stiffer: the geometry barely moves under load.
inline VehicleDescription rigid(VehicleDescription v) {
  v.fork.spring.stiffness *= 1000.0;
  v.fork.spring.air.present = false;
  v.shock.spring.stiffness *= 1000.0;
  v.front_tire.radial_stiffness *= 1000.0;
  v.rear_tire.radial_stiffness *= 1000.0;
  v.adjustables.clear();  // the pit-lane ranges do not hold such springs
  return v;
}

// A vehicle with every optional coordinate, at the published values of
// data/vehicles/reference-sport-compliant.json (docs/model.md, "Structural compliance and the rider's
// body", cites each): a fork that bends, a frame that twists at the head (telescopic forks only, about
// the vehicle's own head point), a swingarm that twists, the rider's upper body leaning and yawing on
// spring-dampers.
inline VehicleDescription with_compliance(VehicleDescription v) {
  const VehicleDescription cited = vehicle_file("reference-sport-compliant.json");
  v.has_compliance = true;
  v.compliance.has_fork_bending = true;
  v.compliance.fork_bending = cited.compliance.fork_bending;
  v.compliance.fork_bending_height = cited.compliance.fork_bending_height;
  if (v.front_type == FrontType::telescopic) {
    v.compliance.has_head_torsion = true;
    v.compliance.head_torsion = cited.compliance.head_torsion;
    v.compliance.head_torsion_point = v.steering_head.point;
  }
  v.compliance.has_swingarm_torsion = true;
  v.compliance.swingarm_torsion = cited.compliance.swingarm_torsion;
  v.has_rider_body = true;
  v.rider_body = cited.rider_body;
  return v;
}

// The vehicle with the coordinates `parts` (RigidPart bits) declared rigid (idealisation.rigid).
inline VehicleDescription with_rigid(VehicleDescription v, unsigned parts) {
  v.has_idealisation = true;
  v.idealisation.rigid = parts;
  return v;
}

inline Condition condition(double speed, double ax, double ay, double front_share = 0.7, double engine_share = 0.0) {
  Condition c;
  c.speed = speed;
  c.ax = ax;
  c.ay = ay;
  c.front_brake_share = front_share;
  c.engine_brake_share = engine_share;
  return c;
}

inline TrimResult solved(const Model& m, const Condition& c, const TrimOptions& options = {}) {
  TrimResult t = solve_trim(m, c, options);
  EXPECT_TRUE(t.ok()) << "speed " << c.speed << " ax " << c.ax << " ay " << c.ay << ": " << t.message;
  return t;
}

inline double total_weight(const Model& m) { return m.total_mass * m.gravity; }

// Straight braking from 50 to 25 m/s at 6 m/s^2 (front share 0.7) after 0.5 s at constant speed,
// 5 s in all: the manoeuvre whose state settles on the trims it passes (simulate and variants tests).
inline Manoeuvre braking_50_to_25() {
  Manoeuvre mv;
  mv.initial = condition(50.0, 0.0, 0.0, 0.7, 0.0);
  mv.duration = 5.0;
  LongitudinalPhase hold;
  hold.duration = 0.5;
  LongitudinalPhase brake;
  brake.acceleration = -6.0;
  brake.until_speed = 25.0;
  brake.front_brake_share = 0.7;
  mv.longitudinal = {hold, brake};
  return mv;
}

}  // namespace pitlane::test
