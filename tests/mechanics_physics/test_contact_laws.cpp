// Contact laws (Appendix I, eqs. 21-30) against hand calculations, finite differences and the
// Coulomb cone. Conventions (contact_law.hpp): n from i to j, delta = R_i + R_j - r, the force
// returned is the force ON j; the torque on a particle is (contact point - centre) x force.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "helpers.hpp"

namespace {
using namespace mphys;

constexpr double kInf = std::numeric_limits<double>::infinity();

// ---------------------------------------------------------------------------------------------
// Two spheres, by hand. R_i = 1, R_j = 0.5, l = (1.2, 0.5, 0): r = 1.3, n = (12, 5, 0)/13,
// delta = 1.5 - 1.3 = 0.2. Linear law k_n = 1: f_n = 0.2.
// Tangential: no history, Delta = (0, 0, 0.1) (already tangential, n_z = 0), k_t = 0.8:
// f_t = -k_t Delta_t = (0, 0, -0.08); mu = 0.5: mu f_n = 0.1 > 0.08, sticking.
// Force on j: 0.2 n + f_t = (0.184615..., 0.0769231..., -0.08).
// Torque on i: contact point x_i + R_i n, force -f: (12/13, 5/13, 0) x (0, 0, 0.08)
//   = (5/13 * 0.08, -12/13 * 0.08, 0) = (0.0307692, -0.0738462, 0) (the normal part is radial).
// Torque on j: contact point x_j - R_j n, force f: -0.5 n x (0, 0, -0.08) = 0.5 n x (0,0,0.08)
//   = (0.0153846, -0.0369231, 0).
TEST(ContactLaw, TwoSpheresByHand) {
  const NormalLaw law = NormalLaw::linear(1.0);
  const Vec<3> l(1.2, 0.5, 0.0);
  const auto c = evaluate_contact<3>(law, 0.5, 0.8, l, 1.0, 0.5, Vec<3>::Zero(), Vec<3>(0, 0, 0.1));
  EXPECT_NEAR(c.overlap, 0.2, 1e-15);
  EXPECT_NEAR(c.fn, 0.2, 1e-15);
  EXPECT_FALSE(c.sliding);
  const Vec<3> f = c.force();
  EXPECT_NEAR(f[0], 0.2 * 12.0 / 13.0, 1e-15);
  EXPECT_NEAR(f[1], 0.2 * 5.0 / 13.0, 1e-15);
  EXPECT_NEAR(f[2], -0.08, 1e-15);

  // The same contact as a two-particle state: torques from the engine's measure() (|T|/R, max over
  // particles) and from the physical definition in helpers.hpp, against the hand values.
  State<3> s;
  s.box = Box<3>::cube(10.0);
  s.position = {Vec<3>(3, 3, 3), Vec<3>(4.2, 3.5, 3)};
  s.radius = {1.0, 0.5};
  s.rotation.assign(2, Rot<3>::Zero());
  Contact<3> ct;
  ct.i = 0;
  ct.j = 1;
  ct.normal_force = c.fn;
  ct.tangential_force = c.ft;
  s.contacts = {ct};
  const auto b = balance(s);
  EXPECT_NEAR(b.torque[0][0], 0.08 * 5.0 / 13.0, 1e-15);
  EXPECT_NEAR(b.torque[0][1], -0.08 * 12.0 / 13.0, 1e-15);
  EXPECT_NEAR(b.torque[0][2], 0.0, 1e-15);
  EXPECT_NEAR(b.torque[1][0], 0.04 * 5.0 / 13.0, 1e-15);
  EXPECT_NEAR(b.torque[1][1], -0.04 * 12.0 / 13.0, 1e-15);
  MechanicsOptions mo;
  mo.mu = 0.5;
  const auto m = measure(s, mo);
  EXPECT_NEAR(m.max_force_residual, std::sqrt(0.2 * 0.2 + 0.08 * 0.08), 1e-14);
  EXPECT_NEAR(m.max_torque_residual, 0.08, 1e-14);  // |T_i|/R_i = |T_j|/R_j = |f_t|
  EXPECT_NEAR(m.max_cone_ratio, 0.8, 1e-14);        // 0.08 / (0.5 * 0.2)
  // sigma = (1/V) f (x) l, compression positive: sigma_xx = 0.2 * 12/13 * 1.2 / 1000.
  EXPECT_NEAR(m.stress(0, 0), 0.2 * 12.0 / 13.0 * 1.2 / 1000.0, 1e-17);
  EXPECT_NEAR(m.stress(2, 0), -0.08 * 1.2 / 1000.0, 1e-17);
}

// Two disks, by hand. R_i = 1, R_j = 1.05, l = (1.6, 1.2): r = 2, n = (0.8, 0.6), delta = 0.05,
// f_n = 0.05. Tangent t = z x n = (-0.6, 0.8). Delta = 0.01 t: f_t = -0.008 t = (0.0048, -0.0064),
// mu = 0.5 (limit 0.025): sticking. Torques (z): on i, R_i n x (-f) = -R_i (n x f_t) with
// n x f_t = 0.8 (-0.0064) - 0.6 (0.0048) = -0.008, so +0.008; on j, -R_j n x f = +0.0084.
// Sliding: Delta = 0.1 t gives the trial -0.08 t, |.| > 0.025: f_t = -0.025 t (direction kept).
TEST(ContactLaw, TwoDisksByHand) {
  const NormalLaw law = NormalLaw::linear(1.0);
  const Vec<2> l(1.6, 1.2), t(-0.6, 0.8);
  auto c = evaluate_contact<2>(law, 0.5, 0.8, l, 1.0, 1.05, Vec<2>::Zero(), Vec<2>(0.01 * t));
  EXPECT_NEAR(c.fn, 0.05, 1e-15);
  EXPECT_FALSE(c.sliding);
  EXPECT_NEAR(c.ft[0], 0.0048, 1e-15);
  EXPECT_NEAR(c.ft[1], -0.0064, 1e-15);

  State<2> s;
  s.box = Box<2>::cube(10.0);
  s.position = {Vec<2>(3, 3), Vec<2>(4.6, 4.2)};
  s.radius = {1.0, 1.05};
  s.rotation.assign(2, Rot<2>::Zero());
  Contact<2> ct;
  ct.i = 0;
  ct.j = 1;
  ct.normal_force = c.fn;
  ct.tangential_force = c.ft;
  s.contacts = {ct};
  const auto b = balance(s);
  EXPECT_NEAR(b.torque[0][0], 0.008, 1e-15);
  EXPECT_NEAR(b.torque[1][0], 0.0084, 1e-15);
  EXPECT_NEAR(b.force[1][0], 0.05 * 0.8 + 0.0048, 1e-15);
  EXPECT_NEAR(b.force[0][1], -(0.05 * 0.6 - 0.0064), 1e-15);

  c = evaluate_contact<2>(law, 0.5, 0.8, l, 1.0, 1.05, Vec<2>::Zero(), Vec<2>(0.1 * t));
  EXPECT_TRUE(c.sliding);
  EXPECT_NEAR(c.ft[0], -0.025 * t[0], 1e-15);
  EXPECT_NEAR(c.ft[1], -0.025 * t[1], 1e-15);
}

// The rotation convention end to end, through the engine: two touching disks (R = 1) stacked
// along y, l = (0, L), L = 2 - delta, under a simple-shear increment dE(0,1) = g (x moves with y),
// never sliding (mu = inf), evaluated before any Newton correction (tolerance 1e30: the increment
// is "converged" at iteration 0, so the stored forces are those of the affine motion).
// Affine motion: u_j - u_i = dE l = (g L, 0); both disks spin with the mean spin
// w = (dE_yx - dE_xy)/2 = -g/2 about z. Material contact points: on i at +R n = (0, 1): moves
// w z x (0, 1) = (-w, 0) = (g/2, 0); on j at -R n = (0, -1): moves u_j + w z x (0,-1) = u_j + (-g/2, 0).
// Delta = (g L - g/2 - g/2, 0) = (g (L - 1), 0), so f_t on j = -k_t g (L - 1) x-hat.
// (A sign error in the rotation term would give g (L + 1) or g L instead.)
TEST(ContactLaw, ShearSpinSignThroughEngine) {
  const double delta = 0.01, g = 1e-4, L = 2.0 - delta;
  State<2> s;
  s.box = Box<2>::cube(10.0);
  s.position = {Vec<2>(5, 4), Vec<2>(5, 4 + L)};
  s.radius = {1.0, 1.0};
  s.rotation.assign(2, Rot<2>::Zero());
  MechanicsOptions mo;
  mo.mu = kInf;
  mo.tolerance = 1e30;
  Workspace<2> ws;
  refresh_contacts(s, mo, ws);
  ASSERT_EQ(s.contacts.size(), 1u);
  StrainControl<2> c;
  c.imposed(0, 1) = g;
  const auto r = advance(s, c, mo, ws);
  ASSERT_TRUE(r.converged) << r.message;
  ASSERT_EQ(s.contacts.size(), 1u);
  const auto& ct = s.contacts[0];
  const double sign = ct.i == 0 ? 1.0 : -1.0;  // force on j; flip if the engine stored (1, 0)
  EXPECT_NEAR(sign * ct.tangential_force[0], -0.8 * g * (L - 1.0), 1e-6 * 0.8 * g);
  EXPECT_NEAR(ct.tangential_force[1], 0.0, 2.0 * g * 0.8 * g);  // O(g^2): the tangent plane turned by g
  EXPECT_NEAR(ct.normal_force, delta, 1e-7);
  // The rotations the engine applied are the mean spin -g/2.
  EXPECT_NEAR(s.rotation[0][0], -0.5 * g, 1e-18);
  EXPECT_NEAR(s.rotation[1][0], -0.5 * g, 1e-18);
}

// ---------------------------------------------------------------------------------------------
// Power laws (eq. 21): dF/d delta = C F^lambda with C = f_ref^-lambda (k_n = 1 at f_n = f_ref),
// stiffness floor k_floor = C f_floor^lambda below f_floor = 0.01 f_ref. Hand values for
// f_ref = 1e-4 (f_floor = 1e-6), integrating dF/d delta = C F^lambda from (delta_0, f_floor),
// delta_0 = f_floor / k_floor:
//  lambda = 1/2: C = 100, k_floor = 0.1, delta_0 = 1e-5; at delta = 1e-4:
//     sqrt F = 1e-3 + (C/2)(9e-5) = 5.5e-3, F = 3.025e-5, k = C sqrt F = 0.55.
//  lambda = 1/3: C = 1e4^(1/3) = 21.5443469, k_floor = C 1e-2, delta_0 = 4.6415888e-6; at 1e-4:
//     F^(2/3) = 1e-4 + (2/3) C (1e-4 - delta_0), F = 5.633897825e-5, k = C F^(1/3) = 0.8259168417.
//  lambda = 1: C = 1e4, k_floor = 0.01, delta_0 = 1e-4; at 3e-4: F = 1e-6 exp(C 2e-4) = 1e-6 e^2
//     = 7.389056099e-6, k = C F = 0.07389056099.
//  lambda = 0: C = 1, the linear law F = delta (k_floor = 1).
TEST(ContactLaw, PowerLawHandValues) {
  struct Case {
    double lambda, delta, F, k;
  };
  const Case cases[] = {{0.5, 1e-4, 3.025e-5, 0.55},
                        {1.0 / 3.0, 1e-4, 5.633897824503015e-05, 0.8259168417252286},
                        {1.0, 3e-4, 7.38905609893065e-06, 0.0738905609893065},
                        {0.0, 1e-4, 1e-4, 1.0}};
  for (const auto& cs : cases) {
    const NormalLaw law = NormalLaw::power(cs.lambda, 1e-4);
    double F, k;
    law.evaluate(cs.delta, F, k);
    EXPECT_NEAR(F, cs.F, 1e-9 * cs.F) << "lambda " << cs.lambda;
    EXPECT_NEAR(k, cs.k, 1e-9 * cs.k) << "lambda " << cs.lambda;
  }
  // Scaling of C: k_n = 1 exactly where F = f_ref, for every lambda (runs at different lambda are
  // equally stiff at the confining pressure).
  for (double lambda : {0.0, 1.0 / 3.0, 0.5, 1.0}) {
    const NormalLaw law = NormalLaw::power(lambda, 1e-4);
    const double d = law.overlap_uncapped(1e-4);
    double F, k;
    law.evaluate(d, F, k);
    EXPECT_NEAR(F, 1e-4, 1e-10);
    EXPECT_NEAR(k, 1.0, 1e-8) << "lambda " << lambda;
  }
  // make_normal_law: f_ref = c_3 P R^2 with c_3 = 2 pi / (3 * 0.64) (documented).
  MechanicsOptions mo;
  mo.law = LawKind::kPower;
  mo.lambda = 0.5;
  mo.reference_pressure = 4e-5;
  EXPECT_NEAR(reference_force(mo, 3, 1.0), 2.0 * M_PI / (3.0 * 0.64) * 4e-5, 1e-18);
}

// The stiffness of every normal law is the derivative of its force (central differences), below
// the floor, around delta_0, in the power-law range and beyond the cap; the law obeys eq. 21
// (dF/d delta = C F^lambda) above the floor, stays finite (k = k_floor > 0) as delta -> 0 for
// lambda = 1, is continuous at delta_0, and gives no force for delta <= 0.
TEST(ContactLaw, NormalStiffnessIsDerivativeOfForce) {
  const double f_ref = 1e-4;
  std::vector<NormalLaw> laws{NormalLaw::linear(1.0)};
  for (double lambda : {0.0, 1.0 / 3.0, 0.5, 1.0}) laws.push_back(NormalLaw::power(lambda, f_ref));
  for (const auto& law : laws) {
    std::vector<double> deltas{1e-7, 3e-6, 2e-5, 1e-4, 5e-4, 2e-3};
    if (law.kind == LawKind::kPower) {
      deltas.push_back(0.5 * law.delta0);
      deltas.push_back(2.0 * law.delta0);
      deltas.push_back(2.0 * law.delta_cap);  // linear continuation beyond F_cap
    }
    for (double d : deltas) {
      const double h = 1e-6 * d;
      const double fd = (law.force(d + h) - law.force(d - h)) / (2.0 * h);
      EXPECT_NEAR(law.stiffness(d), fd, 1e-5 * std::abs(fd) + 1e-12) << "lambda " << law.lambda << " delta " << d;
      if (law.kind == LawKind::kPower && d > law.delta0 * 1.01 && d < law.delta_cap) {
        EXPECT_NEAR(fd, law.C * std::pow(law.force(d), law.lambda), 1e-5 * fd) << "eq. 21, lambda " << law.lambda;
      }
    }
    EXPECT_EQ(law.force(0.0), 0.0);
    EXPECT_EQ(law.force(-1e-3), 0.0);
    EXPECT_EQ(law.stiffness(-1e-3), 0.0);
    if (law.kind == LawKind::kPower) {
      EXPECT_GT(law.stiffness(1e-12), 0.0);
      EXPECT_TRUE(std::isfinite(law.stiffness(1e-12)));
      EXPECT_NEAR(law.force(law.delta0 * (1 + 1e-12)), law.force(law.delta0 * (1 - 1e-12)), 1e-15);
      EXPECT_NEAR(law.force(law.delta0), law.f_floor, 1e-12 * law.f_floor);
    }
  }
  EXPECT_NEAR(NormalLaw::power(1.0, f_ref).stiffness(1e-9), 0.01, 1e-15);  // k_floor = 0.01^1
}

// The contact tangent k (force on j = trial - k Delta) is the derivative of the contact force, for
// every law, in 2D and 3D, sticking and sliding:
//  - along the normal (l -> l + h n at fixed Delta): df = -k_n n h exactly for sticking contacts
//    (the normal does not turn); for sliding ones the return mapping adds -mu k_n t h, the
//    non-symmetric term the documented tangent drops, so df = -(k n + mu k_n t) h;
//  - along tangent directions e at fixed l (Delta -> Delta + h e): df = -k e h (exact also for
//    sliding, where f_n is fixed).
template <int D>
void check_tangent(const NormalLaw& law, std::mt19937_64& rng, const char* what) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const double mu = 0.4, kt = 0.8;
  int sliding_seen = 0, sticking_seen = 0;
  for (int trial = 0; trial < 40; ++trial) {
    Vec<D> dir;
    for (int a = 0; a < D; ++a) dir[a] = u(rng);
    dir.normalize();
    const double Ri = 1.0, Rj = 0.8;
    const double delta = 1e-4 * (1.0 + 0.9 * u(rng));
    const Vec<D> l = (Ri + Rj - delta) * dir;
    double fn, kn;
    law.evaluate(delta, fn, kn);
    // Random history and increment; half of them slide.
    Vec<D> ft0, dl;
    for (int a = 0; a < D; ++a) {
      ft0[a] = u(rng);
      dl[a] = u(rng);
    }
    ft0 -= ft0.dot(dir) * dir;
    ft0 *= 0.5 * mu * fn / std::max(ft0.norm(), 1e-300);
    const Vec<D> Delta = dl * (trial % 2 ? 2.0 : 0.1) * mu * fn / (kt * kn);
    const auto c = evaluate_contact<D>(law, mu, kt, l, Ri, Rj, ft0, Delta);
    ASSERT_GT(c.fn, 0.0);
    (c.sliding ? sliding_seen : sticking_seen)++;
    if (!c.sliding) EXPECT_LT((c.k - c.k.transpose()).norm(), 1e-14 * c.k.norm()) << what << ": tangent not symmetric";
    // Normal direction.
    const double h = 1e-5 * delta;
    const auto cp = evaluate_contact<D>(law, mu, kt, Vec<D>(l + h * c.n), Ri, Rj, ft0, Delta);
    const auto cm = evaluate_contact<D>(law, mu, kt, Vec<D>(l - h * c.n), Ri, Rj, ft0, Delta);
    const Vec<D> dfn = (cp.force() - cm.force()) / (2.0 * h);
    // k_t = kt_ratio k_n(delta) follows the normal force: opening by h lowers it by
    // kt_ratio (dk_n/d delta) h, so the trial force f0 - k_t Delta_t grows by
    // kt_ratio k_n' h Delta_t (zero for the linear law; outside the symmetric tangent by design).
    const double hh = 1e-4 * delta;
    const double dkn = (law.stiffness(delta + hh) - law.stiffness(delta - hh)) / (2.0 * hh);
    const Vec<D> Dt = Delta - Delta.dot(c.n) * c.n;
    const Vec<D> dtrial = kt * dkn * Dt;
    Vec<D> expect = -(c.k * c.n);
    if (c.sliding) {
      // f_t = mu f_n t, t = trial / |trial|: -mu k_n t from f_n (in the consistent, non-symmetric
      // k: the column k n holds it), plus the turn of t in 3D.
      const Vec<D> trialf = ft0 - c.kt * Dt;  // ft0 is already in the tangent plane
      const Vec<D> tt = trialf.normalized();
      EXPECT_LT((c.k * c.n - c.kn * c.n - mu * c.kn * tt).norm(), 1e-12 * c.kn) << what << " sliding coupling";
      expect += mu * c.fn / trialf.norm() * (dtrial - tt.dot(dtrial) * tt);
    } else {
      expect += dtrial;
    }
    EXPECT_LT((dfn - expect).norm(), 1e-5 * c.kn) << what << (c.sliding ? " sliding" : " sticking") << " normal";
    // Tangent directions.
    for (int a = 0; a < D; ++a) {
      Vec<D> e = Vec<D>::Unit(a);
      e -= e.dot(c.n) * c.n;
      if (e.norm() < 0.1) continue;
      e.normalize();
      const double ht = 1e-7 * Delta.norm();
      const auto tp = evaluate_contact<D>(law, mu, kt, l, Ri, Rj, ft0, Vec<D>(Delta + ht * e));
      const auto tm = evaluate_contact<D>(law, mu, kt, l, Ri, Rj, ft0, Vec<D>(Delta - ht * e));
      if (tp.sliding != c.sliding || tm.sliding != c.sliding) continue;  // on the cone's edge
      const Vec<D> dft = (tp.force() - tm.force()) / (2.0 * ht);
      EXPECT_LT((dft + c.k * e).norm(), 1e-5 * c.kn) << what << (c.sliding ? " sliding" : " sticking") << " tangent";
    }
  }
  EXPECT_GT(sliding_seen, 5) << what;
  EXPECT_GT(sticking_seen, 5) << what;
}

