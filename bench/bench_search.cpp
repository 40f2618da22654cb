// Contact search: paper microcells vs the O(N^2) reference, N = 1e3 ... 1e6 in 3D at
// phi = 0.3 and 0.6. Centres are uniformly random at the number density of monodisperse spheres
// at phi (the search cost depends on the density, not on whether the spheres overlap).
// Counter "particles_per_second" is the figure of merit; time per particle must stay flat.
// Particles are numbered in spatial order, as pack writes them ("cell_list_random_order" shows
// what a random numbering costs: cache misses, not arithmetic).
#include <benchmark/benchmark.h>

#include <algorithm>
#include <random>
#include <type_traits>

#include "granular/neighbors.hpp"

using namespace granular;

namespace {
struct Cloud {
  Box<3> box;
  std::vector<Vec<3>> x;
  std::vector<double> r;
};

Cloud make(int n, double phi, bool spatial_order) {
  Cloud c;
  const double L = std::cbrt(n * 4.0 / 3.0 * M_PI / phi);
  c.box = Box<3>::cube(L);
  std::mt19937_64 rng(42);
  std::uniform_real_distribution<double> u(0, L);
  c.x.resize(n);
  for (auto& p : c.x) p = Vec<3>(u(rng), u(rng), u(rng));
  c.r.assign(n, 1.0);
  if (spatial_order) {
    // The order pack writes: particles numbered by their position on a grid of ~1 diameter.
    const int m = std::max(1, static_cast<int>(L / 2.0));
    auto key = [&](const Vec<3>& x) {
      auto cell = [&](double v) { return std::min(m - 1, static_cast<int>(v / L * m)); };
      return (static_cast<long long>(cell(x[2])) * m + cell(x[1])) * m + cell(x[0]);
    };
    std::sort(c.x.begin(), c.x.end(), [&](const Vec<3>& a, const Vec<3>& b) { return key(a) < key(b); });
  }
  return c;
}

template <class Search, CellLayout layout = CellLayout::kAuto, bool spatial_order = true>
void run(benchmark::State& st) {
  const int n = static_cast<int>(st.range(0));
  const double phi = st.range(1) / 100.0;
  Cloud c = make(n, phi, spatial_order);
  Search s = [] {
    if constexpr (std::is_same_v<Search, MicrocellSearch<3>>) return Search(0.5, layout);
    else return Search();
  }();
  std::vector<Pair<3>> out;
  s.find(c.box, c.x, c.r, 0.0, out);  // warm-up: output buffer allocated, as in a running simulation
  for (auto _ : st) {
    s.find(c.box, c.x, c.r, 0.0, out);
    benchmark::DoNotOptimize(out.data());
  }
  st.counters["particles_per_second"] = benchmark::Counter(double(n) * st.iterations(), benchmark::Counter::kIsRate);
  st.counters["pairs_per_particle"] = double(out.size()) / n;
  st.counters["N"] = n;
  st.counters["phi"] = phi;
}
}  // namespace

BENCHMARK(run<MicrocellSearch<3>, CellLayout::kPaper>)
    ->Name("paper_microcells")
    ->ArgsProduct({{1000, 10000, 100000, 1000000}, {30, 60}})
    ->Unit(benchmark::kMillisecond);
BENCHMARK(run<MicrocellSearch<3>, CellLayout::kCellList, false>)
    ->Name("cell_list_random_order")
    ->ArgsProduct({{1000, 10000, 100000, 1000000}, {30, 60}})
    ->Unit(benchmark::kMillisecond);
BENCHMARK(run<MicrocellSearch<3>, CellLayout::kCellList>)
    ->Name("cell_list")
    ->ArgsProduct({{1000, 10000, 100000, 1000000}, {30, 60}})
    ->Unit(benchmark::kMillisecond);
BENCHMARK(run<BruteForceSearch<3>>)
    ->Name("brute_force")
    ->ArgsProduct({{1000, 3000, 10000}, {30, 60}})
    ->Unit(benchmark::kMillisecond);
BENCHMARK_MAIN();
