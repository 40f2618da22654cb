// Physics of deform: equilibrium, stress control, Coulomb cone and overlaps at every
// converged increment; objectivity; exact resume; the trends of Figs. 12-14 and 17-20 on small
// seeded ensembles. Margins are stated next to each assertion with what was measured.
#include <gtest/gtest.h>

#include <set>
#include <tuple>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <numeric>
#include <random>

#include "fixtures.hpp"
#include "granular/deform/run_file.hpp"
#include "granular/mechanics/solvers.hpp"

using namespace granular;
using namespace granular::deform;
using granular::deform_test::packing;
using granular::deform_test::PackingRecipe;

namespace {

template <int D>
double mean_over(const std::vector<Row<D>>& rows, double from, double to, double Row<D>::*field) {
  double s = 0.0;
  int n = 0;
  for (const auto& r : rows)
    if (r.time >= from - 1e-12 && r.time <= to + 1e-12) s += r.*field, ++n;
  return n ? s / n : NAN;
}

template <int D, class F>
double mean_of(const std::vector<Row<D>>& rows, double from, double to, F f) {
  double s = 0.0;
  int n = 0;
  for (const auto& r : rows)
    if (r.time >= from - 1e-12 && r.time <= to + 1e-12) s += f(r), ++n;
  return n ? s / n : NAN;
}

template <int D>
const Row<D>& at(const std::vector<Row<D>>& rows, double t) {
  const Row<D>* best = &rows.front();
  for (const auto& r : rows)
    if (std::abs(r.time - t) < std::abs(best->time - t)) best = &r;
  return *best;
}

// The equilibrium checks (force and torque balance, controlled stresses, stress symmetry, Coulomb
// cone, overlaps), on every converged row of a run.
template <int D>
void check_rows(const DeformOptions& o, const std::vector<Row<D>>& rows, int n_particles, bool hydrostatic_start) {
  const double P = o.pressure_for(D);
  int converged = 0;
  for (const auto& r : rows) {
    if (!r.converged) continue;
    ++converged;
    const auto& m = r.measures;
    SCOPED_TRACE("step " + std::to_string(r.step));
    // Force and torque balance (independently re-measured from the stored contacts).
    EXPECT_LE(r.residual, o.mechanics.tolerance);
    EXPECT_LE(m.max_force_residual, o.mechanics.tolerance * r.force_scale * (1 + 1e-9));
    EXPECT_LE(m.max_torque_residual, o.mechanics.tolerance * r.force_scale * (1 + 1e-9));
    // Controlled stresses on target.
    const double st = std::max(10 * o.stress_tolerance_used(), 1e-9);
    if (r.step == 0 && hydrostatic_start) {
      for (int a = 0; a < D; ++a) EXPECT_NEAR(m.stress(a, a), P, st * P);  // hydrostatic start
      EXPECT_LT(m.stress_ratio, 10 * st);
    } else if (r.step == 0) {
      // Documented fallback (docs/deform.md): consolidation to P I failed, the input's cell shape
      // is kept and only p = P is held.
      EXPECT_NEAR(m.pressure, P, st * P);
    } else if (o.mode != Mode::kTriaxial) {
      EXPECT_NEAR(m.pressure, P, st * P);
    } else {
      for (int a = 0; a < D - 1; ++a) EXPECT_NEAR(m.stress(a, a), P, st * P);
    }
    // Stress symmetric up to the torque balance and the overlaps: sum_c l x f = sum_i torque_i -
    // sum_c delta_c n x f_t,c (the lever arms are the radii, |l| = R_i + R_j - delta), so
    // |sigma_ab - sigma_ba| <= (sum of torques + mu sum_c delta_c f_n,c) / V.
    const double asym = (m.stress - m.stress.transpose()).cwiseAbs().maxCoeff();
    const double overlap_term =
        std::isfinite(o.mechanics.mu) ? o.mechanics.mu * m.max_overlap * m.contacts * m.mean_normal_force : INFINITY;
    EXPECT_LE(asym,
              (n_particles * o.mechanics.tolerance * r.force_scale * 2.0 + overlap_term) / m.volume * 1.5 + 1e-15);
    // Coulomb cone.
    if (o.mechanics.mu > 0) EXPECT_LE(m.max_cone_ratio, 1.0 + 1e-9);
    // Nearly rigid: overlaps below a few tenths of a percent of R at P = 4e-5 (6e-5 in 2D).
    EXPECT_LT(m.max_overlap, 3e-3);
    EXPECT_TRUE(m.stress.allFinite());
  }
  EXPECT_GE(converged, static_cast<int>(rows.size()) * 9 / 10) << "too many increments did not converge";
}

// The same state rigidly rotated by R, a rotation that maps the loading onto itself (2D: 180
// degrees, for simple shear; 3D: 180 degrees about z, for triaxial compression). The rotated cell
// vectors R a, R b (R c) are re-based into the lower-triangular form the engine keeps (a row whose
// diagonal entry turned negative is negated: the same lattice), positions are wrapped into it,
// contact image shifts recomputed from the rotated branch vectors, and tangential forces and
// (3D) rotation vectors rotated.
template <int D>
State<D> rotated_copy(const State<D>& s0, const Mat<D>& R) {
  State<D> s = s0;
  Mat<D> H = s0.box.edges() * R.transpose();
  for (int a = 0; a < D; ++a)
    if (H(a, a) < 0) H.row(a) *= -1.0;
  s.box.set_edges(H);
  for (int i = 0; i < s.size(); ++i) s.position[i] = s.box.wrap(R * s0.position[i]);
  if constexpr (D == 3)
    for (auto& r : s.rotation) r = R * r;
  for (auto& c : s.contacts) {
    const Vec<D> l = R * (s0.position[c.j] + s0.box.shift_vector(c.shift) - s0.position[c.i]);
    const Vec<D> f = s.box.to_fractional(l - (s.position[c.j] - s.position[c.i]));
    for (int a = 0; a < D; ++a) c.shift[a] = static_cast<int>(std::lround(f[a]));
    c.tangential_force = R * c.tangential_force;
  }
  return s;
}
// The loading-symmetric rotation of each dimension (see rotated_copy).
template <int D>
Mat<D> symmetric_rotation() {
  Mat<D> R = -Mat<D>::Identity();
  if constexpr (D == 3) R(2, 2) = 1.0;
  return R;
}
// Row 0 of a run with options o: the packing consolidated at P I with the run's friction (its
// contact history included), taken from the run's initial snapshot.
template <int D>
State<D> consolidated(const State<D>& s, DeformOptions o) {
  o.strain = o.increment;
  State<D> row0, t = s;
  Observer<D> obs;
  obs.snapshot = [&](const State<D>& st, const Cursor<D>&, SnapshotKind k) {
    if (k == SnapshotKind::kInitial) row0 = st;
  };
  const auto r = run_deform<D>(o, t, obs);
  if (!r.consolidated) throw std::runtime_error("consolidation failed: " + r.consolidation_message);
  return row0;
}

// Ensemble-mean curve helper: value of f at strain t, averaged over runs.
template <int D, class F>
double ensemble_at(const std::vector<std::vector<Row<D>>>& runs, double t, F f) {
  double s = 0.0;
  for (const auto& rows : runs) s += f(at(rows, t));
  return s / runs.size();
}
template <int D, class F>
double ensemble_mean(const std::vector<std::vector<Row<D>>>& runs, double from, double to, F f) {
  double s = 0.0;
  for (const auto& rows : runs) s += mean_of(rows, from, to, f);
  return s / runs.size();
}

const auto kEv = [](const auto& r) { return r.volumetric_strain; };
const auto kRatio = [](const auto& r) { return r.measures.stress_ratio; };
const auto kZ = [](const auto& r) { return r.measures.z; };
const auto kPhi = [](const auto& r) { return r.measures.solid_fraction; };

}  // namespace

// ------------------------------------------------------------------------------------------------
// Both ways to equilibrium (--equilibrate): relaxation first (the default with friction) and
// Newton first (the paper's loop). The balance, cone and stress targets of every row are checked
// from the stored contacts by check_rows, not taken from the engine's own convergence flag.
class EquilibrateWays : public ::testing::TestWithParam<Equilibrate> {};
INSTANTIATE_TEST_SUITE_P(DeformPhysics, EquilibrateWays,
                         ::testing::Values(Equilibrate::kRelaxation, Equilibrate::kNewton), [](const auto& info) {
                           return std::string(info.param == Equilibrate::kNewton ? "Newton" : "Relaxation");
                         });

