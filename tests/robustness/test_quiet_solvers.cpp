// The linear solvers say nothing on stdout/stderr (docs/robustness.md, finding 4): the tools'
// contract is ONE stderr line on failure, and at its default print level CHOLMOD floods the
// compaction of small 2D packings with "CHOLMOD warning: matrix not positive definite" lines while
// the engine retries, as it should, with CHOLMOD's LDL^T (solvers.cpp sets the print level to 0).
// Here an indefinite matrix dense enough for CHOLMOD's supernodal factorisation (where that
// warning comes from) and a simplicial one go through every solver; the
// captured stdout and stderr must stay empty, and the CHOLMOD solver must still solve it (LDL^T).
#include <gtest/gtest.h>

#include <random>

#include "granular/mechanics/solvers.hpp"

namespace {

using namespace granular::mechanics;

// Symmetric, indefinite, full (both triangles): A = B B^T + 0.5 I with one eigen-direction
// flipped by subtracting 2 (B B^T + 0.5 I) e e^T-ish; simpler: a dense SPD part with negative
// diagonal entries on a few DOFs (geometric stiffness of rattlers makes K indefinite that way).
SparseMatrix indefinite(int n, int band, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> g;
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(n, n);
  for (int i = 0; i < n; ++i)
    for (int j = std::max(0, i - band); j <= i; ++j) {
      const double v = i == j ? 0.0 : 0.1 * g(rng);
      A(i, j) = A(j, i) = v;
    }
  for (int i = 0; i < n; ++i) A(i, i) = (i % 17 == 5) ? -1.0 : 2.0 + std::abs(g(rng));
  return A.sparseView();
}

void quiet_solve(SolverKind kind, const SparseMatrix& K, bool must_solve) {
  SolverSettings settings;
  settings.block = 1;
  settings.max_iterations = 200;
  auto solver = make_solver(kind, settings);
  const Eigen::VectorXd b = Eigen::VectorXd::Ones(K.rows());
  Eigen::VectorXd x = Eigen::VectorXd::Zero(K.rows());
  testing::internal::CaptureStdout();
  testing::internal::CaptureStderr();
  solver->analyze(K);
  const SolveStats f = solver->factorize(K);
  const SolveStats s = solver->solve(b, x);
  const std::string out = testing::internal::GetCapturedStdout();
  const std::string err = testing::internal::GetCapturedStderr();
  EXPECT_EQ(out, "") << solver->name();
  EXPECT_EQ(err, "") << solver->name();
  if (must_solve) {
    EXPECT_TRUE(f.ok && s.ok) << solver->name();
    EXPECT_LT((K * x - b).norm(), 1e-8 * b.norm()) << solver->name();
  }
}

TEST(QuietSolvers, IndefiniteSupernodal) {
  const SparseMatrix K = indefinite(400, 400, 1);  // dense: CHOLMOD goes supernodal
  quiet_solve(SolverKind::kCholmod, K, true);
  quiet_solve(SolverKind::kLdlt, K, false);
  quiet_solve(SolverKind::kCg, K, false);
  quiet_solve(SolverKind::kRelaxation, K, false);
}

TEST(QuietSolvers, IndefiniteSimplicial) {
  const SparseMatrix K = indefinite(300, 3, 2);  // banded: simplicial
  quiet_solve(SolverKind::kCholmod, K, true);
  quiet_solve(SolverKind::kLdlt, K, false);
}

}  // namespace
