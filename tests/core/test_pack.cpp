// pack: no overlaps (checked by the brute-force search), the requested density, bit-for-bit
// reproducible seeds, and a clear failure beyond random sequential addition.
#include <gtest/gtest.h>

#include "granular/neighbors.hpp"
#include "granular/pack.hpp"

using namespace granular;

namespace {
template <int D>
void expect_no_overlap(const State<D>& s) {
  std::vector<Pair<D>> pairs;
  BruteForceSearch<D>().find(s.box, s.position, s.radius, 0.0, pairs);
  EXPECT_TRUE(pairs.empty()) << pairs.size() << " overlapping pairs";
}
}  // namespace

TEST(Pack, PaperScenes) {
  struct Scene {
    int dim, n;
    double phi;
    std::string radii;
  };
  for (const Scene& sc : {Scene{2, 132, 0.43, ""}, Scene{3, 132, 0.27, ""}, Scene{3, 90, 0.27, ""},
                          Scene{3, 100, 0.30, ""}, Scene{3, 0, 0.30, "0.8:27,1:14,1.25:7"}}) {
    PackOptions o;
    o.dim = sc.dim;
    o.n = sc.n;
    o.phi = sc.phi;
    if (!sc.radii.empty()) o.radii = parse_radii(sc.radii);
    o.validate();
    std::mt19937_64 rng(1);
    if (sc.dim == 2) {
      auto s = pack<2>(o, rng);
      EXPECT_NEAR(s.solid_fraction(), sc.phi, 1e-12);
      EXPECT_EQ(s.size(), sc.n);
      expect_no_overlap(s);
    } else {
      auto s = pack<3>(o, rng);
      EXPECT_NEAR(s.solid_fraction(), sc.phi, 1e-12);
      EXPECT_EQ(s.size(), sc.radii.empty() ? sc.n : 48);
      expect_no_overlap(s);
    }
  }
}

TEST(Pack, SeedsReproduceAndDiffer) {
  PackOptions o;
  o.n = 200;
  o.phi = 0.25;
  std::mt19937_64 a(9), b(9), c(10);
  auto sa = pack<3>(o, a), sb = pack<3>(o, b), sc = pack<3>(o, c);
  for (int p = 0; p < 200; ++p) EXPECT_EQ(sa.position[p], sb.position[p]);  // bit for bit
  EXPECT_NE(sa.position[0], sc.position[0]);
}

TEST(Pack, PositionsAreUniformInTheCell) {
  // Each octant of the cell holds 1/8 of the centres within binomial error.
  PackOptions o;
  o.n = 4000;
  o.phi = 0.2;
  std::mt19937_64 rng(2);
  auto s = pack<3>(o, rng);
  std::vector<int> oct(8, 0);
  for (const auto& x : s.position) {
    Vec<3> f = s.box.to_fractional(x);
    oct[(f[0] > 0.5) + 2 * (f[1] > 0.5) + 4 * (f[2] > 0.5)]++;
  }
  for (int c : oct) EXPECT_NEAR(c, 500, 5 * std::sqrt(500 * 7.0 / 8));
}

TEST(Pack, FailsClearlyBeyondRandomSequentialAddition) {
  PackOptions o;
  o.n = 300;
  o.phi = 0.5;
  std::mt19937_64 rng(1);
  try {
    pack<3>(o, rng);
    FAIL() << "packing 0.5 by random placement should fail";
  } catch (const PackingFailed& e) {
    EXPECT_NE(std::string(e.what()).find("reached phi"), std::string::npos);
  }
}

TEST(Pack, BadOptionsNameTheValue) {
  auto msg = [](PackOptions o) {
    try {
      o.validate();
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  PackOptions o;
  o.n = 10;
  o.phi = 1.2;
  EXPECT_NE(msg(o).find("--phi"), std::string::npos);
  o.phi = 0.3;
  o.dim = 4;
  EXPECT_NE(msg(o).find("--dim 4"), std::string::npos);
  o.dim = 3;
  o.n = 0;
  EXPECT_NE(msg(o).find("--n 0"), std::string::npos);
  EXPECT_THROW(parse_radii("1:2,x:3"), std::invalid_argument);
  EXPECT_THROW(parse_radii("-1:2"), std::invalid_argument);
  EXPECT_THROW(parse_radii("1:0"), std::invalid_argument);
  o.radii = parse_radii("1:2,2:3");
  o.n = 4;
  EXPECT_NE(msg(o).find("contradicts"), std::string::npos);
}
