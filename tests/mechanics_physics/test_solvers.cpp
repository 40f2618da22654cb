// The four linear solvers on the same system, and the engine run with each of them.
//
// System: the test-side K of the jammed packing (helpers.hpp), with the engine's kind of diagonal
// shift (1e-9 x mean diagonal) so it is definite, and a right-hand side without a component along
// the rigid translations. Every solver's reported residual must be its true residual, below its
// tolerance; the solution error is then bounded by ||r|| / lambda_min(K) (computed densely here),
// so "agree to their tolerances" is checked with that bound, not a guessed number.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <fstream>
#include <random>
#include <string>

#include "granular/mechanics/solvers.hpp"
#include "helpers.hpp"

namespace {
using namespace mphys;

constexpr double kInf = std::numeric_limits<double>::infinity();

void check_all_solvers(const Eigen::MatrixXd& Kd, int block, const char* what) {
  const int n = static_cast<int>(Kd.rows());
  const double dmean = Kd.diagonal().sum() / n;
  Eigen::MatrixXd Ks = Kd;
  // Shift: definite, with a moderate condition number (with the engine's own shift, 1e-9 x the
  // mean diagonal, the condition number is ~1e9 and relaxation would need ~1e13 relaxations).
  Ks.diagonal().array() += 1e-3 * dmean;
  const SparseMatrix K = Ks.sparseView();
  std::mt19937_64 rng(1);
  std::normal_distribution<double> g;
  Eigen::VectorXd b(n);
  for (int i = 0; i < n; ++i) b[i] = g(rng);
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(Ks);
  const double lmin = es.eigenvalues().minCoeff();
  ASSERT_GT(lmin, 0.0);
  const Eigen::VectorXd xref =
      es.eigenvectors() * (es.eigenvalues().cwiseInverse().asDiagonal() * (es.eigenvectors().transpose() * b));
  for (const auto& [kind, name] : kSolverNames) {
    SolverSettings set;
    set.block = block;
    const double tol = kind == SolverKind::kRelaxation ? 1e-6 : 1e-10;
    set.tolerance = tol;
    // Southwell relaxation needs O(n cond(K) ln(1/tol)) relaxations (~1e7 here, ~10 s): its default
    // budget of 2000 n stops it at ~1e-3 (measured), so the test gives it what it needs.
    if (kind == SolverKind::kRelaxation) set.max_iterations = 50000000LL;
    auto solver = make_solver(kind, set);
    EXPECT_EQ(solver->name(), name);
    solver->analyze(K);
    const SolveStats f = solver->factorize(K);
    ASSERT_TRUE(f.ok) << name;
    Eigen::VectorXd x = Eigen::VectorXd::Zero(n);
    const SolveStats st = solver->solve(b, x);
    ASSERT_TRUE(st.ok) << what << " " << name << ": residual " << st.residual << " after " << st.iterations
                       << " iterations";
    const double res = (K * x - b).norm() / b.norm();
    EXPECT_NEAR(st.residual, res, 1e-6 * res + 1e-15)
        << what << " " << name << ": reported residual is not the true one";
    const bool direct = kind == SolverKind::kLdlt || kind == SolverKind::kCholmod;
    EXPECT_LE(res, direct ? 1e-12 : 10.0 * tol) << what << " " << name;
    EXPECT_LE((x - xref).norm(), 1.01 * res * b.norm() / lmin + 1e-12 * xref.norm()) << what << " " << name;
    EXPECT_GE(st.iterations, 1) << name;
    // Second right-hand side with the same factorisation.
    Eigen::VectorXd x2 = Eigen::VectorXd::Zero(n);
    const Eigen::VectorXd b2 = Ks * xref;  // = b
    solver->solve(b2, x2);
    EXPECT_LE((K * x2 - b2).norm() / b2.norm(), direct ? 1e-12 : 10.0 * tol) << name;
  }
}

TEST(Solvers, AllAgreeOnTheSameSystem) {
  for (bool frictional : {false, true}) {
    MechanicsOptions o;
    o.mu = frictional ? kInf : 0.0;
    o.reference_pressure = 4e-5;
    State<3> s = jammed3();
    Workspace<3> ws;
    refresh_contacts(s, o, ws);
    const auto L = linearise(s, o);
    check_all_solvers(L.K, L.nd, frictional ? "frictional" : "frictionless");
  }
}

// The engine with each solver, from the same start state and the same increment, reaches the same
// equilibrium: a frictionless simple-shear increment at constant pressure and a frictional
// (mu = 0.5, sliding allowed) one. The Newton residual tolerance is 1e-8 of the force scale; the
// equilibria must agree in stress to 1e-5 relative and in positions to a small fraction of the
// mean overlap.
TEST(Solvers, EngineReachesTheSameEquilibriumWithEverySolver) {
  for (double mu : {0.0, 0.5}) {
    std::vector<State<3>> out;
    std::vector<std::string> names;
    for (const auto& [kind, name] : kSolverNames) {
      MechanicsOptions o;
      o.mu = mu;
      o.reference_pressure = 4e-5;
      o.tolerance = 1e-8;
      o.stress_tolerance = 1e-8;
      o.solver = kind;
      State<3> s = jammed3();
      Workspace<3> ws;
      refresh_contacts(s, o, ws);
      const auto r = advance(s, StrainControl<3>::simple_shear(2e-6, 4e-5), o, ws);
      EXPECT_TRUE(r.converged) << "mu " << mu << " " << name << ": " << r.message;
      EXPECT_GT(r.solver_iterations, 0) << name;
      out.push_back(s);
      names.push_back(std::string(name));
    }
    MechanicsOptions o;
    o.mu = mu;
    const auto ref = measure(out.back(), o);  // cholmod
    const double ov = ref.mean_overlap;
    const Classification cl = classify(out.back(), o);  // rattlers stop wherever they lose contact
    for (std::size_t k = 0; k + 1 < out.size(); ++k) {
      const auto m = measure(out[k], o);
      EXPECT_LT((m.stress - ref.stress).norm(), 1e-5 * ref.stress.norm()) << "mu " << mu << " " << names[k];
      double dx = 0.0;
      for (int i = 0; i < out[k].size(); ++i)
        if (!cl.rattler[i])
          dx = std::max(dx, out[k].box.minimum_image(Vec<3>(out[k].position[i] - out.back().position[i])).norm());
      EXPECT_LT(dx, 1e-2 * ov) << "mu " << mu << " " << names[k];
    }
  }
}

// The LU behind the sliding contacts' non-symmetric K: SparseLU below 600 unknowns, UMFPACK from
// there on when the BLAS is OpenBLAS (the measured cross-over, solvers.cpp). A matrix with K's
// structure, 6x6 blocks coupled to a few random neighbours, non-symmetric blocks (the sliding term
// mu k_n t n^T) and a diagonal made dominant so the dense LU reference is well conditioned: both
// backends must give the reference solution to round-off, report their true residual, and reuse
// the analysis when only the values change (the engine factorises a fixed pattern many times).
// Whether the BLAS is OpenBLAS is checked independently of optimized_blas(): the process's maps.
bool openblas_mapped() {
  std::ifstream maps("/proc/self/maps");
  for (std::string line; std::getline(maps, line);)
    if (line.find("libopenblas") != std::string::npos) return true;
  return false;
}

TEST(Solvers, LuBackendsSolveTheNonSymmetricSystemOnBothSidesOfTheCrossOver) {
  EXPECT_EQ(optimized_blas(), openblas_mapped());
  for (const int particles : {50, 200}) {  // 300 and 1200 unknowns
    const int n = 6 * particles;
    std::mt19937_64 rng(7);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    std::uniform_int_distribution<int> pick(0, particles - 1);
    std::vector<std::pair<int, int>> links;
    for (int i = 0; i < particles; ++i)
      for (int k = 0; k < 3; ++k) links.emplace_back(i, pick(rng));
    auto build = [&](double scale) {  // same links, so the same pattern; fresh random values
      std::vector<Eigen::Triplet<double>> t;
      for (const auto& [i, j] : links)
        for (int a = 0; a < 6; ++a)
          for (int b = 0; b < 6; ++b) {
            t.emplace_back(6 * i + a, 6 * j + b, scale * u(rng));
            t.emplace_back(6 * j + a, 6 * i + b, scale * u(rng));
          }
      for (int r = 0; r < n; ++r) t.emplace_back(r, r, 60.0);
      SparseMatrix K(n, n);
      K.setFromTriplets(t.begin(), t.end());
      return K;
    };
    const SparseMatrix K1 = build(1.0), K2 = build(0.5);
    ASSERT_EQ(K2.nonZeros(), K1.nonZeros());
    auto automatic = make_lu_solver();
    automatic->analyze(K1);
    EXPECT_EQ(automatic->name(), n >= kUmfpackMinRows && openblas_mapped() ? "lu-umfpack" : "lu-sparselu") << n;
    for (const LuBackend backend : {LuBackend::kSparseLu, LuBackend::kUmfpack}) {
      auto lu = make_lu_solver(backend);
      lu->analyze(K1);
      EXPECT_EQ(lu->name(), backend == LuBackend::kUmfpack ? "lu-umfpack" : "lu-sparselu");
      for (const SparseMatrix* K : {&K1, &K2}) {
        ASSERT_TRUE(lu->factorize(*K).ok) << n;
        Eigen::VectorXd b(n);
        for (int i = 0; i < n; ++i) b[i] = u(rng);
        Eigen::VectorXd x;
        const SolveStats st = lu->solve(b, x);
        ASSERT_TRUE(st.ok) << n;
        const Eigen::VectorXd xref = Eigen::MatrixXd(*K).partialPivLu().solve(b);
        EXPECT_LE((x - xref).norm(), 1e-12 * xref.norm()) << lu->name() << ", " << n << " unknowns";
        EXPECT_NEAR(st.residual, (*K * x - b).norm() / b.norm(), 1e-15) << n;
        EXPECT_LE(st.residual, 1e-14) << n;
      }
    }
  }
}

}  // namespace
