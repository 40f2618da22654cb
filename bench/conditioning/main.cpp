// bench_conditioning: conditioning of the stiffness matrix K near jamming and the cost of the
// iterative solvers against the distance to isostaticity Z' - 2D (docs/robustness.md, "Conditioning").
//
// For each seed and each confining pressure P (frictionless 3D monodisperse spheres, linear law):
//  1. pack N spheres at phi = 0.3 (granular::pack), compact to equilibrium at P with run_compact
//     (approach + pressure-controlled equilibrium, no shear cycles: CompactOptions::stop_at_jamming,
//     as `compact --stop-at-jamming`). Rows whose compaction did not converge are kept, flagged
//     (compact_converged = 0, compact_note). Default protocol: the pressures in ascending order, each compaction
//     starting from the packing equilibrated at the previous P (one packing compressed step by
//     step, so the curves of one seed are not scattered by packing-to-packing fluctuations and
//     only the first compaction, to the lowest P, is expensive); --fresh compacts every P from
//     the loose packing instead.
//  2. Rattlers (classify: recursively < D+1 force-bearing contacts) are removed from a copy of the
//     state; K' = stiffness_matrix(non-rattler state) (frictionless: D DOFs per particle, elastic
//     part only, no shift). Its D rigid translations are exact zero modes.
//     Z' = 2 N_c' / N' over the non-rattlers; excess = N_c' - (D (N' - 1) + 1), the contacts above
//     the isostatic count of a periodic packing at fixed cell and pressure; dz_iso = 2 excess / N'
//     = Z' - Z_iso(N'), which tends to Z' - 2D for large N' (Z_iso = 2D - 2 (D - 1) / N').
//  3. Dense spectrum of K' (Eigen SelfAdjointEigenSolver; N' D <= ~900): zero modes = eigenvalues
//     below 1e-10 lambda_max (expected: D, the translations), lambda_min = smallest nonzero,
//     cond = lambda_max / lambda_min.
//  4. K_s = K' + shift * mean(diag K') I (the engine's kind of shift, default 1e-9), b random
//     Gaussian with its translation component removed (a real out-of-balance force sums to zero).
//     Iterations of cg (block-Jacobi, block D) and relaxation (Southwell) to reach the relative
//     residual --tol (default 1e-6) from x = 0, and the difference of their solutions from ldlt
//     (translation component removed from each: it is fixed only by the shift), relative to
//     ||x_ldlt||.
//
// Output: one CSV row per (seed, P). Usage:
//   bench_conditioning [--n 128] [--seeds 2] [--pressures 1e-7,3e-7,...,1e-2] [--tol 1e-6]
//                      [--shift 1e-9] [--max-relax 50000000] [--fresh] [--out conditioning.csv]
#include <Eigen/Dense>
#include <Eigen/Eigenvalues>
#include <chrono>
#include <ctime>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "granular/mechanics/compact.hpp"
#include "granular/mechanics/quasistatic.hpp"
#include "granular/mechanics/rigid_part.hpp"
#include "granular/mechanics/solvers.hpp"
#include "granular/pack.hpp"

#include "../common/number_list.hpp"

using namespace granular;
using namespace granular::mechanics;

namespace {

constexpr int D = 3;
using Clock = std::chrono::steady_clock;
double since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }
// Process CPU time (the machine may be shared: wall time alone says little).
double cpu_now() { return static_cast<double>(std::clock()) / CLOCKS_PER_SEC; }

struct Args {
  int n = 128;
  int seeds = 2;
  std::vector<double> pressures = {1e-7, 3e-7, 1e-6, 3e-6, 1e-5, 3e-5, 1e-4, 3e-4, 1e-3, 3e-3, 1e-2};
  double tol = 1e-6;
  double shift = 1e-9;
  long long max_relax = 50000000LL;
  std::string out = "conditioning.csv";
  bool fresh = false;
};

