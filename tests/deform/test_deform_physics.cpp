// Physics of deform (issue 4): equilibrium, stress control, Coulomb cone and overlaps at every
// converged increment; objectivity; exact resume; the trends of Figs. 12-14 and 17-20 on small
// seeded ensembles. Margins are stated next to each assertion with what was measured.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <numeric>

#include "fixtures.hpp"
#include "granular/deform/run_file.hpp"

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

// The equilibrium checks of issue 4, on every converged row of a run.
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
    const double st = std::max(10 * o.mechanics.stress_tolerance, 1e-9);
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
    const double overlap_term = std::isfinite(o.mechanics.mu) ? o.mechanics.mu * m.max_overlap * m.contacts * m.mean_normal_force : INFINITY;
    EXPECT_LE(asym, (n_particles * o.mechanics.tolerance * r.force_scale * 2.0 + overlap_term) / m.volume * 1.5 + 1e-15);
    // Coulomb cone.
    if (o.mechanics.mu > 0) EXPECT_LE(m.max_cone_ratio, 1.0 + 1e-9);
    // Nearly rigid: overlaps below a few tenths of a percent of R at P = 4e-5 (6e-5 in 2D).
    EXPECT_LT(m.max_overlap, 3e-3);
    EXPECT_TRUE(m.stress.allFinite());
  }
  EXPECT_GE(converged, static_cast<int>(rows.size()) * 9 / 10) << "too many increments did not converge";
}

