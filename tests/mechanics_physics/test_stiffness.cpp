// The stiffness matrix and the linear response of the engine.
//
// The engine keeps its assembled K private (the Workspace holds it), so K is
// tested through what the public API exposes:
//  - a test-side K = sum B^T k B (helpers.hpp: B from the material-point kinematics, k from the
//    public contact law) whose properties are checked directly (symmetry, null space), and which
//    is checked against the ENGINE'S exact residual (finite differences of the stored forces of a
//    zero-iteration `advance`) and the ENGINE'S converged fluctuations (linear response);
//  - physical consequences of a correct K and residual: Newton converging in a few iterations,
//    Maxwell-Betti reciprocity of the relaxed moduli, the Voigt bound, stress = -(1/V) dE/d eps,
//    translation invariance, zero mean fluctuation.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>

#include "helpers.hpp"

namespace {
using namespace mphys;

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kP = 4e-5;
// Newton tolerance of the linear-response tests (x force scale). 1e-10 is below what a
// frictionless packing with near-touching rattler contacts can settle to (contacts at overlaps
// ~1e-14 flip on round-off); 1e-9 is enough for 1e-3 comparisons of responses to h = 1e-7.
constexpr double kTight = 1e-9;

MechanicsOptions frictional_options() {
  MechanicsOptions o;
  o.mu = kInf;  // never slides: the linear response is elastic
  o.reference_pressure = kP;
  o.solver = SolverKind::kCholmod;
  return o;
}

// The jammed packing with contact forces refreshed for the given options (tangential forces zero:
// a frictional equilibrium identical to the frictionless one), then re-equilibrated at the tight
// tolerance used below (otherwise the strain responses would all contain the same correction of
// the fixture's residual imbalance, 1e-6 of the force scale, through the soft modes).
State<3> start_state(const MechanicsOptions& o) {
  State<3> s = jammed3();
  Workspace<3> ws;
  refresh_contacts(s, o, ws);
  MechanicsOptions t = o;
  t.tolerance = kTight;
  const auto r = advance(s, StrainControl<3>::fixed(), t, ws);
  EXPECT_TRUE(r.converged) << r.message;
  return s;
}

// Keep only the contacts that also exist in `ref` (a contact born or lost during a finite-difference
// step is not part of the linearisation at `ref`: its force is O(h) but its share of the difference
// quotient is O(1)). Applied both ways, the two states share one contact set.
void keep_contacts_of(State<3>& s, const State<3>& ref) {
  auto same = [](const Contact<3>& a, const Contact<3>& b) { return a.i == b.i && a.j == b.j && a.shift == b.shift; };
  std::vector<Contact<3>> kept;
  for (const auto& c : s.contacts)
    for (const auto& r : ref.contacts)
      if (same(c, r)) {
        kept.push_back(c);
        break;
      }
  s.contacts = kept;
}

Mat<3> unit(int a, int b) {
  Mat<3> m = Mat<3>::Zero();
  m(a, b) = 1.0;
  return m;
}
Mat<3> sym(const Mat<3>& m) { return 0.5 * (m + m.transpose()); }

// Generalised force vector (force, torque per particle) of a state's stored contacts.
Eigen::VectorXd generalised(const State<3>& s, int nd) {
  const auto b = balance(s);
  Eigen::VectorXd g = Eigen::VectorXd::Zero(s.size() * nd);
  for (int i = 0; i < s.size(); ++i) {
    g.segment<3>(i * nd) = b.force[i];
    if (nd == 6) g.segment<3>(i * nd + 3) = b.torque[i];
  }
  return g;
}

// ---------------------------------------------------------------------------------------------
// K (non-sliding) is symmetric, positive semi-definite, and the uniform translations are in its
// null space; uniform rotations are not (each contact feels R_i w + R_j w).
TEST(Stiffness, SymmetricWithTranslationsInNullSpace) {
  for (bool frictional : {false, true}) {
    MechanicsOptions o = frictional_options();
    if (!frictional) o.mu = 0.0;
    const State<3> s = start_state(o);
    const auto L = linearise(s, o);
    const double scale = L.K.cwiseAbs().maxCoeff();
    EXPECT_LT((L.K - L.K.transpose()).cwiseAbs().maxCoeff(), 1e-14 * scale);
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(L.K);
    EXPECT_GT(es.eigenvalues().minCoeff(), -1e-12 * scale);
    for (int a = 0; a < 3; ++a) {
      Eigen::VectorXd t = Eigen::VectorXd::Zero(L.K.rows());
      for (int i = 0; i < s.size(); ++i) t[i * L.nd + a] = 1.0;
      EXPECT_LT((L.K * t).norm(), 1e-13 * scale * t.norm()) << "translation " << a;
      if (frictional) {
        Eigen::VectorXd w = Eigen::VectorXd::Zero(L.K.rows());
        for (int i = 0; i < s.size(); ++i) w[i * L.nd + 3 + a] = 1.0;
        EXPECT_GT((L.K * w).norm(), 0.1 * scale * w.norm() / std::sqrt(double(s.size())));
      }
    }
  }
}

// The engine's exact residual, differentiated: impose a small strain increment h dE with no Newton
// correction (tolerance 1e30: converged at iteration 0, the stored contacts are the affine
// motion's) and compare the change of every particle's force AND torque with the test-side
// linearisation -sum B^T k (eps l) (eps = sym(dE): the mean spin drops out of Delta, see
// helpers.hpp). Pre-stress terms are O(f_n / (k_n r)) ~ 1e-4 relative.
TEST(Stiffness, EngineResidualMatchesLinearisation) {
  for (bool frictional : {false, true}) {
    MechanicsOptions o = frictional_options();
    if (!frictional) o.mu = 0.0;
    const State<3> s0 = start_state(o);
    const auto L = linearise(s0, o);
    for (const Mat<3>& mode : {unit(0, 0), unit(0, 1), unit(1, 2), Mat<3>(Mat<3>::Identity())}) {
      const double h = 1e-7;
      State<3> s = s0;
      MechanicsOptions z = o;
      z.tolerance = 1e30;
      Workspace<3> ws;
      StrainControl<3> c;
      c.imposed = h * mode;
      const auto r = advance(s, c, z, ws);
      ASSERT_TRUE(r.converged) << r.message;
      ASSERT_EQ(r.iterations, 0);
      keep_contacts_of(s, s0);
      State<3> s0c = s0;
      keep_contacts_of(s0c, s);
      const auto Lc = linearise(s0c, o);
      const Eigen::VectorXd fd = (generalised(s, L.nd) - generalised(s0c, L.nd)) / h;
      const Eigen::VectorXd lin = affine_load(s0c, Lc, sym(mode), frictional);
      EXPECT_LT((fd - lin).norm(), 1e-3 * lin.norm()) << (frictional ? "frictional" : "frictionless") << " mode\n"
                                                      << mode << "\n|lin| " << lin.norm();
    }
  }
}

// The engine's converged response to a small imposed strain equals the test-side linear response:
// fluctuations q = K^+ f_aff (pseudo-inverse: translations and particles without contacts are
// floppy; the engine fixes the mean fluctuation of the connected particles to zero and leaves the
// others affine) and the stress change
//   d sigma = d sigma_affine + (1/V) sum_c (-k_c B_c q) (x) l_c.
// Also: the engine converges in a few Newton iterations (its K is a good tangent) and the mean
// fluctuation is zero.
TEST(Stiffness, EngineLinearResponseMatchesAssembledSolve) {
  const MechanicsOptions o = frictional_options();
  const State<3> s0 = start_state(o);
  const auto L = linearise(s0, o);
  const int n = s0.size(), nd = L.nd;
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(L.K);
  const double top = es.eigenvalues().maxCoeff();
  Eigen::VectorXd dinv = es.eigenvalues();
  for (int k = 0; k < dinv.size(); ++k) dinv[k] = dinv[k] > 1e-9 * top ? 1.0 / dinv[k] : 0.0;
  std::vector<int> connected(n, 0);
  for (const auto& c : s0.contacts) connected[c.i] = connected[c.j] = 1;

  for (const Mat<3>& mode : {unit(0, 1), unit(0, 0), unit(1, 2)}) {
    const double h = 1e-7;
    const Mat<3> eps = h * sym(mode);
    const Eigen::VectorXd faff = affine_load(s0, L, eps, true);
    const Eigen::VectorXd q = es.eigenvectors() * (dinv.asDiagonal() * (es.eigenvectors().transpose() * faff));
    // Predicted stress change.
    Mat<3> ds = affine_stress_change(s0, L, eps);
    Eigen::MatrixXd Bi, Bj;
    for (std::size_t k = 0; k < s0.contacts.size(); ++k) {
      const auto& c = s0.contacts[k];
      if (!(L.resp[k].fn > 0.0)) continue;
      contact_b<3>(L.resp[k].n, s0.radius[c.i], s0.radius[c.j], true, Bi, Bj);
      const Eigen::Vector3d Delta = Bi * q.segment(c.i * nd, nd) + Bj * q.segment(c.j * nd, nd);
      ds -= (L.resp[k].k * Delta) * branch(s0, c).transpose() / s0.box.volume();
    }
    // Engine.
    State<3> s = s0;
    MechanicsOptions t = o;
    t.tolerance = kTight;
    Workspace<3> ws;
    StrainControl<3> c;
    c.imposed = h * mode;
    const auto r = advance(s, c, t, ws);
    ASSERT_TRUE(r.converged) << r.message;
    EXPECT_EQ(r.contacts_made + r.contacts_broken, 0);
    EXPECT_LE(r.iterations, 6) << "Newton on a linear-law, non-sliding increment should converge fast";
    // Engine fluctuations: position change minus the affine map (minimum image), rotation change
    // minus the mean spin.
    Eigen::VectorXd qe = Eigen::VectorXd::Zero(n * nd);
    const Mat<3> dE = h * mode;
    const Vec<3> spin(0.5 * (dE(2, 1) - dE(1, 2)), 0.5 * (dE(0, 2) - dE(2, 0)), 0.5 * (dE(1, 0) - dE(0, 1)));
    Vec<3> mean = Vec<3>::Zero();
    int nc = 0;
    for (int i = 0; i < n; ++i) {
      qe.segment<3>(i * nd) = s.box.minimum_image(Vec<3>(s.position[i] - Box<3>::affine(dE, s0.position[i])));
      qe.segment<3>(i * nd + 3) = s.rotation[i] - s0.rotation[i] - spin;
      if (connected[i]) {
        mean += qe.segment<3>(i * nd);
        ++nc;
      }
    }
    mean /= nc;
    EXPECT_LT(mean.norm(), 1e-6 * qe.norm() / std::sqrt(double(n))) << "mean fluctuation not zero";
    // Compare with the prediction after removing the predicted mean translation.
    Vec<3> qmean = Vec<3>::Zero();
    for (int i = 0; i < n; ++i)
      if (connected[i]) qmean += q.segment<3>(i * nd);
    qmean /= nc;
    Eigen::VectorXd qp = q;
    for (int i = 0; i < n; ++i) {
      if (connected[i]) qp.segment<3>(i * nd) -= qmean;
      else qp.segment(i * nd, nd).setZero();
    }
    EXPECT_LT((qe - qp).norm(), 2e-2 * qp.norm()) << "mode\n" << mode << "\n|q| " << qp.norm();
    const Mat<3> dse = measure(s, o).stress - measure(s0, o).stress;
    EXPECT_LT((dse - ds).norm(), 2e-3 * ds.norm()) << "engine\n" << dse << "\npredicted\n" << ds;
  }
}

// Relaxed moduli from the engine (a random packing, where the fluctuations matter):
//  - Maxwell-Betti reciprocity: e_B : d sigma(e_A) = e_A : d sigma(e_B) (a symmetric K and an
//    exact, conservative residual give a symmetric effective stiffness; pre-stress terms break it
//    at O(p / k) ~ 1e-4);
//  - positive work and the Voigt bound: 0 < -e:d sigma_relaxed <= -e:d sigma_affine, with a clear
//    gap in shear (a random packing is far from affine).
TEST(Stiffness, RelaxedModuliReciprocalAndBelowVoigt) {
  const MechanicsOptions o = frictional_options();
  const State<3> s0 = start_state(o);
  const auto L = linearise(s0, o);
  const Mat<3> sig0 = measure(s0, o).stress;
  const double h = 1e-7;
  const std::vector<Mat<3>> modes{unit(0, 0), unit(1, 1), unit(0, 1), unit(1, 2), unit(0, 2)};
  std::vector<Mat<3>> ds;
  for (const auto& mode : modes) {
    State<3> s = s0;
    MechanicsOptions t = o;
    t.tolerance = kTight;
    Workspace<3> ws;
    StrainControl<3> c;
    c.imposed = h * mode;
    const auto r = advance(s, c, t, ws);
    ASSERT_TRUE(r.converged) << r.message;
    ds.push_back((measure(s, o).stress - sig0) / h);
  }
  auto dot = [](const Mat<3>& a, const Mat<3>& b) { return (a.cwiseProduct(b)).sum(); };
  for (std::size_t a = 0; a < modes.size(); ++a) {
    const Mat<3> ea = sym(modes[a]);
    const double work = -dot(ea, ds[a]);
    const double voigt = -dot(ea, affine_stress_change(s0, L, ea));
    EXPECT_GT(work, 0.0) << a;
    EXPECT_LE(work, voigt * (1.0 + 1e-3)) << a;
    if (a >= 2) {
      EXPECT_LT(work, 0.9 * voigt) << "shear mode " << a << " relaxed no more than affine";
    }
    for (std::size_t b = a + 1; b < modes.size(); ++b) {
      const Mat<3> eb = sym(modes[b]);
      const double cab = -dot(eb, ds[a]), cba = -dot(ea, ds[b]);
      const double scale = std::sqrt(std::abs(dot(ea, ds[a]) * dot(eb, ds[b])));
      EXPECT_NEAR(cab, cba, 2e-3 * scale) << "modes " << a << ", " << b;
    }
  }
}

// stress = -(1/V) dE/d eps (compression positive, eps the displacement gradient): for the linear
// frictionless law the elastic energy is E = sum f_n^2 / 2 (k_n = 1), and its change under an
// imposed strain at equilibrium is, by the envelope theorem (dE/dx = 0 at equilibrium), its
// change under the affine motion: dE = sum f_n (-d delta) = -sum f_n n . (dE l) = -V sigma : dE.
// Central differences over equilibrated states at +-h.
TEST(Stiffness, StressIsEnergyDerivative) {
  MechanicsOptions o = frictional_options();
  o.mu = 0.0;
  o.tolerance = kTight;
  const State<3> s0 = start_state(o);
  const Mat<3> sig = measure(s0, o).stress;
  const double V = s0.box.volume();
  for (const Mat<3>& mode : {unit(0, 0), unit(2, 2), unit(0, 1), unit(1, 2)}) {
    const double h = 1e-7;
    double E[2];
    for (int k = 0; k < 2; ++k) {
      State<3> s = s0;
      Workspace<3> ws;
      StrainControl<3> c;
      c.imposed = (k ? -h : h) * mode;
      const auto r = advance(s, c, o, ws);
      ASSERT_TRUE(r.converged) << r.message;
      E[k] = normal_energy(s);
    }
    const double dEde = (E[0] - E[1]) / (2.0 * h);
    const double expect = -V * (sig.cwiseProduct(mode)).sum();
    const double scale = V * sig.trace() / 3.0;
    EXPECT_NEAR(dEde, expect, 1e-4 * scale) << "mode\n" << mode;
  }
}

// Translation invariance of the residual: a converged state moved rigidly (and re-wrapped) is
// still converged, without a single Newton iteration.
TEST(Stiffness, RigidTranslationKeepsEquilibrium) {
  MechanicsOptions o = frictional_options();
  o.mu = 0.0;
  State<3> s = jammed3();
  Workspace<3> ws;
  auto r = advance(s, StrainControl<3>::fixed(), o, ws);
  ASSERT_TRUE(r.converged) << r.message;
  EXPECT_EQ(r.iterations, 0) << "the fixture should already be converged";
  const Mat<3> sig = measure(s, o).stress;
  // Not re-wrapped: the stored contacts' image shifts stay valid (the engine wraps at the end).
  for (auto& x : s.position) x += Vec<3>(0.37, -1.21, 2.05);
  Workspace<3> ws2;
  r = advance(s, StrainControl<3>::fixed(), o, ws2);
  ASSERT_TRUE(r.converged) << r.message;
  EXPECT_EQ(r.iterations, 0);
  EXPECT_LT((measure(s, o).stress - sig).norm(), 1e-9 * sig.norm());
}

}  // namespace