Args parse(int argc, char** argv) {
  Args a;
  for (int i = 1; i < argc; ++i) {
    const std::string k = argv[i];
    auto val = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "bench_conditioning: %s needs a value\n", k.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    if (k == "--n") a.n = std::stoi(val());
    else if (k == "--seeds") a.seeds = std::stoi(val());
    else if (k == "--pressures") a.pressures = granular::bench::parse_list(val());
    else if (k == "--tol") a.tol = std::stod(val());
    else if (k == "--shift") a.shift = std::stod(val());
    else if (k == "--max-relax") a.max_relax = std::stoll(val());
    else if (k == "--out") a.out = val();
    else if (k == "--fresh") a.fresh = true;
    else {
      std::fprintf(stderr, "bench_conditioning: unknown option %s (see the header of bench/conditioning/main.cpp)\n",
                   k.c_str());
      std::exit(2);
    }
  }
  return a;
}

struct Solve {
  long long iterations = 0;
  double residual = 0.0;
  double seconds = 0.0;
  bool ok = false;
  Eigen::VectorXd x;
};

Solve run_solver(SolverKind kind, const SparseMatrix& K, const Eigen::VectorXd& b, double tol, long long maxit) {
  SolverSettings set;
  set.block = D;
  set.tolerance = tol;
  if (maxit > 0) set.max_iterations = maxit;
  auto solver = make_solver(kind, set);
  const auto t0 = Clock::now();
  solver->analyze(K);
  const SolveStats f = solver->factorize(K);
  Solve s;
  s.x = Eigen::VectorXd::Zero(b.size());
  const SolveStats st = solver->solve(b, s.x);
  s.seconds = since(t0);
  s.iterations = st.iterations;
  s.residual = (K * s.x - b).norm() / b.norm();
  s.ok = f.ok && st.ok && s.residual <= tol * 1.0000001;
  remove_translations(s.x, D, D);
  return s;
}

}  // namespace

