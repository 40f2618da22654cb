#pragma once
// The initial consolidation of a deform run: the input brought to the hydrostatic stress P I
// (every normal stress P, every shear stress 0, the cell free to change shape), with the run's
// friction and the input's contact history, so that a frictionally prepared loose packing stays
// loose. An input far from P is brought there in geometric pressure stages.
#include <string>

#include "granular/deform/deform.hpp"

namespace granular::deform {

template <int D>
struct Consolidation {
  mechanics::IncrementResult<D> result;  // the engine's accounts over every stage and attempt
  bool hydrostatic = false;              // P I reached; else only p = P, in the input's cell shape
  std::string message;                   // why P I was not reached
};

/// Consolidate `state` (carrying p_in) to P. When no hydrostatic state is reachable along the
/// path, the input's cell shape is kept and only the mean pressure p = P is held, in the same stages.
template <int D>
Consolidation<D> consolidate_to_pressure(State<D>& state, double p_in, double P, const DeformOptions& o,
                                         const mechanics::MechanicsOptions& mech, mechanics::Workspace<D>& ws);

}  // namespace granular::deform
