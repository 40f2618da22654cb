#pragma once
// One equilibration call's view of the engine: the workspace's modules, the state it moves, the
// options and the strain control of the sub-step, and the stress control derived from it.
#include "engine/balance.hpp"
#include "engine/stress_control.hpp"
#include "engine/workspace_impl.hpp"

namespace granular::mechanics::engine {

template <int D>
struct Context {
  WorkspaceState<D>& w;
  State<D>& s;
  const MechanicsOptions& o;
  const StrainControl<D>& ctl;  // controlled modes (the imposed part is applied by the caller)
  StressControl<D> stress;

  Context(WorkspaceState<D>& workspace, State<D>& state, const MechanicsOptions& options,
          const StrainControl<D>& control)
      : w(workspace), s(state), o(options), ctl(control), stress(control, options, workspace.scene.frictional) {}

  int modes() const { return stress.modes(); }
  double force_scale() const { return engine::force_scale(w.scene, o, w.loop.mean_fn); }
  /// Max particle residual (force, torque / R) relative to the force scale.
  template <int ND>
  double residual_norm(double fs) const {
    return particle_max<D, ND>(w.loop.g, s.radius, 0, s.size(), true) / fs;
  }
  Eigen::VectorXd stress_residual() const { return stress.residual(w.loop.sigmaV, s.box.volume()); }
  double stress_error(const Eigen::VectorXd& ge) const { return stress.error(ge, w.loop.sigmaV, s.box.volume()); }
  double pressure() const { return w.loop.sigmaV.trace() / (D * s.box.volume()); }
  template <int ND>
  void evaluate(Evaluation mode = Evaluation::kFull) {
    w.loop.keep_history = o.history == TangentialHistory::kPerIncrement;
    w.loop.template evaluate<ND>(s, w.net, mode);
  }
  template <int ND>
  void evaluate_region(const Region& region, Evaluation mode) {
    w.loop.keep_history = o.history == TangentialHistory::kPerIncrement;
    w.loop.template evaluate_region<ND>(s, w.net, region, mode);
  }
};

}  // namespace granular::mechanics::engine
