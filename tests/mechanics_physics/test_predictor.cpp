// An increment that continues the last one's imposed strain (the same, or in proportion) starts
// from the affine motion plus a
// share of the last increment's non-affine motion (MechanicsOptions::predictor, increment.cpp
// advance). The start only shapes the path a relaxation takes, so what is tested is that the path
// still ends where it must: every increment balanced over the whole packing, forces and torques,
// from the stored contacts alone (triaxial_runs.hpp, without the engine), the same stress and
// volume, in fewer FIRE steps; and that the memory is used only where it applies.
#include <gtest/gtest.h>

#include "triaxial_runs.hpp"

namespace {
using namespace mphys;

// With the heavier masses, as deform's increments are.
MechanicsOptions triaxial_options(double predictor, double tolerance = 1e-2) {
  MechanicsOptions o = frictional_triaxial_options(tolerance);
  o.relaxation_heavy_share = 0.05;
  o.predictor = predictor;
  return o;
}

// Ten triaxial increments of de (mu 0.5).
TriaxialRun triaxial(double predictor, double de = -3e-4, double tolerance = 1e-2) {
  return triaxial_from_jammed3_frictional(triaxial_options(predictor, tolerance), de);
}

bool same_bits(const State<3>& a, const State<3>& b) {
  if (a.contacts.size() != b.contacts.size()) return false;
  for (int i = 0; i < a.size(); ++i)
    if (a.position[i] != b.position[i] || a.rotation[i] != b.rotation[i]) return false;
  return a.box.edges() == b.box.edges();
}

}  // namespace

// Increments of 3e-4 at tolerance 1e-2 (deform's recommended setting): contacts slide and the
// packing rearranges, so the last increment's motion is only a partial guide. What must hold is
// that every increment still ends balanced, at the same stress and volume. (The step counts are
// recorded: over ten increments they scatter by +-15 %; over 34, 16 743 -> 13 783 FIRE steps,
// and 9 243 -> 6 335 at 10^4 spheres over ten, at the mass floor 1e-2: docs/deform.md, "The
// predictor".)
TEST(Predictor, TriaxialIncrementsEndInBalanceAtTheSameStressAndVolume) {
  const TriaxialRun affine = triaxial(0.0), predicted = triaxial(0.5);
  RecordProperty("fire_steps_affine", std::to_string(affine.fire_steps));
  RecordProperty("fire_steps_predicted", std::to_string(predicted.fire_steps));
  expect_same_stress_and_volume(predicted.state, affine.state);
}

// Small increments (1e-5 at tolerance 1e-4): the response is nearly linear, so each increment's
// non-affine motion nearly repeats the last one's and the predicted start is closer to balance.
// Measured at the mass floor 1e-2, where the predictor was made and is tested: 2 037 -> 1 517 FIRE
// steps over ten increments (1 519 with the whole last motion, predictor 1: what is left is the
// last motion's own error at the tolerance, not its share). At deform's floor (0.25), which
// shortens the same tails, 1 887 -> 1 616 here; over a 10^4-sphere triaxial test to 5 % the
// predictor still saves 10 % there.
TEST(Predictor, NearlyLinearIncrementsRelaxInFewerFireSteps) {
  auto at_light_floor = [](double predictor) {
    MechanicsOptions o = triaxial_options(predictor, 1e-4);
    o.relaxation_first_mass_floor = 1e-2;
    return triaxial_from_jammed3_frictional(o, -1e-5);
  };
  const TriaxialRun affine = at_light_floor(0.0), predicted = at_light_floor(0.5);
  RecordProperty("fire_steps_affine", std::to_string(affine.fire_steps));
  RecordProperty("fire_steps_predicted", std::to_string(predicted.fire_steps));
  EXPECT_LT(predicted.fire_steps, 0.85 * affine.fire_steps);
}

// Without a last increment to continue there is nothing to predict from: the first increment, one
// with an imposed strain not in proportion to the last, and one from a state changed outside all
// take the affine start, the same bits as without the predictor. An increment that continues the
// last in proportion (twice it: deform's adaptive increments) takes another path.
TEST(Predictor, PredictsOnlyAnIncrementThatContinuesTheLastFromWhereItEnded) {
  State<3> with = jammed3_frictional(), without = with;
  Workspace<3> wa, wb;
  const MechanicsOptions on = triaxial_options(0.5), off = triaxial_options(0.0);
  auto both = [&](const StrainControl<3>& c) {
    advance(with, c, on, wa);
    advance(without, c, off, wb);
  };
  const double P = kJammed3FrictionalPressure;
  both(StrainControl<3>::triaxial(-3e-4, P));
  EXPECT_TRUE(same_bits(with, without)) << "the first increment";
  both(StrainControl<3>::simple_shear(2e-4, P));
  EXPECT_TRUE(same_bits(with, without)) << "another imposed strain, not in proportion";
  // The same small change outside the engine to both states (a user's edit between increments).
  with.position[0][0] += 1e-9;
  without.position[0][0] += 1e-9;
  both(StrainControl<3>::triaxial(-2e-4, P));
  EXPECT_TRUE(same_bits(with, without)) << "a state changed outside";
  both(StrainControl<3>::triaxial(-4e-4, P));
  EXPECT_FALSE(same_bits(with, without)) << "the increment in proportion to the last was not predicted";
}

// A relaxation between two increments moves the particles and refreshes the engine's fingerprint of
// the state: the next increment must not repeat the motion recorded before it (frictionless here,
// where relax_fixed_cell applies; relaxed first so that the predictor is on).
TEST(Predictor, ForgetsTheLastIncrementAfterARelaxation) {
  State<3> with = jammed3(), without = with;
  Workspace<3> wa, wb;
  MechanicsOptions on;
  on.reference_pressure = kJammed3FrictionalPressure;  // jammed3()'s P too
  on.relaxation_first = true;
  on.tolerance = on.stress_tolerance = 1e-2;
  on.predictor = 0.5;
  MechanicsOptions off = on;
  off.predictor = 0.0;
  const auto control = StrainControl<3>::triaxial(-3e-4, kJammed3FrictionalPressure);
  for (auto* run : {&with, &without}) {
    Workspace<3>& ws = run == &with ? wa : wb;
    const MechanicsOptions& o = run == &with ? on : off;
    advance(*run, control, o, ws);
    const RelaxResult rr = relax_fixed_cell(*run, o, ws, 1e-8, 100000);
    EXPECT_GT(rr.steps, 0) << "the relaxation must move the particles for this test to mean anything";
    advance(*run, control, o, ws);
  }
  EXPECT_TRUE(same_bits(with, without));
}
