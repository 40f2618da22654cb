// Exact and mean-field conductivity of periodic resistor networks.
//
// Closed forms for Bravais lattices of touching spheres (radius R, nearest-neighbour distance
// 2R, uniform contact conductance g = 1/R_c). Every site is a centre of inversion, so its bonds
// come in pairs +b, -b: with phi' = 0 the current out of each site is sum_b g G.b = 0, i.e. the
// mean field already satisfies Kirchhoff and exact == mean field. With number density rho and
// coordination Z, each site owns Z/2 bonds, and for a lattice with cubic (3D) or hexagonal/square
// (2D) symmetry sum_b b (x) b = (Z |b|^2 / d) I, so
//     K = (1/V) sum_c g l (x) l = rho g Z |b|^2 / (2 d) I.
//   simple cubic   a = 2R,        rho = 1/a^3, Z = 6,  |b| = a:      K = g/a      = g / (2R)
//   BCC            a = 4R/sqrt3,  rho = 2/a^3, Z = 8,  |b| = 2R:     K = 2g/a     = (sqrt3/2) g / R
//   FCC            a = 2sqrt2 R,  rho = 4/a^3, Z = 12, |b| = 2R:     K = 4g/a     = sqrt2 g / R
//   square         a = 2R,        rho = 1/a^2, Z = 4,  |b| = a:      K = g           (per area)
//   triangular     a = 2R,        rho = 2/(sqrt3 a^2), Z = 6:        K = sqrt3 g     (per area)
// In the reduced units of conduct.hpp (g Rbar_c = 1, R = 1): 1/2, sqrt3/2, sqrt2, 1, sqrt3.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <random>

#include "granular/neighbors.hpp"
#include "granular/transport/conduct.hpp"

using namespace granular;
using namespace granular::transport;

namespace {

// A periodic state from a conventional cell (rows), a basis (fractional), repeated `reps` times,
// with contacts between all pairs closer than 2R + 1e-6 (R = 1).
template <int D>
State<D> lattice(const Mat<D>& cell, const std::vector<Vec<D>>& basis, int reps) {
  State<D> s;
  s.box = Box<D>(cell * reps);
  IVec<D> n = IVec<D>::Zero();
  while (true) {
    for (const auto& b : basis) s.position.push_back(cell.transpose() * (n.template cast<double>() + b));
    int k = 0;
    while (k < D && ++n[k] == reps) n[k++] = 0;
    if (k == D) break;
  }
  s.radius.assign(s.position.size(), 1.0);
  s.rotation.assign(s.position.size(), Rot<D>::Zero());
  BruteForceSearch<D> search;
  std::vector<Pair<D>> pairs;
  search.find(s.box, s.position, s.radius, 1e-6, pairs);
  for (const auto& p : pairs) {
    Contact<D> c;
    c.i = p.i;
    c.j = p.j;
    c.shift = p.shift;
    c.normal_force = 1.0;
    s.contacts.push_back(c);
  }
  return s;
}

template <int D>
ConductionResult<D> unit_solve(const State<D>& s, Solver solver = Solver::kLdlt) {
  std::vector<double> g(s.contacts.size(), 1.0);
  ConductionOptions o;
  o.solver = solver;
  return solve_conduction<D>(s.box, s.position, s.contacts, g, o);
}

template <int D>
void expect_isotropic(const Mat<D>& k, double value, double tol = 1e-10) {
  EXPECT_LT((k - value * Mat<D>::Identity()).norm(), tol) << k;
}

}  // namespace

TEST(Lattice, SimpleCubic) {
  const auto s = lattice<3>(Mat<3>::Identity() * 2.0, {Vec<3>::Zero()}, 4);
  ASSERT_EQ(s.contacts.size(), 3u * s.position.size());  // Z = 6
  for (Solver sv : {Solver::kLdlt, Solver::kCg}) {
    const auto r = unit_solve(s, sv);
    expect_isotropic<3>(r.mean_field, 0.5);
    expect_isotropic<3>(r.exact, 0.5, 1e-8);
    EXPECT_EQ(r.spanning_rank, 3);
    EXPECT_EQ(r.spanning_particles, 64);
    EXPECT_EQ(r.components, 1);
  }
}

TEST(Lattice, BodyCentredCubic) {
  const double a = 4.0 / std::sqrt(3.0);
  const auto s = lattice<3>(Mat<3>::Identity() * a, {Vec<3>::Zero(), Vec<3>::Constant(0.5)}, 3);
  ASSERT_EQ(s.contacts.size(), 4u * s.position.size());  // Z = 8
  const auto r = unit_solve(s);
  expect_isotropic<3>(r.mean_field, std::sqrt(3.0) / 2.0);
  expect_isotropic<3>(r.exact, std::sqrt(3.0) / 2.0);
}

