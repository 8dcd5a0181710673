// Exact trim sensitivities: the Jacobian in the state from Dual<11> with double parameters, the
// derivatives in the parameters from Dual<8> with the state held, combined by the implicit
// function theorem.
#include "pitlane/solver/sensitivity.hpp"

#include <Eigen/Dense>

#include "equilibrium.hpp"
#include "promote.hpp"

namespace pitlane {

namespace {

constexpr int kChunk = 8;  // parameters differentiated per pass


}  // namespace

Result<TrimSensitivity> trim_sensitivity(const Model& m, const TrimResult& trim, const std::vector<std::string>& parameters) {
  if (!trim.ok()) return fail("not_converged", "sensitivities need a converged trim: " + trim.message);
  const Condition& c = trim.condition;
  const TrimState& x = trim.state;
  const double mode = eq::mode_of(x);

  // In the state: J = dr/dx and dq/dx.
  using DX = ad::Dual<kUnknowns>;
  std::array<DX, kUnknowns> xd, rd;
  for (int i = 0; i < kUnknowns; ++i) xd[i] = DX::variable(x[i], i);
  eq::Outputs<DX> od;
  eq::equilibrium<DX>(m, c, xd, rd, &od, mode);
  const auto qd = eq::quantities_of(od, xd);
  Eigen::Matrix<double, kUnknowns, kUnknowns> jac;
  Eigen::Matrix<double, kQuantityCount, kUnknowns> qx;
  for (int i = 0; i < kUnknowns; ++i)
    for (int k = 0; k < kUnknowns; ++k) jac(i, k) = rd[i].d[k];
  for (int q = 0; q < kQuantityCount; ++q)
    for (int k = 0; k < kUnknowns; ++k) qx(q, k) = qd[q].d[k];
  const Eigen::PartialPivLU<Eigen::Matrix<double, kUnknowns, kUnknowns>> lu(jac);

  TrimSensitivity out;
  out.parameters = parameters;
  for (size_t start = 0; start < parameters.size(); start += kChunk) {
    const size_t n = std::min<size_t>(kChunk, parameters.size() - start);
    const std::vector<std::string> chunk(parameters.begin() + start, parameters.begin() + start + n);
    using DP = ad::Dual<kChunk>;
    ModelT<DP> mp;
    std::string bad;
    if (!promote::promote_model<kChunk>(m, chunk, mp, bad))
      return fail("unknown_parameter", "'" + bad + "' is not a continuous numeric parameter of the vehicle",
                  {{bad, "no derivative: not a continuous numeric parameter"}});
    // In the parameters, the state held: dr/dp and dq/dp.
    std::array<DP, kUnknowns> xp, rp;
    for (int i = 0; i < kUnknowns; ++i) xp[i] = DP(x[i]);
    eq::Outputs<DP> op;
    eq::equilibrium<DP>(mp, c, xp, rp, &op, mode);
    const auto qp = eq::quantities_of(op, xp);
    for (size_t k = 0; k < n; ++k) {
      Eigen::Matrix<double, kUnknowns, 1> drdp;
      for (int i = 0; i < kUnknowns; ++i) drdp[i] = rp[i].d[k];
      const Eigen::Matrix<double, kUnknowns, 1> dxdp = -lu.solve(drdp);
      const Eigen::Matrix<double, kQuantityCount, 1> dq = qx * dxdp;
      Quantities qk{};
      TrimState sk{};
      for (int q = 0; q < kQuantityCount; ++q) qk[q] = dq[q] + qp[q].d[k];
      for (int i = 0; i < kUnknowns; ++i) sk[i] = dxdp[i];
      out.quantity.push_back(qk);
      out.state.push_back(sk);
    }
  }
  return out;
}

}  // namespace pitlane
