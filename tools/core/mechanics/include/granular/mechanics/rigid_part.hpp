#pragma once
// The load-bearing part of a packing and the rigid translations of a DOF vector: what the
// conditioning test and benchmark (docs/robustness.md, "Conditioning") take out of K before they
// look at its spectrum.
#include <Eigen/Core>

#include "granular/mechanics/quasistatic.hpp"

namespace granular::mechanics {

/// The packing without its rattlers (positions and radii only, no contacts, zero rotations).
template <int D>
State<D> without_rattlers(const State<D>& s, const Classification& c) {
  State<D> r;
  r.box = s.box;
  for (int i = 0; i < s.size(); ++i) {
    if (c.rattler[i]) continue;
    r.position.push_back(s.position[i]);
    r.radius.push_back(s.radius[i]);
  }
  r.rotation.assign(r.size(), Rot<D>::Zero());
  return r;
}

/// Remove the mean of each Cartesian component (the rigid-translation part) of a vector with
/// `dofs` entries per particle, the first D of them translations.
inline void remove_translations(Eigen::VectorXd& v, int D, int dofs) {
  const long m = v.size() / dofs;
  for (int a = 0; a < D; ++a) {
    double mean = 0.0;
    for (long i = 0; i < m; ++i) mean += v[i * dofs + a];
    mean /= static_cast<double>(m);
    for (long i = 0; i < m; ++i) v[i * dofs + a] -= mean;
  }
}

}  // namespace granular::mechanics
