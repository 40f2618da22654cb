// Issue 7: FIRE's masses made heavier, at its resets, for the spheres whose overshoot caused them
// (MechanicsOptions::relaxation_heavy_share, engine.cpp Engine::make_heavier). Masses only shape
// the path a relaxation takes, so what is tested is that the path still ends where it must: every
// increment balanced over the whole packing, checked from the stored contacts alone (summed
// without the engine), the same bits on any thread count, and the relaxation shorter.
#include <gtest/gtest.h>

#include "granular/mechanics/quasistatic.hpp"
#include <random>

#include "granular/mechanics/compact.hpp"
#include "granular/pack.hpp"

using namespace granular;
using namespace granular::mechanics;

namespace {

// 1000 spheres jammed at P = 4e-5 with a preparation friction of 0.1 (made once), as the
// benchmarks' triaxial tests start (bench/scaling_triaxial.py): near isostatic, with the weakly
// held spheres whose overshoot resets FIRE.
constexpr double kP = 4e-5;
const State<3>& jammed() {
  static const State<3> s = [] {
    PackOptions po;
    po.dim = 3;
    po.n = 1000;
    po.phi = 0.30;
    std::mt19937_64 rng(1);
    State<3> b = pack<3>(po, rng);
    CompactOptions co;
    co.phi_target = 0.66;
    co.stop_at_jamming = true;
    co.pressure = kP;
    co.mechanics.mu = 0.1;
    run_compact(co, b);
    return b;
  }();
  return s;
}

// Largest net contact force on a particle / mean normal force, from State::contacts only.
double stored_force_residual(const State<3>& s) {
  std::vector<Vec<3>> f(s.size(), Vec<3>::Zero());
  double sum_fn = 0.0;
  int loaded = 0;
  for (const auto& c : s.contacts) {
    const Vec<3> on_j = c.normal_force * (s.position[c.j] + s.box.shift_vector(c.shift) - s.position[c.i]).normalized() +
                        c.tangential_force;
    f[c.j] += on_j;
    f[c.i] -= on_j;
    if (c.normal_force > 0.0) sum_fn += c.normal_force, ++loaded;
  }
  double worst = 0.0;
  for (const auto& v : f) worst = std::max(worst, v.norm());
  return worst / (sum_fn / loaded);
}

struct Triaxial {
  State<3> state;
  long long fire_steps = 0;
};

// Ten triaxial increments of 3e-4 (mu 0.5, tolerance 1e-2), relaxed first as deform's are.
Triaxial triaxial(double heavy_share, int threads) {
  Triaxial r{jammed()};
  MechanicsOptions o;
  o.reference_pressure = kP;
  o.mu = 0.5;
  o.threads = threads;
  o.relaxation_first = true;
  o.tolerance = o.stress_tolerance = 1e-2;
  o.relaxation_heavy_share = heavy_share;
  Workspace<3> ws;
  for (int k = 0; k < 10; ++k) {
    const IncrementResult<3> ir = advance(r.state, StrainControl<3>::triaxial(-3e-4, kP), o, ws);
    EXPECT_TRUE(ir.converged) << "increment " << k << ": " << ir.message;
    EXPECT_LE(stored_force_residual(r.state), 1e-2 * (1.0 + 1e-9)) << "increment " << k;
    r.fire_steps += ir.relaxation_steps;
  }
  return r;
}

}  // namespace

TEST(HeavierMasses, TriaxialIncrementsEndInBalanceInFewerFireSteps) {
  const Triaxial fixed = triaxial(0.0, 1), adapted = triaxial(0.05, 1);
  RecordProperty("fire_steps_fixed", std::to_string(fixed.fire_steps));
  RecordProperty("fire_steps_adapted", std::to_string(adapted.fire_steps));
  EXPECT_LT(adapted.fire_steps, fixed.fire_steps);
  // The same ten increments: the axial stress and the volume agree to the tolerance's precision.
  MechanicsOptions mo;
  mo.mu = 0.5;
  const Measures<3> a = measure(adapted.state, mo), b = measure(fixed.state, mo);
  EXPECT_NEAR(a.stress(2, 2), b.stress(2, 2), 3e-2 * b.stress(2, 2));
  EXPECT_NEAR(adapted.state.box.volume(), fixed.state.box.volume(), 1e-4 * fixed.state.box.volume());
}

TEST(HeavierMasses, AreTheSameForAnyThreadCount) {
  const Triaxial one = triaxial(0.05, 1), two = triaxial(0.05, 2);
  EXPECT_EQ(two.fire_steps, one.fire_steps);
  ASSERT_EQ(two.state.contacts.size(), one.state.contacts.size());
  for (int i = 0; i < one.state.size(); ++i) ASSERT_EQ(two.state.position[i], one.state.position[i]) << "particle " << i;
}