TEST(Lattice, FaceCentredCubic) {
  const double a = 2.0 * std::sqrt(2.0);
  const auto s = lattice<3>(Mat<3>::Identity() * a,
                            {Vec<3>(0, 0, 0), Vec<3>(0.5, 0.5, 0), Vec<3>(0.5, 0, 0.5), Vec<3>(0, 0.5, 0.5)}, 3);
  ASSERT_EQ(s.contacts.size(), 6u * s.position.size());  // Z = 12
  const auto r = unit_solve(s);
  expect_isotropic<3>(r.mean_field, std::sqrt(2.0));
  expect_isotropic<3>(r.exact, std::sqrt(2.0));
}

TEST(Lattice, Square) {
  const auto s = lattice<2>(Mat<2>::Identity() * 2.0, {Vec<2>::Zero()}, 6);
  ASSERT_EQ(s.contacts.size(), 2u * s.position.size());
  const auto r = unit_solve(s);
  expect_isotropic<2>(r.mean_field, 1.0);
  expect_isotropic<2>(r.exact, 1.0);
  EXPECT_EQ(r.spanning_rank, 2);
}

TEST(Lattice, TriangularInAShearedCell) {
  // Primitive cell rows a1 = (2, 0), a2 = (1, sqrt3): a lower-triangular, sheared cell.
  Mat<2> cell;
  cell << 2.0, 0.0, 1.0, std::sqrt(3.0);
  const auto s = lattice<2>(cell, {Vec<2>::Zero()}, 6);
  ASSERT_EQ(s.contacts.size(), 3u * s.position.size());  // Z = 6
  for (Solver sv : {Solver::kLdlt, Solver::kCg}) {
    const auto r = unit_solve(s, sv);
    expect_isotropic<2>(r.mean_field, std::sqrt(3.0));
    expect_isotropic<2>(r.exact, std::sqrt(3.0), 1e-8);
  }
}

// The same simple cubic lattice through the physical layer: K_SI = K_reduced / (R_c R).
TEST(Lattice, SimpleCubicInSiUnits) {
  const auto s = lattice<3>(Mat<3>::Identity() * 2.0, {Vec<3>::Zero()}, 3);
  ResistanceModel model;
  model.law = ConstantLaw{2.0};
  Material mat;
  mat.radius_m = 1e-3;
  model.scale = ForceScale::from(mat, 4e-5, 3);
  const auto r = conduct_snapshot(s, model);
  expect_isotropic<3>(r.exact, 0.5 / (2.0 * 1e-3), 1e-7);
  expect_isotropic<3>(r.mean_field, 250.0, 1e-9);
  expect_isotropic<3>(r.mean_field_uniform, 250.0, 1e-9);
  expect_isotropic<3>(r.exact_reduced, 0.5, 1e-10);
  EXPECT_DOUBLE_EQ(r.mean_resistance_ohm, 2.0);
  // Fields for 1 V/m along z: the potential drops by 2 mm * 1 V/m per layer, and every z contact
  // carries g * 2R * 1 V/m = 0.5 S * 2e-3 m * 1 V/m = 1 mA.
  for (std::size_t c = 0; c < s.contacts.size(); ++c) {
    const auto& k = s.contacts[c];
    const Vec<3> l = s.position[k.j] + s.box.shift_vector(k.shift) - s.position[k.i];
    EXPECT_NEAR(r.network.current[c], 0.5 * l[2] * 1e-3, 1e-12);
  }
  EXPECT_NEAR(r.network.potential[0] - r.network.potential[9], 2e-3, 1e-12);  // particle 9 is one layer up
}

