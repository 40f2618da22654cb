#pragma once
// Dense random packings (paper Sec. V): frictionless (by default) compaction of a loose packing
// under isotropic pressure with cyclic shear ("static jiggling"), then a final equilibrium.
//
// Protocol (docs/engine.md):
//  1. Approach: isotropic strain-controlled compression increments, each followed by a full
//     equilibrium at fixed cell; big increments while nothing carries load, smaller as the
//     equilibrated pressure rises, an increment that overshoots (p > 4 P) is undone and retried
//     smaller. Never compresses past the target solid fraction.
//     If the target is reached before the packing carries P: final equilibrium at that volume,
//     the result records the pressure carried (`jammed = false`).
//  2. Jammed at P: pressure-controlled equilibrium at P.
//  3. While phi < target: shear cycles at constant P (+a, -a, back to 0 in the xy, yz, zx planes in
//     turn through the upper-triangular strain components), each cycle densifies a little.
//     No progress over `stall_cycles` cycles, or `max_cycles` reached: done if phi is within
//     `phi_tolerance` of the target, otherwise CompactFailed naming the density reached.
//  4. Final equilibrium at P.
// With `stop_at_jamming`, stage 3 is skipped: the state balanced at P after stage 2 is the result
// (the compaction "to a pressure", as YADE's PeriTriaxController does it), whatever its phi.
#include <array>
#include <functional>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "granular/mechanics/quasistatic.hpp"

namespace granular::mechanics {

/// One record of the compaction history.
struct CompactRecord {
  std::string stage;  // "approach", "equilibrate", "shear", "final"
  long long increment = 0;
  double phi = 0.0;
  double pressure = 0.0;
  double z = 0.0;
  double z_nonrattler = 0.0;
  int rattlers = 0;
  int iterations = 0;  // Newton iterations of this increment
  long long solver_iterations = 0;
  bool converged = false;
};

/// Options of the compaction (tool `compact`).
struct CompactOptions {
  double phi_target = 0.6;                // wanted solid fraction
  std::optional<double> pressure;         // P R / k_n; default 4e-5 (3D), 6e-5 (2D)
  MechanicsOptions mechanics;             // mu is the compaction friction (default 0)
  double shear_amplitude = 0.005;         // cyclic shear amplitude a
  double shear_increment = 2.5e-4;        // shear strain per increment during a cycle
  double approach_increment = 0.02;       // largest volumetric strain per approach increment
  double approach_tolerance = 1e-3;       // force balance of the approach increments (x force scale)
  double jam_fraction = 1e-3;             // approach ends once the balanced packing carries this x P
  double frictional_jam_fraction = 0.5;   // the same with friction (compact.cpp approach() says why)
  int max_cycles = 24;                    // shear cycles (one plane each) before giving up
  int stall_cycles = 6;                   // cycles without densification (> stall_dphi) before giving up
  double stall_dphi = 2e-4;               // densification that counts as progress over stall_cycles
  double phi_tolerance = 2e-3;            // shear cycles that stop progressing (stall_cycles, max_cycles)
                                          // within this of the target count as reaching it
  bool stop_at_jamming = false;           // stop once balanced at P (no shear cycles): the jammed state
                                          // at P, whatever its phi (phi_target then only caps the approach)
  double fire_jam_fraction = 0.5;         // the same, frictionless approach by FIRE (compact.cpp approach_relaxed())
  double fire_overshoot = 100.0;          // FIRE approach: a relaxed packing above this x P is undone
                                          // (1000 spheres at P = 4e-5 land at 20-35 P and settle from there)
  double fire_approach_tolerance = 1e-3;  // FIRE approach: balance of its relaxations (x force scale)
  // FIRE path, final stage: the barostat relaxation at P to the full tolerance takes at most this
  // many FIRE steps; Newton then checks the result (and takes over if it is not balanced).
  long long final_relaxation_steps = 1000000;
  // FIRE path: a packing that carries more than this x P comes down to P through barostat targets a
  // factor this apart, each relaxed to fire_approach_tolerance, the last (P) to the full tolerance
  // (compact.cpp settle_by_relaxation says why); <= 1: straight to P.
  double barostat_ladder_ratio = 3.0;
  bool newton_approach = false;  // frictionless approach by Newton (the paper's; --approach newton)
  // Frictional compaction: every increment relaxes first (auto, the default; 48 spheres at
  // mu 0.15: 0.14 s against 10.5 s Newton first, and looser, phi 0.572 against 0.589: the friction
  // law integrated along the relaxation path, as in DEM) or is Newton's (newton, the paper's loop).
  Equilibrate equilibrate = Equilibrate::kAuto;
  std::function<void(const std::string&)> log;          // progress lines (nullptr = silent)
  std::function<void(const CompactRecord&)> on_record;  // each history record as it is made (may be empty)
  bool debug = false;                                   // also log every increment
  // Checkpoints (run_compact's `checkpoint`): every this many FIRE steps within a relaxation, and at
  // the first safe point after this much work (FIRE steps + Newton iterations) otherwise; 0: none.
  // A relaxation is then done in chunks of this many steps (each starts FIRE from rest), and at
  // every checkpoint the working order and the engine's workspace are rebuilt from the state, so a
  // run resumed from a checkpoint repeats the uninterrupted one bit for bit (compact.cpp says how).
  long long checkpoint_every = 0;

