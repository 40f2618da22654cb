// The four linear solvers behind LinearSolver: Southwell relaxation (paper Sec. V), block-Jacobi
// preconditioned CG, Eigen's SimplicialLDLT and CHOLMOD (through Eigen's CholmodSupport).
#include "granular/mechanics/solvers.hpp"

#include <dlfcn.h>

#include <Eigen/CholmodSupport>
#include <Eigen/UmfPackSupport>
#include <Eigen/SparseLU>
#include <Eigen/SparseCholesky>
#include <chrono>
#include <cmath>
#include <utility>
#include <vector>

namespace granular::mechanics {
namespace {

using Clock = std::chrono::steady_clock;
double since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

double rel_residual(const SparseMatrix& K, const Eigen::VectorXd& b, const Eigen::VectorXd& x) {
  const double nb = b.norm();
  if (nb == 0.0) return 0.0;
  return (K * x - b).norm() / nb;
}

// An Eigen sparse direct factorisation behind LinearSolver: SimplicialLDLT (`ldlt`, AMD ordering)
// and the two LUs of the non-symmetric Newton matrix (make_lu_solver). Analysis reused while the
// pattern is unchanged.
template <class Factorization>
class EigenDirectSolver final : public LinearSolver {
 public:
  explicit EigenDirectSolver(std::string name) : name_(std::move(name)) {}
  void analyze(const SparseMatrix& K) override { f_.analyzePattern(K); }
  SolveStats factorize(const SparseMatrix& K) override {
    const auto t0 = Clock::now();
    f_.factorize(K);
    K_ = &K;
    SolveStats s;
    s.ok = f_.info() == Eigen::Success;
    s.seconds = since(t0);
    return s;
  }
  SolveStats solve(const Eigen::VectorXd& b, Eigen::VectorXd& x) override {
    const auto t0 = Clock::now();
    x = f_.solve(b);
    SolveStats s;
    s.iterations = 1;
    s.ok = f_.info() == Eigen::Success && x.allFinite();
    s.seconds = since(t0);
    s.residual = rel_residual(*K_, b, x);
    return s;
  }
  std::string name() const override { return name_; }

 private:
  std::string name_;
  Factorization f_;
  const SparseMatrix* K_ = nullptr;
};

using LdltSolver = EigenDirectSolver<Eigen::SimplicialLDLT<SparseMatrix, Eigen::Lower>>;
using SparseLuSolver = EigenDirectSolver<Eigen::SparseLU<SparseMatrix, Eigen::COLAMDOrdering<int>>>;
using UmfpackSolver = EigenDirectSolver<Eigen::UmfPackLU<SparseMatrix>>;

// CHOLMOD (SuiteSparse) LL^T, supernodal or simplicial as CHOLMOD decides.
class CholmodSolver final : public LinearSolver {
 public:
  CholmodSolver() {
    llt_.setMode(Eigen::CholmodAuto);
    llt_.cholmod().print = 0;  // failures are reported through info(), not on stderr
  }
  // Once a matrix proved indefinite the solver stays in LDL^T mode (the next ones will be too).
  void analyze(const SparseMatrix& K) override { llt_.analyzePattern(K); }
  SolveStats factorize(const SparseMatrix& K) override {
    const auto t0 = Clock::now();
    llt_.factorize(K);
    K_ = &K;
    if (llt_.info() != Eigen::Success && !ldlt_mode_) {
      // Not positive definite (geometric stiffness of rattlers): CHOLMOD's LDL^T takes it.
      ldlt_mode_ = true;
      llt_.setMode(Eigen::CholmodLDLt);
      llt_.analyzePattern(K);
      llt_.factorize(K);
    }
    SolveStats s;
    s.ok = llt_.info() == Eigen::Success;
    s.seconds = since(t0);
    return s;
  }
  SolveStats solve(const Eigen::VectorXd& b, Eigen::VectorXd& x) override {
    const auto t0 = Clock::now();
    x = llt_.solve(b);
    SolveStats s;
    s.iterations = 1;
    s.ok = llt_.info() == Eigen::Success && x.allFinite();
    s.seconds = since(t0);
    s.residual = rel_residual(*K_, b, x);
    return s;
  }
  // "cholmod-ldlt" once a supernodal LL^T failed (an indefinite matrix) and the LDL^T fallback took
  // over: it is simplicial (no BLAS), far slower on large matrices (docs/moduli.md, "Cost"). On
  // matrices small enough for CHOLMOD's simplicial path the factorisation is LDL^T already and
  // takes an indefinite matrix without failing, so the name stays "cholmod".
  std::string name() const override { return ldlt_mode_ ? "cholmod-ldlt" : "cholmod"; }

