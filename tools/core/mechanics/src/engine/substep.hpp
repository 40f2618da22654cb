#pragma once
// One sub-step's equilibrium: from the configuration the increment driver imposed, iterate until
// every particle is balanced to the tolerance, every controlled stress is on target and the
// contact set has settled. Relaxation first when the options ask (FIRE rounds, Newton only for
// what they leave), else Newton with the FIRE fallback where the driver allows it.
#include <string>

#include "granular/mechanics/quasistatic.hpp"

namespace granular::mechanics::engine {

struct SubResult {
  bool converged = false;
  int iterations = 0;
  long long relaxation_steps = 0;  // FIRE steps (relaxation first and the fallback)
  double residual = 0.0;
  double stress_error = 0.0;
  double force_scale = 0.0;
  std::string message;
};

template <int D>
SubResult equilibrate(WorkspaceState<D>& w, State<D>& s, const MechanicsOptions& o, const StrainControl<D>& ctl);

}  // namespace granular::mechanics::engine