  /// Checked once; throws std::invalid_argument naming the command-line option and its bad value.
  void validate() const;
};

/// The protocol's phases, in order: the approach to jamming, the equilibrium at P, the shear
/// cycles, the final equilibrium at P (--stop-at-jamming goes from the approach to the final one).
enum class CompactPhase { kApproach, kEquilibrate, kCycles, kFinal };
inline constexpr std::array<std::pair<CompactPhase, std::string_view>, 4> kCompactPhaseNames{{
    {CompactPhase::kApproach, "approach"},
    {CompactPhase::kEquilibrate, "equilibrate"},
    {CompactPhase::kCycles, "cycles"},
    {CompactPhase::kFinal, "final"},
}};
std::string_view to_string(CompactPhase p);
std::optional<CompactPhase> compact_phase_from_string(std::string_view name);

/// Where a checkpointed compaction stands: the phase and the loop variables of its safe point.
/// Everything else the run needs is in the state itself and in the result so far.
struct CompactCursor {
  CompactPhase phase = CompactPhase::kApproach;
  double approach_step = 0.0;       // approach: volumetric strain of its next increment
  long long approach_attempts = 0;  // approach: increments tried so far
  long long relax_steps = 0;        // approach: FIRE steps spent on the relaxation under way (0:
                                    // none; then the checkpoint also holds the state before the
                                    // increment's compression, which an overshoot goes back to)
  double rung_target = 0.0;         // equilibrate / final: the barostat rung under way (0: not begun)
  long long rung_steps = 0;         // FIRE steps already spent on that rung
  int since_best = 0;               // cycles: cycles without progress
  double best_phi = 0.0;            // cycles: densest solid fraction so far
  long long records = 0;            // history records so far (the next one's increment index - 1)
};

/// Outcome of run_compact.
template <int D>
struct CompactResult {
  bool jammed = false;           // true if the final state carries the pressure P
  double pressure_target = 0.0;  // P used
  double pressure = 0.0;         // pressure the final state carries
  double phi = 0.0;              // final solid fraction
  bool converged = false;        // the final equilibrium converged
  Measures<D> final;             // observables of the final state
  std::vector<CompactRecord> history;
  int increments = 0;
  long long iterations = 0;
  long long solver_iterations = 0;
  double solver_seconds = 0.0;
  int cuts = 0;
  long long relaxation_steps = 0;  // FIRE steps (frictionless approach)
  int cycles = 0;
  double seconds = 0.0;
  std::string note;  // e.g. "target below jamming at P: carries p = ..."
};

/// The target could not be reached (above random close packing, or no progress): names the density.
struct CompactFailed : std::runtime_error {
  double phi_reached;
  CompactFailed(const std::string& what, double phi) : std::runtime_error(what), phi_reached(phi) {}
};

/// Called at each checkpoint with the state (the caller's numbering), the cursor, the result so
/// far (counters and history; `final`, `phi`, `pressure` not yet set) and, within an approach
/// relaxation (cursor.relax_steps > 0), the state before that increment's compression (else null).
template <int D>
using CompactCheckpoint =
    std::function<void(const State<D>&, const CompactCursor&, const CompactResult<D>&, const State<D>* before)>;

/// A checkpoint to continue from: its state goes in as run_compact's `state`.
template <int D>
struct CompactResume {
  CompactCursor cursor;
  CompactResult<D> so_far;  // counters and history as the checkpoint recorded them
  State<D> before;          // the state before the compression, when cursor.relax_steps > 0
};

/// Compact `state` in place. Throws CompactFailed when the target is unreachable (state then holds
/// the densest state reached; the caller writes nothing), std::invalid_argument on bad options.
/// With options.checkpoint_every > 0, `checkpoint` is called at each checkpoint; with `resume`,
/// the run continues from a checkpoint's cursor (state = the checkpoint's state).
template <int D>
CompactResult<D> run_compact(const CompactOptions& options, State<D>& state,
                             const CompactCheckpoint<D>& checkpoint = {}, const CompactResume<D>* resume = nullptr);

/// The pressure when none is given: the paper's (paper_pressure.hpp).
double default_compact_pressure(int dim);

/// The densest packing of equal disks (pi / sqrt 12) or spheres (pi / sqrt 18): the cap of an
/// approach to jamming that has no target solid fraction.
double close_packing_fraction(int dim);

}  // namespace granular::mechanics
