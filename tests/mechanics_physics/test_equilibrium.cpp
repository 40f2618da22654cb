// Converged states balance; rattlers and detached clusters are identified, counted and left in
// place. Balances are computed here from the stored contacts (helpers.hpp: torque = (contact
// point - centre) x force), not taken from the engine's measure().
#include <gtest/gtest.h>

#include <cmath>

#include "helpers.hpp"

namespace {
using namespace mphys;

// Check a converged state: every particle's force and torque / R below tolerance x force scale,
// the Coulomb cone, sliding contacts on the cone, sigma symmetric up to O(delta / R) (the torque
// balance makes sum_c l x f = -sum_c delta_c n x f_t, tiny), the engine's stress equal to ours.
template <int D>
void expect_balanced(const State<D>& s, const MechanicsOptions& o, double P, const char* what) {
  EXPECT_LE(max_particle_residual(s, o), o.tolerance * (1.0 + 1e-9)) << what;
  int sliding = 0;
  for (const auto& c : s.contacts) {
    EXPECT_GT(c.normal_force, 0.0);
    EXPECT_LE(c.tangential_force.norm(), o.mu * c.normal_force * (1.0 + 1e-12)) << what;
    EXPECT_LT(std::abs(c.tangential_force.dot(branch(s, c).normalized())), 1e-12 * c.normal_force) << what;
    if (c.sliding) {
      ++sliding;
      EXPECT_NEAR(c.tangential_force.norm(), o.mu * c.normal_force, 1e-9 * o.mu * c.normal_force) << what;
    }
  }
  EXPECT_GT(sliding, 0) << what << ": the test should exercise sliding contacts";
  const Mat<D> sig = stress(s);
  const double p = sig.trace() / D;
  EXPECT_NEAR(p, P, o.stress_tolerance * P * 1.0001) << what;
  EXPECT_LT((sig - sig.transpose()).norm(), 2e-4 * p) << what << "\n" << sig;
  const auto m = measure(s, o);
  EXPECT_LT((m.stress - sig).norm(), 1e-12 * p) << what;
  EXPECT_LE(m.max_cone_ratio, 1.0 + 1e-12);
}

// A jammed packing made frictional (mu = 0.5) and sheared at constant pressure P in small
// increments until contacts slide.
TEST(Equilibrium, ShearedFrictionalState3D) {
  const double P = 4e-5;
  MechanicsOptions o;
  o.mu = 0.5;
  o.reference_pressure = P;
  State<3> s = jammed3();
  Workspace<3> ws;
  refresh_contacts(s, o, ws);
  for (int k = 0; k < 4; ++k) {
    const auto r = advance(s, StrainControl<3>::simple_shear(5e-5, P), o, ws);
    ASSERT_TRUE(r.converged) << "increment " << k << ": " << r.message;
  }
  expect_balanced(s, o, P, "3D");
}

TEST(Equilibrium, ShearedFrictionalState2D) {
  const double P = 6e-5;
  MechanicsOptions o;
  o.mu = 0.5;
  o.reference_pressure = P;
  State<2> s = jammed2();
  Workspace<2> ws;
  refresh_contacts(s, o, ws);
  for (int k = 0; k < 4; ++k) {
    const auto r = advance(s, StrainControl<2>::simple_shear(5e-5, P), o, ws);
    ASSERT_TRUE(r.converged) << "increment " << k << ": " << r.message;
  }
  expect_balanced(s, o, P, "2D");
}

// ---------------------------------------------------------------------------------------------
// Planted rattlers and a detached cluster in a compressed FCC crystal (108 sites, L = 2 - 1e-4,
// A = sqrt(2) L) with three vacancies far apart:
//  - V1: a sphere of radius 0.5 at the vacancy centre, touching nothing (nearest surfaces at
//    L - 1 = 1 from the centre): a rattler with 0 contacts;
//  - V2: a sphere of radius 0.6 moved towards one neighbour (direction d, |d| = L) by
//    s = L - 1 - 0.6 + 1e-4, overlapping that neighbour by 1e-4 and clear of the others (at 60
//    degrees: sqrt(s^2 + L^2 - s L) = 1.83 > 1.6): a rattler with 1 (unbalanced) contact;
//  - V3: an octahedron of 6 spheres, centres at v +- 0.5 e_a, radius r = 0.5/sqrt2 + 5e-5: edge
//    neighbours overlap by 1e-4 (4 contacts each, opposite vertices 1 apart > 2r), the nearest
//    crystal surface 1.684 - 1 - r = 0.33 away: 4 >= D + 1 contacts each, so not rattlers, but a
//    connected group that does not wrap the cell: a floating cluster of 6.
// Expected classification (frictionless): 2 rattlers, 1 floating cluster of 6 particles.
// The octahedron's overlaps push it apart (a free cluster with repulsive contacts cannot be in
// equilibrium: sum_c f_c r_c = sum_i x_i . F_i = 0 forces every f_c = 0), so after the
// equilibrium its contacts open: 8 rattlers, no floating cluster, nothing moved by more than a few
// overlaps, no NaN.
struct Planted {
  State<3> s;
  std::vector<int> v1, v2, cluster;
};

Planted planted() {
  const double L = 2.0 - 1e-4, A = std::sqrt(2.0) * L;
  State<3> c = fcc(3, L);
  // Vacancies: basis atom 0 of cubes (0,0,0), (1,1,1)+basis 1, (2,2,0)+basis 2 (index = 4 (9x + 3y + z) + b).
  const int vac[3] = {4 * 0 + 0, 4 * (9 + 3 + 1) + 1, 4 * (18 + 6 + 0) + 2};
  Planted p;
  std::vector<Vec<3>> site;
  for (int k : vac) site.push_back(c.position[k]);
  State<3> s;
  s.box = c.box;
  for (int i = 0; i < c.size(); ++i)
    if (i != vac[0] && i != vac[1] && i != vac[2]) {
      s.position.push_back(c.position[i]);
      s.radius.push_back(1.0);
    }
  auto add = [&](const Vec<3>& x, double r) {
    s.position.push_back(s.box.wrap(x));
    s.radius.push_back(r);
    return s.size() - 1;
  };
  p.v1.push_back(add(site[0], 0.5));
  const Vec<3> d = Vec<3>(1, 1, 0).normalized();
  p.v2.push_back(add(site[1] + (L - 1.0 - 0.6 + 1e-4) * d, 0.6));
  const double r = 0.5 / std::sqrt(2.0) + 5e-5;
  for (int a = 0; a < 3; ++a)
    for (double sg : {-1.0, 1.0}) p.cluster.push_back(add(site[2] + sg * 0.5 * Vec<3>::Unit(a), r));
  s.rotation.assign(s.size(), Rot<3>::Zero());
  (void)A;
  p.s = s;
  return p;
}

void run_planted(double mu) {
  Planted p = planted();
  MechanicsOptions o;
  o.mu = mu;
  o.reference_pressure = 1e-5;
  Workspace<3> ws;
  refresh_contacts(p.s, o, ws);
  const Classification c0 = classify(p.s, o);
  // Before: the planted particles are recognised.
  EXPECT_EQ(c0.rattler[p.v1[0]], 1);
  EXPECT_EQ(c0.rattler[p.v2[0]], 1);
  int rattlers_in_crystal = 0;
  for (int i = 0; i < p.v1[0]; ++i) rattlers_in_crystal += c0.rattler[i];
  EXPECT_EQ(rattlers_in_crystal, 0);
  for (int i : p.cluster) {
    EXPECT_EQ(c0.rattler[i], 0) << "octahedron vertex has 4 contacts";
    EXPECT_EQ(c0.floating[i], 1);
  }
  EXPECT_EQ(c0.rattlers, 2);
  EXPECT_EQ(c0.floating_clusters, 1);
  EXPECT_EQ(c0.floating_particles, 6);
  const auto m0 = measure(p.s, o);
  EXPECT_EQ(m0.rattlers, 2);
  EXPECT_EQ(m0.floating_clusters, 1);
  // Z without rattlers: the crystal and the cluster count, the two rattlers do not.
  EXPECT_NEAR(m0.z_nonrattler, 2.0 * (m0.contacts - 1) / (p.s.size() - 2.0), 1e-12);

  const State<3> before = p.s;
  const auto r = advance(p.s, StrainControl<3>::fixed(), o, ws);
  EXPECT_TRUE(r.converged) << r.message;
  for (int i = 0; i < p.s.size(); ++i) {
    ASSERT_TRUE(p.s.position[i].allFinite());
    const double moved = p.s.box.minimum_image(Vec<3>(p.s.position[i] - before.position[i])).norm();
    EXPECT_LT(moved, 1e-2) << "particle " << i << " was not left in place";
  }
  EXPECT_EQ((p.s.position[p.v1[0]] - before.position[p.v1[0]]).norm(), 0.0) << "a free rattler is not moved";
  const auto m = measure(p.s, o);
  EXPECT_TRUE(m.stress.allFinite());
  const Classification c1 = classify(p.s, o);
  EXPECT_EQ(c1.rattler[p.v1[0]], 1);
  EXPECT_EQ(c1.rattler[p.v2[0]], 1);
  for (int i : p.cluster) EXPECT_EQ(c1.rattler[i], 1) << "the cluster's contacts open";
  EXPECT_EQ(c1.rattlers, 8);
  EXPECT_EQ(c1.floating_clusters, 0);
  // The balance of every particle (rattlers included: they carry no force now).
  const auto b = balance(p.s);
  const double fs = std::max(mean_fn(p.s), reference_force(o, 3, 1.0));
  for (int i = 0; i < p.s.size(); ++i) EXPECT_LE(b.force[i].norm(), o.tolerance * fs * (1 + 1e-9)) << i;
}

TEST(Equilibrium, PlantedRattlersAndDetachedClusterFrictionless) { run_planted(0.0); }
TEST(Equilibrium, PlantedRattlersAndDetachedClusterFrictional) {
  // With friction the rattler rule is < 2 contacts: V1 (0) and V2 (1) are rattlers, the
  // octahedron (4 each) a floating cluster, as above.
  run_planted(0.5);
}

}  // namespace
