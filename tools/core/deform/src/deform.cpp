// The deform run: increments of control strain, each equilibrated by the engine (deform.hpp).
#include "granular/deform/deform.hpp"

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <sstream>
#include <stdexcept>
#include <utility>
#include <vector>

#include "consolidation.hpp"
#include "granular/name_table.hpp"
#include "granular/paper_pressure.hpp"
#include "granular/spatial_order.hpp"

namespace granular::deform {
namespace {

using Clock = std::chrono::steady_clock;

std::string fmt(double v) {
  std::ostringstream os;
  os << v;
  return os.str();
}

template <int D>
Row<D> make_row(const State<D>& s, const Cursor<D>& c, const mechanics::IncrementResult<D>& ir,
                const mechanics::MechanicsOptions& mech) {
  Row<D> r;
  r.step = c.step;
  r.time = c.time;
  r.strain = c.strain;
  r.measures = mechanics::measure(s, mech);
  r.volumetric_strain = std::log(s.box.volume() / c.volume0);
  r.iterations = ir.iterations;
  r.solver_iterations = ir.solver_iterations;
  r.residual = ir.residual;
  r.stress_error = ir.stress_error;
  r.force_scale = ir.force_scale;
  r.converged = ir.converged;
  r.cuts = ir.cuts;
  r.substeps = ir.substeps;
  r.relaxation_steps = ir.relaxation_steps;
  r.seconds = ir.seconds;
  r.solver_seconds = ir.solver_seconds;
  r.message = ir.message;
  return r;
}

}  // namespace

std::string_view to_string(Mode m) { return name_in(kModeNames, m); }
std::optional<Mode> mode_from_string(std::string_view name) { return value_in(kModeNames, name); }
double default_pressure(int dim) { return paper_pressure(dim); }
double default_stress_tolerance(double tolerance) { return std::max(1e-6, 0.1 * tolerance); }

std::string_view to_string(Accuracy a) { return name_in(kAccuracyNames, a); }
std::optional<Accuracy> accuracy_from_string(std::string_view name) { return value_in(kAccuracyNames, name); }

void DeformOptions::apply(Accuracy a) {
  const AccuracyPreset p = accuracy_preset(a);
  increment = p.increment;
  mechanics.tolerance = p.tolerance;
  adaptive.reset();
  if (p.increment_tolerance > 0.0) {
    adaptive = IncrementControl{};
    adaptive->tolerance = p.increment_tolerance;
    adaptive->first_increment = p.increment;
  }
  accuracy = a;
}

DeformOptions::DeformOptions() {
  // The engine's numerics as deform uses them by default (docs/deform.md, "Defaults").
  mechanics.tolerance = 1e-6;
  mechanics.solver = mechanics::SolverKind::kCholmod;
  // Jammed inputs: the soft modes of a near-isostatic packing are as stiff as f_n / r, so without
  // the geometric stiffness Newton converges only linearly (measured: ~0.93 per iteration).
  mechanics.geometric_stiffness = true;
  // Frictionless shear meets plastic instabilities as the frictional one does: relax across them
  // (engine/fire.hpp) once halving has not helped.
  mechanics.relax_frictionless = true;
  // ... and converge rattlers' zero-force contacts in one step (engine/active_set.hpp).
  mechanics.touch_release = true;
  // ... and make heavier the spheres whose overshoot resets FIRE (engine/fire.cpp):
  // 1.5x (1000 spheres) to 2.7x (10^4) fewer FIRE steps in triaxial tests at the default mass floor.
  mechanics.relaxation_heavy_share = 0.05;
  // ... and start each relaxation-first increment from the affine motion plus half the last one's
  // non-affine motion (increment.cpp, MechanicsOptions::predictor).
  mechanics.predictor = 0.5;
  // ... and relax the tail of each relaxation by regions once few particles are out of balance
  // (engine/fire_region.hpp): 19 % fewer instructions over two 10^4-sphere increments, 3 % over a
  // 1000-sphere test to 2 % (docs/engine.md, "FIRE").
  mechanics.relaxation_region_share = 0.25;
}

mechanics::MechanicsOptions DeformOptions::engine_options(int dim) const {
  mechanics::MechanicsOptions mech = mechanics;
  mech.stress_tolerance = stress_tolerance_used();
  mech.reference_pressure = pressure_for(dim);
  mech.relaxation_first = relaxes_first(equilibrate, mech.mu);
  return mech;
}

void DeformOptions::validate() const {
  auto bad = [](const std::string& opt, double v, const std::string& why) {
    throw std::invalid_argument(opt + " " + fmt(v) + ": " + why);
  };
  if (!(std::isfinite(strain) && strain > 0.0)) bad("--strain", strain, "must be a positive finite strain");
  if (strain > 5.0) bad("--strain", strain, "must be at most 5");
  if (!(std::isfinite(increment) && increment > 0.0)) bad("--increment", increment, "must be positive");
  if (increment > 0.05) bad("--increment", increment, "must be at most 0.05 (quasi-static increments are small)");
  if (pressure && !(std::isfinite(*pressure) && *pressure > 0.0)) bad("--pressure", *pressure, "must be positive");
  if (pressure && *pressure > 0.1) bad("--pressure", *pressure, "must be at most 0.1 (overlaps ~ P R / k_n)");
  if (!(mechanics.mu >= 0.0)) bad("--mu", mechanics.mu, "must be >= 0 (inf: no sliding)");
  if (mechanics.law == mechanics::LawKind::kPower && !(mechanics.lambda >= 0.0 && mechanics.lambda <= 1.0))
    bad("--lambda", mechanics.lambda, "must be in [0, 1]");
  if (!(std::isfinite(mechanics.tolerance) && mechanics.tolerance > 0.0 && mechanics.tolerance < 1.0))
    bad("--tolerance", mechanics.tolerance, "must be in (0, 1)");
  if (stress_tolerance && !(std::isfinite(*stress_tolerance) && *stress_tolerance > 0.0 && *stress_tolerance < 1.0))
    bad("--stress-tolerance", *stress_tolerance, "must be in (0, 1)");
  if (!(mechanics.predictor >= 0.0 && mechanics.predictor <= 1.0))
    bad("--predictor", mechanics.predictor, "must be in [0, 1]");
  if (snapshot_every < 1) bad("--snapshot-every", snapshot_every, "must be >= 1");
  if (snapshot_strain && !(std::isfinite(*snapshot_strain) && *snapshot_strain > 0.0))
    bad("--snapshot-strain", *snapshot_strain, "must be a positive strain");
  if (adaptive) adaptive->validate();
  if (max_stalled < 1) bad("max_stalled", max_stalled, "must be >= 1");
  if (!(consolidation_factor > 1.0)) bad("consolidation_factor", consolidation_factor, "must be > 1");
}

template <int D>
mechanics::StrainControl<D> hydrostatic_control(double P) {
  mechanics::StrainControl<D> c;
  for (int a = 0; a < D; ++a) {
    Mat<D> m = Mat<D>::Zero();
    m(a, a) = 1.0;
    c.controlled.push_back({m, m, P});
  }
  for (int a = 0; a < D; ++a)
    for (int b = a + 1; b < D; ++b) {
      Mat<D> m = Mat<D>::Zero(), w = Mat<D>::Zero();
      m(a, b) = 1.0;  // upper-triangular shear of the cell
      w(a, b) = w(b, a) = 0.5;
      c.controlled.push_back({m, w, 0.0});
    }
  return c;
}

template <int D>
mechanics::StrainControl<D> control_for(Mode mode, double d, double P) {
  using SC = mechanics::StrainControl<D>;
  if (d == 0.0) return hydrostatic_control<D>(P);
  switch (mode) {
    case Mode::kSimpleShear:
      return SC::simple_shear(d, P);
    case Mode::kTriaxial:
      return SC::triaxial(-d, P);
    case Mode::kTriaxialMeanPressure:
      return SC::triaxial_mean_pressure(-d, P);
  }
  throw std::invalid_argument("unknown mode");
}

template <int D>
DeformResult<D> run_deform(const DeformOptions& o, State<D>& user_state, const Observer<D>& observer,
                           const Cursor<D>* resume) {
  o.validate();
  // The engine works on a copy in space-filling order (spatial_order.hpp: memory locality at
  // large N), renewed from the caller's numbering at every snapshot, where the workspace is
  // rebuilt anyway: a run resumed from a snapshot renumbers exactly as the uninterrupted run did.
  WorkingOrder<D> order(o.mechanics.spatial_order_from);
  State<D> state = order.enter(user_state);
  const auto t0 = Clock::now();
  const double P = o.pressure_for(D);
  const mechanics::MechanicsOptions mech = o.engine_options(D);

  DeformResult<D> res;
  Cursor<D> cur;
  // A fresh workspace (the engine rebuilds everything from the state) with the sub-step memory.
  auto fresh_workspace = [&](mechanics::Workspace<D>& ws) {
    ws = mechanics::Workspace<D>();
    ws.substep_fraction = cur.substep_fraction;
    mechanics::PredictorMemory<D> pm = cur.predictor;
    pm.u = order.enter_values(pm.u);
    pm.rot = order.enter_values(pm.rot);
    ws.set_predictor_memory(pm, state);
  };
  mechanics::Workspace<D> ws;
  auto emit = [&](const mechanics::IncrementResult<D>& ir, double increment, double estimate, int rejected) {
    Row<D> row = make_row(state, cur, ir, mech);
    row.increment = increment;
    row.error_estimate = estimate;
    row.rejected = rejected;
    res.iterations += ir.iterations;
    res.solver_iterations += ir.solver_iterations;
    res.solver_seconds += ir.solver_seconds;
    if (observer.increment) observer.increment(row);
    res.rows.push_back(std::move(row));
  };
  auto snapshot = [&](SnapshotKind kind) {
    cur.substep_fraction = ws.substep_fraction;
    cur.predictor = ws.predictor_memory();
    cur.predictor.u = order.leave_values(cur.predictor.u);
    cur.predictor.rot = order.leave_values(cur.predictor.rot);
    user_state = order.leave(state);
    if (observer.snapshot) observer.snapshot(user_state, cur, kind);
    state = order.enter(user_state);
    fresh_workspace(ws);
  };

  if (resume) {
    cur = *resume;
    fresh_workspace(ws);
  } else {
    // The input must be a packing that carries (about) its confining pressure: deform does not
    // compact (an unjammed input has no stiffness to hold the pressure with).
    const auto m0 = mechanics::measure(state, mech);
    if (!(m0.pressure >= o.min_input_pressure * P))
      throw InputStateError("the packing carries p = " + fmt(m0.pressure) + ", not the confining pressure P = " +
                            fmt(P) + " (not jammed at P: compact it at this pressure first)");
    // Initial equilibrium under the hydrostatic stress P I (every normal stress P, shear stresses 0,
    // the cell free to change shape): row 0 and the first snapshot (consolidation.hpp).
    const Consolidation<D> c = consolidate_to_pressure<D>(state, m0.pressure, P, o, mech, ws);
    const auto& ir = c.result;
    res.consolidated = c.hydrostatic;
    res.consolidation_message = c.message;
    cur = Cursor<D>{};
    cur.consolidated = res.consolidated;
    cur.volume0 = state.box.volume();
    cur.substep_fraction = 1.0;
    if (!ir.converged) ++cur.nonconverged;
    emit(ir, 0.0, 0.0, 0);
    if (!ir.converged && o.strict) {
      res.failed = true;
      res.message = "initial equilibrium at p = " + fmt(P) + " did not converge: " + ir.message;
    }
    ws.substep_fraction = 1.0;
    snapshot(res.failed ? SnapshotKind::kFinal : SnapshotKind::kInitial);
  }

  const double S = o.strain;
  const double eps = 1e-12 * S;
  // The next stop: the end, or the next multiple of snapshot_strain (a snapshot lands on it).
  auto next_stop = [&] {
    if (!o.snapshot_strain) return S;
    const double k = std::floor(cur.time / *o.snapshot_strain + 1e-9) + 1.0;
    return std::min(S, k * *o.snapshot_strain);
  };
  const IncrementControl* ctl = o.adaptive ? &*o.adaptive : nullptr;
  if (ctl && !(cur.next_increment > 0.0)) cur.next_increment = ctl->first_increment;
  State<D> before;
  int rejected = 0;  // tries of the coming increment undone
  while (!res.failed && cur.time < S - eps) {
    const double stop = next_stop();
    const double h = ctl ? cur.next_increment : o.increment;
    // Fixed increments keep their size unless a stop falls inside one (the same bits as always).
    const double d = ctl ? landed_increment(h, stop - cur.time)
                         : (stop - cur.time < h * (1.0 - 1e-9) ? stop - cur.time : std::min(h, S - cur.time));
    mechanics::PredictorMemory<D> memory;
    const double substep_fraction = ws.substep_fraction;
    if (ctl) {
      before = state;
      memory = ws.predictor_memory();
    }
    const auto ir = mechanics::advance(state, control_for<D>(o.mode, d, P), mech, ws);
    double estimate = 0.0;
    if (ctl) {
      estimate = turnover_estimate(ir.contacts, ir.contacts_made, ir.contacts_broken);
      // Too large: undo and try again smaller (not below the floor; an increment the engine could not
      // converge is kept as it is, with its own record).
      if (ir.converged && estimate > ctl->reject_factor * ctl->tolerance && d > ctl->min_increment * (1.0 + 1e-9)) {
        std::swap(state, before);  // (before is taken again at the next try)
        ws = mechanics::Workspace<D>();
        ws.substep_fraction = substep_fraction;
        ws.set_predictor_memory(memory, state);
        cur.next_increment = std::max(ctl->min_increment, std::min(0.5 * d, next_increment(*ctl, d, estimate)));
        ++cur.rejected;
        ++res.rejected;
        ++rejected;
        continue;
      }
      // One shortened to land on a stop says what the wanted size would have given.
      cur.next_increment = next_increment(*ctl, h, estimate_at(*ctl, estimate, d, h));
    }
    ++cur.step;
    ++res.increments;
    cur.time += ir.fraction_done * d;
    cur.strain += ir.applied;
    if (!ir.converged) {
      ++cur.nonconverged;
      cur.stalled = ir.fraction_done > 0.0 ? 0 : cur.stalled + 1;
    } else {
      cur.stalled = 0;
    }
    emit(ir, d, estimate, rejected);
    rejected = 0;
    const bool end = cur.time >= S - eps;
    if (!ir.converged && o.strict) {
      res.failed = true;
      res.message =
          "increment " + std::to_string(cur.step) + " (strain " + fmt(cur.time) + ") did not converge: " + ir.message;
    } else if (cur.stalled >= o.max_stalled) {
      res.failed = true;
      res.message = "no progress in " + std::to_string(cur.stalled) + " increments at strain " + fmt(cur.time) + ": " +
                    ir.message;
    }
    const bool at_stop = o.snapshot_strain && std::abs(cur.time - stop) <= 1e-9 * d;
    if (end || res.failed) snapshot(SnapshotKind::kFinal);
    else if (o.snapshot_strain ? at_stop : cur.step % o.snapshot_every == 0) snapshot(SnapshotKind::kPeriodic);
  }
  if (resume && !res.failed && res.increments == 0) snapshot(SnapshotKind::kFinal);
  user_state = order.leave(state);
  res.reached = !res.failed && cur.time >= S - eps;
  res.nonconverged = cur.nonconverged;
  res.cursor = cur;
  res.seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  return res;
}

template mechanics::StrainControl<2> hydrostatic_control<2>(double);
template mechanics::StrainControl<3> hydrostatic_control<3>(double);
template mechanics::StrainControl<2> control_for<2>(Mode, double, double);
template mechanics::StrainControl<3> control_for<3>(Mode, double, double);
template DeformResult<2> run_deform<2>(const DeformOptions&, State<2>&, const Observer<2>&, const Cursor<2>*);
template DeformResult<3> run_deform<3>(const DeformOptions&, State<3>&, const Observer<3>&, const Cursor<3>*);

}  // namespace granular::deform
