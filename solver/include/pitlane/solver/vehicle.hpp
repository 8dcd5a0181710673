// The vehicle description: plain data in SI units, and the one schema (visit_vehicle) that every
// reader, writer, validator and parameter-path lookup walks, so the field list exists once.
#pragma once

#include <string>
#include <vector>

namespace pitlane {

// A point in the plane of symmetry of the body it belongs to: x forward, z up (m).
struct Point2 {
  double x = 0.0;
  double z = 0.0;
};

// Inertia about the body's centre of mass in its own axes (kg m^2); ixz is the product of inertia
// with the sign convention I = [[ixx, 0, -ixz], [0, iyy, 0], [-ixz, 0, izz]].
struct Inertia {
  double ixx = 0.0;
  double iyy = 0.0;
  double izz = 0.0;
  double ixz = 0.0;
};

struct RigidBody {
  double mass = 0.0;
  Point2 cg;
  Inertia inertia;
};

enum class ProgressiveKind { none, polynomial, piecewise };

// A rate change of a piecewise-linear spring: from `travel` on, the rate is `stiffness`.
struct RateBreak {
  double travel = 0.0;
  double stiffness = 0.0;
};

struct AirSpring {
  bool present = false;
  double pressure = 0.0;  // gauge pressure at full extension, Pa
  double area = 0.0;      // piston area, m^2
  double volume = 0.0;    // gas volume at full extension, m^3
  double exponent = 1.0;  // polytropic exponent (1 isothermal .. 1.4 adiabatic)
};

// Force of a suspension spring as a function of its compression s >= 0 (from full extension):
// F = preload + stiffness*s + progressive(s) + air(s).
struct Spring {
  double stiffness = 0.0;  // N/m
  double preload = 0.0;    // N, compressive
  ProgressiveKind progressive = ProgressiveKind::none;
  std::vector<double> coefficients;  // polynomial: c2, c3, ... in N/m^2, N/m^3, ...
  std::vector<RateBreak> breaks;     // piecewise: rate changes, travels increasing
  AirSpring air;
};

struct BumpStops {
  double top_out_stiffness = 0.0;     // N/m, resists extension beyond full extension
  double bottoming_clearance = 0.0;   // m of travel before the end of stroke where it engages
  double bottoming_stiffness = 0.0;   // N/m, at one clearance of penetration (force grows as pen^2)
};

struct Damper {
  double compression = 0.0;  // N s/m
  double rebound = 0.0;      // N s/m
};

struct SteeringHead {
  Point2 point;       // a point of the steering axis, frame coordinates
  double rake = 0.0;  // angle of the axis from the frame's z, leaning back, rad
};

struct Fork {
  double offset_x = 0.0;  // perpendicular distance of the legs' axis ahead of the steering axis, m
  double offset_z = 0.0;  // axle below the steering-head point along the axis at full extension, m
  double stroke = 0.0;    // m
  Spring spring;          // both legs together
  BumpStops stops;
  Damper damper;
  // Fork sliders, axle, caliper: cg relative to the axle, `along` up the legs, `normal` forward
  // and perpendicular to them; inertia in the fork's axes.
  double unsprung_mass = 0.0;
  double unsprung_cg_along = 0.0;
  double unsprung_cg_normal = 0.0;
  Inertia unsprung_inertia;
};

// The swingarm's own axes: origin at the pivot, parallel to the frame's when the pivot-axle line is
// horizontal; the axle is at (-length, 0).
struct Swingarm {
  double length = 0.0;
  RigidBody body;  // cg in swingarm axes
};

enum class ShockMount { direct, linkage, curve };

struct Shock {
  ShockMount mount = ShockMount::direct;
  double stroke = 0.0;
  double length = 0.0;  // eye-to-eye at full extension (direct, linkage), m
  Spring spring;
  BumpStops stops;
  Damper damper;
  Point2 frame_mount;     // upper eye, frame coordinates (direct, linkage)
  Point2 swingarm_mount;  // lower eye, swingarm axes (direct)
  // curve: shock length = sum c_i * w^i, w the rear wheel travel; c0 is the extended length.
  std::vector<double> curve;
  double curve_axle_z = 0.0;  // rear axle z in frame coordinates at full extension (curve)
};

enum class RockerBody { frame, swingarm };

// Rocker and rod: the rocker pivots on `rocker_on`; the rod joins the rocker to the other body; the
// shock's lower eye is on the rocker. Rocker points in the axes of the body it pivots on, in any one
// position of the rocker; rod mount in the axes of the other body.
struct RearLinkage {
  RockerBody rocker_on = RockerBody::frame;
  Point2 rocker_pivot;
  Point2 rocker_shock_point;
  Point2 rocker_rod_point;
  Point2 rod_mount;
  double rod_length = 0.0;
};

struct Wheel {
  double radius = 0.0;  // to the crown of the tyre, unloaded
  double mass = 0.0;
  double spin_inertia = 0.0;
  double diametral_inertia = 0.0;
};

// Motorcycle magic formula (Pacejka 2002 / Evangelou), no shifts. See tire.hpp for the equations.
struct MagicFormula {
  double fz0 = 0.0;
  double pcx1 = 0.0, pdx1 = 0.0, pdx2 = 0.0;
  double pex1 = 0.0, pex2 = 0.0, pex3 = 0.0, pex4 = 0.0;
  double pkx1 = 0.0, pkx2 = 0.0, pkx3 = 0.0;
  double pcy1 = 0.0, pdy1 = 0.0;
  double pey1 = 0.0, pey2 = 0.0, pey4 = 0.0;
  double pky1 = 0.0, pky2 = 0.0, pky3 = 0.0, pky4 = 0.0, pky5 = 0.0;
  double pcy2 = 0.0, pky6 = 0.0, pky7 = 0.0, pey5 = 0.0;
  double rbx1 = 0.0, rbx2 = 0.0, rcx1 = 0.0;
  double rby1 = 0.0, rby2 = 0.0, rby3 = 0.0, rcy1 = 0.0;
};

struct Tire {
  double crown_radius = 0.0;        // radius of the tyre's cross-section at the crown, m
  double radial_stiffness = 0.0;    // N/m
  double rolling_resistance = 0.0;  // coefficient: resisting force / load
  MagicFormula mf;
};

struct Transmission {
  double pinion_x = 0.0;  // pinion centre, frame coordinates, m
  double pinion_z = 0.0;
  int pinion_teeth = 0;
  int sprocket_teeth = 0;
  double chain_pitch = 0.0;  // m (520 chain: 0.015875)
};

struct Aero {
  double cda = 0.0;  // drag area, m^2
  double cla = 0.0;  // lift area, m^2, lift positive upward
  Point2 center;     // centre of pressure, frame coordinates
  double air_density = 1.2;
};

struct Adjustable {
  std::string path;
  double min = 0.0;
  double max = 0.0;
  double step = 0.0;           // 0: continuous
  std::vector<double> values;  // non-empty: a catalogue of available values
  std::string label;
};

struct VehicleDescription {
  int schema_version = 1;
  std::string name;
  RigidBody frame;  // chassis, engine, tank: cg in frame coordinates
  RigidBody rider;  // rigidly attached to the frame
  SteeringHead steering_head;
  RigidBody front_assembly;  // handlebars, clamps, sprung fork: cg in frame coordinates at zero steer
  Fork fork;
  Swingarm swingarm;
  Shock shock;
  bool has_rear_linkage = false;
  RearLinkage rear_linkage;
  Wheel front_wheel, rear_wheel;
  Tire front_tire, rear_tire;
  Transmission transmission;
  Aero aero;
  std::vector<Adjustable> adjustables;
};

// What a numeric field must satisfy; checked by validate_vehicle, described by the OpenAPI writer.
enum class Check { any, positive, non_negative, unit_interval, angle };

// Units for documentation and for the engineering-unit front ends.
enum class Unit { none, m, kg, kg_m2, n, n_per_m, rad, pa, m2, m3, n_per_m2, n_per_m3, n_s_per_m,
                  n_m, kg_per_m3, one_per_rad, count };

const char* unit_symbol(Unit unit);

// The schema, walked by a visitor V that provides:
//   number(name, double&, Unit, Check), integer(name, int&, Check),
//   text(name, std::string&), section(name, fn), optional_section(name, bool& present, fn),
//   choice(name, int& value, names), numbers(name, std::vector<double>&, Unit),
//   breaks(name, std::vector<RateBreak>&), adjustables(name, std::vector<Adjustable>&)
// `fn` is called with no argument and visits the section's fields.
namespace schema {

template <class V>
void point(V& v, const char* name, Point2& p) {
  v.section(name, [&] {
    v.number("x", p.x, Unit::m, Check::any);
    v.number("z", p.z, Unit::m, Check::any);
  });
}

template <class V>
void inertia(V& v, const char* name, Inertia& i) {
  v.section(name, [&] {
    v.number("ixx", i.ixx, Unit::kg_m2, Check::positive);
    v.number("iyy", i.iyy, Unit::kg_m2, Check::positive);
    v.number("izz", i.izz, Unit::kg_m2, Check::positive);
    v.number("ixz", i.ixz, Unit::kg_m2, Check::any);
  });
}

template <class V>
void body(V& v, const char* name, RigidBody& b) {
  v.section(name, [&] {
    v.number("mass", b.mass, Unit::kg, Check::positive);
    point(v, "cg", b.cg);
    inertia(v, "inertia", b.inertia);
  });
}

template <class V>
void spring(V& v, Spring& s) {
  v.section("spring", [&] {
    v.number("stiffness", s.stiffness, Unit::n_per_m, Check::positive);
    v.number("preload", s.preload, Unit::n, Check::non_negative);
    bool progressive = s.progressive != ProgressiveKind::none;
    v.optional_section("progressive", progressive, [&] {
      int kind = s.progressive == ProgressiveKind::piecewise ? 1 : 0;
      v.choice("type", kind, {"polynomial", "piecewise"});
      s.progressive = kind == 1 ? ProgressiveKind::piecewise : ProgressiveKind::polynomial;
      if (s.progressive == ProgressiveKind::polynomial)
        v.numbers("coefficients", s.coefficients, Unit::none);
      else
        v.breaks("breaks", s.breaks);
    });
    if (!progressive) s.progressive = ProgressiveKind::none;
    v.optional_section("air", s.air.present, [&] {
      v.number("pressure", s.air.pressure, Unit::pa, Check::non_negative);
      v.number("area", s.air.area, Unit::m2, Check::positive);
      v.number("volume", s.air.volume, Unit::m3, Check::positive);
      v.number("exponent", s.air.exponent, Unit::none, Check::positive);
    });
  });
}

template <class V>
void stops(V& v, BumpStops& b) {
  v.section("bump_stops", [&] {
    v.number("top_out_stiffness", b.top_out_stiffness, Unit::n_per_m, Check::positive);
    v.number("bottoming_clearance", b.bottoming_clearance, Unit::m, Check::positive);
    v.number("bottoming_stiffness", b.bottoming_stiffness, Unit::n_per_m, Check::positive);
  });
}

template <class V>
void damper(V& v, Damper& d) {
  v.section("damper", [&] {
    v.number("compression", d.compression, Unit::n_s_per_m, Check::non_negative);
    v.number("rebound", d.rebound, Unit::n_s_per_m, Check::non_negative);
  });
}

template <class V>
void wheel(V& v, const char* name, Wheel& w) {
  v.section(name, [&] {
    v.number("radius", w.radius, Unit::m, Check::positive);
    v.number("mass", w.mass, Unit::kg, Check::positive);
    v.number("spin_inertia", w.spin_inertia, Unit::kg_m2, Check::non_negative);
    v.number("diametral_inertia", w.diametral_inertia, Unit::kg_m2, Check::non_negative);
  });
}

template <class V>
void magic_formula(V& v, MagicFormula& m) {
  v.section("magic_formula", [&] {
    v.number("fz0", m.fz0, Unit::n, Check::positive);
    v.number("pcx1", m.pcx1, Unit::none, Check::positive);
    v.number("pdx1", m.pdx1, Unit::none, Check::positive);
    v.number("pdx2", m.pdx2, Unit::none, Check::any);
    v.number("pex1", m.pex1, Unit::none, Check::any);
    v.number("pex2", m.pex2, Unit::none, Check::any);
    v.number("pex3", m.pex3, Unit::none, Check::any);
    v.number("pex4", m.pex4, Unit::none, Check::any);
    v.number("pkx1", m.pkx1, Unit::none, Check::positive);
    v.number("pkx2", m.pkx2, Unit::none, Check::any);
    v.number("pkx3", m.pkx3, Unit::none, Check::any);
    v.number("pcy1", m.pcy1, Unit::none, Check::positive);
    v.number("pdy1", m.pdy1, Unit::none, Check::positive);
    v.number("pey1", m.pey1, Unit::none, Check::any);
    v.number("pey2", m.pey2, Unit::none, Check::any);
    v.number("pey4", m.pey4, Unit::none, Check::any);
    v.number("pky1", m.pky1, Unit::none, Check::positive);
    v.number("pky2", m.pky2, Unit::none, Check::positive);
    v.number("pky3", m.pky3, Unit::none, Check::positive);
    v.number("pky4", m.pky4, Unit::none, Check::any);
    v.number("pky5", m.pky5, Unit::none, Check::any);
    v.number("pcy2", m.pcy2, Unit::none, Check::positive);
    v.number("pky6", m.pky6, Unit::none, Check::any);
    v.number("pky7", m.pky7, Unit::none, Check::any);
    v.number("pey5", m.pey5, Unit::none, Check::any);
    v.number("rbx1", m.rbx1, Unit::none, Check::non_negative);
    v.number("rbx2", m.rbx2, Unit::none, Check::non_negative);
    v.number("rcx1", m.rcx1, Unit::none, Check::positive);
    v.number("rby1", m.rby1, Unit::none, Check::non_negative);
    v.number("rby2", m.rby2, Unit::none, Check::non_negative);
    v.number("rby3", m.rby3, Unit::none, Check::any);
    v.number("rcy1", m.rcy1, Unit::none, Check::positive);
  });
}

template <class V>
void tire(V& v, const char* name, Tire& t) {
  v.section(name, [&] {
    v.number("crown_radius", t.crown_radius, Unit::m, Check::non_negative);
    v.number("radial_stiffness", t.radial_stiffness, Unit::n_per_m, Check::positive);
    v.number("rolling_resistance", t.rolling_resistance, Unit::none, Check::non_negative);
    magic_formula(v, t.mf);
  });
}

}  // namespace schema

template <class V>
void visit_vehicle(V& v, VehicleDescription& d) {
  using namespace schema;
  v.integer("schema_version", d.schema_version, Check::positive);
  v.text("name", d.name);
  body(v, "frame", d.frame);
  body(v, "rider", d.rider);
  v.section("steering_head", [&] {
    point(v, "point", d.steering_head.point);
    v.number("rake", d.steering_head.rake, Unit::rad, Check::angle);
  });
  body(v, "front_assembly", d.front_assembly);
  v.section("fork", [&] {
    v.number("offset_x", d.fork.offset_x, Unit::m, Check::any);
    v.number("offset_z", d.fork.offset_z, Unit::m, Check::positive);
    v.number("stroke", d.fork.stroke, Unit::m, Check::positive);
    spring(v, d.fork.spring);
    stops(v, d.fork.stops);
    damper(v, d.fork.damper);
    v.section("unsprung", [&] {
      v.number("mass", d.fork.unsprung_mass, Unit::kg, Check::positive);
      v.number("cg_along", d.fork.unsprung_cg_along, Unit::m, Check::any);
      v.number("cg_normal", d.fork.unsprung_cg_normal, Unit::m, Check::any);
      inertia(v, "inertia", d.fork.unsprung_inertia);
    });
  });
  v.section("swingarm", [&] {
    v.number("length", d.swingarm.length, Unit::m, Check::positive);
    v.number("mass", d.swingarm.body.mass, Unit::kg, Check::positive);
    point(v, "cg", d.swingarm.body.cg);
    inertia(v, "inertia", d.swingarm.body.inertia);
  });
  v.section("shock", [&] {
    int mount = static_cast<int>(d.shock.mount);
    v.choice("mount", mount, {"direct", "linkage", "curve"});
    d.shock.mount = static_cast<ShockMount>(mount);
    v.number("stroke", d.shock.stroke, Unit::m, Check::positive);
    if (d.shock.mount != ShockMount::curve) {
      v.number("length", d.shock.length, Unit::m, Check::positive);
      point(v, "frame_mount", d.shock.frame_mount);
    }
    if (d.shock.mount == ShockMount::direct) point(v, "swingarm_mount", d.shock.swingarm_mount);
    if (d.shock.mount == ShockMount::curve) {
      v.numbers("curve", d.shock.curve, Unit::none);
      v.number("curve_axle_z", d.shock.curve_axle_z, Unit::m, Check::any);
    }
    spring(v, d.shock.spring);
    stops(v, d.shock.stops);
    damper(v, d.shock.damper);
  });
  v.optional_section("rear_linkage", d.has_rear_linkage, [&] {
    int on = static_cast<int>(d.rear_linkage.rocker_on);
    v.choice("rocker_on", on, {"frame", "swingarm"});
    d.rear_linkage.rocker_on = static_cast<RockerBody>(on);
    point(v, "rocker_pivot", d.rear_linkage.rocker_pivot);
    point(v, "rocker_shock_point", d.rear_linkage.rocker_shock_point);
    point(v, "rocker_rod_point", d.rear_linkage.rocker_rod_point);
    point(v, "rod_mount", d.rear_linkage.rod_mount);
    v.number("rod_length", d.rear_linkage.rod_length, Unit::m, Check::positive);
  });
  v.section("wheels", [&] {
    wheel(v, "front", d.front_wheel);
    wheel(v, "rear", d.rear_wheel);
  });
  v.section("tires", [&] {
    tire(v, "front", d.front_tire);
    tire(v, "rear", d.rear_tire);
  });
  v.section("transmission", [&] {
    v.number("pinion_x", d.transmission.pinion_x, Unit::m, Check::any);
    v.number("pinion_z", d.transmission.pinion_z, Unit::m, Check::any);
    v.integer("pinion_teeth", d.transmission.pinion_teeth, Check::positive);
    v.integer("sprocket_teeth", d.transmission.sprocket_teeth, Check::positive);
    v.number("chain_pitch", d.transmission.chain_pitch, Unit::m, Check::positive);
  });
  v.section("aero", [&] {
    v.number("cda", d.aero.cda, Unit::m2, Check::non_negative);
    v.number("cla", d.aero.cla, Unit::m2, Check::any);
    point(v, "center", d.aero.center);
    v.number("air_density", d.aero.air_density, Unit::kg_per_m3, Check::positive);
  });
  v.adjustables("adjustables", d.adjustables);
}

}  // namespace pitlane