TEST_P(EquilibrateWays, EveryConvergedIncrementIsInEquilibrium3DTriaxial) {
  const State<3>& s = packing<3>({48, 1});
  DeformOptions o;
  o.mode = Mode::kTriaxial;
  o.mechanics.mu = 0.5;
  o.strain = 0.01;
  o.increment = 5e-4;
  o.equilibrate = GetParam();
  State<3> st = s;
  const auto res = run_deform<3>(o, st);
  ASSERT_TRUE(res.reached) << res.message;
  check_rows<3>(o, res.rows, st.size(), res.consolidated);
  // Relaxation first did relax (the option reached the engine).
  long long fire = 0;
  for (const auto& r : res.rows) fire += r.relaxation_steps;
  if (GetParam() == Equilibrate::kRelaxation) EXPECT_GT(fire, 0);
  // Axial strain accumulates the imposed compression. The recorded strain is the sum of each
  // increment's F - I, and an increment the engine cut into sub-steps a_1 + ... + a_k = 1
  // composes to prod (I + a_i dE) = I + dE + sum_{i<j} a_i a_j dE^2 + ..., where
  // sum_{i<j} a_i a_j = (1 - sum a_i^2) / 2 < 1/2: at most increment^2 / 2 per increment off the sum.
  const double n_incr = o.strain / o.increment;
  EXPECT_NEAR(res.rows.back().strain(2, 2), -o.strain, n_incr * o.increment * o.increment / 2 + 1e-12);
  EXPECT_NEAR(res.rows.back().time, o.strain, 1e-15);
}

// With relaxation first, --tolerance is the relaxation's stop too: a looser balance costs fewer FIRE
// steps (measured, 48 spheres to 2 %: 133 000 at 1e-4 against 250 000 at 1e-6) and is still met,
// checked from the stored contacts. (The relaxation stops at the force tolerance for the forces and
// torques and at the stress tolerance for the controlled stresses; were it to stop at the smaller
// of the two, a looser force tolerance would change nothing.)
TEST(DeformPhysics, LooserToleranceRelaxesLessAndIsMet) {
  const State<3>& s = packing<3>({48, 1});
  long long steps[2] = {0, 0};
  const double tol[2] = {1e-6, 1e-4};
  for (int k = 0; k < 2; ++k) {
    DeformOptions o;
    o.mode = Mode::kTriaxial;
    o.mechanics.mu = 0.5;
    o.mechanics.tolerance = tol[k];
    o.strain = 2e-3;
    o.increment = 1e-4;
    State<3> st = s;
    const auto res = run_deform<3>(o, st);
    ASSERT_TRUE(res.reached) << res.message;
    check_rows<3>(o, res.rows, st.size(), res.consolidated);
    for (const auto& r : res.rows) steps[k] += r.relaxation_steps;
  }
  EXPECT_LT(steps[1], 0.8 * steps[0]) << steps[1] << " vs " << steps[0];
}

// A FIRE round that keeps resetting its velocity is in a cycle (a frictional relaxation: the power
// changes sign every ~10 steps and dt shrinks). A low mass floor causes it (at 1e-2 of the mean
// stiffness diagonal a light sphere that touches a neighbour during the round is unstable at
// dt_max; compact floors at 0.1, deform at 0.25), and a round starts again from rest after 50
// resets (relaxation_first_cycle_resets). The restart alone (floor 1e-2) and the restart with the
// floor 0.1 must meet the tolerance at every increment in fewer FIRE steps than FIRE with neither
// (floor 1e-2, no restart): here 22 254 -> 13 458 with the restart alone; in the benchmarks 2.6x
// fewer at 1000 spheres, increments 3e-4, tolerance 1e-2.
TEST(DeformPhysics, FireCycleFixesMeetTheToleranceInFewerSteps) {
  const State<3>& s = packing<3>({48, 1});
  struct Case {
    double floor;
    long long resets;
    long long steps = 0;
  };
  std::vector<Case> cases{{1e-2, 0}, {1e-2, 50}, {0.1, 50}};
  for (auto& c : cases) {
    DeformOptions o;
    o.mode = Mode::kTriaxial;
    o.mechanics.mu = 0.5;
    o.mechanics.tolerance = 1e-4;
    o.mechanics.relaxation_first_mass_floor = c.floor;
    o.mechanics.relaxation_first_cycle_resets = c.resets;
    // The cycle restart and the floor themselves: the heavier masses (deform's default) leave FIRE
    // too few resets to restart after (tests/mechanics_physics/test_heavier_masses.cpp).
    o.mechanics.relaxation_heavy_share = 0.0;
    // And the affine start: from deform's predictor no round of this run reaches 50 resets, so the
    // restart changes nothing (12 343 FIRE steps with it and without; 11 860 at floor 0.1) and the
    // test would measure nothing.
    o.mechanics.predictor = 0.0;
    o.strain = 1e-2;
    o.increment = 3e-4;
    State<3> st = s;
    const auto res = run_deform<3>(o, st);
    ASSERT_TRUE(res.reached) << res.message;
    check_rows<3>(o, res.rows, st.size(), res.consolidated);
    for (const auto& r : res.rows) c.steps += r.relaxation_steps;
    std::printf("mass floor %g, restart after %lld resets: %lld FIRE steps\n", c.floor, c.resets, c.steps);
  }
  EXPECT_LT(cases[1].steps, 0.8 * cases[0].steps) << "no cycle was restarted: the test no longer exercises it";
  EXPECT_LT(cases[2].steps, 0.8 * cases[0].steps);
}

// A sub-step the relaxation leaves short is cut and relaxed again; Newton (a linear solve per
// iteration) only once it has been cut relaxation_first_newton_after_cuts times. With a FIRE budget
// too small for a whole 1e-3 increment (one round of 400 steps), cutting alone must still reach the
// strain, every increment in equilibrium, without a single linear solve; with the threshold at 0,
// Newton takes over at once (which at N = 1000 spends minutes in SparseLU on one sub-step). Rounds
// beyond the budget while the residual still falls steadily (relaxation_first_max_rounds) make the
// cuts unnecessary. Above relaxation_first_newton_max_unknowns Newton never takes over.
TEST(DeformPhysics, ShortRelaxationIsCutBeforeNewtonTakesOver) {
  const State<3>& s = packing<3>({48, 1});
  struct Case {
    int newton_after, max_rounds;
    long newton_max_unknowns = 3000;
    long long solves = 0;
    int cuts = 0;
  };
  // The last: Newton allowed at once but not at this size (48 spheres = 288 unknowns > 100).
  std::vector<Case> cases{{100, 1}, {0, 1}, {100, 32}, {0, 1, 100}};
  for (auto& c : cases) {
    DeformOptions o;
    o.mode = Mode::kTriaxial;
    o.mechanics.mu = 0.5;
    o.strain = 3e-3;
    o.increment = 1e-3;
    o.mechanics.relaxation_first_steps = 400;
    // The hand-over logic alone, on FIRE without the cycle restart, the higher mass floor or the
    // heavier masses: a cycle restart (50 resets) inside a 400-step round spends the round's steps
    // accelerating from rest again, and a higher mass floor slows the few light spheres that a
    // 400-step round then leaves short at any sub-step size: the budget is then not "merely short"
    // but too short. The heavier masses do the same to the spheres they make heavier.
    o.mechanics.relaxation_first_cycle_resets = 0;
    o.mechanics.relaxation_first_mass_floor = 1e-2;
    o.mechanics.relaxation_heavy_share = 0.0;
    o.mechanics.relaxation_first_rounds = 1;
    o.mechanics.relaxation_first_max_rounds = c.max_rounds;
    o.mechanics.relaxation_first_newton_after_cuts = c.newton_after;
    o.mechanics.relaxation_first_newton_max_unknowns = c.newton_max_unknowns;
    State<3> st = s;
    const auto res = run_deform<3>(o, st);
    ASSERT_TRUE(res.reached) << "newton after " << c.newton_after << " cuts, " << c.max_rounds
                             << " rounds: " << res.message;
    check_rows<3>(o, res.rows, st.size(), res.consolidated);
    for (std::size_t r = 1; r < res.rows.size(); ++r) {  // row 0: the consolidation (no strain to cut)
      // A budget that is merely short is cured by halving: no sub-step is kept unconverged there.
      EXPECT_TRUE(res.rows[r].converged) << "step " << res.rows[r].step << ": " << res.rows[r].message;
      c.solves += res.rows[r].solver_iterations;
      c.cuts += res.rows[r].cuts;
    }
    std::printf("newton after %d cuts, at most %d rounds: %d cuts, %lld linear solves\n", c.newton_after, c.max_rounds,
                c.cuts, c.solves);
  }
  EXPECT_GT(cases[0].cuts, 0) << "the FIRE budget was enough: the test no longer exercises the cut";
  EXPECT_EQ(cases[0].solves, 0) << "Newton ran although the cut sub-steps relaxed";
  EXPECT_GT(cases[1].solves, 0) << "Newton never took over with the threshold at 0 cuts";
  EXPECT_LT(cases[2].cuts, cases[0].cuts) << "steady rounds beyond the budget did not replace cuts";
  EXPECT_EQ(cases[2].solves, 0);
  EXPECT_EQ(cases[3].solves, 0) << "Newton ran above relaxation_first_newton_max_unknowns";
}

