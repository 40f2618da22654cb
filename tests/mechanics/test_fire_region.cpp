// A FIRE region's evaluation (engine/fire_region.hpp, PairLoop::evaluate_region) against the
// whole network's: with only the region's mobile particles moved since the last whole evaluation,
// the generalised forces of every particle, members and the rest, must be the bits a whole
// evaluation from the same records gives. White-box: the engine's own modules, built from the library's sources.
#include <gtest/gtest.h>

#include <algorithm>
#include <random>

#include "engine/balance.hpp"
#include "engine/contact_network.hpp"
#include "engine/fire_region.hpp"
#include "engine/pair_loop.hpp"
#include "engine/scene.hpp"
#include "squeezed_packing.hpp"

using namespace granular;
using namespace granular::mechanics;
using namespace granular::mechanics::engine;

namespace {

struct Network {
  Scene<3> scene;
  ContactNetwork<3> net{scene};
  PairLoop<3> loop{scene};
};

// Frictional (ND = 6) and frictionless (ND = 3): a lean or bare FIRE step's evaluation, then the
// mobile particles of a region around the `seeds` worst-balanced moved and turned at random. On
// threads, a region large enough to be evaluated on them.
template <int ND>
void expect_region_gives_the_whole_evaluation(double mu, int threads = 1, int seeds = 20) {
  State<3> s = squeezed_packing(3000, 11);
  MechanicsOptions o;
  o.mu = mu;
  o.reference_pressure = 4e-5;
  o.threads = threads;
  Network a;
  a.scene.configure(s, o);
  a.net.ensure_list(s);
  a.net.load_refs(s);
  const Evaluation mode = mu > 0.0 ? Evaluation::kLean : Evaluation::kBare;
  a.loop.evaluate<ND>(s, a.net, Evaluation::kFull);
  a.loop.evaluate<ND>(s, a.net, mode);
  // The particles above a threshold that leaves a few dozen of them: a region of a few hundred.
  Eigen::VectorXd r(s.size());
  for (int i = 0; i < s.size(); ++i) r[i] = particle_max<3, ND>(a.loop.g, s.radius, i, i + 1, true);
  std::vector<double> sorted(r.data(), r.data() + r.size());
  std::sort(sorted.begin(), sorted.end());
  const double threshold = sorted[sorted.size() - static_cast<std::size_t>(seeds)];
  Region rg;
  ASSERT_TRUE((build_region<3, ND>(a.net, a.loop.g, s.radius, threshold, 5 * seeds, 1, 0.5, rg)));
  ASSERT_GT(rg.particles.size(), rg.mobile.size());
  ASSERT_LT(rg.pairs.size(), a.net.pairs.size() / 2);
  if (threads > 1) ASSERT_GE(rg.pairs.size(), PairLoop<3>::kRegionParallelPairs);
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int i : rg.mobile) {
    s.position[i] += 2e-3 * Vec<3>(u(rng), u(rng), u(rng));
    if (ND == 6) s.rotation[i] += 2e-3 * Rot<3>(u(rng), u(rng), u(rng));
  }
  // Both from the same records: a settling evaluation restarts each contact's history, and a
  // sliding contact evaluated twice at the same place is projected on the cone twice.
  const auto ref0 = a.net.ref;
  const auto ev0 = a.net.ev;
  const Eigen::VectorXd g0 = a.loop.g;
  a.loop.evaluate_region<ND>(s, a.net, rg, mode);
  const Eigen::VectorXd g_region = a.loop.g;
  a.net.ref = ref0;
  a.net.ev = ev0;
  a.loop.evaluate<ND>(s, a.net, mode);
  long differ = 0;
  for (long k = 0; k < g_region.size(); ++k) differ += g_region[k] != a.loop.g[k];
  EXPECT_EQ(differ, 0) << "of " << g_region.size() << " generalised forces";
  // And the region moved something: its forces changed.
  EXPECT_GT((g_region - g0).norm(), 0.0);
}

}  // namespace

TEST(FireRegion, FrictionalRegionGivesTheBitsOfTheWholeEvaluation) { expect_region_gives_the_whole_evaluation<6>(0.5); }

