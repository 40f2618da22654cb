// Elastic response of compressed crystals of linear contacts (k_n = 1, k_t = 0.8 k_n, never
// sliding) from the engine (assembled, solved, measured) against the moduli derived by hand.
//
// Derivation. A contact c with branch l = L n, tangent k = k_n n n + k_t (I - n n), under the
// affine motion of a symmetric strain eps with every particle spinning with the mean spin W:
// Delta = eps l + W l - (R_i + R_j) W x n = eps l (to O(delta / L)), so the force on j changes by
// -k eps l and, with sigma = (1/V) sum f (x) l compression positive,
//     d sigma_ab = -C_abcd eps_cd,   C_abcd = (L^2 / V) sum_c [k_n n_a n_b n_c n_d + k_t (delta_ac - n_a n_c) n_b n_d].
// Pre-stress terms (force rotating with the contact, volume change) are O(f_n / (k_n L)) = O(delta/L)
// relative: 5e-5 here, inside the 5e-4 tolerance.
//
// Simple cubic, spacing a = L, V = a^3 per particle, 3 contacts per particle along x, y, z:
//   C11 = k_n / a,  C12 = 0,  C44 (d sigma_xy = -C44 gamma for dE_xy = gamma, eps_xy = gamma/2):
//   contacts along x give (eps n)_y = gamma/2 to sigma_yx, along y (eps n)_x = gamma/2 to sigma_xy:
//   C44 = k_t / (2 a).  Frictionless (k_t = 0): C44 = 0 (SC is unstable in shear, only pre-stress).
// FCC, cube side A = sqrt(2) L, 4 particles and 24 contacts per cube, 6 directions (1,+-1,0)/sqrt2
// and permutations, each 4 times: prefactor 4 L^2 / A^3 = 2 / A; over the 6 directions
//   sum n_x^4 = 1, sum n_x^2 n_y^2 = 1/2, sum n_x^2 = 2, so
//   C11 = (2/A)[k_n + k_t (2 - 1)]                = 2 (k_n + k_t) / A,
//   C12 = (2/A)[k_n/2 - k_t/2]                    = (k_n - k_t) / A,
//   C44 = (1/2)(C_xyxy + C_xyyx) * 2 with C_xyxy = (2/A)(k_n/2 + 3 k_t/2), C_xyyx = (2/A)(k_n/2 - k_t/2):
//        d sigma_xy = -(gamma/2)(C_xyxy + C_xyyx)  =>  C44 = (k_n + k_t) / A.
//   Check: k_t = 0 gives C11 = 2 k_n / A, C12 = C44 = k_n / A (Cauchy relation of central forces).
// Why affine is exact here (no fluctuations): every particle is a centre of inversion, so the
// force changes from the contacts at +l and -l cancel; their torques (r x F, both even under
// inversion) add, but their sum over a particle is proportional to e_ijk eps_kl F_jl with the
// fabric F = sum n n = c I for these cubic crystals, which vanishes for symmetric eps. So the
// affine field is the equilibrium, and the engine must find it (zero fluctuation).
#include <gtest/gtest.h>

#include <cmath>

#include "helpers.hpp"

