// Compaction protocol (paper Sec. V, compact.hpp): approach by equilibrated affine compression,
// pressure control at P, cyclic shear ("static jiggling") at constant P until the target density.
#include "granular/mechanics/compact.hpp"
#include "granular/name_table.hpp"
#include "granular/paper_pressure.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <sstream>

#include "granular/spatial_order.hpp"

namespace granular::mechanics {
namespace {

using Clock = std::chrono::steady_clock;
std::string name(CompactPhase p) { return std::string(to_string(p)); }

template <int D>
struct Compactor {
  const CompactOptions& o;
  State<D>& s;
  CompactResult<D>& r;
  MechanicsOptions mech;
  Workspace<D> ws{};
  double P = 0.0;
  long long inc = 0;
  // Checkpoints (CompactOptions::checkpoint_every). At each one the state goes back to the caller's
  // numbering for the callback and comes back in a working order chosen afresh from it, and the
  // workspace (neighbour list, pair order, factorisation) is rebuilt: exactly what a run resumed
  // from the written state does, so the two continue with the same bits. A relaxation is cut into
  // chunks of checkpoint_every FIRE steps, each starting FIRE from rest, in both runs alike.
  WorkingOrder<D>* order = nullptr;
  const CompactCheckpoint<D>* checkpoint_fn = nullptr;
  const CompactCursor* resume = nullptr;    // consumed by the phase it names
  const State<D>* resume_before = nullptr;  // with it (CompactResume::before)
  long long work_at_checkpoint = 0;
  Clock::time_point t0 = Clock::now();
  double seconds_before = 0.0;  // of the runs before a resume

  long long work() const { return r.relaxation_steps + r.iterations; }
  bool checkpointing() const { return o.checkpoint_every > 0 && checkpoint_fn && *checkpoint_fn; }
  // `before` (the state an approach increment's overshoot goes back to) is renumbered with the state.
  void checkpoint_now(CompactCursor c, State<D>* before = nullptr) {
    if (!checkpointing()) return;
    c.records = inc;
    r.seconds = seconds_before + std::chrono::duration<double>(Clock::now() - t0).count();
    const State<D> user = order->leave(s);
    const State<D> user_before = before ? order->leave(*before) : State<D>();
    (*checkpoint_fn)(user, c, r, before ? &user_before : nullptr);
    s = order->enter(user);
    if (before) *before = order->apply(user_before);
    ws = Workspace<D>();
    work_at_checkpoint = work();
  }
  // A relaxation in chunks of checkpoint_every FIRE steps (all at once without checkpoints), with a
  // checkpoint after each chunk that leaves it unfinished; `done` of its steps were spent before a
  // resume. Adds the steps to r.relaxation_steps; returns the last chunk's result with all its steps.
  RelaxResult relax_in_chunks(const StrainControl<D>& control, double tolerance, long long budget,
                              double unloaded_below, long long done, CompactCursor here, State<D>* before = nullptr) {
    RelaxResult rr;
    while (true) {
      long long chunk = std::max(0LL, budget - done);
      if (checkpointing()) chunk = std::min(chunk, o.checkpoint_every);
      rr = relax_under_control(s, control, mech, ws, tolerance, chunk, unloaded_below);
      r.relaxation_steps += rr.steps;
      done += rr.steps;
      if (rr.balanced || rr.unloaded || rr.steps < chunk || done >= budget || !checkpointing()) break;
      if (before) here.relax_steps = done;
      else here.rung_steps = done;
      checkpoint_now(here, before);
    }
    rr.steps = done;
    return rr;
  }
  // A safe point: a checkpoint once checkpoint_every of work has been done since the last one.
  void safe_point(const CompactCursor& c) {
    if (checkpointing() && work() - work_at_checkpoint >= o.checkpoint_every) checkpoint_now(c);
  }
  // The resume cursor if it is for `phase` (then used up), else null.
  const CompactCursor* resuming(CompactPhase phase) {
    if (!resume || resume->phase != phase) return nullptr;
    const CompactCursor* c = resume;
    resume = nullptr;
    return c;
  }
  static CompactCursor at_phase(CompactPhase phase) {
    CompactCursor c;
    c.phase = phase;
    return c;
  }

