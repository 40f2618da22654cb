#pragma once
// Stress control: the stress residuals of the controlled strain modes, their relative error, and,
// where the scene derives from a potential, the enthalpy the line search descends.
//
// Frictionless scenes whose controlled modes have weight = c mode (c > 0) and a volume change
// derive from a potential, Pi = U + P_eff V with P_eff = t_k / (c_k tr(mode_k)) (the enthalpy
// U + P V for isotropic pressure; it exists when all t_k / (c_k tr(mode_k)) are equal). The Newton
// direction with the positive semi-definite K is a descent direction for it, so the line search on
// Pi cannot be fooled into an unstable equilibrium the way a residual-norm search can near jamming.
#include <vector>

#include <Eigen/Core>

#include "granular/mechanics/quasistatic.hpp"

namespace granular::mechanics::engine {

template <int D>
class StressControl {
 public:
  StressControl(const StrainControl<D>& control, const MechanicsOptions& options, bool frictional);

  int modes() const { return static_cast<int>(ctl_.controlled.size()); }
  /// g_e = V (sigma : S - t) per controlled mode.
  Eigen::VectorXd residual(const Mat<D>& sigmaV, double volume) const;
  /// The largest |g_e| / (V max(|t|, |p|, P_ref)).
  double error(const Eigen::VectorXd& ge, const Mat<D>& sigmaV, double volume) const;

  /// Whether the scene derives from the potential U + P_eff V.
  bool potential() const { return potential_; }
  /// Enthalpy relative to the line search's base cell: U + P_eff (V - V_base), with V - V_base =
  /// V_base (det(I + dE) - 1) evaluated without cancellation (dE the trial's controlled strain).
  /// Evaluating P_eff V itself loses eps_mach P V ~ 1e-18 (48 spheres at P = 4e-5), as much as the
  /// enthalpy changes of the last Newton steps.
  double enthalpy(double energy, const Mat<D>& base_edges, const Mat<D>& trial_dE) const;
  /// Line-search merit: squared out-of-balance forces plus the squared stress residuals turned
  /// into forces by the particle diameter.
  double merit(const Eigen::VectorXd& g, const Eigen::VectorXd& ge, double mean_radius) const;
  /// dPi/dalpha at alpha = 0 along the step (dq, de): -g . dq + sum_k (P_eff V tr B_k - V sigma : B_k) de_k
  /// (g is the out-of-balance generalised force, -dU/dq; a free shear held at zero has tr B_k = 0).
  double descent_slope(const Eigen::VectorXd& g, const Mat<D>& sigmaV, double volume, const Eigen::VectorXd& dq,
                       const Eigen::VectorXd& de) const;

 private:
  const StrainControl<D>& ctl_;
  double reference_pressure_ = 0.0;
  bool potential_ = false;
  double p_eff_ = 0.0;
};

extern template class StressControl<2>;
extern template class StressControl<3>;

}  // namespace granular::mechanics::engine
