#include "engine/stress_control.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace granular::mechanics::engine {
namespace {
template <int D>
double det_minus_one(const Mat<D>& A) {
  if constexpr (D == 2) return A.trace() + A.determinant();
  else return A.trace() + 0.5 * (A.trace() * A.trace() - (A * A).trace()) + A.determinant();
}
}  // namespace

template <int D>
StressControl<D>::StressControl(const StrainControl<D>& control, const MechanicsOptions& options, bool frictional)
    : ctl_(control), reference_pressure_(options.reference_pressure.value_or(0.0)) {
  const int m = modes();
  potential_ = !frictional;
  std::vector<double> work_coef(m, 0.0);
  for (int k = 0; k < m && potential_; ++k) {
    const auto& st = ctl_.controlled[k];
    const double tr = st.mode.trace();
    const double nm = st.mode.squaredNorm();
    // A volume-preserving mode held at zero stress (the free shears of a hydrostatic state) does
    // no work: it needs no term in Pi.
    if (!(std::abs(tr) > 1e-12) && st.target == 0.0 && nm > 0.0) {
      work_coef[k] = std::numeric_limits<double>::quiet_NaN();
      continue;
    }
    if (!(std::abs(tr) > 1e-12) || nm == 0.0) {
      potential_ = false;
      break;
    }
    const double c = (st.weight.cwiseProduct(st.mode)).sum() / nm;
    if (!(c > 0.0) || (st.weight - c * st.mode).norm() > 1e-12 * st.weight.norm()) {
      potential_ = false;
      break;
    }
    work_coef[k] = st.target / (c * tr);
  }
  // One work term P_eff V must give every mode its target: all t_k / (c_k tr B_k) equal.
  p_eff_ = 0.0;
  bool first = true;
  for (int k = 0; k < m && potential_; ++k) {
    if (std::isnan(work_coef[k])) continue;
    if (first) p_eff_ = work_coef[k], first = false;
    else if (std::abs(work_coef[k] - p_eff_) > 1e-12 * (std::abs(p_eff_) + 1e-300)) potential_ = false;
  }
}

template <int D>
Eigen::VectorXd StressControl<D>::residual(const Mat<D>& sigmaV, double V) const {
  Eigen::VectorXd ge(modes());
  for (int k = 0; k < modes(); ++k)
    ge[k] = (sigmaV.cwiseProduct(ctl_.controlled[k].weight)).sum() - V * ctl_.controlled[k].target;
  return ge;
}

template <int D>
double StressControl<D>::error(const Eigen::VectorXd& ge, const Mat<D>& sigmaV, double V) const {
  if (modes() == 0) return 0.0;
  const double p = sigmaV.trace() / (D * V);
  double err = 0.0;
  for (int k = 0; k < modes(); ++k) {
    const double scale = std::max({std::abs(ctl_.controlled[k].target), std::abs(p), reference_pressure_, 1e-300});
    err = std::max(err, std::abs(ge[k]) / (V * scale));
  }
  return err;
}

template <int D>
double StressControl<D>::enthalpy(double energy, const Mat<D>& base_edges, const Mat<D>& trial_dE) const {
  return energy + p_eff_ * std::abs(base_edges.determinant()) * det_minus_one<D>(trial_dE);
}

template <int D>
double StressControl<D>::merit(const Eigen::VectorXd& g, const Eigen::VectorXd& ge, double mean_radius) const {
  double mm = g.squaredNorm();
  const double L = 2.0 * mean_radius;
  for (int k = 0; k < modes(); ++k) mm += (ge[k] / L) * (ge[k] / L);
  return mm;
}

template <int D>
double StressControl<D>::descent_slope(const Eigen::VectorXd& g, const Mat<D>& sigmaV, double V,
                                       const Eigen::VectorXd& dq, const Eigen::VectorXd& de) const {
  double d = -g.dot(dq);
  for (int k = 0; k < modes(); ++k) {
    const Mat<D>& B = ctl_.controlled[k].mode;
    d += (p_eff_ * V * B.trace() - (sigmaV.cwiseProduct(B)).sum()) * de[k];
  }
  return d;
}

template class StressControl<2>;
template class StressControl<3>;

}  // namespace granular::mechanics::engine
