// The built model (immutable, derived from a validated VehicleDescription), validation, parameter
// paths and setups.
#pragma once

#include <array>
#include <memory>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "pitlane/solver/error.hpp"
#include "pitlane/solver/vehicle.hpp"

namespace pitlane {

template <class S>
struct Vec3T {
  S x = 0.0, y = 0.0, z = 0.0;
};
using Vec3d = Vec3T<double>;

// Rigid-body data in the body's own axes, ready for the kinematic model.
template <class S>
struct BodyDataT {
  S mass = 0.0;
  Vec3T<S> cg;            // in the axes of the body it is given in (see Model)
  S inertia[3][3]{};      // about the cg
};
using BodyData = BodyDataT<double>;

// The optional coordinates of the equations of motion: structural compliance and the rider's upper
// body (docs/model.md, "Structural compliance and the rider's body"). Each exists only when the
// vehicle declares it; the trim and a vehicle without them have none.
inline constexpr int kFlexCount = 5;
enum FlexCoordinate : int { flex_fork_bending, flex_head_torsion, flex_swingarm_torsion, flex_rider_lean, flex_rider_yaw };
inline constexpr std::array<const char*, kFlexCount> kFlexNames = {"fork_bending", "head_torsion", "swingarm_torsion",
                                                                   "rider_lean", "rider_yaw"};
template <class S>
struct FlexJointT {
  bool present = false;
  S stiffness = 0.0, damping = 0.0;  // N m/rad, N m s/rad
};

// Everything the equilibrium needs, in SI, computed once from the description. Templated on the
// scalar of the parameters: double for trims, dual numbers for exact sensitivities to parameters.
struct TrimSeed;

template <class S>
struct ModelT {
  VehicleDescriptionT<S> description;

  S total_mass = 0.0;
  BodyDataT<S> chassis;         // frame + rider, frame coordinates
  BodyDataT<S> front_assembly;  // frame coordinates at zero steer
  BodyDataT<S> front_unsprung;  // cg relative to the axle in fork axes (normal, lateral, along)
  BodyDataT<S> swingarm;        // swingarm axes

  Vec3T<S> head;               // steering-head point, frame coordinates
  Vec3T<S> steer_axis;         // unit, upward along the steering axis
  Vec3T<S> fork_normal;        // unit, perpendicular to the axis, forward

  S front_radius = 0.0, rear_radius = 0.0;
  S front_crown = 0.0, rear_crown = 0.0;

  // Chain: pitch radii. Shaft: 1 m and pinion/crown teeth m, so that the strand "tension" of the
  // balance is the crown wheel's torque per metre and the pinion's "torque" the shaft's.
  S sprocket_radius = 0.0, pinion_radius = 0.0;

  // Swingarm angle (rad, rotation about the frame's y, > 0 raises the axle) at full extension, and
  // for a linkage the branch of the rocker's circle intersection that the given geometry is on.
  S swingarm_angle_extended = 0.0;
  double linkage_branch = 1.0;
  S rocker_rod_radius = 0.0;  // |rod point - rocker pivot|
  S shock_length_extended = 0.0;

  S steering_damping = 0.0;  // N m s/rad
  S front_element_stroke = 0.0;
  // Telelever: the A-arm's length, the shock's eye-to-eye length at full extension, and the sign of
  // the closure's branch (front_suspension.hpp).
  S telelever_arm_length = 0.0, telelever_shock_length = 0.0;
  double telelever_branch = 1.0;
  // Duolever: the arms' lengths (pivot to ball joint), the shock's eye-to-eye length at full
  // extension, and the four-bar's branch (front_suspension.hpp).
  S duolever_upper_arm = 0.0, duolever_lower_arm = 0.0, duolever_shock_length = 0.0;
  double duolever_branch = 1.0;
  // Paralever: the torque arm's length and the four-bar's branch (rear_suspension.hpp).
  S torque_arm_length = 0.0;
  double paralever_branch = 1.0;  // stroke of the front suspension's element (the fork's, a telelever's shock's)
  double gravity = 9.80665;

  // Optional coordinates (kFlexCount), and where they turn: the fork's bending point above the axle
  // along the legs (m), the head torsion's axis point (frame coordinates), the rider's upper body (a
  // part of the rider taken out of `chassis`) and its hinge (frame coordinates).
  std::array<FlexJointT<S>, kFlexCount> flex{};
  bool any_flex = false;
  S fork_bending_height = 0.0;
  Vec3T<S> head_torsion_point;
  bool has_rider_body = false;
  BodyDataT<S> rider_body;  // frame coordinates and axes
  Vec3T<S> rider_hinge;

  // The trim's equations linearised at rest, in both effort modes (trim.cpp): the first matrix of
  // a trim's Newton iterations where no neighbouring solution gives one. Null where there is no
  // trim at rest (and in models of dual numbers).
  std::shared_ptr<const TrimSeed> trim_seed;
};
using Model = ModelT<double>;

// Checks every value of the description; every problem is reported, not the first only.
std::vector<Issue> validate_vehicle(const VehicleDescription& vehicle);
// Only the checks of each value on its own (finite, positive, ...), not those between fields: for
// a reader that has had to leave defaults in place of missing values, whose cross checks would
// blame fields the user got right.
std::vector<Issue> validate_fields(const VehicleDescription& vehicle);

// Validates and builds. Errors: "invalid_vehicle" with the issues.
Result<Model> build_model(const VehicleDescription& vehicle);
// Builds a vehicle that differs from a validated model's in a few values within checked bounds
// (an optimiser's step): re-derives everything and re-solves the rear geometry from the previous
// full-extension angle, checking only that geometry. Much cheaper than build_model.
Result<Model> rebuild_model(const Model& previous, const VehicleDescription& vehicle);

// Whether a model declares an idealisation the trim does not solve (the vehicle's "idealisation"
// section: rigid rolling tyres, massless parts; idealised.hpp): such a vehicle has no trim
// (solve_trim answers idealised_vehicle). Rigid coordinates alone (the "rigid" list, suspensions
// "rigid") keep the trim: the equations of motion lock them where it puts them (dynamics.hpp).
// idealisation_summary: the declaration in words.
bool is_idealised(const Model& model);
std::string idealisation_summary(const Model& model);

// Numeric parameter paths of a description ("fork.spring.preload", "shock.stroke", ...).
struct ParameterInfo {
  std::string path;
  Unit unit = Unit::none;
  Check check = Check::any;
};
std::vector<ParameterInfo> list_parameters(VehicleDescription& vehicle);
Result<double> get_parameter(const VehicleDescription& vehicle, const std::string& path);
Result<void> set_parameter(VehicleDescription& vehicle, const std::string& path, double value);

// A setup: overrides of parameters by path.
using Setup = std::map<std::string, double>;

enum class SetupMode {
  pit_lane,     // only the vehicle's adjustables, within their range, steps and catalogues
  development,  // any numeric parameter
};

// Applies a setup, checking every override; errors: "invalid_setup" with an issue per bad path.
Result<VehicleDescription> apply_setup(const VehicleDescription& vehicle, const Setup& setup,
                                       SetupMode mode = SetupMode::pit_lane);

// The settable value nearest to `value` for an adjustable (its step grid or catalogue, in range).
double nearest_settable(const Adjustable& adjustable, double value);
const Adjustable* find_adjustable(const VehicleDescription& vehicle, const std::string& path);

}  // namespace pitlane
