// The one kinematic and force model of the motorcycle, templated on the scalar (double for values,
// ad::Dual<11> for the exact Jacobian). The equations are written out in docs/model.md; the
// comments here give the step each block implements.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <type_traits>

#include "dual.hpp"
#include "pitlane/solver/model.hpp"
#include "pitlane/solver/trim.hpp"
#include "suspension.hpp"
#include "tire.hpp"

namespace pitlane::eq {

using la::cross;
using la::dot;
using la::Mat3;
using la::norm;
using la::normalized;
using la::Vec3;

template <class S>
inline Vec3<S> v3(const Vec3T<S>& v) {
  return {v.x, v.y, v.z};
}
template <class S>
inline Mat3<S> m3(const S (&a)[3][3]) {
  Mat3<S> r;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) r.m[i][j] = a[i][j];
  return r;
}
template <class T, class S>
inline Vec3<T> lift(const Vec3<S>& v) {
  return {T(v.x), T(v.y), T(v.z)};
}

// Everything a trim reports, in the scalar of the evaluation (derivatives of quantities come from
// evaluating it in dual numbers).
template <class T>
struct Outputs {
  Vec3<T> front_contact, rear_contact, cog, head_world, steer_axis_world;
  Vec3<T> front_axle, rear_axle, front_axle_frame, rear_axle_frame;
  T front_load{}, rear_load{}, front_fx{}, rear_fx{}, front_fy{}, rear_fy{};
  T front_camber{}, rear_camber{}, front_sideslip{}, rear_sideslip{};
  T front_dx = 1.0, front_dy = 1.0, rear_dx = 1.0, rear_dy = 1.0;
  T front_spring{}, front_stop{}, rear_spring{}, rear_stop{};
  T shock_travel{}, wheel_travel{};
  T chain_upper{}, chain_lower{}, drive_torque{}, front_brake{}, rear_brake{};
  Vec3<T> chain_t1, chain_t2;  // upper strand tangent points, frame coordinates (x, z in .x, .z)
  Vec3<T> pivot, pinion_world, chain_t1_world, chain_t2_world;
  // Suspension points in the road frame (see RearGeometry): shock eyes, rocker pivot, rod ends.
  bool has_shock_points = false, has_linkage_points = false;
  Vec3<T> shock_top_world, shock_bottom_world, rocker_pivot_world, rod_rocker_world, rod_mount_world;
  T squat_angle{}, caster{}, normal_trail{}, trail{};
  bool linkage_ok = true;
};

// The scaling of each residual row: forces by m g, moments by m g times a length.
struct Scales {
  double force, moment, steer, swingarm, wheel;
};
// Always from the double values, so the scaling carries no derivatives.
template <class S>
inline Scales residual_scales(const ModelT<S>& m) {
  const double w = ad::value(m.total_mass) * m.gravity;
  return {w, w * 1.0, w * 0.1, w * ad::value(m.description.swingarm.length), w * ad::value(m.rear_radius)};
}

// Generic wrench accumulator about a fixed point.
template <class T>
struct Wrench {
  Vec3<T> f{}, m{};
  void add(const Vec3<T>& point_rel, const Vec3<T>& force) {
    f += force;
    m += cross(point_rel, force);
  }
  void couple(const Vec3<T>& moment) { m += moment; }
};

template <class T>
struct TireState {
  Vec3<T> contact, force, axis, w;  // contact point, force on the wheel, spin axis, axle
  T load, fx, fy, camber, sideslip, rho, spin, spin_rate;
  T dx, dy;
};