  void log(const std::string& line) const {
    if (o.log) o.log(line);
  }
  void account(const IncrementResult<D>& ir) {
    ++r.increments;
    r.iterations += ir.iterations;
    r.solver_iterations += ir.solver_iterations;
    r.solver_seconds += ir.solver_seconds;
    r.cuts += ir.cuts;
  }
  Measures<D> record(const std::string& stage, const IncrementResult<D>& ir) {
    const Measures<D> m = measure(s, mech);
    CompactRecord c;
    c.stage = stage;
    c.increment = ++inc;
    c.phi = m.solid_fraction;
    c.pressure = m.pressure;
    c.z = m.z;
    c.z_nonrattler = m.z_nonrattler;
    c.rattlers = m.rattlers;
    c.iterations = ir.iterations;
    c.solver_iterations = ir.solver_iterations;
    c.converged = ir.converged;
    r.history.push_back(c);
    if (o.on_record) o.on_record(c);
    return m;
  }
  std::string describe(const Measures<D>& m) const {
    std::ostringstream os;
    os.precision(5);
    os << "phi " << m.solid_fraction << ", p/P " << m.pressure / P << ", Z " << m.z << " (" << m.z_nonrattler
       << " without " << m.rattlers << " rattlers)";
    return os.str();
  }

  // Stage 1: equilibrated affine compression until the packing carries load (or the target).
  // Returns true if the packing carries about P.
  bool approach() {
    double step = o.approach_increment;  // volumetric strain per increment
    // The approach only locates the jamming point: a looser balance is enough (the final
    // pressure-controlled equilibrium is done at the full tolerance).
    MechanicsOptions loose = mech;
    loose.tolerance = std::max(mech.tolerance, o.approach_tolerance);
    loose.max_iterations = std::max(mech.max_iterations, 100);
    // Frictionless, the pressure-controlled Newton step takes a barely carrying packing to P in
    // one go. With friction the contacts' history makes that one big load step path-dependent
    // and its Newton iteration stalls (sliding contacts flip between iterates): the approach
    // then compresses under strain control, the quasi-static path, until the packing carries
    // most of P, and the final pressure-controlled step is a small one.
    const double carry = mech.mu > 0 ? o.frictional_jam_fraction : o.jam_fraction;
    const double overshoot = mech.mu > 0 ? 1.5 : 4.0;
    State<D> saved;
    long long attempts = 0;
    if (const CompactCursor* c = resuming(CompactPhase::kApproach))
      step = c->approach_step, attempts = c->approach_attempts;
    while (true) {
      CompactCursor here = at_phase(CompactPhase::kApproach);
      here.approach_step = step;
      here.approach_attempts = attempts;
      safe_point(here);
      const double phi = s.solid_fraction();
      const double room = std::log(o.phi_target / phi);  // volumetric strain left to the target
      if (room <= 1e-12) return false;
      const double ev = std::min(step, room);
      saved = s;
      StrainControl<D> c = StrainControl<D>::fixed();
      c.imposed = (std::exp(-ev / D) - 1.0) * Mat<D>::Identity();
      ws.substep_fraction = 1.0;
      const auto ir = advance(s, c, loose, ws);
      account(ir);
      if (++attempts > 2000) throw CompactFailed("approach did not settle (too many increments)", s.solid_fraction());
      if (!ir.converged) {
        s = saved;
        step *= 0.25;
        if (step < 1e-9) {
          throw CompactFailed("approach compression does not converge: " + ir.message, s.solid_fraction());
        }
        continue;
      }
      const Measures<D> m = measure(s, mech);
      if (m.pressure > overshoot * P && ev > 1e-7) {  // overshoot: undo and compress less
        s = saved;
        step = ev * 0.25;
        continue;
      }
      record("approach", ir);
      log("approach: " + describe(m) +
          (o.debug ? " (" + std::to_string(ir.iterations) + " Newton iterations, " +
                         std::to_string(ir.relaxation_steps) + " relaxation steps)"
                   : std::string()));
      if (m.pressure >= carry * P) return true;
      if (m.pressure < 1e-3 * P) step = std::min(o.approach_increment, 1.5 * step);
    }
  }

