#pragma once
// Seeded packings for the deform tests, generated on the fly (pack + compaction), cached per
// process so several tests share one compaction.
#include <gtest/gtest.h>

#include <map>
#include <stdexcept>
#include <string>
#include <random>
#include <tuple>

#include "granular/deform/deform.hpp"
#include "granular/mechanics/compact.hpp"
#include "granular/pack.hpp"

namespace granular::deform_test {

/// How a test packing is made.
struct PackingRecipe {
  int n = 48;
  std::uint64_t seed = 1;
  double phi = 0.66;        // compaction target (beyond reach: densify until the cycles stall)
  double mu_compact = 0.0;  // friction during compaction (> 0 jams looser)
  int max_cycles = 12;      // shear cycles allowed (0: jammed by the approach alone)
  auto key() const { return std::make_tuple(n, seed, phi, mu_compact, max_cycles); }
};

/// A packing jammed at the default pressure of dimension D (or the densest the compaction reached
/// when the target is beyond reach: still equilibrated at P).
template <int D>
const State<D>& packing(const PackingRecipe& r) {
  static std::map<decltype(r.key()), State<D>> cache;
  auto it = cache.find(r.key());
  if (it != cache.end()) return it->second;
  PackOptions po;
  po.dim = D;
  po.n = r.n;
  po.phi = D == 3 ? 0.30 : 0.50;
  po.seed = r.seed;
  std::mt19937_64 rng(r.seed);
  State<D> s = pack<D>(po, rng);
  mechanics::CompactOptions co;
  co.phi_target = r.phi;
  co.mechanics.mu = r.mu_compact;
  co.max_cycles = r.max_cycles;
  // The paper's equilibrated (Newton) approach, as these fixtures were made when the tests' margins
  // were measured. With compact's default FIRE approach the 64-disk fixture (seed 3) jams at
  // phi 0.856 instead of 0.834 and its mu = 0.3 shear converges only 19 of 55 increments
  // (docs/engine.md, "Known limits").
  co.newton_approach = true;
  co.stall_cycles = std::min(co.stall_cycles, 4);
  try {
    mechanics::run_compact(co, s);
  } catch (const mechanics::CompactFailed&) {
    // Target beyond reach: keep the densest jammed state (deform re-equilibrates at P anyway).
  }
  // Deform needs a packing that carries P: say so here rather than deep inside a test.
  mechanics::MechanicsOptions mo;
  mo.reference_pressure = co.pressure.value_or(mechanics::default_compact_pressure(D));
  const auto m = mechanics::measure(s, mo);
  if (!(m.pressure > 0.2 * *mo.reference_pressure))
    throw std::runtime_error("test packing (n " + std::to_string(r.n) + ", seed " + std::to_string(r.seed) +
                             ", phi target " + std::to_string(r.phi) + ", mu " + std::to_string(r.mu_compact) +
                             ") is not jammed at P: p/P = " + std::to_string(m.pressure / *mo.reference_pressure) +
                             ", phi " + std::to_string(m.solid_fraction));
  return cache.emplace(r.key(), std::move(s)).first->second;
}

/// Rows of a run (the observer-free result keeps them).
template <int D>
deform::DeformResult<D> run(const deform::DeformOptions& o, State<D> s) {
  return deform::run_deform<D>(o, s);
}

}  // namespace granular::deform_test
