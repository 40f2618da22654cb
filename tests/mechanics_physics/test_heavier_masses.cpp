// FIRE's masses made heavier, at its resets, for the spheres whose overshoot caused them
// (MechanicsOptions::relaxation_heavy_share, engine/fire.cpp). Masses only shape the path a
// relaxation takes, so what is tested is that the path still ends where it must: every increment
// balanced over the whole packing, forces and torques, from the stored contacts alone
// (triaxial_runs.hpp, without the engine), the same bits on any thread count, and the relaxation
// shorter.
#include <gtest/gtest.h>

#include "triaxial_runs.hpp"

namespace {
using namespace mphys;

// Ten triaxial increments of 3e-4 (mu 0.5, tolerance 1e-2), at the light mass floor (1e-2 of the
// mean stiffness diagonal) the heavier masses were made for: a light sphere that touches a
// neighbour overshoots. deform's floor is 0.25, which does much of the same: there the heavier
// masses gain 4 % at 10^4 spheres (33 722 -> 32 261 FIRE steps over 50 increments) and nothing here
// (3 091 -> 3 275; 1000 spheres to 5 %: 78 611 -> 79 873).
TriaxialRun triaxial(double heavy_share, int threads) {
  MechanicsOptions o = frictional_triaxial_options();
  o.threads = threads;
  o.relaxation_first_mass_floor = 1e-2;
  o.relaxation_heavy_share = heavy_share;
  return triaxial_from_jammed3_frictional(o, -3e-4);
}

}  // namespace

TEST(HeavierMasses, TriaxialIncrementsEndInBalanceInFewerFireSteps) {
  const TriaxialRun fixed = triaxial(0.0, 1), adapted = triaxial(0.05, 1);
  RecordProperty("fire_steps_fixed", std::to_string(fixed.fire_steps));
  RecordProperty("fire_steps_adapted", std::to_string(adapted.fire_steps));
  EXPECT_LT(adapted.fire_steps, fixed.fire_steps);
  // The same ten increments: the axial stress and the volume agree to the tolerance's precision.
  expect_same_stress_and_volume(adapted.state, fixed.state);
}

TEST(HeavierMasses, AreTheSameForAnyThreadCount) {
  const TriaxialRun one = triaxial(0.05, 1), two = triaxial(0.05, 2);
  EXPECT_EQ(two.fire_steps, one.fire_steps);
  ASSERT_EQ(two.state.contacts.size(), one.state.contacts.size());
  for (int i = 0; i < one.state.size(); ++i)
    ASSERT_EQ(two.state.position[i], one.state.position[i]) << "particle " << i;
}