  // Frictionless approach by relaxation (FIRE at fixed cell, O(N) per step), after the jamming
  // protocol of O'Hern et al. (PRE 68, 011306, 2003): compress affinely, relax; while the relaxed
  // packing carries less than fire_jam_fraction x P compress again. A relaxation whose pressure
  // falls below half that fraction stops at once (it will not carry it: no need to relax an
  // unjammed packing to zero load). The relaxation's residual (1e-3 of the force scale) leaves
  // p ~ 1e-3 P of unbalanced overlaps in an unjammed state, which is why the fraction is not tiny
  // as in the Newton approach. The first packing that carries is kept even when it carries far
  // more than P (up to fire_overshoot x P): the barostat relaxation at P (settle_by_relaxation)
  // takes it there. Bisecting towards [P/2, 2 P] instead relaxed every overshooting trial to the
  // tolerance before undoing it, and near jamming each relaxation is long (1000 spheres, seeds
  // 1-3: 81 000-181 000 FIRE steps in all, 36 000-78 000 now; at 10^4 the trials at
  // phi 0.635-0.636 took 41 000 and 54 000 steps each and the bisection had not ended after
  // 40 min, now the whole compaction takes 220 000 steps, 402 s of CPU). Returns true if the
  // packing carries about P.
  bool approach_relaxed() {
    double step = o.approach_increment;
    const double carry = o.fire_jam_fraction * P;
    State<D> saved;
    long long attempts = 0, done = 0;  // done: FIRE steps of a relaxation resumed mid-way
    if (const CompactCursor* c = resuming(CompactPhase::kApproach)) {
      step = c->approach_step, attempts = c->approach_attempts, done = c->relax_steps;
      if (done > 0) saved = order->apply(*resume_before);
    }
    for (;; ++attempts) {
      CompactCursor here = at_phase(CompactPhase::kApproach);
      here.approach_step = step;
      here.approach_attempts = attempts;
      double ev = 0.0;
      if (done > 0) {  // resumed within the relaxation: the compression was done before
        ev = std::min(step, std::log(o.phi_target / saved.solid_fraction()));
      } else {
        safe_point(here);
        const double phi = s.solid_fraction();
        const double room = std::log(o.phi_target / phi);
        if (room <= 1e-12) return false;
        if (attempts > 2000) throw CompactFailed("approach did not settle (too many increments)", phi);
        ev = std::min(step, room);
        saved = s;
        const Mat<D> dE = (std::exp(-ev / D) - 1.0) * Mat<D>::Identity();
        s.box.deform(dE);
        for (auto& x : s.position) x = Box<D>::affine(dE, x);
      }
      // The first packing that carries relaxes for long at fixed cell (10^4 spheres: 93 000 steps).
      const RelaxResult rr = relax_in_chunks(StrainControl<D>::fixed(), o.fire_approach_tolerance,
                                             mech.relaxation_steps, 0.5 * carry, done, here, &saved);
      done = 0;
      IncrementResult<D> ir;
      ir.converged = rr.balanced;
      ir.relaxation_steps = rr.steps;
      account(ir);
      if (rr.pressure > o.fire_overshoot * P && ev > 1e-7) {  // overshoot: undo and compress less
        s = saved;
        step = ev * 0.25;
        continue;
      }
      const Measures<D> m = record("approach", ir);
      log("approach: " + describe(m) +
          (o.debug ? " (" + std::to_string(rr.steps) + " relaxation steps" + (rr.unloaded ? ", unloaded" : "") +
                         (rr.balanced ? "" : ", not balanced") + ")"
                   : std::string()));
      if (!rr.unloaded && rr.pressure >= carry) return true;
      if (rr.pressure < 1e-3 * P) step = std::min(o.approach_increment, 1.5 * step);
    }
  }

