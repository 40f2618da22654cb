// Riffle shuffle: a permutation, reproducible from its seed, and randomising by the measure of
// eq. 4; the autocorrelation formula itself against hand values.
#include <gtest/gtest.h>

#include <algorithm>
#include <numeric>

#include "granular/riffle.hpp"

using namespace granular;

TEST(Riffle, IsAPermutationAndReproducible) {
  std::mt19937_64 a(5), b(5), c(6);
  auto pa = riffle_permutation(1000, 7, a);
  auto pb = riffle_permutation(1000, 7, b);
  auto pc = riffle_permutation(1000, 7, c);
  EXPECT_EQ(pa, pb);
  EXPECT_NE(pa, pc);
  std::sort(pa.begin(), pa.end());
  for (int k = 0; k < 1000; ++k) EXPECT_EQ(pa[k], k);
}

TEST(Riffle, AutocorrelationOfIdentityIsOneAndOfReversalIsMinusOne) {
  std::vector<int> id(50), rev(50);
  std::iota(id.begin(), id.end(), 0);
  for (int k = 0; k < 50; ++k) rev[k] = 49 - k;
  EXPECT_NEAR(autocorrelation(id, id), 1.0, 1e-12);
  // sin(2pi/n (n - i + 1 - 1/2)) = -sin(2pi/n (i - 1/2)): the reversed deck anticorrelates.
  EXPECT_NEAR(autocorrelation(id, rev), -1.0, 1e-12);
}

TEST(Riffle, SevenShufflesDecorrelateLikeAGenerator) {
  // Independent random permutations of 50 have autocorrelation mean 0 and standard deviation
  // about sqrt(2/n) = 0.2 / ... measured by the standard generator in the same study; after seven
  // riffles the shuffled deck must be indistinguishable from it within sampling error.
  auto rows = autocorrelation_study(50, 10, 4000, 11);
  const auto& r7 = rows[7];
  const double se = r7.rng_std / std::sqrt(4000.0);
  EXPECT_NEAR(r7.riffle_mean, 0.0, 5 * se);
  EXPECT_NEAR(r7.riffle_std, r7.rng_std, 0.1 * r7.rng_std);
  EXPECT_NEAR(rows[0].riffle_mean, 1.0, 1e-12);
  // One shuffle leaves visible order: its spread is clearly larger than a random deck's.
  EXPECT_GT(rows[1].riffle_std, 1.2 * rows[1].rng_std);
}

TEST(Riffle, PositionOfACardIsUniformAfterSevenShuffles) {
  // Chi-square test of where card 0 ends up in a deck of 20, over 20000 decks.
  std::mt19937_64 rng(3);
  std::vector<int> hist(20, 0);
  for (int t = 0; t < 20000; ++t) {
    auto p = riffle_permutation(20, 7, rng);
    hist[std::find(p.begin(), p.end(), 0) - p.begin()]++;
  }
  double chi2 = 0;
  for (int h : hist) chi2 += (h - 1000.0) * (h - 1000.0) / 1000.0;
  EXPECT_LT(chi2, 43.8);  // 99.9% quantile of chi-square with 19 degrees of freedom
}
