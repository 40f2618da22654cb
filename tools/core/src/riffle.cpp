#include "granular/riffle.hpp"

#include <algorithm>
#include <bit>
#include <chrono>
#include <cmath>

namespace granular {
namespace {

// Uniform in [0, 1) from the top 53 bits.
template <class Rng>
inline double uniform01(Rng& rng) {
  return static_cast<double>(rng() >> 11) * 0x1.0p-53;
}

// Binomial(n, 1/2) as the number of set bits among n random bits.
template <class Rng>
int binomial_half(int n, Rng& rng) {
  int k = 0;
  for (; n >= 64; n -= 64) k += std::popcount(static_cast<std::uint64_t>(rng()));
  if (n > 0) k += std::popcount(static_cast<std::uint64_t>(rng()) & ((std::uint64_t{1} << n) - 1));
  return k;
}

}  // namespace

template <class Rng>
void riffle_shuffle(std::vector<int>& deck, Rng& rng, std::vector<int>& scratch) {
  const int n = static_cast<int>(deck.size());
  if (n < 2) return;
  // 1. cut at a uniform position and flip the two packets.
  const int cut = static_cast<int>(uniform01(rng) * n);
  std::rotate(deck.begin(), deck.begin() + cut, deck.end());
  // 2. GSR interlace of the packets [0, c) and [c, n).
  const int c = binomial_half(n, rng);
  scratch.resize(n);
  int a = 0, b = c, out = 0;
  while (a < c && b < n) {
    const int left_a = c - a, left_b = n - b;
    if (uniform01(rng) * (left_a + left_b) < left_a) scratch[out++] = deck[a++];
    else scratch[out++] = deck[b++];
  }
  while (a < c) scratch[out++] = deck[a++];
  while (b < n) scratch[out++] = deck[b++];
  deck.swap(scratch);
}

template <class Rng>
std::vector<int> riffle_permutation(int n, int shuffles, Rng& rng) {
  std::vector<int> deck(n), scratch;
  for (int k = 0; k < n; ++k) deck[k] = k;
  for (int s = 0; s < shuffles; ++s) riffle_shuffle(deck, rng, scratch);
  return deck;
}

double autocorrelation(std::span<const int> s1, std::span<const int> s2, bool zero_based) {
  const int n = static_cast<int>(s1.size());
  const double off = zero_based ? 1.0 : 0.0;
  double num = 0, den = 0;
  for (int i = 0; i < n; ++i) {
    const double a = std::sin(2.0 * M_PI / n * (s1[i] + off - 0.5));
    const double b = std::sin(2.0 * M_PI / n * (s2[i] + off - 0.5));
    num += a * b;
    den += a * a;
  }
  return num / den;
}

std::vector<AutocorrelationRow> autocorrelation_study(int length, int max_shuffles, int trials, std::uint64_t seed) {
  std::vector<double> rs(max_shuffles + 1, 0), rs2(max_shuffles + 1, 0), gs(max_shuffles + 1, 0),
      gs2(max_shuffles + 1, 0);
  std::mt19937_64 rng(seed);
  std::vector<int> identity(length), deck, scratch, first, next;
  for (int k = 0; k < length; ++k) identity[k] = k;
  for (int t = 0; t < trials; ++t) {
    deck = identity;
    first = identity;
    std::shuffle(first.begin(), first.end(), rng);
    for (int k = 0; k <= max_shuffles; ++k) {
      if (k > 0) riffle_shuffle(deck, rng, scratch);
      const double a = autocorrelation(identity, deck);
      rs[k] += a;
      rs2[k] += a * a;
      // k-th random permutation against the first one (k = 0: the first with itself).
      if (k == 0) next = first;
      else {
        next = identity;
        std::shuffle(next.begin(), next.end(), rng);
      }
      const double g = autocorrelation(first, next);
      gs[k] += g;
      gs2[k] += g * g;
    }
  }
  std::vector<AutocorrelationRow> rows;
  for (int k = 0; k <= max_shuffles; ++k) {
    AutocorrelationRow r;
    r.shuffles = k;
    r.riffle_mean = rs[k] / trials;
    r.riffle_std = std::sqrt(std::max(0.0, rs2[k] / trials - r.riffle_mean * r.riffle_mean));
    r.rng_mean = gs[k] / trials;
    r.rng_std = std::sqrt(std::max(0.0, gs2[k] / trials - r.rng_mean * r.rng_mean));
    rows.push_back(r);
  }
  return rows;
}

std::vector<ShuffleSpeed> shuffle_speed(int length, int shuffles, int repetitions, std::uint64_t seed) {
  using clock = std::chrono::steady_clock;
  std::vector<int> deck(length), scratch;
  long long sink = 0;
  auto time_it = [&](auto&& one) {
    for (int k = 0; k < length; ++k) deck[k] = k;
    const auto t0 = clock::now();
    for (int r = 0; r < repetitions; ++r) {
      one();
      sink += deck[r % length];
    }
    return std::chrono::duration<double>(clock::now() - t0).count() / repetitions;
  };
  std::mt19937_64 mt(seed);
  SplitMix64 sm(seed);
  std::vector<ShuffleSpeed> out;
  out.push_back({"riffle x" + std::to_string(shuffles) + " (mt19937_64)", time_it([&] {
                   for (int s = 0; s < shuffles; ++s) riffle_shuffle(deck, mt, scratch);
                 })});
  out.push_back({"riffle x" + std::to_string(shuffles) + " (splitmix64)", time_it([&] {
                   for (int s = 0; s < shuffles; ++s) riffle_shuffle(deck, sm, scratch);
                 })});
  out.push_back({"std::shuffle (mt19937_64)", time_it([&] { std::shuffle(deck.begin(), deck.end(), mt); })});
  out.push_back({"std::shuffle (splitmix64)", time_it([&] { std::shuffle(deck.begin(), deck.end(), sm); })});
  if (sink == 42) out.back().method += " ";  // keep the work observable to the optimiser
  return out;
}

template void riffle_shuffle<std::mt19937_64>(std::vector<int>&, std::mt19937_64&, std::vector<int>&);
template void riffle_shuffle<SplitMix64>(std::vector<int>&, SplitMix64&, std::vector<int>&);
template std::vector<int> riffle_permutation<std::mt19937_64>(int, int, std::mt19937_64&);
template std::vector<int> riffle_permutation<SplitMix64>(int, int, SplitMix64&);

}  // namespace granular
