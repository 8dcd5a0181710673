// The trim solver: Newton's method with the exact Jacobian of the templated equilibrium, a line
// search, warm starts, continuation for hard conditions and the diagnosis of failures.
#include "pitlane/solver/trim.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <numbers>

#include "equilibrium.hpp"
#include "model_build.hpp"

namespace pitlane {

namespace {

using Dual = ad::Dual<kUnknowns>;
using Vec = Eigen::Matrix<double, kUnknowns, 1>;
using Mat = Eigen::Matrix<double, kUnknowns, kUnknowns>;

constexpr std::array<QuantityInfo, kQuantityCount> kTable{{
#define PITLANE_QUANTITY_INFO(name, unit, definition, value) {#name, Unit::unit, definition},
    PITLANE_QUANTITIES(PITLANE_QUANTITY_INFO)
#undef PITLANE_QUANTITY_INFO
}};

// Residual rows dominated by the tyre loads, and the unknowns that set the tyres' penetrations.
constexpr int kStiffRows[4] = {2, 4, 7, 8};
constexpr int kStiffCols[4] = {u_pivot_height, u_pitch, u_fork_travel, u_swingarm_angle};

constexpr std::array<double, kUnknowns> kStepCap = {0.5, 3.0, 3.0, 0.5, 0.5, 0.5, 3.0, 20.0, 20.0, 1e9, 1e9};

// A converged state far outside what a motorcycle on its tyres does (a slide, bars on the lock) is
// a spurious root of the equations: the solver then takes the continuation path instead.
bool plausible(const TrimState& x) {
  return std::abs(x[u_yaw]) < 0.35 && std::abs(x[u_steer]) < 0.6 && std::abs(x[u_front_slip]) < 0.6 &&
         std::abs(x[u_rear_slip]) < 0.6 && std::abs(x[u_roll]) < 1.3 && std::abs(x[u_pitch]) < 0.5;
}

// Scale of each unknown, so the Newton matrix is well balanced: m, rad, rad, rad, rad, m, rad, 1, 1,
// N m, N (set per model).
Vec unknown_scales(const Model& m) {
  Vec d;
  d << 0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.01, 0.01, 10.0, m.total_mass * m.gravity;
  return d;
}

using eq::mode_of;

void residual_double(const Model& m, const Condition& c, const TrimState& x, std::array<double, kUnknowns>& r,
                     eq::Outputs<double>* out = nullptr, double mode = 0.0) {
  eq::equilibrium<double>(m, c, x, r, out, mode != 0.0 ? mode : mode_of(x));
}

// Residual and Jacobian with respect to the scaled unknowns x_i / d_i.
void residual_jacobian(const Model& m, const Condition& c, const TrimState& x, const Vec& scale, Vec& r, Mat& j,
                       double mode) {
  std::array<Dual, kUnknowns> xd;
  for (int i = 0; i < kUnknowns; ++i) {
    xd[i] = Dual(x[i]);
    xd[i].d[i] = scale[i];
  }
  std::array<Dual, kUnknowns> rd;
  eq::equilibrium<Dual>(m, c, xd, rd, nullptr, mode);
  for (int i = 0; i < kUnknowns; ++i) {
    r[i] = rd[i].v;
    for (int k = 0; k < kUnknowns; ++k) j(i, k) = rd[i].d[k];
  }
}

double max_abs(const std::array<double, kUnknowns>& r) {
  double v = 0.0;
  for (double e : r) {
    if (!std::isfinite(e)) return std::numeric_limits<double>::infinity();
    v = std::max(v, std::abs(e));
  }
  return v;
}
double sum_sq(const std::array<double, kUnknowns>& r) {
  double v = 0.0;
  for (double e : r) v += e * e;
  return std::isfinite(v) ? v : std::numeric_limits<double>::infinity();
}

struct NewtonOutcome {
  bool converged = false;
  bool seeded = false;  // started from the model's trim seed
  int iterations = 0;  // steps, Newton and chord
  int jacobians = 0;   // exact Jacobians evaluated
  double residual = 0.0;
};

// The Newton matrix, kept between iterations and, in a sweep, between solves: `inv` is the inverse of the exact Jacobian when set, then improved by Broyden's updates along the
// steps taken with it; the stiff block's factorisation stays the exact Jacobian's.
struct Linearisation {
  bool valid = false;
  double mode = 1.0;
  Mat inv;
  Eigen::PartialPivLU<Eigen::Matrix4d> block_lu;