// A miss that halving does not cure is kept (the strain advances, the increment is flagged with its
// residual) instead of stalling the run (one that halving cures is never kept: see the test above). Scene: a tolerance
// below the round-off floor of the relaxation (48 spheres reach ~1e-11 relative, whatever the
// sub-step), the natural "cutting does not help" case; at 1000 spheres the same rule carries the
// 1e-4 reference past a creeping cluster of nearly unloaded spheres (docs/deform.md,
// "Non-convergence").
TEST(DeformPhysics, NearMissThatCuttingCannotCureIsKeptAndFlagged) {
  const State<3>& s = packing<3>({48, 1});
  auto run = [&](double factor, double strain) {
    DeformOptions o;
    o.mode = Mode::kTriaxial;
    o.mechanics.mu = 0.5;
    o.strain = strain;
    o.increment = 1e-3;
    o.mechanics.tolerance = 1e-12;
    o.mechanics.relaxation_first_steps = 2000;
    o.mechanics.relaxation_first_rounds = 2;
    o.mechanics.relaxation_first_max_rounds = 2;
    o.mechanics.relaxation_first_newton_max_unknowns = 0;
    o.mechanics.max_cuts = 3;
    o.mechanics.relaxation_steps = 2000;  // row 0 (no strain to cut) ends in the fallback
    o.max_stalled = 1;
    o.mechanics.relaxation_accept_factor = factor;
    State<3> st = s;
    return std::make_pair(o, run_deform<3>(o, st));
  };
  const auto [o, kept] = run(100.0, 2e-3);
  ASSERT_TRUE(kept.reached) << kept.message;
  int flagged = 0;
  for (std::size_t r = 1; r < kept.rows.size(); ++r) {
    const auto& row = kept.rows[r];
    if (row.converged) continue;
    ++flagged;
    SCOPED_TRACE("step " + std::to_string(row.step));
    EXPECT_NE(row.message.find("kept unconverged"), std::string::npos) << row.message;
    EXPECT_GT(row.residual, o.mechanics.tolerance);  // honest: the row says it missed
    EXPECT_LE(row.residual, o.mechanics.relaxation_accept_factor * o.mechanics.tolerance);
    // The stored state itself is within the accepted miss (re-measured from its contacts).
    EXPECT_LE(row.measures.max_force_residual,
              o.mechanics.relaxation_accept_factor * o.mechanics.tolerance * row.force_scale * (1 + 1e-9));
    for (int a = 0; a < 2; ++a) EXPECT_NEAR(row.measures.stress(a, a), o.pressure_for(3), 1e-6 * o.pressure_for(3));
  }
  EXPECT_GT(flagged, 0) << "the tolerance was met: the test no longer exercises the kept sub-step";
  const auto [o0, rolled] = run(0.0, 1e-3);
  EXPECT_FALSE(rolled.reached) << "without keeping, a miss below round-off should stall the run";
}

TEST(DeformPhysics, EveryConvergedIncrementIsInEquilibrium2DShear) {
  const State<2>& s = packing<2>({64, 3, 0.86});
  DeformOptions o;
  o.mode = Mode::kSimpleShear;
  o.mechanics.mu = 0.3;
  o.strain = 0.01;
  o.increment = 5e-4;
  State<2> st = s;
  const auto res = run_deform<2>(o, st);
  ASSERT_TRUE(res.reached) << res.message;
  check_rows<2>(o, res.rows, st.size(), res.consolidated);
  EXPECT_NEAR(res.rows.back().strain(0, 1), o.strain, 1e-3 * o.strain);  // shear strain is what was imposed
}

TEST(DeformPhysics, PowerLawContactsAndMeanPressureTriaxial) {
  const State<3>& s = packing<3>({48, 1});
  DeformOptions o;
  o.mode = Mode::kTriaxialMeanPressure;
  o.mechanics.mu = 0.15;
  o.mechanics.law = mechanics::LawKind::kPower;
  o.mechanics.lambda = 1.0 / 3.0;
  o.strain = 0.005;
  o.increment = 5e-4;
  State<3> st = s;
  const auto res = run_deform<3>(o, st);
  ASSERT_TRUE(res.reached) << res.message;
  check_rows<3>(o, res.rows, st.size(), res.consolidated);
}

// Row 0 (consolidation to P I) runs with the test's friction and the input's contact history, so
// a frictionally prepared loose packing keeps its density. 48 spheres jammed at mu_prep = 0.3
// (compaction approach only): measured phi 0.5396 as prepared, 0.5423 after consolidation at
// mu = 0.3 (q/p 0.61 -> 0); consolidated without friction it went to 0.7405 with Z = 12. The
// prepared packing itself depends on the machine's round-off (CPU, BLAS), and so does how much it
// settles: 0.5475 -> 0.5530 on a Skylake-X with the reference BLAS, 0.5501 -> 0.5607 there with
// serial OpenBLAS. The margin, 0.02, is a tenth of what the frictionless consolidation does
// (+0.20), so the test still fails if friction is dropped. The figures above are from a
// Newton-first compaction; with the compaction relaxing first (compact's default with friction):
// prepared at 0.5636, 0.5687 after consolidation.
TEST(DeformPhysics, FrictionalConsolidationKeepsThePreparedDensity) {
  const State<3>& s = packing<3>({48, 1, 0.66, 0.3, 0});
  mechanics::MechanicsOptions mo;
  mo.mu = 0.3;
  mo.reference_pressure = default_pressure(3);
  const double phi_prep = mechanics::measure(s, mo).solid_fraction;
  DeformOptions o;
  o.mode = Mode::kTriaxial;
  o.mechanics.mu = 0.3;
  o.strain = 5e-4;
  o.increment = 5e-4;
  State<3> st = s;
  const auto res = run_deform<3>(o, st);
  ASSERT_TRUE(res.consolidated) << res.consolidation_message;
  ASSERT_FALSE(res.rows.empty());
  const double phi0 = res.rows.front().measures.solid_fraction;
  std::printf("phi as prepared %.4f, after consolidation at mu 0.3 %.4f\n", phi_prep, phi0);
  EXPECT_NEAR(phi0, phi_prep, 0.02);
  check_rows<3>(o, {res.rows.front()}, st.size(), true);
}

