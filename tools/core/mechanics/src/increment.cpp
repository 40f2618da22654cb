// The increment driver and the engine's public entry points (quasistatic.hpp): advance imposes a
// strain increment in sub-steps (halving a failing one, keeping a near miss that halving cannot
// cure), starts it from the predictor where it repeats the last one, and hands each sub-step to
// engine::equilibrate; the relaxations, refresh_contacts and stiffness_matrix call the modules
// directly. See docs/architecture.md for how the modules fit together.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <iterator>
#include <limits>
#include <stdexcept>
#include <string>

#include "engine/fire.hpp"
#include "engine/kinematics.hpp"
#include "engine/substep.hpp"
#include "engine/workspace_impl.hpp"
#include "granular/mechanics/quasistatic.hpp"
#include "granular/mechanics/solvers.hpp"

namespace granular::mechanics {
namespace {
using Clock = std::chrono::steady_clock;
double since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

template <int D>
engine::WorkspaceState<D>& state_of(Workspace<D>& w) {
  return engine::WorkspaceAccess<D>::state(w);
}

template <int D>
void check_control(const StrainControl<D>& control) {
  for (const auto& c : control.controlled) {
    engine::check_upper<D>(c.mode, "controlled strain mode");
    if (!c.weight.allFinite() || !std::isfinite(c.target)) throw std::invalid_argument("stress target not finite");
  }
}
}  // namespace

template <int D>
Workspace<D>::Workspace() : state_(std::make_unique<engine::WorkspaceState<D>>()) {}
template <int D>
Workspace<D>::~Workspace() = default;
template <int D>
Workspace<D>::Workspace(Workspace&&) noexcept = default;
template <int D>
Workspace<D>& Workspace<D>::operator=(Workspace&&) noexcept = default;

template <int D>
PredictorMemory<D> Workspace<D>::predictor_memory() const {
  if (!state_->motion_valid) return {};
  return state_->motion;
}

template <int D>
void Workspace<D>::set_predictor_memory(const PredictorMemory<D>& m, const State<D>& ended_at) {
  auto& w = *state_;
  w.motion_valid = !m.u.empty() && static_cast<int>(m.u.size()) == ended_at.size();
  if (!w.motion_valid) return;
  w.motion = m;
  // What advance compares with the state to know it continues from where the increment ended.
  // (A fresh workspace has no list, so configure() does not read this for anything else.)
  w.net.remember(ended_at);
}

template class Workspace<2>;
template class Workspace<3>;

template <int D>
IncrementResult<D> advance(State<D>& state, const StrainControl<D>& control, const MechanicsOptions& options,
                           Workspace<D>& workspace) {
  const auto t0 = Clock::now();
  engine::check_upper<D>(control.imposed, "imposed strain increment");
  check_control(control);
  if (options.mu < 0.0 || std::isnan(options.mu)) throw std::invalid_argument("friction mu must be >= 0");
  auto& w = state_of(workspace);
  const int n = state.size();
  w.configure(state, options);
  if (w.scene.frictional && static_cast<int>(state.rotation.size()) != n) state.rotation.assign(n, Rot<D>::Zero());
  w.solver_iterations = 0;
  w.solver_seconds = 0.0;
  w.region_steps = 0;

  IncrementResult<D> r;
  const auto keys0 = engine::contact_keys(state);
  const Mat<D> H0 = state.box.edges();
  double done = 0.0;
  double frac = std::clamp(workspace.substep_fraction, 1.0 / 1024.0, 1.0);
  int cuts = 0;
  double miss_first = std::numeric_limits<double>::infinity();  // the first failed sub-step's miss
  double frac_first = 1.0;                                      // ... and its size
  double kept_residual = 0.0, kept_stress_error = 0.0;
  std::string kept_message;
  bool last_kept = false;
  engine::SubResult last;
  State<D> saved;
  const bool zero_imposed = control.imposed.isZero(0.0);
  // The predictor (MechanicsOptions::predictor): the first sub-step of a relaxation-first
  // increment starts from the affine increment plus a share of the last increment's non-affine
  // motion, if this increment repeats that one's imposed strain from where it ended (a state
  // changed outside, a renumbering or a fresh workspace has no memory: the affine start). Newton-
  // first increments keep the affine start: it is not measured there, and in 2D frictionless shear
  // it moved where the rotated copy's path parts (DeformPhysics.RigidRotationChangesNoInvariant).
  const double predict = !options.relaxation_first ? 0.0 : options.predictor;
  // (The last positions are where the recorded increment ended, with the memory's size: equal
  // positions mean the same particles.)
  // An increment of another size along the same path (deform's adaptive increments) predicts the
  // last one's motion in proportion: c dE_last (c = 1 exactly when it repeats it).
  double proportion = 0.0;
  if (predict > 0.0 && w.motion_valid && !zero_imposed) {
    if (w.motion.imposed == control.imposed) {
      proportion = 1.0;
    } else {
      const double c = (control.imposed.array() * w.motion.imposed.array()).sum() / w.motion.imposed.squaredNorm();
      if (c > 0.0 && std::isfinite(c) &&
          (control.imposed - c * w.motion.imposed).norm() <= 1e-12 * control.imposed.norm())
        proportion = c;
    }
  }
  const bool predicted = proportion > 0.0 && w.net.continues(state);
  const double predicted_share = predict * proportion;
  const std::vector<Vec<D>> x0 = predict > 0.0 ? state.position : std::vector<Vec<D>>();    // to measure this
  const std::vector<Rot<D>> rot0 = predict > 0.0 ? state.rotation : std::vector<Rot<D>>();  // one's motion
  while (done < 1.0 - 1e-12) {
    const double f = zero_imposed ? 1.0 : std::min(frac, 1.0 - done);
    saved.box = state.box;
    saved.position = state.position;
    saved.rotation = state.rotation;
    saved.contacts = state.contacts;
    saved.radius = state.radius;
    // Impose the mean deformation on the cell and affinely on every particle (and the mean spin).
    // Sub-steps compose exactly to the increment: the one from `done` to `done + f` is
    // (I + (done + f) dE)(I + done dE)^-1 - I = f dE (I + done dE)^-1.
    const Mat<D> dE = f * control.imposed;
    if (!zero_imposed) {
      state.box.deform(dE);
      for (auto& x : state.position) x = Box<D>::affine(dE, x);
      if (w.scene.frictional) {
        const Rot<D> spin = engine::spin_of<D>(dE);
        for (auto& t : state.rotation) t += spin;
      }
    }
    if (predicted && done == 0.0 && f == 1.0 && cuts == 0) {
      for (int i = 0; i < n; ++i) state.position[i] += predicted_share * w.motion.u[i];
      if (w.scene.frictional && static_cast<int>(w.motion.rot.size()) == n)
        for (int i = 0; i < n; ++i) state.rotation[i] += predicted_share * w.motion.rot[i];
    }
    // The tangential references are the contact geometry BEFORE the imposed strain: the affine
    // motion is part of the relative displacement a frictional contact must feel.
    w.net.ensure_list(state);
    w.net.load_refs(state, &saved);
    // The relaxation fallback only once halving has not helped: a step that is merely too large
    // is better cut (it stays on the quasi-static path), an instability is not cured by cutting.
    // A step that imposes no strain (pure stress control) cannot be cut: it may relax at once.
    // Frictionless sub-steps only with `relax_frictionless` (deform sets it): frictionless shear has
    // plastic instabilities too (48-sphere simple shear: seeds 1 and 2 stopped at 3.0 % and 1.1 %
    // without it; both reach 4 % with it). Off by default so that the compaction, which halves its
    // way through, keeps its packings.
    w.allow_relax =
        zero_imposed || ((w.scene.frictional || options.relax_frictionless) && cuts >= options.relaxation_after_cuts);
    w.newton_after_relaxation =
        zero_imposed || (cuts >= options.relaxation_first_newton_after_cuts &&
                         static_cast<long>(n) * w.scene.ndof <= options.relaxation_first_newton_max_unknowns);
    // After two halvings the relaxation gets all its rounds, steady or not: what the halvings did
    // not cure may be a rearrangement that needs time to run its course (1000 spheres at 7.8 %,
    // 1e-4: ~200 restarts per round at residual 2e-4..3e-4 on normally loaded spheres).
    w.long_relaxation = cuts == 2;
    last = engine::equilibrate<D>(w, state, options, control);
    r.iterations += last.iterations;
    r.relaxation_steps += last.relaxation_steps;
    ++r.substeps;
    const double miss = std::max(last.residual / options.tolerance, last.stress_error / options.stress_tolerance);
    // Keep a relaxed near miss that halving did not bring closer (MechanicsOptions::
    // relaxation_accept_factor): the next sub-step goes on from it, the increment is unconverged.
    // "Not closer": two halvings (a quarter of the sub-step) did not cut the miss by 4, as they
    // would a miss that scales with the step.
    if (!last.converged && !std::isfinite(miss_first)) {
      miss_first = miss;
      frac_first = f;
    }
    const bool keep = !last.converged && options.relaxation_first && !zero_imposed && cuts >= 2 &&
                      (w.newton_after_relaxation ||
                       static_cast<long>(n) * w.scene.ndof > options.relaxation_first_newton_max_unknowns) &&
                      miss <= options.relaxation_accept_factor && miss > 0.25 * miss_first && std::isfinite(miss);
    last_kept = keep;
    if (last.converged || keep) {
      w.net.store_contacts(state);
      done += f;
      if (keep) {
        ++r.kept;
        frac = frac_first;  // cutting did not help: go on at the sub-step size before the cuts
        kept_residual = std::max(kept_residual, last.residual);
        kept_stress_error = std::max(kept_stress_error, last.stress_error);
        kept_message = "sub-step kept unconverged (cutting did not help): " + last.message;
      } else if (last.iterations <= options.max_iterations / 4) {
        frac = std::min(1.0, 2.0 * frac);
      }
    } else {
      // Back to the last converged sub-step, cut the increment.
      state.box = saved.box;
      state.position = saved.position;
      state.rotation = saved.rotation;
      state.contacts = saved.contacts;
      w.net.invalidate();
      ++cuts;
      frac = std::max(f * 0.5, 1e-12);
      if (cuts > options.max_cuts || zero_imposed) break;
    }
  }
  workspace.substep_fraction = frac;
  w.net.wrap(state);
  w.net.remember(state);

  r.converged = last.converged && r.kept == 0 && done >= 1.0 - 1e-12;
  r.fraction_done = std::min(1.0, done);
  // A kept sub-step's miss is the increment's: the rows record the worst residual, not the last.
  r.residual = std::max(last.residual, kept_residual);
  r.stress_error = std::max(last.stress_error, kept_stress_error);
  r.force_scale = last.force_scale;
  r.cuts = cuts;
  r.message = r.converged ? std::string() : (last.converged || last_kept) ? kept_message : last.message;
  r.solver_iterations = w.solver_iterations;
  r.solver_seconds = w.solver_seconds;
  r.region_steps = w.region_steps;
  r.contacts = static_cast<int>(state.contacts.size());
  const auto keys1 = engine::contact_keys(state);
  std::vector<std::uint64_t> diff;
  std::set_difference(keys1.begin(), keys1.end(), keys0.begin(), keys0.end(), std::back_inserter(diff));
  r.contacts_made = static_cast<int>(diff.size());
  diff.clear();
  std::set_difference(keys0.begin(), keys0.end(), keys1.begin(), keys1.end(), std::back_inserter(diff));
  r.contacts_broken = static_cast<int>(diff.size());
  // Applied strain: F = H1^T H0^{-T} = I + applied.
  r.applied = state.box.edges().transpose() * H0.transpose().inverse() - Mat<D>::Identity();
  // Record this increment's non-affine motion (beyond the applied strain, imposed and controlled)
  // for the next one's predictor: only a whole increment, converged without cuts.
  w.motion_valid = predict > 0.0 && r.converged && cuts == 0 && r.kept == 0 && !zero_imposed;
  if (w.motion_valid) {
    w.motion.imposed = control.imposed;
    const Mat<D> F = Mat<D>::Identity() + r.applied;
    w.motion.u.resize(n);
    for (int i = 0; i < n; ++i) w.motion.u[i] = state.box.minimum_image(state.position[i] - F * x0[i]);
    w.motion.rot.clear();
    if (w.scene.frictional && static_cast<int>(rot0.size()) == n) {
      const Rot<D> spin = engine::spin_of<D>(r.applied);
      w.motion.rot.resize(n);
      for (int i = 0; i < n; ++i) w.motion.rot[i] = state.rotation[i] - rot0[i] - spin;
    }
  }
  r.seconds = since(t0);
  return r;
}

template <int D>
RelaxResult relax_under_control(State<D>& state, const StrainControl<D>& control, const MechanicsOptions& options,
                                Workspace<D>& workspace, double tolerance, long long max_steps, double unloaded_below) {
  if (options.mu != 0.0)
    throw std::invalid_argument("relax_fixed_cell / relax_under_control are frictionless (mu = 0)");
  if (!control.imposed.isZero(0.0))
    throw std::invalid_argument("relax_under_control: no imposed strain (stress targets only)");
  check_control(control);
  auto& w = state_of(workspace);
  w.configure(state, options);
  w.net.ensure_list(state);
  w.net.load_refs(state);
  engine::Context<D> ctx(w, state, options, control);
  // Mass floor 0.25 (x mean diagonal): k / m < ~8 for a particle that gains its first contact. It
  // cut the FIRE steps of a 100-sphere compaction 16x (165 466 -> 9 873); with the fallback's 1e-2
  // the velocities were reset every 11 steps and FIRE never gathered speed.
  engine::FireParams p;
  p.max_steps = max_steps;
  p.handoff = tolerance;
  p.unloaded_below = unloaded_below;
  p.mass_floor = 0.25;
  const engine::FireOutcome f = engine::fire_relax<D, D>(ctx, p);
  RelaxResult r;
  r.steps = f.steps;
  ctx.template evaluate<D>();
  w.net.accept();
  r.unloaded = f.unloaded;
  r.residual = ctx.template residual_norm<D>(ctx.force_scale());
  r.stress_error = ctx.stress_error(ctx.stress_residual());
  r.balanced = r.residual <= tolerance && r.stress_error <= tolerance;
  r.pressure = ctx.pressure();
  w.net.store_contacts(state);
  w.net.wrap(state);
  w.net.remember(state);
  w.motion_valid = false;  // the particles moved since the last increment: nothing for advance to repeat
  return r;
}

template <int D>
RelaxResult relax_fixed_cell(State<D>& state, const MechanicsOptions& options, Workspace<D>& workspace,
                             double tolerance, long long max_steps, double unloaded_below) {
  return relax_under_control(state, StrainControl<D>::fixed(), options, workspace, tolerance, max_steps,
                             unloaded_below);
}

template <int D>
void refresh_contacts(State<D>& state, const MechanicsOptions& options, Workspace<D>& workspace) {
  auto& w = state_of(workspace);
  w.configure(state, options);
  if (w.scene.frictional && static_cast<int>(state.rotation.size()) != state.size())
    state.rotation.assign(state.size(), Rot<D>::Zero());
  w.net.ensure_list(state);
  w.net.load_refs(state);
  if (w.scene.frictional) w.loop.template evaluate<D + kRotDofs<D>>(state, w.net);
  else w.loop.template evaluate<D>(state, w.net);
  w.net.accept();
  w.net.store_contacts(state);
  w.net.remember(state);
}

template <int D>
SparseMatrix stiffness_matrix(State<D>& state, const MechanicsOptions& options, Workspace<D>& workspace,
                              Eigen::VectorXd* g, const State<D>* reference) {
  auto& w = state_of(workspace);
  w.configure(state, options);
  if (w.scene.frictional && static_cast<int>(state.rotation.size()) != state.size())
    state.rotation.assign(state.size(), Rot<D>::Zero());
  w.net.ensure_list(state);
  if (reference) {
    if (reference->size() != state.size())
      throw std::invalid_argument("stiffness_matrix: reference has other particles");
    State<D> r = *reference;
    if (w.scene.frictional && static_cast<int>(r.rotation.size()) != r.size())
      r.rotation.assign(r.size(), Rot<D>::Zero());
    const auto contacts = state.contacts;
    state.contacts = r.contacts;  // the pairs whose history is loaded
    w.net.load_refs(state, &r);
    state.contacts = contacts;
  } else {
    w.net.load_refs(state);
  }
  Eigen::MatrixXd Kee;
  const StrainControl<D> none;
  const engine::AssemblyChoice choice{0.0, options.geometric_stiffness, false};
  if (w.scene.frictional) {
    w.loop.template evaluate<D + kRotDofs<D>>(state, w.net);
    w.assembly.template assemble<D + kRotDofs<D>>(state, w.net, w.active, none, Kee, choice);
  } else {
    w.loop.template evaluate<D>(state, w.net);
    w.assembly.template assemble<D>(state, w.net, w.active, none, Kee, choice);
  }
  if (g) *g = w.loop.g;
  w.net.invalidate();  // the caller may change the state freely afterwards
  return w.assembly.K();
}

template SparseMatrix stiffness_matrix(State<2>&, const MechanicsOptions&, Workspace<2>&, Eigen::VectorXd*,
                                       const State<2>*);
template SparseMatrix stiffness_matrix(State<3>&, const MechanicsOptions&, Workspace<3>&, Eigen::VectorXd*,
                                       const State<3>*);
template IncrementResult<2> advance(State<2>&, const StrainControl<2>&, const MechanicsOptions&, Workspace<2>&);
template IncrementResult<3> advance(State<3>&, const StrainControl<3>&, const MechanicsOptions&, Workspace<3>&);
template RelaxResult relax_fixed_cell(State<2>&, const MechanicsOptions&, Workspace<2>&, double, long long, double);
template RelaxResult relax_fixed_cell(State<3>&, const MechanicsOptions&, Workspace<3>&, double, long long, double);
template RelaxResult relax_under_control(State<2>&, const StrainControl<2>&, const MechanicsOptions&, Workspace<2>&,
                                         double, long long, double);
template RelaxResult relax_under_control(State<3>&, const StrainControl<3>&, const MechanicsOptions&, Workspace<3>&,
                                         double, long long, double);
template void refresh_contacts(State<2>&, const MechanicsOptions&, Workspace<2>&);
template void refresh_contacts(State<3>&, const MechanicsOptions&, Workspace<3>&);

}  // namespace granular::mechanics
