// Radial distribution function: ideal gas, lattice shells, kernel == microcell == brute force.
#include <gtest/gtest.h>

#include <random>

#include "granular/transport/rdf.hpp"

using namespace granular;
using namespace granular::transport;

namespace {

template <int D>
std::vector<Vec<D>> uniform_points(const Box<D>& box, int n, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<Vec<D>> x(n);
  for (auto& p : x) {
    Vec<D> f;
    for (int k = 0; k < D; ++k) f[k] = u(rng);
    p = box.to_cartesian(f);
  }
  return x;
}

template <int D>
Box<D> sheared_box(double L, double gamma) {
  Mat<D> h = Mat<D>::Identity() * L;
  h(D - 1, 0) = gamma * L;
  return Box<D>(h);
}

// Poisson points: <g> = 1 in every bin, within the ensemble standard error.
template <int D>
void ideal_gas(int n, double L, double rmax, int bins, int snapshots) {
  std::mt19937_64 rng(7 + D);
  const Box<D> box = sheared_box<D>(L, 0.4);
  std::vector<double> radius(n, 0.5);  // mean diameter 1
  RdfEnsemble ens(rmax, bins, D);
  for (int s = 0; s < snapshots; ++s)
    ens.add(pair_histogram<D>(box, uniform_points<D>(box, n, rng), radius, rmax, bins));
  const auto g = ens.g(), e = ens.g_stderr();
  double chi2 = 0.0;
  for (int b = 0; b < bins; ++b) {
    ASSERT_GT(e[b], 0.0);
    EXPECT_LT(std::abs(g[b] - 1.0), 4.5 * e[b]) << "bin " << b;
    chi2 += (g[b] - 1.0) * (g[b] - 1.0) / (e[b] * e[b]);
  }
  EXPECT_GT(chi2 / bins, 0.3);
  EXPECT_LT(chi2 / bins, 2.5);
  EXPECT_FALSE(ens.polydisperse());
}

}  // namespace

TEST(Rdf, IdealGasIsOne3D) { ideal_gas<3>(2000, 14.0, 3.0, 15, 20); }
TEST(Rdf, IdealGasIsOne2D) { ideal_gas<2>(2000, 40.0, 8.0, 16, 20); }

// FCC of touching spheres (R = 1, dbar = 2): shells at 2R * {1, sqrt2, sqrt3, 2} holding
// {12, 6, 24, 12} neighbours. Bins of 0.03 diameters put each shell inside a bin.
TEST(Rdf, FccShells) {
  const double a = 2.0 * std::sqrt(2.0);
  const int reps = 4;
  std::vector<Vec<3>> x;
  const std::vector<Vec<3>> basis = {Vec<3>(0, 0, 0), Vec<3>(0.5, 0.5, 0), Vec<3>(0.5, 0, 0.5), Vec<3>(0, 0.5, 0.5)};
  for (int i = 0; i < reps; ++i)
    for (int j = 0; j < reps; ++j)
      for (int k = 0; k < reps; ++k)
        for (const auto& b : basis) x.push_back(a * (Vec<3>(i, j, k) + b));
  const Box<3> box = Box<3>::cube(a * reps);
  std::vector<double> radius(x.size(), 1.0);
  const double rmax = 2.22;
  const int bins = 74;
  const auto h = pair_histogram<3>(box, x, radius, rmax, bins);
  RdfEnsemble ens(rmax, bins, 3);
  ens.add(h);
  const auto coord = ens.coordination();
  const std::vector<std::pair<double, double>> shells = {
      {1.0, 12}, {std::sqrt(2.0), 6}, {std::sqrt(3.0), 24}, {2.0, 12}};
  double cum = 0.0;
  int nonzero = 0;
  for (int b = 0; b < bins; ++b) nonzero += h.counts[b] > 0;
  EXPECT_EQ(nonzero, 4);
  for (const auto& [r, z] : shells) {
    const int b = static_cast<int>(r / (rmax / bins));
    cum += z;
    EXPECT_DOUBLE_EQ(h.counts[b], 0.5 * z * x.size()) << "shell at " << r;
    EXPECT_DOUBLE_EQ(coord[b], cum);
  }
}