namespace {

// A chain of n touching spheres along z through a box of height 2n, closed across the periodic
// boundary when `wrap`; with extra floating particles elsewhere.
State<3> chain(int n, bool wrap, bool floating) {
  State<3> s;
  const double L = 2.0 * n;
  Mat<3> h = Mat<3>::Identity() * L;
  h(0, 0) = h(1, 1) = 10.0;
  s.box = Box<3>(h);
  for (int p = 0; p < n; ++p) s.position.push_back(Vec<3>(1.0, 1.0, 2.0 * p));
  for (int p = 0; p + 1 < n; ++p) s.contacts.push_back({p, p + 1, IVec<3>::Zero(), 1.0, Vec<3>::Zero(), false});
  if (wrap) s.contacts.push_back({n - 1, 0, IVec<3>(0, 0, 1), 1.0, Vec<3>::Zero(), false});
  if (floating) {
    const int b = s.size();
    s.position.push_back(Vec<3>(5, 5, 1));  // a triangle cluster...
    s.position.push_back(Vec<3>(7, 5, 1));
    s.position.push_back(Vec<3>(6, 5 + std::sqrt(3.0), 1));
    s.contacts.push_back({b, b + 1, IVec<3>::Zero(), 1.0, Vec<3>::Zero(), false});
    s.contacts.push_back({b + 1, b + 2, IVec<3>::Zero(), 1.0, Vec<3>::Zero(), false});
    s.contacts.push_back({b + 2, b, IVec<3>::Zero(), 1.0, Vec<3>::Zero(), false});
    s.position.push_back(Vec<3>(5, 1, 5));  // ...and an isolated particle
  }
  s.radius.assign(s.size(), 1.0);
  return s;
}

}  // namespace

// Resistors in series: K_zz = G_s L / A with G_s = 1 / sum 1/g; mean field (1/V) sum g (2R)^2.
TEST(Network, SeriesChainWithFloatingClusters) {
  const auto s = chain(5, true, true);
  std::vector<double> g = {1.0, 2.0, 0.5, 4.0, 1.5, 7.0, 7.0, 7.0};
  const double gs = 1.0 / (1.0 + 0.5 + 2.0 + 0.25 + 1.0 / 1.5);
  const double V = 10.0 * 10.0 * 10.0, L = 10.0, A = 100.0;
  const auto r = solve_conduction<3>(s.box, s.position, s.contacts, g);
  EXPECT_NEAR(r.exact(2, 2), gs * L / A, 1e-12);
  EXPECT_NEAR(r.mean_field(2, 2), 4.0 * (1.0 + 2.0 + 0.5 + 4.0 + 1.5) / V, 1e-12);  // the flat triangle adds no zz
  // x and y: nothing flows across, in the exact solution or the mean field of a z chain.
  EXPECT_EQ(r.exact(0, 0), 0.0);
  EXPECT_EQ(r.exact(1, 1), 0.0);
  EXPECT_EQ(r.spanning_rank, 1);
  EXPECT_EQ(r.spanning_particles, 5);
  EXPECT_EQ(r.spanning_contacts, 5);
  EXPECT_EQ(r.floating_particles, 4);
  EXPECT_EQ(r.components, 3);
  // Floating cluster: currents exactly zero, potentials finite (equipotential).
  for (int c = 5; c < 8; ++c) EXPECT_EQ(r.current[c], 0.0);
  for (double p : r.potential) EXPECT_TRUE(std::isfinite(p));
  EXPECT_DOUBLE_EQ(r.potential[5], r.potential[6]);
  // Series: every chain contact carries the same current G_s * L (for unit G along z).
  for (int c = 0; c < 5; ++c) EXPECT_NEAR(r.current[c], gs * L, 1e-12);
  EXPECT_LT(r.kirchhoff_residual, 1e-12);
}

// The same chain, not closed across the boundary: it does not span, so it conducts nothing,
// while the mean field (which ignores Kirchhoff) still predicts a current.
TEST(Network, NonSpanningClusterConductsZero) {
  const auto s = chain(5, false, true);
  std::vector<double> g(s.contacts.size(), 1.0);
  const auto r = solve_conduction<3>(s.box, s.position, s.contacts, g);
  EXPECT_EQ(r.exact, Mat<3>::Zero());
  EXPECT_GT(r.mean_field(2, 2), 0.0);
  EXPECT_EQ(r.spanning_rank, 0);
  EXPECT_EQ(r.spanning_particles, 0);
  EXPECT_EQ(r.unknowns, 0);
  EXPECT_EQ(r.conducting_contacts, 7);
  for (double q : r.current) EXPECT_EQ(q, 0.0);
}

// A closed ring that does not wind around the cell is a cycle of winding zero: still rank 0.
TEST(Network, RingWithoutWindingDoesNotSpan) {
  State<2> s;
  s.box = Box<2>::cube(20.0);
  const int n = 8;
  const double rr = 1.0 / std::sin(M_PI / n);  // ring radius for touching neighbours
  for (int p = 0; p < n; ++p)
    s.position.push_back(Vec<2>(10 + rr * std::cos(2 * M_PI * p / n), 10 + rr * std::sin(2 * M_PI * p / n)));
  for (int p = 0; p < n; ++p) s.contacts.push_back({p, (p + 1) % n, IVec<2>::Zero(), 1.0, Vec<2>::Zero(), false});
  s.radius.assign(n, 1.0);
  const auto r = unit_solve(s);
  EXPECT_EQ(r.spanning_rank, 0);
  EXPECT_EQ(r.exact, Mat<2>::Zero());
}

