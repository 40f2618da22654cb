#pragma once
// The riffle shuffle of paper Sec. IV.A and the autocorrelation of eq. 4 (Fig. 3).
//
// Variant implemented, one "shuffle" = the paper's "one random cut and flip and one interlacing
// shuffle":
//  1. cut and flip: cut the deck at a uniformly random position and put the lower packet on top
//     (a random cyclic rotation; on its own it randomises nothing but the phase);
//  2. interlacing: the Gilbert-Shannon-Reeds riffle that the paper's reference [23] (Bayer &
//     Diaconis, "seven shuffles suffice") analyses: cut at a Binomial(n, 1/2) position and
//     interleave, dropping the next card from a packet with probability proportional to its size.
// Seven such shuffles randomise a deck of 52 in the total-variation sense of [23].
#include <cstdint>
#include <random>
#include <span>
#include <string>
#include <vector>

namespace granular {

/// SplitMix64: a tiny, fast 64-bit generator (one word of state), for speed comparisons.
class SplitMix64 {
 public:
  using result_type = std::uint64_t;
  explicit SplitMix64(std::uint64_t seed = 0) : s_(seed) {}
  static constexpr result_type min() { return 0; }
  static constexpr result_type max() { return ~result_type{0}; }
  result_type operator()() {
    std::uint64_t z = (s_ += 0x9e3779b97f4a7c15ULL);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
  }

 private:
  std::uint64_t s_;
};

/// One riffle shuffle (cut-and-flip, then GSR interlace) of `deck` in place; `scratch` is reused.
template <class Rng>
void riffle_shuffle(std::vector<int>& deck, Rng& rng, std::vector<int>& scratch);

/// `shuffles` riffle shuffles of the ordered deck 0..n-1.
template <class Rng>
std::vector<int> riffle_permutation(int n, int shuffles, Rng& rng);

/// Eq. 4: cyclic autocorrelation of two sequences with values 1..n (0-based input is shifted).
double autocorrelation(std::span<const int> s1, std::span<const int> s2, bool zero_based = true);

/// One row of Fig. 3: the autocorrelation with the initial sequence after k shuffles (riffle)
/// and of the k-th random permutation with the first (standard generator), over many trials.
struct AutocorrelationRow {
  int shuffles = 0;
  double riffle_mean = 0, riffle_std = 0;
  double rng_mean = 0, rng_std = 0;
};
std::vector<AutocorrelationRow> autocorrelation_study(int length, int max_shuffles, int trials, std::uint64_t seed);

/// Time per random permutation of `length` elements (seconds), for the speed claim of Sec. IV.A.
struct ShuffleSpeed {
  std::string method;
  double seconds_per_permutation = 0;
};
std::vector<ShuffleSpeed> shuffle_speed(int length, int shuffles, int repetitions, std::uint64_t seed);

extern template void riffle_shuffle<std::mt19937_64>(std::vector<int>&, std::mt19937_64&, std::vector<int>&);
extern template void riffle_shuffle<SplitMix64>(std::vector<int>&, SplitMix64&, std::vector<int>&);
extern template std::vector<int> riffle_permutation<std::mt19937_64>(int, int, std::mt19937_64&);
extern template std::vector<int> riffle_permutation<SplitMix64>(int, int, SplitMix64&);

}  // namespace granular
