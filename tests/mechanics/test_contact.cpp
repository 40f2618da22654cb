// Contact laws and the single-contact kernel against hand-computed values (reference convention in
// contact_law.hpp), stiffness = finite difference of force, Coulomb cone, rolling.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "granular/mechanics/contact_law.hpp"
#include "granular/mechanics/quasistatic.hpp"
#include "granular/mechanics/solvers.hpp"

using namespace granular;
using namespace granular::mechanics;

namespace {

std::vector<NormalLaw> all_laws() {
  std::vector<NormalLaw> v{NormalLaw::linear(1.0)};
  for (double lam : {0.0, 1.0 / 3.0, 0.5, 1.0}) v.push_back(NormalLaw::power(lam, 1.3e-4, 1e-2));
  return v;
}

}  // namespace

TEST(NormalLaw, LinearIsReference) {
  const NormalLaw L = NormalLaw::linear();
  EXPECT_DOUBLE_EQ(L.force(1e-4), 1e-4);
  EXPECT_DOUBLE_EQ(L.stiffness(1e-4), 1.0);
  EXPECT_EQ(L.force(-1e-3), 0.0);  // no tension: an open contact carries nothing
  EXPECT_EQ(L.stiffness(0.0), 0.0);
}

TEST(NormalLaw, PowerLawScalingAndFloor) {
  const double fref = 1.3e-4;
  for (double lam : {0.0, 1.0 / 3.0, 0.5, 1.0}) {
    const NormalLaw L = NormalLaw::power(lam, fref, 1e-2);
    // k_n = 1 at f_ref (the scaling of C that makes lambdas comparable at the confining pressure).
    const double d_ref = L.overlap_uncapped(fref);
    EXPECT_NEAR(L.force(d_ref), fref, 1e-9 * fref) << lam;
    EXPECT_NEAR(L.stiffness(d_ref), 1.0, 1e-7) << lam;
    // Below the floor force the stiffness is constant, finite and positive even for lambda = 1.
    EXPECT_NEAR(L.stiffness(0.5 * L.delta0), std::pow(1e-2, lam), 1e-12) << lam;
    EXPECT_GT(L.stiffness(1e-12), 0.0);
    // k = C F^lambda above the floor.
    const double d = 3.0 * d_ref;
    EXPECT_NEAR(L.stiffness(d), L.C * std::pow(L.force(d), lam), 1e-9 * L.stiffness(d)) << lam;
    // Deep overlap stays finite (linear continuation beyond 1e6 f_ref).
    EXPECT_TRUE(std::isfinite(L.force(0.5)));
  }
}

TEST(NormalLaw, StiffnessIsFiniteDifferenceOfForceAndForceOfEnergy) {
  for (const NormalLaw& L : all_laws()) {
    for (double d : {1e-7, 3e-6, 1e-5, 5e-5, 2e-4, 1e-3}) {
      const double h = 1e-6 * d;
      const double fd = (L.force(d + h) - L.force(d - h)) / (2 * h);
      EXPECT_NEAR(L.stiffness(d), fd, 1e-5 * std::abs(fd) + 1e-12) << "lambda " << L.lambda << " delta " << d;
      const double fe = (L.energy(d + h) - L.energy(d - h)) / (2 * h);
      EXPECT_NEAR(L.force(d), fe, 1e-5 * L.force(d) + 1e-14) << "lambda " << L.lambda << " delta " << d;
    }
  }
}

// Two spheres along x, overlap 1e-3, j displaced tangentially by (0, 2e-4, 0) and rotated.
// Hand computation (R_i = 1, R_j = 0.5, linear law, k_t = 0.8, mu = 0.5):
//  l = (1.499, 0, 0), n = x, delta = 1.5 - 1.499 = 1e-3, f_n = 1e-3.
//  rho = R_i theta_i + R_j theta_j with theta_i = (0, 0, 1e-4), theta_j = 0: rho = (0,0,1e-4);
//  rho x n = (0, 1e-4, 0).  Delta = (0, 2e-4, 0) - (0, 1e-4, 0) = (0, 1e-4, 0).
//  f_t = -0.8 * 1e-4 y = (0, -8e-5, 0); |f_t| = 8e-5 < mu f_n = 5e-4: sticking.
//  Force on j: (1e-3, -8e-5, 0). Torque on i: -R_i n x f_t = -(x cross -8e-5 y) = (0, 0, 8e-5);
//  torque on j: -R_j n x f_t = (0, 0, 4e-5).
TEST(Contact, TwoSpheresHandComputed) {
  const NormalLaw L = NormalLaw::linear();
  const Vec<3> l(1.499, 0, 0), lref(1.499, -2e-4, 0);
  Rot<3> rho(0, 0, 1e-4);
  const Vec<3> Delta = (l - lref) - rot_cross<3>(rho, l.normalized());
  EXPECT_NEAR(Delta[1], 1e-4, 1e-15);
  const auto c = evaluate_contact<3>(L, 0.5, 0.8, l, 1.0, 0.5, Vec<3>::Zero(), Delta);
  EXPECT_NEAR(c.fn, 1e-3, 1e-15);
  EXPECT_NEAR(c.ft[1], -8e-5, 1e-15);
  EXPECT_FALSE(c.sliding);
  const Rot<3> ti = -1.0 * cross_rot<3>(c.n, c.ft), tj = -0.5 * cross_rot<3>(c.n, c.ft);
  EXPECT_NEAR(ti[2], 8e-5, 1e-15);
  EXPECT_NEAR(tj[2], 4e-5, 1e-15);
  // Larger tangential motion: sliding at mu f_n along the same direction.
  const auto s = evaluate_contact<3>(L, 0.5, 0.8, l, 1.0, 0.5, Vec<3>::Zero(), Vec<3>(0, 1e-2, 0));
  EXPECT_TRUE(s.sliding);
  EXPECT_NEAR(s.ft.norm(), 0.5 * s.fn, 1e-15);
  EXPECT_NEAR(s.ft[1], -0.5 * s.fn, 1e-15);
}

