// The engine's results do not depend on the thread count. The residual's per-pair work runs on
// threads, each particle then sums its pairs in pair order and the scalar sums go block by block
// (engine/pair_loop.hpp; the FIRE vector passes likewise, engine/fire.cpp), so the claim tested is
// the strongest one: the same bits for 1, 2, 3 and 5 threads. The packing is large enough (8000
// spheres: ~34 000 pairs, > 2 reduction blocks of 8 192; 5000 in the slower tests, ~21 000) that
// the threaded paths are taken (checked with a print in cut_slices; 3000 spheres give ~13 000
// pairs, too few: the evaluation then runs on one thread in every test); 3 and 5 threads cut the
// pairs inside reduction blocks (5: a thread's whole range inside one block), where the block's sum
// is finished after the loop. Newton's steps follow from K and g alone (CHOLMOD with one BLAS
// thread, as ctest sets), so equal K and g make equal Newton iterations.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <random>
#include <string>

#include "granular/mechanics/quasistatic.hpp"
#include "granular/mechanics/solvers.hpp"
#include "granular/pack.hpp"
#include "squeezed_packing.hpp"

using namespace granular;
using namespace granular::mechanics;

namespace {

// The evaluation runs on threads from 2 reduction blocks of pairs on (engine/pair_loop.hpp, 16 384
// pairs): 8000 spheres give ~34 000 pairs, 5000 ~21 000 (3000 give ~13 000, and every evaluation
// would run on one thread).
State<3> squeezed(int n = 8000) { return squeezed_packing(n, 5); }

MechanicsOptions with_threads(int t, double mu) {
  MechanicsOptions o;
  o.reference_pressure = 4e-5;
  o.mu = mu;
  o.threads = t;
  return o;
}

}  // namespace

TEST(Threads, FireRelaxationIsTheSameForAnyThreadCount) {
  const State<3> s0 = squeezed();
  std::vector<State<3>> out;
  std::vector<RelaxResult> rr;
  for (int t : {1, 2, 3, 5}) {
    State<3> s = s0;
    Workspace<3> ws;
    rr.push_back(relax_fixed_cell(s, with_threads(t, 0.0), ws, 1e-12, 400));
    out.push_back(std::move(s));
  }
  for (std::size_t k = 1; k < out.size(); ++k) {
    SCOPED_TRACE("run " + std::to_string(k));
    EXPECT_EQ(rr[k].steps, rr[0].steps);
    EXPECT_EQ(rr[k].pressure, rr[0].pressure);
    EXPECT_EQ(rr[k].residual, rr[0].residual);
    ASSERT_EQ(out[k].contacts.size(), out[0].contacts.size());
    for (int i = 0; i < out[0].size(); ++i) ASSERT_EQ(out[k].position[i], out[0].position[i]) << "particle " << i;
    for (std::size_t c = 0; c < out[0].contacts.size(); ++c)
      ASSERT_EQ(out[k].contacts[c].normal_force, out[0].contacts[c].normal_force);
  }
}

TEST(Threads, FrictionalResidualAndStiffnessAreTheSameForAnyThreadCount) {
  // A frictional state with rotations and tangential history: the squeezed packing, rotated a
  // little at random, with contacts refreshed (stored normal forces, zero tangential forces) and
  // then evaluated against that reference after a further small random motion.
  State<3> s0 = squeezed();
  std::mt19937_64 rng(9);
  std::normal_distribution<double> nd(0.0, 1e-3);
  for (auto& r : s0.rotation) r = Rot<3>(nd(rng), nd(rng), nd(rng));
  std::vector<Eigen::VectorXd> gs;
  std::vector<SparseMatrix> Ks;
  for (int t : {1, 2, 3, 5}) {
    State<3> ref = s0;
    Workspace<3> ws;
    const MechanicsOptions o = with_threads(t, 0.5);
    refresh_contacts(ref, o, ws);
    State<3> s = ref;
    std::mt19937_64 move(3);
    for (auto& x : s.position) x += Vec<3>(nd(move), nd(move), nd(move));
    Eigen::VectorXd g;
    Ks.push_back(stiffness_matrix(s, o, ws, &g, &ref));
    gs.push_back(g);
  }
  ASSERT_GT(gs[0].size(), 0);
  for (std::size_t k = 1; k < gs.size(); ++k) {
    SCOPED_TRACE("run " + std::to_string(k));
    EXPECT_TRUE(gs[k] == gs[0]);
    ASSERT_EQ(Ks[k].nonZeros(), Ks[0].nonZeros());
    EXPECT_TRUE(std::equal(Ks[k].valuePtr(), Ks[k].valuePtr() + Ks[k].nonZeros(), Ks[0].valuePtr()));
  }
}

