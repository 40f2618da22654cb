#pragma once
// The force balance test: the force scale residuals are relative to, and the largest
// per-particle norm of a generalised force vector (forces, and torques / R).
#include <algorithm>
#include <vector>

#include <Eigen/Core>

#include "engine/scene.hpp"

namespace granular::mechanics::engine {

/// The mean contact force, floored by f_ref when a reference pressure is set (unjammed states at
/// a pressure target) and by an absolute 1e-8 k_n R otherwise (a cluster relaxing to zero force
/// must still converge).
template <int D>
double force_scale(const Scene<D>& scene, const MechanicsOptions& o, double mean_fn) {
  double fs = mean_fn;
  fs = std::max(fs, o.reference_pressure.value_or(0.0) > 0.0 ? scene.f_ref : 1e-8 * scene.mean_radius);
  return fs;
}

/// Largest per-particle norm of x over particles [i0, i1): the translational part and, with
/// `torques`, the rotational part / R (the residual's scaling).
template <int D, int ND>
double particle_max(const Eigen::VectorXd& x, const std::vector<double>& radius, long i0, long i1, bool torques) {
  double r = 0.0;
  for (long i = i0; i < i1; ++i) {
    r = std::max(r, x.template segment<D>(i * ND).norm());
    if constexpr (ND > D)
      if (torques) r = std::max(r, x.template segment<ND - D>(i * ND + D).norm() / radius[i]);
  }
  return r;
}

}  // namespace granular::mechanics::engine
