// Motorcycle magic-formula tyre forces (Pacejka 2002 structure with the Evangelou coefficient set,
// no shifts), templated on the scalar type.
//
// Inputs: load Fz > 0 (N), longitudinal slip kappa (SAE: > 0 driving), sideslip alpha (rad, > 0
// gives a force to the left), camber gamma (rad, > 0 leaning left). dfz = (Fz - Fz0)/Fz0.
//   Pure longitudinal:
//     Dx = (pDx1 + pDx2 dfz) Fz,  Kx = Fz (pKx1 + pKx2 dfz) exp(pKx3 dfz),  Bx = Kx/(pCx1 Dx),
//     Ex = (pEx1 + pEx2 dfz + pEx3 dfz^2)(1 - pEx4 sgn kappa),
//     Fx0 = Dx sin(pCx1 atan(Bx k - Ex (Bx k - atan(Bx k)))).
//   Pure lateral (camber and sideslip in one sine, as motorcycle fits do):
//     Kya = pKy1 Fz0 sin(pKy2 atan(Fz/((pKy3 + pKy4 g^2) Fz0))) / (1 + pKy5 g^2),
//     Kyg = (pKy6 + pKy7 dfz) Fz,  Dy = pDy1 Fz,  By = Kya/(pCy1 Dy),  Bg = Kyg/(pCy2 Dy),
//     Ey = pEy1 + pEy2 g^2 + pEy4 g sgn(alpha),
//     Fy0 = Dy sin(pCy1 atan(By a - Ey (By a - atan(By a))) + pCy2 atan(Bg g - pEy5 (Bg g - atan(Bg g)))).
//   Combined slip (cosine weighting):
//     Gxa = cos(rCx1 atan(rBx1 cos(atan(rBx2 kappa)) alpha)),  Fx = Gxa Fx0,
//     Gyk = cos(rCy1 atan(rBy1 cos(atan(rBy2 (|alpha| - rBy3))) kappa)),  Fy = Gyk Fy0.
//   Pacejka writes (alpha - rBy3); |alpha| keeps the tyre mirror-symmetric, as a motorcycle tyre's
//   round profile is, so a right-hander is the mirror image of a left-hander.
// The load dependency of Dx and Dy is linear in Fz, so the forces vanish with the load.
#pragma once

#include "dual.hpp"
#include "pitlane/solver/vehicle.hpp"

namespace pitlane::tire {

using la::atan;
using la::cos;
using la::sin;
using la::exp;

template <class T>
struct Forces {
  T fx, fy;
  T dx, dy;  // peak values, for the utilisation of the grip
};

// Below this load (N) the curve shapes are those at this load and the forces scale linearly with
// the load, so they vanish (and extend to negative loads) smoothly, keeping the Jacobian alive for a
// wheel that is about to lift or starts a Newton iteration in the air.
inline constexpr double kMinLoad = 50.0;

template <class T>
inline T sgn(const T& x) {
  return T(ad::value(x) >= 0.0 ? 1.0 : -1.0);
}

// M is a MagicFormulaT of the parameters' scalar (double, or the same dual type as T).
template <class T, class M>
Forces<T> magic_formula(const M& p, const T& load, const T& kappa, const T& alpha, const T& gamma) {
  if (load < kMinLoad) {
    Forces<T> f = magic_formula(p, T(kMinLoad), kappa, alpha, gamma);
    const T k = load / kMinLoad;
    return {f.fx * k, f.fy * k, f.dx * k, f.dy * k};
  }
  const T& fz = load;
  const T dfz = (fz - p.fz0) / p.fz0;
  const T g2 = gamma * gamma;

  const T dx = (p.pdx1 + p.pdx2 * dfz) * fz;
  const T kx = fz * (p.pkx1 + p.pkx2 * dfz) * exp(p.pkx3 * dfz);
  const T bx = kx / (p.pcx1 * dx);
  const T ex = (p.pex1 + p.pex2 * dfz + p.pex3 * dfz * dfz) * (1.0 - p.pex4 * sgn(kappa));
  const T bxk = bx * kappa;
  const T fx0 = dx * sin(p.pcx1 * atan(bxk - ex * (bxk - atan(bxk))));

  const T kya = p.pky1 * p.fz0 * sin(p.pky2 * atan(fz / ((p.pky3 + p.pky4 * g2) * p.fz0))) / (1.0 + p.pky5 * g2);
  const T kyg = (p.pky6 + p.pky7 * dfz) * fz;
  const T dy = p.pdy1 * fz;
  const T by = kya / (p.pcy1 * dy);
  const T bg = kyg / (p.pcy2 * dy);
  const T ey = p.pey1 + p.pey2 * g2 + p.pey4 * gamma * sgn(alpha);
  const T bya = by * alpha;
  const T bgg = bg * gamma;
  const T fy0 = dy * sin(p.pcy1 * atan(bya - ey * (bya - atan(bya))) +
                         p.pcy2 * atan(bgg - p.pey5 * (bgg - atan(bgg))));

  const T gxa = cos(p.rcx1 * atan(p.rbx1 * cos(atan(p.rbx2 * kappa)) * alpha));
  const T gyk = cos(p.rcy1 * atan(p.rby1 * cos(atan(p.rby2 * (sgn(alpha) * alpha - p.rby3))) * kappa));
  return {gxa * fx0, gyk * fy0, dx, dy};
}

}  // namespace pitlane::tire