  void set(const Mat& jac, double m) {
    mode = m;
    inv = Eigen::PartialPivLU<Mat>(jac).inverse();
    Eigen::Matrix4d block;
    for (int i = 0; i < 4; ++i)
      for (int k = 0; k < 4; ++k) block(i, k) = jac(kStiffRows[i], kStiffCols[k]);
    block_lu.compute(block);
    valid = true;
  }
  // Broyden's ("good") update of the inverse for the scaled step `step` that changed the residual
  // by `change`: afterwards inv * change = step, and inv is unchanged on directions orthogonal
  // to inv^T step.
  void update(const Vec& step, const Vec& change) {
    const Vec h = inv * change;
    const double denom = step.dot(h);
    if (!(std::abs(denom) > 1e-12 * step.norm() * h.norm())) return;
    inv += ((step - h) / denom) * (step.transpose() * inv);
  }
};

}  // namespace

// The model's linearisations at rest (see ModelT::trim_seed), one per effort mode.
struct TrimSeed {
  Linearisation drive, brake;
  const Linearisation& in_mode(double mode) const { return mode >= 0.0 ? drive : brake; }
};

namespace {

constexpr double kKeep = 0.5;  // a step contracting the residual below this keeps its matrix

// Newton's method with the exact Jacobian, a step limit and a line search. A matrix is kept for the
// next step (a chord step, costing a residual instead of a Jacobian), with Broyden's update along
// the step, while the residual contracts by half or more; as soon as a chord step contracts less,
// the Jacobian is refreshed. `allow_seed`: without a matrix, a straight-running solve starts from
// the model's seed instead of an exact Jacobian.
NewtonOutcome newton_in_mode(const Model& m, const Condition& c, TrimState& x, const TrimOptions& opt, double mode,
                             Linearisation& lin, bool allow_seed) {
  const Vec scale = unknown_scales(m);
  std::array<double, kUnknowns> r{};
  residual_double(m, c, x, r, nullptr, mode);
  NewtonOutcome out;
  double f = sum_sq(r);
  out.residual = max_abs(r);
  if (out.residual < opt.tolerance) {
    out.converged = true;
    return out;
  }
  bool fresh = false;
  auto refresh = [&] {
    Vec rv;
    Mat jac;
    residual_jacobian(m, c, x, scale, rv, jac, mode);
    lin.set(jac, mode);
    fresh = true;
    ++out.jacobians;
  };
  if (!lin.valid || lin.mode != mode) {
    if (allow_seed && m.trim_seed && c.ay == 0.0) {
      // Straight running: its steps are chord steps, kept only while they contract. (In a turn the
      // speed's terms, absent at rest, couple the lean into every balance: the seed would not serve.)
      lin = m.trim_seed->in_mode(mode);
      out.seeded = true;
    } else {
      refresh();
    }
  }
  int stalls = 0;
  for (int it = 0; it < opt.max_iterations; ++it) {
    Vec rv;
    for (int i = 0; i < kUnknowns; ++i) rv[i] = r[i];
    Vec dz = -(lin.inv * rv);
    if (!dz.allFinite()) {
      if (fresh) return out;
      refresh();
      continue;
    }
    // Limit the step (scaled units): 50 mm on lengths, 0.3 rad on roll, pitch and the swingarm,
    // 0.05 rad on yaw and steer, 0.2 on slips.
    double limit = 1.0;
    for (int i = 0; i < kUnknowns; ++i) limit = std::min(limit, kStepCap[i] / std::max(std::abs(dz[i]), 1e-300));
    double alpha = std::min(1.0, limit);
    TrimState trial{};
    std::array<double, kUnknowns> rt{};
    bool accepted = false;
    // Backtracking on |r|^2 (Armijo). A trial point that fails is first restored on the stiff
    // block: the rows a tyre's load dominates (vertical force, pitch, fork, swingarm) are re-solved
    // for pivot height, pitch and the two travels with the same Jacobian block. A stiff tyre turns
    // the contact height's curvature in the roll step into large loads; without this the search
    // would crawl. (An affine-invariant natural-monotonicity test was tried instead: with
    // near-singular Jacobians it accepted steps that grew the residual.)
    // `rp` holds the residual at `p` on entry and on return.
    auto restore = [&](TrimState& p, std::array<double, kUnknowns>& rp) {
      for (int k = 0; k < 3; ++k) {
        Eigen::Vector4d v;
        for (int i = 0; i < 4; ++i) v[i] = rp[kStiffRows[i]];
        if (!v.allFinite() || v.norm() < opt.tolerance) return;
        const Eigen::Vector4d d = -lin.block_lu.solve(v);
        if (!d.allFinite()) return;
        TrimState q = p;
        for (int i = 0; i < 4; ++i) q[kStiffCols[i]] += d[i] * scale[kStiffCols[i]];
        std::array<double, kUnknowns> rq{};
        residual_double(m, c, q, rq, nullptr, mode);
        Eigen::Vector4d w;
        for (int i = 0; i < 4; ++i) w[i] = rq[kStiffRows[i]];
        if (!w.allFinite() || w.norm() >= v.norm()) return;
        p = q;
        rp = rq;
      }
    };
    const int searches = fresh ? 14 : 1;  // a chord step is taken whole or not at all
    double ft = f;
    for (int ls = 0; ls < searches && !accepted; ++ls) {
      for (int i = 0; i < kUnknowns; ++i) trial[i] = x[i] + alpha * dz[i] * scale[i];
      residual_double(m, c, trial, rt, nullptr, mode);
      ft = sum_sq(rt);
      if (!(ft <= f * (1.0 - 1e-4 * alpha))) {  // only then is the restoration worth its cost
        restore(trial, rt);
        ft = sum_sq(rt);
      }
      if (ft <= f * (1.0 - 1e-4 * alpha)) accepted = true;
      else alpha *= 0.5;
    }
    const double contraction = std::sqrt(ft / f);
    if (!fresh && (!accepted || contraction > 0.5)) {
      refresh();  // the old Jacobian no longer serves: take a true Newton step from here
      continue;
    }
    ++out.iterations;
    if (!accepted) return out;
    // Creeping steps mean the local model is poor here: give up early, the caller continues
    // from an easier condition instead of burning iterations.
    stalls = alpha < 1e-2 ? stalls + 1 : 0;
    if (stalls >= 4) return out;
    Vec step, change;
    for (int i = 0; i < kUnknowns; ++i) {
      step[i] = (trial[i] - x[i]) / scale[i];
      change[i] = rt[i] - r[i];
    }
    x = trial;
    r = rt;
    f = ft;
    out.residual = max_abs(r);
    if (out.residual < opt.tolerance) {
      out.converged = true;
      return out;
    }
    // Keep this Jacobian, with Broyden's update along the step, while the residual contracts well
    // with it.
    if (contraction < kKeep && alpha == 1.0) {
      lin.update(step, change);
      fresh = false;
    } else {
      refresh();
    }
  }
  return out;
}

// Newton in the mode the starting effort implies; when the converged effort has the other sign
// (drive needed where braking was guessed, or the reverse), once more in the other mode. Where both
// disagree the effort is zero to within the tolerance and either answer is the same.
// `seeded`: a cold solve's first attempt may start from the model's seed (continuation's solves,
// near limits where many do not converge, start from exact Jacobians).
NewtonOutcome newton(const Model& m, const Condition& c, TrimState& x, const TrimOptions& opt,
                     Linearisation* cache = nullptr, bool seeded = false) {
  Linearisation local;
  Linearisation& lin = cache ? *cache : local;
  const double mode = mode_of(x);
  const TrimState start = x;
  NewtonOutcome out = newton_in_mode(m, c, x, opt, mode, lin, seeded);
  if (!out.converged && out.seeded) {
    // The seed's steps led somewhere Newton does not converge from (a stiff spring's kink, a far
    // condition): once more from the estimate, with exact Jacobians only.
    x = start;
    lin.valid = false;
    const NewtonOutcome exact = newton_in_mode(m, c, x, opt, mode, lin, false);
    out.converged = exact.converged;
    out.iterations += exact.iterations;
    out.jacobians += exact.jacobians;
    out.residual = exact.residual;
  }
  if (out.converged && mode_of(x) != mode) {
    TrimState again = x;
    const NewtonOutcome second = newton_in_mode(m, c, again, opt, mode_of(x), lin, seeded);
    if (second.converged && mode_of(again) == mode_of(x)) {
      x = again;
      out.iterations += second.iterations;
      out.jacobians += second.jacobians;
      out.residual = second.residual;
    }
  }
  return out;
}

// A first estimate of the trim from the design geometry: static load split with rigid load
// transfer, springs deflected by it, roll from the thin-tyre balance.
TrimState initial_guess(const Model& m, const Condition& c) {
  const VehicleDescription& d = m.description;
  const double g = m.gravity, mass = m.total_mass;
  TrimState x{};
  const double lean = std::atan2(c.ay, g);
  x[u_roll] = lean;
  const double ar = d.swingarm.length;
  const double sw = m.swingarm_angle_extended;
  const double rear_axle_x = -ar * std::cos(sw);
  const double e = d.steering_head.rake;
  const double front_axle_x = m.head.x + d.fork.offset_x * std::cos(e) + d.fork.offset_z * std::sin(e);
  const double p = front_axle_x - rear_axle_x;
  // Centre of mass ahead of the rear axle and its height, roughly.
  double mx = m.chassis.mass * m.chassis.cg.x + m.front_assembly.mass * m.front_assembly.cg.x +
              (m.front_unsprung.mass + d.front_wheel.mass) * front_axle_x +
              (m.swingarm.mass * 0.5 + d.rear_wheel.mass) * rear_axle_x;
  if (m.has_rider_body) mx += m.rider_body.mass * m.rider_body.cg.x;  // taken out of the chassis
  mx /= mass;
  const double b = mx - rear_axle_x;
  const double h = 0.55;
  const double vert = g;
  const double dyn = 0.5 * d.aero.air_density * c.speed * c.speed;
  const double drag = dyn * d.aero.cda, lift = dyn * d.aero.cla;
  const double rolling =
      c.speed > 0.0 ? 0.5 * mass * g * (d.front_tire.rolling_resistance + d.rear_tire.rolling_resistance) : 0.0;
  const double long_force = mass * c.ax + drag + rolling;
  // Moments about the rear contact: the weight and the inertial force at the centre of mass, the
  // drag at the centre of pressure's height and the lift at its distance ahead of the rear axle
  // (frame coordinates are from the swingarm pivot, here at its height at full extension).
  const double cp_height = m.rear_radius + ar * std::sin(sw) + d.aero.center.z;
  const double cp_ahead = d.aero.center.x - rear_axle_x;
  const double supported = mass * g - lift;
  double nf = (mass * (vert * b - c.ax * h) - drag * cp_height - lift * cp_ahead) / p;
  nf = std::clamp(nf, 0.1 * supported, 0.9 * supported);
  const double nr = supported - nf;
  const double cl = std::cos(lean);
  // An element's travel carrying `force`. Below its preload it sits on its top-out stop, at the
  // stop's own equilibrium (the stop's rounded ramp inverted), so that Newton starts on the stop's
  // stiffness rather than at its kink, where a step on the spring's rate alone would overshoot
  // deep into the stop.
  auto travel = [](const Spring& s, const BumpStops& st, double force, double stroke) {
    if (force >= s.preload || !(st.top_out_stiffness > 0.0))
      return std::clamp((force - s.preload) / s.stiffness, 0.0, 0.9 * stroke);
    const double r = (s.preload - force) / st.top_out_stiffness;
    const double kr = suspension::kRound;
    return -std::min(r < 0.5 * kr ? std::sqrt(2.0 * kr * r) : r + 0.5 * kr, 0.01);
  };
  {
    // On the travel: the load through the axle's rise per unit travel (cos e along a fork's legs);
    // a linkage's element (a telelever's or a duolever's shock) sees it divided by its ratio dc/ds
    // and moves by its compression over the ratio (the ratio at full extension). A duolever's whole
    // upright (with the bars) moves with the travel.
    const auto k0 = susp::front_kinematics(m, 0.0, 0.0);
    const double rise = (k0.v_s + k0.va_s + la::cross(k0.wa_s, k0.axle - k0.pivot)).z;
    const double moving = m.front_unsprung.mass + d.front_wheel.mass + (k0.fixed_pivot ? 0.0 : m.front_assembly.mass);
    const double leg_force = (nf / cl) * rise - moving * g;
    const double ratio = k0.element_ratio;
    x[u_fork_travel] =
        std::clamp(travel(d.fork.spring, d.fork.stops, leg_force / ratio, m.front_element_stroke) / ratio, -0.01, 0.9 * d.fork.stroke);
  }
  // Rear: a motion ratio of about 2 from wheel to shock.
  const double shock_travel = travel(d.shock.spring, d.shock.stops, 2.0 * (nr / cl - d.rear_wheel.mass * g), d.shock.stroke);
  const double wheel_travel = 2.0 * shock_travel;
  x[u_swingarm_angle] = std::asin(std::clamp(std::sin(sw) + wheel_travel / ar, -0.9, 0.9));
  const double pen_r = (nr / cl) / d.rear_tire.radial_stiffness;
  const double rt = m.rear_crown, rr = m.rear_radius;
  const double axle_height = (rr - rt) * cl + rt - pen_r;
  x[u_pivot_height] = axle_height - ar * std::sin(x[u_swingarm_angle]) * cl;
  // Kinematic steer and yaw for the path curvature, tyres without slip.
  const double curv = c.speed > 0.0 ? c.ay / (c.speed * c.speed) : 0.0;
  x[u_steer] = curv * p * cl / std::cos(e);
  x[u_yaw] = -curv * b;
  // Pivot height and pitch that give both tyres their estimated loads (a 2x2 Newton on the
  // geometry, which is nearly linear). Matched on the penetrations themselves, as stiff tyres
  // turn a micrometre of height into newtons.
  const double kf = d.front_tire.radial_stiffness, kr = d.rear_tire.radial_stiffness;
  {
    // The loads are the tyres' radial springs at the pose alone: no balance is evaluated.
    auto loads = [&](const TrimState& s) {
      const auto ct = eq::contacts_of(m, eq::pose_of(m, eq::configuration_of(s)));
      return std::pair<double, double>{ct.first.load, ct.second.load};
    };
    const double e = 1e-6;
    TrimState xh = x, xp = x;
    xh[u_pivot_height] += e;
    xp[u_pitch] += e;
    auto l0 = loads(x);
    const auto lh = loads(xh), lp = loads(xp);
    const double a11 = (lh.first - l0.first) / (kf * e), a12 = (lp.first - l0.first) / (kf * e);
    const double a21 = (lh.second - l0.second) / (kr * e), a22 = (lp.second - l0.second) / (kr * e);
    const double det = a11 * a22 - a12 * a21;
    // Chord iterations with the derivatives of the first point.
    for (int k = 0; k < 4 && std::abs(det) > 1e-9; ++k) {
      if (k > 0) l0 = loads(x);
      const double f1 = (l0.first - nf) / kf, f2 = (l0.second - nr) / kr;
      if (std::abs(f1) + std::abs(f2) < 1e-9) break;
      x[u_pivot_height] -= (a22 * f1 - a12 * f2) / det;
      x[u_pitch] -= (-a21 * f1 + a11 * f2) / det;
    }
  }
  if (long_force >= 0.0) {
    x[u_effort] = long_force * m.rear_radius / m.sprocket_radius;
    x[u_rear_slip] = long_force / (d.rear_tire.mf.pkx1 * nr);
  } else {
    x[u_effort] = long_force;
    x[u_front_slip] = c.front_brake_share * long_force / (d.front_tire.mf.pkx1 * nf);
    x[u_rear_slip] = (1.0 - c.front_brake_share) * long_force / (d.rear_tire.mf.pkx1 * nr);
  }
  return x;
}

// Slope of the tyre's force against its slip at the trimmed state: <= 0 means past the peak.
bool past_peak(const Tire& t, double load, double kappa, double alpha, double gamma) {
  const double e = 1e-6;
  const auto a = tire::magic_formula<double>(t.mf, load, kappa + e, alpha, gamma);
  const auto b = tire::magic_formula<double>(t.mf, load, kappa - e, alpha, gamma);
  const auto cc = tire::magic_formula<double>(t.mf, load, kappa, alpha + e, gamma);
  const auto dd = tire::magic_formula<double>(t.mf, load, kappa, alpha - e, gamma);
  return (a.fx - b.fx) <= 0.0 || (cc.fy - dd.fy) <= 0.0;
}

// Evaluates the state once for everything a trim reports: quantities, points, flags and the
// residual. Returns whether the rear linkage closes there.
bool fill_quantities(const Model& m, const Condition& c, TrimResult& res) {
  std::array<double, kUnknowns> r{};
  eq::Outputs<double> o;
  residual_double(m, c, res.state, r, &o);
  res.residual = max_abs(r);
  const TrimState& x = res.state;
  res.quantities = eq::quantities_of(o, x);

  auto pt = [](const la::Vec3<double>& v) { return TrimPoints::P{v.x, v.y, v.z}; };
  res.points.front_contact = pt(o.front_contact);
  res.points.rear_contact = pt(o.rear_contact);
  res.points.cog = pt(o.cog);
  res.points.front_axle = pt(o.front_axle);
  res.points.rear_axle = pt(o.rear_axle);
  res.points.pivot = pt(o.pivot);
  res.points.steering_head = pt(o.head_world);
  res.points.steer_axis = pt(o.steer_axis_world);
  res.points.pinion = pt(o.pinion_world);
  res.points.chain_rear = pt(o.chain_t1_world);
  res.points.chain_front = pt(o.chain_t2_world);
  res.points.has_shock = o.has_shock_points;
  res.points.has_linkage = o.has_linkage_points;
  res.points.shock_top = pt(o.shock_top_world);
  res.points.shock_bottom = pt(o.shock_bottom_world);
  res.points.rocker_pivot = pt(o.rocker_pivot_world);
  res.points.rod_rocker = pt(o.rod_rocker_world);
  res.points.rod_mount = pt(o.rod_mount_world);
  res.points.shaft = o.shaft;
  res.points.has_housing = o.has_housing;
  if (o.has_housing) {
    res.points.housing_pivot = pt(o.housing_pivot_world);
    res.points.torque_arm_frame = pt(o.torque_arm_frame_world);
    res.points.torque_arm_housing = pt(o.torque_arm_housing_world);
  }
  res.points.has_front_arm = o.has_front_arm;
  if (o.has_front_arm) {
    res.points.front_arm_joint = pt(o.front_arm_joint_world);
    res.points.front_arm_pivot = pt(o.front_arm_pivot_world);
    res.points.front_shock_top = pt(o.front_shock_top_world);
    res.points.front_shock_bottom = pt(o.front_shock_bottom_world);
  }
  res.points.has_front_upper_arm = o.has_front_upper_arm;
  if (o.has_front_upper_arm) res.points.front_upper_arm_pivot = pt(o.front_upper_arm_pivot_world);

  const VehicleDescription& d = m.description;
  res.flags.clear();
  if (o.front_element_travel < 0.0) res.flags.push_back("front_topped_out");
  if (o.front_element_travel > m.front_element_stroke - d.fork.stops.bottoming_clearance) res.flags.push_back("front_bottomed");
  if (o.shock_travel < 0.0) res.flags.push_back("rear_topped_out");
  if (o.shock_travel > d.shock.stroke - d.shock.stops.bottoming_clearance) res.flags.push_back("rear_bottomed");
  return o.linkage_ok;
}

std::string describe(const Condition& c) {
  char buf[160];
  std::snprintf(buf, sizeof buf, "speed %.2f m/s, ax %.2f m/s^2, ay %.2f m/s^2", c.speed, c.ax, c.ay);
  return (c.name.empty() ? std::string() : "'" + c.name + "' (") + buf + (c.name.empty() ? "" : ")");
}

// A straight path in condition space for continuation: from `from` (lambda 0) to `to` (lambda 1).
struct Path {
  Condition from, to;
  Condition at(double lambda) const {
    Condition s = to;
    auto mix = [&](double a, double b) { return a + lambda * (b - a); };
    s.speed = mix(from.speed, to.speed);
    s.ax = mix(from.ax, to.ax);
    s.ay = mix(from.ay, to.ay);
    s.front_brake_share = mix(from.front_brake_share, to.front_brake_share);
    s.engine_brake_share = mix(from.engine_brake_share, to.engine_brake_share);
    return s;
  }
};

// From straight running at the condition's speed.
Path from_straight(const Condition& c) {
  Condition s = c;
  s.ax = 0.0;
  s.ay = 0.0;
  return {s, c};
}

// Classifies a converged state; returns ok or the failure it shows.
TrimStatus classify(const Model& m, const TrimResult& res, bool linkage_closes, std::string& why) {
  if (res[Q::front_load] <= 0.0) {
    why = "the front wheel lifts (wheelie)";
    return TrimStatus::wheelie;
  }
  if (res[Q::rear_load] <= 0.0) {
    why = "the rear wheel lifts (stoppie)";
    return TrimStatus::stoppie;
  }
  const VehicleDescription& d = m.description;
  // A tyre can only be past its peak with much of its grip used (the peak of each sine is its D),
  // so the slopes are checked only then.
  const bool front_peak = res[Q::front_grip_usage] > 0.5 &&
                          past_peak(d.front_tire, res[Q::front_load], res[Q::front_slip_ratio], res[Q::front_sideslip], res[Q::front_camber]);
  const bool rear_peak = res[Q::rear_grip_usage] > 0.5 &&
                         past_peak(d.rear_tire, res[Q::rear_load], res[Q::rear_slip_ratio], res[Q::rear_sideslip], res[Q::rear_camber]);
  if (front_peak || rear_peak) {
    why = std::string("the ") + (front_peak ? "front" : "rear") +
          " tyre is past its peak force: it cannot hold this condition (friction limit)";
    return TrimStatus::friction_limit;
  }
  if (!linkage_closes) {
    why = "the rear linkage cannot close at this swingarm position (impossible geometry)";
    return TrimStatus::impossible_geometry;
  }
  return TrimStatus::ok;
}

std::string num(double v, int digits = 2) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}

}  // namespace

