// Box: fractional/Cartesian round trips, wrapping, minimum image against an exhaustive image
// search, nearest-plane distances against the volume / face-area formula, affine deformation.
#include <gtest/gtest.h>

#include <random>

#include "granular/box.hpp"

using namespace granular;

namespace {
Mat<3> sheared3(double g) {
  Mat<3> h;
  h << 4, 0, 0, 0.7, 5, 0, g * 6, -1.2, 6;
  return h;
}
template <int D>
Vec<D> random_vec(std::mt19937_64& rng, double scale) {
  std::uniform_real_distribution<double> u(-scale, scale);
  Vec<D> v;
  for (int k = 0; k < D; ++k) v[k] = u(rng);
  return v;
}
}  // namespace

TEST(Box, FractionalRoundTrip) {
  Box<3> b(sheared3(0.9));
  std::mt19937_64 rng(1);
  for (int t = 0; t < 100; ++t) {
    Vec<3> x = random_vec<3>(rng, 10);
    EXPECT_LT((b.to_cartesian(b.to_fractional(x)) - x).norm(), 1e-12);
  }
}

TEST(Box, WrapLandsInCellAndIsAnImage) {
  Box<3> b(sheared3(1.3));
  std::mt19937_64 rng(2);
  for (int t = 0; t < 200; ++t) {
    Vec<3> x = random_vec<3>(rng, 30);
    Vec<3> w = b.wrap(x);
    Vec<3> s = b.to_fractional(w);
    for (int k = 0; k < 3; ++k) {
      EXPECT_GE(s[k], 0.0);
      EXPECT_LT(s[k], 1.0);
    }
    Vec<3> n = b.to_fractional(w - x);
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(n[k], std::round(n[k]), 1e-9);
  }
}

TEST(Box, MinimumImageIsShortestOfAllImages) {
  // Strongly sheared cells are where rounding fractional coordinates alone goes wrong.
  for (double g : {0.0, 0.5, 1.0, 2.0}) {
    Box<3> b(sheared3(g));
    std::mt19937_64 rng(3);
    for (int t = 0; t < 200; ++t) {
      Vec<3> dx = random_vec<3>(rng, 8);
      IVec<3> shift;
      Vec<3> m = b.minimum_image(dx, &shift);
      EXPECT_LT((m - (dx + b.shift_vector(shift))).norm(), 1e-12);
      double best = 1e300;
      for (int i = -8; i <= 8; ++i)
        for (int j = -8; j <= 8; ++j)
          for (int k = -8; k <= 8; ++k) best = std::min(best, (dx + b.shift_vector(IVec<3>(i, j, k))).norm());
      EXPECT_NEAR(m.norm(), best, 1e-12) << "gamma " << g;
    }
  }
}

TEST(Box, NearestPlaneDistancesMatchVolumeOverFaceArea) {
  Box<3> b(sheared3(0.8));
  const Mat<3>& h = b.edges();
  Vec<3> d = b.nearest_plane_distances();
  EXPECT_NEAR(d[0], b.volume() / h.row(1).cross(h.row(2)).norm(), 1e-12);
  EXPECT_NEAR(d[1], b.volume() / h.row(2).cross(h.row(0)).norm(), 1e-12);
  EXPECT_NEAR(d[2], b.volume() / h.row(0).cross(h.row(1)).norm(), 1e-12);
  Mat<2> h2;
  h2 << 3, 0, 1.5, 2;
  Box<2> b2(h2);
  EXPECT_NEAR(b2.volume(), 6.0, 1e-12);
  EXPECT_NEAR(b2.nearest_plane_distances()[1], 2.0, 1e-12);  // height of the sheared cell
  EXPECT_NEAR(b2.nearest_plane_distances()[0], 6.0 / std::hypot(1.5, 2.0), 1e-12);
}

TEST(Box, SimpleShearDeformKeepsLowerTriangleAndVolume) {
  Box<2> b = Box<2>::cube(10);
  Mat<2> de = Mat<2>::Zero();
  de(0, 1) = 0.1;  // v_x = gamma y
  b.deform(de);
  EXPECT_NEAR(b.edges()(1, 0), 1.0, 1e-12);
  EXPECT_NEAR(b.edges()(0, 1), 0.0, 1e-12);
  EXPECT_NEAR(b.volume(), 100.0, 1e-12);
  // Points mapped affinely keep their fractional coordinates.
  Vec<2> x(3, 4);
  Box<2> b0 = Box<2>::cube(10);
  Vec<2> y = Box<2>::affine(de, x);
  EXPECT_LT((b.to_fractional(y) - b0.to_fractional(x)).norm(), 1e-12);
}

TEST(Box, RejectsSingularAndNonFiniteCells) {
  Mat<3> h = Mat<3>::Identity();
  h(2, 2) = 0;
  EXPECT_THROW(Box<3>{h}, std::invalid_argument);
  h(2, 2) = std::nan("");
  EXPECT_THROW(Box<3>{h}, std::invalid_argument);
}
