// Exact sensitivities of a trim to vehicle parameters, by implicit differentiation through the
// equilibrium: dx/dp = -(dr/dx)^-1 dr/dp, dq/dp = dq/dx dx/dp + dq/dp|x, all derivatives from dual
// numbers through the one templated model.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "pitlane/solver/error.hpp"
#include "pitlane/solver/model.hpp"
#include "pitlane/solver/trim.hpp"

namespace pitlane {

struct TrimSensitivity {
  std::vector<std::string> parameters;
  // quantity[k][q]: d quantity q / d parameter k, SI units over SI units.
  std::vector<Quantities> quantity;
  // state[k][i]: d unknown i / d parameter k.
  std::vector<TrimState> state;
};

// For a converged trim of `model` (its condition and state). Errors: "unknown_parameter" for a path
// that is not a continuous numeric parameter (integers such as teeth counts have no derivative),
// "not_converged" for a trim that is not ok.
Result<TrimSensitivity> trim_sensitivity(const Model& model, const TrimResult& trim,
                                         const std::vector<std::string>& parameters);

}  // namespace pitlane