// ------------------------------------------------------------------------------------------------
// Objectivity of the step itself: the engine's residual g, its Newton matrix K and the
// stress of a frictional sheared state transform as they must under a rigid rotation Q of the
// whole state (cell, positions, rotations, tangential forces and their reference history):
// g' = Q_b g, K' = Q_b K Q_b^T, sigma' = Q sigma Q^T, with Q_b = diag(Q, Q) per sphere (rotations
// are pseudo-vectors, proper Q) and diag(Q, 1) per disk. Any rotation will do here (the cell
// becomes a general parallelepiped; no strain is imposed), so a generic one is used.
namespace {
template <int D>
State<D> rigidly_rotated(const State<D>& s0, const Mat<D>& Q, bool rotate_history = true) {
  State<D> s = s0;
  s.box.set_edges(s0.box.edges() * Q.transpose());                        // cell vectors (rows) rotated
  for (int i = 0; i < s.size(); ++i) s.position[i] = Q * s0.position[i];  // fractional coordinates kept
  if constexpr (D == 3)
    for (auto& r : s.rotation) r = Q * r;
  if (rotate_history)
    for (auto& c : s.contacts) c.tangential_force = Q * c.tangential_force;
  return s;
}

template <int D>
void check_step_objectivity(const State<D>& jammed, const Mat<D>& Q) {
  constexpr int nd = D + kRotDofs<D>;
  // A frictional state with tangential history: 2 increments of 5e-4 of the test's loading.
  DeformOptions o;
  o.mode = D == 3 ? Mode::kTriaxial : Mode::kSimpleShear;
  o.mechanics.mu = 0.5;
  o.strain = 1e-3;
  o.increment = 5e-4;
  State<D> s0 = jammed;
  const auto res = run_deform<D>(o, s0);
  ASSERT_TRUE(res.reached) << res.message;
  int sliding = 0;
  double f_max = 0.0, ft_max = 0.0;
  for (const auto& c : s0.contacts) {
    sliding += c.sliding;
    f_max = std::max(f_max, c.normal_force);
    ft_max = std::max(ft_max, c.tangential_force.norm());
  }
  ASSERT_GT(ft_max, 0.1 * f_max) << "the state must carry tangential forces";
  // Linearisation point: displaced from s0 by 1e-6 R (translations and rotations), history at s0,
  // so every contact has a relative displacement Delta != 0 since its reference.
  State<D> s1 = s0;
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-1e-6, 1e-6);
  for (int i = 0; i < s1.size(); ++i) {
    for (int a = 0; a < D; ++a) s1.position[i][a] += u(rng);
    for (int a = 0; a < kRotDofs<D>; ++a) s1.rotation[i][a] += u(rng);
  }
  mechanics::MechanicsOptions mo = o.mechanics;
  mo.reference_pressure = o.pressure_for(D);
  auto eval = [&](const State<D>& at, const State<D>& ref, Eigen::VectorXd& g) {
    State<D> t = at;
    mechanics::Workspace<D> ws;
    return Eigen::MatrixXd(mechanics::stiffness_matrix(t, mo, ws, &g, &ref));
  };
  Eigen::VectorXd g, gr, gw;
  const Eigen::MatrixXd K = eval(s1, s0, g);
  const Eigen::MatrixXd Kr = eval(rigidly_rotated(s1, Q), rigidly_rotated(s0, Q), gr);
  const int n = s1.size();
  ASSERT_EQ(K.rows(), n * nd);
  ASSERT_EQ(Kr.rows(), n * nd);
  Eigen::MatrixXd Qb = Eigen::MatrixXd::Zero(n * nd, n * nd);
  for (int i = 0; i < n; ++i) {
    Qb.block<D, D>(i * nd, i * nd) = Q;
    if constexpr (D == 3) Qb.block<D, D>(i * nd + D, i * nd + D) = Q;
    else Qb(i * nd + D, i * nd + D) = 1.0;
  }
  // The same state with every coordinate moved by about the round-off a rotation makes (eps_mach |x|):
  // how sensitive g and K are to round-off alone.
  auto jittered = [&](const State<D>& s, std::uint64_t seed) {
    State<D> t = s;
    std::mt19937_64 r(seed);
    std::uniform_real_distribution<double> v(-1.0, 1.0);
    for (auto& x : t.position)
      for (int a = 0; a < D; ++a) x[a] += v(r) * std::numeric_limits<double>::epsilon() * x.norm();
    return t;
  };
  Eigen::VectorXd gj;
  const Eigen::MatrixXd Kj = eval(jittered(s1, 11), jittered(s0, 12), gj);
  const double dgj = (gj - g).cwiseAbs().maxCoeff(), dKj = (Kj - K).cwiseAbs().maxCoeff();
  const double dg = (gr - Qb * g).cwiseAbs().maxCoeff();
  const double dK = (Kr - Qb * K * Qb.transpose()).cwiseAbs().maxCoeff();
  const double geo = f_max / 2.0;  // the geometric (initial-stress) entries of K, f / r
  // Stress of the stored contacts, and its invariants.
  const auto m = mechanics::measure(s0, mo), mr = mechanics::measure(rigidly_rotated(s0, Q), mo);
  const double dsig = (mr.stress - Q * m.stress * Q.transpose()).cwiseAbs().maxCoeff() / m.pressure;
  std::printf(
      "%dD: %d sliding of %zu contacts, |g|max %.3e, max |g' - Q g| %.3e (round-off alone %.3e), "
      "max |K' - Q K Q^T| %.3e (round-off alone %.3e; |K|max %.3e, f_max/r %.3e), max |sigma' - Q sigma Q^T| / p "
      "%.3e\n",
      D, sliding, s0.contacts.size(), g.cwiseAbs().maxCoeff(), dg, dgj, dK, dKj, K.cwiseAbs().maxCoeff(), geo, dsig);
  // Bounds. A term that did not transform (a frame-bound vector, a rotation treated as a polar
  // vector) would show at the size of what it carries: f_t ~ f_max in g, f / r in the geometric
  // entries of K. What transforms correctly differs by round-off only, which is not always small in
  // K: the stiffness of a smoothed-touch contact, k_0 (delta + eps) / eps, is known to
  // k_0 eps_mach L / eps ~ 2e-8 (eps ~ 1e-7 R, L ~ 10 R), and the direction trial / |trial| of a
  // sliding contact with a small trial force to eps_mach L k_t / |trial|. So K is compared with its
  // own round-off sensitivity (the jittered copy). Measured (one BLAS thread):
  // 2D (64 disks, 15 of 98 contacts sliding): g 7.6e-15 (jitter 2.7e-14), K 9.7e-9 (jitter 4.2e-9;
  // with touch_smoothing = 0, at 0.7 rad: 3.3e-15), sigma 4.5e-16 p; 3D (48 spheres, 7 of 114 sliding): g 6.5e-15
  // (1.8e-14), K 6.5e-11 (2.7e-10), sigma 7.3e-16 p.
  EXPECT_LT(dg, std::max(30.0 * dgj, 1e-12 * f_max));
  EXPECT_LT(dg, 1e-9 * f_max);
  EXPECT_LT(dK, std::max(30.0 * dKj, 1e-13 * K.cwiseAbs().maxCoeff()));
  EXPECT_LT(dK, 1e-3 * geo);
  EXPECT_LT(dsig, 1e-12);
  EXPECT_NEAR(mr.pressure, m.pressure, 1e-12 * m.pressure);
  EXPECT_NEAR(mr.stress_ratio, m.stress_ratio, 1e-12);
  EXPECT_NEAR(mr.stress.determinant(), m.stress.determinant(), 1e-12 * std::abs(m.stress.determinant()));
  // The check can fail: tangential history left in the old frame is visible in g at O(f_t).
  eval(rigidly_rotated(s1, Q, false), rigidly_rotated(s0, Q, false), gw);
  EXPECT_GT((gw - Qb * g).cwiseAbs().maxCoeff(), 1e-3 * ft_max) << "an unrotated history should spoil g";
}
}  // namespace

TEST(DeformPhysics, StepIsObjectiveResidualStiffnessAndStress) {
  {
    const double t = 2.5;  // beyond 90 degrees: an unrotated f_t, turned into the new tangent line, flips sign
    Mat<2> Q;
    Q << std::cos(t), -std::sin(t), std::sin(t), std::cos(t);
    check_step_objectivity<2>(packing<2>({64, 3, 0.86}), Q);
  }
  {
    const Vec<3> axis = Vec<3>(1.0, 2.0, 3.0).normalized();
    const Mat<3> Q = Eigen::AngleAxisd(0.7, axis).toRotationMatrix();
    check_step_objectivity<3>(packing<3>({48, 1}), Q);
  }
}

