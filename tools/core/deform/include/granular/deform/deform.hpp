#pragma once
// The `deform` run (paper Sec. VII, Figs. 12-20): a dense packing sheared or compressed in small
// strain increments by the quasi-static engine, with one row of observables per increment.
//
// Conventions (docs/deform.md):
//  - Units as state.hpp (R ~ 1, k_n = 1, pressure p R / k_n); stress COMPRESSION POSITIVE.
//  - Modes, each preceded by an equilibrium under the hydrostatic stress P I (row 0, hydrostatic_control):
//      simple-shear            dE(0, D-1) = d gamma per increment (x moves with z in 3D, with y in 2D);
//                              the mean pressure p = P is held by an isotropic volumetric strain.
//      triaxial                axial COMPRESSION dE(D-1, D-1) = -d per increment; every lateral
//                              normal stress sigma_aa = P held by its own lateral strain (2D: biaxial).
//      triaxial-mean-pressure  the same axial compression; one isotropic lateral strain holds p = P.
//  - The control strain ("time" of every H5MD series) is gamma, or the axial compression -E_zz,
//    accumulated over the increments actually applied (a non-converged increment contributes the
//    fraction it reached). `strain` is the accumulated displacement-gradient increments (imposed +
//    stress-controlled), extension positive; its diagonal is the logarithmic strain to O(d^2).
//  - volumetric_strain = ln V/V0, V0 the volume after the initial equilibrium: > 0 is dilation.
//  - Exact resume: at every snapshot the engine's Workspace is rebuilt from the state alone (keeping
//    only its sub-step memory, which goes into the Cursor), in an uninterrupted run as in a resumed
//    one; so a run resumed from a snapshot repeats the uninterrupted run bit for bit.
#include <array>
#include <cstdint>
#include <functional>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "granular/deform/accuracy.hpp"
#include "granular/deform/increment_control.hpp"
#include "granular/mechanics/quasistatic.hpp"
#include "granular/state.hpp"

namespace granular::deform {

/// Loading path.
enum class Mode { kSimpleShear, kTriaxial, kTriaxialMeanPressure };

/// Name table shared by parser, help and file attribute.
inline constexpr std::array<std::pair<Mode, std::string_view>, 3> kModeNames{{
    {Mode::kSimpleShear, "simple-shear"},
    {Mode::kTriaxial, "triaxial"},
    {Mode::kTriaxialMeanPressure, "triaxial-mean-pressure"},
}};
/// Name of a mode (as in kModeNames).
std::string_view to_string(Mode m);
/// Parse a mode name; nullopt if unknown.
std::optional<Mode> mode_from_string(std::string_view name);

/// How an increment reaches equilibrium (--equilibrate): shared with compact (quasistatic.hpp).
using mechanics::Equilibrate;
using mechanics::equilibrate_from_string;
using mechanics::kEquilibrateNames;
using mechanics::relaxes_first;
using mechanics::to_string;

/// The confining pressure when none is given: the paper's (paper_pressure.hpp).
double default_pressure(int dim);

/// The default stress tolerance for a force tolerance: max(1e-6, tolerance / 10). At the default
/// tolerance 1e-6 it is 1e-6; at 1e-2 it is 1e-3, where 1000 spheres to 10 % took 57 s instead
/// of 75 s (held at 1e-6) with curves as close to the reference (docs/deform.md, "Defaults").
double default_stress_tolerance(double tolerance);

/// Options of a deform run. Defaults in this one place (docs/deform.md says why). The increment
/// and tolerance default to the converged limit the tests use (1e-4 at 1e-6); the tool applies
/// --accuracy (accuracy.hpp; standard unless asked) and then any explicit --increment / --tolerance.
struct DeformOptions {
  Mode mode = Mode::kTriaxial;
  double strain = 0.10;            // total control strain (gamma, or axial compression)
  std::optional<double> pressure;  // P; default_pressure(dim) when not given
  double increment = 1e-4;         // control strain per increment (the engine sub-steps it if needed)
  // Increments sized by an error estimate (increment_control.hpp) instead of `increment` each.
  std::optional<IncrementControl> adaptive;
  std::optional<Accuracy> accuracy;  // the preset the increment and tolerance came from (none: set by hand)
  int snapshot_every = 100;          // a snapshot (frame) every K increments, plus initial and final
  // A snapshot at every multiple of this control strain instead, the increments landing on them.
  std::optional<double> snapshot_strain;
  bool strict = false;               // stop at the first increment that does not converge
  int max_stalled = 3;               // consecutive increments with no progress at all before giving up
  double min_input_pressure = 0.2;   // the input must carry p >= this x P (a jammed packing)
  double consolidation_step = 0.05;  // initial stress path to P I: largest target change per step (x P)
  double consolidation_factor =
      10.0;  // an input far from P is consolidated in geometric pressure stages of at most this factor
  mechanics::MechanicsOptions mechanics;  // mu, law/lambda, tolerance, solver, threads
  // The controlled (lateral, normal) stresses relative to max(|target|, p). Default:
  // default_stress_tolerance(tolerance), so a loose force balance is not paid for by FIRE steps
  // that only move the cell (docs/deform.md, "Defaults"). Overrides mechanics.stress_tolerance.
  std::optional<double> stress_tolerance;
  // How each increment reaches equilibrium (sets mechanics.relaxation_first). Relaxation first with
  // and without friction: frictionless triaxial tests take 6-12x less CPU than by Newton at the same
  // curves (docs/deform.md, "Relaxation first"); auto is the older choice, Newton without friction.
  Equilibrate equilibrate = Equilibrate::kRelaxation;