const std::array<QuantityInfo, kQuantityCount>& quantity_table() { return kTable; }

std::optional<Q> quantity_by_name(std::string_view name) {
  for (int i = 0; i < kQuantityCount; ++i)
    if (kTable[i].name == name) return static_cast<Q>(i);
  return std::nullopt;
}

std::string_view status_code(TrimStatus s) {
  switch (s) {
    case TrimStatus::ok: return "ok";
    case TrimStatus::wheelie: return "wheelie";
    case TrimStatus::stoppie: return "stoppie";
    case TrimStatus::friction_limit: return "friction_limit";
    case TrimStatus::invalid_condition: return "invalid_condition";
    case TrimStatus::impossible_geometry: return "impossible_geometry";
    case TrimStatus::no_convergence: return "no_convergence";
    case TrimStatus::idealised_vehicle: return "idealised_vehicle";
  }
  return "no_convergence";
}

std::string_view limit_kind_code(LimitKind k) {
  switch (k) {
    case LimitKind::lift: return "lift";
    case LimitKind::lock: return "lock";
    case LimitKind::spin: return "spin";
    case LimitKind::slip: return "slip";
    case LimitKind::slide: return "slide";
    case LimitKind::geometry: return "geometry";
    case LimitKind::unknown: return "unknown";
  }
  return "unknown";
}

