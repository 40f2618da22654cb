// Issue 7: an increment that repeats the last one's imposed strain starts from the affine motion
// plus a share of the last increment's non-affine motion (MechanicsOptions::predictor, engine.cpp
// advance). The start only shapes the path a relaxation takes, so what is tested is that the path
// still ends where it must: every increment balanced over the whole packing, forces and torques,
// from the stored contacts alone (helpers.hpp, without the engine), the same stress and volume, in
// fewer FIRE steps; and that the memory is used only where it applies.
#include <gtest/gtest.h>

#include "helpers.hpp"

namespace {
using namespace mphys;

constexpr double kP = 4e-5;  // jammed3_frictional()'s pressure, the lateral stress here

MechanicsOptions triaxial_options(double predictor, double tolerance = 1e-2) {
  MechanicsOptions o;  // relaxed first, with the heavier masses, as deform's increments are
  o.reference_pressure = kP;
  o.mu = 0.5;
  o.threads = 1;
  o.relaxation_first = true;
  o.tolerance = o.stress_tolerance = tolerance;
  o.relaxation_heavy_share = 0.05;
  o.predictor = predictor;
  return o;
}

struct Triaxial {
  State<3> state;
  long long fire_steps = 0;
};

// Ten triaxial increments of de (mu 0.5).
Triaxial triaxial(double predictor, double de = -3e-4, double tolerance = 1e-2) {
  Triaxial r{jammed3_frictional()};
  const MechanicsOptions o = triaxial_options(predictor, tolerance);
  Workspace<3> ws;
  for (int k = 0; k < 10; ++k) {
    const IncrementResult<3> ir = advance(r.state, StrainControl<3>::triaxial(de, kP), o, ws);
    EXPECT_TRUE(ir.converged) << "increment " << k << ": " << ir.message;
    EXPECT_LE(max_particle_residual(r.state, o), o.tolerance * (1.0 + 1e-9)) << "increment " << k;
    r.fire_steps += ir.relaxation_steps;
  }
  return r;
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
// and 9 243 -> 6 335 at 10^4 spheres over ten, docs/performance.md "Session 20".)
TEST(Predictor, TriaxialIncrementsEndInBalanceAtTheSameStressAndVolume) {
  const Triaxial affine = triaxial(0.0), predicted = triaxial(0.5);
  RecordProperty("fire_steps_affine", std::to_string(affine.fire_steps));
  RecordProperty("fire_steps_predicted", std::to_string(predicted.fire_steps));
  MechanicsOptions mo;
  mo.mu = 0.5;
  const Measures<3> a = measure(predicted.state, mo), b = measure(affine.state, mo);
  EXPECT_NEAR(a.stress(2, 2), b.stress(2, 2), 3e-2 * b.stress(2, 2));
  EXPECT_NEAR(predicted.state.box.volume(), affine.state.box.volume(), 1e-4 * affine.state.box.volume());
}

// Small increments (1e-5 at tolerance 1e-4): the response is nearly linear, so each increment's
// non-affine motion nearly repeats the last one's and the predicted start is closer to balance.
// Measured: 2 037 -> 1 517 FIRE steps over ten increments (1 519 with the whole last motion,
// predictor 1: what is left is the last motion's own error at the tolerance, not its share).
TEST(Predictor, NearlyLinearIncrementsRelaxInFewerFireSteps) {
  const Triaxial affine = triaxial(0.0, -1e-5, 1e-4), predicted = triaxial(0.5, -1e-5, 1e-4);
  RecordProperty("fire_steps_affine", std::to_string(affine.fire_steps));
  RecordProperty("fire_steps_predicted", std::to_string(predicted.fire_steps));
  EXPECT_LT(predicted.fire_steps, 0.85 * affine.fire_steps);
}

// Without a last increment to repeat there is nothing to predict from: the first increment, one
// with another imposed strain, and one from a state changed outside all take the affine start,
// the same bits as without the predictor. An increment that does repeat the last takes another path.
TEST(Predictor, PredictsOnlyAnIncrementThatRepeatsTheLastFromWhereItEnded) {
  State<3> with = jammed3_frictional(), without = with;
  Workspace<3> wa, wb;
  const MechanicsOptions on = triaxial_options(0.5), off = triaxial_options(0.0);
  auto both = [&](double de) {
    advance(with, StrainControl<3>::triaxial(de, kP), on, wa);
    advance(without, StrainControl<3>::triaxial(de, kP), off, wb);
  };
  both(-3e-4);
  EXPECT_TRUE(same_bits(with, without)) << "the first increment";
  both(-2e-4);
  EXPECT_TRUE(same_bits(with, without)) << "another imposed strain";
  // The same small change outside the engine to both states (a user's edit between increments).
  with.position[0][0] += 1e-9;
  without.position[0][0] += 1e-9;
  both(-2e-4);
  EXPECT_TRUE(same_bits(with, without)) << "a state changed outside";
  both(-2e-4);
  EXPECT_FALSE(same_bits(with, without)) << "the repeated increment was not predicted";
}