// Two disks: l = (0, 1.998), n = y, delta = 2e-3, rotations theta_i = theta_j = 1e-4 about z,
// R = 1: rho = 2e-4, rho x n = 2e-4 (-n_y, n_x) = (-2e-4, 0); with no translation Delta = (2e-4, 0);
// f_t = -0.8 * 2e-4 x = (-1.6e-4, 0). Torque (z) on i: -R n x f_t = -(0*0 - 1*(-1.6e-4)) = -1.6e-4,
// on j the same.
TEST(Contact, TwoDisksHandComputed) {
  const NormalLaw L = NormalLaw::linear();
  const Vec<2> l(0, 1.998);
  Rot<2> rho;
  rho[0] = 2e-4;
  const Vec<2> Delta = Vec<2>::Zero() - rot_cross<2>(rho, l.normalized());
  const auto c = evaluate_contact<2>(L, 1.0, 0.8, l, 1.0, 1.0, Vec<2>::Zero(), Delta);
  EXPECT_NEAR(c.fn, 2e-3, 1e-15);
  EXPECT_NEAR(c.ft[0], -1.6e-4, 1e-15);
  EXPECT_NEAR(c.ft[1], 0.0, 1e-15);
  EXPECT_NEAR(-1.0 * cross_rot<2>(c.n, c.ft)[0], -1.6e-4, 1e-15);
}

// Rolling without sliding: j rolls on i (both rotate so the contact points move together):
// relative translation of the centres u = (R_i + R_j) w x n with theta_i = -w R_j/(R_i+R_j)...
// simplest: rigid rotation of the pair by angle a about i's centre, with both particles rotating
// by a: l -> R(a) l, Delta = (R(a) l - l) - (R_i + R_j) a z x n  = O(a^2).
TEST(Contact, RollingWithoutSlidingGivesNoTangentialForce) {
  const NormalLaw L = NormalLaw::linear();
  const double a = 1e-5, Ri = 1.0, Rj = 0.8;
  const Vec<3> l0(1.799, 0, 0);
  const Vec<3> l(1.799 * std::cos(a), 1.799 * std::sin(a), 0);
  const Rot<3> rho(0, 0, (Ri + Rj) * a);
  const Vec<3> Delta = (l - l0) - rot_cross<3>(rho, l.normalized());
  const auto c = evaluate_contact<3>(L, 0.5, 0.8, l, Ri, Rj, Vec<3>::Zero(), Delta);
  // The lever arms are the radii, not r/2 each: with overlap delta the rigid rotation leaves
  // |Delta_t| = a delta (relative order delta/R, documented), far below the tangential motion a r.
  EXPECT_LT(c.ft.norm(), 0.8 * a * c.overlap * 1.01);
  EXPECT_LT(c.ft.norm(), 1e-3 * 0.8 * a * l.norm());
  // A pure rolling of j on a fixed i (theta_j = a (R_i+R_j)/R_j... contact point of j moves with
  // i's surface) gives the same: Delta_t = u_j - R_j theta_j x n with u_j = (R_i+R_j) a z x n.
  Rot<3> rho2(0, 0, Rj * ((Ri + Rj) * a / Rj));
  const Vec<3> D2 = (l - l0) - rot_cross<3>(rho2, l.normalized());
  EXPECT_LT((D2 - D2.dot(l.normalized()) * l.normalized()).norm(), 1.01 * a * (Ri + Rj - l.norm()));
}