std::vector<Issue> validate_condition(const Condition& c) {
  std::vector<Issue> issues;
  auto finite = [&](const char* p, double v) {
    if (!std::isfinite(v)) issues.push_back({p, "must be a finite number"});
    return std::isfinite(v);
  };
  if (finite("speed", c.speed) && c.speed < 0.0) issues.push_back({"speed", "must not be negative"});
  if (std::isfinite(c.speed) && c.speed > 150.0) issues.push_back({"speed", "must be at most 150 m/s (540 km/h)"});
  if (finite("ax", c.ax) && std::abs(c.ax) > 50.0) issues.push_back({"ax", "must be within +-50 m/s^2 (about 5 g)"});
  if (finite("ay", c.ay) && std::abs(c.ay) > 50.0) issues.push_back({"ay", "must be within +-50 m/s^2 (about 5 g)"});
  if (std::isfinite(c.speed) && std::isfinite(c.ay) && c.ay != 0.0 && c.speed <= 0.0)
    issues.push_back({"ay", "a lateral acceleration needs a speed above zero"});
  if (finite("front_brake_share", c.front_brake_share) && (c.front_brake_share < 0.0 || c.front_brake_share > 1.0))
    issues.push_back({"front_brake_share", "must be between 0 and 1"});
  if (finite("engine_brake_share", c.engine_brake_share) && (c.engine_brake_share < 0.0 || c.engine_brake_share > 1.0))
    issues.push_back({"engine_brake_share", "must be between 0 and 1"});
  return issues;
}

