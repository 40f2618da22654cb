// Compaction physics (paper Sec. V): small frictionless packings compressed to jamming at
// P R / k_n = 4e-5 (3D) and 6e-5 (2D) by run_compact.
//
// Expectations, derived:
//  - Overlap: the mean contact force of an isostatic packing at jamming carrying p is
//    f = p v_p / (2 phi R) (p = N Z f 2R / (2 d V) with Z = 2d), i.e. f = c_3 P R^2 with
//    c_3 = 2 pi / (3 phi) ~ 3.4 in 3D; linear law: delta = f / k_n ~ 1.4e-4 R at P = 4e-5, well
//    below 1e-3 R ("nearly rigid"). We check 0.4 f_ref < <delta> k_n < 2.5 f_ref and
//    <delta> < 1e-3 R.
//  - Isostaticity: a frictionless packing jammed at P -> 0 is isostatic on its load-bearing
//    particles. Counting for N' non-rattlers in a periodic cell under pressure control: d (N' - 1)
//    fluctuation DOFs (one global translation removed) plus 1 volume DOF need N_c >= d (N' - 1) + 1
//    contacts, so Z' = 2 N_c / N' >= 2d - (2d - 2) / N'; the excess over isostatic grows like
//    sqrt(p) and is small at 4e-5: Z' <= 2d + 0.25.
//  - A few percent rattlers: on the mean of an ensemble (< 8 %; RattlersAreAFewPercentOnAverage2D),
//    and any one sample of ~60 particles below 15 % (the count is ~Poisson: 3 +- 1.7 of 60).
//  - The pressure equals P to the engine's stress tolerance (1e-6 relative), every particle
//    balanced to its force tolerance.
#include <gtest/gtest.h>

#include <cmath>
#include <sstream>

#include "helpers.hpp"