namespace {
using namespace mphys;

constexpr double kInf = std::numeric_limits<double>::infinity();

struct Response {
  Mat<3> dsigma;             // (sigma_1 - sigma_0) / h
  double max_fluct = 0.0;    // largest |x - affine(x0)|
  double max_rot_err = 0.0;  // largest |theta - theta0 - spin|
  int iterations = 0;
};

Response respond(State<3> s, const Mat<3>& mode, double mu, double h = 1e-6) {
  MechanicsOptions o;
  o.mu = mu;
  o.kt_ratio = 0.8;
  o.tolerance = 1e-10;
  o.reference_pressure = 1e-5;
  Workspace<3> ws;
  refresh_contacts(s, o, ws);
  const auto m0 = measure(s, o);
  EXPECT_LT(m0.max_force_residual, 1e-12) << "a perfect crystal is balanced";
  const State<3> s0 = s;
  StrainControl<3> c;
  c.imposed = h * mode;
  const auto r = advance(s, c, o, ws);
  EXPECT_TRUE(r.converged) << r.message;
  EXPECT_EQ(r.contacts_made + r.contacts_broken, 0);
  Response out;
  out.iterations = r.iterations;
  out.dsigma = (measure(s, o).stress - m0.stress) / h;
  const Mat<3> dE = h * mode;
  const Vec<3> spin(0.5 * (dE(2, 1) - dE(1, 2)), 0.5 * (dE(0, 2) - dE(2, 0)), 0.5 * (dE(1, 0) - dE(0, 1)));
  for (int i = 0; i < s.size(); ++i) {
    out.max_fluct =
        std::max(out.max_fluct, s.box.minimum_image(Vec<3>(s.position[i] - Box<3>::affine(dE, s0.position[i]))).norm());
    if (mu > 0.0) out.max_rot_err = std::max(out.max_rot_err, (s.rotation[i] - s0.rotation[i] - spin).norm());
  }
  return out;
}

Mat<3> unit(int a, int b) {
  Mat<3> m = Mat<3>::Zero();
  m(a, b) = 1.0;
  return m;
}

void expect_moduli(const State<3>& crystal, double mu, double C11, double C12, double C44, const char* what) {
  const double tol = 5e-4 * C11;
  const double h = 1e-6;
  // Uniaxial strain along each axis: d sigma_aa = -C11 e, the other two = -C12 e, no shear.
  for (int a = 0; a < 3; ++a) {
    const Response r = respond(crystal, unit(a, a), mu, h);
    for (int b = 0; b < 3; ++b)
      EXPECT_NEAR(r.dsigma(b, b), a == b ? -C11 : -C12, tol) << what << " e_" << a << a << " sigma_" << b << b;
    EXPECT_NEAR(r.dsigma(0, 1), 0.0, tol) << what;
    EXPECT_NEAR(r.dsigma(1, 2), 0.0, tol) << what;
    EXPECT_LT(r.max_fluct, 1e-4 * h) << what << ": the affine field is the equilibrium";
    EXPECT_LT(r.max_rot_err, 1e-4 * h) << what;
  }
  // Simple shears in the three planes (upper-triangular dE_ab = gamma): d sigma_ab = d sigma_ba =
  // -C44 gamma, normal stresses unchanged.
  for (const auto& [a, b] : {std::pair{0, 1}, std::pair{1, 2}, std::pair{0, 2}}) {
    const Response r = respond(crystal, unit(a, b), mu, h);
    EXPECT_NEAR(r.dsigma(a, b), -C44, tol) << what << " shear " << a << b;
    EXPECT_NEAR(r.dsigma(b, a), -C44, tol) << what << " shear " << a << b;
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(r.dsigma(c, c), 0.0, tol) << what << " shear " << a << b;
    EXPECT_LT(r.max_fluct, 1e-4 * h) << what << " shear: the affine field is the equilibrium";
    EXPECT_LT(r.max_rot_err, 1e-4 * h) << what << " shear";
  }
}

TEST(Lattice, SimpleCubicFrictional) {
  const double a = 2.0 - 1e-4;  // compressed: overlap 1e-4 R
  const double kn = 1.0, kt = 0.8;
  expect_moduli(simple_cubic(4, a), kInf, kn / a, 0.0, kt / (2.0 * a), "SC k_t = 0.8");
}

TEST(Lattice, SimpleCubicFrictionlessHasNoShearStiffness) {
  const double a = 2.0 - 1e-4;
  const Response r = respond(simple_cubic(4, a), unit(0, 1), 0.0);
  // Only the pre-stress (p ~ f_n / a^2 ~ 2.5e-5) remains, C44 = 0.
  EXPECT_LT(std::abs(r.dsigma(0, 1)), 1e-3 / a);
  const Response rx = respond(simple_cubic(4, a), unit(0, 0), 0.0);
  EXPECT_NEAR(rx.dsigma(0, 0), -1.0 / a, 5e-4 / a);
}

TEST(Lattice, FccFrictional) {
  const double L = 2.0 - 1e-4;
  const double A = std::sqrt(2.0) * L;
  const double kn = 1.0, kt = 0.8;
  expect_moduli(fcc(3, L), kInf, 2.0 * (kn + kt) / A, (kn - kt) / A, (kn + kt) / A, "FCC k_t = 0.8");
}

TEST(Lattice, FccFrictionlessCauchy) {
  const double L = 2.0 - 1e-4;
  const double A = std::sqrt(2.0) * L;
  expect_moduli(fcc(3, L), 0.0, 2.0 / A, 1.0 / A, 1.0 / A, "FCC frictionless");
}

}  // namespace