namespace {

bool wheel_lifted(const Model& m, const Condition& c, const TrimState& x) {
  std::array<double, kUnknowns> r{};
  eq::Outputs<double> o;
  residual_double(m, c, x, r, &o);
  return o.front_load <= 0.0 || o.rear_load <= 0.0;
}

// Iterations and Jacobians spent on one trim.
struct Work {
  int iterations = 0, jacobians = 0;
  void add(const NewtonOutcome& n) {
    iterations += n.iterations;
    jacobians += n.jacobians;
  }
};

// Continuation along a path of conditions from a converged state at lambda `from` towards `to`,
// with adaptive steps. Stops at `to`, where a wheel lifts, when the step becomes tiny (a limit of
// the equations) or when the iteration budget is spent.
struct March {
  double reached = 0.0;  // last lambda converged with both wheels down
  TrimState state{};
  bool lifted = false;   // a converged state with a wheel in the air, at lambda lifted_at
  double lifted_at = 1.0;
  TrimState lifted_state{};
};

March march(const Model& m, const Path& path, double from, const TrimState& x0, double to, const TrimOptions& opt,
            Work& work, int budget, double resolution = 1024.0) {
  March out;
  out.reached = from;
  out.state = x0;
  double step = 0.25 * (to - from);
  const double min_step = (to - from) / resolution;
  while (out.reached < to && step > min_step && work.iterations < budget) {
    const double lambda = std::min(to, out.reached + step);
    TrimState xt = out.state;
    const Condition cl = path.at(lambda);
    NewtonOutcome ns = newton(m, cl, xt, opt);
    work.add(ns);
    if (ns.converged && !plausible(xt)) ns.converged = false;
    if (!ns.converged) {
      step *= 0.5;
      continue;
    }
    if (wheel_lifted(m, cl, xt)) {
      out.lifted = true;
      out.lifted_at = lambda;
      out.lifted_state = xt;
      return out;
    }
    out.reached = lambda;
    out.state = xt;
    step *= 1.5;
  }
  return out;
}

std::string at_accel(const Condition& c, double gravity) {
  return "ax " + num(c.ax) + " m/s^2 (" + num(c.ax / gravity) + " g), ay " + num(c.ay) + " m/s^2 (" +
         num(c.ay / gravity) + " g)";
}

// Budget of Newton iterations for one trim, hard cases included: a bound on its time.
constexpr int kIterationBudget = 2500;

// Why there is no equilibrium just beyond the last one found on a path (state x at condition cl).
void explain_limit(const Model& m, const Condition& c, const Condition& cl, const TrimState& x, const Work& work,
                   TrimResult& res) {
  TrimResult last;
  last.state = x;
  const bool closes = fill_quantities(m, cl, last);
  const std::string near = " near " + at_accel(cl, m.gravity);
  const double total = last[Q::front_load] + last[Q::rear_load];
  const std::string head = "no equilibrium at " + describe(c) + ": ";
  if (!closes) {
    res.status = TrimStatus::impossible_geometry;
    res.message = head + "the rear linkage cannot close" + near;
  } else if (last[Q::front_load] < 0.05 * total) {
    res.status = TrimStatus::wheelie;
    res.message = head + "the front wheel lifts (wheelie)" + near;
  } else if (last[Q::rear_load] < 0.05 * total) {
    res.status = TrimStatus::stoppie;
    res.message = head + "the rear wheel lifts (stoppie)" + near;
  } else if (std::max(last[Q::front_grip_usage], last[Q::rear_grip_usage]) > 0.8) {
    const bool front = last[Q::front_grip_usage] >= last[Q::rear_grip_usage];
    res.status = TrimStatus::friction_limit;
    res.message = head + "the " + (front ? "front" : "rear") +
                  " tyre cannot supply the force (friction limit); its grip is used up" + near;
  } else {
    res.status = TrimStatus::no_convergence;
    res.message = "no equilibrium found at " + describe(c) +
                  (work.iterations >= kIterationBudget ? " within the iteration budget" : "") +
                  "; the last one found was" + near;
    // A tight turn (walking pace, full lock) is the usual reason: the model has no steering lock,
    // and its steering geometry stops solving at large steer angles.
    const double radius = std::abs(c.ay) > 0.0 ? c.speed * c.speed / std::abs(c.ay) : 0.0;
    if (radius > 0.0 && radius < 3.0)
      res.message += ", with " + num(std::abs(last[Q::steer]) * 180.0 / std::numbers::pi, 0) +
                     " deg of steer; this turn's radius (speed^2/ay) is " + num(radius) +
                     " m: the model has no steering lock and does not solve turns this tight";
  }
}

// ---- Locating a limit (docs/model.md, "Limits") ----

// Whether a converged state is a trim: plausible, both wheels down, both tyres before their peak,
// the linkage closed. `out`, when given, receives its quantities.
bool is_trim(const Model& m, const Condition& c, const TrimState& x, TrimResult* out = nullptr) {
  TrimResult local;
  TrimResult& r = out ? *out : local;
  r.state = x;
  const bool closes = fill_quantities(m, c, r);
  if (!plausible(x)) return false;
  std::string why;
  return classify(m, r, closes, why) == TrimStatus::ok;
}

// Continuation along a path like march(), stopping at the first converged state that is not a
// trim (`bad`: a wheel in the air, a tyre past its peak) or where the step has shrunk to
// (to - from)/resolution. `failed_at` is the smallest lambda tried that gave no trim.
struct Walk {
  double reached = 0.0;
  TrimState state{};
  double failed_at = std::numeric_limits<double>::infinity();
  bool bad = false;  // failed_at holds a converged state that is not a trim
  TrimState bad_state{};
};

Walk walk(const Model& m, const Path& path, double from, const TrimState& x0, double to, const TrimOptions& opt,
          Work& work, int budget, double resolution, double first_step = 0.25) {
  Walk out;
  out.reached = from;
  out.state = x0;
  double step = first_step * (to - from);
  const double min_step = (to - from) / resolution;
  while (out.reached < to && step > min_step && work.iterations < budget) {
    const double lambda = std::min(to, out.reached + step);
    TrimState xt = out.state;
    const Condition cl = path.at(lambda);
    NewtonOutcome ns = newton(m, cl, xt, opt);
    work.add(ns);
    if (!ns.converged || !plausible(xt)) {
      if (lambda < out.failed_at) {
        out.failed_at = lambda;
        out.bad = false;
      }
      step *= 0.5;
      continue;
    }
    if (!is_trim(m, cl, xt)) {
      if (lambda <= out.failed_at) {
        out.failed_at = lambda;
        out.bad = true;
        out.bad_state = xt;
      }
      step *= 0.5;
      continue;
    }
    out.reached = lambda;
    out.state = xt;
    step *= 1.5;
  }
  return out;
}

// The length in condition space of a unit of lambda: m/s^2 of ax and ay, m/s of speed.
double path_scale(const Path& p) {
  return std::abs(p.to.ax - p.from.ax) + std::abs(p.to.ay - p.from.ay) + std::abs(p.to.speed - p.from.speed);
}

struct Located {
  enum { reached, limit, lost } outcome = lost;
  TrimState state{};   // reached: the trim at the condition; limit: the last trim before the limit
  Path path;           // limit: the stage on which it lies
  double lo = 0.0, hi = 0.0;
  bool bad = false;    // a converged non-trim state just beyond
  TrimState bad_state{};
};

// From rest (or straight running at the condition's speed) to the condition in stages — speed,
// then ay at ax = 0, then ax at the condition's ay — and, on the stage where the trims end, the
// limit bracketed and bisected to 0.005 (m/s^2 or m/s), whatever the condition asked beyond it.
Located locate(const Model& m, const Condition& c, const TrimOptions& opt, Work& work, int budget) {
  Located out;
  Condition straight = c;
  straight.ax = 0.0;
  straight.ay = 0.0;
  Condition rest = straight;
  rest.speed = 0.0;
  Condition lateral = c;
  lateral.ax = 0.0;
  std::vector<Path> stages;
  TrimState x = initial_guess(m, straight);
  NewtonOutcome n0 = newton(m, straight, x, opt);
  work.add(n0);
  if (!n0.converged || !is_trim(m, straight, x)) {
    x = initial_guess(m, rest);
    n0 = newton(m, rest, x, opt);
    work.add(n0);
    if (!n0.converged || !is_trim(m, rest, x)) return out;
    if (c.speed > 0.0) stages.push_back({rest, straight});
  }
  if (c.ay != 0.0) stages.push_back({straight, lateral});
  if (c.ax != 0.0) stages.push_back({lateral, c});
  for (const Path& stage : stages) {
    Walk w = walk(m, stage, 0.0, x, 1.0, opt, work, budget, 64.0);
    if (w.reached >= 1.0) {
      x = w.state;
      continue;
    }
    double lo = w.reached, hi = std::min(1.0, w.failed_at);
    TrimState x_lo = w.state;
    bool bad = w.bad && w.failed_at <= hi;
    TrimState bad_state = w.bad_state;
    const double tol = 0.005 / std::max(path_scale(stage), 1e-9);
    while (hi - lo > tol && work.iterations < budget) {
      const double mid = 0.5 * (lo + hi);
      // The bracket is already narrow: straight to the midpoint first, then at most three halvings.
      const Walk b = walk(m, stage, lo, x_lo, mid, opt, work, budget, 16.0, 1.0);
      if (b.reached > lo) {
        lo = b.reached;
        x_lo = b.state;
      }
      if (b.reached < mid) {
        if (b.failed_at <= hi) {
          hi = b.failed_at;
          bad = b.bad;
          if (b.bad) bad_state = b.bad_state;
        } else {
          break;  // the budget ran out
        }
      }
    }
    out.outcome = Located::limit;
    out.state = x_lo;
    out.path = stage;
    out.lo = lo;
    out.hi = hi;
    out.bad = bad;
    out.bad_state = bad_state;
    return out;
  }
  out.outcome = Located::reached;
  out.state = x;
  return out;
}

// Names the located limit and says where it lies, from the last trim before it and, when there is
// one, the converged non-trim state just beyond.
void describe_limit(const Model& m, const Condition& c, const Located& loc, const TrimOptions& opt, Work& work,
                    TrimResult& res) {
  const Condition at = loc.path.at(0.5 * (loc.lo + loc.hi));
  TrimLimit lim;
  lim.speed = at.speed;
  lim.ax = at.ax;
  lim.ay = at.ay;
  TrimResult last;
  const Condition c_lo = loc.path.at(loc.lo);
  is_trim(m, c_lo, loc.state, &last);
  const double weight = m.total_mass * m.gravity;
  const std::string head = "no equilibrium at " + describe(c) + ": ";
  const bool along_speed = loc.path.to.speed != loc.path.from.speed;
  const std::string where = along_speed ? "from " + num(at.speed) + " m/s (" + num(at.speed * 3.6, 0) + " km/h)"
                                        : "from " + at_accel(at, m.gravity);
  // Beyond the limit: what the converged state there shows.
  TrimStatus beyond = TrimStatus::no_convergence;
  TrimResult next;
  if (loc.bad) {
    next.state = loc.bad_state;
    const bool closes = fill_quantities(m, loc.path.at(loc.hi), next);
    std::string why;
    beyond = classify(m, next, closes, why);
  }
  const double nf = last[Q::front_load], nr = last[Q::rear_load];
  const double uf = last[Q::front_grip_usage], ur = last[Q::rear_grip_usage];
  if (beyond == TrimStatus::wheelie || beyond == TrimStatus::stoppie) {
    const bool front = beyond == TrimStatus::wheelie;
    lim.kind = LimitKind::lift;
    lim.wheel = front ? "front" : "rear";
    res.status = beyond;
    res.message = head + "the " + lim.wheel + " wheel lifts (" + std::string(front ? "wheelie" : "stoppie") + ") " + where;
  } else if (beyond == TrimStatus::impossible_geometry) {
    lim.kind = LimitKind::geometry;
    res.status = beyond;
    res.message = head + "the rear linkage cannot close " + where;
  } else if (beyond == TrimStatus::friction_limit || std::max(uf, ur) > 0.8) {
    const bool front = beyond == TrimStatus::friction_limit ? next[Q::front_grip_usage] >= next[Q::rear_grip_usage] : uf >= ur;
    lim.wheel = front ? "front" : "rear";
    const double load = front ? nf : nr;
    const double fx = front ? last[Q::front_longitudinal_force] : last[Q::rear_longitudinal_force];
    const double fy = front ? last[Q::front_lateral_force] : last[Q::rear_lateral_force];
    const double brake = front ? last[Q::front_brake_torque] : last[Q::rear_brake_torque];
    const double drive = front ? 0.0 : last[Q::drive_torque];
    const std::string tyre = "the " + lim.wheel + " tyre, carrying " + num(load, 0) + " N, ";
    std::string what;
    if (std::abs(fy) >= std::abs(fx)) {
      lim.kind = LimitKind::slide;
      what = tyre + "cannot supply the lateral force (" + num(std::abs(fy), 0) + " N): it slides";
    } else if (brake > 1.0) {
      lim.kind = LimitKind::lock;
      what = tyre + "cannot react its brake torque (" + num(brake, 0) + " N m): the " + lim.wheel + " wheel locks";
    } else if (drive > 1.0 && fx > 0.0) {
      lim.kind = LimitKind::spin;
      what = tyre + "cannot put the drive down (" + num(fx, 0) + " N): the rear wheel spins";
    } else {
      lim.kind = LimitKind::slip;
      what = tyre + "cannot " + std::string(at.ax > 0.0 ? "spin its wheel up" : "slow its wheel down") +
             " with the vehicle (the wheel's own spin inertia needs " + num(std::abs(fx), 0) +
             " N of its grip): the wheel slips";
    }
    res.status = TrimStatus::friction_limit;
    res.message = head + what + " (friction limit) " + where;
    // A light wheel: where its load would reach zero, from two trims before the limit.
    if (load < 0.1 * weight) {
      const double scale = std::max(path_scale(loc.path), 1e-9);
      const double l1 = loc.lo - 0.25 / scale, l2 = loc.lo - 0.5 / scale;
      auto load_at = [&](double l, double& n) {
        if (l < 0.0) return false;
        TrimState xs = loc.state;
        const Condition cl = loc.path.at(l);
        NewtonOutcome ns = newton(m, cl, xs, opt);
        work.add(ns);
        TrimResult r;
        if (!ns.converged || !is_trim(m, cl, xs, &r)) return false;
        n = front ? r[Q::front_load] : r[Q::rear_load];
        return true;
      };
      double n1 = 0.0, n2 = 0.0;
      if (load_at(l1, n1) && load_at(l2, n2) && n1 < n2) {
        const double l0 = l1 + n1 * (l1 - l2) / (n2 - n1);
        const Condition c0 = loc.path.at(l0);
        lim.lift_ax = c0.ax;
        lim.lift_ay = c0.ay;
        lim.lift_speed = c0.speed;
        res.message += "; its load would reach zero (the " + lim.wheel + " wheel lifting) near " +
                       (along_speed ? num(c0.speed) + " m/s" : at_accel(c0, m.gravity));
      }
    }
  } else if (std::min(nf, nr) < 0.05 * weight) {
    const bool front = nf < nr;
    lim.kind = LimitKind::lift;
    lim.wheel = front ? "front" : "rear";
    res.status = front ? TrimStatus::wheelie : TrimStatus::stoppie;
    res.message = head + "the " + lim.wheel + " wheel lifts (" + std::string(front ? "wheelie" : "stoppie") + ") " + where;
  } else {
    lim.kind = LimitKind::unknown;
    res.status = TrimStatus::no_convergence;
    res.message = "no equilibrium found at " + describe(c) + "; the trims end " + where;
    // A tight turn (walking pace, full lock) is the usual reason: the model has no steering lock,
    // and its steering geometry stops solving at large steer angles.
    const double radius = std::abs(c.ay) > 0.0 ? c.speed * c.speed / std::abs(c.ay) : 0.0;
    if (radius > 0.0 && radius < 3.0)
      res.message += ", with " + num(std::abs(last[Q::steer]) * 180.0 / std::numbers::pi, 0) +
                     " deg of steer; this turn's radius (speed^2/ay) is " + num(radius) +
                     " m: the model has no steering lock and does not solve turns this tight";
  }
  res.limit = lim;
}

// Without a located limit (sweeps): a wheel that lifts while the vehicle accelerates or brakes has
// slipped first — its tyre, with its load going to zero, cannot turn the wheel's spin inertia with the
// vehicle (docs/model.md, "Limits") — so the status is the friction limit the located limit gives.
void light_wheel_slips_first(const Model& m, const Condition& c, TrimResult& res) {
  if (res.status != TrimStatus::wheelie && res.status != TrimStatus::stoppie) return;
  const bool front = res.status == TrimStatus::wheelie;
  const double inertia = front ? m.description.front_wheel.spin_inertia : m.description.rear_wheel.spin_inertia;
  if (c.ax == 0.0 || inertia <= 0.0) return;
  res.status = TrimStatus::friction_limit;
  res.message += std::string("; before it lifts, the ") + (front ? "front" : "rear") +
                 " tyre, too lightly loaded to turn its wheel with the vehicle, slips (friction limit)";
}

// One trim. `warm` is a neighbouring solution and `warm_condition` its condition (continuation
// then runs from there); `lin`, when given, carries the Jacobian last computed (the neighbour's)
// for chord steps and receives this solve's.
TrimResult solve(const Model& m, const Condition& c, const TrimOptions& opt, const TrimState* warm,
                 const Condition* warm_condition, Linearisation* lin, const TrimState* guess) {
  TrimResult res;
  res.condition = c;
  if (auto issues = validate_condition(c); !issues.empty()) {
    res.status = TrimStatus::invalid_condition;
    res.message = "invalid condition: " + issues[0].path + " " + issues[0].message;
    for (size_t i = 1; i < issues.size(); ++i) res.message += "; " + issues[i].path + " " + issues[i].message;
    return res;
  }
  if (is_idealised(m)) {
    // The trim solves the compliant model: rigid parts, rolling constraints and massless parts are
    // the constrained equations' (constrained.cpp), which have no trim to solve.
    res.status = TrimStatus::idealised_vehicle;
    res.message = "the vehicle declares an idealisation (its \"idealisation\" section: " + idealisation_summary(m) +
                  ") that the trim does not model; its linear analyses (modes, frf) run about upright straight running";
    return res;
  }
  Work work;
  TrimState x = guess ? *guess : warm ? *warm : initial_guess(m, c);
  if (lin && !warm) lin->valid = false;
  NewtonOutcome nt = newton(m, c, x, opt, lin, !warm && !guess);
  work.add(nt);
  if (nt.converged && !plausible(x)) nt.converged = false;

  // Continuation: from the neighbour when there is one, else from straight running.
  Path path = from_straight(c);
  bool have_start = false, from_neighbour = false;
  TrimState start{};
  if (!nt.converged && warm && warm_condition) {
    path = Path{*warm_condition, c};
    start = *warm;
    have_start = from_neighbour = true;
  }
  auto straight_start = [&] {
    path = from_straight(c);
    start = initial_guess(m, path.from);
    const NewtonOutcome n0 = newton(m, path.from, start, opt);
    work.add(n0);
    have_start = n0.converged;
    return have_start;
  };

  bool lifted = false;
  double lift_lo = 0.0, lift_hi = 1.0;
  TrimState lift_state{};
  res.state = x;
  bool filled = false, closes = true;
  if (nt.converged) {
    closes = fill_quantities(m, c, res);
    filled = true;
  }
  if (nt.converged && (res[Q::front_load] <= 0.0 || res[Q::rear_load] <= 0.0)) {
    lifted = true;
    if (!straight_start()) lift_lo = -1.0;
    lift_state = start;
  } else if (!nt.converged) {
    if (!have_start && !straight_start()) {
      res.status = TrimStatus::no_convergence;
      res.iterations = work.iterations;
      res.jacobians = work.jacobians;
      res.residual = nt.residual;
      res.message = "no equilibrium found even in straight running at " + num(c.speed) + " m/s; check the vehicle";
      return res;
    }
    // Where the limit lies matters to a single trim's answer. A sweep's failed row starting from
    // its neighbour one grid step away needs only a coarse path: the limit lies within that step.
    const double resolution = opt.locate_limits ? 1024.0 : from_neighbour ? 16.0 : 64.0;
    March mr = march(m, path, 0.0, start, 1.0, opt, work, kIterationBudget, resolution);
    if (!mr.lifted && mr.reached < 1.0 && from_neighbour && opt.locate_limits && work.iterations < kIterationBudget) {
      // The neighbour's path failed: the straight-running one may still get there.
      if (straight_start()) mr = march(m, path, 0.0, start, 1.0, opt, work, kIterationBudget, resolution);
    }
    if (mr.lifted) {
      lifted = true;
      lift_lo = mr.reached;
      lift_hi = mr.lifted_at;
      lift_state = mr.state;
      x = mr.lifted_state;
    } else if (mr.reached >= 1.0) {
      x = mr.state;
      nt.converged = true;
    } else {
      explain_limit(m, c, path.at(mr.reached), mr.state, work, res);
      if (!opt.locate_limits) light_wheel_slips_first(m, c, res);
      res.iterations = work.iterations;
      res.jacobians = work.jacobians;
      res.residual = nt.residual;
      return res;
    }
  }

  if (!filled || res.state != x) {
    res.state = x;
    closes = fill_quantities(m, c, res);
  }
  std::string why;
  res.status = classify(m, res, closes, why);
  if (lifted && lift_lo >= 0.0 && !opt.locate_limits) {
    // (A single trim's limit is located by locate(), from solve_trim.)
    why += "; the " + std::string(res.status == TrimStatus::wheelie ? "front" : "rear") + " load reaches zero near " +
           at_accel(path.at(0.5 * (lift_lo + lift_hi)), m.gravity);
  }
  res.iterations = work.iterations;
  res.jacobians = work.jacobians;
  if (res.status != TrimStatus::ok) res.message = "no equilibrium at " + describe(c) + ": " + why;
  if (!opt.locate_limits) light_wheel_slips_first(m, c, res);
  return res;
}

}  // namespace

