// The one kinematic and force model of the motorcycle: positions, velocities and accelerations of
// its six bodies from the generalised coordinates and speeds, the applied and inertial loads, and
// the eleven generalised-force balances of Kane's method (d'Alembert's principle projected on the
// partial velocities). Templated on the scalar (double for values, ad::Dual<N> for exact
// Jacobians). The trim (equilibrium.hpp) and the equations of motion (dynamics.cpp) are both callers
// of balance(): the trim with the quasi-steady motion, the dynamics with any motion. The equations
// are written out in docs/model.md ("Equations of motion").
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <type_traits>
#include <utility>

#include "dual.hpp"
#include "pitlane/solver/model.hpp"
#include "pitlane/solver/trim.hpp"
#include "front_suspension.hpp"
#include "rear_suspension.hpp"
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

// The generalised coordinates that the balances depend on (horizontal position, heading and the
// wheels' spin angles are cyclic): pivot height, attitude, steer, fork travel, swingarm angle.
// The optional coordinates (structural compliance, the rider's upper body: kFlexCount, model.hpp)
// follow; they are 0 where the vehicle does not have them, and always in the trim.
template <class T>
struct Configuration {
  T height{}, roll{}, pitch{}, yaw{}, steer{}, fork{}, swingarm{};
  std::array<T, kFlexCount> flex{};
};

// Generalised speeds (or their time derivatives), world axes at the instant: the pivot's velocity,
// the chassis's angular velocity, the joint rates, the wheels' spin rates relative to their carriers
// (> 0 rolling forward). These are Kane's quasi-velocities; the balance rows are their projections.
// The optional coordinates' rates follow (Speeds::flex); a balance row of each, when asked.
inline constexpr int kSpeeds = 11;
inline constexpr int kMaxSpeeds = kSpeeds + kFlexCount;
enum Speed : int { s_vx, s_vy, s_vz, s_wx, s_wy, s_wz, s_steer, s_fork, s_swingarm, s_spin_front, s_spin_rear };

// A is the scalar of the angular and joint rates: T in general; double for a motion whose rotation
// is known in advance (the trim's), which then has no joint motion and costs no derivatives.
template <class T, class A = T>
struct Speeds {
  Vec3<T> v{};
  Vec3<A> w{};
  A steer{}, fork{}, swingarm{};
  T spin_front{}, spin_rear{};
  std::array<T, kFlexCount> flex{};  // rates of the optional coordinates (0 in the trim)
};

// Motion at the instant: the speeds u, their inertial time derivatives du (du.v the pivot's
// acceleration, du.w the chassis's angular acceleration). The flags let a caller whose motion has no
// rotation or no joint motion (the trim in straight running) skip terms that are exactly zero.
template <class T, class A = T>
struct Motion {
  Speeds<T, A> u, du;
  bool rotating = true;  // u.w or du.w nonzero
  bool joints = true;    // a joint rate (steer, fork, swingarm) nonzero; never with A != T
};

