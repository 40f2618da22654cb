// elastic_moduli against closed forms on lattices and against the engine's own response on random
// packings; the symmetry, stability and jamming-limit properties of the result.
//
// Closed forms (linear law k_n = 1, k_t = kappa k_n when frictional, every particle of radius R = 1,
// nearest distance L = 2 - delta, contact force f = k_n delta). The energy of the strain mode B
// added to the positions, l -> (I + sum e B) l, has the Hessian over a contact
//     Q(A, B) = L^2 (A n)^T [k_n n n^T + k_t (I - n n^T) - (f / L)(I - n n^T)] (B n)
// (k_t: the tangential spring of a sticking contact, whose Delta is the strain's relative motion);
// the engine's stress functional sigma V : S_r, S_r = (B_r + B_r^T) / 2, is the derivative of the
// energy along S_r applied to the current positions, so (moduli.hpp) the response matrix is
//     M(r, c) = (1/V) sum over the contacts of { Q(S_r, B_c) - f L n . (S_r B_c n) }.
// On a Bravais lattice every particle is a centre of inversion: the forces a strain makes on a
// particle from its contacts at +n and -n cancel, so the affine field is in balance and
// relaxed = affine. With friction the mean spin the mode gives the particles leaves a tangential
// mismatch -(delta / L) W n (W the mode's spin) and a torque, which the particles' rotation
// relaxes; neither changes the symmetric stress when the fabric sum n n^T is isotropic (the sums
// sum (eps n).(W n) and sum (phi x n) n^T are then antisymmetric), which holds for the four
// lattices here. Summed over the z/2 neighbour directions per particle of volume v, with
// p = (1/v) sum f L n_a^2 (n_a^2 summed over the half-star):
//   simple cubic (a = L, v = a^3, p = f / a^2):
//     C11 = k_n / a - p,  C12 = 0,  C44 = k_t / (2a) - p
//   (the -p of C11 is the term f L n.(S B n) of the contact along a; the shear's -p is half from
//    the normal force turning, -f L (S n)^T (I - n n)(B n), half from that term);
//   FCC (six directions (1, +-1, 0) / sqrt 2 and permutations, v = L^3 / sqrt 2, p = 2 sqrt2 f / L^2;
//   sum n_x^4 = 1, sum n_x^2 n_y^2 = 1/2, sum n_x^2 = 2):
//     C11 = sqrt2 (k_n + k_t) / L - 3p/2,  C12 = (k_n - k_t) / (sqrt2 L) + p/4,
//     C44 = (k_n + k_t) / (sqrt2 L) - 3p/4,
//     B = (C11 + 2 C12) / 3 = 2 sqrt2 k_n / (3L) - p/3,
//     G = (C11 - C12 + 3 C44) / 5 = sqrt2 (2 k_n + 3 k_t) / (5L) - 4p/5;
//   square (2D, v = a^2, p = f / a): C11 = k_n - p, C12 = 0, C66 = k_t / 2 - p;
//   triangular (2D, directions 0, 60, 120 degrees, v = sqrt3 L^2 / 2, p = sqrt3 f / L):
//     C11 = sqrt3 (3 k_n + k_t) / 4 - 5p/4,  C12 = sqrt3 (k_n - k_t) / 4 + p/4,
//     C66 = sqrt3 (k_n + k_t) / 4 - 3p/4.
// The overlap delta = 0.02 makes the pre-stress terms 1-3 % of the moduli (all of the frictionless
// simple cubic and square C44), so comparing to 1e-9 checks them. Simple cubic and square
// frictionless have C44 = -p < 0: unstable in shear (their K is indefinite), which the response
// matrix states as it is.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "granular/mechanics/compact.hpp"
#include "granular/mechanics/moduli.hpp"
#include "granular/mechanics/quasistatic.hpp"
#include "granular/pack.hpp"

using namespace granular;
using namespace granular::mechanics;

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// A measured number for the test report (RecordProperty).
std::string sci(double x) {
  char b[32];
  std::snprintf(b, sizeof b, "%.3g", x);
  return b;
}

State<3> simple_cubic(int m, double a) {
  State<3> s;
  s.box = Box<3>::cube(m * a);
  for (int i = 0; i < m; ++i)
    for (int j = 0; j < m; ++j)
      for (int k = 0; k < m; ++k) s.position.push_back(a * Vec<3>(i + 0.5, j + 0.5, k + 0.5));
  s.radius.assign(s.size(), 1.0);
  return s;
}

