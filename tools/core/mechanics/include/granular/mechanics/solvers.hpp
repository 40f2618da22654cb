#pragma once
// Linear solvers for the symmetric (positive semi-definite + diagonal shift) stiffness matrix K,
// behind one interface. K is stored FULL (both triangles) in an Eigen column-major sparse matrix
// whose pattern stays fixed between neighbour-list rebuilds, so symbolic analysis (orderings,
// elimination trees, supernodes) is redone only when `analyze` is called with a new pattern.
#include <Eigen/Sparse>
#include <memory>
#include <optional>
#include <string>

#include "granular/mechanics/quasistatic.hpp"

namespace granular::mechanics {

using SparseMatrix = Eigen::SparseMatrix<double, Eigen::ColMajor, int>;

/// What one solve cost and achieved.
struct SolveStats {
  long long iterations = 0;  // iterations (1 for a direct solve)
  double seconds = 0.0;      // wall time, including factorisation when it happened in this call
  double residual = 0.0;     // final ||K x - b|| / ||b|| (0 if b = 0)
  bool ok = true;            // false if the solver failed (breakdown, not positive definite...)
};

/// One linear solver. Call analyze() when the pattern changes, factorize() when the values change,
/// then solve() any number of right-hand sides.
class LinearSolver {
 public:
  virtual ~LinearSolver() = default;
  /// Symbolic phase for the pattern of K (values ignored).
  virtual void analyze(const SparseMatrix& K) = 0;
  /// Numeric phase (direct solvers factor; iterative ones build their preconditioner).
  virtual SolveStats factorize(const SparseMatrix& K) = 0;
  /// Solve K x = b (x is the initial guess on entry for iterative solvers).
  virtual SolveStats solve(const Eigen::VectorXd& b, Eigen::VectorXd& x) = 0;
  /// Name as in kSolverNames.
  virtual std::string name() const = 0;
};

/// Settings shared by the solvers.
struct SolverSettings {
  std::optional<double> tolerance;          // relative residual of iterative solvers (default: the solver's)
  std::optional<long long> max_iterations;  // default: a multiple of the system size
  int block = 3;                            // block size of the block-Jacobi preconditioner (DOFs per particle)
};

/// A solver of the given kind.
std::unique_ptr<LinearSolver> make_solver(SolverKind kind, const SolverSettings& settings);
/// Sparse LU for a non-symmetric K (the consistent tangent of sliding contacts): UMFPACK when
/// lu_uses_umfpack(rows), Eigen's SparseLU otherwise (solvers.cpp has the measured cross-over).
enum class LuBackend { kAuto, kSparseLu, kUmfpack };
std::unique_ptr<LinearSolver> make_lu_solver(LuBackend backend = LuBackend::kAuto);
/// Unknowns from which UMFPACK beats SparseLU (with an optimised BLAS).
inline constexpr long kUmfpackMinRows = 600;
/// True if the BLAS in this process is OpenBLAS (not Debian's reference implementation).
bool optimized_blas();
/// The backend make_lu_solver picks for a system of `rows` unknowns.
bool lu_uses_umfpack(long rows);

/// The grand stiffness matrix K of a state as the engine assembles it (elastic part, plus the
/// geometric part if options.geometric_stiffness, no diagonal shift), over D (frictionless) or
/// D + rotations DOFs per particle, and the out-of-balance generalised forces g (K dq = g is the
/// Newton correction). For tests and benchmarks.
/// `reference` (optional): the state the tangential history belongs to (its contacts, branch
/// vectors and rotations; same particles), as at the start of an increment; by default the history
/// starts at `state` itself (Delta = 0). Finite differences of g over `state` with a fixed
/// `reference` are the Jacobian the engine's K must equal.
template <int D>
SparseMatrix stiffness_matrix(State<D>& state, const MechanicsOptions& options, Workspace<D>& workspace,
                              Eigen::VectorXd* out_of_balance = nullptr, const State<D>* reference = nullptr);

}  // namespace granular::mechanics