int main(int argc, char** argv) {
  const Args a = parse(argc, argv);
  std::ofstream csv(a.out);
  if (!csv) {
    std::fprintf(stderr, "bench_conditioning: cannot write %s\n", a.out.c_str());
    return 4;
  }
  csv << "dim,n,seed,pressure,pressure_carried,phi,compact_seconds,compact_cpu_seconds,compact_converged,rattlers,"
         "floating,nonrattlers,"
         "contacts_nonrattler,z_nonrattler,dz,excess_contacts,dz_iso,zero_modes,lambda_min,lambda_max,cond,"
         "lambda_second,tol,shift,cg_iterations,cg_residual,cg_ok,cg_seconds,cg_diff_vs_ldlt,"
         "relaxation_iterations,relaxation_residual,relaxation_ok,relaxation_seconds,relaxation_diff_vs_ldlt,"
         "ldlt_residual,compact_note\n";
  csv.precision(8);
  for (int seed = 1; seed <= a.seeds; ++seed) {
    PackOptions po;
    po.dim = D;
    po.n = a.n;
    po.phi = 0.3;
    po.seed = static_cast<std::uint64_t>(seed);
    std::mt19937_64 rng(po.seed);
    const State<D> loose = pack<D>(po, rng);
    State<D> chained = loose;
    for (const double P : a.pressures) {
      // fresh: every P from the loose packing; chain: P ascending, each compaction starts from the
      // packing equilibrated at the previous (lower) P (the same packing compressed step by step).
      State<D> s = a.fresh ? loose : chained;
      CompactOptions co;
      co.phi_target = 0.75;  // only caps the approach
      co.pressure = P;
      co.stop_at_jamming = true;
      co.mechanics.reference_pressure = P;
      const auto t0 = Clock::now();
      const double c0 = cpu_now();
      bool converged = false;
      std::string note;
      try {
        const CompactResult<D> r = run_compact<D>(co, s);
        converged = r.converged && r.jammed;
        note = r.note;
      } catch (const CompactFailed& e) {
        note = e.what();
      }
      for (char& ch : note)
        if (ch == ',' || ch == '\n') ch = ';';
      const double tc = since(t0), tcpu = cpu_now() - c0;
      if (!a.fresh) chained = s;
      MechanicsOptions mo;
      mo.reference_pressure = P;
      const Measures<D> m = measure(s, mo);
      const double fscale = std::max(m.mean_normal_force, 1e-300);
      const bool balanced = converged && m.max_force_residual <= 1e-5 * fscale && std::abs(m.pressure - P) <= 1e-4 * P;
      const Classification cl = classify(s, mo);
      State<D> nr = without_rattlers(s, cl);
      Workspace<D> ws;
      const SparseMatrix K = stiffness_matrix(nr, mo, ws);
      const int n = static_cast<int>(K.rows());
      const int np = nr.size();
      const Eigen::MatrixXd Kd(K);
      Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(Kd, Eigen::EigenvaluesOnly);
      const Eigen::VectorXd ev = es.eigenvalues();
      const double lmax = ev.maxCoeff();
      int zero = 0;
      while (zero < n && ev[zero] < 1e-10 * lmax) ++zero;
      const double lmin = zero < n ? ev[zero] : 0.0;
      const double lsecond = zero + 1 < n ? ev[zero + 1] : 0.0;
      // Contacts among non-rattlers (K' rows come from geometry; count the force-bearing ones).
      int nc = 0;
      for (const auto& c : s.contacts)
        if (c.normal_force > 0.0 && !cl.rattler[c.i] && !cl.rattler[c.j] && c.i != c.j) ++nc;
      const double z = np ? 2.0 * nc / np : 0.0;
      const int excess = nc - (D * (np - 1) + 1);  // over isostatic at fixed cell and pressure

      std::printf("seed %d P %.0e: compacted in %.1f s (cpu %.1f s), N' = %d, Z'-2D %.4f, cond %.3e; solving\n", seed,
                  P, tc, tcpu, np, z - 2 * D, lmax / lmin);
      std::fflush(stdout);
      // Shifted system and a translation-free right-hand side.
      SparseMatrix Ks = K;
      const double dmean = Kd.diagonal().mean();
      for (int i = 0; i < n; ++i) Ks.coeffRef(i, i) += a.shift * dmean;
      Ks.makeCompressed();
      std::mt19937_64 brng(1000 + seed);
      std::normal_distribution<double> g;
      Eigen::VectorXd b(n);
      for (int i = 0; i < n; ++i) b[i] = g(brng);
      remove_translations(b, D, D);
      const Solve ref = run_solver(SolverKind::kLdlt, Ks, b, 1e-10, 0);
      const Solve cg = run_solver(SolverKind::kCg, Ks, b, a.tol, 100LL * n + 10000);
      const Solve rx = run_solver(SolverKind::kRelaxation, Ks, b, a.tol, a.max_relax);
      auto diff = [&](const Solve& x) { return (x.x - ref.x).norm() / ref.x.norm(); };

      csv << D << ',' << a.n << ',' << seed << ',' << P << ',' << m.pressure << ',' << m.solid_fraction << ',' << tc
          << ',' << tcpu << ',' << (balanced ? 1 : 0) << ',' << cl.rattlers << ',' << cl.floating_particles << ',' << np
          << ',' << nc << ',' << z << ',' << z - 2 * D << ',' << excess << ',' << (np ? 2.0 * excess / np : 0.0) << ','
          << zero << ',' << lmin << ',' << lmax << ',' << (lmin > 0 ? lmax / lmin : INFINITY) << ',' << lsecond << ','
          << a.tol << ',' << a.shift << ',' << cg.iterations << ',' << cg.residual << ',' << cg.ok << ',' << cg.seconds
          << ',' << diff(cg) << ',' << rx.iterations << ',' << rx.residual << ',' << rx.ok << ',' << rx.seconds << ','
          << diff(rx) << ',' << ref.residual << ',' << note << '\n';
      csv.flush();
      std::printf(
          "seed %d P %.0e: p %.3e phi %.4f (%.1f s, cpu %.1f s%s) rattlers %d Z'-2D %.4f excess %d zero modes %d "
          "lambda_min %.3e cond %.3e | cg %lld its (%.1e) | relaxation %lld its (%.1e, %.1f s)%s\n",
          seed, P, m.pressure, m.solid_fraction, tc, tcpu, balanced ? "" : ", NOT BALANCED", cl.rattlers, z - 2 * D,
          excess, zero, lmin, lmax / lmin, cg.iterations, cg.residual, rx.iterations, rx.residual, rx.seconds,
          rx.ok ? "" : " NOT REACHED");
      std::fflush(stdout);
    }
  }
  return 0;
}