State<3> fcc(int m, double L) {
  const double A = std::sqrt(2.0) * L;
  State<3> s;
  s.box = Box<3>::cube(m * A);
  const double basis[4][3] = {{0, 0, 0}, {0.5, 0.5, 0}, {0.5, 0, 0.5}, {0, 0.5, 0.5}};
  for (int i = 0; i < m; ++i)
    for (int j = 0; j < m; ++j)
      for (int k = 0; k < m; ++k)
        for (const auto& b : basis) s.position.push_back(A * Vec<3>(i + b[0] + 0.25, j + b[1] + 0.25, k + b[2] + 0.25));
  s.radius.assign(s.size(), 1.0);
  return s;
}

State<2> square(int m, double a) {
  State<2> s;
  s.box = Box<2>::cube(m * a);
  for (int i = 0; i < m; ++i)
    for (int j = 0; j < m; ++j) s.position.push_back(a * Vec<2>(i + 0.5, j + 0.5));
  s.radius.assign(s.size(), 1.0);
  return s;
}

// Rows of nx sites along x, every other row shifted by L/2; ny even keeps the cell periodic.
State<2> triangular(int nx, int ny, double L) {
  const double h = std::sqrt(3.0) / 2.0 * L;
  State<2> s;
  s.box = Box<2>(Vec<2>(nx * L, ny * h).asDiagonal());
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) s.position.push_back(Vec<2>((i + 0.5 * (j % 2) + 0.25) * L, (j + 0.5) * h));
  s.radius.assign(s.size(), 1.0);
  return s;
}

MechanicsOptions lattice_options(double kappa) {
  MechanicsOptions o;
  o.mu = kappa > 0.0 ? kInf : 0.0;
  o.kt_ratio = kappa > 0.0 ? kappa : 0.8;
  return o;
}

// The cubic (square) Voigt matrix with C11, C12 and the shear modulus C44 (C66).
template <int D>
Eigen::MatrixXd cubic(double C11, double C12, double C44) {
  constexpr int m = kVoigt<D>;
  Eigen::MatrixXd M = Eigen::MatrixXd::Zero(m, m);
  for (int a = 0; a < D; ++a)
    for (int b = 0; b < D; ++b) M(a, b) = a == b ? C11 : C12;
  for (int r = D; r < m; ++r) M(r, r) = C44;
  return M;
}

template <int D>
Moduli<D> moduli_of(State<D> s, const MechanicsOptions& o) {
  Workspace<D> ws;
  refresh_contacts(s, o, ws);
  return elastic_moduli(s, o, ws);
}

template <int D>
void expect_voigt(const Eigen::MatrixXd& got, const Eigen::MatrixXd& want, double tol, const std::string& what) {
  for (int r = 0; r < want.rows(); ++r)
    for (int c = 0; c < want.cols(); ++c)
      EXPECT_NEAR(got(r, c), want(r, c), tol) << what << " (" << r << ", " << c << ")";
}

template <int D>
void expect_lattice(const State<D>& lattice, double kappa, const Eigen::MatrixXd& want, const std::string& what) {
  const Moduli<D> md = moduli_of(lattice, lattice_options(kappa));
  const double tol = 1e-9 * want.cwiseAbs().maxCoeff();
  expect_voigt<D>(md.relaxed_voigt, want, tol, what + " relaxed");
  expect_voigt<D>(md.affine_voigt, want, tol, what + " affine");
  EXPECT_EQ(md.particles_used, lattice.size()) << what;
  EXPECT_EQ(md.rattlers_excluded, 0) << what;
  EXPECT_LT(md.solve_residual, 1e-12) << what;
  EXPECT_LT(md.force_residual, 1e-10) << what;
  EXPECT_EQ(md.excluded_force, 0.0) << what;
}

constexpr double kDelta = 0.02;

}  // namespace

TEST(ModuliLattice, SimpleCubic) {
  const double a = 2.0 - kDelta, f = kDelta, p = f / (a * a);
  for (double kappa : {0.0, 0.5}) {
    const auto want = cubic<3>(1.0 / a - p, 0.0, kappa / (2.0 * a) - p);
    expect_lattice<3>(simple_cubic(3, a), kappa, want, "SC kappa " + std::to_string(kappa));
    // Without tangential springs the pre-stress makes K indefinite (transverse lattice waves of
    // negative stiffness): on a crystal large enough for CHOLMOD's supernodal LL^T, that fails and
    // its simplicial LDL^T takes K, which the solver's name says; the moduli are the same.
    const Moduli<3> big = moduli_of(simple_cubic(8, a), lattice_options(kappa));
    EXPECT_EQ(big.solver, kappa == 0.0 ? "cholmod-ldlt" : "cholmod");
    expect_voigt<3>(big.relaxed_voigt, want, 1e-9 * want.cwiseAbs().maxCoeff(), "SC 8^3 relaxed");
  }
}