// A rigid rotation of the whole assembly changes no stress invariant, along a run. The
// step itself is objective to round-off (StepIsObjectiveResidualStiffnessAndStress); what a run
// adds is the path, and frictional paths amplify round-off:
//  - Frictionless: the equilibrium of an increment is a minimum of the enthalpy, unique away from
//    instabilities, and it carries no history but the positions, so the rotated copy follows the
//    same path: p, q/p, eps_v, the contact count and R sigma R^T agree to 1e-9 (eps_v 1e-12).
//    Measured (one BLAS thread, 40 increments of 5e-4 to 2 %, tolerance 1e-9): 3D (48
//    spheres, triaxial) every row, max |d q/p| 1.8e-12; 2D (64 disks, simple shear) 40 of 41 rows,
//    max 6e-11 there (Newton paths differing from row 16 on, 821 vs 348 iterations, and meeting
//    again), while at row 26 (1.3 %) the copies took neighbouring equilibria of an
//    instability (132 vs 133 contacts, |d q/p| 8.1e-5, |d eps_v| 5.7e-9) and were together again
//    at the next row. On a Skylake-X (reference BLAS) the 3D copies agreed to 1e-9 for 32
//    of 41 rows and then took different branches at row 32 (|d q/p| up to 0.23). Asserted: >= 75 %
//    of the rows agree to 1e-9, the rows up to the first split (|d q/p| >= 1e-3 or |d eps_v| >=
//    1e-6) are >= 75 % of the run, and after it the curves differ by no more than two
//    realizations. A frictional run fails the first: 2-3 of 21 rows agree to 1e-9 (3D, mu = 0.5,
//    4 seeds).
//  - Frictional: the tangential history restarts at every Newton iterate (engine/contact_network.hpp,
//    restart_history), so an increment's equilibrium depends on the Newton path, and the path on
//    round-off wherever a discrete decision (stick/slip, opening, a line-search trial, a cut) falls
//    the other way. Measured, 48 spheres, triaxial mu = 0.5, 5e-4 per increment, 4 seeds, the
//    rotated copy and 3-6 copies with every coordinate moved by up to 1e-14: the first increment
//    lands on the same equilibrium in every case (|d q/p| <= 1.1e-9 at tolerance 1e-6 and 1e-9:
//    two convergents of the same isolated root), later ones do not (2nd increment: up to 0.044, 3rd:
//    up to 0.47). 2D simple shear at mu = 0.3 (64 disks) is worse: already the first increment ends
//    on another equilibrium (|d q/p| 7.6e-3 for the rotated copy, 2e-3 to 0.17 for jittered ones),
//    which is why the frictional case here is 3D. Neither the total-increment return map
//    (TangentialHistory::kPerIncrement: the first 2D increment did not converge in 2440
//    iterations and 11 cuts) nor contact pairs sorted by particle ids (the unrotated 3D run itself
//    moved by 0.28 in q/p at the 4th increment, from summation order alone) made the paths
//    reproducible.
//    So the frictional run is held to: the first increment agrees to 1e-7 (the equilibrium is
//    the same root; 100 x the measured worst), and over the run (1 %) the rotated copy is no
//    farther from the original than two independent realizations are from each other, sqrt(2)
//    sigma_ens, with sigma_ens the seed-to-seed standard deviation measured with
//    RotationAgainstTheEnsembleScatter (4 seeds, mean over the strain axis): q/p 0.214,
//    eps_v 1.17e-3. Measured for seed 1: RMS differences 0.135 (q/p) and 1.2e-4 (eps_v); over the
//    4 seeds 0.061-0.135 and 1.2e-4-3.1e-4; jittered copies 0.08-0.18 and 0.9e-4-8.3e-4 (measured
//    with tolerance 1e-6, the deform default used here).
template <int D>
void check_frictionless_rotation(const State<D>& packed) {
  SCOPED_TRACE(std::to_string(D) + "D frictionless");
  DeformOptions o;
  o.mode = D == 2 ? Mode::kSimpleShear : Mode::kTriaxial;
  o.mechanics.mu = 0.0;
  o.mechanics.tolerance = 1e-9;
  o.increment = 5e-4;
  // Newton lands on the energy minimum to round-off, so the two copies agree row by row; a
  // relaxation stops anywhere within the tolerance of it, along a path the summation order shapes.
  o.equilibrate = Equilibrate::kNewton;
  const Mat<D> R = symmetric_rotation<D>();
  const State<D> a = consolidated(packed, o);
  const State<D> b = rotated_copy(a, R);
  o.strain = 0.02;
  const auto ra = deform_test::run<D>(o, a), rb = deform_test::run<D>(o, b);
  ASSERT_TRUE(ra.reached && rb.reached) << ra.message << " / " << rb.message;
  ASSERT_EQ(ra.rows.size(), rb.rows.size());
  // Rows that agree to round-off, and the prefix of rows that stay on the same path (at most a
  // neighbouring equilibrium of the same instability apart: |d q/p| < 1e-3, |d eps_v| < 1e-6).
  // Past an instability the two copies may take different branches, and from there they are two
  // realizations (measured on a Skylake-X, 3D: rows 0-31 agree to 1e-9, at row 32, 1.6 % strain,
  // the copies part, |d q/p| up to 0.23 after; on the machine the test was written on they never
  // parted by more than 1e-3). So after the split the curves are held to the two-realization bound
  // of the frictional check below (sqrt(2) sigma_ens: 0.303 in q/p, 1.65e-3 in eps_v). That
  // sigma_ens was measured for mu = 0.5; the frictionless seed-to-seed scatter has not been
  // measured, so this bound is borrowed, and is loose if frictionless scatter is smaller.
  double worst = 0.0, worst_ev = 0.0, after_q2 = 0.0, after_ev2 = 0.0;
  int same = 0, coherent = 0, after = 0;
  bool split = false;
  for (size_t k = 0; k < ra.rows.size(); ++k) {
    const auto &x = ra.rows[k].measures, &y = rb.rows[k].measures;
    const double dq = std::abs(y.stress_ratio - x.stress_ratio);
    const double dev = std::abs(rb.rows[k].volumetric_strain - ra.rows[k].volumetric_strain);
    const bool agree = std::abs(y.pressure - x.pressure) <= 1e-9 * x.pressure && dq <= 1e-9 && dev <= 1e-12 &&
                       (R * x.stress * R.transpose() - y.stress).cwiseAbs().maxCoeff() <= 1e-9 * x.pressure &&
                       x.contacts == y.contacts;
    same += agree;
    worst = std::max(worst, dq);
    worst_ev = std::max(worst_ev, dev);
    split = split || !(dq < 1e-3 && dev < 1e-6);
    if (!split) {
      ++coherent;
    } else {
      ++after;
      after_q2 += dq * dq;
      after_ev2 += dev * dev;
    }
  }
  const double rms_q = after ? std::sqrt(after_q2 / after) : 0.0, rms_ev = after ? std::sqrt(after_ev2 / after) : 0.0;
  std::printf(
      "%dD frictionless: %d of %zu rows agree to 1e-9, the first %d on the same path; max |d q/p| %.2e, max |d eps_v| "
      "%.2e;"
      " after the split RMS %.3f, %.2e\n",
      D, same, ra.rows.size(), coherent, worst, worst_ev, rms_q, rms_ev);
  const int n_rows = static_cast<int>(ra.rows.size());
  EXPECT_GE(same, n_rows * 3 / 4);      // objective to round-off until an instability
  EXPECT_GE(coherent, n_rows * 3 / 4);  // ... and the paths part late, if at all
  EXPECT_LT(rms_q, 0.303);
  EXPECT_LT(rms_ev, 1.65e-3);
}

// Frictional 3D triaxial (mu = 0.5): original and rotated copy from the consolidated state; RMS
// differences of the q/p and eps_v curves over the run, and the first increment's difference.
struct RotationRun {
  double first_dq = 0, rms_q = 0, rms_ev = 0;
  std::vector<Row<3>> rows;
};
RotationRun frictional_rotation(std::uint64_t seed, double strain) {
  DeformOptions o;
  o.mode = Mode::kTriaxial;
  o.mechanics.mu = 0.5;
  o.increment = 5e-4;
  const Mat<3> R = symmetric_rotation<3>();
  const State<3> a = consolidated(packing<3>({48, seed}), o);
  o.strain = strain;
  auto ra = deform_test::run<3>(o, a), rb = deform_test::run<3>(o, rotated_copy(a, R));
  EXPECT_TRUE(ra.reached && rb.reached) << ra.message << " / " << rb.message;
  RotationRun out;
  const size_t n = std::min(ra.rows.size(), rb.rows.size());
  if (n < 2) return out;
  out.first_dq = std::abs(ra.rows[1].measures.stress_ratio - rb.rows[1].measures.stress_ratio);
  for (size_t k = 0; k < n; ++k) {
    out.rms_q += std::pow(ra.rows[k].measures.stress_ratio - rb.rows[k].measures.stress_ratio, 2);
    out.rms_ev += std::pow(ra.rows[k].volumetric_strain - rb.rows[k].volumetric_strain, 2);
  }
  out.rms_q = std::sqrt(out.rms_q / n);
  out.rms_ev = std::sqrt(out.rms_ev / n);
  out.rows = std::move(ra.rows);
  return out;
}

TEST(DeformPhysics, RigidRotationChangesNoInvariant) {
  check_frictionless_rotation<2>(packing<2>({64, 3, 0.86}));
  check_frictionless_rotation<3>(packing<3>({48, 1}));
  const double sigma_q = 0.214, sigma_ev = 1.17e-3;  // seed-to-seed scatter (see above)
  const auto r = frictional_rotation(1, 0.01);
  std::printf(
      "3D mu 0.5 seed 1: first increment |d q/p| %.2e; over 1 %%: RMS d q/p %.3f (bound %.3f), RMS d eps_v %.2e (bound "
      "%.2e)\n",
      r.first_dq, r.rms_q, std::sqrt(2.0) * sigma_q, r.rms_ev, std::sqrt(2.0) * sigma_ev);
  EXPECT_LT(r.first_dq, 1e-7);
  EXPECT_LT(r.rms_q, std::sqrt(2.0) * sigma_q);
  EXPECT_LT(r.rms_ev, std::sqrt(2.0) * sigma_ev);
}

// The measurement behind the bounds above, and the claim itself over four realizations: for seeds
// 1-4, the rotated copy's RMS differences and the seed-to-seed standard deviation of the original
// runs' curves, averaged over the strain axis; every seed's rotated copy lands on the same first
// equilibrium and stays closer to its original than two realizations are to each other
// (sqrt(2) sigma_ens, with the sigma_ens measured here). Measured: sigma_ens 0.185 (q/p), 1.10e-3
// (eps_v); the rotated copies' RMS differences 0.0015-0.033 and 0.8e-6-1.0e-5; about 20 s.
TEST(DeformPhysics, RotationAgainstTheEnsembleScatter) {
  std::vector<RotationRun> runs;
  for (std::uint64_t seed : {1, 2, 3, 4}) {
    runs.push_back(frictional_rotation(seed, 0.01));
    std::printf("seed %d: first increment |d q/p| %.2e, RMS d q/p %.4f, RMS d eps_v %.3e\n", int(seed),
                runs.back().first_dq, runs.back().rms_q, runs.back().rms_ev);
  }
  for (const auto& r : runs) ASSERT_GE(r.rows.size(), 2u) << "a run stopped before its first increment";
  size_t n = runs[0].rows.size();
  for (const auto& r : runs) n = std::min(n, r.rows.size());
  double sq = 0, se = 0;
  for (size_t k = 0; k < n; ++k) {
    double mq = 0, me = 0, vq = 0, ve = 0;
    for (const auto& r : runs) mq += r.rows[k].measures.stress_ratio, me += r.rows[k].volumetric_strain;
    mq /= runs.size(), me /= runs.size();
    for (const auto& r : runs)
      vq += std::pow(r.rows[k].measures.stress_ratio - mq, 2), ve += std::pow(r.rows[k].volumetric_strain - me, 2);
    sq += std::sqrt(vq / (runs.size() - 1)), se += std::sqrt(ve / (runs.size() - 1));
  }
  std::printf("seed-to-seed sigma over %zu rows: q/p %.4f, eps_v %.3e\n", n, sq / n, se / n);
  for (size_t k = 0; k < runs.size(); ++k) {
    SCOPED_TRACE("seed " + std::to_string(k + 1));
    EXPECT_LT(runs[k].first_dq, 1e-7);
    EXPECT_LT(runs[k].rms_q, std::sqrt(2.0) * sq / n);
    EXPECT_LT(runs[k].rms_ev, std::sqrt(2.0) * se / n);
  }
}