// A chain wrapping diagonally in a sheared cell (winding (1,1)) conducts along its direction only.
TEST(Network, DiagonalWindingInShearedCell) {
  State<2> s;
  Mat<2> h;
  h << 8.0, 0.0, 3.0, 8.0;
  s.box = Box<2>(h);
  const Vec<2> span = s.box.shift_vector(IVec<2>(1, 1));  // (11, 8)
  const int n = 7;
  for (int p = 0; p < n; ++p) s.position.push_back(span * (double(p) / n));
  for (int p = 0; p + 1 < n; ++p) s.contacts.push_back({p, p + 1, IVec<2>::Zero(), 1.0, Vec<2>::Zero(), false});
  s.contacts.push_back({n - 1, 0, IVec<2>(1, 1), 1.0, Vec<2>::Zero(), false});
  s.radius.assign(n, 1.0);
  const auto r = unit_solve(s);
  EXPECT_EQ(r.spanning_rank, 1);
  // A uniform straight chain: exact == mean field = (1/A) n g l (x) l with l = span / n.
  const Vec<2> l = span / n;
  const Mat<2> expect = n * l * l.transpose() / s.box.volume();
  EXPECT_LT((r.exact - expect).norm(), 1e-12);
  EXPECT_LT((r.mean_field - expect).norm(), 1e-12);
}

// A particle touching its own image (tiny cell) conducts along that image direction.
TEST(Network, SelfContactAcrossTheBoundary) {
  State<3> s;
  Mat<3> h = Mat<3>::Identity() * 5.0;
  h(2, 2) = 1.9;
  s.box = Box<3>(h);
  s.position = {Vec<3>(1, 1, 1)};
  s.radius = {1.0};
  s.contacts.push_back({0, 0, IVec<3>(0, 0, 1), 1.0, Vec<3>::Zero(), false});
  const auto r = unit_solve(s);
  EXPECT_EQ(r.spanning_rank, 1);
  EXPECT_NEAR(r.exact(2, 2), 1.9 * 1.9 / s.box.volume(), 1e-12);
  EXPECT_NEAR(r.mean_field(2, 2), r.exact(2, 2), 1e-12);
}

TEST(Network, EmptyNetworkConductsZero) {
  State<3> s;
  s.box = Box<3>::cube(10.0);
  s.position = {Vec<3>(1, 1, 1), Vec<3>(5, 5, 5)};
  s.radius = {1.0, 1.0};
  const auto r = unit_solve(s);
  EXPECT_EQ(r.exact, Mat<3>::Zero());
  EXPECT_EQ(r.mean_field, Mat<3>::Zero());
  EXPECT_EQ(r.components, 2);
  EXPECT_EQ(r.floating_particles, 2);
  for (double p : r.potential) EXPECT_TRUE(std::isfinite(p));
}