TEST(ModuliLattice, FccWithHandDerivedBulkAndShear) {
  const double L = 2.0 - kDelta, f = kDelta, s2 = std::sqrt(2.0), p = 2.0 * s2 * f / (L * L);
  for (double kappa : {0.0, 0.5}) {
    const double kt = kappa;
    const auto want =
        cubic<3>(s2 * (1.0 + kt) / L - 1.5 * p, (1.0 - kt) / (s2 * L) + 0.25 * p, (1.0 + kt) / (s2 * L) - 0.75 * p);
    const std::string what = "FCC kappa " + std::to_string(kappa);
    expect_lattice<3>(fcc(2, L), kappa, want, what);
    const Moduli<3> md = moduli_of(fcc(2, L), lattice_options(kappa));
    EXPECT_NEAR(md.pressure, p, 1e-12) << what;
    EXPECT_NEAR(md.bulk_modulus, 2.0 * s2 / (3.0 * L) - p / 3.0, 1e-10) << what;
    EXPECT_NEAR(md.shear_modulus, s2 * (2.0 + 3.0 * kt) / (5.0 * L) - 0.8 * p, 1e-10) << what;
    EXPECT_NEAR(md.affine_bulk_modulus, md.bulk_modulus, 1e-10) << what;
    // The tensor's symmetries, and C_xyxy = C44 (engineering shear: C_ijkl = M_rc).
    const auto& C = md.stiffness_tensor;
    EXPECT_NEAR(C[tensor_index<3>(0, 1, 0, 1)], want(3, 3), 1e-10);
    EXPECT_NEAR(C[tensor_index<3>(1, 0, 0, 1)], want(3, 3), 1e-10);
    EXPECT_NEAR(C[tensor_index<3>(0, 0, 1, 1)], want(0, 1), 1e-10);
    EXPECT_NEAR(C[tensor_index<3>(1, 2, 2, 1)], want(5, 5), 1e-10);
  }
}

TEST(ModuliLattice, Square) {
  const double a = 2.0 - kDelta, f = kDelta, p = f / a;
  for (double kappa : {0.0, 0.5}) {
    const auto want = cubic<2>(1.0 - p, 0.0, 0.5 * kappa - p);
    expect_lattice<2>(square(4, a), kappa, want, "square kappa " + std::to_string(kappa));
  }
}

TEST(ModuliLattice, TriangularIsIsotropic) {
  const double L = 2.0 - kDelta, f = kDelta, s3 = std::sqrt(3.0), p = s3 * f / L;
  for (double kappa : {0.0, 0.5}) {
    const double kt = kappa;
    const auto want =
        cubic<2>(s3 * (3.0 + kt) / 4.0 - 1.25 * p, s3 * (1.0 - kt) / 4.0 + 0.25 * p, s3 * (1.0 + kt) / 4.0 - 0.75 * p);
    const std::string what = "triangular kappa " + std::to_string(kappa);
    expect_lattice<2>(triangular(4, 4, L), kappa, want, what);
    // Isotropic: C11 - C12 = 2 C66, so G = C66; B = (C11 + C12) / 2 = sqrt3 k_n / 2 - p / 2.
    const Moduli<2> md = moduli_of(triangular(4, 4, L), lattice_options(kappa));
    EXPECT_NEAR(md.bulk_modulus, s3 / 2.0 - 0.5 * p, 1e-10) << what;
    EXPECT_NEAR(md.shear_modulus, want(2, 2), 1e-10) << what;
  }
}

