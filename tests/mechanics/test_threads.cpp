// Issue 7: the engine's results do not depend on the thread count. The residual's per-pair work
// runs on threads, each particle then sums its pairs in pair order and the scalar sums go block by
// block (engine.cpp, Impl::evaluate; the FIRE vector passes likewise, Engine::relax), so the claim
// tested is the strongest one: the same bits for 1, 2, 3 and 5 threads. The packing is large
// enough (3000 spheres: > 2 reduction blocks of pairs, 3 blocks of particles) that the threaded
// paths are taken; 3 and 5 threads cut the pairs inside reduction blocks (5: a thread's whole
// range inside one block), where the block's sum is finished after the loop. Newton's steps follow from K and g alone (CHOLMOD with one
// BLAS thread, as ctest sets), so equal K and g make equal Newton iterations.
#include <gtest/gtest.h>

#include <random>

#include "granular/mechanics/quasistatic.hpp"
#include "granular/mechanics/solvers.hpp"
#include "granular/pack.hpp"

using namespace granular;
using namespace granular::mechanics;

namespace {

// 3000 spheres packed loose and squeezed affinely to phi 0.66: deep overlaps, far from balance.
State<3> squeezed() {
  PackOptions po;
  po.dim = 3;
  po.n = 3000;
  po.phi = 0.30;
  std::mt19937_64 rng(5);
  State<3> s = pack<3>(po, rng);
  const double ev = std::log(0.66 / 0.30);
  const Mat<3> dE = (std::exp(-ev / 3) - 1.0) * Mat<3>::Identity();
  s.box.deform(dE);
  for (auto& x : s.position) x = Box<3>::affine(dE, x);
  s.rotation.assign(s.size(), Rot<3>::Zero());
  return s;
}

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
    for (std::size_t c = 0; c < out[0].contacts.size(); ++c) ASSERT_EQ(out[k].contacts[c].normal_force, out[0].contacts[c].normal_force);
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
