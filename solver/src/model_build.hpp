// The derived constants of a model from its description, templated on the parameters' scalar so a
// model of dual numbers carries exact derivatives with respect to chosen parameters.
#pragma once

#include <cmath>
#include <memory>
#include <numbers>
#include <vector>

#include "dual.hpp"
#include "pitlane/solver/model.hpp"

namespace pitlane {

// The model's trim seed (ModelT::trim_seed): its trim at rest linearised; null where it has none
// (trim.cpp).
std::shared_ptr<const TrimSeed> make_trim_seed(const Model& m);

template <class S>
S sprocket_radius(int teeth, const S& pitch) {
  return pitch / (2.0 * std::sin(std::numbers::pi / teeth));
}

template <class S>
void to_matrix(const InertiaT<S>& i, S (&m)[3][3]) {
  m[0][0] = i.ixx;         m[0][1] = S(0.0);  m[0][2] = S(-1.0) * i.ixz;
  m[1][0] = S(0.0);        m[1][1] = i.iyy;   m[1][2] = S(0.0);
  m[2][0] = S(-1.0) * i.ixz; m[2][1] = S(0.0); m[2][2] = i.izz;
}

template <class S>
BodyDataT<S> body_data(const RigidBodyT<S>& b) {
  BodyDataT<S> out;
  out.mass = b.mass;
  out.cg = {b.cg.x, S(0.0), b.cg.z};
  to_matrix(b.inertia, out.inertia);
  return out;
}

// Sum of bodies about their common centre of mass (parallel axes).
template <class S>
BodyDataT<S> combine(const std::vector<BodyDataT<S>>& bodies) {
  BodyDataT<S> out;
  for (const auto& b : bodies) {
    out.mass += b.mass;
    out.cg.x += b.mass * b.cg.x;
    out.cg.y += b.mass * b.cg.y;
    out.cg.z += b.mass * b.cg.z;
  }
  out.cg.x = out.cg.x / out.mass;
  out.cg.y = out.cg.y / out.mass;
  out.cg.z = out.cg.z / out.mass;
  for (const auto& b : bodies) {
    const S r[3] = {b.cg.x - out.cg.x, b.cg.y - out.cg.y, b.cg.z - out.cg.z};
    const S r2 = r[0] * r[0] + r[1] * r[1] + r[2] * r[2];
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j)
        out.inertia[i][j] += b.inertia[i][j] + b.mass * ((i == j ? r2 : S(0.0)) - r[i] * r[j]);
  }
  return out;
}

// A body less one of its parts (parallel axes): what remains, about its own centre of mass. The
// remainder's inertia must stay positive definite (validate_vehicle checks the rider's).
template <class S>
BodyDataT<S> remainder(const BodyDataT<S>& whole, const BodyDataT<S>& part) {
  BodyDataT<S> out;
  out.mass = whole.mass - part.mass;
  out.cg.x = (whole.mass * whole.cg.x - part.mass * part.cg.x) / out.mass;
  out.cg.y = (whole.mass * whole.cg.y - part.mass * part.cg.y) / out.mass;
  out.cg.z = (whole.mass * whole.cg.z - part.mass * part.cg.z) / out.mass;
  // whole = part about its cg + its mass at rp, plus the rest about its cg + its mass at rr, each r
  // from the whole's cg.
  const S rp[3] = {part.cg.x - whole.cg.x, part.cg.y - whole.cg.y, part.cg.z - whole.cg.z};
  const S rr[3] = {out.cg.x - whole.cg.x, out.cg.y - whole.cg.y, out.cg.z - whole.cg.z};
  const S p2 = rp[0] * rp[0] + rp[1] * rp[1] + rp[2] * rp[2];
  const S r2 = rr[0] * rr[0] + rr[1] * rr[1] + rr[2] * rr[2];
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      out.inertia[i][j] = whole.inertia[i][j] - part.inertia[i][j] -
                          part.mass * ((i == j ? p2 : S(0.0)) - rp[i] * rp[j]) -
                          out.mass * ((i == j ? r2 : S(0.0)) - rr[i] * rr[j]);
  return out;
}