namespace {

// A packing jammed at P by the compaction (stop at jamming; with friction mu_prep > 0).
template <int D>
State<D> jammed(int n, double P, double mu_prep, std::uint64_t seed) {
  PackOptions po;
  po.dim = D;
  po.n = n;
  po.phi = D == 3 ? 0.3 : 0.45;
  if (D == 2) po.radii = {{1.4, n / 2}, {1.0, n - n / 2}};  // bidisperse: monodisperse disks crystallise
  po.seed = seed;
  std::mt19937_64 rng(seed);
  State<D> s = pack<D>(po, rng);
  CompactOptions co;
  co.phi_target = D == 3 ? 0.70 : 0.90;
  co.pressure = P;
  co.stop_at_jamming = true;
  co.mechanics.mu = mu_prep;
  run_compact(co, s);
  return s;
}

// The options of the probe and of the moduli: mu = inf (never slides) for a frictional packing.
MechanicsOptions probe_options(double P, bool frictional) {
  MechanicsOptions o;
  o.mu = frictional ? kInf : 0.0;
  o.reference_pressure = P;
  o.tolerance = 1e-11;
  o.stress_tolerance = 1e-11;
  o.geometric_stiffness = true;
  return o;
}

// -(1/V0) d(sigma V : S_r) / de along each cell mode (the columns) and along `mixed` (a last
// column), by central differences of the engine's equilibrium: strain +-h imposed by advance(),
// sigma measured from the stored contacts.
template <int D>
Eigen::MatrixXd probed(const State<D>& s0, const MechanicsOptions& o, double h, int& changes,
                       const Eigen::VectorXd* mixed) {
  constexpr int m = kVoigt<D>;
  const int cols = mixed ? m + 1 : m;
  Eigen::MatrixXd R(m, cols);
  const double V0 = s0.box.volume();
  for (int c = 0; c < cols; ++c) {
    Mat<D> dE = Mat<D>::Zero();
    if (c < m) dE = voigt_mode<D>(c);
    else
      for (int k = 0; k < m; ++k) dE += (*mixed)[k] * voigt_mode<D>(k);
    Mat<D> sV[2];
    for (int k = 0; k < 2; ++k) {
      State<D> s = s0;
      Workspace<D> ws;
      StrainControl<D> ctl;
      ctl.imposed = (k == 0 ? h : -h) * dE;
      const auto r = advance(s, ctl, o, ws);
      EXPECT_TRUE(r.converged) << r.message;
      changes += r.contacts_made + r.contacts_broken;
      sV[k] = measure(s, o).stress * s.box.volume();
    }
    for (int r = 0; r < m; ++r) {
      const Mat<D> B = voigt_mode<D>(r);
      R(r, c) = -((sV[0] - sV[1]).cwiseProduct(0.5 * (B + B.transpose()))).sum() / (2.0 * h * V0);
    }
  }
  return R;
}

// Random packings: the moduli predict the engine's own response. The probe imposes +-h along each
// cell mode (columns of the matrix) and along one mixed direction (superposition), Newton to a
// residual of 1e-11 of the force scale, mu = inf with friction (no contact slides), h = 1e-8: the
// central difference cancels the quadratic term, and no contact is made or broken. With friction
// the engine integrates the tangential history along Newton's path, which differs between +h and
// -h at O(h^2): the quotient then carries an O(h) error (measured 1.3e-4, 2e-5 and 1.5e-7 of the
// largest modulus at h = 1e-6, 1e-7 and 1e-8), hence the small h. Measured at h = 1e-8: 2e-8 (3D)
// and 9e-8 (2D) frictionless, 1.5e-7 and 9e-9 frictional. The relaxation is much of the answer
// (3D frictionless: G 0.0154 against the affine 0.131), so the affine moduli fail the probe.
// The 2D frictionless packing, jammed at fixed cell shape, has a negative shear modulus (G =
// -0.003, an unstable direction of the cell's shape at fixed volume, as Dagois-Bohy et al., PRL
// 109, 095703 (2012) found for a finite fraction of such packings); the probe finds it too.
template <int D>
void linear_response(int n, double P, double mu_prep, std::uint64_t seed) {
  constexpr int m = kVoigt<D>;
  const double h = 1e-8;
  const bool frictional = mu_prep > 0.0;
  State<D> s = jammed<D>(n, P, mu_prep, seed);
  const MechanicsOptions o = probe_options(P, frictional);
  {
    Workspace<D> ws;
    const auto r = advance(s, StrainControl<D>::fixed(), o, ws);  // balanced to the probe's tolerance
    ASSERT_TRUE(r.converged) << r.message;
  }
  Workspace<D> ws;
  const Moduli<D> md = elastic_moduli(s, o, ws);
  EXPECT_EQ(md.symmetric, !frictional) << "the stored tangential forces make K non-symmetric";
  EXPECT_LT(md.solve_residual, 1e-12);
  EXPECT_LT(md.force_residual, 1e-9);
  EXPECT_LT(md.excluded_force, 1e-3) << "the rattlers of these packings carry nothing";
  int changes = 0;
  Eigen::VectorXd u(m);
  for (int c = 0; c < m; ++c) u[c] = std::sin(1.0 + 2.0 * c);  // a mixed direction
  Eigen::MatrixXd R = probed<D>(s, o, h, changes, &u);
  EXPECT_EQ(changes, 0) << "a contact made or broken: the probe is not linear";
  const double scale = md.relaxed_voigt.cwiseAbs().maxCoeff();
  const Eigen::MatrixXd columns = R.leftCols(m);
  EXPECT_LT((columns - md.relaxed_voigt).cwiseAbs().maxCoeff(), 1e-5 * scale) << "probed\n"
                                                                              << columns << "\npredicted\n"
                                                                              << md.relaxed_voigt;
  EXPECT_LT((R.col(m) - md.relaxed_voigt * u).cwiseAbs().maxCoeff(), 1e-5 * scale * u.cwiseAbs().sum());
  EXPECT_GT((md.affine_voigt - md.relaxed_voigt).cwiseAbs().maxCoeff(), 0.1 * scale);
  ::testing::Test::RecordProperty("relative_error", sci((columns - md.relaxed_voigt).cwiseAbs().maxCoeff() / scale));
}

}  // namespace

