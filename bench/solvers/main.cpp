// Solver comparison on compacted packings, the engine's solvers against the paper's method
// (docs/performance.md, "Linear solvers"): the paper's Southwell relaxation, block-Jacobi CG,
// SimplicialLDLT and CHOLMOD on the system the first Newton iteration of a deform increment solves.
// From a state balanced at P, a simple shear of 1e-6 is imposed affinely; K (frictionless: 3 DOF
// per sphere; --mu > 0: 6, with rotations) and the out-of-balance forces g are assembled as the
// engine does, with its diagonal shift (1e-9 of the mean diagonal, for rattlers and the rigid
// translations), and K dq = g is solved by each solver. The iterative solvers run to a relative
// residual of --tolerance or --budget seconds, whichever comes first (their iteration cap is set
// from a timed probe).
// CSV on stdout: file,n,tile,dof,nnz,solver,setup_s,solve_s,total_s,iterations,residual,energy_error_vs_cholmod,ok
// Usage: bench_solvers STATE.h5 [--tile M] [--mu MU] [--tolerance T] [--budget S] [--solvers a,b,...]
// --mu inf: every contact sticks (the paper's elastic K, symmetric); a finite mu lets the fresh,
// forceless contacts slide and makes K non-symmetric (the engine then uses LU), which these
// symmetric solvers must not be given.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <string>

#include "granular/io.hpp"
#include "granular/mechanics/quasistatic.hpp"
#include "granular/mechanics/solvers.hpp"
#include "../common/tiled.hpp"
#include "../common/guarded_main.hpp"

using namespace granular;
using namespace granular::mechanics;

namespace {
double now() { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); }
}  // namespace

static int run(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr,
                 "usage: bench_solvers STATE.h5 [--tile M] [--mu MU] [--tolerance T] [--budget S] [--solvers a,b]\n");
    return 2;
  }
  int tile = 1;
  double mu = 0.0, tol = 1e-8, budget = 120.0;
  std::string solvers = ",cholmod,ldlt,cg,relaxation,";
  for (int a = 2; a + 1 < argc; a += 2) {
    const std::string k = argv[a], v = argv[a + 1];
    if (k == "--tile") tile = std::stoi(v);
    else if (k == "--mu") mu = std::stod(v);
    else if (k == "--tolerance") tol = std::stod(v);
    else if (k == "--budget") budget = std::stod(v);
    else if (k == "--solvers") solvers = "," + v + ",";
    else {
      std::fprintf(stderr, "bench_solvers: unknown option %s\n", k.c_str());
      return 2;
    }
  }
  const auto any = io::read_state(argv[1]);
  if (!std::holds_alternative<State<3>>(any)) {
    std::fprintf(stderr, "bench_solvers: %s is not a 3D state\n", argv[1]);
    return 2;
  }
  State<3> s = bench::tiled(std::get<State<3>>(any), tile);
  MechanicsOptions o;
  o.reference_pressure = 4e-5;
  o.mu = mu;
  o.threads = 1;
  // The first Newton system of a simple-shear increment of 1e-6 from the balanced state.
  Mat<3> dE = Mat<3>::Zero();
  dE(0, 1) = 1e-6;
  const State<3> reference = s;
  s.box.deform(dE);
  for (auto& x : s.position) x = Box<3>::affine(dE, x);
  Workspace<3> ws;
  Eigen::VectorXd g;
  SparseMatrix K = stiffness_matrix(s, o, ws, &g, mu > 0 ? &reference : nullptr);
  double dsum = 0.0;
  int dn = 0;
  for (int i = 0; i < K.rows(); ++i)
    if (K.coeff(i, i) > 0) dsum += K.coeff(i, i), ++dn;
  const double shift = 1e-9 * (dn ? dsum / dn : 1.0);
  for (int i = 0; i < K.rows(); ++i) K.coeffRef(i, i) += shift;
  const double gnorm = g.norm();
  const SparseMatrix Kt = K.transpose();
  const double asym = (K - Kt).norm() / K.norm();
  int nonpos = 0;
  for (int i = 0; i < K.rows(); ++i) nonpos += !(K.coeff(i, i) > shift);
  std::fprintf(stderr, "bench_solvers: %s: |K - K^T| / |K| = %.3g, %d diagonal entries <= the shift\n", argv[1], asym,
               nonpos);
  const int block = mu > 0 ? 6 : 3;
  std::printf("file,n,tile,dof,nnz,solver,setup_s,solve_s,total_s,iterations,residual,energy_error_vs_cholmod,ok\n");
  Eigen::VectorXd x_ref;
  for (SolverKind kind : {SolverKind::kCholmod, SolverKind::kLdlt, SolverKind::kCg, SolverKind::kRelaxation}) {
    // CHOLMOD always runs: it is the reference of the energy error.
    if (kind != SolverKind::kCholmod && solvers.find("," + std::string(to_string(kind)) + ",") == std::string::npos)
      continue;
    SolverSettings set;
    set.block = block;
    const bool iterative = kind == SolverKind::kCg || kind == SolverKind::kRelaxation;
    if (iterative) {
      set.tolerance = tol;
      // Iteration cap from a short timed probe, so that one solve stays within the budget.
      auto probe = make_solver(kind, SolverSettings{tol, 200, block});
      probe->analyze(K);
      probe->factorize(K);
      Eigen::VectorXd x0 = Eigen::VectorXd::Zero(K.rows());
      const SolveStats ps = probe->solve(g, x0);
      const double per_it = ps.seconds / std::max<long long>(ps.iterations, 1);
      set.max_iterations = std::max<long long>(200, static_cast<long long>(budget / std::max(per_it, 1e-9)));
    }
    auto solver = make_solver(kind, set);
    const double t0 = now();
    solver->analyze(K);
    const SolveStats fs = solver->factorize(K);
    const double t1 = now();
    Eigen::VectorXd x = Eigen::VectorXd::Zero(K.rows());
    const SolveStats st = solver->solve(g, x);
    const double t2 = now();
    const double res = gnorm > 0 ? (K * x - g).norm() / gnorm : 0.0;
    if (kind == SolverKind::kCholmod) x_ref = x;
    // Error in the energy norm |e|_K = sqrt(e^T K e): blind to the floppy modes (rattlers, rigid
    // translations) that only the 1e-9 shift pins, where solvers may differ without consequence.
    const Eigen::VectorXd e = x - x_ref;
    const double eK = std::sqrt(std::max(0.0, e.dot(K * e))), xK = std::sqrt(std::max(0.0, x_ref.dot(K * x_ref)));
    const double diff = xK > 0 ? eK / xK : 0.0;
    std::printf("%s,%d,%d,%ld,%ld,%s,%.4g,%.4g,%.4g,%lld,%.3e,%.3e,%d\n", argv[1], s.size(), tile,
                static_cast<long>(K.rows()), static_cast<long>(K.nonZeros()), std::string(to_string(kind)).c_str(),
                t1 - t0, t2 - t1, t2 - t0, st.iterations, res, diff,
                int(fs.ok && st.ok && (!iterative || res <= 1.01 * tol)));
    std::fflush(stdout);
  }
  return 0;
}

int main(int argc, char** argv) { return granular::bench::guarded_main("bench_solvers", run, argc, argv); }