  DeformOptions();
  /// Set the increment and the force tolerance of a preset (and remember which).
  void apply(Accuracy a);
  /// Checked once; throws std::invalid_argument naming the option and its bad value.
  void validate() const;
  /// The confining pressure used in dimension dim.
  double pressure_for(int dim) const { return pressure.value_or(default_pressure(dim)); }
  /// The engine's options of a run in dimension dim: `mechanics` with the stress tolerance, the
  /// reference pressure and the equilibration path resolved.
  mechanics::MechanicsOptions engine_options(int dim) const;
  /// The stress tolerance the run uses.
  double stress_tolerance_used() const {
    return stress_tolerance.value_or(default_stress_tolerance(mechanics.tolerance));
  }
};

/// The initial equilibrium: every normal stress held at P by its own normal strain, every shear
/// stress held at 0 by an upper-triangular shear of the cell (an isotropically consolidated start).
template <int D>
mechanics::StrainControl<D> hydrostatic_control(double P);

/// The engine control of one increment of control strain d (d = 0: the initial equilibrium).
template <int D>
mechanics::StrainControl<D> control_for(Mode mode, double d, double P);

/// One row of observables: the state after one increment (step 0: after the initial equilibrium).
template <int D>
struct Row {
  std::int64_t step = 0;
  double time = 0.0;                // accumulated control strain
  Mat<D> strain = Mat<D>::Zero();   // accumulated applied displacement gradient
  double volumetric_strain = 0.0;   // ln V / V0
  mechanics::Measures<D> measures;  // stress, p, ratio, phi, Z, rattlers, fabric, residuals...
  int iterations = 0;               // Newton iterations of this increment
  long long solver_iterations = 0;  // linear-solver iterations of this increment
  double residual = 0.0;            // final force/torque residual relative to the force scale
  double stress_error = 0.0;        // final relative error of the controlled stresses
  double force_scale = 0.0;
  bool converged = false;
  int cuts = 0;  // halvings of a failing sub-step
  int substeps = 0;
  long long relaxation_steps = 0;  // FIRE steps of the engine's relaxation fallback
  double increment = 0.0;          // control strain asked of this increment
  double error_estimate = 0.0;     // its estimate (adaptive increments; increment_control.hpp)
  int rejected = 0;                // larger tries of it undone (adaptive increments)
  double seconds = 0.0;            // wall time of the increment (not written: not reproducible)
  double solver_seconds = 0.0;
  std::string message;  // engine's reason when not converged
};

/// Everything beyond the State that a run needs to continue exactly from a snapshot.
template <int D>
struct Cursor {
  std::int64_t step = 0;           // increments done
  double time = 0.0;               // accumulated control strain
  Mat<D> strain = Mat<D>::Zero();  // accumulated applied strain
  double volume0 = 0.0;            // V0 of ln V/V0
  double substep_fraction = 1.0;   // the engine's sub-step memory
  int nonconverged = 0;            // increments that did not converge so far
  int stalled = 0;                 // consecutive increments without progress
  bool consolidated = false;       // the initial state is hydrostatic (P I), else p = P only
  double next_increment = 0.0;     // adaptive increments: the size the next one is tried at
  std::int64_t rejected = 0;       // adaptive increments: tries undone so far
  // The engine's predictor memory, in the caller's numbering (Workspace::predictor_memory): the
  // increment after a snapshot starts as it would have without one.
  mechanics::PredictorMemory<D> predictor;
};

/// When a snapshot is taken.
enum class SnapshotKind { kInitial, kPeriodic, kFinal };

/// Callbacks of a run (any may be empty). Called in order: increment(row) for each row, then
/// snapshot(state, cursor, kind) when that increment is a snapshot.
template <int D>
struct Observer {
  std::function<void(const Row<D>&)> increment;
  std::function<void(const State<D>&, const Cursor<D>&, SnapshotKind)> snapshot;
};

/// The input state cannot be deformed as asked (e.g. it does not carry the confining pressure).
struct InputStateError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// Outcome of run_deform.
template <int D>
struct DeformResult {
  bool reached = false;      // the requested strain was reached
  bool failed = false;       // stopped early (--strict non-convergence, or stalled)
  std::string message;       // why it failed
  int increments = 0;        // increments done in this call
  int rejected = 0;          // adaptive increments: tries undone in this call
  int nonconverged = 0;      // over the whole run (including before a resume)
  long long iterations = 0;  // in this call
  long long solver_iterations = 0;
  double seconds = 0.0;
  double solver_seconds = 0.0;
  bool consolidated = false;          // the initial state reached P I (else only p = P, cell shape kept)
  std::string consolidation_message;  // why the hydrostatic consolidation failed
  Cursor<D> cursor;                   // at the end
  std::vector<Row<D>> rows;           // rows produced in this call
};

/// Run (or, with `resume`, continue from a snapshot) the deformation of `state` in place.
/// Does no I/O. Throws std::invalid_argument on invalid options, InputStateError when the state
/// does not carry the confining pressure.
template <int D>
DeformResult<D> run_deform(const DeformOptions& options, State<D>& state, const Observer<D>& observer = {},
                           const Cursor<D>* resume = nullptr);

}  // namespace granular::deform