TEST(ModuliResponse, Frictionless3D) { linear_response<3>(100, 1e-3, 0.0, 1); }
TEST(ModuliResponse, Frictionless2D) { linear_response<2>(60, 1e-3, 0.0, 2); }
TEST(ModuliResponse, Frictional3D) { linear_response<3>(100, 1e-3, 0.3, 1); }
TEST(ModuliResponse, Frictional2D) { linear_response<2>(60, 1e-3, 0.3, 2); }

namespace {

// The packing relaxed under every cell mode's stress (normal stresses P, shear stresses 0) by the
// barostat's FIRE, to `tolerance`: an enthalpy minimum over the cell's shape too, which a packing
// jammed at fixed shape need not be (above).
template <int D>
void stabilise(State<D>& s, double P, double tolerance) {
  StrainControl<D> ctl;
  for (int r = 0; r < kVoigt<D>; ++r) ctl.controlled.push_back({voigt_mode<D>(r), voigt_mode<D>(r), r < D ? P : 0.0});
  Workspace<D> ws;
  const auto r = relax_under_control(s, ctl, probe_options(P, false), ws, tolerance, 2000000);
  ASSERT_TRUE(r.balanced) << "residual " << r.residual << ", stress error " << r.stress_error;
}

// sigma : [B_r, B_c], the antisymmetric part the pre-stress gives the response matrix.
template <int D>
Eigen::MatrixXd commutator(const Mat<D>& sigma) {
  Eigen::MatrixXd C(kVoigt<D>, kVoigt<D>);
  for (int r = 0; r < kVoigt<D>; ++r)
    for (int c = 0; c < kVoigt<D>; ++c) {
      const Mat<D> Br = voigt_mode<D>(r), Bc = voigt_mode<D>(c);
      C(r, c) = sigma.cwiseProduct(Br * Bc - Bc * Br).sum();
    }
  return C;
}

double min_eigenvalue(const Eigen::MatrixXd& A) {
  return Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(0.5 * (A + A.transpose())).eigenvalues()[0];
}

template <int D>
Moduli<D> balanced_moduli(State<D>& s, const MechanicsOptions& o) {
  Workspace<D> ws;
  const auto r = advance(s, StrainControl<D>::fixed(), o, ws);
  EXPECT_TRUE(r.converged) << r.message;
  return elastic_moduli(s, o, ws);
}

// Frictionless, relaxed_voigt + prestress_voigt is the Hessian of the energy over the relaxed
// fluctuations, symmetric, so relaxed_voigt - relaxed_voigt^T = -sigma : [B_r, B_c] exactly (up
// to the net forces left by the balance, 1e-11 of the force scale here). The packings jammed at
// fixed shape carry shear stresses of ~1e-4 p (finite size), which the identity resolves:
// measured 9e-5 (2D) and 5e-4 (3D) of the largest modulus of asymmetry, removed to 2e-15.
template <int D>
void frictionless_symmetry(int n, std::uint64_t seed) {
  State<D> s = jammed<D>(n, 1e-3, 0.0, seed);
  const Moduli<D> md = balanced_moduli(s, probe_options(1e-3, false));
  const Eigen::MatrixXd& M = md.relaxed_voigt;
  const double scale = M.cwiseAbs().maxCoeff();
  const Eigen::MatrixXd comm = commutator<D>(md.stress);
  EXPECT_GT(comm.cwiseAbs().maxCoeff(), 1e-6 * scale) << "the shear stresses are resolved";
  EXPECT_LT((M - M.transpose() + comm).cwiseAbs().maxCoeff(), 1e-10 * scale);
  ::testing::Test::RecordProperty("commutator_defect", sci((M - M.transpose() + comm).cwiseAbs().maxCoeff() / scale));
  const Eigen::MatrixXd H = M + md.prestress_voigt, Ha = md.affine_voigt + md.prestress_voigt;
  EXPECT_LT((H - H.transpose()).cwiseAbs().maxCoeff(), 1e-10 * scale);
  EXPECT_LT((Ha - Ha.transpose()).cwiseAbs().maxCoeff(), 1e-12 * scale);
  EXPECT_NEAR(md.asymmetry * scale, (M - M.transpose()).cwiseAbs().maxCoeff(), 1e-15);
}

// At an enthalpy minimum over the particles and the cell, the relaxed moduli are stable and below
// the affine ones in every direction: the affine minus the relaxed matrix is (1/V) K_ex^T K^+ K_xe
// with K positive semidefinite there and K_ex = K_xe (frictionless, up to the net forces).
template <int D>
void stable_below_affine(int n, std::uint64_t seed) {
  State<D> s = jammed<D>(n, 1e-3, 0.0, seed);
  stabilise<D>(s, 1e-3, 1e-8);
  const Moduli<D> md = balanced_moduli(s, probe_options(1e-3, false));
  const double scale = md.relaxed_voigt.cwiseAbs().maxCoeff();
  EXPECT_LT(md.stress.cwiseAbs().maxCoeff() - md.pressure, 1e-7 * md.pressure) << "stress isotropic, on P";
  EXPECT_GT(md.min_eigenvalue, 1e-3 * scale);
  ::testing::Test::RecordProperty("min_eigenvalue", sci(md.min_eigenvalue));
  EXPECT_GT(md.shear_modulus, 0.0);
  EXPECT_LT(md.asymmetry, 1e-8);
  EXPECT_GT(min_eigenvalue(md.affine_voigt - md.relaxed_voigt), -1e-12 * scale);
  EXPECT_LT(md.shear_modulus, md.affine_shear_modulus);
  EXPECT_LT(md.bulk_modulus, md.affine_bulk_modulus);
}

// With friction (all sticking) the tangent is the engine's incremental law, which is not
// hyperelastic: the stored tangential forces turn with the contacts, and the mode's mean spin
// leaves a tangential mismatch (1 - (R_i + R_j) / |l|) W l at every contact. Its asymmetry beyond
// the commutator is of the pre-stress's order, (f / k_n r): measured 1.5e-4 of the largest modulus
// at P = 1e-3 and 2.6e-5 at 1e-4 (3D), 9e-5 at 1e-3 (2D). The packings are stable as jammed.
template <int D>
void frictional_properties(int n, std::uint64_t seed) {
  State<D> s = jammed<D>(n, 1e-3, 0.3, seed);
  const Moduli<D> md = balanced_moduli(s, probe_options(1e-3, true));
  const Eigen::MatrixXd& M = md.relaxed_voigt;
  const double scale = M.cwiseAbs().maxCoeff();
  const double defect = (M - M.transpose() + commutator<D>(md.stress)).cwiseAbs().maxCoeff() / scale;
  EXPECT_LT(defect, 1e-3);
  ::testing::Test::RecordProperty("asymmetry_beyond_commutator", sci(defect));
  EXPECT_GT(md.min_eigenvalue, 1e-2 * scale);
  EXPECT_GT(min_eigenvalue(md.affine_voigt - md.relaxed_voigt), 0.0);
}

}  // namespace

