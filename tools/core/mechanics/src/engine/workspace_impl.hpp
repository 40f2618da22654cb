#pragma once
// What a Workspace holds between calls: the scene's constants, the contact network, the pair
// loop, the stiffness assembly, the active set, the linear solvers, the sub-step policy of the
// current sub-step, Newton's scratch vectors and the predictor's memory.
#include <vector>

#include <Eigen/Core>

#include "engine/active_set.hpp"
#include "engine/contact_network.hpp"
#include "engine/linear_solvers.hpp"
#include "engine/pair_loop.hpp"
#include "engine/scene.hpp"
#include "engine/stiffness_assembly.hpp"

namespace granular::mechanics::engine {

template <int D>
struct WorkspaceState {
  Scene<D> scene;
  ContactNetwork<D> net{scene};
  PairLoop<D> loop{scene};
  StiffnessAssembly<D> assembly{scene};
  ActiveSet<D> active;
  LinearSolvers solvers;

  // What the increment driver allows the current sub-step (advance sets them before each one).
  bool allow_relax = false;             // the relaxation fallback may run
  bool newton_after_relaxation = true;  // relaxation first: Newton may finish what FIRE left
  bool long_relaxation = false;         // all relaxation-first rounds, steady or not

  // Newton's vectors (reused between iterations) and the line search's base configuration.
  Eigen::VectorXd dq, y0, tmp;
  Eigen::MatrixXd Y;
  std::vector<Vec<D>> base_x;
  std::vector<Rot<D>> base_rot;
  Mat<D> base_H = Mat<D>::Identity();

  // The last whole increment's imposed strain and each particle's non-affine displacement and
  // rotation in it (the predictor).
  bool motion_valid = false;
  PredictorMemory<D> motion;

  // Statistics of the current advance() call.
  long long solver_iterations = 0;
  double solver_seconds = 0.0;
  long long region_steps = 0;  // FIRE steps that moved a region alone (engine/fire_region.hpp)

  void configure(const State<D>& s, const MechanicsOptions& o) {
    scene.configure(s, o);
    loop.set_pinned_cut(o.pair_slice_cut);
    if (solvers.configure(o, static_cast<long>(s.size()) * scene.ndof, scene.ndof)) net.invalidate();
    // A state changed outside (different size, cell or positions): rebuild everything.
    if (net.valid() && !net.continues(s)) net.invalidate();
  }
};

/// The engine's access to a Workspace's state.
template <int D>
struct WorkspaceAccess {
  static WorkspaceState<D>& state(Workspace<D>& w) { return *w.state_; }
  static const WorkspaceState<D>& state(const Workspace<D>& w) { return *w.state_; }
};

}  // namespace granular::mechanics::engine