// Resume from a checkpoint file written at a snapshot repeats the uninterrupted run bit for bit,
// frictionless and with friction (tangential history, sliding flags and rotations in the file).
// With order_from = 1 the engine works on renumbered particles (spatial_order.hpp), renumbered
// again at every snapshot: the resumed run must renumber exactly as the uninterrupted one did.
void check_resume(double mu, int order_from = mechanics::MechanicsOptions{}.spatial_order_from) {
  SCOPED_TRACE("mu " + std::to_string(mu) + ", spatial order from " + std::to_string(order_from));
  const State<2>& s0 = packing<2>({64, 3, 0.86});
  DeformOptions o;
  o.mode = Mode::kSimpleShear;
  o.mechanics.mu = mu;
  o.mechanics.spatial_order_from = order_from;
  o.strain = 0.0012;
  o.increment = 1e-4;
  o.snapshot_every = 4;
  State<2> full = s0;
  const auto ref = run_deform<2>(o, full);
  ASSERT_GE(ref.rows.size(), 10u) << "the run stopped before the checkpoint: " << ref.message;

  // The same run, recording the checkpoint written at step 8 (as main does), then "killed".
  io::FileModel base;
  base.radius = s0.radius;
  base.parameters = option_parameters(o, 2);
  RunRecorder<2> rec(base);
  io::FileModel checkpoint;
  Observer<2> obs;
  obs.increment = [&](const Row<2>& r) { rec.add_row(r); };
  obs.snapshot = [&](const State<2>& st, const Cursor<2>& c, SnapshotKind) {
    rec.add_snapshot(st, c);
    if (c.step == 8) checkpoint = rec.model();
  };
  State<2> first = s0;
  run_deform<2>(o, first, obs);
  ASSERT_FALSE(checkpoint.frames.empty());
  checkpoint.complete = false;
  const auto path = std::filesystem::temp_directory_path() / ("granular_resume_" + std::to_string(::getpid()) + ".h5");
  io::write_file(path, checkpoint, {true});
  auto rp = resume_point<2>(io::read_file(path), path.string());
  std::filesystem::remove(path);
  EXPECT_EQ(rp.cursor.step, 8);
  EXPECT_EQ(rp.model.observables.at("pressure").rows(), 9u);
  State<2> resumed = rp.state;
  const auto res = run_deform<2>(o, resumed, {}, &rp.cursor);
  EXPECT_EQ(res.reached, ref.reached);
  ASSERT_EQ(res.rows.size(), ref.rows.size() - 9);
  for (size_t k = 0; k < res.rows.size(); ++k) {
    const auto &x = res.rows[k], &y = ref.rows[k + 9];
    SCOPED_TRACE("row " + std::to_string(y.step));
    EXPECT_EQ(x.step, y.step);
    EXPECT_EQ(x.time, y.time);
    EXPECT_EQ(x.strain, y.strain);
    EXPECT_EQ(x.measures.stress, y.measures.stress);
    EXPECT_EQ(x.volumetric_strain, y.volumetric_strain);
    EXPECT_EQ(x.measures.fabric, y.measures.fabric);
    EXPECT_EQ(x.iterations, y.iterations);
    EXPECT_EQ(x.residual, y.residual);
    EXPECT_EQ(x.converged, y.converged);
  }
  ASSERT_EQ(resumed.size(), full.size());
  for (int i = 0; i < full.size(); ++i) {
    EXPECT_EQ(resumed.position[i], full.position[i]);
    EXPECT_EQ(resumed.rotation[i], full.rotation[i]);
  }
  ASSERT_EQ(resumed.contacts.size(), full.contacts.size());
  for (size_t c = 0; c < full.contacts.size(); ++c) {
    EXPECT_EQ(resumed.contacts[c].normal_force, full.contacts[c].normal_force);
    EXPECT_EQ(resumed.contacts[c].tangential_force, full.contacts[c].tangential_force);
    EXPECT_EQ(resumed.contacts[c].sliding, full.contacts[c].sliding);
  }
}

TEST(DeformPhysics, ResumeFromCheckpointIsBitForBit) {
  check_resume(0.0);
  check_resume(0.3);
  check_resume(0.3, /*order_from=*/1);
}

// The working order is invisible: a frictionless triaxial run on particles renumbered along the
// space-filling curve gives every row and every particle (in the caller's numbering) as the run
// in the input order does (the equilibria are the same minima; only summation orders differ),
// and its contacts in the caller's numbering.
TEST(DeformPhysics, SpatialOrderIsInvisible) {
  const State<3>& s0 = packing<3>({48, 1});
  DeformOptions o;
  o.mode = Mode::kTriaxial;
  o.mechanics.tolerance = 1e-9;
  o.increment = 5e-4;
  o.strain = 0.003;
  o.equilibrate = Equilibrate::kNewton;  // the same minimum to round-off (a relaxation: to the tolerance)
  State<3> plain = s0, ordered = s0;
  o.mechanics.spatial_order_from = 1 << 30;
  const auto a = run_deform<3>(o, plain);
  o.mechanics.spatial_order_from = 1;
  const auto b = run_deform<3>(o, ordered);
  ASSERT_TRUE(a.reached && b.reached) << a.message << " / " << b.message;
  ASSERT_EQ(a.rows.size(), b.rows.size());
  for (size_t k = 0; k < a.rows.size(); ++k) {
    const auto &x = a.rows[k].measures, &y = b.rows[k].measures;
    EXPECT_LT((x.stress - y.stress).cwiseAbs().maxCoeff(), 1e-9 * x.pressure) << "row " << k;
    EXPECT_EQ(x.contacts, y.contacts) << "row " << k;
  }
  double worst = 0.0;
  for (int i = 0; i < s0.size(); ++i) worst = std::max(worst, (plain.position[i] - ordered.position[i]).norm());
  // Measured 1.2e-7 R (the softest particle's position is known only to about tolerance x its
  // compliance); a particle under another's number would be off by radii.
  EXPECT_LT(worst, 1e-6);
  ASSERT_EQ(plain.contacts.size(), ordered.contacts.size());
  auto keys = [](const State<3>& s) {
    std::set<std::tuple<int, int, int, int, int>> k;
    for (const auto& c : s.contacts) k.insert({c.i, c.j, c.shift[0], c.shift[1], c.shift[2]});
    return k;
  };
  EXPECT_EQ(keys(plain), keys(ordered));
}

// Least-squares slope d eps_v / d gamma of one run over the rows with time in [from, to].
double dilatancy_rate(const std::vector<Row<3>>& rows, double from, double to) {
  double n = 0, st = 0, se = 0, stt = 0, ste = 0;
  for (const auto& r : rows)
    if (r.time >= from - 1e-12 && r.time <= to + 1e-12) {
      n += 1, st += r.time, se += r.volumetric_strain, stt += r.time * r.time, ste += r.time * r.volumetric_strain;
    }
  return n > 2 ? (n * ste - st * se) / (n * stt - st * st) : NAN;
}
// Ensemble mean and standard error of the runs' dilatancy rates.
std::pair<double, double> rate_mean_se(const std::vector<std::vector<Row<3>>>& runs, double from, double to,
                                       const char* label) {
  std::vector<double> r;
  for (const auto& rows : runs) r.push_back(dilatancy_rate(rows, from, to));
  const double m = std::accumulate(r.begin(), r.end(), 0.0) / r.size();
  double v = 0;
  for (double x : r) v += (x - m) * (x - m);
  const double se = r.size() > 1 ? std::sqrt(v / (r.size() - 1) / r.size()) : NAN;
  std::printf("%s d eps_v/d gamma over [%g, %g]: per run", label, from, to);
  for (double x : r) std::printf(" %+.3f", x);
  std::printf("; mean %+.3f, standard error %.3f\n", m, se);
  return {m, se};
}

