#pragma once
// The quasi-static engine (paper Sec. II, Fig. 1, Appendix I): public API.
//
// Conventions (see docs/engine.md and contact_law.hpp for the reference law):
//  - Units as state.hpp: radii ~ 1, k_n = 1 for the linear law, pressure is p R / k_n.
//  - Stress is COMPRESSION POSITIVE, sigma = (1/V) sum_c f_c (x) l_c, f_c the force i exerts on j.
//  - A strain increment dE is a displacement gradient: x -> (I + dE) x for the cell and,
//    affinely, for every particle (plus the mean spin (dE - dE^T)/2 for rotations when frictional).
//    Only UPPER-triangular dE keeps the cell lower-triangular (box.hpp): every StrainControl
//    built here respects that, and `advance` rejects one that does not.
//  - Degrees of freedom per particle: D translations, plus 1 (2D) or 3 (3D) rotations when
//    mu > 0. Frictionless scenes model no rotation at all (State::rotation is left untouched).
//  - An increment is converged when the net force (and torque / R) of every particle is below
//    `tolerance` times the force scale (the mean contact force, floored by the force that the
//    reference pressure implies), every controlled stress is on target within
//    `stress_tolerance` (relative), and the contact set did not change in the last iteration.
#include <array>
#include <cstdint>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "granular/state.hpp"

namespace granular::mechanics {

/// Normal contact law family.
enum class LawKind { kLinear, kPower };
/// Linear solver used for the Newton correction (one interface, chosen by `--solver`).
enum class SolverKind { kRelaxation, kCg, kLdlt, kCholmod };

/// Name tables shared by parser, help and file attributes.
inline constexpr std::array<std::pair<SolverKind, std::string_view>, 4> kSolverNames{{
    {SolverKind::kRelaxation, "relaxation"},
    {SolverKind::kCg, "cg"},
    {SolverKind::kLdlt, "ldlt"},
    {SolverKind::kCholmod, "cholmod"},
}};
inline constexpr std::array<std::pair<LawKind, std::string_view>, 2> kLawNames{{
    {LawKind::kLinear, "linear"},
    {LawKind::kPower, "power"},
}};
/// Name of a solver / law (as in kSolverNames / kLawNames).
std::string_view to_string(SolverKind s);
std::string_view to_string(LawKind k);
/// Parse a solver / law name; nullopt if unknown.
std::optional<SolverKind> solver_from_string(std::string_view name);
std::optional<LawKind> law_from_string(std::string_view name);

/// How a frictional increment reaches equilibrium (deform and compact --equilibrate). kRelaxation:
/// FIRE from the affine start to the tolerance, Newton only for what it leaves
/// (MechanicsOptions::relaxation_first); kNewton: Newton from the affine start (the paper's Fig. 1
/// loop), FIRE only after cuts; kAuto: relaxation with friction, Newton without.
enum class Equilibrate { kAuto, kRelaxation, kNewton };
inline constexpr std::array<std::pair<Equilibrate, std::string_view>, 3> kEquilibrateNames{{
    {Equilibrate::kAuto, "auto"},
    {Equilibrate::kRelaxation, "relaxation"},
    {Equilibrate::kNewton, "newton"},
}};
std::string_view to_string(Equilibrate e);
std::optional<Equilibrate> equilibrate_from_string(std::string_view name);
/// Whether the engine relaxes first (MechanicsOptions::relaxation_first) for this choice and mu.
bool relaxes_first(Equilibrate e, double mu);

/// How a frictional contact's tangential history is integrated (MechanicsOptions::history).
enum class TangentialHistory { kPerIteration, kPerIncrement };

/// Everything the engine needs to know about the physics and the numerics. Defaults in one place.
struct MechanicsOptions {
  double mu = 0.0;  // Coulomb friction; 0 = frictionless (no rotations), +inf = never slides
  LawKind law = LawKind::kLinear;
  double lambda = 0.0;    // power-law exponent, k_n = C f_n^lambda (used when law == kPower)
  double kt_ratio = 0.8;  // k_t / k_n
  // Reference confining pressure P (p R / k_n). It sets the power law's reference force
  // f_ref = c_d P R^{d-1} (k_n = 1 at f_n = f_ref, see contact_law.hpp) and floors the force
  // scale of the convergence test (unjammed states have vanishing contact forces). Unset (or not
  // positive): f_ref = 1e-4 and the force scale is the mean contact force alone.
  std::optional<double> reference_pressure;
  std::optional<double> reference_force;  // overrides f_ref when given
  // Smoothed first touch (NormalLaw::eps): contacts carrying less than touch_smoothing f_ref get a
  // C^1 force that fades to 0 at an opening eps = touch_smoothing f_ref / k_0. Without it a contact
  // at the edge of opening chatters open/shut between Newton iterates and frictional increments
  // stall at a residual set by its force. 0 = the plain law (contacts exist for overlap > 0 only).
  double touch_smoothing = 1e-3;
  double floor_fraction = 1e-2;  // power-law stiffness floor at f_floor = floor_fraction f_ref

