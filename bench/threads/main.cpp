// Thread speed-up of the engine's stages (docs/performance.md, "Threads"): a jammed packing (from
// compact) tiled m x m x m (a periodic packing tiled is a jammed packing of m^3 N particles), then
//  - FIRE relaxation steps at fixed cell (the compaction's approach; the residual runs on threads),
//  - the assembly of K (stiffness_matrix: residual, then the matrix values, serial today),
// each timed at every thread count. CSV on stdout: stage,n,threads,repeats,wall_s,cpu_s,per_call_us,speedup.
// Usage: bench_threads JAMMED.h5 [--tile M] [--threads 1,2] [--steps K]
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <string>
#include <thread>
#include <vector>

#include <omp.h>

#include "granular/io.hpp"
#include "granular/spatial_order.hpp"
#include "granular/mechanics/quasistatic.hpp"
#include "granular/mechanics/solvers.hpp"
#include "../common/tiled.hpp"
#include "../common/guarded_main.hpp"

using namespace granular;
using namespace granular::mechanics;

namespace {
struct Timer {
  std::chrono::steady_clock::time_point w = std::chrono::steady_clock::now();
  std::clock_t c = std::clock();
  double wall() const { return std::chrono::duration<double>(std::chrono::steady_clock::now() - w).count(); }
  double cpu() const { return double(std::clock() - c) / CLOCKS_PER_SEC; }
};

// The time for a cache line to go from one thread to the other and back, spinning on a shared
// flag: the threads exchange the particles and forces at their slices' borders every step, so a
// long round trip costs the 2-thread speed-up. Seen on this machine's host: 400-520 ns in the
// windows where 2 threads ran little or no faster than 1 (docs/performance.md, "Threads").
double cache_line_round_trip_ns() {
  alignas(64) std::atomic<long> flag{0};
  const long rounds = 100000;
  constexpr long kSpinsBeforeYield = 10000;  // ~10 us: far beyond a round trip between two CPUs
  double t0 = 0.0, t1 = 0.0;
#pragma omp parallel num_threads(2)
  {
    const int t = omp_get_thread_num();
    if (omp_get_num_threads() == 2) {
#pragma omp barrier
      if (t == 0) t0 = omp_get_wtime();
      for (long r = 0; r < rounds; ++r) {
        const long want = 2 * r + t;
        // Past a long spin the other thread is not running (both on one CPU: `taskset -c 0`), and
        // only yielding lets it: spinning on, each round waited a whole time slice (> 10 min).
        for (long spin = 0; flag.load(std::memory_order_acquire) != want; ++spin)
          if (spin > kSpinsBeforeYield) std::this_thread::yield();
        flag.store(want + 1, std::memory_order_release);
      }
      if (t == 0) t1 = omp_get_wtime();
    }
  }
  return 1e9 * (t1 - t0) / rounds;
}
}  // namespace

static int run(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: bench_threads JAMMED.h5 [--tile M] [--threads 1,2] [--steps K]\n");
    return 2;
  }
  int tile = 1;
  long long steps = 500;
  std::vector<int> threads{1, 2};
  for (int a = 2; a + 1 < argc; a += 2) {
    const std::string k = argv[a], v = argv[a + 1];
    if (k == "--tile") tile = std::stoi(v);
    else if (k == "--steps") steps = std::stoll(v);
    else if (k == "--threads") {
      threads.clear();
      for (std::size_t p = 0; p < v.size();) {
        const std::size_t q = v.find(',', p);
        threads.push_back(std::stoi(v.substr(p, q - p)));
        p = q == std::string::npos ? v.size() : q + 1;
      }
    } else {
      std::fprintf(stderr, "bench_threads: unknown option %s\n", k.c_str());
      return 2;
    }
  }
  const auto any = io::read_state(argv[1]);
  if (!std::holds_alternative<State<3>>(any)) {
    std::fprintf(stderr, "bench_threads: %s is not a 3D state\n", argv[1]);
    return 2;
  }
  // Renumbered in space, as the tools work: a tiled state lists its copies one after the other, so
  // the pair list (in microcell order) and the particle blocks of FIRE's vector passes split it
  // differently, and half of each thread's pair ends were particles the other thread had just
  // moved, against ~5 % in `compact` on a packed state of 10^4.
  WorkingOrder<3> order(0);
  const State<3> s0 = order.enter(bench::tiled(std::get<State<3>>(any), tile));
  std::fprintf(stderr, "bench_threads: cache-line round trip between 2 threads: %.0f ns\n", cache_line_round_trip_ns());
  std::printf("stage,n,threads,repeats,wall_s,cpu_s,per_call_us,speedup\n");
  double base_fire = 0.0, base_k = 0.0;
  for (int t : threads) {
    MechanicsOptions o;
    o.reference_pressure = 4e-5;
    o.threads = t;
    {
      State<3> s = s0;
      Workspace<3> ws;
      relax_fixed_cell(s, o, ws, 1e-14, 1);  // list and pattern built outside the timing
      const Timer tm;
      const RelaxResult rr = relax_fixed_cell(s, o, ws, 1e-14, steps);
      const double w = tm.wall();
      if (t == threads.front()) base_fire = w;
      std::printf("fire_step,%d,%d,%lld,%.4f,%.4f,%.2f,%.3f\n", s.size(), t, rr.steps, w, tm.cpu(), 1e6 * w / rr.steps,
                  base_fire / w);
    }
    {
      State<3> s = s0;
      Workspace<3> ws;
      Eigen::VectorXd g;
      stiffness_matrix(s, o, ws, &g);
      const int reps = 20;
      const Timer tm;
      for (int r = 0; r < reps; ++r) stiffness_matrix(s, o, ws, &g);
      const double w = tm.wall();
      if (t == threads.front()) base_k = w;
      std::printf("assemble_K,%d,%d,%d,%.4f,%.4f,%.2f,%.3f\n", s.size(), t, reps, w, tm.cpu(), 1e6 * w / reps,
                  base_k / w);
    }
    std::fflush(stdout);
  }
  return 0;
}

int main(int argc, char** argv) { return granular::bench::guarded_main("bench_threads", run, argc, argv); }