// Figs. 12-14: simple shear of dense 48-sphere packings at mu = 0.3, 0.5 (2 realizations, to 4 %)
// and mu = 0 (4 realizations, to 8 %: frictionless runs are cheap, and their eps_v needs them).
// Measured (relaxation first with friction, 55 s on one core): eps_v(4 %) -0.0022 / +0.0118 /
// +0.0139 and q/p over [2 %, 4 %] 0.403 / 0.980 / 1.050 for mu = 0 / 0.3 / 0.5; Z 6.0 -> 4.35 (mu 0.3)
// and 4.08 (mu 0.5) at 1 %, 4.52 / 4.08 after; dilatancy rates r0 = -0.054 (se 0.116),
// r3 = +0.309, r5 = +0.375 (se 0.094).
//
// Frictionless dilatancy, as measured (one BLAS thread; seeds 1-6 to 12 % and mu = 0.5
// seeds 1-6 to 6 %, same recipe): a frictionless eps_v(gamma) is a random walk of discrete events,
// not a smooth curve. Between instabilities (Newton-only increments) it dilates a little; every
// jump larger than 2e-3 in one increment is a compaction, and every one happened in an increment
// that needed the relaxation fallback (FIRE at p = P: the unstable packing re-jams denser). Over
// 12 %, Newton increments summed to +0.0002 ... +0.038 per seed and FIRE increments to -0.004 ...
// -0.089; seed 5 lost 0.088 in one increment at 1.45 % (phi 0.637 -> 0.696, q/p 0.28 -> 2.26,
// in 62 653 FIRE steps after 800 000 in the increment before: the 48 monodisperse spheres partly
// ordered) and then dilated back slowly (rate +0.77 over [2, 4 %]). So the dilatancy rate of one
// 48-sphere run over a 2 % window scatters by sd 0.39 over seeds 1-6 (0.11 over seeds 1-4), over
// [2, 8 %] by 0.15 (seeds 1-4), while a mu = 0.5
// run dilates smoothly at 0.267 (sd 0.086 over 6 seeds, every seed 0.17-0.37). A bound on the
// change over [2 %, 4 %] of the 2-seed mean (< max(0.5 x the mu = 0.5 change, 2e-3)) would
// therefore be chance: the standard error of that mean is 0.006, three times such a bound (two
// builds of the engine gave 0.0027 and -0.0002 with the same seeds).
// The test asks instead, with the rates' ensemble mean r and standard error se:
//  - mu = 0 flat within its scatter: |r0| <= 3 se0 over [2 %, 8 %] (measured r0 = +0.025,
//    se0 = 0.073: 0.34 se0; 3 se0 is the two-sided 94 % level of Student's t with 3 dof);
//  - and far from the frictional rate: r0 < r5 / 2, r5 over [2 %, 4 %] (measured r5 = 0.270 from
//    seeds 1, 2). This is the one that fails if frictionless shear dilated like the frictional one;
//    its margin is 1.5 se0, so a change that re-draws the chaotic paths (round-off order) fails it
//    with a probability of the order of 10 %: the cure then is more realizations, not a wider
//    bound. 145 s CPU on one core.
TEST(DeformPhysics, FrictionDilatancyStrengthAndCoordination) {
  const double gmax = 0.04, gmax0 = 0.08;
  const std::vector<double> mus{0.0, 0.3, 0.5};
  std::vector<std::vector<std::vector<Row<3>>>> runs(mus.size());
  for (std::uint64_t seed : {1, 2, 3, 4}) {
    const State<3>& s = packing<3>({48, seed});
    for (size_t k = 0; k < mus.size(); ++k) {
      if (mus[k] > 0 && seed > 2) continue;
      DeformOptions o;
      o.mode = Mode::kSimpleShear;
      o.mechanics.mu = mus[k];
      o.strain = mus[k] > 0 ? gmax : gmax0;
      o.increment = 5e-4;
      auto r = deform_test::run<3>(o, s);
      EXPECT_TRUE(r.reached) << r.message;
      runs[k].push_back(std::move(r.rows));
    }
  }
  std::vector<double> ev_end, ev_early, ratio, z0, z1, zlate;
  for (size_t k = 0; k < mus.size(); ++k) {
    ev_end.push_back(ensemble_at<3>(runs[k], gmax, kEv));
    ev_early.push_back(ensemble_at<3>(runs[k], 0.01, kEv));
    ratio.push_back(ensemble_mean<3>(runs[k], 0.02, gmax, kRatio));
    z0.push_back(ensemble_at<3>(runs[k], 0.0, kZ));
    z1.push_back(ensemble_at<3>(runs[k], 0.01, kZ));
    zlate.push_back(ensemble_mean<3>(runs[k], 0.02, gmax, kZ));
    std::printf(
        "mu %.1f (%zu runs): ev(1%%) %+.4f ev(%g) %+.4f  q/p [2%%,%g] %.3f  Z0 %.2f Z(1%%) %.2f Z[2%%,%g] %.2f\n",
        mus[k], runs[k].size(), ev_early[k], gmax, ev_end[k], gmax, ratio[k], z0[k], z1[k], gmax, zlate[k]);
  }
  // Dilatancy rises with mu, from the start.
  EXPECT_GT(ev_end[2], ev_end[1]);
  EXPECT_GT(ev_end[1], ev_end[0]);
  EXPECT_GT(ev_early[2], 0.0);
  EXPECT_GT(ev_early[1], 0.0);
  // Stress ratio rises with mu; frictionless packings still have a finite macroscopic friction.
  EXPECT_GT(ratio[2], ratio[1]);
  EXPECT_GT(ratio[1], ratio[0]);
  EXPECT_GT(ratio[0], 0.05);
  // mu = 0: no dilatancy once steady, within the ensemble scatter, and far below the frictional rate.
  const auto [r0, se0] = rate_mean_se(runs[0], 0.02, gmax0, "mu 0.0");
  rate_mean_se(runs[1], 0.02, gmax, "mu 0.3");
  const auto [r5, se5] = rate_mean_se(runs[2], 0.02, gmax, "mu 0.5");
  EXPECT_LE(std::abs(r0), 3.0 * se0);
  EXPECT_LT(r0, 0.5 * r5);
  EXPECT_GT(r5, 0.0);
  // Z drops within the first 1 % strain, then fluctuates about a level (Fig. 14).
  for (size_t k = 1; k < mus.size(); ++k) {
    EXPECT_LT(z1[k], z0[k] - 0.3);
    EXPECT_LT(std::abs(zlate[k] - z1[k]), 0.5 * (z0[k] - z1[k]));
  }
}

// Per realization f(rows), then the ensemble mean and its standard error; prints all of them on one
// line (the ensemble tests quote these lines in their comments).
template <class F>
std::pair<double, double> ensemble_stats(const std::vector<std::vector<Row<3>>>& runs, F f, const char* what) {
  std::vector<double> v;
  for (const auto& rows : runs) v.push_back(f(rows));
  const double m = std::accumulate(v.begin(), v.end(), 0.0) / v.size();
  double var = 0;
  for (double x : v) var += (x - m) * (x - m);
  const double se = std::sqrt(var / (v.size() - 1) / v.size());
  std::printf("%-28s", what);
  for (double x : v) std::printf(" %+.4f", x);
  std::printf("  mean %+.4f se %.4f\n", m, se);
  return {m, se};
}

// The loose/dense ensembles of Figs. 17-20: each seed's 48-sphere dense packing (frictionless
// compaction with shear cycles) and loose one (jammed by frictional compaction at mu_prep, approach
// only), both run with o.
struct LooseDense {
  std::vector<std::vector<Row<3>>> loose, dense;
};
LooseDense run_loose_and_dense(const DeformOptions& o, double mu_prep, const std::vector<std::uint64_t>& seeds) {
  LooseDense runs;
  for (std::uint64_t seed : seeds) {
    auto d = deform_test::run<3>(o, packing<3>({48, seed}));
    auto l = deform_test::run<3>(o, packing<3>({48, seed, 0.66, mu_prep, 0}));
    EXPECT_TRUE(d.reached) << "dense seed " << seed << ": " << d.message;
    EXPECT_TRUE(l.reached) << "loose seed " << seed << ": " << l.message;
    EXPECT_TRUE(d.consolidated && l.consolidated) << "seed " << seed;
    runs.dense.push_back(std::move(d.rows));
    runs.loose.push_back(std::move(l.rows));
  }
  return runs;
}

// Highest stress ratio from 0.5 % strain on (past the elastic rise).
double peak_ratio(const std::vector<Row<3>>& rows) {
  double pk = 0;
  for (const auto& r : rows)
    if (r.time >= 0.005) pk = std::max(pk, r.measures.stress_ratio);
  return pk;
}