TEST(Contact, CoulombConeNeverExceeded) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1, 1);
  for (const NormalLaw& L : all_laws())
    for (double mu : {0.1, 0.5, 10.0}) {
      for (int t = 0; t < 2000; ++t) {
        Vec<3> n(u(rng), u(rng), u(rng));
        n.normalize();
        const double ov = 1e-6 + 1e-3 * std::abs(u(rng));
        const Vec<3> l = (2.0 - ov) * n;
        const Vec<3> ft0 = 1e-3 * Vec<3>(u(rng), u(rng), u(rng));
        const Vec<3> Delta = 1e-2 * Vec<3>(u(rng), u(rng), u(rng));
        const auto c = evaluate_contact<3>(L, mu, 0.8, l, 1.0, 1.0, ft0, Delta);
        ASSERT_LE(c.ft.norm(), mu * c.fn * (1 + 1e-12));
        ASSERT_LT(std::abs(c.ft.dot(c.n)), 1e-12 * (c.ft.norm() + 1e-300) + 1e-18);
      }
    }
}

// The kernel decides sticking on |f_trial|^2 with a margin and takes the exact test |f_trial| >
// mu f_n only near the cone: within a few ulps of the cone, on both sides, the decision and the
// force are those of the exact test written out here.
TEST(Contact, SlidingDecisionNearTheConeIsTheExactTest) {
  const NormalLaw L = NormalLaw::linear(1.0);
  const double mu = 0.5, kt_ratio = 0.8, ov = 1e-4;
  const Vec<3> n = Vec<3>::UnitZ(), l = (2.0 - ov) * n;
  const auto c0 = evaluate_contact<3>(L, mu, kt_ratio, l, 1.0, 1.0, Vec<3>::Zero(), Vec<3>::Zero());
  const double kt = c0.kt, limit = mu * c0.fn;  // the kernel's own overlap and law
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-1, 1);
  int sliding = 0, sticking = 0;
  for (int t = 0; t < 4000; ++t) {
    const Vec<3> dir = Vec<3>(u(rng), u(rng), 0.0).normalized();
    // |kt Delta| = limit (1 + k eps), k from -2000 to 2000 ulps of 1.
    const double k = std::ldexp(static_cast<double>(t - 2000), -52);
    const Vec<3> Delta = -(limit * (1.0 + k) / kt) * dir;
    const auto c = evaluate_contact<3>(L, mu, kt_ratio, l, 1.0, 1.0, Vec<3>::Zero(), Delta);
    const Vec<3> trial = -kt * (Delta - Delta.dot(n) * n);
    const bool exact = trial.norm() > limit;
    ASSERT_EQ(c.sliding, exact) << "t = " << t;
    if (exact) {
      ++sliding;
      ASSERT_EQ(c.ft, (limit * (trial / trial.norm())).eval());
    } else {
      ++sticking;
      ASSERT_EQ(c.ft, trial);
    }
  }
  EXPECT_GT(sliding, 1000);  // both sides of the cone were sampled
  EXPECT_GT(sticking, 1000);
}

// The contact stiffness k is the derivative of the force on j w.r.t. Delta (sticking: exact;
// sliding: the symmetric part of the consistent tangent, exact in the directions normal to t).
TEST(Contact, TangentStiffnessIsFiniteDifference) {
  for (const NormalLaw& L : all_laws()) {
    const Vec<3> n = Vec<3>(1, 2, 2) / 3.0;
    const Vec<3> l = (2.0 - 2e-4) * n;
    const Vec<3> ft0 = Vec<3>(2, -1, 0) * 1e-6;
    for (const Vec<3> base : {Vec<3>(1e-7, 0, -0.5e-7), Vec<3>(0, 0, 0)}) {
      const auto c0 = evaluate_contact<3>(L, 1e9, 0.8, l, 1.0, 1.0, ft0, base);
      for (int a = 0; a < 3; ++a) {
        Vec<3> h = Vec<3>::Zero();
        h[a] = 1e-9;
        // A displacement Delta along n also changes the overlap by -Delta.n: move l with it.
        const auto cp = evaluate_contact<3>(L, 1e9, 0.8, l + h.dot(n) * n, 1.0, 1.0, ft0, base + h);
        const auto cm = evaluate_contact<3>(L, 1e9, 0.8, l - h.dot(n) * n, 1.0, 1.0, ft0, base - h);
        const Vec<3> fd = -(cp.force() - cm.force()) / 2e-9;
        // Tangential stiffness uses k_t(f_n) of the current force: compare tangential columns
        // with k and the normal response with k_n n n.
        for (int b = 0; b < 3; ++b) EXPECT_NEAR(c0.k(b, a), fd[b], 2e-3 * c0.kn + 1e-9) << L.lambda;
      }
    }
  }
}
