// The paper's claim (Sec. IV.A): its riffle shuffle was ~4x faster than the workstation's
// random-number generator. Measured today: seven riffles vs one std::shuffle, with
// std::mt19937_64 and with SplitMix64, for the paper's deck of 50 and for microcell sequences.
#include <benchmark/benchmark.h>

#include <algorithm>

#include "granular/riffle.hpp"

using namespace granular;

template <class Rng>
static void riffle7(benchmark::State& st) {
  std::vector<int> deck(st.range(0)), scratch;
  for (int k = 0; k < st.range(0); ++k) deck[k] = k;
  Rng rng(1);
  for (auto _ : st) {
    for (int s = 0; s < 7; ++s) riffle_shuffle(deck, rng, scratch);
    benchmark::DoNotOptimize(deck.data());
  }
  st.counters["elements_per_second"] =
      benchmark::Counter(double(st.range(0)) * st.iterations(), benchmark::Counter::kIsRate);
}

template <class Rng>
static void fisher_yates(benchmark::State& st) {
  std::vector<int> deck(st.range(0));
  for (int k = 0; k < st.range(0); ++k) deck[k] = k;
  Rng rng(1);
  for (auto _ : st) {
    std::shuffle(deck.begin(), deck.end(), rng);
    benchmark::DoNotOptimize(deck.data());
  }
  st.counters["elements_per_second"] =
      benchmark::Counter(double(st.range(0)) * st.iterations(), benchmark::Counter::kIsRate);
}

BENCHMARK(riffle7<std::mt19937_64>)->Name("riffle7_mt19937_64")->Arg(50)->Arg(100000)->Arg(10000000);
BENCHMARK(riffle7<SplitMix64>)->Name("riffle7_splitmix64")->Arg(50)->Arg(100000)->Arg(10000000);
BENCHMARK(fisher_yates<std::mt19937_64>)->Name("std_shuffle_mt19937_64")->Arg(50)->Arg(100000)->Arg(10000000);
BENCHMARK(fisher_yates<SplitMix64>)->Name("std_shuffle_splitmix64")->Arg(50)->Arg(100000)->Arg(10000000);
BENCHMARK_MAIN();