TEST(FireRegion, FrictionlessRegionGivesTheBitsOfTheWholeEvaluation) {
  expect_region_gives_the_whole_evaluation<3>(0.0);
}

// On two threads each evaluates part of the region's pairs and the members' forces are gathered:
// the same bits as the whole evaluation (itself the same on any thread count, test_threads).
TEST(FireRegion, RegionOnTwoThreadsGivesTheBitsOfTheWholeEvaluation) {
  expect_region_gives_the_whole_evaluation<6>(0.5, 2, 40);
  expect_region_gives_the_whole_evaluation<3>(0.0, 2, 40);
}

TEST(FireRegion, RegionIsTheSeedsTheirNeighboursAndEveryPairOfThem) {
  State<3> s = squeezed_packing(3000, 11);
  MechanicsOptions o;
  o.threads = 1;
  Network a;
  a.scene.configure(s, o);
  a.net.ensure_list(s);
  a.loop.evaluate<3>(s, a.net, Evaluation::kFull);
  // One seed: g is zero but at particle 7.
  Eigen::VectorXd g = Eigen::VectorXd::Zero(static_cast<long>(s.size()) * 3);
  g[7 * 3] = 1.0;
  Region rg;
  ASSERT_TRUE((build_region<3, 3>(a.net, g, s.radius, 0.5, 1, 1, 1.0, rg)));
  std::vector<int> neighbours{7};
  for (int q = a.net.inc_off[7]; q < a.net.inc_off[8]; ++q) {
    const auto& pr = a.net.pairs[static_cast<std::size_t>(a.net.inc[q] >> 1)];
    neighbours.push_back(pr.i == 7 ? pr.j : pr.i);
  }
  std::sort(neighbours.begin(), neighbours.end());
  neighbours.erase(std::unique(neighbours.begin(), neighbours.end()), neighbours.end());
  EXPECT_EQ(rg.mobile, neighbours);
  for (int i : rg.mobile) EXPECT_TRUE(rg.member[i]);
  // Every pair of a member is listed, once, in order; no other pair is.
  std::vector<std::size_t> expected;
  for (std::size_t p = 0; p < a.net.pairs.size(); ++p)
    if (rg.member[a.net.pairs[p].i] || rg.member[a.net.pairs[p].j]) expected.push_back(p);
  EXPECT_EQ(rg.pairs, expected);
  // Members are the mobile ones and their neighbours, nothing further.
  for (int i = 0; i < s.size(); ++i) {
    if (!rg.member[i]) continue;
    bool near_mobile = std::binary_search(rg.mobile.begin(), rg.mobile.end(), i);
    for (int q = a.net.inc_off[i]; q < a.net.inc_off[i + 1] && !near_mobile; ++q) {
      const auto& pr = a.net.pairs[static_cast<std::size_t>(a.net.inc[q] >> 1)];
      near_mobile = std::binary_search(rg.mobile.begin(), rg.mobile.end(), pr.i == i ? pr.j : pr.i);
    }
    EXPECT_TRUE(near_mobile) << i;
  }
  // The seed and its neighbours are flagged mobile, the ring beyond them members only.
  for (int i = 0; i < s.size(); ++i)
    EXPECT_EQ(rg.member[i] == Region::kMobile, std::binary_search(rg.mobile.begin(), rg.mobile.end(), i)) << i;
  // Not worth it when its pairs exceed the share, or with more seeds than allowed: empty.
  EXPECT_FALSE((build_region<3, 3>(a.net, g, s.radius, 0.5, 1, 1, 1e-6, rg)));
  EXPECT_TRUE(rg.mobile.empty() && rg.pairs.empty());
  g[8 * 3] = 1.0;
  EXPECT_FALSE((build_region<3, 3>(a.net, g, s.radius, 0.5, 1, 1, 1.0, rg)));
  EXPECT_TRUE(rg.mobile.empty() && rg.particles.empty() && rg.pairs.empty());
  EXPECT_TRUE((build_region<3, 3>(a.net, g, s.radius, 0.5, 2, 1, 1.0, rg)));
}
