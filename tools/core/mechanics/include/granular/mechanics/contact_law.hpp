#pragma once
// Contact laws as small value types (Appendix I, eqs. 21-28). THE REFERENCE CONVENTIONS:
//
//  Contact c between particles i and j: branch vector l = x_j + H^T shift - x_i, r = |l|,
//  unit normal n = l / r (from i to j), overlap delta = R_i + R_j - r. The contact exists while
//  delta > 0; a contact that opens forgets its tangential history.
//
//  Relative displacement of the contact point on j with respect to the one on i, accumulated since
//  the contact's reference (start of the increment, or its creation):
//      Delta = (l - l_ref) - (rho - rho_ref) x n,    rho = R_i theta_i + R_j theta_j
//  (theta the accumulated rotations; 2D: rho is a scalar about z and rho x n = rho (-n_y, n_x)).
//  Rolling without sliding (contact points moving together) gives Delta_t = 0.
//
//  Force ON j (on i it is -f):  f = f_n n + f_t, with
//   - normal: f_n = F(delta) >= 0, a function of the overlap only (NormalLaw below);
//   - tangential: f_t = rot(f_t_ref) - k_t Delta_t, where rot() projects the reference force into
//     the current tangent plane and rescales it to its old length, Delta_t = Delta - (Delta.n) n,
//     k_t = kt_ratio * k_n(f_n); if |f_t| > mu f_n it is scaled back onto the cone along its own
//     direction (sliding, eq. 28).
//  Torques about the centres from the force at the contact point: on i, -R_i n x f_t; on j,
//  -R_j n x f_t.
//  Tangent stiffness with respect to Delta (f = f_trial - k Delta):
//      k = k_n n n^T + k_t' (I - n n^T)                    sticking, k_t' = k_t
//      k = k_n n n^T + k_t' (I - n n^T - t t^T)
//          + mu k_n t n^T                                  sliding, k_t' = k_t mu f_n / |f_trial|,
//  t the sliding direction: the consistent tangent of the return mapping. The mu k_n t n^T term
//  (the tangential force follows the normal one) makes it non-symmetric; without it the frictional
//  Newton iteration converged only linearly or cycled. The engine solves such matrices with LU.
//
//  Normal laws. Linear: F = k_n delta, k_n = 1. Power law (eq. 21): dF/d delta = C max(F, f_floor)^lambda,
//  integrated in closed form from F(0) = 0:
//      delta <= delta_0 = f_floor^{1-lambda} / C:  F = C f_floor^lambda delta      (the stiffness floor)
//      beyond:  F^{1-lambda} = f_floor^{1-lambda} + (1-lambda) C (delta - delta_0)   (lambda < 1)
//               F = f_floor exp(C (delta - delta_0))                              (lambda = 1)
//  Scaling of C: k_n = 1 at the reference force f_ref, i.e. C = f_ref^{-lambda}, with
//  f_ref = c_d P R^{d-1} the mean contact force of an isostatic packing at jamming carrying the
//  confining pressure P (c_3 = 2 pi / (3 * 0.64) = 3.27, c_2 = pi / (2 * 0.84) = 1.87), so runs at
//  different lambda have the same stiffness at the confining pressure. Floor: f_floor =
//  floor_fraction f_ref (default 1e-2; k_floor = 0.01^lambda, 0.01 for lambda = 1). Beyond
//  F_cap = 1e6 f_ref the law continues linearly with the stiffness it has there (keeps lambda = 1
//  finite for the deep overlaps a large trial step can create).
#include <algorithm>
#include <cmath>
#include <limits>

#include "granular/mechanics/quasistatic.hpp"

namespace granular::mechanics {

/// Normal force as a function of overlap, with its tangent stiffness.
struct NormalLaw {
  LawKind kind = LawKind::kLinear;
  double kn = 1.0;                                         // linear stiffness
  double lambda = 0.0;                                     // power-law exponent
  double C = 1.0;                                          // power-law prefactor, k_n = C F^lambda
  double f_floor = 0.0;                                    // below this force the stiffness is C f_floor^lambda
  double k_floor = 1.0;                                    // the floor stiffness
  double delta0 = 0.0;                                     // overlap at which F = f_floor
  double f_cap = std::numeric_limits<double>::infinity();  // linear continuation beyond this force
  double delta_cap = std::numeric_limits<double>::infinity();
  double k_cap = 0.0;
  // Smoothed touch (0 = off): for |delta| < eps the force is k0 (delta + eps)^2 / (4 eps) (k0 the
  // stiffness at first touch), C^1 with 0 at delta = -eps and with the law at delta = eps. A contact
  // at the edge of opening then has a continuous stiffness, so Newton does not chatter it open and
  // shut; forces below k0 eps are the only ones changed (see MechanicsOptions::touch_smoothing).
  double eps = 0.0;
  double k0() const { return kind == LawKind::kLinear ? kn : k_floor; }