  // Frictionless packings approached by FIRE are taken to P by FIRE too, with the cell volume as a
  // barostat degree of freedom (relax_under_control), to the full tolerance; Newton then checks
  // (0 iterations when the relaxation converged) and is the fallback when it did not. Measured at
  // 1000 spheres (seeds 1-3): the relaxation from 1e-3 to 1e-6 takes 4 000-23 000 FIRE steps,
  // where a Newton polish from 1e-3 took 26-150 iterations and failed on one seed in three (seed 1
  // from the kept overshoot: 140 iterations, 18.9 s in all against 6.0 s with FIRE to the end). At
  // N = 3000 Newton spent 1200 iterations wandering at residuals 0.1-2 through the rearrangement
  // that FIRE went through in 121 534 steps.
  // The ladder (CompactOptions::barostat_ladder_ratio): the first packing that carries lands at
  // 10-70 P (200 spheres 11-72 P, 1000 spheres 18-36 P, 10^4 13-18 P), and the barostat straight to
  // P rearranges it on the way down at ever lower pressure, where each FIRE restart costs most.
  // Down a factor 3 at a time, each rung at the approach's tolerance, the rearrangements happen at
  // the higher pressures. FIRE steps of the whole compaction (docs/engine.md, "Compaction"): 1000
  // spheres, seeds 1-6, 47 700 on the mean (27 000-78 000) straight, 38 100 (32 700-42 800) with
  // the ladder; ratio 1.5 / 2 / 5 / 10: 44 800 / 42 800 / 37 800 / 52 200. 10^4 spheres: the stage
  // from the carrying packing to P took 130 600 -> 78 700 steps (seed 1) and 126 000 -> 81 800
  // (seed 2); ratio 5 on seed 1: 164 400. The state at P is the one straight to P gives (phi and Z
  // within 1e-4 and 0.02). The last rung can land just above P (40 disks: 3.06 P -> 1.02 P): it is
  // short, and it is what these figures measured.
  void settle_by_relaxation(CompactPhase stage, const CompactCursor* from) {
    const double ratio = o.barostat_ladder_ratio;
    double target = ratio > 1.0 ? measure(s, mech).pressure / ratio : 0.0;
    long long done = 0;
    if (from && from->rung_target > 0.0) target = from->rung_target, done = from->rung_steps;
    for (; target > P; target /= ratio, done = 0) {
      const RelaxResult lr = relax_rung(stage, target, o.fire_approach_tolerance, done);
      if (o.debug)
        log(name(stage) + ": relaxed at p/P " + std::to_string(target / P) + " in " + std::to_string(lr.steps) +
            " steps");
    }
    const RelaxResult rr = relax_rung(stage, P, mech.tolerance, done);
    if (o.debug)
      log(name(stage) + ": relaxed at P in " + std::to_string(rr.steps) + " steps (residual " +
          std::to_string(rr.residual) + ", p/P " + std::to_string(rr.pressure / P) + ")");
  }

  // One rung of the barostat ladder, `done` of its FIRE steps already spent (a resumed rung).
  RelaxResult relax_rung(CompactPhase stage, double target, double tolerance, long long done) {
    CompactCursor here = at_phase(stage);
    here.rung_target = target;
    return relax_in_chunks(StrainControl<D>::isotropic_pressure(target), tolerance, o.final_relaxation_steps, 0.0, done,
                           here);
  }

