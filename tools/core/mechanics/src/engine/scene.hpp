#pragma once
// The constants of one scene, derived once per call from the options and the particles: the
// contact law, friction, the degrees of freedom per particle, the length scales of the neighbour
// list and the thread count. Every engine module reads them; none changes them.
#include <algorithm>
#include <numeric>

#include <omp.h>

#include "granular/mechanics/contact_law.hpp"
#include "granular/mechanics/quasistatic.hpp"

namespace granular::mechanics::engine {

/// Particles per block of the particle-wise vector passes (FIRE's steps, the list check).
inline constexpr long kVecBlock = 1024;

template <int D>
struct Scene {
  static constexpr int R = kRotDofs<D>;
  NormalLaw law;
  double mu = 0.0, kt_ratio = 0.8;
  bool frictional = false;  // rotations are unknowns only with friction
  int ndof = D;             // unknowns per particle: D, or D + R with friction
  double mean_radius = 1.0, max_radius = 1.0;
  double skin = 0.3;    // neighbour-list skin (absolute)
  double f_ref = 1e-4;  // the law's reference force
  int threads = 1;

  void configure(const State<D>& s, const MechanicsOptions& o) {
    mu = o.mu;
    kt_ratio = o.kt_ratio;
    frictional = o.mu > 0.0;
    ndof = frictional ? D + R : D;
    const int n = s.size();
    mean_radius = n ? std::accumulate(s.radius.begin(), s.radius.end(), 0.0) / n : 1.0;
    max_radius = n ? *std::max_element(s.radius.begin(), s.radius.end()) : 1.0;
    skin = o.skin * mean_radius;
    law = make_normal_law(o, D, mean_radius);
    f_ref = reference_force(o, D, mean_radius);
    threads = o.threads > 0 ? o.threads : omp_get_max_threads();
  }
  /// Particle-wise passes go on threads from two blocks of particles.
  int particle_threads(int n) const { return threads > 1 && n >= 2 * kVecBlock ? threads : 1; }
};

}  // namespace granular::mechanics::engine
