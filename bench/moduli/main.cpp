// Cost of elastic_moduli (docs/moduli.md, "Cost") on a compacted packing: time of the whole call,
// of its factorisation and solves, the process's resident memory before it and at its peak, and
// the moduli (a check that the run is the physics the tests cover).
// CSV on stdout, one row (bench_moduli --header prints the header alone):
//   n,tile,mu,particles_used,rattlers,unknowns,contacts,solver,assembly_s,factor_solve_s,moduli_s,
//   rss_before_mib,peak_rss_mib,B,G,B_affine,G_affine,p,solve_residual,force_residual,excluded_force
// Usage: bench_moduli STATE.h5 [--tile M] [--mu MU] [--solver cholmod|ldlt|cg] [--pressure P]
// --mu inf: every contact sticking (rotations, 6 unknowns per sphere); 0 (default): frictionless.
// --solver cg: elastic_moduli's CG option (options.solver) instead of the factorisation.
// --pressure: the pressure the packing was compacted at (default 4e-5), the force scale of
// force_residual.
#include <cstdio>
#include <fstream>
#include <limits>
#include <stdexcept>
#include <string>

#include "granular/io.hpp"
#include "granular/mechanics/moduli.hpp"
#include "../common/guarded_main.hpp"
#include "../common/tiled.hpp"

using namespace granular;
using namespace granular::mechanics;

namespace {
// A line "key: value kB" of /proc/self/status, in MiB (NaN if missing).
double status_mib(const std::string& key) {
  std::ifstream in("/proc/self/status");
  std::string line;
  while (std::getline(in, line))
    if (line.rfind(key + ":", 0) == 0) return std::stod(line.substr(key.size() + 1)) / 1024.0;
  return std::numeric_limits<double>::quiet_NaN();
}
}  // namespace

constexpr const char* kHeader =
    "n,tile,mu,particles_used,rattlers,unknowns,contacts,solver,assembly_s,factor_solve_s,moduli_s,rss_before_mib,"
    "peak_rss_mib,B,G,B_affine,G_affine,p,solve_residual,force_residual,excluded_force";

static int run(int argc, char** argv) {
  if (argc == 2 && std::string(argv[1]) == "--header") {
    std::printf("%s\n", kHeader);
    return 0;
  }
  if (argc < 2) {
    std::fprintf(stderr,
                 "usage: bench_moduli STATE.h5 [--tile M] [--mu MU] [--solver S] [--pressure P] | bench_moduli "
                 "--header\n");
    return 2;
  }
  int tile = 1;
  double mu = 0.0, pressure = 4e-5;
  SolverKind solver = SolverKind::kCholmod;
  for (int a = 2; a < argc; ++a) {
    const std::string k = argv[a];
    if (k == "--tile" && a + 1 < argc) tile = std::stoi(argv[++a]);
    else if (k == "--mu" && a + 1 < argc) mu = std::stod(argv[++a]);
    else if (k == "--pressure" && a + 1 < argc) pressure = std::stod(argv[++a]);
    else if (k == "--solver" && a + 1 < argc) {
      const auto kind = solver_from_string(argv[++a]);
      if (!kind) throw std::invalid_argument(std::string("unknown solver ") + argv[a]);
      solver = *kind;
    } else {
      std::fprintf(stderr, "bench_moduli: unknown option %s\n", k.c_str());
      return 2;
    }
  }
  const auto any = io::read_state(argv[1]);
  if (!std::holds_alternative<State<3>>(any)) {
    std::fprintf(stderr, "bench_moduli: %s is not a 3D state\n", argv[1]);
    return 2;
  }
  State<3> s = bench::tiled(std::get<State<3>>(any), tile);
  MechanicsOptions o;
  o.reference_pressure = pressure;  // the compaction's P
  o.mu = mu;
  o.solver = solver;
  o.threads = 1;
  Workspace<3> ws;
  if (tile > 1) refresh_contacts(s, o, ws);  // the copies' contacts (tiled() copies positions only)
  const double rss_before = status_mib("VmRSS");
  const Moduli<3> md = elastic_moduli(s, o, ws);
  const double peak = status_mib("VmHWM");
  std::printf("%d,%d,%g,%d,%d,%ld,%d,%s,%.4g,%.4g,%.4g,%.1f,%.1f,%.6g,%.6g,%.6g,%.6g,%.6g,%.2e,%.2e,%.2e\n", s.size(),
              tile, mu, md.particles_used, md.rattlers_excluded, md.unknowns, md.contacts_used, md.solver.c_str(),
              md.total_seconds - md.seconds, md.seconds, md.total_seconds, rss_before, peak, md.bulk_modulus,
              md.shear_modulus, md.affine_bulk_modulus, md.affine_shear_modulus, md.pressure, md.solve_residual,
              md.force_residual, md.excluded_force);
  return 0;
}

int main(int argc, char** argv) { return granular::bench::guarded_main("bench_moduli", run, argc, argv); }