namespace {
using namespace mphys;

template <int D>
void expect_jammed_physics(const State<D>& s, double P, const char* what) {
  MechanicsOptions o;
  o.reference_pressure = P;
  const auto m = measure(s, o);
  const double f_ref = reference_force(o, D, 1.0);
  // Pressure and balance.
  EXPECT_NEAR(m.pressure, P, o.stress_tolerance * P * 1.0001) << what;
  const auto b = balance(s);
  const double fs = std::max(mean_fn(s), f_ref);
  EXPECT_LE(max_norm(b.force), o.tolerance * fs * (1 + 1e-9)) << what;
  // Rigid limit.
  EXPECT_LT(m.mean_overlap, 1e-3) << what;
  EXPECT_GT(m.mean_overlap, 0.4 * f_ref) << what;
  EXPECT_LT(m.mean_overlap, 2.5 * f_ref) << what;
  EXPECT_LT(m.max_overlap, 1e-2) << what;
  // Isostatic without rattlers.
  const int np = m.particles - m.rattlers;
  EXPECT_GE(m.z_nonrattler, 2.0 * D - (2.0 * D - 2.0) / np - 1e-12) << what << ": hypostatic";
  EXPECT_LE(m.z_nonrattler, 2.0 * D + 0.25) << what;
  EXPECT_LT(m.z, m.z_nonrattler + 1e-12) << what;
  EXPECT_LE(m.rattlers, 0.15 * m.particles) << what;
  EXPECT_EQ(m.floating_clusters, 0) << what;
}

TEST(Compaction, JammedFixture3D) { expect_jammed_physics(jammed3(), 4e-5, "3D N=64 seed 3"); }
TEST(Compaction, JammedFixture2D) { expect_jammed_physics(jammed2(), 6e-5, "2D N=60 bidisperse"); }

// The compaction itself, on several seeds: approach to jamming, then the pressure-controlled
// equilibrium at P (max_cycles = 0: run_compact stops right after it with CompactFailed naming the
// density, the state left at P). The equilibrium must converge and carry P.
class CompactSeeds : public ::testing::TestWithParam<int> {};

TEST_P(CompactSeeds, ReachesPressureAndIsIsostatic3D) {
  PackOptions po;
  po.dim = 3;
  po.n = 64;
  po.phi = 0.3;
  po.seed = static_cast<std::uint64_t>(GetParam());
  std::mt19937_64 rng(po.seed);
  State<3> s = pack<3>(po, rng);
  CompactOptions co;
  co.phi_target = 0.66;
  co.pressure = 4e-5;
  co.max_cycles = 0;
  std::string log;
  co.log = [&](const std::string& l) { log += l + "\n"; };
  bool threw = false;
  try {
    run_compact(co, s);
  } catch (const CompactFailed& e) {
    threw = true;
    EXPECT_NEAR(e.phi_reached, s.solid_fraction(), 1e-12);
    std::ostringstream os;
    os.precision(4);
    os << e.phi_reached;
    EXPECT_NE(std::string(e.what()).find(os.str()), std::string::npos) << e.what();
  }
  EXPECT_TRUE(threw) << "phi 0.66 cannot be reached";
  std::ostringstream name;
  name << "3D N=64 seed " << GetParam();
  expect_jammed_physics(s, 4e-5, name.str().c_str());
  if (HasFailure()) std::fprintf(stderr, "%s", log.c_str());
}

// Seeds 5 and 11: two packings on which the pressure-controlled equilibrium after the Newton
// approach (CompactOptions::newton_approach) was seen to stall; seed 3 is the fixture's.
INSTANTIATE_TEST_SUITE_P(Seeds, CompactSeeds, ::testing::Values(5, 11));

// The rattler fraction is an ensemble property: 16 packings of the jammed2 recipe (60 bidisperse
// disks) with seeds 1-16. Measured (the default approach, which keeps its first carrying packing
// and settles it at P by the barostat relaxation): 0-8 rattlers, 3.2 on the mean (5.3 %). The
// 1000-sphere packings have 1.2-2.3 %, the 10^4-sphere ones 1.4-1.6 % (docs/performance.md,
// "Scaling with N"): small samples have more.
TEST(Compaction, RattlersAreAFewPercentOnAverage2D) {
  double sum = 0.0;
  const int seeds = 16;
  for (int seed = 1; seed <= seeds; ++seed) {
    PackOptions po = jammed2_recipe();
    po.seed = static_cast<std::uint64_t>(seed);
    std::mt19937_64 rng(po.seed);
    State<2> s = pack<2>(po, rng);
    CompactOptions co;
    co.phi_target = 0.9;
    co.stop_at_jamming = true;
    const auto r = run_compact(co, s);
    ASSERT_TRUE(r.jammed && r.converged) << "seed " << seed << ": " << r.note;
    EXPECT_NEAR(r.pressure, 6e-5, 6e-5 * 1.0001e-6) << "seed " << seed;
    EXPECT_LE(r.final.rattlers, 0.15 * po.n) << "seed " << seed;
    sum += static_cast<double>(r.final.rattlers) / po.n;
  }
  EXPECT_LT(sum / seeds, 0.08);
  EXPECT_GT(sum / seeds, 0.0);
}

// The barostat ladder (CompactOptions::barostat_ladder_ratio): the first carrying packing of a
// 200-sphere compaction lands at 10-70 P; coming down to P a factor 3 at a time must end in the
// same kind of state as straight to P: at P to the full tolerance (the rungs' looser tolerance
// must not leak into the result), isostatic, and as dense within the scatter between jammed
// packings of 200 spheres (phi 0.627-0.633 over seeds 1-3). Measured: phi 0.63333 /
// 0.63340 and Z' 6.030 / 6.071 (seed 1, straight / ladder), 0.62974 / 0.62973 and 6.050 / 6.070
// (seed 3). Whether it is faster is measured by bench/scaling_compact.py, not here.
TEST(Compaction, BarostatLadderEndsInTheSameJammedState) {
  for (const int seed : {1, 3}) {
    PackOptions po;
    po.dim = 3;
    po.n = 200;
    po.phi = 0.3;
    po.seed = static_cast<std::uint64_t>(seed);
    std::mt19937_64 rng(po.seed);
    const State<3> loose = pack<3>(po, rng);
    double phi[2] = {0, 0}, z[2] = {0, 0};
    for (const bool ladder : {false, true}) {
      State<3> s = loose;
      CompactOptions co;
      co.phi_target = 0.70;
      co.stop_at_jamming = true;
      co.barostat_ladder_ratio = ladder ? 3.0 : 0.0;
      co.debug = true;
      int rungs = 0;
      co.log = [&](const std::string& l) { rungs += l.find("relaxed at p/P") != std::string::npos; };
      const auto r = run_compact(co, s);
      const std::string what = "seed " + std::to_string(seed) + (ladder ? ", ladder" : ", straight");
      ASSERT_TRUE(r.jammed && r.converged) << what << ": " << r.note;
      if (ladder) EXPECT_GE(rungs, 2) << what << ": the carrying packing should start well above 3 P";
      else EXPECT_EQ(rungs, 0) << what;
      expect_jammed_physics(s, 4e-5, what.c_str());
      phi[ladder] = r.phi;
      z[ladder] = r.final.z_nonrattler;
    }
    EXPECT_NEAR(phi[1], phi[0], 3e-3) << "seed " << seed;
    EXPECT_NEAR(z[1], z[0], 0.1) << "seed " << seed;
  }
}

// A target below jamming: the state is balanced at the target volume, does not carry P, and the
// result says so.
TEST(Compaction, BelowJammingIsRecordedNotJammed) {
  PackOptions po;
  po.dim = 3;
  po.n = 32;
  po.phi = 0.3;
  po.seed = 2;
  std::mt19937_64 rng(po.seed);
  State<3> s = pack<3>(po, rng);
  CompactOptions co;
  co.phi_target = 0.5;
  const auto r = run_compact(co, s);
  EXPECT_FALSE(r.jammed);
  EXPECT_TRUE(r.converged);
  EXPECT_NEAR(r.phi, 0.5, co.phi_tolerance);
  EXPECT_LT(r.pressure, 0.25 * r.pressure_target);
  EXPECT_NE(r.note.find("below jamming"), std::string::npos) << r.note;
  EXPECT_NEAR(r.pressure_target, 4e-5, 0.0);
  MechanicsOptions o;
  EXPECT_LT(measure(s, o).mean_overlap, 1e-3);
}

// compact on particles renumbered along the space-filling curve (spatial_order.hpp, forced on
// here: by default only from 20 000 particles) returns them in the input's numbering, with the
// contacts mapped back: a frictional 2D bidisperse compaction, so that a contact whose ends swap
// must also have its tangential force negated, or the stored forces would not balance.
TEST(Compaction, SpatialOrderReturnsTheInputNumbering) {
  const PackOptions po = jammed2_recipe();
  std::mt19937_64 rng(po.seed);
  const State<2> loose = pack<2>(po, rng);
  State<2> s = loose;
  CompactOptions co;
  co.phi_target = 0.86;
  co.max_cycles = 0;
  co.mechanics.mu = 0.3;
  co.mechanics.spatial_order_from = 1;
  try {
    run_compact(co, s);
  } catch (const CompactFailed&) {
    // Expected: the approach's state, equilibrated at P.
  }
  ASSERT_EQ(s.size(), loose.size());
  EXPECT_EQ(s.radius, loose.radius);  // bidisperse in random order: a wrong numbering shows
  ASSERT_FALSE(s.contacts.empty());
  // In cell coordinates a particle moves little during the compaction (affine shrinking plus
  // fluctuations of a few radii); another particle's number would put it anywhere.
  int moved = 0;
  for (int i = 0; i < s.size(); ++i) {
    Vec<2> d = s.box.to_fractional(s.position[i]) - loose.box.to_fractional(loose.position[i]);
    d -= d.array().round().matrix();
    moved += d.norm() > 0.2;
  }
  EXPECT_LT(moved, s.size() / 4) << "particles far from where they started: not their own numbers";
  MechanicsOptions o;
  o.reference_pressure = 6e-5;
  const auto m = measure(s, o);
  EXPECT_NEAR(m.pressure, 6e-5, 1e-3 * 6e-5);
  const auto b = balance(s);
  const double fs = std::max(mean_fn(s), reference_force(o, 2, 1.0));
  double ft = 0.0;
  for (const auto& c : s.contacts) {
    EXPECT_LE(c.i, c.j);
    ft = std::max(ft, c.tangential_force.norm());
  }
  EXPECT_GT(ft, 0.1 * fs);  // the tangential forces are there to be mapped
  EXPECT_LE(max_norm(b.force), co.mechanics.tolerance * fs * (1 + 1e-9));
  EXPECT_LE(max_norm(b.torque), co.mechanics.tolerance * fs * 1.4 * (1 + 1e-9));  // torque arm <= R_max
}

}  // namespace