  /// The reference linear law, F = kn delta.
  static NormalLaw linear(double kn = 1.0) {
    NormalLaw L;
    L.kind = LawKind::kLinear;
    L.kn = kn;
    return L;
  }
  /// Power law k_n = C F^lambda with k_n = 1 at f_ref, floor at floor_fraction * f_ref.
  static NormalLaw power(double lambda, double f_ref, double floor_fraction = 1e-2) {
    NormalLaw L;
    L.kind = LawKind::kPower;
    L.lambda = lambda;
    L.C = std::pow(f_ref, -lambda);
    L.f_floor = floor_fraction * f_ref;
    L.k_floor = L.C * std::pow(L.f_floor, lambda);
    L.delta0 = L.f_floor / L.k_floor;
    L.f_cap = 1e6 * f_ref;
    L.delta_cap = L.overlap_uncapped(L.f_cap);
    L.k_cap = L.C * std::pow(L.f_cap, lambda);
    return L;
  }
  bool exponential() const { return std::abs(1.0 - lambda) < 1e-9; }

  /// Overlap at which the (uncapped) power law reaches force F >= f_floor.
  double overlap_uncapped(double F) const {
    if (F <= f_floor) return F / k_floor;
    if (exponential()) return delta0 + std::log(F / f_floor) / C;
    const double a = 1.0 - lambda;
    return delta0 + (std::pow(F, a) - std::pow(f_floor, a)) / (a * C);
  }