namespace {

// A random network: random centres, contacts between pairs closer than a cutoff, random
// conductances spanning two decades. Dilute enough that some particles float.
template <int D>
std::pair<State<D>, std::vector<double>> random_network(int n, double reach, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  State<D> s;
  const double L = std::pow(n * (D == 2 ? 3.0 : 6.0), 1.0 / D);
  Mat<D> h = Mat<D>::Identity() * L;
  h(D - 1, 0) = 0.3 * L;  // sheared
  s.box = Box<D>(h);
  for (int p = 0; p < n; ++p) {
    Vec<D> f;
    for (int k = 0; k < D; ++k) f[k] = u(rng);
    s.position.push_back(s.box.to_cartesian(f));
  }
  s.radius.assign(n, 0.5);
  MicrocellSearch<D> search;
  std::vector<Pair<D>> pairs;
  search.find(s.box, s.position, s.radius, reach - 1.0, pairs);
  std::vector<double> g;
  for (const auto& p : pairs) {
    s.contacts.push_back({p.i, p.j, p.shift, 1.0, Vec<D>::Zero(), false});
    g.push_back(std::pow(10.0, 2.0 * u(rng) - 1.0));
  }
  return {s, g};
}

template <int D>
void check_random(int n, double reach, std::uint64_t seed) {
  auto [s, g] = random_network<D>(n, reach, seed);
  ConductionOptions ol, oc;
  ol.solver = Solver::kLdlt;
  oc.solver = Solver::kCg;
  oc.cg_tolerance = 1e-13;
  const auto r = solve_conduction<D>(s.box, s.position, s.contacts, g, ol);
  const auto rc = solve_conduction<D>(s.box, s.position, s.contacts, g, oc);
  ASSERT_EQ(r.spanning_rank, D) << "test network should percolate";
  ASSERT_GT(r.floating_particles, 0) << "test network should have floating particles";
  const double scale = r.mean_field.norm();
  // Symmetric, positive semidefinite, below the mean field (Loewner order).
  EXPECT_LT((r.exact - r.exact.transpose()).norm(), 1e-10 * scale);
  Eigen::SelfAdjointEigenSolver<Mat<D>> e0(0.5 * (r.exact + r.exact.transpose()));
  EXPECT_GT(e0.eigenvalues().minCoeff(), 0.0);
  Eigen::SelfAdjointEigenSolver<Mat<D>> e1(r.mean_field - r.exact);
  EXPECT_GT(e1.eigenvalues().minCoeff(), -1e-10 * scale);
  EXPECT_GT(e1.eigenvalues().maxCoeff(), 1e-3 * scale);  // strictly below for a random network
  // Kirchhoff at every particle.
  EXPECT_LT(r.kirchhoff_residual, 1e-10);
  EXPECT_LT(rc.kirchhoff_residual, 1e-8);
  EXPECT_LT((r.exact - rc.exact).norm(), 1e-8 * scale);
  // Energy identity for the field axis: G.K.G = (1/V) sum Q^2 / g (dissipation).
  double diss = 0.0;
  for (std::size_t c = 0; c < g.size(); ++c) diss += r.current[c] * r.current[c] / g[c];
  EXPECT_NEAR(r.exact(D - 1, D - 1), diss / s.box.volume(), 1e-10 * scale);
  // Net current out of each particle from the returned field, checked independently.
  std::vector<double> net(n, 0.0);
  double qmax = 0.0;
  for (std::size_t c = 0; c < g.size(); ++c) {
    net[s.contacts[c].i] += r.current[c];
    net[s.contacts[c].j] -= r.current[c];
    qmax = std::max(qmax, std::abs(r.current[c]));
  }
  for (int p = 0; p < n; ++p) EXPECT_LT(std::abs(net[p]), 1e-10 * qmax) << p;
}

}  // namespace

TEST(Network, RandomBelowMeanFieldAndConserving3D) { check_random<3>(600, 1.8, 11); }
TEST(Network, RandomBelowMeanFieldAndConserving2D) { check_random<2>(600, 2.4, 12); }

TEST(Network, RejectsBadInput) {
  State<3> s = chain(3, true, false);
  std::vector<double> g = {1.0, -1.0, 1.0};
  EXPECT_THROW(solve_conduction<3>(s.box, s.position, s.contacts, g), std::invalid_argument);
  g = {1.0, 1.0};
  EXPECT_THROW(solve_conduction<3>(s.box, s.position, s.contacts, g), std::invalid_argument);
}

// Hertz through the whole physical layer: every contact's resistance is the law's value at the
// scaled load, and Rbar_c is their average.
TEST(Physical, HertzResistancesFromScaledLoads) {
  State<3> s = chain(4, true, false);
  for (std::size_t c = 0; c < s.contacts.size(); ++c) s.contacts[c].normal_force = 1e-4 * (c + 1);
  s.contacts[1].normal_force = 0.0;  // an open contact breaks the chain
  ResistanceModel model;
  model.law = HertzLaw{};
  const Material mat;
  model.scale = ForceScale::from(mat, 4e-5, 3);
  const auto r = conduct_snapshot(s, model);
  const HertzLaw h;
  for (std::size_t c = 0; c < s.contacts.size(); ++c) {
    const double f = s.contacts[c].normal_force * 1e5 * 1.39e-3 * 1.39e-3 / 4e-5;
    EXPECT_NEAR(r.load_n[c], f, 1e-12 * f);
    if (c == 1) EXPECT_TRUE(std::isinf(r.resistance_ohm[c]));
    else EXPECT_DOUBLE_EQ(r.resistance_ohm[c], h.resistance(f, 1.39e-3, 1.39e-3));
  }
  EXPECT_EQ(r.network.conducting_contacts, 3);
  EXPECT_EQ(r.exact, Mat<3>::Zero());  // broken chain
  EXPECT_GT(r.mean_field(2, 2), 0.0);
  EXPECT_NEAR(r.mean_resistance_ohm, (r.resistance_ohm[0] + r.resistance_ohm[2] + r.resistance_ohm[3]) / 3.0, 1e-9);
}
