// Conditioning near jamming (docs/robustness.md, "Conditioning"): on one small frictionless 3D packing equilibrated at
// a low pressure (barely rigid, Z' - 2D small), the zero modes of K are the ones the physics predicts and the iterative
// solvers still reach the requested residual on the shifted K and agree with the direct solver.
//
// Packing: 48 monodisperse spheres packed at phi = 0.3 (seed 4), run_compact at P = 1e-6 with no
// shear cycles (CompactOptions::stop_at_jamming, as `compact --stop-at-jamming`). Computed once per
// test process.
//
// Zero modes (eigenvalues below 1e-10 lambda_max of the dense K from stiffness_matrix, over all
// particles, D = 3 DOFs each, no shift):
//  - the D rigid translations of the whole packing, plus
//  - every rattler's own free motions. A rattler touching nothing has D of them. A rattler can also
//    overlap a neighbour by a vanishing amount (it carries no force, the overlap is below the
//    force tolerance, but K is assembled from geometry and gives that contact its full k_n): each
//    independent contact direction removes one. So nullity(K) = D + nullity(K_rr) with K_rr the
//    principal submatrix of K on the rattlers' DOFs, and nullity(K_rr) = sum over rattlers of
//    D - rank(its contact normals); if no rattler touches anything, nullity(K) = D x (rattlers + 1).
//    (The packing used here has one rattler touching one neighbour: 3 + 2 = 5 zero modes, not 6.)
//  - the non-rattler network is rigid: K' (rattlers removed) has exactly D zero modes, and they are
//    the translations (||K' t|| = 0 for a uniform translation t).
//
// Solvers: K_s = K' + 1e-9 mean(diag K') I (the engine's kind of shift), b Gaussian with its
// translation part removed (out-of-balance forces sum to zero). cg and relaxation must stop with
// ok = true and a true relative residual <= tol (1e-6); their solutions, translation part removed
// (it is set only by the shift), must agree with ldlt's to the bound the residual implies:
//   ||x - x_ldlt|| <= ||r|| / lambda_min(K') <= tol ||b|| / lambda_min(K')   (up to 1 %),
// and that bound must itself be small (< 1e-2 of ||x_ldlt||), so the check means something.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <Eigen/Eigenvalues>
#include <random>

#include "granular/mechanics/compact.hpp"
#include "granular/mechanics/quasistatic.hpp"
#include "granular/mechanics/rigid_part.hpp"
#include "granular/mechanics/solvers.hpp"
#include "granular/pack.hpp"