// Everything a trim reports, in the scalar of the evaluation (derivatives of quantities come from
// evaluating it in dual numbers).
template <class T>
struct Outputs {
  Vec3<T> front_contact, rear_contact, cog, head_world, steer_axis_world;
  Vec3<T> front_axle, rear_axle, front_axle_frame, rear_axle_frame;
  T front_load{}, rear_load{}, front_fx{}, rear_fx{}, front_fy{}, rear_fy{};
  T front_camber{}, rear_camber{}, front_sideslip{}, rear_sideslip{};
  T front_slip_ratio{}, rear_slip_ratio{};
  T front_dx = 1.0, front_dy = 1.0, rear_dx = 1.0, rear_dy = 1.0;
  T front_spring{}, front_stop{}, rear_spring{}, rear_stop{};
  T front_element_travel{};  // the front element's compression (the fork's travel; a telelever's shock's)
  // Shaft drive; a paralever's housing pivot and torque arm ends in the road frame.
  bool shaft = false, has_housing = false;
  Vec3<T> housing_pivot_world, torque_arm_frame_world, torque_arm_housing_world;
  // A front linkage's points in the road frame (front_suspension.hpp): arm joint, arm pivot, shock eyes.
  bool has_front_arm = false, has_front_upper_arm = false;
  Vec3<T> front_arm_joint_world, front_arm_pivot_world, front_shock_top_world, front_shock_bottom_world;
  Vec3<T> front_upper_arm_pivot_world;  // a duolever's (its upper joint is the head point)
  T shock_travel{}, wheel_travel{};
  T chain_upper{}, chain_lower{}, drive_torque{}, front_brake{}, rear_brake{};
  Vec3<T> chain_t1, chain_t2;  // upper strand tangent points, frame coordinates (x, z in .x, .z)
  Vec3<T> pivot, pinion_world, chain_t1_world, chain_t2_world;
  // Suspension points in the road frame (see RearGeometry): shock eyes, rocker pivot, rod ends.
  bool has_shock_points = false, has_linkage_points = false;
  Vec3<T> shock_top_world, shock_bottom_world, rocker_pivot_world, rod_rocker_world, rod_mount_world;
  T squat_angle{}, caster{}, normal_trail{}, trail{};
  // Accelerations of the wheel centres (world, m/s^2) and the contact points' carrier velocities.
  Vec3<T> front_axle_acc, rear_axle_acc;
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
template <class S>
inline std::array<double, kSpeeds> row_scales(const ModelT<S>& m) {
  const Scales s = residual_scales(m);
  return {s.force, s.force, s.force, s.moment, s.moment, s.moment, s.steer, s.force, s.swingarm, s.wheel, s.wheel};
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

// Where a toroidal tyre touches the road and how hard (see docs/model.md, "Tyres").
template <class T>
struct Contact {
  Vec3<T> contact, axis, w, heading, lateral;  // contact point, spin axis, axle, road directions
  T load, camber, rho;
};

template <class T, class S>
Contact<T> contact_at(const Vec3<T>& axle, const Vec3<T>& axis, const S& radius, const S& crown, const TireT<S>& tire) {
  Contact<T> s;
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
  s.heading = normalized(cross(axis, ez));
  s.lateral = cross(ez, s.heading);
  s.rho = norm(axle - s.contact);
  return s;
}

// The tyre's state as the balance uses it: its contact, slips, forces and the wheel's spin.
template <class T>
struct TireState {
  Vec3<T> contact, force, axis, w;  // contact point, force on the wheel, spin axis, axle
  T load, fx, fy, camber, sideslip, slip_ratio, rho, spin, spin_rate;
  T dx, dy;
};

// The forces of the magic formula at the contact for given slips.
template <class T, class S>
TireState<T> tire_forces(const Contact<T>& c, const TireT<S>& tire, const T& kappa, const T& alpha) {
  TireState<T> s;
  s.contact = c.contact;
  s.axis = c.axis;
  s.w = c.w;
  s.load = c.load;
  s.camber = c.camber;
  s.rho = c.rho;
  s.sideslip = alpha;
  s.slip_ratio = kappa;
  const auto f = tire::magic_formula(tire.mf, s.load, kappa, alpha, s.camber);
  s.fx = f.fx;
  s.fy = f.fy;
  s.dx = f.dx;
  s.dy = f.dy;
  const Vec3<T> ez{T(0.0), T(0.0), T(1.0)};
  s.force = s.load * ez + f.fx * c.heading + f.fy * c.lateral;
  return s;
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

// What closes the balance: the slips and spins of the tyres, the drive and brake loads and the
// rider's steering torque. The trim (equilibrium.hpp) takes them from its unknowns; the equations of
// motion (dynamics.cpp) from the state and the inputs. A Closure provides
//   TireState<T> tire(int wheel /*0 front, 1 rear*/, const Contact<T>&, const Vec3<T>& v_contact,
//                     const Vec3<T>& cog, const T& spin, const T& spin_rate)
//       the tyre forces at the contact, given the velocity of the contact as a point of the wheel's
//       carrier; `spin`, `spin_rate` are the motion's own (the trim's closure returns those its slips
//       imply in .spin/.spin_rate, the dynamics' the state's);
//   Drive<T> drive(const Strands<T>&)   chain strand tensions and brake torques;
//   T steer_torque()        the rider's torque on the bars about the steering axis;
//   bool rolling()          whether rolling resistance acts (the vehicle moves);
//   T aero_speed()          the speed that scales the aerodynamic forces (of the centre of mass);
//   std::pair<T, T> engine(const TireState<T>& rear)   the crank's spin rate and its derivative
//                           (called only for a vehicle with a driveline).
// The chain's strands where they leave the sprocket: tangent points and unit directions towards the
// pinion (world).
template <class T>
struct Strands {
  Vec3<T> upper_point, upper_dir, lower_point, lower_dir;
};

template <class T>
struct Drive {
  T chain_upper{}, chain_lower{}, brake_front{}, brake_rear{};
  // Damping of the steering (N m s/rad) is in the model; these are the inputs' loads only.
};

// The eleven generalised-force balances (unscaled: N for rows 0-2 and 7, N m for the others) at a
// configuration and motion: sum over the bodies of (applied + inertial) loads projected on each
// speed's partial velocities. Zero for a motion the model can have; -dR/d(du) is the mass matrix.
//   rows 0-2: the whole vehicle's forces (world axes)     rows 3-5: its moments about the pivot
//   row 6: the front subsystem's moment about the steering axis, plus the rider's torque
//   row 7: the front travel's: the loads' virtual work through the carrier's motion per unit travel
//          (a fork: the force along its legs on the unsprung mass and wheel; a telelever or duolever:
//          the whole front's, which turns and moves with the travel), less the element's
//   row 8: the rear subsystem's moment about the pivot axis, plus the shock's
//   rows 9, 10: the moments on each wheel about its axle, less its brake's
// Where the bodies are at a configuration: the kinematics of positions, written once for every
// analysis. Frame points p are at O + R p (docs/model.md, "Frames and signs").
template <class T, class S>
struct Pose {
  Mat3<T> rot;          // frame axes to world
  Vec3<T> origin;       // the swingarm pivot O
  Mat3<T> rs, rsa;      // steer rotation (frame axes), swingarm rotation
  Mat3<T> rwc;          // the rear wheel's carrier's rotation: the swingarm's, or a paralever's housing's
  susp::FrontKinematics<T> front;  // the front suspension (front_suspension.hpp), frame axes
  susp::RearKinematics<T> rear;    // the rear suspension (rear_suspension.hpp), frame axes
  Vec3<T> front_axle_f, rear_axle_f;       // frame coordinates
  Vec3<T> p_ch, p_fa, p_fu, p_fw, p_sa, p_rw;  // centres of mass (world): chassis, front assembly,
                                               // front unsprung, front wheel, swingarm, rear wheel
  Vec3<T> g;            // centre of mass of vehicle and rider
  Vec3<T> es_w, ey_w, head_w;  // steering axis, pivot axis, steering-head point (world)
  // The bodies' rotations (frame axes) where the optional coordinates turn them: the front unsprung
  // part and wheel (fork bending), the rear wheel (swingarm torsion: rear_wheel_rot e_y its axle),
  // and the wheels' spin axes (world).
  Mat3<T> front_unsprung_rot, rear_wheel_rot;
  Vec3<T> af_w, ar_w;
  Vec3<T> front_axle_carrier;  // world: the unbent carrier's axle (the travel's twist is about it)
  // Each optional coordinate's joint: a point and a unit axis (world) of the parent body about which
  // the child group turns (docs/model.md, "Structural compliance and the rider's body").
  std::array<Vec3<T>, kFlexCount> flex_point, flex_axis;
  // The rider's upper body: its rotation (frame axes) and centre of mass (world).
  Mat3<T> rider_rot;
  Vec3<T> p_rb;
};

// The front's kinematics (frame axes) turned by r about the point c: every point and direction of it.
template <class T>
void turn_front(susp::FrontKinematics<T>& k, const Mat3<T>& r, const Vec3<T>& c) {
  auto point = [&](Vec3<T>& p) { p = c + r * (p - c); };
  for (Vec3<T>* p : {&k.axle, &k.carrier_cg, &k.lower_joint, &k.arm_pivot, &k.shock_top, &k.shock_bottom, &k.pivot}) point(*p);
  for (Vec3<T>* v : {&k.v_s, &k.w_s, &k.dv_s, &k.dw_s, &k.steer_axis, &k.wa_s, &k.dwa_s, &k.va_s, &k.dva_s}) *v = r * *v;
  k.steer_rot = r * k.steer_rot;
  k.carrier_rot = r * k.carrier_rot;
}

template <class T, class S>
Pose<T, S> pose_of(const ModelT<S>& m, const Configuration<T>& q) {
  const VehicleDescriptionT<S>& d = m.description;
  Pose<T, S> p;
  // Attitude: yaw about road z, roll about x (> 0 leans left, hence the minus), pitch about y
  // (> 0 nose down).
  p.rot = attitude(q.yaw, q.roll, q.pitch);
  p.origin = {T(0.0), T(0.0), q.height};
  auto world = [&](const Vec3<T>& p_frame) { return p.origin + p.rot * p_frame; };
  // Front: the steered assembly and the wheel's carrier (front_suspension.hpp).
  const Vec3<S> head = v3(m.head);
  p.front = susp::front_kinematics(m, q.steer, q.fork);
  // Frame torsion at the steering head: the whole front turns by the torsion angle about the design's
  // fork normal (in the plane of symmetry, perpendicular to the steering axis) through the axis point.
  Vec3<T> head_f = p.front.pivot;  // the steered assembly's pivot (the head point but for a duolever)
  if (m.flex[flex_head_torsion].present) {
    const Vec3<T> tp = lift<T>(v3(m.head_torsion_point)), ta = lift<T>(v3(m.fork_normal));
    const Mat3<T> rt = la::rot_axis(ta, q.flex[flex_head_torsion]);
    turn_front(p.front, rt, tp);
    head_f = tp + rt * (head_f - tp);
    p.flex_point[flex_head_torsion] = world(tp);
    p.flex_axis[flex_head_torsion] = p.rot * ta;
  }
  p.rs = p.front.steer_rot;
  p.front_axle_f = p.front.axle;
  const Vec3<T> fa_cg_f = head_f + p.rs * (v3(m.front_assembly.cg) - head);
  const Vec3<T> fu_cg_f = p.front.carrier_cg;
  // Rear: the wheel's carrier about the pivot (rear_suspension.hpp).
  p.rear = susp::rear_kinematics(m, q.swingarm);
  p.rsa = p.rear.carrier_rot;
  p.rwc = p.rear.has_housing ? p.rear.housing_rot : p.rear.carrier_rot;
  p.rear_axle_f = p.rear.axle;
  const Vec3<T> sa_cg_f = p.rear.carrier_cg;
  p.front_unsprung_rot = p.front.carrier_rot;
  p.rear_wheel_rot = p.rwc;
  p.front_axle_carrier = world(p.front_axle_f);
  Vec3<T> fu_f = fu_cg_f;
  // Fork bending: the carrier and wheel turn by the bending angle about the carrier's x axis (normal
  // to the legs and the spin axis) through the point `height` above the axle along the legs.
  if (m.flex[flex_fork_bending].present) {
    const Vec3<T> b = p.front.carrier_rot.col(0);
    const Vec3<T> pb = p.front.axle + T(m.fork_bending_height) * p.front.carrier_rot.col(2);
    const Mat3<T> rb = la::rot_axis(b, q.flex[flex_fork_bending]);
    p.front_axle_f = pb + rb * (p.front.axle - pb);
    fu_f = pb + rb * (fu_cg_f - pb);
    p.front_unsprung_rot = rb * p.front.carrier_rot;
    p.flex_point[flex_fork_bending] = world(pb);
    p.flex_axis[flex_fork_bending] = p.rot * b;
  }
  // Swingarm torsion: the rear wheel turns about its carrier's x axis (along the arm) through the axle.
  if (m.flex[flex_swingarm_torsion].present) {
    const Vec3<T> b = p.rwc.col(0);
    p.rear_wheel_rot = la::rot_axis(b, q.flex[flex_swingarm_torsion]) * p.rwc;
    p.flex_point[flex_swingarm_torsion] = world(p.rear_axle_f);
    p.flex_axis[flex_swingarm_torsion] = p.rot * b;
  }
  p.p_ch = world(lift<T>(v3(m.chassis.cg)));
  p.p_fa = world(fa_cg_f);
  p.p_fu = world(fu_f);
  p.p_fw = world(p.front_axle_f);
  p.p_sa = world(sa_cg_f);
  p.p_rw = world(p.rear_axle_f);
  const T m_ch(m.chassis.mass), m_fa(m.front_assembly.mass), m_fu(m.front_unsprung.mass);
  const T m_sa(m.swingarm.mass), m_fw(d.front_wheel.mass), m_rw(d.rear_wheel.mass);
  Vec3<T> moment = m_ch * p.p_ch + m_fa * p.p_fa + m_fu * p.p_fu + m_fw * p.p_fw + m_sa * p.p_sa + m_rw * p.p_rw;
  // The rider's upper body: a lean about the frame's -x (> 0 leans left, as roll does) through the
  // hinge, then a yaw about the leaned body's z (> 0 turns left).
  if (m.has_rider_body) {
    const Vec3<T> hinge = lift<T>(v3(m.rider_hinge));
    const Vec3<T> ex{T(-1.0), T(0.0), T(0.0)}, ez{T(0.0), T(0.0), T(1.0)};
    const Mat3<T> rl = la::rot_axis(ex, q.flex[flex_rider_lean]);
    const Vec3<T> yaw_axis = rl * ez;
    p.rider_rot = la::rot_axis(yaw_axis, q.flex[flex_rider_yaw]) * rl;
    p.p_rb = world(hinge + p.rider_rot * (lift<T>(v3(m.rider_body.cg)) - hinge));
    p.flex_point[flex_rider_lean] = p.flex_point[flex_rider_yaw] = world(hinge);
    p.flex_axis[flex_rider_lean] = p.rot * ex;
    p.flex_axis[flex_rider_yaw] = p.rot * yaw_axis;
    moment += T(m.rider_body.mass) * p.p_rb;
  }
  p.g = (T(1.0) / T(m.total_mass)) * moment;
  p.es_w = p.rot * p.front.steer_axis;
  p.ey_w = p.rot * p.rear.w_s;
  p.af_w = p.rot * p.front_unsprung_rot.col(1);
  p.ar_w = p.rot * p.rear_wheel_rot.col(1);
  p.head_w = world(head_f);
  return p;
}

// The two tyres' contacts at a pose (front, rear): their geometry and radial loads.
template <class T, class S>
std::pair<Contact<T>, Contact<T>> contacts_of(const ModelT<S>& m, const Pose<T, S>& ps) {
  const bool torsion = m.flex[flex_swingarm_torsion].present;
  return {contact_at(ps.p_fw, ps.af_w, m.front_radius, m.front_crown, m.description.front_tire),
          contact_at(ps.p_rw, torsion ? ps.ar_w : ps.ey_w, m.rear_radius, m.rear_crown, m.description.rear_tire)};
}

template <class T, class S, class A, class Closure>
void balance(const ModelT<S>& m, const Configuration<T>& q, const Pose<T, S>& ps, const Motion<T, A>& mo,
             Closure& closure, std::array<T, kSpeeds>& res, Outputs<T>* out,
             std::array<T, kFlexCount>* flex_rows = nullptr) {
  constexpr bool kJoints = std::is_same_v<A, T>;  // else the joints are at rest (see Motion)
  const VehicleDescriptionT<S>& d = m.description;
  const T& th = q.swingarm;
  const Speeds<T, A>& u = mo.u;
  const Speeds<T, A>& du = mo.du;
  const Mat3<T>& rot = ps.rot;
  const Vec3<T>& origin = ps.origin;
  auto world = [&](const Vec3<T>& p_frame) { return origin + rot * p_frame; };
  const Vec3<S> ns = v3(m.fork_normal);
  const Mat3<T>& rs = ps.rs;
  const Mat3<T>& rsa = ps.rsa;
  const Vec3<T>& front_axle_f = ps.front_axle_f;
  const Vec3<T>& rear_axle_f = ps.rear_axle_f;
  const T arm(d.swingarm.length);
  const Vec3<T>&p_ch = ps.p_ch, &p_fa = ps.p_fa, &p_fu = ps.p_fu, &p_fw = ps.p_fw, &p_sa = ps.p_sa, &p_rw = ps.p_rw;
  const Vec3<T>& g = ps.g;
  const WheelT<S>& fwd = d.front_wheel;
  const WheelT<S>& rwd = d.rear_wheel;
  const T m_ch(m.chassis.mass), m_fa(m.front_assembly.mass), m_fu(m.front_unsprung.mass);
  const T m_sa(m.swingarm.mass), m_fw(fwd.mass), m_rw(rwd.mass);

  // Angular velocities and accelerations of the bodies (world). The front assembly and the front
  // unsprung mass turn with the steer about e_s; the swingarm about the pivot axis e_y; the wheels
  // spin about their axles relative to their carriers.
  const Vec3<T>& es_w = ps.es_w;
  const Vec3<T>& ey_w = ps.ey_w;
  const Vec3<A>& w_ch = u.w;
  const Vec3<A>& al_ch = du.w;
  // A steering axis that tilts with the travel (front_suspension.hpp) turns the front assembly by
  // s' wa_s about the head as well: its angular acceleration gets s'' wa_s + s'^2 dwa_s and, as e_s
  // turns with it, delta' s' (wa_s x e_s).
  const susp::FrontKinematics<T>& fk = ps.front;
  // Frame torsion at the head (an optional coordinate): the front hangs on the head, which turns
  // relative to the frame by gamma about t: w_h = w + gamma' t, al_h = al + gamma'' t + w x gamma' t.
  const bool head_twist = m.flex[flex_head_torsion].present;
  Vec3<A> w_h = w_ch, al_h = al_ch;
  if constexpr (kJoints) {
    if (head_twist && mo.joints) {
      const Vec3<T> tw = u.flex[flex_head_torsion] * ps.flex_axis[flex_head_torsion];
      w_h += tw;
      al_h += du.flex[flex_head_torsion] * ps.flex_axis[flex_head_torsion] + cross(w_ch, tw);
    }
  }
  Vec3<A> w_fa = w_h, al_fa = al_h, w_sa = w_ch, al_sa = al_ch;
  if constexpr (kJoints) {
    if (mo.joints) {
      w_fa += u.steer * es_w;
      al_fa += du.steer * es_w;
      w_sa += u.swingarm * ey_w;
      al_sa += du.swingarm * ey_w;
      if (mo.rotating || head_twist) al_fa += cross(w_h, u.steer * es_w);
      if (mo.rotating) al_sa += cross(w_ch, u.swingarm * ey_w);
      if (!fk.fixed_axis) {
        const Vec3<T> wa_w = rot * fk.wa_s;
        w_fa += u.fork * wa_w;
        al_fa += du.fork * wa_w + (u.fork * u.fork) * (rot * fk.dwa_s) + (u.steer * u.fork) * cross(wa_w, es_w);
        if (mo.rotating || head_twist) al_fa += cross(w_h, u.fork * wa_w);
      }
    }
  }
  const bool spinning_bodies = mo.rotating || mo.joints;
  // Velocity and acceleration of a point P of a body rotating with (w, al) about a point A of known
  // velocity and acceleration.
  auto point_acc = [&](const Vec3<T>& a_a, const Vec3<A>& w, const Vec3<A>& al, const Vec3<T>& r) {
    if (!spinning_bodies) return a_a;
    return a_a + cross(al, r) + cross(w, cross(w, r));
  };
  auto point_vel = [&](const Vec3<T>& v_a, const Vec3<A>& w, const Vec3<T>& r) {
    if (!spinning_bodies) return v_a;
    return v_a + cross(w, r);
  };
  const Vec3<T>& head_w = ps.head_w;
  // The steered assembly's pivot: a chassis point, plus its motion relative to the frame s' va_s
  // when it moves with the travel (a duolever's upper joint): velocity s' va_s, acceleration
  // s'' va_s + s'^2 dva_s and the Coriolis 2 w x s' va_s.
  Vec3<T> v_head = point_vel(u.v, w_ch, head_w - origin);
  Vec3<T> a_head = point_acc(du.v, w_ch, al_ch, head_w - origin);
  if constexpr (kJoints) {
    if (mo.joints && !fk.fixed_pivot) {
      const Vec3<T> va_w = rot * fk.va_s;
      v_head += u.fork * va_w;
      a_head += du.fork * va_w + (u.fork * u.fork) * (rot * fk.dva_s);
      if (mo.rotating) a_head += cross(T(2.0) * w_ch, u.fork * va_w);
    }
  }
  if (head_twist) {
    // The head as a point of the twisted head, from the axis point (a point of the frame; head
    // torsion is a telescopic fork's, whose pivot is fixed).
    const Vec3<T>& tp = ps.flex_point[flex_head_torsion];
    v_head = point_vel(point_vel(u.v, w_ch, tp - origin), w_h, head_w - tp);
    a_head = point_acc(point_acc(du.v, w_ch, al_ch, tp - origin), w_h, al_h, head_w - tp);
  }
  // Front assembly points (about the pivot); the unsprung mass slides along e_s on it.
  auto fa_vel = [&](const Vec3<T>& p) { return point_vel(v_head, w_fa, p - head_w); };
  auto fa_acc = [&](const Vec3<T>& p) { return point_acc(a_head, w_fa, al_fa, p - head_w); };
  // The carrier moves relative to the front assembly by the suspension's twist per unit travel rate
  // (world axes): at a point P, v_s + w_s x (P - axle).
  const Vec3<T> vs_w = rot * fk.v_s, ws_w = rot * fk.w_s;
  auto twist_at = [&](const Vec3<T>& p) {
    if (fk.constant_twist) return vs_w;
    return vs_w + cross(ws_w, p - ps.front_axle_carrier);
  };
  auto fu_vel = [&](const Vec3<T>& p) {
    Vec3<T> v = fa_vel(p);
    if constexpr (kJoints)
      if (mo.joints) v += u.fork * twist_at(p);
    return v;
  };
  auto fu_acc = [&](const Vec3<T>& p) {
    Vec3<T> a = fa_acc(p);
    if constexpr (kJoints) {
      if (mo.joints) {
        const Vec3<T> t = twist_at(p);
        a += du.fork * t + cross(T(2.0) * w_fa, u.fork * t);
        if (!fk.constant_twist) {
          const Vec3<T> r = p - ps.front_axle_carrier;
          const Vec3<T> dvs = rot * fk.dv_s, dws = rot * fk.dw_s;
          a += (u.fork * u.fork) * (dvs + cross(dws, r) + cross(ws_w, cross(ws_w, r)));
        }
      }
    }
    return a;
  };
  // The carrier's angular velocity and acceleration: the front assembly's plus the twist's turn.
  Vec3<A> w_fu = w_fa, al_fu = al_fa;
  if constexpr (kJoints) {
    if (mo.joints && !fk.constant_twist) {
      w_fu += u.fork * ws_w;
      al_fu += du.fork * ws_w + (u.fork * u.fork) * (rot * fk.dw_s) + cross(w_fa, u.fork * ws_w);
    }
  }
  // Fork bending (an optional coordinate): the carrier's loads and the wheel turn about the bending
  // axis b through B, a point of the carrier: w = w_fu + beta' b, al = al_fu + beta'' b + w_fu x beta' b,
  // points from B's motion as a point of the carrier.
  const bool bending = m.flex[flex_fork_bending].present;
  Vec3<A> w_fb = w_fu, al_fb = al_fu;
  Vec3<T> v_fb{}, a_fb{};
  if (bending) {
    const Vec3<T>& pb = ps.flex_point[flex_fork_bending];
    if constexpr (kJoints) {
      if (mo.joints) {
        const Vec3<T> bw = u.flex[flex_fork_bending] * ps.flex_axis[flex_fork_bending];
        w_fb += bw;
        al_fb += du.flex[flex_fork_bending] * ps.flex_axis[flex_fork_bending] + cross(w_fu, bw);
      }
    }
    v_fb = fu_vel(pb);
    a_fb = fu_acc(pb);
  }
  auto fb_vel = [&](const Vec3<T>& p) {
    return bending ? point_vel(v_fb, w_fb, p - ps.flex_point[flex_fork_bending]) : fu_vel(p);
  };
  auto fb_acc = [&](const Vec3<T>& p) {
    return bending ? point_acc(a_fb, w_fb, al_fb, p - ps.flex_point[flex_fork_bending]) : fu_acc(p);
  };
  auto sa_vel = [&](const Vec3<T>& p) { return point_vel(u.v, w_sa, p - origin); };
  auto sa_acc = [&](const Vec3<T>& p) { return point_acc(du.v, w_sa, al_sa, p - origin); };
  // The rear wheel's carrier: the swingarm, or a paralever's housing pinned to it at B and turning
  // by psi(theta) about y relative to the frame (rear_suspension.hpp): angular velocity
  // w + theta' psi' e_y, acceleration al + theta'' psi' e_y + theta'^2 psi'' e_y + w x theta' psi' e_y.
  const susp::RearKinematics<T>& rk = ps.rear;
  const Vec3<T> hb_w = rk.has_housing ? world(rk.housing_pivot) : origin;
  Vec3<A> w_rc = w_sa, al_rc = al_sa;
  if (rk.has_housing) {
    w_rc = w_ch;
    al_rc = al_ch;
    if constexpr (kJoints) {
      if (mo.joints) {
        const Vec3<T> hy = rk.housing_rate * ey_w;
        w_rc += u.swingarm * hy;
        al_rc += du.swingarm * hy + (u.swingarm * u.swingarm * rk.housing_rate_d) * ey_w;
        if (mo.rotating) al_rc += cross(w_ch, u.swingarm * hy);
      }
    }
  }
  const Vec3<T> v_hb = rk.has_housing ? sa_vel(hb_w) : Vec3<T>{}, a_hb = rk.has_housing ? sa_acc(hb_w) : Vec3<T>{};
  auto rc_vel = [&](const Vec3<T>& p) { return rk.has_housing ? point_vel(v_hb, w_rc, p - hb_w) : sa_vel(p); };
  auto rc_acc = [&](const Vec3<T>& p) { return rk.has_housing ? point_acc(a_hb, w_rc, al_rc, p - hb_w) : sa_acc(p); };
  // Swingarm torsion (an optional coordinate): the rear wheel turns relative to its carrier about the
  // arm's axis through the axle, which stays where it is.
  const bool torsion = m.flex[flex_swingarm_torsion].present;
  Vec3<A> w_rt = w_rc, al_rt = al_rc;
  Vec3<T> v_rt{}, a_rt{};
  if (torsion) {
    if constexpr (kJoints) {
      if (mo.joints) {
        const Vec3<T> bw = u.flex[flex_swingarm_torsion] * ps.flex_axis[flex_swingarm_torsion];
        w_rt += bw;
        al_rt += du.flex[flex_swingarm_torsion] * ps.flex_axis[flex_swingarm_torsion] + cross(w_rc, bw);
      }
    }
    v_rt = rc_vel(ps.p_rw);
    a_rt = rc_acc(ps.p_rw);
  }
  auto rt_vel = [&](const Vec3<T>& p) { return torsion ? point_vel(v_rt, w_rt, p - ps.p_rw) : rc_vel(p); };

  const double gravity = m.gravity;
  auto body_force = [&](const T& mb, const Vec3<T>& a) {
    return Vec3<T>{T(-1.0) * mb * a.x, T(-1.0) * mb * a.y, T(-1.0) * mb * (a.z + gravity)};
  };
  // d'Alembert moment of a rigid body, -(I al + w x I w), I = B I_b B^T in world axes.
  auto body_moment = [&](const Mat3<T>& b_rot, const BodyDataT<S>& b, const Vec3<A>& w, const Vec3<A>& al) {
    if (!spinning_bodies) return Vec3<T>{};
    const Mat3<S> ib = m3(b.inertia);
    auto iw = [&](const auto& x) { return b_rot * (ib * la::mul_transposed(b_rot, x)); };
    return Vec3<T>{} - (iw(al) + cross(w, iw(w)));
  };
  Mat3<T> fork_rot;  // B of the front unsprung mass: rot rs F (turned by the fork's bending)
  if (spinning_bodies) fork_rot = rot * ps.front_unsprung_rot;

  // Tyres: contact geometry, the velocity of the contact as a point of the carrier, and the forces
  // the closure gives there.
  const Vec3<T> af = ps.af_w;
  const Vec3<T> ar = torsion ? ps.ar_w : ey_w;
  const std::pair<Contact<T>, Contact<T>> contacts = contacts_of(m, ps);
  const Contact<T>&cf = contacts.first, &cr = contacts.second;
  const TireState<T> tf = closure.tire(0, cf, fb_vel(cf.contact), g, u.spin_front, du.spin_front);
  const TireState<T> tr = closure.tire(1, cr, rt_vel(cr.contact), g, u.spin_rear, du.spin_rear);

  // Wheel d'Alembert moment: a wheel is axisymmetric, I x = I_d x + (I_s - I_d)(a.x) a, its angular
  // velocity w_c + Omega a, its acceleration al_c + Omegadot a + w_c x Omega a;
  // moment -(I al + w x I w).
  auto wheel_moment = [&](const TireState<T>& ts, const WheelT<S>& wd, const Vec3<A>& wc, const Vec3<A>& alc) {
    const Vec3<T>& a = ts.axis;
    const T is(wd.spin_inertia), id(wd.diametral_inertia);
    if (!spinning_bodies) return Vec3<T>{} - (is * ts.spin_rate) * a;
    auto iw = [&](const auto& x) { return id * x + ((is - id) * dot(a, x)) * a; };
    const Vec3<T> w = wc + ts.spin * a;
    const Vec3<T> al = alc + ts.spin_rate * a + cross(wc, ts.spin * a);
    return Vec3<T>{} - (iw(al) + cross(w, iw(w)));
  };
  const double rr_on = closure.rolling() ? 1.0 : 0.0;
  const Vec3<T> rr_f = (T(-rr_on * d.front_tire.rolling_resistance) * tf.load * tf.rho) * af;
  const Vec3<T> rr_r = (T(-rr_on * d.rear_tire.rolling_resistance) * tr.load * tr.rho) * ar;

  // Chain strands, frame x-z plane: tangents to sprocket (rear axle) and pinion. A shaft has none:
  // its drive torque acts between the wheel and its carrier (the "strand" points are then the axle,
  // the directions towards the shaft's front joint).
  const bool shaft = d.transmission.drive == DriveType::shaft;
  const T rs_s(m.sprocket_radius), rs_p(m.pinion_radius);
  const T sx = rear_axle_f.x, sz = rear_axle_f.z;
  const T px(d.transmission.pinion_x), pz(d.transmission.pinion_z);
  const T ddx = px - sx, ddz = pz - sz;
  const T dlen = la::sqrt(ddx * ddx + ddz * ddz);
  const T dhx = ddx / dlen, dhz = ddz / dlen;
  const T sin_c = shaft ? T(0.0) : (rs_s - rs_p) / dlen;
  const T cos_c = la::sqrt(1.0 - sin_c * sin_c);
  auto strand = [&](double side, Vec3<T>& t1, Vec3<T>& dir) {
    if (shaft) {
      t1 = rear_axle_f;
      dir = Vec3<T>{dhx, T(0.0), dhz};
      return;
    }
    const T nx = side * cos_c * (T(-1.0) * dhz) + sin_c * dhx;
    const T nz = side * cos_c * dhx + sin_c * dhz;
    t1 = Vec3<T>{sx + rs_s * nx, T(0.0), sz + rs_s * nz};
    const Vec3<T> t2{px + rs_p * nx, T(0.0), pz + rs_p * nz};
    dir = normalized(t2 - t1);
  };
  Vec3<T> t1u, du_s, t1l, dl_s;
  strand(1.0, t1u, du_s);
  strand(-1.0, t1l, dl_s);
  const Vec3<T> t1u_w = world(t1u), t1l_w = world(t1l);
  const Strands<T> strands{t1u_w, rot * du_s, t1l_w, rot * dl_s};

  // Drive and brakes.
  const Drive<T> drive = closure.drive(strands);
  const T& chain_up = drive.chain_upper;
  const T& chain_lo = drive.chain_lower;
  const T& brake_f = drive.brake_front;
  const T& brake_r = drive.brake_rear;
  const Vec3<T> chain_force_u = chain_up * strands.upper_dir;
  const Vec3<T> chain_force_l = chain_lo * strands.lower_dir;

  // Suspension elements: springs, stops and dampers. The fork's compression rate is the fork
  // speed; the shock's is -dL/dtheta times the swingarm's rate.
  // The front element at its own compression c(s) (the fork's travel itself for a fork); its
  // generalised force on the travel is F dc/ds.
  const suspension::Force<T> fork_force =
      suspension::element_force(d.fork.spring, d.fork.stops, m.front_element_stroke, fk.element_travel);
  const suspension::RearGeometry<T> rear = suspension::rear_geometry(m, th);
  const T shock_travel = T(m.shock_length_extended) - rear.shock_length;
  const suspension::Force<T> shock_force = suspension::element_force(d.shock.spring, d.shock.stops, d.shock.stroke, shock_travel);
  T fork_total = fork_force.spring + fork_force.stop;  // along the element
  T shock_total = shock_force.spring + shock_force.stop;
  T steer_damping(0.0);
  if constexpr (kJoints) {
    if (mo.joints) {
      fork_total += suspension::damper_force(d.fork.damper, fk.element_ratio * u.fork);
      shock_total += suspension::damper_force(d.shock.damper, T(-1.0) * rear.dlength_dangle * u.swingarm);
      steer_damping = T(S(-1.0) * m.steering_damping) * u.steer;
    }
  }
  // Generalised force of the shock on the swingarm angle: F dL/dtheta (F compressive pushes apart).
  const T swingarm_shock_moment = shock_total * rear.dlength_dangle;

  // Aerodynamics at the centre of pressure: drag against the local velocity scaled by the speed of
  // the centre of mass, lift along the chassis's own z axis, in its plane of symmetry (docs/model.md).
  const Vec3<T> p_cp = world(Vec3<T>{T(d.aero.center.x), T(0.0), T(d.aero.center.z)});
  const T aero_scale = closure.aero_speed();  // |v_G|
  const Vec3<T> v_cp = point_vel(u.v, w_ch, p_cp - origin);
  const Vec3<T> lift_axis = rot * Vec3<T>{T(0.0), T(0.0), T(1.0)};
  const Vec3<T> f_aero = (T(-0.5) * aero_scale * T(d.aero.air_density * d.aero.cda)) * v_cp +
                         (T(0.5) * aero_scale * aero_scale * T(d.aero.air_density * d.aero.cla)) * lift_axis;

  // Accelerations of the centres of mass and the inertial loads.
  const Vec3<T> a_ch = point_acc(du.v, w_ch, al_ch, p_ch - origin);
  const Vec3<T> a_fa = fa_acc(p_fa), a_fu = fb_acc(p_fu), a_fw = fb_acc(p_fw);
  const Vec3<T> a_sa = sa_acc(p_sa), a_rw = torsion ? a_rt : rc_acc(p_rw);
  const Vec3<T> f_ch = body_force(m_ch, a_ch), f_fa = body_force(m_fa, a_fa), f_fu = body_force(m_fu, a_fu);
  const Vec3<T> f_fw = body_force(m_fw, a_fw), f_sa = body_force(m_sa, a_sa), f_rw = body_force(m_rw, a_rw);
  Mat3<T> fa_rot, sa_rot;
  if (spinning_bodies) {
    fa_rot = rot * rs;
    sa_rot = rot * rsa;
  }
  const Vec3<T> mo_ch = body_moment(rot, m.chassis, w_ch, al_ch);
  const Vec3<T> mo_fa = body_moment(fa_rot, m.front_assembly, w_fa, al_fa);
  const Vec3<T> mo_fu = body_moment(fork_rot, m.front_unsprung, w_fb, al_fb);
  const Vec3<T> mo_sa = body_moment(sa_rot, m.swingarm, w_sa, al_sa);
  const Vec3<T> mo_fw = wheel_moment(tf, fwd, w_fb, al_fb), mo_rw = wheel_moment(tr, rwd, w_rt, al_rt);

  // The rider's upper body (optional): it turns with the chassis, then leans by lambda about a_l
  // and yaws by psi about a_y through the hinge H: w = w_ch + lambda' a_l + psi' a_y,
  // al = al_ch + lambda'' a_l + w_ch x lambda' a_l + psi'' a_y + (w_ch + lambda' a_l) x psi' a_y.
  Vec3<T> f_rb{}, mo_rb{};
  if (m.has_rider_body) {
    const Vec3<T>& hinge = ps.flex_point[flex_rider_lean];
    Vec3<A> w_rb = w_ch, al_rb = al_ch;
    if constexpr (kJoints) {
      if (mo.joints) {
        const Vec3<T> wl = u.flex[flex_rider_lean] * ps.flex_axis[flex_rider_lean];
        const Vec3<T> wy = u.flex[flex_rider_yaw] * ps.flex_axis[flex_rider_yaw];
        al_rb += du.flex[flex_rider_lean] * ps.flex_axis[flex_rider_lean] + cross(w_ch, wl) +
                 du.flex[flex_rider_yaw] * ps.flex_axis[flex_rider_yaw] + cross(w_ch + wl, wy);
        w_rb += wl + wy;
      }
    }
    const Vec3<T> a_rb = point_acc(point_acc(du.v, w_ch, al_ch, hinge - origin), w_rb, al_rb, ps.p_rb - hinge);
    f_rb = body_force(T(m.rider_body.mass), a_rb);
    Mat3<T> rb_rot;
    if (spinning_bodies) rb_rot = rot * ps.rider_rot;
    mo_rb = body_moment(rb_rot, m.rider_body, w_rb, al_rb);
  }

  // The engine's rotating parts spin about the frame's y at the closure's rate (the trim's follows
  // the rear wheel through the chain): their d'Alembert moment on the chassis.
  Vec3<T> mo_engine{};
  if (d.transmission.has_driveline) {
    const auto [spin_e, spin_rate_e] = closure.engine(tr);
    const T ie(d.transmission.driveline.engine_inertia);
    mo_engine = Vec3<T>{} - ((ie * spin_rate_e) * ey_w + cross(w_ch, (ie * spin_e) * ey_w));
  }

  // Whole vehicle about the pivot.
  Wrench<T> all;
  all.couple(mo_engine);
  all.add(p_ch - origin, f_ch); all.couple(mo_ch);
  all.add(p_fa - origin, f_fa); all.couple(mo_fa);
  all.add(p_fu - origin, f_fu); all.couple(mo_fu);
  all.add(p_fw - origin, f_fw); all.couple(mo_fw);
  all.add(p_sa - origin, f_sa); all.couple(mo_sa);
  all.add(p_rw - origin, f_rw); all.couple(mo_rw);
  all.add(tf.contact - origin, tf.force); all.couple(rr_f);
  all.add(tr.contact - origin, tr.force); all.couple(rr_r);
  all.add(p_cp - origin, f_aero);
  if (m.has_rider_body) {
    all.add(ps.p_rb - origin, f_rb);
    all.couple(mo_rb);
  }

  // Front subsystem (front assembly, unsprung, wheel) about the steered assembly's pivot.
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
  if (!shaft) {
    back.add(t1u_w - origin, chain_force_u);
    back.add(t1l_w - origin, chain_force_l);
  }
  // A paralever: the wheel and its housing turn by psi' per unit theta about B, not by 1 about O.
  // With r the loads' wrench on the group (wheel, contact) its virtual work is
  // e_y . M(O) + (psi' - 1) e_y . M(B) (docs/model.md).
  T housing_extra(0.0);
  if (rk.has_housing) {
    Wrench<T> grp;
    grp.add(p_rw - hb_w, f_rw); grp.couple(mo_rw);
    grp.add(tr.contact - hb_w, tr.force); grp.couple(rr_r);
    housing_extra = (rk.housing_rate - 1.0) * dot(grp.m, ey_w);
  }

  res[0] = all.f.x;
  res[1] = all.f.y;
  res[2] = all.f.z;
  res[3] = all.m.x;
  res[4] = all.m.y;
  res[5] = all.m.z;
  res[6] = dot(front.m, es_w) + closure.steer_torque() + steer_damping;
  // The travel's generalised force: the carrier's loads projected on its twist (a slide: the force
  // along the legs), less the element's.
  if (fk.constant_twist) {
    res[7] = dot(f_fu + f_fw + tf.force, vs_w) - fork_total * fk.element_ratio;
  } else {
    res[7] = dot(f_fu, twist_at(p_fu)) + dot(f_fw, twist_at(p_fw)) + dot(tf.force, twist_at(tf.contact)) +
             dot(mo_fu + mo_fw + rr_f, ws_w) - fork_total * fk.element_ratio;
  }
  // A travel that tilts the steered assembly: every front body turns with it about the pivot; and
  // a pivot that moves with the travel carries them all along by va_s.
  if (!fk.fixed_axis) res[7] += dot(front.m, rot * fk.wa_s);
  if (!fk.fixed_pivot) res[7] += dot(front.f, rot * fk.va_s);
  res[8] = dot(back.m, ey_w) + swingarm_shock_moment + housing_extra;
  res[9] = dot(cross(tf.contact - tf.w, tf.force) + mo_fw + rr_f, af) - brake_f;
  // The optional coordinates' rows: the moment about the joint's axis of every load on the child
  // group, less the joint's spring (and damper, in motion).
  if (flex_rows != nullptr) {
    std::array<T, kFlexCount>& fr = *flex_rows;
    fr = {};
    auto spring_damper = [&](int k) {
      T r = T(-1.0) * T(m.flex[k].stiffness) * q.flex[k];
      if constexpr (kJoints)
        if (mo.joints) r = r - T(m.flex[k].damping) * u.flex[k];
      return r;
    };
    if (head_twist) {
      // Every front load about the axis point; the rider's torque and the steering damper act along
      // e_s, perpendicular to t, and do no work on gamma.
      const Vec3<T>& tp = ps.flex_point[flex_head_torsion];
      fr[flex_head_torsion] = dot(front.m + cross(head_w - tp, front.f), ps.flex_axis[flex_head_torsion]) +
                              spring_damper(flex_head_torsion);
    }
    if (bending) {
      const Vec3<T>& pb = ps.flex_point[flex_fork_bending];
      Wrench<T> grp;
      grp.add(p_fu - pb, f_fu); grp.couple(mo_fu);
      grp.add(p_fw - pb, f_fw); grp.couple(mo_fw);
      grp.add(tf.contact - pb, tf.force); grp.couple(rr_f);
      fr[flex_fork_bending] = dot(grp.m, ps.flex_axis[flex_fork_bending]) + spring_damper(flex_fork_bending);
    }
    if (torsion) {
      // The chain's pull lies in the frame's plane through the axle: no moment about the arm's axis.
      Wrench<T> grp;
      grp.couple(mo_rw);
      grp.add(tr.contact - p_rw, tr.force); grp.couple(rr_r);
      fr[flex_swingarm_torsion] = dot(grp.m, ps.flex_axis[flex_swingarm_torsion]) + spring_damper(flex_swingarm_torsion);
    }
    if (m.has_rider_body) {
      const Vec3<T> mh = cross(ps.p_rb - ps.flex_point[flex_rider_lean], f_rb) + mo_rb;
      for (int k : {int(flex_rider_lean), int(flex_rider_yaw)})
        if (m.flex[k].present) fr[k] = dot(mh, ps.flex_axis[k]) + spring_damper(k);
    }
  }
  if (shaft) {
    // The crown wheel's torque on the wheel (its reaction on the carrier turns with the wheel about
    // theta, so does no work on it; the shaft's own torque lies in the plane and has no y part).
    res[10] = dot(cross(tr.contact - tr.w, tr.force) + mo_rw + rr_r, ar) + (chain_up - chain_lo) * rs_s - brake_r;
  } else {
    res[10] = dot(cross(tr.contact - tr.w, tr.force) + mo_rw + rr_r + cross(t1u_w - tr.w, chain_force_u) +
                      cross(t1l_w - tr.w, chain_force_l), ar) - brake_r;
  }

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
  o.front_axle_acc = a_fw;
  o.rear_axle_acc = a_rw;
  o.front_load = tf.load; o.rear_load = tr.load;
  o.front_fx = tf.fx; o.rear_fx = tr.fx; o.front_fy = tf.fy; o.rear_fy = tr.fy;
  o.front_dx = tf.dx; o.front_dy = tf.dy; o.rear_dx = tr.dx; o.rear_dy = tr.dy;
  o.front_camber = tf.camber; o.rear_camber = tr.camber;
  o.front_sideslip = tf.sideslip; o.rear_sideslip = tr.sideslip;
  o.front_slip_ratio = tf.slip_ratio; o.rear_slip_ratio = tr.slip_ratio;
  o.front_spring = fork_force.spring; o.front_stop = fork_force.stop;
  o.front_element_travel = fk.element_travel;
  o.has_front_arm = fk.has_arm;
  if (fk.has_arm) {
    o.front_arm_joint_world = world(fk.lower_joint);
    o.front_arm_pivot_world = world(fk.arm_pivot);
    o.front_shock_top_world = world(fk.shock_top);
    o.front_shock_bottom_world = world(fk.shock_bottom);
  }
  o.has_front_upper_arm = fk.has_upper_arm;
  if (fk.has_upper_arm) o.front_upper_arm_pivot_world = world(fk.upper_arm_pivot);
  o.rear_spring = shock_force.spring; o.rear_stop = shock_force.stop;
  o.shock_travel = shock_travel;
  if (rk.has_housing)
    o.wheel_travel = rear_axle_f.z - susp::rear_kinematics(m, T(m.swingarm_angle_extended)).axle.z;
  else
    o.wheel_travel = arm * (la::sin(th) - T(la::sin(m.swingarm_angle_extended)));
  o.chain_upper = shaft ? T(0.0) : chain_up;
  o.chain_lower = shaft ? T(0.0) : chain_lo;
  o.shaft = shaft;
  o.drive_torque = (chain_up - chain_lo) * rs_s;
  o.front_brake = brake_f; o.rear_brake = brake_r;
  o.linkage_ok = rear.ok;
  o.chain_t1 = t1u;
  o.chain_t2 = t1u + du_s;  // a second point of the strand line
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
  o.has_housing = rk.has_housing;
  if (rk.has_housing) {
    o.housing_pivot_world = hb_w;
    o.torque_arm_frame_world = world(rk.torque_arm_frame);
    o.torque_arm_housing_world = world(rk.torque_arm_housing);
  }
  {
    // Pinion tangent point: along the strand from the sprocket's tangent point.
    const T len = la::sqrt((px - t1u.x) * (px - t1u.x) + (pz - t1u.z) * (pz - t1u.z) - rs_p * rs_p);
    o.chain_t2_world = shaft ? o.pinion_world : world(t1u + len * du_s);
  }

  // Road normal seen from the frame; its lean back from the frame's z in the plane of symmetry.
  const Vec3<T> ez{T(0.0), T(0.0), T(1.0)};
  const Vec3<T> ez_f = la::mul_transposed(rot, ez);
  const T nu = la::atan2(T(-1.0) * ez_f.x, ez_f.z);
  o.caster = T(d.steering_head.rake) + fk.rake_change - nu;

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
  if (!shaft) {
    // Lines: P = O + s (axle - O) and Q = t1 + t du; solve in x-z.
    const T ax1 = rear_axle_f.x, az1 = rear_axle_f.z;
    const T det = ax1 * (T(-1.0) * du_s.z) - az1 * (T(-1.0) * du_s.x);
    const T s_par = (t1u.x * (T(-1.0) * du_s.z) - t1u.z * (T(-1.0) * du_s.x)) / det;
    const T vx = s_par * ax1 - cr_f.x, vz = s_par * az1 - cr_f.z;
    o.squat_angle = la::atan2(vx * up_f.x + vz * up_f.z, vx * road_f.x + vz * road_f.z);
  } else {
    // Shaft: the drive torque is internal to the wheel and its carrier, so the thrust's line of no
    // squat moment runs from the contact through the carrier's instant centre relative to the frame:
    // the pivot for a swingarm; for a paralever where the arm's line O-B meets the torque arm's C-D
    // (at infinity, along the arm, for a parallelogram). The line taken forward from the contact.
    T vx = T(-1.0) * cr_f.x, vz = T(-1.0) * cr_f.z;  // to the pivot
    if (rk.has_housing) {
      const Vec3<T>& b = rk.housing_pivot;
      const Vec3<T> c = rk.torque_arm_frame, e = rk.torque_arm_housing - rk.torque_arm_frame;
      const T det = b.x * (T(-1.0) * e.z) - b.z * (T(-1.0) * e.x);
      const T scale = norm(b) * norm(e);
      if (std::abs(ad::value(det)) > 1e-9 * ad::value(scale)) {
        const T s_par = (c.x * (T(-1.0) * e.z) - c.z * (T(-1.0) * e.x)) / det;
        vx = s_par * b.x - cr_f.x;
        vz = s_par * b.z - cr_f.z;
      } else {
        vx = T(-1.0) * b.x;  // along the arm
        vz = T(-1.0) * b.z;
      }
    }
    if (ad::value(vx * road_f.x + vz * road_f.z) < 0.0) {
      vx = T(-1.0) * vx;
      vz = T(-1.0) * vz;
    }
    o.squat_angle = la::atan2(vx * up_f.x + vz * up_f.z, vx * road_f.x + vz * road_f.z);
  }
}

}  // namespace pitlane::eq