// Everything derived from the description but the rear geometry's full-extension angle.
template <class S>
void derive(ModelT<S>& m) {
  using la::cos;
  using la::sin;
  const VehicleDescriptionT<S>& v = m.description;
  m.chassis = combine<S>({body_data(v.frame), body_data(v.rider)});
  // The optional coordinates: structural compliance and the rider's upper body, taken out of the
  // chassis (its mass and inertia are part of the rider's).
  m.flex = {};
  if (v.has_compliance) {
    const ComplianceT<S>& c = v.compliance;
    auto joint = [&](int k, bool present, const SpringDamperT<S>& sd) {
      m.flex[k].present = present;
      m.flex[k].stiffness = sd.stiffness;
      m.flex[k].damping = sd.damping;
    };
    joint(flex_fork_bending, c.has_fork_bending, c.fork_bending);
    joint(flex_head_torsion, c.has_head_torsion, c.head_torsion);
    m.head_torsion_point = {c.head_torsion_point.x, S(0.0), c.head_torsion_point.z};
    joint(flex_swingarm_torsion, c.has_swingarm_torsion, c.swingarm_torsion);
    m.fork_bending_height = c.fork_bending_height;
  }
  m.has_rider_body = v.has_rider_body;
  if (v.has_rider_body) {
    const RiderBodyT<S>& rb = v.rider_body;
    m.rider_body = body_data(rb.body);
    m.rider_hinge = {rb.hinge.x, S(0.0), rb.hinge.z};
    m.chassis = remainder(m.chassis, m.rider_body);
    m.flex[flex_rider_lean] = {rb.has_lean, rb.lean.stiffness, rb.lean.damping};
    m.flex[flex_rider_yaw] = {rb.has_yaw, rb.yaw.stiffness, rb.yaw.damping};
  }
  m.any_flex = false;
  for (const auto& f : m.flex) m.any_flex = m.any_flex || f.present;
  m.front_assembly = body_data(v.front_assembly);
  m.front_unsprung = BodyDataT<S>{};
  m.front_unsprung.mass = v.fork.unsprung_mass;
  m.front_unsprung.cg = {v.fork.unsprung_cg_normal, S(0.0), v.fork.unsprung_cg_along};
  to_matrix(v.fork.unsprung_inertia, m.front_unsprung.inertia);
  m.swingarm = body_data(v.swingarm.body);
  m.total_mass = m.chassis.mass + (m.has_rider_body ? m.rider_body.mass : S(0.0)) + m.front_assembly.mass + m.front_unsprung.mass + m.swingarm.mass +
                 v.front_wheel.mass + v.rear_wheel.mass;
  const S e = v.steering_head.rake;
  m.head = {v.steering_head.point.x, S(0.0), v.steering_head.point.z};
  m.steer_axis = {S(-1.0) * sin(e), S(0.0), cos(e)};
  m.fork_normal = {cos(e), S(0.0), sin(e)};
  m.front_radius = v.front_wheel.radius;
  m.rear_radius = v.rear_wheel.radius;
  m.front_crown = v.front_tire.crown_radius;
  m.rear_crown = v.rear_tire.crown_radius;
  if (v.transmission.drive == DriveType::shaft) {
    m.sprocket_radius = S(1.0);
    m.pinion_radius = S(static_cast<double>(v.transmission.pinion_teeth) / v.transmission.sprocket_teeth);
  } else {
    m.sprocket_radius = sprocket_radius(v.transmission.sprocket_teeth, v.transmission.chain_pitch);
    m.pinion_radius = sprocket_radius(v.transmission.pinion_teeth, v.transmission.chain_pitch);
  }
  if (v.rear_type == RearType::paralever) {
    // The torque arm's length at theta = 0 and the branch of the four-bar through psi = 0 there: the
    // sign of sin(-mu0) = -b0/rho0 (rear_suspension.hpp).
    const ParaleverT<S>& pl = v.paralever;
    const S tx = pl.torque_arm_housing_mount.x - pl.torque_arm_frame_mount.x;
    const S tz = pl.torque_arm_housing_mount.z - pl.torque_arm_frame_mount.z;
    m.torque_arm_length = la::sqrt(tx * tx + tz * tz);
    const S qx = S(-1.0) * v.swingarm.length - pl.torque_arm_frame_mount.x, qz = S(-1.0) * pl.torque_arm_frame_mount.z;
    const S rx = pl.torque_arm_housing_mount.x + v.swingarm.length, rz = pl.torque_arm_housing_mount.z;
    m.paralever_branch = ad::value(qx * rz - qz * rx) <= 0.0 ? 1.0 : -1.0;
  }
  if (v.shock.mount == ShockMount::linkage) {
    const RearLinkageT<S>& lk = v.rear_linkage;
    const S dx = lk.rocker_rod_point.x - lk.rocker_pivot.x, dz = lk.rocker_rod_point.z - lk.rocker_pivot.z;
    m.rocker_rod_radius = la::sqrt(dx * dx + dz * dz);
  }
  m.front_element_stroke = v.fork.stroke;
  if (v.front_type == FrontType::telelever) {
    // Lower ball joint at full extension L0 = H - l0 e0; the arm's length |L0 - P|; the branch: the
    // sign of sin(chi0), chi0 the angle about y from D = H - P to e0 (front_suspension.hpp).
    const TeleleverT<S>& tl = v.telelever;
    const S l0x = m.head.x - tl.lower_joint * m.steer_axis.x, l0z = m.head.z - tl.lower_joint * m.steer_axis.z;
    const S ax = l0x - tl.arm_pivot.x, az = l0z - tl.arm_pivot.z;
    m.telelever_arm_length = la::sqrt(ax * ax + az * az);
    const S sx = tl.shock_arm_mount.x - tl.shock_frame_mount.x, sz = tl.shock_arm_mount.z - tl.shock_frame_mount.z;
    m.telelever_shock_length = la::sqrt(sx * sx + sz * sz);
    const S dx = m.head.x - tl.arm_pivot.x, dz = m.head.z - tl.arm_pivot.z;
    const double sin_chi0 = ad::value(dz * m.steer_axis.x - dx * m.steer_axis.z);
    m.telelever_branch = sin_chi0 >= 0.0 ? 1.0 : -1.0;
    m.front_element_stroke = tl.shock_stroke;
  }
  if (v.front_type == FrontType::duolever) {
    // Ball joints at full extension U0 = H, L0 = H - l e0; the arms' lengths |U0 - P_U|, |L0 - P_L|;
    // the branch: the side of the line P_U-L0 that U0 is on (front_suspension.hpp).
    const DuoleverT<S>& dl = v.duolever;
    const S l0x = m.head.x - dl.lower_joint * m.steer_axis.x, l0z = m.head.z - dl.lower_joint * m.steer_axis.z;
    const S ux = m.head.x - dl.upper_arm_pivot.x, uz = m.head.z - dl.upper_arm_pivot.z;
    const S lx = l0x - dl.lower_arm_pivot.x, lz = l0z - dl.lower_arm_pivot.z;
    m.duolever_upper_arm = la::sqrt(ux * ux + uz * uz);
    m.duolever_lower_arm = la::sqrt(lx * lx + lz * lz);
    const S sx = dl.shock_arm_mount.x - dl.shock_frame_mount.x, sz = dl.shock_arm_mount.z - dl.shock_frame_mount.z;
    m.duolever_shock_length = la::sqrt(sx * sx + sz * sz);
    const S qx = l0x - dl.upper_arm_pivot.x, qz = l0z - dl.upper_arm_pivot.z;
    m.duolever_branch = ad::value(qx * uz - qz * ux) >= 0.0 ? 1.0 : -1.0;
    m.front_element_stroke = dl.shock_stroke;
  }
  m.steering_damping = v.steering_head.has_damper ? v.steering_head.damping : S(0.0);
  m.gravity = ad::value(v.gravity);
  m.shock_length_extended = v.shock.mount == ShockMount::curve ? (v.shock.curve.empty() ? S(0.0) : v.shock.curve[0])
                                                                : v.shock.length;
}

}  // namespace pitlane