TEST(ModuliProperties, FrictionlessAsymmetryIsThePrestressCommutator3D) { frictionless_symmetry<3>(100, 1); }
TEST(ModuliProperties, FrictionlessAsymmetryIsThePrestressCommutator2D) { frictionless_symmetry<2>(60, 2); }
TEST(ModuliProperties, StableUnderShearAndBelowAffine3D) { stable_below_affine<3>(100, 1); }
TEST(ModuliProperties, StableUnderShearAndBelowAffine2D) { stable_below_affine<2>(60, 2); }
TEST(ModuliProperties, FrictionalStableNearlySymmetric3D) { frictional_properties<3>(100, 1); }
TEST(ModuliProperties, FrictionalStableNearlySymmetric2D) { frictional_properties<2>(60, 2); }

// Jamming: one frictionless packing, jammed at P = 1e-2 and decompressed (each step an enthalpy
// minimum over the cell's shape, so that G stays positive) to 1e-5. The shear modulus vanishes
// with the pressure, relative to the bulk modulus and to the affine shear modulus, while B stays
// finite (O'Hern et al., PRE 68, 011306 (2003)). Measured (100 spheres): G/B 0.322, 0.102, 0.062,
// 0.044 at P = 1e-2 ... 1e-5, B 0.211 -> 0.139, G / G_affine 0.43 -> 0.05; 300 spheres: G/B
// 0.234 -> 0.026 (finite size flattens the p^(1/2) law below 1e-4).
TEST(ModuliProperties, ShearModulusVanishesAtJamming) {
  State<3> s = jammed<3>(100, 1e-2, 0.0, 3);
  std::vector<Moduli<3>> md;
  for (double P : {1e-2, 1e-3, 1e-4, 1e-5}) {
    stabilise<3>(s, P, 1e-9);
    Workspace<3> ws;
    md.push_back(elastic_moduli(s, probe_options(P, false), ws));
    EXPECT_NEAR(md.back().pressure, P, 1e-6 * P);
    EXPECT_GT(md.back().shear_modulus, 0.0) << "P " << P;
  }
  auto ratio = [](const Moduli<3>& x) { return x.shear_modulus / x.bulk_modulus; };
  for (std::size_t k = 1; k < md.size(); ++k) EXPECT_LT(ratio(md[k]), ratio(md[k - 1])) << k;
  EXPECT_LT(ratio(md.back()), 0.25 * ratio(md.front()));
  EXPECT_GT(md.back().bulk_modulus, 0.5 * md.front().bulk_modulus);
  EXPECT_LT(md.back().shear_modulus, 0.1 * md.back().affine_shear_modulus);
  EXPECT_GT(md.front().shear_modulus, 0.3 * md.front().affine_shear_modulus);
}