  bool at_pressure(CompactPhase stage) {
    const CompactCursor* from = resuming(stage);
    if (!from) safe_point(at_phase(stage));
    if (mech.mu > 0) return ramp_to_pressure(stage);
    MechanicsOptions mo = mech;
    mo.max_iterations = std::max(mech.max_iterations, 400);
    if (relaxed()) settle_by_relaxation(stage, from);
    ws.substep_fraction = 1.0;
    const auto ir = advance(s, StrainControl<D>::isotropic_pressure(P), mo, ws);
    account(ir);
    const Measures<D> m = record(name(stage), ir);
    log(name(stage) + ": " + describe(m) + (ir.converged ? "" : " (not converged: " + ir.message + ")") +
        (o.debug ? " (" + std::to_string(ir.iterations) + " Newton iterations, " + std::to_string(ir.relaxation_steps) +
                       " relaxation steps)"
                 : std::string()));
    return ir.converged;
  }

  // With friction the pressure target moves to P in load steps (a factor `ratio` at a time, halved
  // on failure): one Newton solve of the whole change makes many contacts slide at once and does
  // not settle, while the load path in small steps is also the quasi-static one.
  bool ramp_to_pressure(CompactPhase stage) {
    MechanicsOptions mo = mech;
    mo.max_iterations = std::max(mech.max_iterations, 100);
    double p = measure(s, mech).pressure;
    if (!(p > 0.0)) p = o.jam_fraction * P;
    double ratio = 1.5;
    State<D> saved;
    IncrementResult<D> ir;
    while (true) {
      const double next = p < P ? std::min(P, p * ratio) : std::max(P, p / ratio);
      saved = s;
      ws.substep_fraction = 1.0;
      ir = advance(s, StrainControl<D>::isotropic_pressure(next), mo, ws);
      account(ir);
      if (ir.converged) {
        p = next;
        if (next == P) break;
        ratio = std::min(2.0, 1.0 + 1.5 * (ratio - 1.0));
        continue;
      }
      s = saved;
      ratio = 1.0 + 0.5 * (ratio - 1.0);
      if (ratio < 1.0 + 1e-3) break;
    }
    const Measures<D> m = record(name(stage), ir);
    log(name(stage) + ": " + describe(m) + (ir.converged ? "" : " (not converged: " + ir.message + ")"));
    return ir.converged;
  }

  // One shear cycle in plane (a, b): +amp, -amp, back to 0, at constant P.
  void shear_cycle(int a, int b) {
    const int n = std::max(1, static_cast<int>(std::lround(o.shear_amplitude / o.shear_increment)));
    const double d = o.shear_amplitude / n;
    const int sign[3] = {1, -1, 1};
    const int count[3] = {n, 2 * n, n};
    // An increment that cannot be equilibrated (a plastic event the Newton iteration does not
    // find) ends its leg: the cycle turns round instead of retrying the same state.
    MechanicsOptions mo = mech;
    mo.max_cuts = std::min(mech.max_cuts, 3);
    for (int leg = 0; leg < 3; ++leg)
      for (int k = 0; k < count[leg]; ++k) {
        StrainControl<D> c = StrainControl<D>::isotropic_pressure(P);
        c.imposed(a, b) = sign[leg] * d;
        ws.substep_fraction = 1.0;
        const auto ir = advance(s, c, mo, ws);
        account(ir);
        const Measures<D> m = record("shear", ir);
        if (o.debug)
          log("  shear " + std::to_string(a) + std::to_string(b) + " " + std::to_string(sign[leg] * d) + ": it " +
              std::to_string(ir.iterations) + " cuts " + std::to_string(ir.cuts) + " conv " +
              std::to_string(ir.converged) + " " + describe(m) + " " + ir.message);
        if (!ir.converged) break;
      }
  }

  bool relaxed() const { return !(mech.mu > 0) && !o.newton_approach; }