TrimResult solve_trim(const Model& m, const Condition& c, const TrimOptions& opt, const TrimState* warm) {
  TrimResult res = solve(m, c, opt, warm, nullptr, nullptr, nullptr);
  if (res.ok() || !opt.locate_limits || res.status == TrimStatus::invalid_condition ||
      res.status == TrimStatus::idealised_vehicle)
    return res;
  // No trim: where the trims end, the same whatever the condition asks beyond the limit.
  Work work;
  const Located loc = locate(m, c, opt, work, kIterationBudget);
  if (loc.outcome == Located::reached) {
    // The staged path got there where the direct one did not: a trim after all.
    TrimResult ok = res;
    ok.iterations += work.iterations;
    ok.jacobians += work.jacobians;
    ok.state = loc.state;
    const bool closes = fill_quantities(m, c, ok);
    std::string why;
    ok.status = classify(m, ok, closes, why);
    ok.message.clear();
    if (ok.ok()) return ok;
    return res;
  }
  if (loc.outcome == Located::limit) {
    res.quantities = {};
    describe_limit(m, c, loc, opt, work, res);
  }
  res.iterations += work.iterations;
  res.jacobians += work.jacobians;
  return res;
}

std::shared_ptr<const TrimSeed> make_trim_seed(const Model& m) {
  if (is_idealised(m)) return nullptr;
  const TrimResult rest = solve_trim(m, Condition{});
  if (!rest.ok()) return nullptr;
  auto seed = std::make_shared<TrimSeed>();
  const Vec scale = unknown_scales(m);
  for (const double mode : {1.0, -1.0}) {
    Vec r;
    Mat j;
    residual_jacobian(m, Condition{}, rest.state, scale, r, j, mode);
    if (!j.allFinite()) return nullptr;
    (mode > 0.0 ? seed->drive : seed->brake).set(j, mode);
  }
  return seed;
}