 private:
  Eigen::CholmodDecomposition<SparseMatrix, Eigen::Lower> llt_;
  const SparseMatrix* K_ = nullptr;
  bool ldlt_mode_ = false;
};

// Conjugate gradient preconditioned by the inverse of each particle's diagonal block.
class CgSolver final : public LinearSolver {
 public:
  explicit CgSolver(const SolverSettings& s) : set_(s) {}
  void analyze(const SparseMatrix&) override {}
  SolveStats factorize(const SparseMatrix& K) override {
    const auto t0 = Clock::now();
    K_ = &K;
    const int n = static_cast<int>(K.rows());
    const int bs = set_.block;
    const int nb = n / bs;
    inv_.resize(static_cast<std::size_t>(nb) * bs * bs);
    Eigen::MatrixXd B(bs, bs);
    for (int b = 0; b < nb; ++b) {
      B.setZero();
      for (int c = 0; c < bs; ++c) {
        const int col = b * bs + c;
        for (SparseMatrix::InnerIterator it(K, col); it; ++it) {
          const int row = static_cast<int>(it.row()) - b * bs;
          if (row >= 0 && row < bs) B(row, c) = it.value();
        }
      }
      // The diagonal block is symmetric positive definite thanks to the shift; a pseudo-inverse
      // through the eigen-decomposition keeps it safe when the shift is tiny.
      Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(B);
      const double top = std::max(es.eigenvalues().maxCoeff(), 0.0);
      Eigen::VectorXd d = es.eigenvalues();
      for (int k = 0; k < bs; ++k) d[k] = d[k] > 1e-14 * top && d[k] > 0.0 ? 1.0 / d[k] : 0.0;
      const Eigen::MatrixXd Binv = es.eigenvectors() * d.asDiagonal() * es.eigenvectors().transpose();
      std::copy(Binv.data(), Binv.data() + bs * bs, inv_.begin() + static_cast<std::ptrdiff_t>(b) * bs * bs);
    }
    SolveStats s;
    s.seconds = since(t0);
    return s;
  }
  SolveStats solve(const Eigen::VectorXd& b, Eigen::VectorXd& x) override {
    const auto t0 = Clock::now();
    const SparseMatrix& K = *K_;
    const long long n = K.rows();
    const double tol = set_.tolerance.value_or(1e-10);
    const long long maxit = set_.max_iterations.value_or(std::max<long long>(100, 10 * n));
    if (x.size() != n) x = Eigen::VectorXd::Zero(n);
    r_ = b - K * x;
    const double nb = b.norm();
    SolveStats s;
    if (nb == 0.0) {
      x.setZero();
      s.seconds = since(t0);
      return s;
    }
    precondition(r_, z_);
    p_ = z_;
    double rz = r_.dot(z_);
    long long it = 0;
    for (; it < maxit; ++it) {
      if (r_.norm() <= tol * nb) break;
      q_.noalias() = K * p_;
      const double pq = p_.dot(q_);
      if (!(pq > 0.0)) {
        s.ok = false;
        break;
      }
      const double a = rz / pq;
      x += a * p_;
      r_ -= a * q_;
      precondition(r_, z_);
      const double rz1 = r_.dot(z_);
      p_ = z_ + (rz1 / rz) * p_;
      rz = rz1;
    }
    s.iterations = it;
    s.residual = rel_residual(K, b, x);
    s.ok = s.ok && x.allFinite() && s.residual <= std::max(10.0 * tol, 1e-6);
    s.seconds = since(t0);
    return s;
  }
  std::string name() const override { return "cg"; }