namespace {

using namespace granular;
using namespace granular::mechanics;
constexpr int D = 3;
constexpr double kP = 1e-6;

struct Packing {
  State<D> s;
  Classification cl;
  Measures<D> m;
  bool converged = false;
};

const Packing& packing() {
  static const Packing p = [] {
    PackOptions po;
    po.dim = D;
    po.n = 48;
    po.phi = 0.3;
    po.seed = 4;
    std::mt19937_64 rng(po.seed);
    Packing r;
    r.s = pack<D>(po, rng);
    CompactOptions co;
    co.phi_target = 0.75;  // only caps the approach
    co.pressure = kP;
    co.stop_at_jamming = true;
    const CompactResult<D> cr = run_compact<D>(co, r.s);
    r.converged = cr.converged && cr.jammed;
    MechanicsOptions mo;
    mo.reference_pressure = kP;
    r.cl = classify(r.s, mo);
    r.m = measure(r.s, mo);
    return r;
  }();
  return p;
}

MechanicsOptions options() {
  MechanicsOptions mo;
  mo.reference_pressure = kP;
  return mo;
}

int nullity(const Eigen::VectorXd& ev, double scale) {
  int k = 0;
  for (int i = 0; i < ev.size(); ++i) k += ev[i] < 1e-10 * scale;
  return k;
}

// The packing is balanced at P and barely rigid: its load-bearing network has at most a few
// contacts above the isostatic count D (N' - 1) + 1 (Z' - 2D is then slightly NEGATIVE in a small
// system: Z_iso = 2D - 2 (D - 1) / N'), and K' (below) is ill-conditioned.
TEST(Conditioning, ZeroModesAreTranslationsAndRattlers) {
  const Packing& p = packing();
  ASSERT_TRUE(p.converged);
  EXPECT_NEAR(p.m.pressure, kP, 1e-5 * kP);
  EXPECT_LE(p.m.max_force_residual, 1e-5 * p.m.mean_normal_force);
  EXPECT_EQ(p.cl.floating_particles, 0);
  const int np = p.s.size() - p.cl.rattlers;
  const int excess = p.m.contacts_nonrattler - (D * (np - 1) + 1);
  EXPECT_GE(excess, 0) << "hypostatic: not rigid";
  EXPECT_LE(excess, np / 10) << "not near jamming";
  std::printf("N' = %d, Z' - 2D = %.4f, contacts above isostatic %d\n", np, p.m.z_nonrattler - 2 * D, excess);
  const MechanicsOptions mo = options();
  State<D> s = p.s;
  Workspace<D> ws;
  const Eigen::MatrixXd K(stiffness_matrix(s, mo, ws));
  const int n = s.size();
  ASSERT_EQ(K.rows(), n * D);
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(K, Eigen::EigenvaluesOnly);
  const double lmax = es.eigenvalues().maxCoeff();
  const int zero_full = nullity(es.eigenvalues(), lmax);

  // Rattler block and the rank of the rattlers' own contacts.
  std::vector<int> rdofs;
  for (int i = 0; i < n; ++i)
    if (p.cl.rattler[i])
      for (int a = 0; a < D; ++a) rdofs.push_back(i * D + a);
  int zero_rattlers = 0;
  if (!rdofs.empty()) {
    Eigen::MatrixXd Krr(rdofs.size(), rdofs.size());
    for (std::size_t a = 0; a < rdofs.size(); ++a)
      for (std::size_t b = 0; b < rdofs.size(); ++b) Krr(a, b) = K(rdofs[a], rdofs[b]);
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> er(Krr, Eigen::EigenvaluesOnly);
    zero_rattlers = nullity(er.eigenvalues(), lmax);
  }
  EXPECT_EQ(zero_full, D + zero_rattlers) << "rattlers " << p.cl.rattlers;
  // Independently, rattler by rattler: its diagonal block is sum k_n n n^T over the contacts it
  // touches, so its free directions are D - rank(block) (D if it touches nothing). Valid when no two
  // rattlers touch each other (no rattler-rattler block), which is checked.
  int free_dirs = 0, untouched = 0;
  bool coupled = false;
  for (int i = 0; i < n; ++i) {
    if (!p.cl.rattler[i]) continue;
    for (int j = 0; j < n; ++j)
      if (j != i && p.cl.rattler[j] && K.block(i * D, j * D, D, D).norm() > 0.0) coupled = true;
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eb(K.block<D, D>(i * D, i * D), Eigen::EigenvaluesOnly);
    int rank = 0;
    for (int a = 0; a < D; ++a) rank += eb.eigenvalues()[a] >= 1e-10 * lmax;
    free_dirs += D - rank;
    untouched += rank == 0;
  }
  if (!coupled) EXPECT_EQ(zero_rattlers, free_dirs);
  EXPECT_GE(zero_rattlers, D * untouched);
  EXPECT_LE(zero_rattlers, D * p.cl.rattlers);
  if (untouched == p.cl.rattlers) EXPECT_EQ(zero_full, D * (p.cl.rattlers + 1));
  std::printf(
      "N = %d, rattlers %d (touching nothing %d), zero modes of K %d = D + %d (rattlers' free directions %d);"
      " D x (rattlers + 1) = %d\n",
      n, p.cl.rattlers, untouched, zero_full, zero_rattlers, free_dirs, D * (p.cl.rattlers + 1));

  // The load-bearing network alone: exactly the D translations.
  State<D> nr = without_rattlers(p.s, p.cl);
  Workspace<D> ws2;
  const SparseMatrix Kp = stiffness_matrix(nr, mo, ws2);
  const Eigen::MatrixXd Kpd(Kp);
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> ep(Kpd);
  const double lmaxp = ep.eigenvalues().maxCoeff();
  EXPECT_EQ(nullity(ep.eigenvalues(), lmaxp), D);
  for (int a = 0; a < D; ++a) {
    Eigen::VectorXd t = Eigen::VectorXd::Zero(Kpd.rows());
    for (int i = 0; i < nr.size(); ++i) t[i * D + a] = 1.0;
    EXPECT_LE((Kpd * t).norm(), 1e-12 * lmaxp * t.norm());
  }
  const double lmin = ep.eigenvalues()[D];
  EXPECT_GT(lmin, 1e-10 * lmaxp);
  EXPECT_LT(lmin, 1e-2 * lmaxp) << "K' is not ill-conditioned: not near jamming";
}

TEST(Conditioning, IterativeSolversReachTheResidualAndAgreeWithLdlt) {
  const Packing& p = packing();
  const MechanicsOptions mo = options();
  State<D> nr = without_rattlers(p.s, p.cl);
  Workspace<D> ws;
  SparseMatrix K = stiffness_matrix(nr, mo, ws);
  const int n = static_cast<int>(K.rows());
  const Eigen::MatrixXd Kd(K);
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(Kd, Eigen::EigenvaluesOnly);
  const double lmin = es.eigenvalues()[D];  // smallest nonzero (the D translations are exact zeros)
  const double dmean = Kd.diagonal().mean();
  for (int i = 0; i < n; ++i) K.coeffRef(i, i) += 1e-9 * dmean;
  K.makeCompressed();
  std::mt19937_64 rng(7);
  std::normal_distribution<double> g;
  Eigen::VectorXd b(n);
  for (int i = 0; i < n; ++i) b[i] = g(rng);
  remove_translations(b, D, D);

  auto solve = [&](SolverKind kind, double tol, SolveStats& st) {
    SolverSettings set;
    set.block = D;
    set.tolerance = tol;
    if (kind == SolverKind::kRelaxation) set.max_iterations = 50000000LL;
    auto solver = make_solver(kind, set);
    solver->analyze(K);
    EXPECT_TRUE(solver->factorize(K).ok);
    Eigen::VectorXd x = Eigen::VectorXd::Zero(n);
    st = solver->solve(b, x);
    return x;
  };
  SolveStats sref;
  Eigen::VectorXd xref = solve(SolverKind::kLdlt, 0.0, sref);
  ASSERT_TRUE(sref.ok);
  EXPECT_LE((K * xref - b).norm(), 1e-9 * b.norm());
  remove_translations(xref, D, D);
  const double tol = 1e-6;
  const double bound = 1.01 * 1.01 * tol * b.norm() / lmin;
  ASSERT_LT(bound, 1e-2 * xref.norm()) << "the residual-implied bound is too loose to test anything";
  for (SolverKind kind : {SolverKind::kCg, SolverKind::kRelaxation}) {
    SolveStats st;
    Eigen::VectorXd x = solve(kind, tol, st);
    const double res = (K * x - b).norm() / b.norm();
    EXPECT_TRUE(st.ok) << to_string(kind) << " after " << st.iterations << " iterations, residual " << st.residual;
    // Relaxation tracks ||r||^2 as a running sum (refreshed every 4096 relaxations) and stops on
    // it: allow that sum 1 % of drift against the true residual.
    EXPECT_LE(res, 1.01 * tol) << to_string(kind);
    remove_translations(x, D, D);
    EXPECT_LE((x - xref).norm(), 1.01 * res * b.norm() / lmin) << to_string(kind);
    // In the ctest/JUnit record too (make test prints only failures): cond(K') and the iterations.
    RecordProperty("cond_K", std::to_string(es.eigenvalues().maxCoeff() / lmin));
    RecordProperty(std::string(to_string(kind)) + "_iterations", std::to_string(st.iterations));
    std::printf("%s: %lld iterations, residual %.2e, |x - x_ldlt| / |x_ldlt| = %.2e (bound %.2e), cond(K') = %.3e\n",
                std::string(to_string(kind)).c_str(), st.iterations, res, (x - xref).norm() / xref.norm(),
                bound / xref.norm(), es.eigenvalues().maxCoeff() / lmin);
  }
}

}  // namespace
