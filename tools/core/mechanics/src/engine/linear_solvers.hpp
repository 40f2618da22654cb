#pragma once
// The linear solvers of the Newton correction and their symbolic analyses: the chosen solver for
// a symmetric K, an LU for the non-symmetric K of sliding contacts, each analysed again only when
// K's pattern changed.
#include <memory>

#include "granular/mechanics/solvers.hpp"

namespace granular::mechanics::engine {

class LinearSolvers {
 public:
  /// Make the chosen solver for `dofs` unknowns of `block` per particle; true if it is new (the
  /// neighbour list must then be rebuilt with it).
  bool configure(const MechanicsOptions& o, long dofs, int block) {
    if (solver_ && kind_ == o.solver && dofs_ == dofs) return false;
    dofs_ = dofs;
    SolverSettings ss;
    ss.tolerance = o.solver_tolerance;
    ss.max_iterations = o.solver_max_iterations;
    ss.block = block;
    solver_ = make_solver(o.solver, ss);
    kind_ = o.solver;
    analyzed_for_ = -1;
    return true;
  }
  /// The solver for K (LU if nonsymmetric), analysed for K's pattern `pattern_generation`.
  LinearSolver& prepare(const SparseMatrix& K, bool nonsymmetric, long pattern_generation) {
    if (nonsymmetric) {
      if (!lu_) lu_ = make_lu_solver();
      if (lu_analyzed_for_ != pattern_generation) {
        lu_->analyze(K);
        lu_analyzed_for_ = pattern_generation;
      }
      return *lu_;
    }
    if (analyzed_for_ != pattern_generation) {
      solver_->analyze(K);
      analyzed_for_ = pattern_generation;
    }
    return *solver_;
  }
  /// An iterative solver (relaxation, CG): a solve that ran out of budget may still be usable.
  bool iterative(const LinearSolver& ls) const {
    return &ls == solver_.get() && (kind_ == SolverKind::kRelaxation || kind_ == SolverKind::kCg);
  }

 private:
  std::unique_ptr<LinearSolver> solver_;
  SolverKind kind_ = SolverKind::kCholmod;
  long dofs_ = -1;
  long analyzed_for_ = -1;
  std::unique_ptr<LinearSolver> lu_;
  long lu_analyzed_for_ = -1;
};

}  // namespace granular::mechanics::engine