 private:
  void precondition(const Eigen::VectorXd& r, Eigen::VectorXd& z) const {
    const int bs = set_.block;
    const long long nb = r.size() / bs;
    z.resize(r.size());
    for (long long b = 0; b < nb; ++b) {
      Eigen::Map<const Eigen::MatrixXd> M(inv_.data() + b * bs * bs, bs, bs);
      z.segment(b * bs, bs).noalias() = M * r.segment(b * bs, bs);
    }
  }
  SolverSettings set_;
  const SparseMatrix* K_ = nullptr;
  std::vector<double> inv_;
  Eigen::VectorXd r_, z_, p_, q_;
};

// Southwell relaxation exactly as the paper's Sec. V: pick the equation i with the largest
// |residual|, then change only the unknown x_j whose coefficient K_ij has the largest magnitude
// in that equation so that residual i becomes zero; repeat until ||r||_2 <= tol ||b||_2.
// The largest residual is kept in a tournament (max) tree, so one relaxation costs
// O(nnz(column) log n).
class RelaxationSolver final : public LinearSolver {
 public:
  explicit RelaxationSolver(const SolverSettings& s) : set_(s) {}
  void analyze(const SparseMatrix&) override {}
  SolveStats factorize(const SparseMatrix& K) override {
    const auto t0 = Clock::now();
    K_ = &K;
    const int n = static_cast<int>(K.cols());
    best_.assign(n, -1);
    best_val_.assign(n, 0.0);
    diag_.assign(n, 0.0);
    // K is symmetric, so row i's largest coefficient is column i's largest entry.
    for (int c = 0; c < n; ++c) {
      double m = 0.0;
      for (SparseMatrix::InnerIterator it(K, c); it; ++it) {
        if (it.row() == c) diag_[c] = it.value();
        if (std::abs(it.value()) > m) {
          m = std::abs(it.value());
          best_[c] = static_cast<int>(it.row());
          best_val_[c] = it.value();
        }
      }
    }
    SolveStats s;
    s.seconds = since(t0);
    return s;
  }
  SolveStats solve(const Eigen::VectorXd& b, Eigen::VectorXd& x) override {
    const auto t0 = Clock::now();
    const SparseMatrix& K = *K_;
    const int n = static_cast<int>(K.rows());
    const double tol = set_.tolerance.value_or(1e-6);
    const long long maxit = set_.max_iterations.value_or(std::max<long long>(1000, 2000LL * n));
    if (x.size() != n) x = Eigen::VectorXd::Zero(n);
    Eigen::VectorXd r = b - K * x;
    const double nb = b.norm();
    SolveStats s;
    if (nb == 0.0 || n == 0) {
      s.seconds = since(t0);
      return s;
    }
    // Tournament tree: leaves hold |r_i|, internal nodes the index of the larger child.
    int size = 1;
    while (size < n) size <<= 1;
    tree_.assign(2 * size, -1);
    auto better = [&](int a, int b2) {
      if (a < 0) return b2;
      if (b2 < 0) return a;
      return std::abs(r[a]) >= std::abs(r[b2]) ? a : b2;
    };
    for (int i = 0; i < n; ++i) tree_[size + i] = i;
    for (int v = size - 1; v >= 1; --v) tree_[v] = better(tree_[2 * v], tree_[2 * v + 1]);
    auto update = [&](int i) {
      int v = (size + i) >> 1;
      while (v >= 1) {
        tree_[v] = better(tree_[2 * v], tree_[2 * v + 1]);
        v >>= 1;
      }
    };
    double r2 = r.squaredNorm();
    const double goal2 = tol * tol * nb * nb;
    long long it = 0;
    for (; it < maxit; ++it) {
      if ((it & 4095) == 0) r2 = r.squaredNorm();  // refresh against drift of the running sum
      if (r2 <= goal2) break;
      const int i = tree_[1];
      int j = best_[i];  // row i's largest coefficient K_ij (column j)
      if (j < 0 || best_val_[i] == 0.0) break;
      double d = r[i] / best_val_[i];
      // Relaxing through an off-diagonal coefficient can raise the energy 1/2 x.Kx - b.x (then the
      // paper's rule diverges on K with strong within-particle couplings): in that case relax
      // through the diagonal, which always lowers it for a positive definite K.
      if (j != i) {
        const double Kjj = diag_[j];
        if (-r[j] * d + 0.5 * Kjj * d * d >= 0.0 && diag_[i] > 0.0) {
          j = i;
          d = r[i] / diag_[i];
        }
      }
      x[j] += d;
      for (SparseMatrix::InnerIterator e(K, j); e; ++e) {
        const int k = static_cast<int>(e.row());
        const double old = r[k];
        r[k] -= e.value() * d;
        r2 += r[k] * r[k] - old * old;
        update(k);
      }
      if (j != i && best_[i] == j) {  // the row relaxed is i: make it exactly zero against round-off
        r2 -= r[i] * r[i];
        r[i] = 0.0;
        update(i);
      }
    }
    s.iterations = it;
    s.residual = rel_residual(K, b, x);
    s.ok = x.allFinite() && s.residual <= std::max(10.0 * tol, 1e-4);
    s.seconds = since(t0);
    return s;
  }
  std::string name() const override { return "relaxation"; }