// A lean FIRE step (forces only, writing of each pair only what the next step reads; frictionless:
// nothing, and the relaxation rewrites the records once when it stops) must follow the trajectory of
// full evaluations bit for bit: frictionless (relax_fixed_cell, and a triaxial increment relaxed
// first, whose Newton check reads the contact set the relaxation accepted) and with friction (the
// same increment with sliding contacts), on one thread and on two.
static void expect_same_state(const State<3>& a, const State<3>& b, bool frictional) {
  ASSERT_EQ(b.contacts.size(), a.contacts.size());
  ASSERT_GT(a.contacts.size(), 1000u);
  int sliding = 0;
  for (std::size_t c = 0; c < a.contacts.size(); ++c) {
    const auto &x = a.contacts[c], &y = b.contacts[c];
    ASSERT_EQ(x.i, y.i);
    ASSERT_EQ(x.j, y.j);
    ASSERT_EQ(x.normal_force, y.normal_force);
    ASSERT_EQ(x.tangential_force, y.tangential_force);
    ASSERT_EQ(x.sliding, y.sliding);
    sliding += x.sliding;
  }
  if (frictional) EXPECT_GT(sliding, 0);  // the sliding flag is exercised
  ASSERT_EQ(b.box.edges(), a.box.edges());
  for (int i = 0; i < a.size(); ++i) {
    ASSERT_EQ(b.position[i], a.position[i]) << "particle " << i;
    ASSERT_EQ(b.rotation[i], a.rotation[i]) << "particle " << i;
  }
}

// The start of the triaxial increments: the squeezed packing balanced frictionless, and the
// pressure it carries (the increment's lateral stress).
struct Balanced {
  State<3> state;
  double pressure = 0.0;
};
static Balanced balanced_from(const State<3>& s0) {
  Balanced b{s0};
  Workspace<3> ws;
  b.pressure = relax_fixed_cell(b.state, with_threads(1, 0.0), ws, 1e-2, 20000).pressure;
  return b;
}

// One triaxial increment relaxed first to 1e-2, no cut (a failed one would be rolled back); the
// state it ends in goes to `out`.
static IncrementResult<3> relaxed_increment(const Balanced& from, MechanicsOptions o, std::vector<State<3>>& out) {
  o.relaxation_first = true;
  o.tolerance = o.stress_tolerance = 1e-2;
  o.max_cuts = 0;
  State<3> s = from.state;
  Workspace<3> ws;
  const IncrementResult<3> ir = advance(s, StrainControl<3>::triaxial(-1e-3, from.pressure), o, ws);
  EXPECT_TRUE(ir.converged) << ir.message;
  out.push_back(std::move(s));
  return ir;
}

static void expect_same_increment(const IncrementResult<3>& a, const IncrementResult<3>& b) {
  EXPECT_GT(a.relaxation_steps, 20);  // the increment is relaxed by FIRE, not taken as it was
  EXPECT_EQ(b.relaxation_steps, a.relaxation_steps);
  EXPECT_EQ(b.iterations, a.iterations);
  EXPECT_EQ(b.residual, a.residual);
}

TEST(Threads, LeanFireStepsGiveTheBitsOfFullEvaluations) {
  const State<3> s0 = squeezed(5000);
  const Balanced balanced = balanced_from(s0);
  for (int t : {1, 2}) {
    SCOPED_TRACE("threads " + std::to_string(t));
    std::vector<State<3>> fixed, triax, smooth;
    std::vector<RelaxResult> rr;
    std::vector<IncrementResult<3>> ir, irs;
    for (bool lean : {true, false}) {
      MechanicsOptions o = with_threads(t, 0.0);
      o.lean_fire_steps = lean;
      State<3> s = s0;
      Workspace<3> ws;
      rr.push_back(relax_fixed_cell(s, o, ws, 1e-12, 300));
      fixed.push_back(std::move(s));
      irs.push_back(relaxed_increment(balanced, o, smooth));
      o.mu = 0.05;  // low, so that contacts slide within the increment
      ir.push_back(relaxed_increment(balanced, o, triax));
    }
    EXPECT_EQ(rr[1].steps, rr[0].steps);
    EXPECT_EQ(rr[1].residual, rr[0].residual);
    expect_same_state(fixed[0], fixed[1], false);
    expect_same_increment(irs[0], irs[1]);
    expect_same_state(smooth[0], smooth[1], false);
    expect_same_increment(ir[0], ir[1]);
    expect_same_state(triax[0], triax[1], true);
  }
}