  double tolerance = 1e-6;         // force/torque residual relative to the force scale
  double stress_tolerance = 1e-6;  // |sigma:S - target| relative to max(|target|, p)
  SolverKind solver = SolverKind::kCholmod;
  std::optional<double> solver_tolerance;  // iterative solvers' relative residual (default: cg 1e-10, relaxation 1e-6)
  std::optional<long long> solver_max_iterations;  // default: a multiple of the system size
  int max_iterations = 60;                         // Newton iterations per (sub-)increment before it is cut
  int max_cuts = 10;                               // halvings of a failing increment before giving up
  double max_displacement = 0.05;                  // cap on any particle's move per Newton iteration (x mean R)
  double max_strain_step = 0.02;                   // cap on a controlled strain component per Newton iteration
  double overlap_cap = 0.0;                        // if > 0: also cap moves at this many mean overlaps per iteration
  double skin = 0.4;        // neighbour-list skin (x mean R); must exceed 2 x the per-iteration caps
  double shift = 1e-9;      // diagonal shift for floppy modes (x mean diagonal of K)
  bool line_search = true;  // backtrack on the residual norm when a step makes it worse
  // Add the geometric (initial-stress) stiffness -(f_n / r)(I - n n) of the normal forces to K.
  // It makes K indefinite for rattlers but restores fast Newton convergence near jamming, where
  // the elastic stiffness alone leaves soft modes comparable to f_n / r; off by default because with
  // the residual-norm line search it can stall unjammed configurations. A solver that cannot take
  // the indefinite matrix (CG breakdown, CHOLMOD LL^T) falls back to the elastic K automatically.
  bool geometric_stiffness = false;
  // Relaxation fallback for increments Newton cannot equilibrate (plastic instabilities):
  // frictional ones after `relaxation_after_cuts` halvings, and any pure stress-controlled step
  // (nothing to halve) at once: FIRE damped pseudo-dynamics (at most
  // `relaxation_steps` steps, twice per sub-step) until the residual is below relaxation_handoff
  // x the force scale, then Newton again (engine/fire.hpp). 0 steps: off.
  long long relaxation_steps = 200000;
  int relaxation_after_cuts = 2;
  bool relax_frictionless = false;  // frictionless sub-steps may relax too (deform turns it on)
  // Frictionless: a smoothed-touch contact the Newton step releases to ~zero force gets its secant
  // stiffness (converges a rattler's zero-force contacts in one step instead of x4 per iteration);
  // deform turns it on (engine/active_set.hpp).
  bool touch_release = false;
  double relaxation_handoff = 1e-3;
  // Every sub-step starts with a FIRE relaxation to the tolerance itself (rounds of at most
  // relaxation_first_steps steps, each from rest), and Newton takes over only if it stops short.
  // O(N) per step and no factorisation: for frictional packings it is much faster than the
  // frictional Newton, whose sliding contacts sit on the Coulomb cone's edge at every iterate
  // (docs/engine.md). deform and compact turn it on for frictional runs (Equilibrate::kAuto).
  bool relaxation_first = false;
  long long relaxation_first_steps = 5000;
  // A round's FIRE starts again from rest (masses from the current stiffness, dt and mixing reset)
  // after this many resets of its velocity (power F . v < 0), within the same round's step budget
  // (0: never). A frictional relaxation that resets every ~10 steps is in a cycle that only a fresh
  // start leaves (above); waiting for the end of the round wasted half of all FIRE steps. Measured
  // (FIRE steps over the run, same packings, docs/deform.md "Relaxation first"): 1000 spheres,
  // increments 3e-4 at tolerance 1e-2: 47 033 -> 24 410 (0 / 50); 200 spheres, 1e-3 at 1e-4:
  // 80 508 -> 41 488; 48 and 200 spheres at 1e-4, 1e-6: -15 %; 1000 at 1e-4, 1e-6: +0.7 %.
  // 20 / 30 / 75 / 100 resets: 27.0 k / 27.5 k / 28.9 k / 35.6 k on the first of them.
  long long relaxation_first_cycle_resets = 50;
  // The FIRE mass of a degree of freedom is its stiffness diagonal, at least this fraction of the
  // mean diagonal. Light masses
  // are one source of the cycles above: a sphere with no or one weak contact at the round's start,
  // massed at 1e-2 of the mean, that touches a neighbour during the round is unstable at dt_max
  // (omega^2 = k / m ~ 100 against (2 / dt)^2 = 16). FIRE steps (restart at 50 resets on) with
  // floor 1e-2 / 0.1 / 0.3 / 1: 1000 spheres at 3e-4, 1e-2 (to 1 %): 24 410 / 18 117 / 16 318 / -;
  // 48 at 1e-4, 1e-6: 176 k / 168 k / 194 k / 218 k; 200 at 1e-4, 1e-6: 88 k / 82 k / 88 k / 127 k;
  // 1000 at 1e-4, 1e-6: 50.8 k / 48.3 k / 43.1 k / 30.6 k; 200 at 1e-3, 1e-4: 41.5 k / 43.3 k /
  // 48.7 k / 45.5 k. But at 0.1 one of six 48-sphere triaxial tests (seed 2, 1e-4 at 1e-6) stalls
  // at 5.3 % (residual 4e-4 after every cut and Newton, also when the cut sub-steps were relaxed at
  // 1e-2: the state reached is the hard one), where at 1e-2 all six reach 10 % with every increment
  // converged, in as many steps. compact's frictional relaxations use 0.1 (10 000 spheres at mu 0.1
  // jam in 240 s of CPU, where at 1e-2 they had not after 15 min).
  // With the heavier masses and the predictor below the default is 0.25, the floor of the
  // frictionless relaxations (relax_under_control). Triaxial mu 0.5, 3e-4 at 1e-2, to 5 %, FIRE
  // steps per increment at 10^3 / 10^4 spheres, floor 1e-2 / 0.1 / 0.25 / 0.5: 515 / 459 / 478 /
  // 463 and 1 234 / 944 / 801 / 782, so N^0.38 -> N^0.22 (docs/deform.md "Relaxation first"); the
  // six 48-sphere tests at 1e-4, 1e-6 all reach 10 % at 1e-2, 0.1 and 0.25 (3.43 M / 3.63 M /
  // 3.65 M steps).
  double relaxation_first_mass_floor = 0.25;
  // At each reset of a relaxation-first FIRE round, the particles that each carry more than this
  // share of the negative power (those whose overshoot made FIRE reset) get 4x heavier, up to 64x
  // their starting mass (engine/fire.cpp; the fallback relaxation keeps fixed
  // masses). 0: fixed masses. deform sets 0.05: 10^4 spheres, triaxial,
  // 10 increments at 3e-4 and tol 1e-2: 25 071 -> 9 388 FIRE steps (floor 1e-2); shares 0.005 to 0.2
  // and factors 2 to 10 gave the same within 10 % (1000 spheres).
  double relaxation_heavy_share = 0.0;
  // FIRE's largest and first time steps in the relaxation-first rounds, in units where the masses
  // are the stiffness diagonal (Jacobi). A contact network's modes then have omega^2 <= 2 without
  // friction and <= 4 with it (a tangential mode moves both spheres and both rotations, each at
  // omega^2 = 1 in these units), and FIRE's semi-implicit Euler step is stable for omega dt < 2:
  // dt < 1 with friction. Measured, 1000 spheres, triaxial mu 0.5: resets grow from dt_max 1.0 (148
  // against 109 at 0.5) and FIRE diverges into resets at 1.2 (1580). 0.8 from 0.48 takes 28-40 %
  // fewer FIRE steps than 0.5 from 0.1, but with friction the relaxation's path shapes the result:
  // over 12 packings to 10 % the cheapest setting that agrees with our quasi-static reference gets
  // 1.6x cheaper, and the cheapest that agrees with YADE's curves 1.2x dearer (docs/deform.md,
  // "Relaxation first"). That is no robust gain, so every caller keeps FIRE's classic 0.5 from 0.1.
  double relaxation_first_dt_max = 0.5;
  double relaxation_first_dt_start = 0.1;
  // FIRE's mixing after a restart (alpha_start) and the steps it waits before dt grows again
  // (N_delay), in the relaxation-first rounds. FIRE 2.0 (Guenole et al. 2020) uses 0.25 and 20.
  // Measured, 1000 spheres, triaxial mu 0.5: alpha_start 0.2-0.25 takes a third fewer FIRE steps
  // (48 851 -> 35 678), N_delay 20 a quarter more; with dt_max 0.8 the two gains do not add. Over
  // 12 packings to 10 % alpha_start 0.25 makes the packings dilate further from the quasi-static
  // limit (eps_v 1.6e-3 -> 3.4e-3 at 4e-4 / 5e-2, scatter 2.1e-3): more momentum, more sliding
  // (docs/deform.md, "Relaxation first"). Every caller keeps 0.1 and 5.
  double relaxation_first_alpha_start = 0.1;
  int relaxation_first_delay = 5;
  // A relaxation-first increment that continues the last one's imposed strain (the same, or in
  // proportion c to it) from where it ended starts from the affine motion plus this share (x c) of
  // the last increment's non-affine motion (the particles' displacements and rotations; not the
  // controlled strains). 0: the affine start.
  // deform sets 0.5 (docs/deform.md "The predictor").
  double predictor = 0.0;
  // FIRE steps evaluate forces only and keep of each pair what the next step reads
  // (engine/pair_loop.hpp, Evaluation::kLean). false: every FIRE step is a full evaluation (forces and
  // stiffness), the same bits, slower; tests compare the two.
  bool lean_fire_steps = true;
  // Once at most one particle in 256 is above the tolerance, the relaxation-first FIRE moves those
  // particles and their neighbours (one candidate pair deep) alone, the cell and the rest of the
  // packing held, as long as the pairs it evaluates are at most this share of all; then the whole
  // network is evaluated again and the test is the usual one (engine/fire_region.hpp). 0: never.
  // deform sets 0.25 (docs/engine.md, "FIRE").
  double relaxation_region_share = 0.0;
  int relaxation_first_rounds = 8;
  // Beyond relaxation_first_rounds, rounds go on (up to this many) while each still cuts the
  // residual by a third: a steadily converging soft mode is not a cycle. After two cuts of a
  // sub-step, all of them, steady or not (a rearrangement halving did not cure may need the time).
  int relaxation_first_max_rounds = 32;
  // A sub-step the relaxation leaves short is cut (halved, from the last converged state) and
  // relaxed again; Newton finishes only once it has been cut this many times (or when it imposes
  // no strain, so cannot be cut). Cutting stays on the quasi-static path and costs O(N) per FIRE
  // step, where a frictional Newton iteration at N = 1000 factorises a 6000-unknown LU.
  int relaxation_first_newton_after_cuts = 3;
  // ... and then for at most this many iterations, without the relaxation fallback; and only up to
  // this many unknowns (3000 = 500 frictional spheres): above, each frictional Newton iteration is
  // 1-9 LU factorisations of seconds each, and at 1000 spheres even 10 iterations per cut took many
  // minutes on one increment, so a sub-step FIRE cannot finish after max_cuts halvings ends the
  // increment unconverged (recorded as such) instead.
  int relaxation_first_newton_iterations = 10;
  long relaxation_first_newton_max_unknowns = 3000;
  // A relaxed sub-step that halving does not bring closer (after two cuts, and after Newton where
  // Newton may finish) is kept if it misses the tolerances by at most this factor, and the
  // increment is recorded unconverged with its residual: the miss is then not the step size but a
  // slow local mechanism (1000 spheres at 4 % strain: a cluster of four nearly unloaded spheres,
  // contact forces 1e-5 to 1e-10 against a mean of 3e-4, creeping at dt_max through 40 rounds with the residual
  // at 2e-5..1e-4, the same at 1/1024 of the increment), and rolling back stalls the whole run on it.
  // 0: never keep (every miss is rolled back).
  double relaxation_accept_factor = 100.0;
  int threads = 1;  // OpenMP threads for assembly/residual (0 = all)
  // deform and compact work on the particles renumbered along a space-filling curve
  // (granular/spatial_order.hpp) from this many particles on, and give them back in the input's
  // order, so that the contact loops read neighbouring memory. Measured (triaxial mu 0.5, one
  // thread): no gain at 10^4 spheres within the machine's +-20 % run-to-run noise
  // (2.9-3.7 ms per FIRE step either way), 7 % less time with 12 % more FIRE steps at 8 x 10^4.
  // Below the threshold the input order is kept, and with it every smaller run's bits.
  int spatial_order_from = 20000;
  // How a frictional contact's tangential history is integrated over an increment: restarted from
  // every Newton iterate (the friction law then integrates along the iteration path, so a sliding
  // contact whose contact points move back unloads elastically at once), or kept from the start of
  // the increment (a total-increment return map, which must first undo the slip accumulated by
  // earlier iterations where the Newton matrix is wrong).
  TangentialHistory history = TangentialHistory::kPerIteration;
  // Where the pair loop's 2-thread cut falls, as a fraction of the pairs, instead of where the
  // threads' measured times put it: the cut changes no bits, and tests pin it to show that.
  std::optional<double> pair_slice_cut;
};

/// One stress-controlled strain mode: the cell strains by e * mode (e unknown) so that
/// sigma : weight == target. mode must be upper-triangular.
template <int D>
struct StressTarget {
  Mat<D> mode = Mat<D>::Zero();    // strain direction B (displacement gradient)
  Mat<D> weight = Mat<D>::Zero();  // stress functional S (sigma : S = sum_ab sigma_ab S_ab)
  double target = 0.0;             // wanted value of sigma : S (compression positive)
};

/// What one increment imposes: a strain increment on some components, stress targets on others.
template <int D>
struct StrainControl {
  Mat<D> imposed = Mat<D>::Zero();          // imposed (upper-triangular) strain increment
  std::vector<StressTarget<D>> controlled;  // unknown strain modes and their stress targets