template <class T, class S>
TireState<T> tire_at(const Vec3<T>& axle, const Vec3<T>& axis, const S& radius, const S& crown, const TireT<S>& tire,
                     const T& kappa, const Vec3<T>& g, const T& curv, double speed, double ax) {
  TireState<T> s;
  s.w = axle;
  s.axis = axis;
  // Lowest point of the crown circle: the in-plane direction closest to straight down.
  Vec3<T> down{axis.z * axis.x, axis.z * axis.y, axis.z * axis.z - 1.0};
  const T cosg = norm(down);
  down = (T(1.0) / cosg) * down;
  const Vec3<T> pc = axle + T(radius - crown) * down;
  s.contact = {pc.x, pc.y, T(0.0)};
  s.load = T(tire.radial_stiffness) * (T(crown) - pc.z);
  s.camber = la::atan2(-axis.z, cosg);
  const Vec3<T> ez{T(0.0), T(0.0), T(1.0)};
  const Vec3<T> heading = normalized(cross(axis, ez));
  const Vec3<T> lateral = cross(ez, heading);
  // Velocity per unit speed of the contact point as a point of the vehicle: e_x + curv e_z x (C - G).
  const Vec3<T> r = s.contact - g;
  const Vec3<T> vhat{1.0 - curv * r.y, curv * r.x, T(0.0)};
  const T vl = dot(vhat, heading);
  const T vt = dot(vhat, lateral);
  s.sideslip = la::atan(-vt / vl);
  s.rho = norm(axle - s.contact);
  s.spin = speed * vl * (1.0 + kappa) / s.rho;
  s.spin_rate = ax * vl * (1.0 + kappa) / s.rho;
  const auto f = tire::magic_formula(tire.mf, s.load, kappa, s.sideslip, s.camber);
  s.fx = f.fx;
  s.fy = f.fy;
  s.dx = f.dx;
  s.dy = f.dy;
  s.force = s.load * ez + f.fx * heading + f.fy * lateral;
  return s;
}

// Drive (+1) or brake (-1) mode of the effort at a state (see equilibrium()).
template <class T>
inline double mode_of(const std::array<T, kUnknowns>& x) {
  return ad::value(x[u_effort]) >= 0.0 ? 1.0 : -1.0;
}

// Rz(yaw) Rx(-roll) Ry(pitch), multiplied out.
template <class T>
Mat3<T> attitude(const T& yaw, const T& roll, const T& pitch) {
  const T cy = la::cos(yaw), sy = la::sin(yaw), cr = la::cos(roll), sr = la::sin(roll);
  const T cp = la::cos(pitch), sp = la::sin(pitch);
  // A = Rx(-roll) Ry(pitch)
  const T a10 = T(-1.0) * sr * sp, a12 = sr * cp, a20 = T(-1.0) * cr * sp, a22 = cr * cp;
  Mat3<T> r;
  r.m[0][0] = cy * cp - sy * a10;
  r.m[0][1] = T(-1.0) * sy * cr;
  r.m[0][2] = cy * sp - sy * a12;
  r.m[1][0] = sy * cp + cy * a10;
  r.m[1][1] = cy * cr;
  r.m[1][2] = sy * sp + cy * a12;
  r.m[2][0] = a20;
  r.m[2][1] = T(-1.0) * sr;
  r.m[2][2] = a22;
  return r;
}