TEST(ContactLaw, TangentIsDerivativeOfForceEveryLaw) {
  std::mt19937_64 rng(7);
  std::vector<std::pair<NormalLaw, std::string>> laws{{NormalLaw::linear(1.0), "linear"}};
  for (double lambda : {0.0, 1.0 / 3.0, 0.5, 1.0})
    laws.push_back({NormalLaw::power(lambda, 1e-4), "power " + std::to_string(lambda)});
  for (const auto& [law, name] : laws) {
    check_tangent<2>(law, rng, (name + " 2D").c_str());
    check_tangent<3>(law, rng, (name + " 3D").c_str());
  }
}

// |f_t| <= mu f_n for any history and any increment, sliding keeps the trial direction, and a
// frictionless or opening contact carries no tangential force.
TEST(ContactLaw, CoulombConeNeverExceeded) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const NormalLaw law = NormalLaw::power(0.5, 1e-4);
  for (int trial = 0; trial < 2000; ++trial) {
    Vec<3> l(u(rng), u(rng), u(rng));
    l = l.normalized() * (2.0 - 2e-4 * (1.0 + u(rng)));
    const Vec<3> ft0 = Vec<3>(u(rng), u(rng), u(rng)) * 1e-3;  // may be far outside the cone
    const Vec<3> Delta = Vec<3>(u(rng), u(rng), u(rng)) * 1e-3 * std::abs(u(rng));
    const double mu = 0.05 + std::abs(u(rng));
    const auto c = evaluate_contact<3>(law, mu, 0.8, l, 1.0, 1.0, ft0, Delta);
    EXPECT_LE(c.ft.norm(), mu * c.fn * (1.0 + 1e-12));
    EXPECT_LT(std::abs(c.ft.dot(c.n)), 1e-12 * (c.ft.norm() + 1e-300) + 1e-18);
    if (c.sliding) {
      EXPECT_NEAR(c.ft.norm(), mu * c.fn, 1e-12 * mu * c.fn);
      // Direction of the trial force: rotated history minus k_t Delta_t.
      Vec<3> f0 = ft0 - ft0.dot(c.n) * c.n;
      f0 *= ft0.norm() / f0.norm();
      const Vec<3> trialf = f0 - c.kt * (Delta - Delta.dot(c.n) * c.n);
      EXPECT_GT(c.ft.normalized().dot(trialf.normalized()), 1.0 - 1e-12);
    }
  }
  const auto f0 = evaluate_contact<3>(law, 0.0, 0.8, Vec<3>(1.9, 0, 0), 1.0, 1.0, Vec<3>(0, 1, 0), Vec<3>(0, 1, 0));
  EXPECT_EQ(f0.ft.norm(), 0.0);
  const auto open =
      evaluate_contact<3>(law, 0.5, 0.8, Vec<3>(2.001, 0, 0), 1.0, 1.0, Vec<3>(0, 1e-3, 0), Vec<3>(0, 1, 0));
  EXPECT_EQ(open.fn, 0.0);
  EXPECT_EQ(open.force().norm(), 0.0);
  EXPECT_EQ(open.k.norm(), 0.0);
}