// Rotate a packing rigidly by a lattice-compatible rotation (the cell is made exactly square /
// cubic first) and forget its contacts (frictionless packings: normal forces follow the overlaps).
template <int D>
State<D> squared(const State<D>& s0) {
  State<D> s = s0;
  const double L = std::pow(s0.box.volume(), 1.0 / D);
  s.box = Box<D>::cube(L);
  for (int i = 0; i < s.size(); ++i) s.position[i] = s.box.wrap(s.box.to_cartesian(s0.box.to_fractional(s0.position[i])));
  s.contacts.clear();
  for (auto& r : s.rotation) r.setZero();
  return s;
}
template <int D>
State<D> rotated(const State<D>& s0, const Mat<D>& R) {
  State<D> s = s0;
  for (int i = 0; i < s.size(); ++i) s.position[i] = s.box.wrap(R * s0.position[i]);
  return s;
}
// Contacts and normal forces from the overlaps (frictionless: no tangential history to keep).
template <int D>
State<D> refreshed(State<D> s) {
  mechanics::MechanicsOptions mo;
  mo.reference_pressure = default_pressure(D);
  mechanics::Workspace<D> ws;
  mechanics::refresh_contacts(s, mo, ws);
  return s;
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
TEST(DeformPhysics, EveryConvergedIncrementIsInEquilibrium3DTriaxial) {
  const State<3>& s = packing<3>({48, 1});
  DeformOptions o;
  o.mode = Mode::kTriaxial;
  o.mechanics.mu = 0.5;
  o.strain = 0.01;
  o.increment = 5e-4;
  State<3> st = s;
  const auto res = run_deform<3>(o, st);
  ASSERT_TRUE(res.reached) << res.message;
  check_rows<3>(o, res.rows, st.size(), res.consolidated);
  // Axial strain accumulates the imposed compression. The recorded strain is the sum of each
  // increment's F - I, and an increment the engine cut into sub-steps a_1 + ... + a_k = 1
  // composes to prod (I + a_i dE) = I + dE + sum_{i<j} a_i a_j dE^2 + ..., where
  // sum_{i<j} a_i a_j = (1 - sum a_i^2) / 2 < 1/2: at most increment^2 / 2 per increment off the sum.
  const double n_incr = o.strain / o.increment;
  EXPECT_NEAR(res.rows.back().strain(2, 2), -o.strain, n_incr * o.increment * o.increment / 2 + 1e-12);
  EXPECT_NEAR(res.rows.back().time, o.strain, 1e-15);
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
// mu = 0.3 (q/p 0.61 -> 0); the old frictionless consolidation (GRANULAR_FRICTIONLESS_CONSOLIDATION=1)
// took it to 0.7405 with Z = 12.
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
  EXPECT_NEAR(phi0, phi_prep, 0.005);
  check_rows<3>(o, {res.rows.front()}, st.size(), true);
}

// A rigid rotation of the whole assembly changes no stress invariant, at every increment.
// 2D: 180 degrees (simple shear dE(0,1) is invariant under x -> -x); 3D: 90 degrees about z (the
// triaxial loading is invariant). Asserted 1e-5. Still FAILS (label physics): a frictional
// increment's equilibrium depends on the Newton path (the tangential history restarts at every
// iterate), so round-off of the rotated copy ends elsewhere: measured q/p differences 1.5e-4 at
// the first 2D increment, up to 4 % by the 8th (also with the relaxation fallback off; a polish
// with the total-increment history from the converged point did not remove it).
TEST(DeformPhysics, RigidRotationChangesNoInvariant) {
  {
    const State<2> a = refreshed(squared(packing<2>({64, 3, 0.86})));
    const State<2> b = refreshed(rotated<2>(squared(packing<2>({64, 3, 0.86})), -Mat<2>::Identity()));
    DeformOptions o;
    o.mode = Mode::kSimpleShear;
    o.mechanics.mu = 0.3;
    o.mechanics.tolerance = 1e-9;
    o.strain = 0.004;
    o.increment = 5e-4;
    const auto ra = deform_test::run<2>(o, a), rb = deform_test::run<2>(o, b);
    ASSERT_EQ(ra.rows.size(), rb.rows.size());
    // Static check first: the same contacts, so the same invariants, right after rotation.
    for (size_t k = 0; k < ra.rows.size(); ++k) {
      const auto &x = ra.rows[k].measures, &y = rb.rows[k].measures;
      SCOPED_TRACE("2D row " + std::to_string(k));
      EXPECT_NEAR(x.pressure, y.pressure, 1e-5 * x.pressure);
      EXPECT_NEAR(x.stress_ratio, y.stress_ratio, 1e-5);
      EXPECT_NEAR(ra.rows[k].volumetric_strain, rb.rows[k].volumetric_strain, 1e-7);
      EXPECT_NEAR(x.stress.determinant(), y.stress.determinant(), 1e-5 * std::abs(x.stress.determinant()));
      EXPECT_EQ(x.contacts, y.contacts);
    }
  }
  {
    const State<3> a0 = squared(packing<3>({48, 1}));
    const State<3> a = refreshed(a0);
    Mat<3> R;
    R << 0, -1, 0, 1, 0, 0, 0, 0, 1;
    const State<3> b = refreshed(rotated<3>(a0, R));
    DeformOptions o;
    o.mode = Mode::kTriaxial;
    o.mechanics.mu = 0.5;
    o.mechanics.tolerance = 1e-9;
    o.strain = 0.004;
    o.increment = 5e-4;
    const auto ra = deform_test::run<3>(o, a), rb = deform_test::run<3>(o, b);
    ASSERT_EQ(ra.rows.size(), rb.rows.size());
    for (size_t k = 0; k < ra.rows.size(); ++k) {
      const auto &x = ra.rows[k].measures, &y = rb.rows[k].measures;
      SCOPED_TRACE("3D row " + std::to_string(k));
      EXPECT_NEAR(x.pressure, y.pressure, 1e-5 * x.pressure);
      EXPECT_NEAR(x.stress_ratio, y.stress_ratio, 1e-5);
      EXPECT_NEAR(ra.rows[k].volumetric_strain, rb.rows[k].volumetric_strain, 1e-7);
      // The rotated stress is R sigma R^T.
      EXPECT_LT((R * x.stress * R.transpose() - y.stress).cwiseAbs().maxCoeff(), 1e-5 * x.pressure);
      EXPECT_EQ(x.contacts, y.contacts);
    }
  }
}

// Resume from a checkpoint file written at a snapshot repeats the uninterrupted run bit for bit,
// frictionless and with friction (tangential history, sliding flags and rotations in the file).
void check_resume(double mu) {
  SCOPED_TRACE("mu " + std::to_string(mu));
  const State<2>& s0 = packing<2>({64, 3, 0.86});
  DeformOptions o;
  o.mode = Mode::kSimpleShear;
  o.mechanics.mu = mu;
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
}

// Figs. 12-14: simple shear of dense 48-sphere packings at mu = 0, 0.3, 0.5 (2 realizations).
TEST(DeformPhysics, FrictionDilatancyStrengthAndCoordination) {
  const double gmax = 0.04;
  const std::vector<double> mus{0.0, 0.3, 0.5};
  std::vector<std::vector<std::vector<Row<3>>>> runs(mus.size());
  for (std::uint64_t seed : {1, 2}) {
    const State<3>& s = packing<3>({48, seed});
    for (size_t k = 0; k < mus.size(); ++k) {
      DeformOptions o;
      o.mode = Mode::kSimpleShear;
      o.mechanics.mu = mus[k];
      o.strain = gmax;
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
    std::printf("mu %.1f: ev(1%%) %+.4f ev(%g) %+.4f  q/p [2%%,end] %.3f  Z0 %.2f Z(1%%) %.2f Z[2%%,end] %.2f\n", mus[k],
                ev_early[k], gmax, ev_end[k], ratio[k], z0[k], z1[k], zlate[k]);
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
  // mu = 0: no dilatancy once steady (flat within the scatter: the change over [2%, end] is a small
  // fraction of the frictional dilation over the same range).
  const double flat0 = ensemble_at<3>(runs[0], gmax, kEv) - ensemble_at<3>(runs[0], 0.02, kEv);
  const double flat5 = ensemble_at<3>(runs[2], gmax, kEv) - ensemble_at<3>(runs[2], 0.02, kEv);
  EXPECT_LT(std::abs(flat0), std::max(0.5 * flat5, 2e-3));
  // Z drops within the first 1 % strain, then fluctuates about a level (Fig. 14).
  for (size_t k = 1; k < mus.size(); ++k) {
    EXPECT_LT(z1[k], z0[k] - 0.3);
    EXPECT_LT(std::abs(zlate[k] - z1[k]), 0.5 * (z0[k] - z1[k]));
  }
}

// Figs. 17-20: triaxial compression (sigma_2 = sigma_3 = P, mu = 0.15) of a loose and a dense packing,
// 48 spheres, one realization each, to 5 % in increments of 5e-4. Loose: jammed by frictional
// compaction at mu_prep = mu = 0.15 (approach only; row 0 consolidates with friction, so it stays
// loose); dense: frictionless compaction with shear cycles. Measured (seed 1, session 6, one BLAS
// thread): phi0 loose 0.5780, dense 0.6196; at 5 %: loose 0.5927 (eps_v -0.0251), dense 0.6115
// (+0.0132); q/p loose [0.5, 1.5 %] 0.309 -> [4, 5 %] 0.523 (hardens, its largest value at the end);
// dense [1, 2.5 %] 0.725, max 0.959 at 2.25 %, [4, 5 %] 0.821. A dense packing jammed a little
// differently (phi0 0.6157, an engine variant) gave max 0.774 at 1.95 % and 0.672 at the end: the
// dense peak is early and above the end in both, but the window means do not show softening in
// both, so the test asks for the peak only. ~2 min on one core (both compactions included).
// The margins below are about half the measured effects; each fails when the trend is absent.
TEST(DeformPhysics, LooseContractsAndHardensDenseDilatesAndSoftens) {
  const double emax = 0.05;
  DeformOptions o;
  o.mode = Mode::kTriaxial;
  o.mechanics.mu = 0.15;
  o.strain = emax;
  o.increment = 5e-4;
  auto d = deform_test::run<3>(o, packing<3>({48, 1}));
  auto l = deform_test::run<3>(o, packing<3>({48, 1, 0.66, 0.15, 0}));
  ASSERT_TRUE(d.reached) << d.message;
  ASSERT_TRUE(l.reached) << l.message;
  ASSERT_TRUE(d.consolidated && l.consolidated);
  const std::vector<std::vector<Row<3>>> dense{d.rows}, loose{l.rows};
  const double phi_l0 = ensemble_at<3>(loose, 0, kPhi), phi_d0 = ensemble_at<3>(dense, 0, kPhi);
  const double phi_l1 = ensemble_at<3>(loose, emax, kPhi), phi_d1 = ensemble_at<3>(dense, emax, kPhi);
  const double ev_l = ensemble_at<3>(loose, emax, kEv), ev_d = ensemble_at<3>(dense, emax, kEv);
  std::printf("phi0 loose %.4f dense %.4f -> at %g: loose %.4f dense %.4f (eps_v %+.4f %+.4f)\n", phi_l0, phi_d0, emax,
              phi_l1, phi_d1, ev_l, ev_d);
  ASSERT_LT(phi_l0, phi_d0 - 0.02) << "the recipes did not give a loose and a dense packing";
  EXPECT_LT(ev_l, -0.01);  // loose contracts (measured -0.025)
  EXPECT_GT(ev_d, 0.005);  // dense dilates (measured +0.013)
  EXPECT_LT(std::abs(phi_l1 - phi_d1), 0.6 * (phi_d0 - phi_l0));  // towards a common density (0.45 measured)
  // Loose hardens; dense peaks early and softens.
  double peak_d = 0, peak_d_at = 0;
  for (const auto& r : d.rows)
    if (r.time >= 0.005 && r.measures.stress_ratio > peak_d) peak_d = r.measures.stress_ratio, peak_d_at = r.time;
  const double peakwin_d = ensemble_mean<3>(dense, 0.01, 0.025, kRatio);
  const double end_d = ensemble_mean<3>(dense, 0.04, emax, kRatio);
  const double early_l = ensemble_mean<3>(loose, 0.005, 0.015, kRatio);
  const double peakwin_l = ensemble_mean<3>(loose, 0.01, 0.025, kRatio);
  const double end_l = ensemble_mean<3>(loose, 0.04, emax, kRatio);
  std::printf("dense q/p [1,2.5%%] %.3f (max %.3f at %.4f), [4,5%%] %.3f; loose [0.5,1.5%%] %.3f [1,2.5%%] %.3f [4,5%%] %.3f\n",
              peakwin_d, peak_d, peak_d_at, end_d, early_l, peakwin_l, end_l);
  EXPECT_GT(end_l, early_l + 0.1);        // loose hardens (measured +0.21)
  EXPECT_GT(peak_d, end_d + 0.05);        // dense peaks above its end (measured +0.14; other packing +0.10)
  EXPECT_LT(peak_d_at, 0.6 * emax);       // ... early (measured 2.25 %; the loose peaks at 5 %)
  EXPECT_GT(peakwin_d, peakwin_l + 0.15);  // dense is the stronger early on (0.725 vs 0.384)
}