// Figs. 17-20: triaxial compression (sigma_2 = sigma_3 = P, mu = 0.15) of loose and dense packings,
// 48 spheres, 4 realizations each (seeds 1-4), to 5 % in increments of 5e-4. Loose: jammed by
// frictional compaction at mu_prep = mu = 0.15 (approach only; row 0 consolidates with friction, so
// it stays loose); dense: frictionless compaction with shear cycles. The test asks the ensemble:
// one realization's strength trends do not hold on another machine (its round-off takes another
// path). With relaxation first in deform and in the loose packings' compaction (compact's default
// with friction) the 8 runs take 22 s on one core. Measured (per seed; mean, standard error):
//   phi0 loose 0.579 0.581 0.590 0.600 (0.587) -> 0.596 at 5 %; dense 0.620 0.613 0.621 0.619 (0.618) -> 0.608
//   eps_v(5 %) loose -0.0026 -0.0223 -0.0178 -0.0133 (-0.0140, 0.0042); dense +0.0139 +0.0270 +0.0173 +0.0069 (+0.0163,
//   0.0042) q/p [1, 2.5 %] loose 0.501 0.298 0.662 0.789 (0.562, 0.106); dense 0.663 0.913 0.777 0.505 (0.714, 0.086)
//   dense peak - q/p [4, 5 %]: 0.130 0.241 0.177 0.089 (0.159, 0.033)
// Not shown by this recipe: the loose packing's monotonic hardening (q/p [4, 5 %] - [0.5, 1.5 %]:
// -0.021 -0.076 +0.005 +0.002). At mu = 0.15 the loosest stable state is ~0.58, not the paper's loose
// state (0.52-0.55); the test below runs the loose side at mu = mu_prep = 0.5, where it hardens.
// The margins are 2-5 standard errors of the measured means; each fails when its trend is absent.
TEST(DeformPhysics, DenseDilatesLooseLessTowardsOneDensityDensePeaksAndSoftens) {
  const double emax = 0.05;
  DeformOptions o;
  o.mode = Mode::kTriaxial;
  o.mechanics.mu = 0.15;
  o.strain = emax;
  o.increment = 5e-4;
  const auto [loose, dense] = run_loose_and_dense(o, 0.15, {1, 2, 3, 4});
  if (::testing::Test::HasFailure()) return;
  // Per realization, then the ensemble mean and its standard error (printed for every measure the
  // comment above quotes; the loose hardening and the loose peak are printed, not asserted).
  using Rows = std::vector<Row<3>>;
  const auto phi0 = [](const Rows& rows) { return kPhi(at(rows, 0.0)); };
  const auto phi1 = [&](const Rows& rows) { return kPhi(at(rows, emax)); };
  const auto ev = [&](const Rows& rows) { return kEv(at(rows, emax)); };
  const auto peakwin = [](const Rows& rows) { return mean_of(rows, 0.01, 0.025, kRatio); };
  const auto late = [&](const Rows& rows) { return mean_of(rows, 0.04, emax, kRatio); };
  const auto hardening = [&](const Rows& rows) { return late(rows) - mean_of(rows, 0.005, 0.015, kRatio); };
  const auto peak_over_end = [&](const Rows& rows) { return peak_ratio(rows) - late(rows); };
  const double pl0 = ensemble_stats(loose, phi0, "loose phi0").first;
  const double pd0 = ensemble_stats(dense, phi0, "dense phi0").first;
  const double pl1 = ensemble_stats(loose, phi1, "loose phi(5%)").first;
  const double pd1 = ensemble_stats(dense, phi1, "dense phi(5%)").first;
  const double evl = ensemble_stats(loose, ev, "loose eps_v(5%)").first;
  const double evd = ensemble_stats(dense, ev, "dense eps_v(5%)").first;
  ensemble_stats(loose, hardening, "loose q/p [4,5%]-[0.5,1.5%]");
  ensemble_stats(dense, hardening, "dense q/p [4,5%]-[0.5,1.5%]");
  const double sd = ensemble_stats(dense, peak_over_end, "dense peak - [4,5%]").first;
  ensemble_stats(loose, peak_over_end, "loose peak - [4,5%]");
  const auto [wd, wd_se] = ensemble_stats(dense, peakwin, "dense q/p [1,2.5%]");
  const double wl = ensemble_stats(loose, peakwin, "loose q/p [1,2.5%]").first;
  ASSERT_LT(pl0, pd0 - 0.02) << "the recipes did not give a loose and a dense packing";
  EXPECT_GT(evd, 0.005);                              // dense dilates (+0.0163, se 0.0042)
  EXPECT_GT(evd - evl, 0.01);                         // the loose one far less (it contracts: -0.0140, se 0.0042)
  EXPECT_LT(std::abs(pl1 - pd1), 0.6 * (pd0 - pl0));  // towards a common density (0.29 of the gap)
  EXPECT_GT(sd, 0.05);                                // dense peaks early and softens (+0.159, se 0.033)
  EXPECT_GT(wd, wl);                                  // dense is the stronger early on (0.714 vs 0.562)
  EXPECT_GT(wd - wd_se, 0.3);                         // ... and strong: mean - se = 0.714 - 0.086
}

// Figs. 18-20 with a loose state that is loose: triaxial at mu = 0.5 (sigma_2 = sigma_3 = P), 48
// spheres, seeds 1-4, to 10 % in increments of 1e-3. Loose: jammed by frictional compaction at
// mu_prep = mu = 0.5 with relaxation first (compact's default with friction: phi0 ~0.53-0.57,
// the random loose packing of DEM); dense: the frictionless compaction with shear cycles. The loose
// packings contract and harden while the dense ones dilate, peak and soften, and both end near one
// density and one stress ratio (the critical state). Measured (mean, standard error):
//   phi0 loose 0.538 0.546 0.557 0.567 (0.552, 0.007); dense 0.620 0.613 0.621 0.619 (0.618, 0.002)
//   phi [8, 10 %] loose 0.576 (0.002), dense 0.593 (0.006): the gap closes from 0.066 to 0.017
//   eps_v(10 %) loose -0.067 -0.051 -0.035 -0.024 (-0.044, 0.010); dense (+0.042, 0.008)
//   q/p [0.5, 2 %] loose 0.40, dense 0.95; q/p [8, 10 %] loose 0.64 (0.07), dense 0.85 (0.03)
//   loose hardening q/p [8, 10] - [0.5, 2 %]: +0.09 +0.41 +0.09 +0.37 (+0.24, 0.09)
//   dense q/p [1, 4] - [8, 10 %]: (+0.13, 0.10), loose (-0.19, 0.10); dense peak - [8, 10 %] (+0.39, 0.11)
// At 48 spheres a single curve is noisy (q/p jumps by 0.2-0.5 in rearrangements), so the trends are
// asserted on the 4-realization means, with margins of 2-4 standard errors; the dense softening is
// the weakest (one realization of four carries most of it within 10 %). 35 s on one core.
TEST(DeformPhysics, LooseContractsAndHardensDenseDilatesAndSoftensToOneCriticalState) {
  const double emax = 0.10;
  DeformOptions o;
  o.mode = Mode::kTriaxial;
  o.mechanics.mu = 0.5;
  o.strain = emax;
  o.increment = 1e-3;
  const auto [loose, dense] = run_loose_and_dense(o, 0.5, {1, 2, 3, 4});
  if (::testing::Test::HasFailure()) return;
  using Rows = std::vector<Row<3>>;
  const auto phi0 = [](const Rows& rows) { return kPhi(at(rows, 0.0)); };
  const auto phi1 = [&](const Rows& rows) { return mean_of(rows, 0.08, emax, kPhi); };
  const auto ev = [&](const Rows& rows) { return kEv(at(rows, emax)); };
  const auto early = [](const Rows& rows) { return mean_of(rows, 0.005, 0.02, kRatio); };
  const auto late = [&](const Rows& rows) { return mean_of(rows, 0.08, emax, kRatio); };
  const auto hardening = [&](const Rows& rows) { return late(rows) - early(rows); };
  const auto l_phi0 = ensemble_stats(loose, phi0, "loose phi0");
  const auto d_phi0 = ensemble_stats(dense, phi0, "dense phi0");
  const auto l_phi1 = ensemble_stats(loose, phi1, "loose phi [8,10%]");
  const auto d_phi1 = ensemble_stats(dense, phi1, "dense phi [8,10%]");
  const auto l_ev = ensemble_stats(loose, ev, "loose eps_v(10%)");
  const auto d_ev = ensemble_stats(dense, ev, "dense eps_v(10%)");
  const auto l_hard = ensemble_stats(loose, hardening, "loose q/p [8,10]-[0.5,2]");
  ensemble_stats(dense, hardening, "dense q/p [8,10]-[0.5,2]");
  const auto l_late = ensemble_stats(loose, late, "loose q/p [8,10%]");
  const auto d_late = ensemble_stats(dense, late, "dense q/p [8,10%]");
  const auto softening = [&](const Rows& rows) { return mean_of(rows, 0.01, 0.04, kRatio) - late(rows); };
  const auto peak_over_end = [&](const Rows& rows) { return peak_ratio(rows) - late(rows); };
  const auto d_soft = ensemble_stats(dense, softening, "dense q/p [1,4]-[8,10]");
  const auto l_soft = ensemble_stats(loose, softening, "loose q/p [1,4]-[8,10]");
  const auto d_peak = ensemble_stats(dense, peak_over_end, "dense peak - [8,10%]");
  ensemble_stats(loose, peak_over_end, "loose peak - [8,10%]");
  const auto l_early = ensemble_stats(loose, early, "loose q/p [0.5,2%]");
  const auto d_early = ensemble_stats(dense, early, "dense q/p [0.5,2%]");
  ASSERT_LT(l_phi0.first, d_phi0.first - 0.04) << "the recipes did not give a loose and a dense packing";
  EXPECT_LT(l_phi0.first, 0.57);                  // loose: random loose packing (0.552)
  EXPECT_LT(l_ev.first, -0.015);                  // loose contracts (-0.044, se 0.010)
  EXPECT_GT(d_ev.first, 0.015);                   // dense dilates (+0.042, se 0.008)
  EXPECT_GT(l_hard.first, 0.05);                  // loose hardens (+0.24, se 0.09)
  EXPECT_GT(d_peak.first, 0.2);                   // dense peaks and softens (+0.39, se 0.11) ...
  EXPECT_GT(d_soft.first - l_soft.first, 0.1);    // ... where the loose one does not (+0.13 vs -0.19)
  EXPECT_GT(d_early.first - l_early.first, 0.3);  // dense the stronger at first (0.95 vs 0.40)
  // Towards one critical state: the density gap closes to a quarter (0.066 -> 0.017), the
  // stress-ratio gap to about 0.4 (0.55 -> 0.21).
  EXPECT_LT(std::abs(l_phi1.first - d_phi1.first), 0.5 * (d_phi0.first - l_phi0.first));
  EXPECT_LT(std::abs(l_late.first - d_late.first), 0.6 * (d_early.first - l_early.first));
}