// Residual of the equilibrium at state x (scaled), and the reported outputs when T is double.
// `mode` > 0: the effort is the upper strand's chain tension (drive); < 0: minus the effort is the
// braking force, split by the condition's shares. Newton holds the mode fixed during a solve, so the
// residual stays smooth where the needed effort is near zero; the caller checks the sign after.
template <class T, class S>
void equilibrium(const ModelT<S>& m, const Condition& c, const std::array<T, kUnknowns>& x,
                 std::array<T, kUnknowns>& res, Outputs<T>* out, double mode) {
  const VehicleDescriptionT<S>& d = m.description;
  const T& h = x[u_pivot_height];
  const T& roll = x[u_roll];
  const T& pitch = x[u_pitch];
  const T& yaw = x[u_yaw];
  const T& steer = x[u_steer];
  const T& sf = x[u_fork_travel];
  const T& th = x[u_swingarm_angle];
  const T& tau = x[u_steer_torque];
  const T& effort = x[u_effort];

  // Attitude: yaw about road z, roll about x (> 0 leans left, hence the minus), pitch about y
  // (> 0 nose down).
  const Mat3<T> rot = attitude(yaw, roll, pitch);
  const Vec3<T> origin{T(0.0), T(0.0), h};
  auto world = [&](const Vec3<T>& p_frame) { return origin + rot * p_frame; };

  // Front: steer about the steering axis through the head; the axle slides up the legs.
  const Vec3<S> es = v3(m.steer_axis), ns = v3(m.fork_normal), head = v3(m.head);
  const Mat3<T> rs = la::rot_axis(es, steer);
  const Vec3<S> axle0 = d.fork.offset_x * ns - d.fork.offset_z * es;
  const Vec3<T> front_axle_f = lift<T>(head) + rs * (lift<T>(axle0) + sf * lift<T>(es));
  const Vec3<T> fa_cg_f = lift<T>(head) + rs * (v3(m.front_assembly.cg) - head);
  const Vec3<S> fu_rel = d.fork.unsprung_cg_normal * ns + d.fork.unsprung_cg_along * es;
  const Vec3<T> fu_cg_f = front_axle_f + rs * fu_rel;

  // Rear: swingarm rotation about the pivot's y.
  const Mat3<T> rsa = la::rot_y(th);
  const T arm(d.swingarm.length);
  const Vec3<T> rear_axle_f = rsa * Vec3<T>{T(-1.0) * arm, T(0.0), T(0.0)};
  const Vec3<T> sa_cg_f = rsa * v3(m.swingarm.cg);

  // World positions.
  const Vec3<T> p_ch = world(lift<T>(v3(m.chassis.cg)));
  const Vec3<T> p_fa = world(fa_cg_f);
  const Vec3<T> p_fu = world(fu_cg_f);
  const Vec3<T> p_fw = world(front_axle_f);
  const Vec3<T> p_sa = world(sa_cg_f);
  const Vec3<T> p_rw = world(rear_axle_f);
  Mat3<S> fork_axes;  // columns: fork normal, lateral, along the legs
  fork_axes.m[0][0] = ns.x; fork_axes.m[1][0] = ns.y; fork_axes.m[2][0] = ns.z;
  fork_axes.m[0][1] = 0.0;  fork_axes.m[1][1] = 1.0;  fork_axes.m[2][1] = 0.0;
  fork_axes.m[0][2] = es.x; fork_axes.m[1][2] = es.y; fork_axes.m[2][2] = es.z;

  const WheelT<S>& fwd = d.front_wheel;
  const WheelT<S>& rwd = d.rear_wheel;
  const T m_ch(m.chassis.mass), m_fa(m.front_assembly.mass), m_fu(m.front_unsprung.mass);
  const T m_sa(m.swingarm.mass), m_fw(fwd.mass), m_rw(rwd.mass);
  const T mass(m.total_mass);
  const Vec3<T> g = (T(1.0) / mass) * (m_ch * p_ch + m_fa * p_fa + m_fu * p_fu + m_fw * p_fw + m_sa * p_sa + m_rw * p_rw);

  // Quasi-steady motion: path curvature ay/V^2 at the centre of mass, yaw rate ay/V, yaw
  // acceleration ax*ay/V^2 (curvature held while the speed changes).
  const double V = c.speed;
  const double curv_d = V > 0.0 ? c.ay / (V * V) : 0.0;
  const T curv(curv_d);
  const double omega = V * curv_d;
  const double omega_dot = c.ax * curv_d;
  const double gravity = m.gravity;
  auto accel = [&](const Vec3<T>& p) {
    const Vec3<T> r = p - g;
    return Vec3<T>{c.ax - omega_dot * r.y - omega * omega * r.x, c.ay + omega_dot * r.x - omega * omega * r.y, T(0.0)};
  };
  auto body_force = [&](const T& mb, const Vec3<T>& p) {
    const Vec3<T> a = accel(p);
    return Vec3<T>{T(-1.0) * mb * a.x, T(-1.0) * mb * a.y, T(-1.0) * mb * (a.z + gravity)};
  };
  const Vec3<T> ez{T(0.0), T(0.0), T(1.0)};
  // d'Alembert moment of a body rotating with the vehicle: -(I wdot + w x I w), w = omega e_z.
  // Only I e_z is needed: with the body's rotation R_b = R B (B relative to the frame),
  // I_world e_z = R B I B^T R^T e_z, and R^T e_z is the last row of R.
  const bool turning = omega != 0.0 || omega_dot != 0.0;
  const Vec3<T> ez_frame{rot.m[2][0], rot.m[2][1], rot.m[2][2]};
  auto moment_from = [&](const Vec3<T>& iz) {
    return Vec3<T>{} - (omega_dot * iz + (omega * omega) * cross(ez, iz));
  };
  auto body_moment_frame = [&](const BodyDataT<S>& b) {  // chassis: B = identity
    if (!turning) return Vec3<T>{};
    return moment_from(rot * (m3(b.inertia) * ez_frame));
  };
  auto body_moment_rel = [&](const Mat3<T>& rel, const BodyDataT<S>& b) {  // B = rel
    if (!turning) return Vec3<T>{};
    return moment_from(rot * (rel * (m3(b.inertia) * la::mul_transposed(rel, ez_frame))));
  };
  auto body_moment_fork = [&](const BodyDataT<S>& b) {  // B = rs F, F the constant fork axes
    if (!turning) return Vec3<T>{};
    const Vec3<T> local = la::mul_transposed(fork_axes, la::mul_transposed(rs, ez_frame));
    return moment_from(rot * (rs * (fork_axes * (m3(b.inertia) * local))));
  };

  // Tyres.
  const Vec3<T> af = rot * rs.col(1);
  const Vec3<T> ar = rot * Vec3<double>{0.0, 1.0, 0.0};
  const TireState<T> tf = tire_at(p_fw, af, m.front_radius, m.front_crown, d.front_tire, x[u_front_slip], g, curv, V, c.ax);
  const TireState<T> tr = tire_at(p_rw, ar, m.rear_radius, m.rear_crown, d.rear_tire, x[u_rear_slip], g, curv, V, c.ax);

  // Wheel d'Alembert moment: H = I w_vehicle + Is Omega a, dH/dt = I wdot + Is Omegadot a + w x H.
  auto wheel_moment = [&](const TireState<T>& ts, const WheelT<S>& wd) {
    const Vec3<T>& a = ts.axis;
    const T is(wd.spin_inertia), id(wd.diametral_inertia);
    const Vec3<T> iz = id * ez + ((is - id) * a.z) * a;
    const Vec3<T> hmom = omega * iz + (is * ts.spin) * a;
    return Vec3<T>{} - (omega_dot * iz + (is * ts.spin_rate) * a + omega * cross(ez, hmom));
  };
  const double rr_on = V > 0.0 ? 1.0 : 0.0;
  const Vec3<T> rr_f = (T(-rr_on * d.front_tire.rolling_resistance) * tf.load * tf.rho) * af;
  const Vec3<T> rr_r = (T(-rr_on * d.rear_tire.rolling_resistance) * tr.load * tr.rho) * ar;

  // Drive and brakes from the effort: > 0 chain tension on the upper strand, < 0 braking force.
  const double share_f = c.front_brake_share, share_e = c.engine_brake_share;
  T chain_up(0.0), chain_lo(0.0), brake_f(0.0), brake_r(0.0);
  if (mode >= 0.0) {
    chain_up = effort;
  } else {
    const T b = T(-1.0) * effort;
    brake_f = T(share_f * m.front_radius) * b;
    brake_r = T((1.0 - share_f) * (1.0 - share_e) * m.rear_radius) * b;
    chain_lo = T((1.0 - share_f) * share_e * m.rear_radius / m.sprocket_radius) * b;
  }

  // Chain strands, frame x-z plane: tangents to sprocket (rear axle) and pinion.
  const T rs_s(m.sprocket_radius), rs_p(m.pinion_radius);
  const T sx = rear_axle_f.x, sz = rear_axle_f.z;
  const T px(d.transmission.pinion_x), pz(d.transmission.pinion_z);
  const T ddx = px - sx, ddz = pz - sz;
  const T dlen = la::sqrt(ddx * ddx + ddz * ddz);
  const T dhx = ddx / dlen, dhz = ddz / dlen;
  const T sin_c = (rs_s - rs_p) / dlen;
  const T cos_c = la::sqrt(1.0 - sin_c * sin_c);
  auto strand = [&](double side, Vec3<T>& t1, Vec3<T>& dir) {
    const T nx = side * cos_c * (T(-1.0) * dhz) + sin_c * dhx;
    const T nz = side * cos_c * dhx + sin_c * dhz;
    t1 = Vec3<T>{sx + rs_s * nx, T(0.0), sz + rs_s * nz};
    const Vec3<T> t2{px + rs_p * nx, T(0.0), pz + rs_p * nz};
    dir = normalized(t2 - t1);
  };
  Vec3<T> t1u, du, t1l, dl;
  strand(1.0, t1u, du);
  strand(-1.0, t1l, dl);
  const Vec3<T> chain_force_u = chain_up * (rot * du);
  const Vec3<T> chain_force_l = chain_lo * (rot * dl);
  const Vec3<T> t1u_w = world(t1u), t1l_w = world(t1l);

  // Suspension elements.
  const suspension::Force<T> fork_force = suspension::element_force(d.fork.spring, d.fork.stops, d.fork.stroke, sf);
  const suspension::RearGeometry<T> rear = suspension::rear_geometry(m, th);
  const T shock_travel = T(m.shock_length_extended) - rear.shock_length;
  const suspension::Force<T> shock_force = suspension::element_force(d.shock.spring, d.shock.stops, d.shock.stroke, shock_travel);
  const T shock_total = shock_force.spring + shock_force.stop;
  // Generalised force of the shock on the swingarm angle: F dL/dtheta (F compressive pushes apart).
  const T swingarm_shock_moment = shock_total * rear.dlength_dangle;

  // Aerodynamics at the centre of pressure: drag against the local velocity, lift up.
  const Vec3<T> p_cp = world(Vec3<T>{T(d.aero.center.x), T(0.0), T(d.aero.center.z)});
  const double q = 0.5 * V * V;
  const Vec3<T> rcp = p_cp - g;
  const Vec3<T> vcp{1.0 - curv * rcp.y, curv * rcp.x, T(0.0)};
  const Vec3<T> f_aero = (T(-q * d.aero.air_density * d.aero.cda)) * vcp +
                         Vec3<T>{T(0.0), T(0.0), T(q * d.aero.air_density * d.aero.cla)};

  // Loads on each body.
  const Vec3<T> f_ch = body_force(m_ch, p_ch), f_fa = body_force(m_fa, p_fa), f_fu = body_force(m_fu, p_fu);
  const Vec3<T> f_fw = body_force(m_fw, p_fw), f_sa = body_force(m_sa, p_sa), f_rw = body_force(m_rw, p_rw);
  const Vec3<T> mo_ch = body_moment_frame(m.chassis), mo_fa = body_moment_rel(rs, m.front_assembly);
  const Vec3<T> mo_fu = body_moment_fork(m.front_unsprung), mo_sa = body_moment_rel(rsa, m.swingarm);
  const Vec3<T> mo_fw = wheel_moment(tf, fwd), mo_rw = wheel_moment(tr, rwd);

  // Whole vehicle about the pivot.
  Wrench<T> all;
  all.add(p_ch - origin, f_ch); all.couple(mo_ch);
  all.add(p_fa - origin, f_fa); all.couple(mo_fa);
  all.add(p_fu - origin, f_fu); all.couple(mo_fu);
  all.add(p_fw - origin, f_fw); all.couple(mo_fw);
  all.add(p_sa - origin, f_sa); all.couple(mo_sa);
  all.add(p_rw - origin, f_rw); all.couple(mo_rw);
  all.add(tf.contact - origin, tf.force); all.couple(rr_f);
  all.add(tr.contact - origin, tr.force); all.couple(rr_r);
  all.add(p_cp - origin, f_aero);

  // Front subsystem (front assembly, unsprung, wheel) about the steering head.
  const Vec3<T> head_w = world(lift<T>(head));
  const Vec3<T> es_w = rot * es;
  Wrench<T> front;
  front.add(p_fa - head_w, f_fa); front.couple(mo_fa);
  front.add(p_fu - head_w, f_fu); front.couple(mo_fu);
  front.add(p_fw - head_w, f_fw); front.couple(mo_fw);
  front.add(tf.contact - head_w, tf.force); front.couple(rr_f);

  // Rear subsystem (swingarm, wheel) about the pivot.
  Wrench<T> back;
  back.add(p_sa - origin, f_sa); back.couple(mo_sa);
  back.add(p_rw - origin, f_rw); back.couple(mo_rw);
  back.add(tr.contact - origin, tr.force); back.couple(rr_r);
  back.add(t1u_w - origin, chain_force_u);
  back.add(t1l_w - origin, chain_force_l);
  const Vec3<T> ey_w = ar;

  const Scales sc = residual_scales(m);
  res[0] = all.f.x / sc.force;
  res[1] = all.f.y / sc.force;
  res[2] = all.f.z / sc.force;
  res[3] = all.m.x / sc.moment;
  res[4] = all.m.y / sc.moment;
  res[5] = all.m.z / sc.moment;
  res[6] = (dot(front.m, es_w) + tau) / sc.steer;
  res[7] = (dot(f_fu + f_fw + tf.force, es_w) - (fork_force.spring + fork_force.stop)) / sc.force;
  res[8] = (dot(back.m, ey_w) + swingarm_shock_moment) / sc.swingarm;
  res[9] = (dot(cross(tf.contact - tf.w, tf.force) + mo_fw + rr_f, af) - brake_f) / sc.wheel;
  res[10] = (dot(cross(tr.contact - tr.w, tr.force) + mo_rw + rr_r + cross(t1u_w - tr.w, chain_force_u) +
                     cross(t1l_w - tr.w, chain_force_l), ar) - brake_r) / sc.wheel;

  if (out == nullptr) return;
  Outputs<T>& o = *out;
  o.front_contact = tf.contact;
  o.rear_contact = tr.contact;
  o.cog = g;
  o.head_world = head_w;
  o.steer_axis_world = es_w;
  o.front_axle = p_fw;
  o.rear_axle = p_rw;
  o.front_axle_frame = front_axle_f;
  o.rear_axle_frame = rear_axle_f;
  o.front_load = tf.load; o.rear_load = tr.load;
  o.front_fx = tf.fx; o.rear_fx = tr.fx; o.front_fy = tf.fy; o.rear_fy = tr.fy;
  o.front_dx = tf.dx; o.front_dy = tf.dy; o.rear_dx = tr.dx; o.rear_dy = tr.dy;
  o.front_camber = tf.camber; o.rear_camber = tr.camber;
  o.front_sideslip = tf.sideslip; o.rear_sideslip = tr.sideslip;
  o.front_spring = fork_force.spring; o.front_stop = fork_force.stop;
  o.rear_spring = shock_force.spring; o.rear_stop = shock_force.stop;
  o.shock_travel = shock_travel;
  o.wheel_travel = arm * (la::sin(th) - T(la::sin(m.swingarm_angle_extended)));
  o.chain_upper = chain_up; o.chain_lower = chain_lo;
  o.drive_torque = (chain_up - chain_lo) * rs_s;
  o.front_brake = brake_f; o.rear_brake = brake_r;
  o.linkage_ok = rear.ok;
  o.chain_t1 = t1u;
  o.chain_t2 = t1u + du;  // a second point of the strand line
  o.pivot = origin;
  o.pinion_world = world(Vec3<T>{px, T(0.0), pz});
  o.chain_t1_world = t1u_w;
  {
    auto at = [&](const T& x_f, const T& z_f) { return world(Vec3<T>{x_f, T(0.0), z_f}); };
    o.has_shock_points = rear.has_shock_points;
    o.has_linkage_points = rear.has_linkage_points;
    o.shock_top_world = at(rear.shock_top_x, rear.shock_top_z);
    o.shock_bottom_world = at(rear.shock_bottom_x, rear.shock_bottom_z);
    o.rocker_pivot_world = at(rear.rocker_pivot_x, rear.rocker_pivot_z);
    o.rod_rocker_world = at(rear.rod_rocker_x, rear.rod_rocker_z);
    o.rod_mount_world = at(rear.rod_mount_x, rear.rod_mount_z);
  }
  {
    // Pinion tangent point: along the strand from the sprocket's tangent point.
    const T len = la::sqrt((px - t1u.x) * (px - t1u.x) + (pz - t1u.z) * (pz - t1u.z) - rs_p * rs_p);
    o.chain_t2_world = world(t1u + len * du);
  }

  // Road normal seen from the frame; its lean back from the frame's z in the plane of symmetry.
  const Vec3<T> ez_f = la::mul_transposed(rot, ez);
  const T nu = la::atan2(T(-1.0) * ez_f.x, ez_f.z);
  o.caster = T(d.steering_head.rake) - nu;

  // Normal trail: distance from the front contact to the steering axis, > 0 behind it.
  const Vec3<T> hc = tf.contact - head_w;
  const Vec3<T> perp = hc - dot(hc, es_w) * es_w;
  const Vec3<T> fwd_w = rot * (rs * ns);
  o.normal_trail = norm(perp) * T(ad::value(dot(perp, fwd_w)) <= 0.0 ? 1.0 : -1.0);
  // Trail on the road: from the contact to where the axis meets the road.
  const T lam = T(-1.0) * head_w.z / es_w.z;
  const Vec3<T> ground = head_w + lam * es_w;
  const Vec3<T> heading = normalized(cross(af, ez));
  const Vec3<T> gc = ground - tf.contact;
  o.trail = norm(gc) * T(ad::value(dot(gc, heading)) >= 0.0 ? 1.0 : -1.0);

  // Squat angle in the plane of symmetry (frame x-z): rear contact projected on the plane, the
  // intersection of the upper strand's line with the pivot-axle line, against the road's trace.
  const Vec3<T> cr_f = la::mul_transposed(rot, tr.contact - origin);
  const Vec3<T> road_dir_w = normalized(cross(ey_w, ez));
  const Vec3<T> road_f = la::mul_transposed(rot, road_dir_w);  // in the plane (y component zero)
  const Vec3<T> up_f{T(-1.0) * road_f.z, T(0.0), road_f.x};
  // Lines: P = O + s (axle - O) and Q = t1 + t du; solve in x-z.
  const T ax1 = rear_axle_f.x, az1 = rear_axle_f.z;
  const T det = ax1 * (T(-1.0) * du.z) - az1 * (T(-1.0) * du.x);
  const T s_par = (t1u.x * (T(-1.0) * du.z) - t1u.z * (T(-1.0) * du.x)) / det;
  const T vx = s_par * ax1 - cr_f.x, vz = s_par * az1 - cr_f.z;
  o.squat_angle = la::atan2(vx * up_f.x + vz * up_f.z, vx * road_f.x + vz * road_f.z);
}