  /// No strain, nothing controlled: re-equilibrate the current cell.
  static StrainControl fixed();
  /// Isotropic volumetric strain e I keeps p = tr(sigma)/D = P (compaction).
  static StrainControl isotropic_pressure(double P);
  /// Axial strain dE(D-1,D-1) = d_axial imposed; every lateral normal stress sigma_aa = P held by
  /// its own lateral strain dE(a,a) (the standard triaxial test; 2D: biaxial).
  static StrainControl triaxial(double d_axial, double P);
  /// Axial strain imposed; one isotropic lateral strain holds the mean pressure p = P.
  static StrainControl triaxial_mean_pressure(double d_axial, double P);
  /// Simple shear dE(0, D-1) = d_gamma (x moves with z in 3D, with y in 2D); isotropic volumetric
  /// strain holds p = P.
  static StrainControl simple_shear(double d_gamma, double P);
};

/// Outcome of one call to `advance` (one requested increment, possibly done in sub-steps).
template <int D>
struct IncrementResult {
  bool converged = false;           // false: the state is the last converged (or kept) sub-step (recorded, not thrown)
  int kept = 0;                     // sub-steps kept unconverged (MechanicsOptions::relaxation_accept_factor)
  int iterations = 0;               // Newton iterations, all sub-steps and attempts
  long long solver_iterations = 0;  // linear-solver iterations (1 per solve for direct solvers)
  double solver_seconds = 0.0;      // time inside the linear solver (factorisation + solves)
  double seconds = 0.0;             // wall time of the whole call
  double residual = 0.0;            // final max force/torque residual / force scale
  double stress_error = 0.0;        // final max relative error of the controlled stresses
  double force_scale = 0.0;         // the force scale the residual is relative to
  int substeps = 0;                 // sub-steps the increment was done in
  int cuts = 0;                     // times a failing sub-step was halved
  long long relaxation_steps = 0;   // FIRE steps of the relaxation fallback (0: Newton alone)
  long long region_steps = 0;       // of those, the steps that moved a region alone (relaxation_region_share)
  int contacts = 0;                 // contacts at the end
  int contacts_made = 0;            // contacts that exist at the end but not at the start
  int contacts_broken = 0;          // contacts that existed at the start but not at the end
  double fraction_done = 0.0;       // fraction of the requested imposed strain applied (1 if converged)
  Mat<D> applied = Mat<D>::Zero();  // total strain increment applied, imposed + controlled
  std::string message;              // why it did not converge, empty otherwise
};

/// Macroscopic observables of a state (all computed from State::contacts as stored).
template <int D>
struct Measures {
  Mat<D> stress = Mat<D>::Zero();     // compression positive
  double pressure = 0.0;              // tr(sigma) / D
  Vec<D> principal = Vec<D>::Zero();  // principal stresses, descending (sigma_1 first)
  double stress_ratio = 0.0;          // (sigma_1 - sigma_D) / p (0 when p <= 0)
  double deviator = 0.0;              // sigma_1 - sigma_D
  double volume = 0.0;                // cell volume (area in 2D)
  double solid_fraction = 0.0;
  int particles = 0;
  int contacts = 0;                // contacts with f_n > 0
  double z = 0.0;                  // 2 N_c / N over all particles
  int rattlers = 0;                // recursively: < D+1 force-bearing contacts (mu = 0), < 2 (mu > 0)
  int floating_clusters = 0;       // connected non-rattler groups that do not span the cell
  int floating_particles = 0;      // particles in those groups
  int contacts_nonrattler = 0;     // contacts between load-bearing particles
  double z_nonrattler = 0.0;       // 2 N_c' / N' over load-bearing particles (rattlers excluded)
  double sliding_fraction = 0.0;   // sliding contacts / contacts
  Mat<D> fabric = Mat<D>::Zero();  // sum n (x) n / N_c (trace 1)
  double mean_overlap = 0.0;       // mean overlap / mean radius of the pair
  double max_overlap = 0.0;        // largest overlap / smaller radius of the pair
  double mean_normal_force = 0.0;
  double max_force_residual = 0.0;   // largest |net force| on a particle (absolute)
  double max_torque_residual = 0.0;  // largest |net torque| / R (absolute; 0 when frictionless)
  double max_cone_ratio = 0.0;       // largest |f_t| / (mu f_n) (<= 1 + 1e-12 always)
};

/// Per-particle load-bearing classification of a state (what `measure` counts).
struct Classification {
  std::vector<std::uint8_t> rattler;   // 1 if rattler (recursive rule)
  std::vector<int> cluster;            // connected component of non-rattlers, -1 for rattlers
  std::vector<std::uint8_t> floating;  // 1 if in a component that does not span the cell
  int rattlers = 0;
  int floating_clusters = 0;
  int floating_particles = 0;
};

template <int D>
class Workspace;

/// Advance `state` by one increment: impose control.imposed (+ the controlled modes), then Newton-
/// iterate to equilibrium. On success the state holds the new converged configuration with its
/// contacts; on failure (after max_cuts halvings) it holds the last converged sub-step and
/// result.converged is false. A near miss that cutting does not cure may be kept instead
/// (MechanicsOptions::relaxation_accept_factor): the strain advances, result.converged is false. Never throws for
/// non-convergence; throws std::invalid_argument for an invalid control (non-upper-triangular mode, or non-finite
/// values).
template <int D>
IncrementResult<D> advance(State<D>& state, const StrainControl<D>& control, const MechanicsOptions& options,
                           Workspace<D>& workspace);

/// Outcome of relax_fixed_cell.
struct RelaxResult {
  bool balanced = false;      // max residual <= tolerance x force scale
  bool unloaded = false;      // stopped early: the pressure fell below `unloaded_below`
  long long steps = 0;        // FIRE steps
  double residual = 0.0;      // max residual / force scale at the end
  double pressure = 0.0;      // p at the end
  double stress_error = 0.0;  // max relative error of the controlled stresses (relax_under_control)
};

/// Relax `state` at fixed cell by FIRE (damped pseudo-dynamics on the out-of-balance forces, the
/// engine's relaxation, engine/fire.hpp) until the residual is below `tolerance` x the
/// force scale, at most `max_steps` steps, or, if `unloaded_below` > 0, until p < unloaded_below
/// (an unjammed packing on its way to zero load: relaxing it to the end is not needed to know it
/// does not carry that pressure). For unjammed frictionless packings, where equilibrium is an
/// energy minimisation with contacts made and broken all the time: a step costs one force
/// evaluation, where Newton needs a factorisation per iterate and hundreds of iterates. Stores the
/// contacts of the end state. Frictionless only (throws std::invalid_argument for mu > 0).
template <int D>
RelaxResult relax_fixed_cell(State<D>& state, const MechanicsOptions& options, Workspace<D>& workspace,
                             double tolerance, long long max_steps, double unloaded_below = 0.0);

/// The same relaxation with stress targets: the controlled strains of `control` (no imposed part)
/// move with their stress residuals, as the cell of a barostat does, until both the force residual
/// and the controlled stresses' relative error are below `tolerance`. For a packing near jamming
/// taken to a pressure: the enthalpy minimum Newton must otherwise find through many contact
/// changes (compact.cpp's final stage).
template <int D>
RelaxResult relax_under_control(State<D>& state, const StrainControl<D>& control, const MechanicsOptions& options,
                                Workspace<D>& workspace, double tolerance, long long max_steps,
                                double unloaded_below = 0.0);

/// Make the stored contacts consistent with the geometry: detect contacts, set normal forces from
/// the overlaps, keep stored tangential forces (rotated, on the cone). No motion.
template <int D>
void refresh_contacts(State<D>& state, const MechanicsOptions& options, Workspace<D>& workspace);

/// Observables of a state (its stored contacts and forces), including the force/torque residuals.
template <int D>
Measures<D> measure(const State<D>& state, const MechanicsOptions& options);

/// Rattlers (recursive rule) and floating clusters of a state.
template <int D>
Classification classify(const State<D>& state, const MechanicsOptions& options);

/// advance's predictor memory (MechanicsOptions::predictor): the imposed strain of the last whole
/// increment and each particle's non-affine displacement and rotation in it. Empty `u`: none.
template <int D>
struct PredictorMemory {
  Mat<D> imposed = Mat<D>::Zero();
  std::vector<Vec<D>> u;
  std::vector<Rot<D>> rot;  // empty when frictionless
};

namespace engine {
template <int D>
struct WorkspaceState;
template <int D>
struct WorkspaceAccess;
}  // namespace engine

/// Reusable buffers, neighbour list, factorisation and step-size memory of the engine. One per
/// running simulation; not thread-safe; cheap to construct.
template <int D>
class Workspace {
 public:
  Workspace();
  ~Workspace();
  Workspace(Workspace&&) noexcept;
  Workspace& operator=(Workspace&&) noexcept;
  /// Sub-step size memory of `advance`, as a fraction of the requested increment (1 = whole).
  /// Halved on a cut, grown back (x2) after sub-steps that converge easily.
  double substep_fraction = 1.0;
  /// The predictor memory, to carry over a fresh workspace (a deform snapshot): without it the
  /// next increment starts from the affine motion alone, and a run's path depended on where its
  /// snapshots fell.
  PredictorMemory<D> predictor_memory() const;
  /// Restore it for `ended_at`, the state its increment ended in (the next increment predicts only
  /// from there).
  void set_predictor_memory(const PredictorMemory<D>& memory, const State<D>& ended_at);

 private:
  friend struct engine::WorkspaceAccess<D>;
  std::unique_ptr<engine::WorkspaceState<D>> state_;
};

extern template class Workspace<2>;
extern template class Workspace<3>;

}  // namespace granular::mechanics