  void run() {
    const double phi0 = s.solid_fraction();
    log((resume ? "resumed in phase " + name(resume->phase) + ": phi " : "start: phi ") + std::to_string(phi0) + ", " +
        std::to_string(s.contacts.size()) + " contacts");
    const bool relaxed = this->relaxed();
    // A resumed run skips the phases its checkpoint had finished.
    const CompactPhase from = resume ? resume->phase : CompactPhase::kApproach;
    if (from == CompactPhase::kFinal) {
      finish_at_pressure();
      return;
    }
    if (from == CompactPhase::kEquilibrate || from == CompactPhase::kCycles) {
      shear_to_target();
      return;
    }
    bool carries = phi0 < o.phi_target && (relaxed ? approach_relaxed() : approach());
    if (!carries) {
      // Target reached before the packing carries P: balanced at the target volume (relaxed to the
      // full tolerance first on the relaxation path, whose last state may have stopped early).
      double threshold = o.jam_fraction;
      if (relaxed) {
        const RelaxResult rr = relax_fixed_cell(s, mech, ws, mech.tolerance, mech.relaxation_steps);
        r.relaxation_steps += rr.steps;
        threshold = o.fire_jam_fraction;
      }
      const Measures<D> m0 = measure(s, mech);
      if (m0.pressure >= threshold * P) carries = true;
    }
    if (!carries) {
      ws.substep_fraction = 1.0;
      const auto ir = advance(s, StrainControl<D>::fixed(), mech, ws);
      account(ir);
      const Measures<D> m = record("final", ir);
      r.converged = ir.converged;
      r.jammed = false;
      r.final = m;
      std::ostringstream os;
      os << "target phi " << o.phi_target << " is below jamming at P = " << P
         << ": balanced state carries p = " << m.pressure << " (p/P = " << m.pressure / P << ")";
      r.note = os.str();
      log(r.note);
      return;
    }
    if (o.stop_at_jamming) {  // compaction to the pressure P: the balanced state at P is the result
      finish_at_pressure();
      return;
    }
    shear_to_target();
  }

  void finish_at_pressure() {
    r.converged = at_pressure(CompactPhase::kFinal);
    r.final = measure(s, mech);
    r.jammed = o.stop_at_jamming ? r.final.pressure >= 0.5 * P : true;
  }

