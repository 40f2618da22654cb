// Timings (not run by default: --gtest_also_run_disabled_tests --gtest_filter='*Timing*').
// Random geometric networks with mean coordination ~6 stand in for packings until the engine
// provides compacted states; bench/ has the real benchmark on packings.
#include <gtest/gtest.h>

#include <ctime>
#include <cstdio>
#include <random>

#include "granular/neighbors.hpp"
#include "granular/transport/conduction.hpp"
#include "granular/transport/rdf.hpp"

using namespace granular;
using namespace granular::transport;

namespace {
// CPU time of the process: on a shared, loaded machine wall time measures the neighbours.
double cpu_seconds() { return static_cast<double>(std::clock()) / CLOCKS_PER_SEC; }

// N spheres of radius 1 at solid fraction 0.6 (overlapping: only the graph matters), contacts
// between centres closer than a cutoff chosen for mean coordination ~6.
State<3> network(int n, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  State<3> s;
  const double L = std::cbrt(n * 4.0 / 3.0 * M_PI / 0.6);
  s.box = Box<3>::cube(L);
  for (int p = 0; p < n; ++p) s.position.push_back(s.box.to_cartesian(Vec<3>(u(rng), u(rng), u(rng))));
  s.radius.assign(n, 1.0);
  // Z = rho (4/3) pi rc^3 = 6 with rho = 0.6 / (4/3 pi): rc = (6 / 0.6)^(1/3) = 2.154. A plain
  // cubic cell list here, so that the timing does not depend on the project's search.
  const double rc = std::cbrt(10.0);
  const int nc = std::max(3, static_cast<int>(L / rc));
  std::vector<std::vector<int>> cells(nc * nc * nc);
  auto cell_of = [&](const Vec<3>& x) {
    IVec<3> c;
    for (int k = 0; k < 3; ++k) c[k] = std::min(nc - 1, static_cast<int>(x[k] / L * nc));
    return c;
  };
  for (int p = 0; p < n; ++p) {
    const IVec<3> c = cell_of(s.position[p]);
    cells[c[0] + nc * (c[1] + nc * c[2])].push_back(p);
  }
  for (int p = 0; p < n; ++p) {
    const IVec<3> c = cell_of(s.position[p]);
    for (int dz = -1; dz <= 1; ++dz)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          IVec<3> o(dx, dy, dz), cc = c + o, w;
          for (int k = 0; k < 3; ++k) w[k] = cc[k] < 0 ? -1 : (cc[k] >= nc ? 1 : 0);
          cc -= nc * w;
          for (int q : cells[cc[0] + nc * (cc[1] + nc * cc[2])]) {
            if (q <= p) continue;
            IVec<3> shift;
            const Vec<3> d = s.box.minimum_image(s.position[q] - s.position[p], &shift);
            if (d.norm() < rc) s.contacts.push_back({p, q, shift, 1.0, Vec<3>::Zero(), false});
          }
        }
  }
  return s;
}
}  // namespace

TEST(DISABLED_Timing, Conduction) {
  for (int n : {1000, 10000, 100000}) {
    const auto s = network(n, 1);
    std::mt19937_64 rng(2);
    std::uniform_real_distribution<double> u(0, 1);
    std::vector<double> g(s.contacts.size());
    for (auto& v : g) v = std::pow(10.0, u(rng));
    for (Solver sv : {Solver::kLdlt, Solver::kCg}) {
      if (sv == Solver::kLdlt && n > 20000) continue;
      ConductionOptions o;
      o.solver = sv;
      const double t0 = cpu_seconds();
      const auto r = solve_conduction<3>(s.box, s.position, s.contacts, g, o);
      std::printf("conduction N=%d contacts=%zu solver=%s: %.3f s CPU (iterations %d, kirchhoff %.1e, Kzz %.6f MF %.6f)\n", n,
                  s.contacts.size(), std::string(solver_name(sv)).c_str(), cpu_seconds() - t0, r.iterations,
                  r.kirchhoff_residual, r.exact(2, 2), r.mean_field(2, 2));
    }
  }
}

TEST(DISABLED_Timing, Rdf) {
  const int n = 1000000;
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(0, 1);
  const double L = std::cbrt(n * 4.0 / 3.0 * M_PI * 0.125 / 0.6);  // radius 0.5, phi 0.6
  const Box<3> box = Box<3>::cube(L);
  std::vector<Vec<3>> x(n);
  for (auto& p : x) p = box.to_cartesian(Vec<3>(u(rng), u(rng), u(rng)));
  std::vector<double> radius(n, 0.5);
  for (double rmax : {3.0, 5.0}) {
    const double t0 = cpu_seconds();
    const auto h = pair_histogram<3>(box, x, radius, rmax, 150);
    double pairs = 0;
    for (double c : h.counts) pairs += c;
    std::printf("rdf N=%d rmax=%.1f: %.3f s CPU (%.3g pairs)\n", n, rmax, cpu_seconds() - t0, pairs);
  }
}
