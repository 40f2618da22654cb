// Microcell search against the O(N^2) all-images reference: identical pair sets (indices,
// image shifts, branch vectors) on random, polydisperse and strongly sheared cells, 2D and 3D.
#include <gtest/gtest.h>

#include <algorithm>
#include <omp.h>

#include <random>

#include "granular/neighbors.hpp"

using namespace granular;

namespace {

template <int D>
struct Cloud {
  Box<D> box;
  std::vector<Vec<D>> x;
  std::vector<double> r;
};

// Random centres (overlaps allowed: the search must not care) at solid fraction phi.
template <int D>
Cloud<D> make_cloud(int n, double phi, double rmin, double rmax, double gamma, std::uint64_t seed, bool unwrap) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0, 1), ur(rmin, rmax);
  Cloud<D> c;
  double vol = 0;
  for (int p = 0; p < n; ++p) {
    c.r.push_back(ur(rng));
    vol += D == 2 ? M_PI * c.r.back() * c.r.back() : 4.0 / 3.0 * M_PI * std::pow(c.r.back(), 3);
  }
  const double L = std::pow(vol / phi, 1.0 / D);
  Mat<D> h = Mat<D>::Identity() * L;
  h(D - 1, 0) = gamma * L;  // shear the last cell vector along x
  c.box = Box<D>(h);
  for (int p = 0; p < n; ++p) {
    Vec<D> s;
    for (int k = 0; k < D; ++k) s[k] = u(rng);
    Vec<D> x = c.box.to_cartesian(s);
    if (unwrap) x += c.box.shift_vector(IVec<D>::Constant(static_cast<int>(u(rng) * 5) - 2));
    c.x.push_back(x);
  }
  return c;
}

template <int D>
void expect_same(std::vector<Pair<D>> a, std::vector<Pair<D>> b) {
  std::sort(a.begin(), a.end(), pair_less<D>);
  std::sort(b.begin(), b.end(), pair_less<D>);
  ASSERT_EQ(a.size(), b.size());
  for (size_t k = 0; k < a.size(); ++k) {
    EXPECT_EQ(a[k].i, b[k].i);
    EXPECT_EQ(a[k].j, b[k].j);
    EXPECT_EQ(a[k].shift, b[k].shift);
    EXPECT_LT((a[k].branch - b[k].branch).norm(), 1e-9);
    EXPECT_NEAR(a[k].distance, b[k].distance, 1e-9);
  }
}

template <int D>
void compare_many(double phi, double rmin, double rmax, double gamma, bool unwrap, int seeds) {
  for (int seed = 1; seed <= seeds; ++seed) {
    auto c = make_cloud<D>(300, phi, rmin, rmax, gamma, seed, unwrap);
    std::vector<Pair<D>> brute, micro;
    BruteForceSearch<D>().find(c.box, c.x, c.r, 0.05, brute);
    for (CellLayout layout : {CellLayout::kPaper, CellLayout::kCellList}) {
      MicrocellSearch<D> ms(std::max(0.5, gamma), layout);
      ms.find(c.box, c.x, c.r, 0.05, micro);
      SCOPED_TRACE(testing::Message() << "D=" << D << " phi=" << phi << " gamma=" << gamma << " seed=" << seed
                                      << " layout=" << ms.name());
      EXPECT_FALSE(brute.empty());
      expect_same<D>(brute, micro);
    }
  }
}

}  // namespace

TEST(Neighbors, Monodisperse2D) { compare_many<2>(0.6, 1, 1, 0.0, false, 10); }
TEST(Neighbors, Monodisperse3D) { compare_many<3>(0.6, 1, 1, 0.0, false, 10); }
TEST(Neighbors, Polydisperse3D) { compare_many<3>(0.5, 0.8, 1.25, 0.0, false, 10); }
TEST(Neighbors, StronglySheared2D) { compare_many<2>(0.5, 1, 1, 1.0, false, 10); }
TEST(Neighbors, StronglySheared3D) { compare_many<3>(0.5, 0.8, 1.25, 1.0, false, 10); }
TEST(Neighbors, UnwrappedPositions) { compare_many<3>(0.4, 1, 1, 0.3, true, 5); }

TEST(Neighbors, ExtremePolydispersityFallsBackToCellList) {
  for (int seed = 1; seed <= 5; ++seed) {
    auto c = make_cloud<3>(400, 0.3, 0.2, 1.0, 0.2, seed, false);
    std::vector<Pair<3>> brute, micro;
    BruteForceSearch<3>().find(c.box, c.x, c.r, 0.0, brute);
    MicrocellSearch<3> ms(0.5, CellLayout::kPaper);
    ms.find(c.box, c.x, c.r, 0.0, micro);
    EXPECT_FALSE(ms.stats().paper_microcells);
    expect_same<3>(brute, micro);
  }
}

TEST(Neighbors, PaperStencilIs24In2D) {
  // Monodisperse disks, unsheared, cutoff = one diameter: the paper's 24 adjacent microcells.
  auto c = make_cloud<2>(500, 0.5, 1, 1, 0.0, 7, false);
  std::vector<Pair<2>> out;
  MicrocellSearch<2> ms(0.0, CellLayout::kPaper);
  ms.find(c.box, c.x, c.r, 0.0, out);
  EXPECT_TRUE(ms.stats().paper_microcells);
  EXPECT_EQ(ms.stats().stencil_cells, 24);
}

TEST(Neighbors, ParticleTouchesItsOwnImage) {
  // One disk of radius 1 in a 1.9-wide cell touches itself across both faces, once per image.
  Box<2> b = Box<2>::cube(1.9);
  std::vector<Vec<2>> x = {Vec<2>(0.3, 0.4)};
  std::vector<double> r = {1.0};
  std::vector<Pair<2>> brute, micro;
  BruteForceSearch<2>().find(b, x, r, 0.0, brute);
  MicrocellSearch<2>().find(b, x, r, 0.0, micro);
  EXPECT_EQ(brute.size(), 2u);  // +x and +y images; the diagonal image is 2.69 away
  expect_same<2>(brute, micro);
}

TEST(Neighbors, ThreadCountDoesNotChangeTheOutput) {
  // Large enough to be split between threads; the order itself must be identical.
  auto c = make_cloud<3>(20000, 0.5, 1, 1, 0.3, 5, false);
  std::vector<Pair<3>> one, two;
  MicrocellSearch<3> ms;
  omp_set_num_threads(1);
  ms.find(c.box, c.x, c.r, 0.1, one);
  omp_set_num_threads(2);
  ms.find(c.box, c.x, c.r, 0.1, two);
  ASSERT_EQ(one.size(), two.size());
  for (size_t k = 0; k < one.size(); ++k) {
    EXPECT_EQ(one[k].i, two[k].i);
    EXPECT_EQ(one[k].j, two[k].j);
    EXPECT_EQ(one[k].branch, two[k].branch);
  }
}