// Rattlers and floating clusters are left out, with their contacts: an FCC crystal (kDelta
// overlap) with a loose sphere in one octahedral hole (R 0.3, no contact), an overlapping dimer in
// another (R 0.2 each, one contact each) and a triangle of overlapping spheres in a third (R 0.15,
// two contacts each, 1.23 from the nearest site, which they touch at 1.15). Frictionless all six are
// rattlers (fewer than 4 contacts); with friction the loose sphere and the dimer are (fewer than
// 2) and the triangle is a floating cluster. Either way the moduli are the crystal's closed form,
// and the workspace serves the whole state afterwards.
TEST(ModuliNetwork, RattlersAndFloatingClustersAreLeftOut) {
  const double L = 2.0 - kDelta, s2 = std::sqrt(2.0), A = s2 * L, p = 2.0 * s2 * kDelta / (L * L);
  State<3> s = fcc(2, L);
  auto add = [&](const Vec<3>& x, double R) {
    s.position.push_back(x);
    s.radius.push_back(R);
  };
  add(A * Vec<3>(0.75, 0.75, 0.75), 0.3);
  const Vec<3> h2 = A * Vec<3>(0.75, 0.25, 0.25);
  add(h2 - Vec<3>(0.19, 0, 0), 0.2);
  add(h2 + Vec<3>(0.19, 0, 0), 0.2);
  const Vec<3> h3 = A * Vec<3>(0.25, 0.75, 0.25);
  const double side = 0.29, rc = side / std::sqrt(3.0);
  for (int k = 0; k < 3; ++k) add(h3 + rc * Vec<3>(std::cos(2 * M_PI * k / 3), std::sin(2 * M_PI * k / 3), 0), 0.15);
  for (double kappa : {0.0, 0.5}) {
    State<3> t = s;
    const MechanicsOptions o = lattice_options(kappa);
    Workspace<3> ws;
    refresh_contacts(t, o, ws);
    ASSERT_EQ(t.contacts.size(), 6u * 32u + 1u + 3u);
    const Moduli<3> md = elastic_moduli(t, o, ws);
    EXPECT_EQ(md.particles_used, 32);
    EXPECT_EQ(md.rattlers_excluded, kappa > 0.0 ? 3 : 6);
    EXPECT_EQ(md.floating_excluded, kappa > 0.0 ? 3 : 0);
    EXPECT_EQ(md.contacts_used, 6 * 32);
    // The dimer's contact (overlap 0.02, as the crystal's) is the largest force left out; the mean
    // is over the crystal's 192 contacts, the dimer's and the triangle's three (overlap 0.01).
    const double mean = (193 * 0.02 + 3 * 0.01) / 196;
    EXPECT_NEAR(md.excluded_force, 0.02 / mean, 1e-9);
    EXPECT_NEAR(md.force_residual, 0.02 / mean, 1e-9) << "the dimer pushes itself apart";
    const double kt = kappa;
    const auto want =
        cubic<3>(s2 * (1.0 + kt) / L - 1.5 * p, (1.0 - kt) / (s2 * L) + 0.25 * p, (1.0 + kt) / (s2 * L) - 0.75 * p);
    expect_voigt<3>(md.relaxed_voigt, want, 1e-9 * want(0, 0), "planted, kappa " + std::to_string(kappa));
    EXPECT_NEAR(md.volume, t.box.volume(), 0.0);
    const auto r = advance(t, StrainControl<3>::fixed(), o, ws);
    EXPECT_TRUE(r.converged) << r.message;
    EXPECT_EQ(measure(t, o).particles, t.size());
  }
}

