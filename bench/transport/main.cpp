// CPU time of the transport kernels at growing N: the conduction solve (LDLT and CG) on random
// contact networks of mean coordination ~6, and the pair histogram behind g(r) on random points.
// The networks are random geometric graphs (overlapping spheres: only the graph matters), so that
// sizes far beyond what the engine compacts quickly are cheap to make.
// CSV on stdout: kernel,n,contacts,solver,rmax,cpu_s,iterations,kirchhoff_residual,exact_zz,meanfield_zz,pairs
// (empty where a column does not apply). CPU time of the process: on a shared, loaded machine wall
// time measures the neighbours.
// Usage: bench_transport [--conduction-n 1000,10000,100000] [--ldlt-max-n 20000] [--rdf-n 1000000]
//                        [--rmax 3,5]
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <random>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "granular/box.hpp"
#include "granular/state.hpp"
#include "granular/transport/conduction.hpp"
#include "granular/transport/rdf.hpp"
#include "../common/guarded_main.hpp"

using namespace granular;
using namespace granular::transport;

namespace {

double cpu_seconds() { return static_cast<double>(std::clock()) / CLOCKS_PER_SEC; }

template <class T>
std::vector<T> list(const std::string& option, const std::string& text) {
  std::vector<T> out;
  std::stringstream ss(text);
  for (std::string item; std::getline(ss, item, ',');) {
    std::size_t used = 0;
    double v = 0;
    try {
      v = std::stod(item, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used != item.size() || !(v > 0))
      throw std::invalid_argument(option + " " + text + ": expected positive numbers a,b,...");
    out.push_back(static_cast<T>(v));
  }
  if (out.empty()) throw std::invalid_argument(option + ": empty list");
  return out;
}

// N spheres of radius 1 at solid fraction 0.6, contacts between centres closer than rc, chosen for
// mean coordination 6: Z = rho (4/3) pi rc^3 with rho = 0.6 / (4/3 pi) gives rc = (6 / 0.6)^(1/3).
// A plain cubic cell list, so that the timing does not depend on the project's contact search.
State<3> network(int n, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  State<3> s;
  const double L = std::cbrt(n * 4.0 / 3.0 * M_PI / 0.6);
  s.box = Box<3>::cube(L);
  for (int p = 0; p < n; ++p) s.position.push_back(s.box.to_cartesian(Vec<3>(u(rng), u(rng), u(rng))));
  s.radius.assign(n, 1.0);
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

void conduction(int n, int ldlt_max_n) {
  const State<3> s = network(n, 1);
  std::mt19937_64 rng(2);
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<double> g(s.contacts.size());
  for (auto& v : g) v = std::pow(10.0, u(rng));  // conductances over one decade
  for (Solver sv : {Solver::kLdlt, Solver::kCg}) {
    if (sv == Solver::kLdlt && n > ldlt_max_n) continue;
    ConductionOptions o;
    o.solver = sv;
    const double t0 = cpu_seconds();
    const auto r = solve_conduction<3>(s.box, s.position, s.contacts, g, o);
    const double t = cpu_seconds() - t0;
    std::printf("conduction,%d,%zu,%s,,%.3f,%d,%.2e,%.6f,%.6f,\n", n, s.contacts.size(),
                std::string(solver_name(sv)).c_str(), t, r.iterations, r.kirchhoff_residual, r.exact(2, 2),
                r.mean_field(2, 2));
    std::fflush(stdout);
  }
}

void rdf(int n, const std::vector<double>& rmaxes) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(0, 1);
  const double L = std::cbrt(n * 4.0 / 3.0 * M_PI * 0.125 / 0.6);  // radius 0.5, phi 0.6
  const Box<3> box = Box<3>::cube(L);
  std::vector<Vec<3>> x(n);
  for (auto& p : x) p = box.to_cartesian(Vec<3>(u(rng), u(rng), u(rng)));
  const std::vector<double> radius(n, 0.5);
  for (double rmax : rmaxes) {
    const double t0 = cpu_seconds();
    const auto h = pair_histogram<3>(box, x, radius, rmax, 150);
    const double t = cpu_seconds() - t0;
    double pairs = 0;
    for (double c : h.counts) pairs += c;
    std::printf("rdf,%d,,,%.1f,%.3f,,,,,%.0f\n", n, rmax, t, pairs);
    std::fflush(stdout);
  }
}

int run(int argc, char** argv) {
  std::vector<int> conduction_n{1000, 10000, 100000};
  std::vector<int> rdf_n{1000000};
  std::vector<double> rmax{3.0, 5.0};
  int ldlt_max_n = 20000;
  for (int a = 1; a < argc; a += 2) {
    const std::string k = argv[a];
    if (k == "--help") {
      std::printf(
          "usage: bench_transport [--conduction-n 1000,10000,100000] [--ldlt-max-n 20000] [--rdf-n 1000000] [--rmax "
          "3,5]\n");
      return 0;
    }
    if (a + 1 >= argc) throw std::invalid_argument(k + ": needs a value");
    const std::string v = argv[a + 1];
    if (k == "--conduction-n") conduction_n = list<int>(k, v);
    else if (k == "--ldlt-max-n") ldlt_max_n = list<int>(k, v).at(0);
    else if (k == "--rdf-n") rdf_n = list<int>(k, v);
    else if (k == "--rmax") rmax = list<double>(k, v);
    else throw std::invalid_argument("unknown option " + k + " (see --help)");
  }
  std::printf("kernel,n,contacts,solver,rmax,cpu_s,iterations,kirchhoff_residual,exact_zz,meanfield_zz,pairs\n");
  for (int n : conduction_n) conduction(n, ldlt_max_n);
  for (int n : rdf_n) rdf(n, rmax);
  return 0;
}

}  // namespace

int main(int argc, char** argv) { return granular::bench::guarded_main("bench_transport", run, argc, argv); }
