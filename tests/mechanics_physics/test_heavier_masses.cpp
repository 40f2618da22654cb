// Issue 7: FIRE's masses made heavier, at its resets, for the spheres whose overshoot caused them
// (MechanicsOptions::relaxation_heavy_share, engine.cpp Engine::make_heavier). Masses only shape
// the path a relaxation takes, so what is tested is that the path still ends where it must: every
// increment balanced over the whole packing, forces and torques, from the stored contacts alone
// (helpers.hpp, without the engine), the same bits on any thread count, and the relaxation shorter.
#include <gtest/gtest.h>

#include "helpers.hpp"

namespace {
using namespace mphys;

constexpr double kP = 4e-5;  // jammed3_frictional()'s pressure, the lateral stress here

struct Triaxial {
  State<3> state;
  long long fire_steps = 0;
};

// Ten triaxial increments of 3e-4 (mu 0.5, tolerance 1e-2), relaxed first as deform's are.
Triaxial triaxial(double heavy_share, int threads) {
  Triaxial r{jammed3_frictional()};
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
    EXPECT_LE(max_particle_residual(r.state, o), o.tolerance * (1.0 + 1e-9)) << "increment " << k;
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