// Zero modes beyond the translations: a sticking chain of 8 spheres spanning the cell along x
// (each with two opposite contacts) can spin every sphere about the chain and bend (each pair of
// spheres roll on each other): K is singular well beyond the pinned translations. The loads of
// every mode are orthogonal to those modes, and the moduli are the chain's: axial
// (N / V)(k_n L^2 - f L) and nothing else. The simple shears' mean spin turns every sphere against
// its neighbours in the affine field (affine (N / V) k_t L R / 2 for the shear 01 and 02) and the
// counter-rotation relaxes it to zero. Frictionless the chain is all rattlers: no network, zeros.
TEST(ModuliNetwork, SingularChainHasOnlyItsAxialStiffness) {
  const int N = 8;
  const double L = 2.0 - kDelta, f = kDelta;
  State<3> s;
  s.box = Box<3>(Vec<3>(N * L, 10.0, 10.0).asDiagonal());
  for (int i = 0; i < N; ++i) s.position.push_back(Vec<3>((i + 0.5) * L, 5.0, 5.0));
  s.radius.assign(N, 1.0);
  const MechanicsOptions o = lattice_options(0.5);
  Workspace<3> ws;
  refresh_contacts(s, o, ws);
  const Moduli<3> md = elastic_moduli(s, o, ws);
  const double V = s.box.volume();
  Eigen::MatrixXd want = Eigen::MatrixXd::Zero(6, 6);
  want(0, 0) = N * (L * L - f * L) / V;
  EXPECT_EQ(md.particles_used, N);
  EXPECT_LT(md.solve_residual, 1e-12);
  expect_voigt<3>(md.relaxed_voigt, want, 1e-12 * want(0, 0), "chain relaxed");
  EXPECT_NEAR(md.affine_voigt(3, 3), N * 0.5 * L * 1.0 / (2.0 * V), 1e-12) << "affine shear 01";
  EXPECT_NEAR(md.affine_voigt(4, 4), N * 0.5 * L * 1.0 / (2.0 * V), 1e-12) << "affine shear 02";
  const Moduli<3> none = elastic_moduli(s, lattice_options(0.0), ws);
  EXPECT_EQ(none.particles_used, 0);
  EXPECT_EQ(none.rattlers_excluded, N);
  EXPECT_EQ(none.relaxed_voigt.cwiseAbs().maxCoeff(), 0.0);
  EXPECT_EQ(none.bulk_modulus, 0.0);
}

// options.solver == kCg: block-Jacobi CG instead of the factorisation, for a symmetric K, gives
// the same moduli (the solves to 1e-12; a packing compacted without friction has no tangential
// force, so its sticking K is symmetric too).
TEST(ModuliNetwork, ConjugateGradientsAgreeWithTheFactorisation) {
  State<3> s = jammed<3>(100, 1e-3, 0.0, 1);
  for (bool sticking : {false, true}) {
    MechanicsOptions o = probe_options(1e-3, sticking);
    Workspace<3> ws;
    const Moduli<3> direct = elastic_moduli(s, o, ws);
    o.solver = SolverKind::kCg;
    const Moduli<3> cg = elastic_moduli(s, o, ws);
    EXPECT_EQ(direct.solver, "cholmod");
    EXPECT_EQ(cg.solver, "cg");
    EXPECT_LT(cg.solve_residual, 1e-11);
    const double scale = direct.relaxed_voigt.cwiseAbs().maxCoeff();
    EXPECT_LT((cg.relaxed_voigt - direct.relaxed_voigt).cwiseAbs().maxCoeff(), 1e-9 * scale) << "sticking " << sticking;
  }
}