// Frictional compaction (compact --mu): Coulomb friction stabilises looser networks, so the
// jamming density falls with mu from random close packing (mu = 0, Z' ~ 2d) towards random loose
// packing, and the coordination of the load-bearing network towards the frictional isostatic
// bound d + 1 (mu -> inf: each contact carries d force components against d + d(d-1)/2 balance
// equations per particle -> Z' >= d + 1). The same 48-sphere packing at mu = 0 and mu = 1. One
// realization of 48 spheres scatters by ~0.02 in phi_J (measured with Newton first on two
// packings: 0.620 / 0.553 and 0.620 / 0.508 at mu = 0 / 1; mu = 0.3 fell at 0.538 on both, so
// single-realization monotonicity in between is not tested); Z' 5.96 / 4.18. With relaxation first
// (compact's default with friction): 0.6132 / 0.5146, Z' 5.96 / 4.14 (0.3 s; Newton first takes
// ~10 s).
TEST(Compaction, FrictionJamsLooserTowardsIsostaticDPlusOne3D) {
  PackOptions po;
  po.dim = 3;
  po.n = 48;
  po.phi = 0.3;
  po.seed = 1;
  std::vector<double> phi;
  std::vector<double> zp;
  for (double mu : {0.0, 1.0}) {
    std::mt19937_64 rng(po.seed);
    State<3> s = pack<3>(po, rng);
    CompactOptions co;
    co.phi_target = 0.75;
    co.pressure = 4e-5;
    co.stop_at_jamming = true;
    co.mechanics.mu = mu;
    const auto r = run_compact(co, s);
    ASSERT_TRUE(r.jammed && r.converged) << "mu " << mu << ": " << r.note;
    MechanicsOptions o;
    o.mu = mu;
    o.reference_pressure = 4e-5;
    const auto m = measure(s, o);
    EXPECT_NEAR(m.pressure, 4e-5, 1e-6 * 4e-5 * 1.0001) << "mu " << mu;
    const auto b = balance(s);
    const double fs = std::max(mean_fn(s), reference_force(o, 3, 1.0));
    EXPECT_LE(max_norm(b.force), o.tolerance * fs * (1 + 1e-9)) << "mu " << mu;
    if (mu > 0) {
      EXPECT_LE(max_norm(b.torque), o.tolerance * fs * (1 + 1e-9)) << "mu " << mu;
      EXPECT_LE(m.max_cone_ratio, 1.0 + 1e-12) << "mu " << mu;
    }
    EXPECT_LT(m.mean_overlap, 1e-3) << "mu " << mu;
    EXPECT_EQ(m.floating_clusters, 0) << "mu " << mu;
    phi.push_back(m.solid_fraction);
    zp.push_back(m.z_nonrattler);
  }
  std::printf("phi_J %.4f / %.4f, Z' %.3f / %.3f at mu 0 / 1\n", phi[0], phi[1], zp[0], zp[1]);
  EXPECT_GT(phi[0], 0.60);
  EXPECT_GT(phi[0], phi[1] + 0.04);
  EXPECT_LT(phi[1], 0.57);
  EXPECT_GT(zp[0], 5.7);
  EXPECT_GE(zp[1], 3.9);  // d + 1, less a finite-N allowance (one global translation)
  EXPECT_LT(zp[1], 4.6);
}
