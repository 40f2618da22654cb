#pragma once
// FIRE relaxation (Bitzek et al., PRL 97, 170201, 2006): damped pseudo-dynamics driven by the
// out-of-balance forces, the controlled strains moving with their stress residuals as a
// barostat's cell does, the tangential history restarted after every step (the friction law
// integrates along the relaxation path, as in DEM), and the masses the diagonal of the stiffness
// (Jacobi scaling: every mode has omega <= ~2, so one time step fits all).
//
// Used three ways: relaxation first (each sub-step starts with FIRE rounds to the tolerance, and
// Newton takes over only if they stop short), as the fallback of a Newton iteration that cannot
// equilibrate (a plastic instability), and at fixed cell or under stress targets alone
// (relax_under_control: the compaction's barostat).
#include "engine/context.hpp"

namespace granular::mechanics::engine {

/// One FIRE relaxation's settings.
struct FireParams {
  long long max_steps = 0;
  double handoff = 0.0;          // stop once the residual is below this x the force scale ...
  double stress_handoff = -1.0;  // ... and the stress error below this (< 0: the same as handoff)
  double unloaded_below = 0.0;   // > 0: stop once p falls below it (an unjamming packing)
  // Mass of a particle without contacts at the start, x the mean diagonal: where contacts keep
  // forming one that touches another later must still be stable at dt_max
  // (omega^2 = k / m < (2 / dt)^2 = 16).
  double mass_floor = 1e-2;
  long long cycle_resets = 0;  // stop (to start again from rest) after this many resets (0: never)
  double heavy_share = 0.0;    // make heavier the particles carrying this share of a reset's negative power (0: off)
  // > 0: once few particles are out of balance, relax their region alone while its pairs are at
  // most this share of all (fire_region.hpp; MechanicsOptions::relaxation_region_share).
  double region_share = 0.0;
  double dt_max = 0.5;
  double dt_start = 0.1;
  double alpha_start = 0.1;
  int n_delay = 5;

  /// The relaxation-first rounds' settings (MechanicsOptions::relaxation_first_*).
  static FireParams relaxation_first(const MechanicsOptions& o, long long steps);
  /// The Newton fallback's: fixed masses, the classic FIRE constants.
  static FireParams fallback(const MechanicsOptions& o);
};

struct FireOutcome {
  long long steps = 0;
  bool unloaded = false;       // stopped because p fell below unloaded_below
  bool cycled = false;         // stopped after cycle_resets restarts (a cycle: start again from rest)
  long long region_steps = 0;  // of `steps`, those that moved a region alone
  long long regions = 0;
};

/// Relax ctx.s by FIRE. Leaves every pair's record as a lean evaluation at the final positions
/// writes it (the caller evaluates in full before it assembles).
template <int D, int ND>
FireOutcome fire_relax(Context<D>& ctx, const FireParams& p);

/// A sub-step's relaxation first, in rounds: a frictional relaxation can fall into a cycle (the
/// power changes sign every ~10 steps and dt shrinks: 1000 spheres, 1845 restarts in 20 000 steps,
/// residual 7e-3), and starting FIRE afresh from rest gets out of it (the next round converged in
/// 431 steps). Past the budget of rounds, a relaxation that still converges steadily (a soft mode:
/// the residual falling by ~0.6 per round at dt_max with a few restarts) goes on, up to
/// relaxation_first_max_rounds, while each round cuts the residual by a third. Returns the FIRE
/// steps; `relaxed` says whether the tolerances were met.
template <int D, int ND>
long long relax_first_rounds(Context<D>& ctx, bool& relaxed);

}  // namespace granular::mechanics::engine