// The named quantities from the outputs and the state (in the evaluation's scalar).
template <class T>
std::array<T, kQuantityCount> quantities_of(const Outputs<T>& o, const std::array<T, kUnknowns>& x) {
  std::array<T, kQuantityCount> q{};
  auto set = [&](Q k, const T& v) { q[static_cast<int>(k)] = v; };
  const T wb = norm(o.front_contact - o.rear_contact);
  set(Q::wheelbase, wb);
  set(Q::caster, o.caster);
  set(Q::normal_trail, o.normal_trail);
  set(Q::trail, o.trail);
  set(Q::squat_angle, o.squat_angle);
  const T transfer = la::atan(o.cog.z / wb);
  set(Q::transfer_angle, transfer);
  set(Q::anti_squat_ratio, la::tan(o.squat_angle) / la::tan(transfer));
  set(Q::cog_height, o.cog.z);
  set(Q::pitch, x[u_pitch]);
  set(Q::roll, x[u_roll]);
  set(Q::steer, x[u_steer]);
  set(Q::yaw, x[u_yaw]);
  set(Q::front_travel, x[u_fork_travel]);
  set(Q::rear_shock_travel, o.shock_travel);
  set(Q::rear_wheel_travel, o.wheel_travel);
  set(Q::swingarm_angle, T(-1.0) * x[u_swingarm_angle]);
  set(Q::front_load, o.front_load);
  set(Q::rear_load, o.rear_load);
  set(Q::front_longitudinal_force, o.front_fx);
  set(Q::rear_longitudinal_force, o.rear_fx);
  set(Q::front_lateral_force, o.front_fy);
  set(Q::rear_lateral_force, o.rear_fy);
  set(Q::front_camber, o.front_camber);
  set(Q::rear_camber, o.rear_camber);
  set(Q::front_sideslip, o.front_sideslip);
  set(Q::rear_sideslip, o.rear_sideslip);
  set(Q::front_slip_ratio, x[u_front_slip]);
  set(Q::rear_slip_ratio, x[u_rear_slip]);
  set(Q::front_spring_force, o.front_spring);
  set(Q::rear_spring_force, o.rear_spring);
  set(Q::front_stop_force, o.front_stop);
  set(Q::rear_stop_force, o.rear_stop);
  set(Q::chain_tension, o.chain_upper);
  set(Q::chain_tension_lower, o.chain_lower);
  set(Q::steering_torque, x[u_steer_torque]);
  set(Q::drive_torque, o.drive_torque);
  set(Q::front_brake_torque, o.front_brake);
  set(Q::rear_brake_torque, o.rear_brake);
  auto usage = [](const T& fx, const T& dx, const T& fy, const T& dy) {
    const T a = fx / dx, b = fy / dy;
    const T r2 = a * a + b * b;
    return ad::value(r2) > 0.0 ? la::sqrt(r2) : T(0.0);
  };
  set(Q::front_grip_usage, usage(o.front_fx, o.front_dx, o.front_fy, o.front_dy));
  set(Q::rear_grip_usage, usage(o.rear_fx, o.rear_dx, o.rear_fy, o.rear_dy));
  set(Q::pivot_height, x[u_pivot_height]);
  return q;
}

}  // namespace pitlane::eq
