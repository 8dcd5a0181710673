// Validation of a vehicle description, the parameter-path registry, setups, and building the Model.
#include "pitlane/solver/model.hpp"

#include <algorithm>
#include <cmath>
#include <functional>
#include <numbers>
#include <sstream>

#include "model_build.hpp"
#include "path_walker.hpp"
#include "front_suspension.hpp"
#include "rear_suspension.hpp"
#include "suspension.hpp"

namespace pitlane {

const char* unit_symbol(Unit unit) {
  switch (unit) {
    case Unit::none: return "1";
    case Unit::m: return "m";
    case Unit::kg: return "kg";
    case Unit::kg_m2: return "kg m^2";
    case Unit::n: return "N";
    case Unit::n_per_m: return "N/m";
    case Unit::rad: return "rad";
    case Unit::pa: return "Pa";
    case Unit::m2: return "m^2";
    case Unit::m3: return "m^3";
    case Unit::n_per_m2: return "N/m^2";
    case Unit::n_per_m3: return "N/m^3";
    case Unit::n_s_per_m: return "N s/m";
    case Unit::n_m: return "N m";
    case Unit::kg_per_m3: return "kg/m^3";
    case Unit::one_per_rad: return "1/rad";
    case Unit::n_m_s_per_rad: return "N m s/rad";
    case Unit::m_per_s2: return "m/s^2";
    case Unit::m_per_s: return "m/s";
    case Unit::n_m_per_rad: return "N m/rad";
    case Unit::count: return "count";
  }
  return "1";
}

namespace {

std::string fmt_num(double v) {
  std::ostringstream s;
  s.precision(6);
  s << v;
  return s.str();
}

using Walker = pitlane::PathWalker<double>;

struct ParamRef {
  double* number = nullptr;
  int* integer = nullptr;
  Unit unit = Unit::none;
  Check check = Check::any;
};

std::map<std::string, ParamRef> registry(VehicleDescription& v) {
  std::map<std::string, ParamRef> out;
  Walker w;
  w.on_number = [&](const std::string& p, double& x, Unit u, Check c) { out[p] = ParamRef{&x, nullptr, u, c}; };
  w.on_integer = [&](const std::string& p, int& x, Check c) {
    if (p != "schema_version") out[p] = ParamRef{nullptr, &x, Unit::count, c};
  };
  visit_vehicle(w, v);
  return out;
}

// One parameter by path (a number or an integer such as a teeth count; not list elements), found
// without walking every field: what get_parameter, set_parameter and the adjustables check need.
ParamRef lookup(VehicleDescription& v, const std::string& path) {
  if (path == "schema_version") return {};
  pitlane::FieldFinder<double> f(path, false);
  visit_vehicle(f, v);
  return ParamRef{f.found_number, f.found_integer, Unit::none, Check::any};
}

const char* check_text(Check c) {
  switch (c) {
    case Check::positive: return "must be greater than zero";
    case Check::non_negative: return "must not be negative";
    case Check::unit_interval: return "must be between 0 and 1";
    case Check::angle: return "must be an angle in radians between -pi and pi";
    case Check::any: return "";
  }
  return "";
}

bool passes(Check c, double v) {
  switch (c) {
    case Check::positive: return v > 0.0;
    case Check::non_negative: return v >= 0.0;
    case Check::unit_interval: return v >= 0.0 && v <= 1.0;
    case Check::angle: return std::abs(v) <= std::numbers::pi;
    case Check::any: return true;
  }
  return true;
}

void check_inertia(const Inertia& i, const std::string& path, std::vector<Issue>& issues) {
  if (!(i.ixx > 0 && i.iyy > 0 && i.izz > 0)) return;  // reported field by field
  if (i.ixx * i.izz - i.ixz * i.ixz <= 0.0) {
    issues.push_back({path, "inertia is not positive definite: ixx*izz must exceed ixz^2 (ixx " + fmt_num(i.ixx) +
                                ", izz " + fmt_num(i.izz) + ", ixz " + fmt_num(i.ixz) + " kg m^2)"});
    return;
  }
  // Principal moments of a real body satisfy the triangle inequality.
  const double mean = 0.5 * (i.ixx + i.izz);
  const double rad = std::sqrt(0.25 * (i.ixx - i.izz) * (i.ixx - i.izz) + i.ixz * i.ixz);
  const double a = mean + rad, b = mean - rad, c = i.iyy;
  const double tol = 1e-9 * (a + b + c);
  if (a > b + c + tol || b > a + c + tol || c > a + b + tol)
    issues.push_back({path, "inertia is not that of a real body: each principal moment must not exceed the sum of "
                            "the other two (principal " + fmt_num(a) + ", " + fmt_num(b) + ", " + fmt_num(c) +
                                " kg m^2)"});
}

Model basic_model(const VehicleDescription& v) {
  Model m;
  m.description = v;
  derive(m);
  return m;
}

// Solves the rear geometry for the swingarm angle at full extension and checks that the linkage
// closes over the whole shock stroke. Adds issues on failure.
void rear_setup(Model& m, std::vector<Issue>& issues, double hint = std::nan("")) {
  const VehicleDescription& v = m.description;
  const Shock& sh = v.shock;
  if (sh.mount == ShockMount::curve) {
    const double z = sh.curve_axle_z / v.swingarm.length;
    if (std::abs(z) >= 1.0) {
      issues.push_back({"shock.curve_axle_z", "rear axle height " + fmt_num(sh.curve_axle_z) +
                                                  " m cannot be reached by a swingarm of length " +
                                                  fmt_num(v.swingarm.length) + " m"});
      return;
    }
    m.swingarm_angle_extended = std::asin(z);
    m.shock_length_extended = sh.curve.empty() ? 0.0 : sh.curve[0];
    return;
  }
  m.shock_length_extended = sh.length;
  if (sh.mount == ShockMount::linkage) {
    const RearLinkage& lk = v.rear_linkage;
    const double dx = lk.rocker_rod_point.x - lk.rocker_pivot.x, dz = lk.rocker_rod_point.z - lk.rocker_pivot.z;
    m.rocker_rod_radius = std::hypot(dx, dz);
    // Branch: the side of the line pivot -> rod's other end (swingarm horizontal) the rod point is on.
    double kx = lk.rocker_pivot.x, kz = lk.rocker_pivot.z, px = lk.rod_mount.x, pz = lk.rod_mount.z;
    const double ux = px - kx, uz = pz - kz;
    const double side = -uz * dx + ux * dz;
    m.linkage_branch = side >= 0.0 ? 1.0 : -1.0;
    if (m.rocker_rod_radius <= 0.0) {
      issues.push_back({"rear_linkage.rocker_rod_point", "the rocker's rod point coincides with its pivot"});
      return;
    }
  }
  auto length_at = [&](double th, bool& ok) {
    const auto g = suspension::rear_geometry(m, th);
    ok = g.ok && std::isfinite(g.shock_length);
    return g.shock_length;
  };
  // Newton on L(theta) = target from a start, with the analytic dL/dtheta; NaN when it fails.
  auto newton_root = [&](double th, double target) {
    for (int k = 0; k < 30; ++k) {
      const auto g = suspension::rear_geometry(m, th);
      if (!g.ok || !std::isfinite(g.shock_length) || !(g.dlength_dangle < 0.0)) return std::nan("");
      const double f = g.shock_length - target;
      if (std::abs(f) < 1e-13) return th;
      th -= std::clamp(f / g.dlength_dangle, -0.1, 0.1);
    }
    return std::nan("");
  };
  double best = std::isfinite(hint) ? newton_root(hint, sh.length) : std::nan("");
  if (std::isnan(best)) {
    // Scan the swingarm angle for the full-extension root of L(theta) = extended length, with the
    // shock shortening as the axle rises (dL/dtheta < 0); the root nearest horizontal.
    const int n = 400;
    const double lo = -1.2, hi = 1.2;
    double prev_th = lo;
    bool prev_ok = false;
    double prev_f = 0.0;
    for (int i = 0; i <= n; ++i) {
      const double th = lo + (hi - lo) * i / n;
      bool ok = false;
      const double f = length_at(th, ok) - sh.length;
      if (ok && prev_ok && prev_f > 0.0 && f <= 0.0) {
        const double root = newton_root(0.5 * (prev_th + th), sh.length);
        if (std::isfinite(root) && (std::isnan(best) || std::abs(root) < std::abs(best))) best = root;
      }
      prev_th = th;
      prev_ok = ok;
      prev_f = f;
    }
  }
  const std::string where = sh.mount == ShockMount::direct ? "shock.length" : "rear_linkage.rod_length";
  if (std::isnan(best)) {
    issues.push_back({where, "the rear suspension cannot reach full extension: no swingarm position gives a shock "
                             "length of " + fmt_num(sh.length) + " m that shortens as the wheel rises"});
    return;
  }
  m.swingarm_angle_extended = best;
  // The whole stroke must be reachable: the angle where it is used up, and the linkage closing at
  // every sample between.
  const auto g0 = suspension::rear_geometry(m, best);
  double full = newton_root(best - sh.stroke / g0.dlength_dangle, sh.length - sh.stroke);
  bool ok = true;
  if (!(std::isfinite(full) && full > best)) {
    // Newton did not get there: march up in small steps until the stroke is used or the linkage locks.
    full = best;
    for (int i = 0; i < 1200; ++i) {
      full += 0.001;
      const double len = length_at(full, ok);
      if (!ok || sh.length - len >= sh.stroke) break;
    }
  }
  for (int i = 1; ok && i <= 32; ++i) length_at(best + (full - best) * i / 32.0, ok);
  if (ok) ok = sh.length - length_at(full, ok) >= sh.stroke - 1e-9;
  if (!ok) {
    issues.push_back({where, "the linkage locks before the shock has used its stroke of " + fmt_num(sh.stroke) + " m"});
    return;
  }
  // A paralever's four-bar must close, away from its dead points, from full extension to the end
  // of the shock's stroke.
  if (v.rear_type == RearType::paralever) {
    for (int i = 0; i <= 40; ++i) {
      const double th = best + (full - best) * i / 40.0;
      const auto k = susp::paralever_kinematics(m, th);
      if (!k.closes || std::abs(k.conditioning) < 0.05) {
        issues.push_back({"paralever.torque_arm_frame_mount",
                          "the paralever's torque arm (" + fmt_num(m.torque_arm_length) + " m) " +
                              (k.closes ? "lines up with the housing's lever" : "cannot reach the housing") +
                              " at a swingarm angle of " + fmt_num(th) + " rad: the four-bar does not close over the rear travel"});
        return;
      }
    }
  }
}

// The front linkage must close, well conditioned, over the whole stroke, and compress its element
// as the travel grows (a telelever's A-arm and shock, a duolever's four-bar and shock; a fork has
// nothing to close).
void duolever_setup(const Model& m, std::vector<Issue>& issues) {
  const VehicleDescription& v = m.description;
  const Duolever& dl = v.duolever;
  const double l0x = m.head.x - dl.lower_joint * m.steer_axis.x;
  if (l0x - dl.lower_arm_pivot.x <= 0.05 * m.duolever_lower_arm) {
    issues.push_back({"duolever.lower_arm_pivot", "the lower arm must reach forward from its pivot on the frame to the lower ball joint (" +
                                                      fmt_num(l0x) + " m forward at full extension), so that the travel raises the joint"});
    return;
  }
  const int n = 60;
  for (int i = 0; i <= n; ++i) {
    const double s = v.fork.stroke * i / n;
    const auto fk = susp::duolever_kinematics(m, 0.0, s);
    if (!fk.closes || std::abs(fk.conditioning) < 0.05) {
      issues.push_back({"duolever.upper_arm_pivot",
                        "the duolever's upper arm (" + fmt_num(m.duolever_upper_arm) + " m from its pivot to the upper ball joint) " +
                            (fk.closes ? "lines up with the upright" : "cannot reach the upright") + " at a lower-joint travel of " +
                            fmt_num(s) + " m: the four-bar (frame, arms, upright) does not close over the stroke"});
      return;
    }
    const la::Vec3<double> rise = fk.va_s + la::cross(fk.wa_s, fk.axle - fk.pivot);
    if (rise.z <= 0.0) {
      issues.push_back({"duolever.lower_arm_pivot", "the duolever's front axle would move down as the arms rise (at a lower-joint travel of " +
                                                        fmt_num(s) + " m): the arms must lift the upright with the travel"});
      return;
    }
    if (fk.element_ratio <= 0.0) {
      issues.push_back({"duolever.shock_arm_mount",
                        "the duolever's shock would extend as the lower arm rises (at a lower-joint travel of " + fmt_num(s) +
                            " m): its mounts must make it shorten with the travel"});
      return;
    }
    if (i == n && fk.element_travel > dl.shock_stroke)
      issues.push_back({"duolever.shock_stroke", "the stroke (" + fmt_num(v.fork.stroke) + " m of lower-joint travel) compresses the shock by " +
                                                     fmt_num(fk.element_travel) + " m, more than its stroke (" +
                                                     fmt_num(dl.shock_stroke) + " m)"});
  }
}

void front_setup(const Model& m, std::vector<Issue>& issues) {
  const VehicleDescription& v = m.description;
  if (v.front_type == FrontType::duolever) {
    duolever_setup(m, issues);
    return;
  }
  if (v.front_type != FrontType::telelever) return;
  const Telelever& tl = v.telelever;
  if (tl.lower_joint <= v.fork.stroke) {
    issues.push_back({"telelever.lower_joint", "the lower ball joint (" + fmt_num(tl.lower_joint) +
                                                   " m below the head along the axis) must lie further down than the fork stroke (" +
                                                   fmt_num(v.fork.stroke) + " m)"});
    return;
  }
  const int n = 60;
  for (int i = 0; i <= n; ++i) {
    const double s = v.fork.stroke * i / n;
    const auto fk = susp::telelever_kinematics(m, 0.0, s);
    if (!fk.closes || std::abs(fk.conditioning) < 0.05) {
      issues.push_back({"telelever.arm_pivot",
                        "the telelever's A-arm (" + fmt_num(m.telelever_arm_length) + " m from the pivot to the lower ball joint) " +
                            (fk.closes ? "lines up with the steering axis" : "cannot reach the lower ball joint") +
                            " at a slider travel of " + fmt_num(s) + " m: the linkage does not close over the fork stroke"});
      return;
    }
    if (fk.element_ratio <= 0.0) {
      issues.push_back({"telelever.shock_arm_mount",
                        "the telelever's shock would extend as the sliders compress (at a slider travel of " + fmt_num(s) +
                            " m): its mounts must make it shorten with the travel"});
      return;
    }
    if (i == n && fk.element_travel > tl.shock_stroke)
      issues.push_back({"telelever.shock_stroke", "the fork stroke (" + fmt_num(v.fork.stroke) + " m) compresses the shock by " +
                                                      fmt_num(fk.element_travel) + " m, more than its stroke (" +
                                                      fmt_num(tl.shock_stroke) + " m)"});
  }
}

void check_spring(const Spring& s, double stroke, const std::string& path, std::vector<Issue>& issues) {
  if (s.progressive == ProgressiveKind::piecewise) {
    double prev = 0.0;
    for (size_t i = 0; i < s.breaks.size(); ++i) {
      const auto& b = s.breaks[i];
      const std::string p = path + ".progressive.breaks." + std::to_string(i);
      if (!std::isfinite(b.travel) || b.travel <= prev || b.travel >= stroke)
        issues.push_back({p + ".travel", "rate changes must come at increasing travels inside the stroke (0 to " +
                                             fmt_num(stroke) + " m)"});
      if (!std::isfinite(b.stiffness) || b.stiffness <= 0.0)
        issues.push_back({p + ".stiffness", "must be greater than zero"});
      prev = b.travel;
    }
    if (s.breaks.empty()) issues.push_back({path + ".progressive.breaks", "a piecewise spring needs at least one rate change"});
  }
  if (s.progressive == ProgressiveKind::polynomial && s.coefficients.empty())
    issues.push_back({path + ".progressive.coefficients", "a polynomial spring needs at least one coefficient"});
  if (s.air.present && s.air.area > 0.0 && s.air.volume > 0.0 && s.air.volume / s.air.area <= stroke)
    issues.push_back({path + ".air.volume", "the air volume is used up before the end of the stroke (volume/area " +
                                                fmt_num(s.air.volume / s.air.area) + " m, stroke " + fmt_num(stroke) +
                                                " m)"});
  // The spring must stiffen or hold: a force that falls with travel has no unique equilibrium.
  for (int i = 0; i <= 20; ++i) {
    const double x = stroke * i / 20.0, e = 1e-6;
    const double k = (suspension::spring_force(s, x + e) - suspension::spring_force(s, x - e)) / (2 * e);
    if (!(k > 0.0)) {
      issues.push_back({path, "the spring force must grow with travel over the whole stroke; it falls at " +
                                  fmt_num(x) + " m"});
      break;
    }
  }
}

}  // namespace

std::vector<Issue> validate_fields(const VehicleDescription& vehicle) {
  VehicleDescription v = vehicle;
  std::vector<Issue> issues;
  Walker w;
  w.on_number = [&](const std::string& p, double& x, Unit, Check c) {
    if (!std::isfinite(x))
      issues.push_back({p, "must be a finite number"});
    else if (!passes(c, x))
      issues.push_back({p, std::string(check_text(c)) + " (got " + fmt_num(x) + ")"});
  };
  w.on_integer = [&](const std::string& p, int& x, Check c) {
    if (!passes(c, x)) issues.push_back({p, std::string(check_text(c)) + " (got " + std::to_string(x) + ")"});
  };
  w.on_numbers = [&](const std::string& p, std::vector<double>& xs) {
    for (size_t i = 0; i < xs.size(); ++i)
      if (!std::isfinite(xs[i])) issues.push_back({p + "." + std::to_string(i), "must be a finite number"});
  };
  visit_vehicle(w, v);
  return issues;
}

std::vector<Issue> validate_vehicle(const VehicleDescription& vehicle) {
  std::vector<Issue> issues = validate_fields(vehicle);
  if (!issues.empty()) return issues;  // the cross checks below assume finite, in-range values
  const VehicleDescription& v = vehicle;

  if (v.schema_version != 1)
    issues.push_back({"schema_version", "this pitlane reads vehicle schema version 1 (got " +
                                            std::to_string(v.schema_version) + ")"});
  // A part the idealisation declares massless has no mass or inertia (its fields let 0 through).
  auto massless = [&](MasslessPart part, const char* path, double mass, const Inertia& i) {
    if (!(v.has_idealisation && (v.idealisation.massless & part))) return;
    const std::string p(path);
    if (mass != 0.0) issues.push_back({p + ".mass", "must be 0: the idealisation declares this part massless"});
    if (i.ixx != 0.0 || i.iyy != 0.0 || i.izz != 0.0 || i.ixz != 0.0)
      issues.push_back({p + ".inertia", "must be 0: the idealisation declares this part massless"});
  };
  massless(massless_rider, "rider", v.rider.mass, v.rider.inertia);
  massless(massless_fork_unsprung, "fork.unsprung", v.fork.unsprung_mass, v.fork.unsprung_inertia);
  massless(massless_swingarm, "swingarm", v.swingarm.body.mass, v.swingarm.body.inertia);
  // The constrained equations (rigid rolling tyres, idealised.hpp) hold both suspensions at full
  // extension and have no optional coordinate; the rigid declarations of the general equations of
  // motion (the "rigid" list) go with any other part of the vehicle.
  if (v.has_idealisation && v.idealisation.tires == TireModel::rigid_rolling) {
    const unsigned rigid = rigid_parts(v);
    for (const auto& [bit, name] : {std::pair{rigid_front_suspension, "front_suspension"}, std::pair{rigid_rear_suspension, "rear_suspension"}})
      if (!(rigid & bit))
        issues.push_back({"idealisation.rigid", std::string("must name ") + name +
                                                    " (or give suspensions \"rigid\"): rigid rolling tyres are modelled "
                                                    "with both suspensions rigid only"});
    // The rolling constraints set the front spin; the constrained equations hold the rear's.
    if (rigid & (rigid_front_wheel_spin | rigid_rear_wheel_spin))
      issues.push_back({"idealisation.rigid", "with rigid rolling tyres the wheels' spins follow the rolling constraints: "
                                              "do not name front_wheel_spin or rear_wheel_spin"});
  }
  // The structure's compliance and the rider's upper body (equations of motion).
  if (v.has_idealisation && (v.idealisation.tires != TireModel::compliant || v.idealisation.massless != 0)) {
    if (v.has_compliance)
      issues.push_back({"compliance", "an idealised vehicle's structure is rigid: remove the compliance section"});
    if (v.has_rider_body)
      issues.push_back({"rider_upper_body", "an idealised vehicle's rider is rigid: remove the rider_upper_body section"});
  }
  if (v.has_compliance && v.compliance.has_head_torsion && v.front_type != FrontType::telescopic)
    issues.push_back({"compliance.head_torsion", "frame torsion at the steering head is modelled for a telescopic fork only "
                                                 "(a telelever's arm is pivoted on the frame, behind the twist)"});
  if (v.has_rider_body) {
    const RiderBody& rb = v.rider_body;
    if (!(rb.body.mass < v.rider.mass)) {
      issues.push_back({"rider_upper_body.mass", "the upper body is a part of the rider: its mass (" + fmt_num(rb.body.mass) +
                                                     " kg) must be below the rider's (" + fmt_num(v.rider.mass) + " kg)"});
    } else {
      // What stays on the frame (frame and rider less the upper body) must be a body: positive inertia.
      const BodyData rest = remainder(combine<double>({body_data(v.frame), body_data(v.rider)}), body_data(rb.body));
      const auto& i = rest.inertia;  // the plane of symmetry's: only xz couples
      if (!(i[0][0] > 0.0 && i[1][1] > 0.0 && i[2][2] > 0.0 && i[0][0] * i[2][2] - i[0][2] * i[2][0] > 0.0))
        issues.push_back({"rider_upper_body.inertia",
                          "the upper body's inertia (about the frame and rider's centre of mass) exceeds the rider's and "
                          "frame's: what stays on the frame would have a negative inertia"});
    }
  }
  check_inertia(v.frame.inertia, "frame.inertia", issues);
  check_inertia(v.rider.inertia, "rider.inertia", issues);
  check_inertia(v.front_assembly.inertia, "front_assembly.inertia", issues);
  check_inertia(v.fork.unsprung_inertia, "fork.unsprung.inertia", issues);
  check_inertia(v.swingarm.body.inertia, "swingarm.inertia", issues);
  auto wheel_inertia = [&](const Wheel& wh, const char* path) {
    if (wh.spin_inertia > 2.0 * wh.diametral_inertia + 1e-12)
      issues.push_back({std::string(path) + ".spin_inertia",
                        "a wheel's spin inertia cannot exceed twice its diametral inertia (spin " +
                            fmt_num(wh.spin_inertia) + ", diametral " + fmt_num(wh.diametral_inertia) + " kg m^2)"});
  };
  wheel_inertia(v.front_wheel, "wheels.front");
  wheel_inertia(v.rear_wheel, "wheels.rear");
  auto crown = [&](const Tire& t, const Wheel& wh, const char* path) {
    if (t.crown_radius >= wh.radius)
      issues.push_back({std::string(path) + ".crown_radius", "the crown radius (" + fmt_num(t.crown_radius) +
                                                               " m) must be smaller than the wheel radius (" +
                                                               fmt_num(wh.radius) + " m)"});
  };
  crown(v.front_tire, v.front_wheel, "tires.front");
  crown(v.rear_tire, v.rear_wheel, "tires.rear");
  if (v.steering_head.rake <= 0.0 || v.steering_head.rake >= 1.2)
    issues.push_back({"steering_head.rake", "rake must be between 0 and 1.2 rad (about 69 deg); got " +
                                                fmt_num(v.steering_head.rake)});
  if (v.fork.stroke >= v.fork.offset_z)
    issues.push_back({"fork.stroke", "the fork stroke (" + fmt_num(v.fork.stroke) +
                                         " m) would lift the axle above the steering head (offset_z " +
                                         fmt_num(v.fork.offset_z) + " m)"});
  auto stops = [&](const BumpStops& s, double stroke, const std::string& path) {
    if (s.bottoming_clearance >= stroke)
      issues.push_back({path + ".bump_stops.bottoming_clearance",
                        "the bottoming stop must engage inside the stroke (clearance " +
                            fmt_num(s.bottoming_clearance) + " m, stroke " + fmt_num(stroke) + " m)"});
  };
  auto damper_curve = [&](const Damper& d, const std::string& path) {
    if (!d.has_curve) return;
    const auto& vs = d.curve_velocities;
    const auto& fs = d.curve_forces;
    if (vs.size() != fs.size() || vs.size() < 2) {
      issues.push_back({path + ".curve", "a damper curve needs as many forces as velocities, at least two (got " +
                                             std::to_string(vs.size()) + " and " + std::to_string(fs.size()) + ")"});
      return;
    }
    for (size_t i = 0; i < vs.size(); ++i) {
      if (i > 0 && !(vs[i] > vs[i - 1]))
        issues.push_back({path + ".curve.velocities", "the velocities must increase (" + fmt_num(vs[i - 1]) + " then " +
                                                           fmt_num(vs[i]) + " m/s)"});
      if (fs[i] * vs[i] < 0.0 || (vs[i] == 0.0 && fs[i] != 0.0))
        issues.push_back({path + ".curve.forces", "a damper resists its motion: at " + fmt_num(vs[i]) +
                                                       " m/s the force must have the velocity's sign (got " +
                                                       fmt_num(fs[i]) + " N)"});
    }
  };
  damper_curve(v.fork.damper, "fork.damper");
  damper_curve(v.shock.damper, "shock.damper");
  // A telelever's or a duolever's spring, stops and damper (the fork section's) are its shock's.
  const double front_element_stroke = v.front_type == FrontType::telelever  ? v.telelever.shock_stroke
                                      : v.front_type == FrontType::duolever ? v.duolever.shock_stroke
                                                                            : v.fork.stroke;
  stops(v.fork.stops, front_element_stroke, "fork");
  stops(v.shock.stops, v.shock.stroke, "shock");
  check_spring(v.fork.spring, front_element_stroke, "fork.spring", issues);
  check_spring(v.shock.spring, v.shock.stroke, "shock.spring", issues);
  if (v.shock.mount != ShockMount::curve && v.shock.stroke >= v.shock.length)
    issues.push_back({"shock.stroke", "the shock stroke (" + fmt_num(v.shock.stroke) +
                                          " m) must be shorter than its length (" + fmt_num(v.shock.length) + " m)"});
  if (v.shock.mount == ShockMount::linkage && !v.has_rear_linkage)
    issues.push_back({"rear_linkage", "a shock mounted through a linkage needs the rear_linkage section"});
  if (v.shock.mount == ShockMount::curve) {
    if (v.shock.curve.size() < 2) {
      issues.push_back({"shock.curve", "the curve needs at least the extended length and a slope (two coefficients)"});
    } else {
      if (v.shock.curve[0] <= v.shock.stroke)
        issues.push_back({"shock.curve.0", "the extended shock length must exceed its stroke"});
      if (v.shock.curve[1] >= 0.0)
        issues.push_back({"shock.curve.1", "the shock must shorten as the wheel rises (negative slope)"});
    }
  }
  if (v.transmission.pinion_teeth < 8 || v.transmission.sprocket_teeth < 8)
    issues.push_back({"transmission", "pinion and sprocket need at least 8 teeth"});
  for (size_t i = 0; i < v.adjustables.size(); ++i) {
    const Adjustable& a = v.adjustables[i];
    const std::string p = "adjustables." + std::to_string(i);
    const auto value = get_parameter(v, a.path);
    if (!value) {
      issues.push_back({p + ".path", "'" + a.path + "' is not a numeric parameter of this vehicle"});
      continue;
    }
    if (!std::isfinite(a.min) || !std::isfinite(a.max) || a.min >= a.max)
      issues.push_back({p, "min must be smaller than max"});
    else if (*value < a.min - 1e-12 * std::abs(a.min) || *value > a.max + 1e-12 * std::abs(a.max))
      issues.push_back({p, "the vehicle's own value of " + a.path + " (" + fmt_num(*value) +
                               ") lies outside the adjustable range [" + fmt_num(a.min) + ", " + fmt_num(a.max) + "]"});
    if (!std::isfinite(a.step) || a.step < 0.0) issues.push_back({p + ".step", "must not be negative"});
    for (size_t k = 0; k < a.values.size(); ++k)
      if (!std::isfinite(a.values[k]) || a.values[k] < a.min || a.values[k] > a.max)
        issues.push_back({p + ".values." + std::to_string(k), "catalogue values must lie inside [min, max]"});
  }
  if (!issues.empty()) return issues;

  Model m = basic_model(v);
  const double centre_gap = std::hypot(v.transmission.pinion_x + v.swingarm.length, v.transmission.pinion_z);
  if (v.transmission.drive == DriveType::chain && centre_gap <= m.sprocket_radius + m.pinion_radius)
    issues.push_back({"transmission.pinion_x", "the pinion overlaps the rear sprocket"});
  if (v.rear_type == RearType::paralever && v.transmission.drive != DriveType::shaft)
    issues.push_back({"transmission.drive", "a paralever is shaft driven: set transmission.drive to \"shaft\""});
  if (v.rear_type == RearType::paralever && v.shock.mount == ShockMount::curve)
    issues.push_back({"shock.mount", "a paralever's shock needs its mounts (direct or linkage): a curve gives no axle path"});
  if (v.transmission.drive == DriveType::shaft && v.transmission.has_driveline)
    issues.push_back({"transmission.driveline", "the driveline's compliance is modelled for a chain only; remove it for a shaft drive"});
  rear_setup(m, issues);
  front_setup(m, issues);
  return issues;
}

Result<Model> rebuild_model(const Model& previous, const VehicleDescription& vehicle) {
  Model m = basic_model(vehicle);
  std::vector<Issue> issues;
  rear_setup(m, issues, previous.swingarm_angle_extended);
  front_setup(m, issues);
  if (!issues.empty()) {
    const std::string message = issues[0].message;  // before the issues are moved into the error
    return fail("invalid_vehicle", message, std::move(issues));
  }
  m.trim_seed = previous.trim_seed;  // a nearby vehicle's: only a first matrix, checked as it is used
  return m;
}

Result<Model> build_model(const VehicleDescription& vehicle) {
  std::vector<Issue> issues = validate_vehicle(vehicle);
  if (!issues.empty()) {
    const std::string msg = issues.size() == 1 ? "the vehicle has an invalid value"
                                               : "the vehicle has " + std::to_string(issues.size()) + " invalid values";
    return fail("invalid_vehicle", msg, std::move(issues));
  }
  Model m = basic_model(vehicle);
  rear_setup(m, issues);
  m.trim_seed = make_trim_seed(m);
  return m;
}

std::vector<ParameterInfo> list_parameters(VehicleDescription& vehicle) {
  std::vector<ParameterInfo> out;
  for (auto& [path, ref] : registry(vehicle)) out.push_back({path, ref.unit, ref.check});
  return out;
}

namespace {

// The issue repeats the message: apply_setup passes the issue on, and "unknown parameter" alone
// would not tell a person that the path is the problem.
std::unexpected<Error> unknown_parameter(const std::string& path) {
  const std::string msg = "'" + path + "' is not a numeric parameter of the vehicle";
  return fail("unknown_parameter", msg, {{path, msg}});
}

}  // namespace

Result<double> get_parameter(const VehicleDescription& vehicle, const std::string& path) {
  // The finder takes a mutable description (it hands out pointers); nothing is written through it.
  const ParamRef ref = lookup(const_cast<VehicleDescription&>(vehicle), path);
  if (!ref.number && !ref.integer) return unknown_parameter(path);
  return ref.number ? *ref.number : static_cast<double>(*ref.integer);
}

Result<void> set_parameter(VehicleDescription& vehicle, const std::string& path, double value) {
  const ParamRef ref = lookup(vehicle, path);
  if (!ref.number && !ref.integer) return unknown_parameter(path);
  if (!std::isfinite(value)) return fail("invalid_parameter", path + " must be a finite number", {{path, "must be a finite number"}});
  if (ref.number) {
    *ref.number = value;
  } else {
    if (std::abs(value - std::round(value)) > 1e-9)
      return fail("invalid_parameter", path + " must be a whole number", {{path, "must be a whole number (got " + fmt_num(value) + ")"}});
    *ref.integer = static_cast<int>(std::lround(value));
  }
  return {};
}

const Adjustable* find_adjustable(const VehicleDescription& vehicle, const std::string& path) {
  for (const auto& a : vehicle.adjustables)
    if (a.path == path) return &a;
  return nullptr;
}

double nearest_settable(const Adjustable& a, double value) {
  if (!a.values.empty()) {
    double best = a.values.front();
    for (double v : a.values)
      if (std::abs(v - value) < std::abs(best - value)) best = v;
    return best;
  }
  double v = std::clamp(value, a.min, a.max);
  if (a.step > 0.0) {
    v = a.min + std::round((v - a.min) / a.step) * a.step;
    if (v > a.max + 1e-12) v -= a.step;
  }
  return v;
}

Result<VehicleDescription> apply_setup(const VehicleDescription& vehicle, const Setup& setup, SetupMode mode) {
  VehicleDescription out = vehicle;
  std::vector<Issue> issues;
  for (const auto& [path, value] : setup) {
    if (!std::isfinite(value)) {
      issues.push_back({path, "must be a finite number"});
      continue;
    }
    if (mode == SetupMode::pit_lane) {
      const Adjustable* a = find_adjustable(vehicle, path);
      if (!a) {
        issues.push_back({path, "'" + path + "' is not an adjustable of this vehicle"});
        continue;
      }
      const double scale = std::max({std::abs(a->min), std::abs(a->max), 1e-12});
      if (value < a->min - 1e-9 * scale || value > a->max + 1e-9 * scale) {
        issues.push_back({path, fmt_num(value) + " is outside the range [" + fmt_num(a->min) + ", " + fmt_num(a->max) + "]"});
        continue;
      }
      if (!a->values.empty() || a->step > 0.0) {
        const double n = nearest_settable(*a, value);
        if (std::abs(n - value) > 1e-9 * scale) {
          issues.push_back({path, fmt_num(value) + " cannot be set: the nearest available value is " + fmt_num(n)});
          continue;
        }
      }
    }
    auto r = set_parameter(out, path, value);
    if (!r) {
      issues.push_back({path, r.error().issues.empty() ? r.error().message : r.error().issues[0].message});
      continue;
    }
    // Development may go beyond the pit lane's range; the range then grows to the value, or
    // validate_vehicle would refuse the vehicle for its own value lying outside it.
    if (mode == SetupMode::development)
      for (Adjustable& a : out.adjustables)
        if (a.path == path) {
          a.min = std::min(a.min, value);
          a.max = std::max(a.max, value);
        }
  }
  if (!issues.empty()) {
    // Built before the call: argument evaluation order is unspecified, and std::move(issues) may
    // empty the vector before issues.size() is read ("the setup has 0 invalid values").
    const std::string msg = issues.size() == 1 ? "the setup has an invalid value"
                                               : "the setup has " + std::to_string(issues.size()) + " invalid values";
    return fail("invalid_setup", msg, std::move(issues));
  }
  return out;
}

bool is_idealised(const Model& model) {
  // Rigid coordinates alone leave the trim as it is: the equations of motion lock them where it puts
  // them. Rigid rolling tyres and massless parts are not the compliant model the trim solves.
  const VehicleDescription& d = model.description;
  return d.has_idealisation && (d.idealisation.tires != TireModel::compliant || d.idealisation.massless != 0);
}

std::string idealisation_summary(const Model& model) {
  const Idealisation& i = model.description.idealisation;
  std::string s;
  auto add = [&](const std::string& w) { s += (s.empty() ? "" : ", ") + w; };
  const unsigned rigid = rigid_parts(model.description);
  if ((rigid & rigid_front_suspension) && (rigid & rigid_rear_suspension)) add("rigid suspensions");
  int r = 0;
  for (const char* n : kRigidPartNames) {
    const unsigned bit = 1u << r++;
    if ((bit & (rigid_front_suspension | rigid_rear_suspension)) && (rigid & rigid_front_suspension) &&
        (rigid & rigid_rear_suspension))
      continue;
    if (rigid & bit) add(std::string("rigid ") + n);
  }
  if (i.tires == TireModel::rigid_rolling) add("rigid tyres rolling without slip");
  int k = 0;
  for (const char* n : kMasslessPartNames)
    if (i.massless & (1u << k++)) add(std::string("massless ") + n);
  return s;
}

}  // namespace pitlane