  // Stages 2-4 of a packing that carries: at P, shear cycles until the target, final equilibrium.
  void shear_to_target() {
    const CompactCursor* cycling = resuming(CompactPhase::kCycles);
    if (!cycling) at_pressure(CompactPhase::kEquilibrate);
    // Cyclic shear until the target.
    std::vector<std::pair<int, int>> planes;
    if constexpr (D == 2) planes = {{0, 1}};
    else planes = {{0, 1}, {1, 2}, {0, 2}};
    double best = s.solid_fraction();
    int since_best = 0;
    if (cycling) best = cycling->best_phi, since_best = cycling->since_best;
    while (s.solid_fraction() < o.phi_target) {
      CompactCursor here = at_phase(CompactPhase::kCycles);
      here.best_phi = best;
      here.since_best = since_best;
      safe_point(here);
      if (r.cycles >= o.max_cycles || since_best >= o.stall_cycles) {
        // Short of the target by no more than phi_tolerance: reached (the jammed state at P).
        if (s.solid_fraction() >= o.phi_target - o.phi_tolerance) break;
        std::ostringstream os;
        os.precision(4);
        os << "target phi " << o.phi_target << " not reached: densest " << best << " after " << r.cycles
           << " shear cycles at P = " << P << " (" << (since_best >= o.stall_cycles ? "no progress" : "cycle limit")
           << "; random close packing is ~"
           << (D == 2 ? "0.84 for frictionless disks" : "0.64 for frictionless spheres") << ")";
        throw CompactFailed(os.str(), best);
      }
      const auto [a, b] = planes[r.cycles % planes.size()];
      shear_cycle(a, b);
      ++r.cycles;
      const double phi = s.solid_fraction();
      if (phi > best + o.stall_dphi) {
        best = phi;
        since_best = 0;
      } else {
        best = std::max(best, phi);
        ++since_best;
      }
      log("cycle " + std::to_string(r.cycles) + ": " + describe(measure(s, mech)));
    }
    finish_at_pressure();
  }
};

}  // namespace

double default_compact_pressure(int dim) { return paper_pressure(dim); }
double close_packing_fraction(int dim) { return dim == 2 ? M_PI / std::sqrt(12.0) : M_PI / std::sqrt(18.0); }

template <int D>
CompactResult<D> run_compact(const CompactOptions& options, State<D>& state, const CompactCheckpoint<D>& checkpoint,
                             const CompactResume<D>* resume) {
  const auto t0 = Clock::now();
  options.validate();
  CompactResult<D> r;
  if (resume) r = resume->so_far;
  // The compaction works on a copy in space-filling order (spatial_order.hpp: memory locality at
  // large N); the caller gets its own numbering back, also with a CompactFailed.
  WorkingOrder<D> order(options.mechanics.spatial_order_from);
  State<D> work = order.enter(state);
  Compactor<D> c{options, work, r, options.mechanics};
  c.order = &order;
  c.checkpoint_fn = &checkpoint;
  c.t0 = t0;
  if (resume) {
    c.resume = &resume->cursor;
    c.resume_before = &resume->before;
    c.inc = resume->cursor.records;
    c.seconds_before = resume->so_far.seconds;
    c.work_at_checkpoint = c.work();
  }
  c.P = options.pressure.value_or(default_compact_pressure(D));
  if (!(c.P > 0.0) || !std::isfinite(c.P)) throw std::invalid_argument("pressure must be > 0");
  c.mech.reference_pressure = c.P;
  c.mech.relaxation_first = relaxes_first(options.equilibrate, c.mech.mu);
  // Frictional compaction relaxes with heavier light spheres (MechanicsOptions::
  // relaxation_first_mass_floor): 10 000 spheres at mu 0.1 jam in 240 s of CPU instead of > 15 min.
  c.mech.relaxation_first_mass_floor = 0.1;
  r.pressure_target = c.P;
  try {
    c.run();
  } catch (...) {
    state = order.leave(work);
    throw;
  }
  state = order.leave(work);
  r.phi = state.solid_fraction();
  r.pressure = r.final.pressure;
  if (r.jammed && r.note.empty()) {
    std::ostringstream os;
    os << "jammed at P = " << c.P << ": phi " << r.phi << ", p/P = " << r.pressure / c.P;
    r.note = os.str();
  }
  r.seconds = c.seconds_before + std::chrono::duration<double>(Clock::now() - t0).count();
  return r;
}

void CompactOptions::validate() const {
  auto bad = [](const std::string& option, double v, const std::string& why) {
    std::ostringstream os;
    os << option << " " << v << ": " << why;
    throw std::invalid_argument(os.str());
  };
  if (!(phi_target > 0 && phi_target < 1)) bad("--phi", phi_target, "must be in (0, 1)");
  if (pressure && !(*pressure > 0 && std::isfinite(*pressure))) bad("--pressure", *pressure, "must be > 0");
  if (!(mechanics.mu >= 0)) bad("--mu", mechanics.mu, "must be >= 0");
  if (!(mechanics.tolerance > 0)) bad("--tolerance", mechanics.tolerance, "must be > 0");
  if (!(shear_amplitude > 0 && shear_amplitude < 0.5)) bad("--shear-amplitude", shear_amplitude, "must be in (0, 0.5)");
  if (max_cycles < 0) bad("--cycles", max_cycles, "must be >= 0");
  if (checkpoint_every < 0) bad("--checkpoint-every", static_cast<double>(checkpoint_every), "must be >= 0");
  if (mechanics.spatial_order_from < 1) bad("--spatial-order-from", mechanics.spatial_order_from, "must be >= 1");
}

std::string_view to_string(CompactPhase p) { return name_in(kCompactPhaseNames, p); }
std::optional<CompactPhase> compact_phase_from_string(std::string_view n) { return value_in(kCompactPhaseNames, n); }

template CompactResult<2> run_compact(const CompactOptions&, State<2>&, const CompactCheckpoint<2>&,
                                      const CompactResume<2>*);
template CompactResult<3> run_compact(const CompactOptions&, State<3>&, const CompactCheckpoint<3>&,
                                      const CompactResume<3>*);

}  // namespace granular::mechanics