// A tangential history carried into a turned tangent plane keeps its length and lies in the new
// plane (Delta = 0: nothing else changes it).
TEST(ContactLaw, HistoryRotatesIntoNewTangentPlane) {
  const NormalLaw law = NormalLaw::linear(1.0);
  const Vec<3> ft0(0.0, 3e-5, 4e-5);  // tangent to n = x
  const double a = 0.2;
  const Vec<3> l = (2.0 - 1e-4) * Vec<3>(std::cos(a), std::sin(a), 0.0);
  const auto c = evaluate_contact<3>(law, kInf, 0.8, l, 1.0, 1.0, ft0, Vec<3>::Zero());
  EXPECT_NEAR(c.ft.norm(), 5e-5, 1e-18);
  EXPECT_NEAR(c.ft.dot(c.n), 0.0, 1e-19);
  Vec<3> proj = ft0 - ft0.dot(c.n) * c.n;  // its direction is the projection of the old one
  EXPECT_GT(c.ft.normalized().dot(proj.normalized()), 1.0 - 1e-14);
}

// Rolling without sliding: two disks (R_i = 1, R_j = 0.7, n = x) turning like meshed gears,
// R_i th_i = -R_j th_j, move their material contact points together, so no tangential force.
// The relative displacement is computed from the exact finite rotations of the material points
// (not from the law's formula): p_i = x_i + Rot(th_i) R_i n, p_j = x_j - Rot(th_j) R_j n.
// It is O(th^2), i.e. zero to first order, and so is f_t. Turning both disks the same way
// (th_i = th_j = th, not rolling) moves the points oppositely: Delta = -(R_i + R_j) th y-hat to
// first order, so f_t on j = +k_t (R_i + R_j) th y-hat. The same in 3D with rotations about z
// and, for a general axis, rolling = R_i w_i + R_j w_j = 0 with w along any direction.
TEST(ContactLaw, RollingWithoutSlidingGivesNoTangentialForce) {
  const NormalLaw law = NormalLaw::linear(1.0);
  const double Ri = 1.0, Rj = 0.7, delta = 1e-4;
  const Vec<2> xi(0, 0), xj(Ri + Rj - delta, 0);
  const Vec<2> n(1, 0);
  auto rot2 = [](double th, const Vec<2>& v) {
    return Vec<2>(std::cos(th) * v[0] - std::sin(th) * v[1], std::sin(th) * v[0] + std::cos(th) * v[1]);
  };
  auto delta_of = [&](double thi, double thj) {
    const Vec<2> pi0 = xi + Ri * n, pj0 = xj - Rj * n;
    const Vec<2> pi1 = xi + rot2(thi, Vec<2>(Ri * n)), pj1 = xj + rot2(thj, Vec<2>(-Rj * n));
    return Vec<2>((pj1 - pj0) - (pi1 - pi0));
  };
  const double th = 1e-5;
  const Vec<2> l = xj - xi;
  // Gears.
  const Vec<2> Dg = delta_of(th, -Ri * th / Rj);
  auto c = evaluate_contact<2>(law, kInf, 0.8, l, Ri, Rj, Vec<2>::Zero(), Dg);
  EXPECT_LT(c.ft.norm(), 1e-9 * 0.8 * (Ri + Rj) * th);
  // Same-sense rotation.
  const Vec<2> Ds = delta_of(th, th);
  EXPECT_NEAR(Ds[1], -(Ri + Rj) * th, 1e-9 * th);
  c = evaluate_contact<2>(law, kInf, 0.8, l, Ri, Rj, Vec<2>::Zero(), Ds);
  EXPECT_NEAR(c.ft[1], 0.8 * (Ri + Rj) * th, 1e-8 * th);
  // The law's own kinematic formula (contact_law.hpp) agrees with the material points:
  // Delta = -(rho x n), rho = R_i th_i + R_j th_j.
  for (double thj : {-Ri * th / Rj, th, 0.0, -3 * th}) {
    Rot<2> rho;
    rho[0] = Ri * th + Rj * thj;
    const Vec<2> formula = -rot_cross<2>(rho, n);
    const Vec<2> exact = delta_of(th, thj);
    EXPECT_NEAR(formula[1], exact[1], 1e-9 * th);   // tangential part: first order agrees
    EXPECT_LT(std::abs(exact[0]), 10.0 * th * th);  // normal part O(th^2)
  }
  // 3D: any rotation axis w, R_i w_i + R_j w_j = 0 rolls (small-rotation material points).
  const Vec<3> n3 = Vec<3>(1, 2, -1).normalized();
  const Vec<3> l3 = (Ri + Rj - delta) * n3;
  for (const Vec<3>& w : {Vec<3>(0, 0, 1), Vec<3>(1, -1, 2), Vec<3>(-2, 1, 1)}) {
    const Vec<3> wi = th * w, wj = -(Ri / Rj) * th * w;
    const Vec<3> D3 = wj.cross(-Rj * n3) - wi.cross(Ri * n3);
    EXPECT_LT(D3.norm(), 1e-15);
    const auto c3 = evaluate_contact<3>(law, kInf, 0.8, l3, Ri, Rj, Vec<3>::Zero(), D3);
    EXPECT_LT(c3.ft.norm(), 1e-15);
    // Same-sense: Delta = -(R_i + R_j) th w x n, f_t = +k_t (R_i + R_j) th (w x n)_t.
    const Vec<3> D3s = wi.cross(-Rj * n3) - wi.cross(Ri * n3);
    const auto c3s = evaluate_contact<3>(law, kInf, 0.8, l3, Ri, Rj, Vec<3>::Zero(), D3s);
    const Vec<3> wxn = (th * w).cross(n3);
    EXPECT_LT((c3s.ft - 0.8 * (Ri + Rj) * wxn).norm(), 1e-12 * th);
  }
}

}  // namespace