// Triangular lattice in its own sheared cell (R = 1): shells at 2R * {1, sqrt3, 2, sqrt7}
// holding {6, 6, 6, 12} neighbours.
TEST(Rdf, TriangularShellsInShearedCell) {
  const int reps = 12;
  Mat<2> cell;
  cell << 2.0, 0.0, 1.0, std::sqrt(3.0);
  const Box<2> box(cell * reps);
  std::vector<Vec<2>> x;
  for (int i = 0; i < reps; ++i)
    for (int j = 0; j < reps; ++j) x.push_back(cell.transpose() * Vec<2>(i, j));
  std::vector<double> radius(x.size(), 1.0);
  const double rmax = 2.79;
  const int bins = 93;  // width 0.03
  const auto h = pair_histogram<2>(box, x, radius, rmax, bins);
  int nonzero = 0;
  for (int b = 0; b < bins; ++b) nonzero += h.counts[b] > 0;
  EXPECT_EQ(nonzero, 4);
  for (const auto& [r, z] :
       std::vector<std::pair<double, double>>{{1.0, 6}, {std::sqrt(3.0), 6}, {2.0, 6}, {std::sqrt(7.0), 12}})
    EXPECT_DOUBLE_EQ(h.counts[static_cast<int>(r / 0.03)], 0.5 * z * x.size()) << "shell at " << r;
}

// The streaming kernel, the microcell search path and brute force count the same pairs, on
// polydisperse points in strongly sheared cells, with rmax close to the limit.
template <int D>
void same_counts(double gamma, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  const Box<D> box = sheared_box<D>(D == 2 ? 30.0 : 12.0, gamma);
  const int n = 400;
  const auto x = uniform_points<D>(box, n, rng);
  std::uniform_real_distribution<double> ur(0.4, 0.7);
  std::vector<double> radius(n);
  for (auto& r : radius) r = ur(rng);
  const double rmax = 0.97 * max_rdf_range<D>(box, radius);
  const int bins = 50;
  const auto a = pair_histogram<D>(box, x, radius, rmax, bins);
  MicrocellSearch<D> micro(1.0);
  BruteForceSearch<D> brute;
  const auto b = pair_histogram<D>(micro, box, x, radius, rmax, bins);
  const auto c = pair_histogram<D>(brute, box, x, radius, rmax, bins);
  EXPECT_EQ(a.counts, c.counts);
  EXPECT_EQ(b.counts, c.counts);
  EXPECT_TRUE(a.polydisperse);
  double total = 0;
  for (double v : a.counts) total += v;
  EXPECT_GT(total, 1000.0);
}

TEST(Rdf, KernelEqualsMicrocellEqualsBruteForce3D) {
  same_counts<3>(0.0, 1);
  same_counts<3>(0.45, 2);
}
TEST(Rdf, KernelEqualsMicrocellEqualsBruteForce2D) {
  same_counts<2>(0.0, 3);
  same_counts<2>(-0.5, 4);
}

TEST(Rdf, RefusesRangeBeyondMinimumImage) {
  const Box<3> box = sheared_box<3>(10.0, 0.5);
  std::mt19937_64 rng(5);
  const auto x = uniform_points<3>(box, 50, rng);
  std::vector<double> radius(50, 0.5);
  const double limit = max_rdf_range<3>(box, radius);
  EXPECT_NEAR(limit, 0.5 * box.nearest_plane_distances().minCoeff(), 1e-12);
  EXPECT_LT(limit, 5.0);  // shear shrinks the plane distance below L/2
  EXPECT_THROW(pair_histogram<3>(box, x, radius, limit * 1.001, 10), RangeError);
  EXPECT_NO_THROW(pair_histogram<3>(box, x, radius, limit * 0.999, 10));
  EXPECT_THROW(pair_histogram<3>(box, x, radius, 1.0, 0), std::invalid_argument);
}

TEST(Rdf, SingleSnapshotErrorIsPoisson) {
  PairHistogram h;
  h.counts = {0, 4, 100};
  h.bin_width = 1.0;
  h.mean_diameter = 1.0;
  h.volume = 1000.0;
  h.particles = 100;
  RdfEnsemble e(3.0, 3, 3);
  e.add(h);
  const auto g = e.g(), s = e.g_stderr();
  EXPECT_EQ(s[0], 0.0);
  EXPECT_NEAR(s[1], g[1] / 2.0, 1e-12);
  EXPECT_NEAR(s[2], g[2] / 10.0, 1e-12);
  // g = n / (N(N-1)/2 * shell / V)
  EXPECT_NEAR(g[1], 4.0 / (4950.0 * 4.0 / 3.0 * M_PI * 7.0 / 1000.0), 1e-12);
}