std::vector<double> axis_values(const SweepAxis& a) {
  std::vector<double> v;
  if (a.step == 0.0 || a.from == a.to) return {a.from};
  const double span = a.to - a.from;
  const double step = std::copysign(std::abs(a.step), span);
  const long n = std::lround(std::floor(span / step + 1e-9));
  for (long i = 0; i <= n; ++i) v.push_back(a.from + step * static_cast<double>(i));
  return v;
}

// The visiting order of an axis: from the value nearest zero (the easiest trims) outward, first
// up then down, so that every point has its inner neighbour solved before it.
std::vector<size_t> outward_order(const std::vector<double>& v) {
  size_t start = 0;
  for (size_t i = 1; i < v.size(); ++i)
    if (std::abs(v[i]) < std::abs(v[start])) start = i;
  std::vector<size_t> order;
  for (size_t i = start; i < v.size(); ++i) order.push_back(i);
  for (size_t i = start; i-- > 0;) order.push_back(i);
  return order;
}

std::vector<TrimResult> solve_sweep(const Model& m, const Condition& base, const SweepAxis& ax, const SweepAxis& ay,
                                    const TrimOptions& options) {
  TrimOptions opt = options;
  opt.locate_limits = false;
  opt.should_stop = nullptr;  // asked here, between points, not inside each solve
  // A converging sweep point takes under ten steps; one that has not converged in twelve sits
  // beyond a limit, and the continuation finds which.
  opt.max_iterations = std::min(opt.max_iterations, 12);
  const std::vector<double> xs = axis_values(ax), ys = axis_values(ay);
  const size_t nx = xs.size(), ny = ys.size();
  std::vector<TrimResult> out(nx * ny);
  std::vector<bool> done(nx * ny, false);
  auto at = [&](size_t i, size_t j) -> const TrimResult* { return done[i * ny + j] ? &out[i * ny + j] : nullptr; };
  const std::vector<size_t> row_order = outward_order(xs), col_order = outward_order(ys);
  const size_t i0 = row_order.front(), j0 = col_order.front();
  Linearisation lin;
  const TrimResult* last = nullptr;
  for (size_t i : row_order) {
    const size_t inner_row = i > i0 ? i - 1 : i + 1;  // the neighbouring row nearer zero
    const TrimResult* last_ok = nullptr;              // in this row
    for (size_t j : col_order) {
      if (options.should_stop && options.should_stop()) return {};
      Condition c = base;
      c.ax = xs[i];
      c.ay = ys[j];
      const size_t inner_col = j > j0 ? j - 1 : j + 1;
      const TrimResult* left = j != j0 ? at(i, inner_col) : nullptr;
      const TrimResult* above = i != i0 ? at(inner_row, j) : nullptr;
      // Beyond a limit whole rows fail: the converged point nearest inward in this column.
      const TrimResult* inward = nullptr;
      for (size_t k = i; k != i0 && !inward;) {
        k = k > i0 ? k - 1 : k + 1;
        if (const TrimResult* p = at(k, j); p && p->ok()) inward = p;
      }
      // The nearest converged neighbour: in the row, in the inner row, the last converged one in
      // the row, or inward in the column (a failed point still starts from where the equations
      // were solved, so the continuation to it is short).
      const TrimResult* warm = left && left->ok() ? left : above && above->ok() ? above : last_ok ? last_ok : inward;
      // The Jacobian carried over is the last one computed: it serves only the point solved last.
      if (warm != last) lin.valid = false;
      // With two converged points behind in the row (or the column), start from the secant
      // through them: the first residual is then second order in the step, the chord steps fewer.
      TrimState predicted{};
      const TrimState* guess = nullptr;
      const TrimResult* behind = nullptr;
      if (warm && warm == left && j != j0 && inner_col != j0) behind = at(i, j > j0 ? j - 2 : j + 2);
      else if (warm && warm == above && i != i0 && inner_row != i0) behind = at(i > i0 ? i - 2 : i + 2, j);
      if (behind && behind->ok() && mode_of(behind->state) == mode_of(warm->state)) {
        for (int k = 0; k < kUnknowns; ++k) predicted[k] = 2.0 * warm->state[k] - behind->state[k];
        guess = &predicted;
      }
      TrimResult& r = out[i * ny + j];
      r = solve(m, c, opt, warm ? &warm->state : nullptr, warm ? &warm->condition : nullptr, &lin, guess);
      done[i * ny + j] = true;
      last = &r;
      if (r.ok()) last_ok = &r;
    }
  }
  return out;
}

ResidualJacobian evaluate_residual(const Model& m, const Condition& c, const TrimState& x) {
  Vec ones = Vec::Ones();
  Vec r;
  Mat j;
  residual_jacobian(m, c, x, ones, r, j, mode_of(x));
  ResidualJacobian out;
  for (int i = 0; i < kUnknowns; ++i) {
    out.residual[i] = r[i];
    for (int k = 0; k < kUnknowns; ++k) out.jacobian[i * kUnknowns + k] = j(i, k);
  }
  return out;
}

std::array<double, kUnknowns> evaluate_residual_only(const Model& m, const Condition& c, const TrimState& x) {
  std::array<double, kUnknowns> r{};
  residual_double(m, c, x, r);
  return r;
}

}  // namespace pitlane