// The relaxation's regions (MechanicsOptions::relaxation_region_share): which particles a region
// holds follows from g alone, and a region's evaluation is serial in pair order, so a frictional
// increment whose tail is relaxed by regions gives the same bits on any thread count, and it ends
// in balance as the whole relaxation does.
TEST(Threads, FireRegionsAreTheSameForAnyThreadCount) {
  const Balanced balanced = balanced_from(squeezed(5000));
  std::vector<State<3>> out;
  std::vector<IncrementResult<3>> ir;
  for (int t : {1, 2, 1}) {
    MechanicsOptions o = with_threads(t, 0.5);
    o.relaxation_region_share = ir.size() == 2 ? 0.0 : 0.25;  // deform's; 0: the whole relaxation
    // A long tail: a larger increment than relaxed_increment's, to a tighter force balance.
    o.relaxation_first = true;
    o.tolerance = 2e-3;
    o.stress_tolerance = 1e-2;
    o.max_cuts = 0;
    State<3> s = balanced.state;
    Workspace<3> ws;
    ir.push_back(advance(s, StrainControl<3>::triaxial(-4e-3, balanced.pressure), o, ws));
    EXPECT_TRUE(ir.back().converged) << ir.back().message;
    out.push_back(std::move(s));
  }
  EXPECT_GT(ir[0].region_steps, 0);
  expect_same_increment(ir[0], ir[1]);
  EXPECT_EQ(ir[1].region_steps, ir[0].region_steps);
  expect_same_state(out[0], out[1], true);
  EXPECT_EQ(ir[2].region_steps, 0);
  EXPECT_LE(ir[0].residual, 2e-3);
  EXPECT_LE(ir[2].residual, 2e-3);
  std::printf("FIRE steps %lld (%lld in regions) against %lld without regions\n", ir[0].relaxation_steps,
              ir[0].region_steps, ir[2].relaxation_steps);
}

// On 2 threads the pairs are cut where each thread's share of the time is even, and the cut moves
// as FIRE steps measure it (engine/pair_loop.cpp), so the cut differs from run to run.
// The bits must not: each particle sums its pairs in pair order and the blocks' sums go in block
// order wherever the cut falls. MechanicsOptions::pair_slice_cut pins the cut (far from even, and
// inside reduction blocks); the runs with the timed cut (not pinned) are the other tests of this file.
TEST(Threads, WhereThePairsAreCutDoesNotChangeTheBits) {
  const State<3> s0 = squeezed(5000);
  const Balanced balanced = balanced_from(s0);
  std::vector<State<3>> fixed, triax;
  std::vector<RelaxResult> rr;
  std::vector<IncrementResult<3>> ir;
  for (const double cut : {-1.0, 0.13, 0.5, 0.871}) {
    SCOPED_TRACE("cut " + std::to_string(cut));
    const bool serial = cut < 0.0;
    MechanicsOptions o = with_threads(serial ? 1 : 2, 0.0);
    if (!serial) o.pair_slice_cut = cut;
    State<3> s = s0;
    Workspace<3> ws;
    rr.push_back(relax_fixed_cell(s, o, ws, 1e-12, 300));
    fixed.push_back(std::move(s));
    o.mu = 0.05;  // a frictional increment relaxed first: lean frictional FIRE steps, then Newton
    ir.push_back(relaxed_increment(balanced, o, triax));
  }
  for (std::size_t k = 1; k < rr.size(); ++k) {
    SCOPED_TRACE("run " + std::to_string(k));
    EXPECT_EQ(rr[k].steps, rr[0].steps);
    EXPECT_EQ(rr[k].residual, rr[0].residual);
    expect_same_state(fixed[0], fixed[k], false);
    expect_same_increment(ir[0], ir[k]);
    expect_same_state(triax[0], triax[k], true);
  }
}
