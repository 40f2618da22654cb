// FIRE's time step in the relaxation-first rounds (MechanicsOptions::relaxation_first_dt_max and
// relaxation_first_dt_start). With the stiffness diagonal as masses a frictional contact
// network's modes have omega^2 <= 4 (a tangential mode moves two spheres and two rotations, each at
// omega^2 = 1 in these units), and FIRE's semi-implicit Euler step is stable for omega dt < 2, so
// dt < 1. The step only shapes the relaxation's path: what is tested is that the path still ends
// where it must (every increment balanced from the stored contacts alone, triaxial_runs.hpp, at the
// same stress and volume), that a larger step (0.8 from 0.48) takes fewer FIRE steps than FIRE's
// classic one (0.5 from 0.1, every caller's), and that past the bound the larger step stops paying.
// (Fewer steps are not robustly more accuracy per second: over 12 packings the larger step's curves
// come closer to our quasi-static reference at one setting and stray from YADE's at another,
// docs/deform.md, "Relaxation first".)
#include <gtest/gtest.h>

#include "triaxial_runs.hpp"

namespace {
using namespace mphys;

// Ten increments of 3e-4 at tolerance 1e-2 from the 1000-sphere jammed packing, deform's FIRE
// otherwise (mass floor 0.25, heavier masses 0.05).
TriaxialRun triaxial(double dt_max, double dt_start, double alpha_start = 0.1, int delay = 5) {
  MechanicsOptions o = frictional_triaxial_options();
  o.relaxation_heavy_share = 0.05;
  o.relaxation_first_dt_max = dt_max;
  o.relaxation_first_dt_start = dt_start;
  o.relaxation_first_alpha_start = alpha_start;
  o.relaxation_first_delay = delay;
  return triaxial_from_jammed3_frictional(o, -3e-4);
}

}  // namespace

TEST(FireTimeStep, TheLargerStepEndsInBalanceInFewerFireSteps) {
  const TriaxialRun classic = triaxial(0.5, 0.1), larger = triaxial(0.8, 0.48);
  RecordProperty("fire_steps_classic", std::to_string(classic.fire_steps));
  RecordProperty("fire_steps_larger", std::to_string(larger.fire_steps));
  std::printf("FIRE steps: dt_max 0.5 from 0.1: %lld; 0.8 from 0.48: %lld\n", classic.fire_steps, larger.fire_steps);
  // Measured here: 3 275 -> 2 641 (-19 %); in deform's triaxial tests of 1000 spheres 28-40 % fewer
  // (docs/deform.md, "Relaxation first").
  EXPECT_LT(larger.fire_steps, 0.9 * classic.fire_steps);
  expect_same_stress_and_volume(larger.state, classic.state);
}

// Beyond omega dt = 2 for the stiffest modes FIRE overshoots, resets and halves dt again and again:
// a largest step of 1.6, past the bound of 1, must cost more than 0.8 (measured: 13 536 FIRE steps
// against 2 641): the bound, not a packing's luck, is what limits the step.
TEST(FireTimeStep, PastTheStabilityBoundTheLargerStepStopsPaying) {
  const TriaxialRun inside = triaxial(0.8, 0.48), past = triaxial(1.6, 0.48);
  std::printf("FIRE steps: dt_max 0.8: %lld; 1.6: %lld\n", inside.fire_steps, past.fire_steps);
  EXPECT_GT(past.fire_steps, inside.fire_steps);
}

// FIRE 2.0's mixing (alpha_start 0.25 for 0.1) and its delay (N_delay 20 for 5) shape the path too:
// it must still end every increment balanced at the same stress and volume. Over ten increments
// from the jammed packing alpha_start 0.25 saves little (3 275 -> 3 189 FIRE steps); in deform's
// triaxial tests of 1000 spheres to 10 % it saves a third (48 851 -> 35 678), while N_delay 20
// costs steps in both (3 275 -> 3 509 here, 48 851 -> 62 183 there). The 1000-sphere comparison of
// FIRE's settings: docs/deform.md, "Relaxation first".
TEST(FireMixing, Fire2AlphaStartEndsInBalance) {
  const TriaxialRun classic = triaxial(0.5, 0.1), mixed = triaxial(0.5, 0.1, 0.25);
  std::printf("FIRE steps: alpha_start 0.1: %lld; 0.25: %lld\n", classic.fire_steps, mixed.fire_steps);
  EXPECT_NE(mixed.fire_steps, classic.fire_steps);  // the option reaches FIRE
  EXPECT_LE(mixed.fire_steps, classic.fire_steps);
  expect_same_stress_and_volume(mixed.state, classic.state);
}

TEST(FireMixing, Fire2DelayEndsInBalanceAndCostsSteps) {
  const TriaxialRun classic = triaxial(0.5, 0.1), delayed = triaxial(0.5, 0.1, 0.1, 20);
  std::printf("FIRE steps: N_delay 5: %lld; 20: %lld\n", classic.fire_steps, delayed.fire_steps);
  EXPECT_GT(delayed.fire_steps, classic.fire_steps);
  expect_same_stress_and_volume(delayed.state, classic.state);
}