 private:
  SolverSettings set_;
  const SparseMatrix* K_ = nullptr;
  std::vector<int> best_;
  std::vector<double> best_val_;
  std::vector<double> diag_;
  std::vector<int> tree_;
};

// LU for the non-symmetric Newton matrix of sliding contacts, its backend chosen when the pattern
// is analysed: UMFPACK (SuiteSparse) from kUmfpackMinRows unknowns on if the BLAS is OpenBLAS,
// Eigen's SparseLU otherwise. Measured per numeric factorisation (triaxial deform, mu = 0.5,
// 1 thread, OpenBLAS):
//   288 DOF (48 spheres):   SparseLU 1.6 ms,  UMFPACK 2.0 ms (workspace set-up dominates)
//   1200 DOF (200 spheres): SparseLU 71 ms,   UMFPACK 46 ms
//   6000 DOF (1000 spheres): SparseLU 1.50 s, UMFPACK 0.42 s (UMFPACK's BLAS-3 fronts)
// UMFPACK's dense fronts go through dgemm: with Debian's reference BLAS, dgemm alone took 78 % of
// a 1000-sphere run, so there SparseLU (its own kernels, BLAS-independent) stays.
class AutoLuSolver final : public LinearSolver {
 public:
  void analyze(const SparseMatrix& K) override {
    const bool umfpack = lu_uses_umfpack(K.rows());
    if (!lu_ || umfpack != umfpack_) lu_ = make_lu_solver(umfpack ? LuBackend::kUmfpack : LuBackend::kSparseLu);
    umfpack_ = umfpack;
    lu_->analyze(K);
  }
  SolveStats factorize(const SparseMatrix& K) override { return lu_->factorize(K); }
  SolveStats solve(const Eigen::VectorXd& b, Eigen::VectorXd& x) override { return lu_->solve(b, x); }
  std::string name() const override { return lu_ ? lu_->name() : "lu"; }

 private:
  std::unique_ptr<LinearSolver> lu_;
  bool umfpack_ = false;
};

}  // namespace

bool optimized_blas() {
  // OpenBLAS exports openblas_get_config; Debian's reference libblas.so.3 does not.
  static const bool yes = dlsym(RTLD_DEFAULT, "openblas_get_config") != nullptr;
  return yes;
}

bool lu_uses_umfpack(long rows) { return rows >= kUmfpackMinRows && optimized_blas(); }

std::unique_ptr<LinearSolver> make_lu_solver(LuBackend backend) {
  switch (backend) {
    case LuBackend::kSparseLu:
      return std::make_unique<SparseLuSolver>("lu-sparselu");
    case LuBackend::kUmfpack:
      return std::make_unique<UmfpackSolver>("lu-umfpack");
    case LuBackend::kAuto:
      break;
  }
  return std::make_unique<AutoLuSolver>();
}

std::unique_ptr<LinearSolver> make_solver(SolverKind kind, const SolverSettings& settings) {
  switch (kind) {
    case SolverKind::kRelaxation:
      return std::make_unique<RelaxationSolver>(settings);
    case SolverKind::kCg:
      return std::make_unique<CgSolver>(settings);
    case SolverKind::kLdlt:
      return std::make_unique<LdltSolver>("ldlt");
    case SolverKind::kCholmod:
      return std::make_unique<CholmodSolver>();
  }
  return std::make_unique<CholmodSolver>();
}

}  // namespace granular::mechanics