  /// Force and tangent stiffness dF/d delta at overlap delta (0, 0 for delta <= -eps).
  void evaluate(double delta, double& F, double& k) const {
    if (!(delta > -eps)) {
      F = 0.0;
      k = 0.0;
      return;
    }
    if (delta < eps) {
      const double d = delta + eps;
      F = k0() * d * d / (4.0 * eps);
      k = k0() * d / (2.0 * eps);
      return;
    }
    if (kind == LawKind::kLinear) {
      F = kn * delta;
      k = kn;
      return;
    }
    if (delta <= delta0) {
      F = k_floor * delta;
      k = k_floor;
      return;
    }
    if (delta >= delta_cap) {
      F = f_cap + k_cap * (delta - delta_cap);
      k = k_cap;
      return;
    }
    if (exponential()) {
      F = f_floor * std::exp(C * (delta - delta0));
    } else {
      const double a = 1.0 - lambda;
      F = std::pow(std::pow(f_floor, a) + a * C * (delta - delta0), 1.0 / a);
    }
    k = C * std::pow(F, lambda);
  }
  /// Elastic energy stored at overlap delta, the integral of F from 0 (0 for delta <= 0).
  double energy(double delta) const {
    if (!(delta > -eps)) return 0.0;
    if (delta < eps) {
      const double d = delta + eps;
      return k0() * d * d * d / (12.0 * eps);
    }
    // Beyond the smoothed zone: the law's energy plus what the zone stores over the plain law.
    return energy_unsmoothed(delta) + k0() * eps * eps / 6.0;
  }
  double energy_unsmoothed(double delta) const {
    if (!(delta > 0.0)) return 0.0;
    if (kind == LawKind::kLinear) return 0.5 * kn * delta * delta;
    if (delta <= delta0) return 0.5 * k_floor * delta * delta;
    double e = 0.5 * k_floor * delta0 * delta0;
    const double d = std::min(delta, delta_cap) - delta0;
    if (exponential()) {
      e += f_floor * std::expm1(C * d) / C;
    } else {
      const double a = 1.0 - lambda, q = (2.0 - lambda) / a;
      const double base = std::pow(f_floor, a);
      e += (std::pow(base + a * C * d, q) - std::pow(base, q)) / (a * C * q);
    }
    if (delta > delta_cap) {
      const double x = delta - delta_cap;
      e += f_cap * x + 0.5 * k_cap * x * x;
    }
    return e;
  }
  /// Normal force at overlap delta.
  double force(double delta) const {
    double F, k;
    evaluate(delta, F, k);
    return F;
  }
  /// Tangent stiffness at overlap delta.
  double stiffness(double delta) const {
    double F, k;
    evaluate(delta, F, k);
    return k;
  }
};

/// f_ref = c_d P R^{d-1} (see the header comment), or options.reference_force, or 1e-4 if P unset.
double reference_force(const MechanicsOptions& options, int dim, double mean_radius);
/// The normal law the options describe.
NormalLaw make_normal_law(const MechanicsOptions& options, int dim, double mean_radius);

/// Result of evaluating one contact.
template <int D>
struct ContactResponse {
  double overlap = 0.0;
  double fn = 0.0;             // normal force magnitude
  double kn = 0.0;             // normal tangent stiffness
  double kt = 0.0;             // tangential stiffness k_t (before the sliding reduction)
  Vec<D> n = Vec<D>::Zero();   // unit normal i -> j
  Vec<D> ft = Vec<D>::Zero();  // tangential force on j
  bool sliding = false;
  double ratio = 1.0;         // mu f_n / |f_trial| when sliding (the return map's shrink), else 1
  Mat<D> k = Mat<D>::Zero();  // tangent stiffness w.r.t. Delta (force on j = ... - k Delta);
                              // non-symmetric when sliding
  /// Total force on j.
  Vec<D> force() const { return fn * n + ft; }
};

/// Rotation term rho x n of the reference convention (rho a 1-vector in 2D, 3-vector in 3D).
template <int D>
inline Vec<D> rot_cross(const Rot<D>& rho, const Vec<D>& n) {
  if constexpr (D == 2) {
    return Vec<D>(-rho[0] * n[1], rho[0] * n[0]);
  } else {
    return rho.cross(n);
  }
}
/// n x f, as a rotation vector (2D: the z component).
template <int D>
inline Rot<D> cross_rot(const Vec<D>& n, const Vec<D>& f) {
  Rot<D> t;
  if constexpr (D == 2) {
    t[0] = n[0] * f[1] - n[1] * f[0];
  } else {
    t = n.cross(f);
  }
  return t;
}

/// Evaluate a contact from its branch's length r and unit normal n = l / r, radii, the reference
/// tangential force (force on j at the reference) and the relative contact-point displacement Delta
/// since the reference. `with_stiffness` false leaves the tangent k at zero (force-only callers: FIRE).
/// For a caller that has r and n already: the engine's frictional pairs need n for Delta, and
/// computing it once saves a square root and three divisions per contact. Always inlined: the pair
/// loop calls it per contact per FIRE step, and GCC left it a call.
template <int D>
[[gnu::always_inline]] inline ContactResponse<D> evaluate_contact_along(const NormalLaw& law, double mu,
                                                                        double kt_ratio, double r, const Vec<D>& n,
                                                                        double Ri, double Rj, const Vec<D>& ft_ref,
                                                                        const Vec<D>& Delta,
                                                                        bool with_stiffness = true) {
  ContactResponse<D> c;
  c.n = n;
  c.overlap = Ri + Rj - r;
  law.evaluate(c.overlap, c.fn, c.kn);
  if (c.fn <= 0.0) return c;
  if (!(mu > 0.0)) {
    if (with_stiffness) {
      const Mat<D> nn = c.n * c.n.transpose();  // evaluated first: kn (n n^T) rounds otherwise
      c.k = c.kn * nn;
    }
    return c;
  }
  // The tangent k only when asked: FIRE steps need the forces alone, and the 3 x 3 products below
  // were a sixth of this function's work there.
  const Mat<D> nn = with_stiffness ? Mat<D>(c.n * c.n.transpose()) : Mat<D>::Zero();
  if (with_stiffness) c.k = c.kn * nn;
  c.kt = kt_ratio * c.kn;
  // Reference force rotated into the current tangent plane, keeping its length.
  Vec<D> f0 = ft_ref - ft_ref.dot(c.n) * c.n;
  // (The test on the square: nothing waits for the root to branch; the same bits as f0.norm() > 0.)
  const double len1_sq = f0.squaredNorm();
  if (len1_sq > 0.0) f0 *= ft_ref.norm() / std::sqrt(len1_sq);
  const Vec<D> dt = Delta - Delta.dot(c.n) * c.n;
  const Vec<D> trial = f0 - c.kt * dt;
  const double limit = mu * c.fn;
  // Most contacts stick, and their test on the square needs no square root, whose latency the
  // branch on it waited for (12 % of a frictional FIRE step's pair loop at 1000 spheres). Only a
  // contact within the margin of the cone or beyond takes the exact test |trial| > limit: the same
  // decisions and bits.
  const double tn2 = trial.squaredNorm();
  const bool near_cone = std::isfinite(mu) && tn2 > (1.0 - 1e-9) * (limit * limit);
  const double tn = near_cone ? std::sqrt(tn2) : 0.0;  // trial.norm()'s bits where it is read
  if (near_cone && tn > limit) {
    const Vec<D> t = trial / tn;
    c.ft = limit * t;
    c.sliding = true;
    c.ratio = limit / tn;
    // Consistent sliding tangent of f_t = mu f_n t: across the sliding direction k_t softened by
    // limit/|trial|, nothing along it, and the normal coupling mu k_n t n^T (f_t follows f_n).
    // The coupling makes k non-symmetric: the engine then solves with LU (UMFPACK).
    if (with_stiffness) {
      const Mat<D> P = Mat<D>::Identity() - nn;
      c.k += c.kt * (limit / tn) * (P - t * t.transpose()) + mu * c.kn * t * c.n.transpose();
    }
  } else {
    c.ft = trial;
    if (with_stiffness) c.k += c.kt * (Mat<D>::Identity() - nn);
  }
  return c;
}

/// The same from the branch vector l itself.
template <int D>
inline ContactResponse<D> evaluate_contact(const NormalLaw& law, double mu, double kt_ratio, const Vec<D>& l, double Ri,
                                           double Rj, const Vec<D>& ft_ref, const Vec<D>& Delta,
                                           bool with_stiffness = true) {
  const double r = l.norm();
  return evaluate_contact_along<D>(law, mu, kt_ratio, r, Vec<D>(l / r), Ri, Rj, ft_ref, Delta, with_stiffness);
}

}  // namespace granular::mechanics
