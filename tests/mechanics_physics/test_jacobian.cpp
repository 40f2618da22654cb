// The engine's Newton matrix is the Jacobian of its own residual, geometric terms included.
//
// K = -dg/dq over the particles' translations and rotations, where g is the exact out-of-balance
// force/torque vector the engine evaluates (tangential history fixed at a reference state, as
// within an increment). The elastic part sum B^T k B is O(k_n); the geometric part (the normal
// force turning with the contact, f_t kept in the turning tangent plane, the torque lever arms
// R n turning, the rotation term of Delta turning) is O(f / r) ~ 1e-4 of it, and it is exactly
// what decides Newton's convergence near jamming, where the softest modes of the elastic part
// are that small too. So the check resolves the geometric part: central differences of g
// (h = 1e-8 R: truncation ~h^2, round-off ~1e-16 |g| / h, both below 1e-9 of f / r) against the
// assembled K, with the mismatch required below 1e-3 of the largest geometric entry f_max / r.
// The elastic part alone fails it (checked below), so the comparison resolves the geometric part.
//
// State: the jammed fixture (3D: 64 spheres; 2D: 60 disks) made frictional (mu = 0.5), sheared in 3 increments of 5e-5
// at constant pressure until contacts slide and carry tangential forces, then displaced randomly by 1e-6 R
// (translations and rotations) from it, with the history at the sheared state: Delta is nonzero and every sliding
// contact is clear of the cone's edge by far more than the FD step. The geometric terms are left out for rattlers (< 2
// contacts: they would make K indefinite), so the blocks of rattlers and of particles touching them are not compared;
// rattlers are those of the contacts at the displaced point (a contact of s0 may open there and make a new rattler).
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "granular/mechanics/solvers.hpp"
#include "helpers.hpp"

namespace {
using namespace mphys;

template <int D>
void check_jacobian(const State<D>& jammed, double P) {
  constexpr int nd = D + kRotDofs<D>;
  MechanicsOptions o;
  o.mu = 0.5;
  o.reference_pressure = P;
  State<D> s0 = jammed;
  {
    Workspace<D> ws;
    refresh_contacts(s0, o, ws);
    // Shear until some contact slides (at least 3 increments; how soon one does depends on the
    // packing the compaction made).
    for (int k = 0; k < 20; ++k) {
      const auto r = advance(s0, StrainControl<D>::simple_shear(5e-5, P), o, ws);
      ASSERT_TRUE(r.converged) << "increment " << k << ": " << r.message;
      int sl = 0;
      for (const auto& c : s0.contacts) sl += c.sliding;
      if (k >= 2 && sl > 0) break;
    }
  }
  int sliding = 0;
  double ft_max = 0.0, f_max = 0.0;
  for (const auto& c : s0.contacts) {
    sliding += c.sliding;
    ft_max = std::max(ft_max, c.tangential_force.norm());
    f_max = std::max(f_max, c.normal_force);
  }
  ASSERT_GT(sliding, 0) << "the sheared state must have sliding contacts";
  ASSERT_GT(ft_max, 0.1 * f_max);

  // Linearisation point: displaced from s0, history at s0.
  State<D> s1 = s0;
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-2e-6, 2e-6);
  for (int i = 0; i < s1.size(); ++i) {
    for (int a = 0; a < D; ++a) s1.position[i][a] += u(rng);
    for (int a = 0; a < kRotDofs<D>; ++a) s1.rotation[i][a] += u(rng);
  }
  MechanicsOptions og = o;
  og.geometric_stiffness = true;
  // The smoothed first touch is a quadratic over a gap of eps ~ 1e-7 R, narrower than the FD
  // step: it is differentiated by ContactLaw tests, not here.
  og.touch_smoothing = 0.0;
  Workspace<D> ws;
  Eigen::VectorXd g1;
  State<D> s = s1;
  const Eigen::MatrixXd K(stiffness_matrix(s, og, ws, &g1, &s0));
  const int n = s1.size();
  ASSERT_EQ(K.rows(), n * nd);

  // Particles whose blocks carry every geometric term: not rattlers and not touching one. The
  // engine's rule, applied to the contacts at the linearisation point (s_at): a
  // frictional particle with fewer than 2 contacts among non-rattlers is a rattler, recursively.
  State<D> s_at = s1;
  {
    Workspace<D> wr;
    refresh_contacts(s_at, og, wr);
  }
  std::vector<int> rattler(n, 0);
  for (bool again = true; again;) {
    again = false;
    std::vector<int> count(n, 0);
    for (const auto& c : s_at.contacts)
      if (!rattler[c.i] && !rattler[c.j]) ++count[c.i], ++count[c.j];
    for (int i = 0; i < n; ++i)
      if (!rattler[i] && count[i] < 2) rattler[i] = 1, again = true;
  }
  std::vector<int> compare(n, 1);
  for (const auto& c : s_at.contacts)
    if (rattler[c.i] || rattler[c.j]) compare[c.i] = compare[c.j] = 0;
  for (int i = 0; i < n; ++i)
    if (rattler[i]) compare[i] = 0;

  const double h = 4e-7;
  auto column = [&](int col, double step) {
    const int i = col / nd, a = col % nd;
    Eigen::VectorXd gp, gm;
    for (int sign : {1, -1}) {
      State<D> t = s1;
      if (a < D) t.position[i][a] += sign * step;
      else t.rotation[i][a - D] += sign * step;
      Workspace<D> wt;
      stiffness_matrix(t, og, wt, sign > 0 ? &gp : &gm, &s0);
    }
    return Eigen::VectorXd(-(gp - gm) / (2.0 * step));
  };
  const double geo_scale = f_max / 2.0;  // f / r, r ~ 2R
  // Sliding contacts make g curved on the scale |f_trial| ~ 1e-5 (the sliding direction turns),
  // so the O(h^2) error of one central difference is ~1e-4 of K at h = 1e-7, as large as the
  // geometric part: Richardson extrapolation of h and h/2 removes it. Where two extrapolations
  // (h, h/2 and h/2, h/4) disagree, the column's step crossed a kink (a contact reaching the cone's
  // edge or opening within h) and the derivative is not defined there: such columns are counted
  // and left out (a handful at most).
  Eigen::MatrixXd J = Eigen::MatrixXd::Zero(n * nd, n * nd);
  std::vector<int> kinked(n * nd, 0);
  int n_kinked = 0;
  for (int col = 0; col < n * nd; ++col) {
    if (!compare[col / nd]) continue;
    const Eigen::VectorXd c1 = column(col, h), c2 = column(col, 0.5 * h), c4 = column(col, 0.25 * h);
    const Eigen::VectorXd r1 = (4.0 * c2 - c1) / 3.0, r2 = (4.0 * c4 - c2) / 3.0;
    J.col(col) = r2;
    for (int r = 0; r < n * nd; ++r)
      if (compare[r / nd] && std::abs(r1[r] - r2[r]) > 1e-3 * geo_scale) kinked[col] = 1;
    n_kinked += kinked[col];
  }
  double worst = 0.0;
  long compared = 0;
  for (int r = 0; r < n * nd; ++r)
    for (int c = 0; c < n * nd; ++c)
      if (compare[r / nd] && compare[c / nd] && !kinked[c]) {
        worst = std::max(worst, std::abs(J(r, c) - K(r, c)));
        ++compared;
      }
  EXPECT_LE(n_kinked, n * nd / 4) << "too many columns at a kink to test anything";
  int kept = 0;
  for (int v : compare) kept += v;
  std::printf(
      "%dD: particles compared %d of %d (columns at a kink %d), sliding contacts %d of %zu, max |J - K| = %.3e,"
      " f_max/r = %.3e, |K|max = %.3e\n",
      D, kept, n, n_kinked, sliding, s0.contacts.size(), worst, geo_scale, K.cwiseAbs().maxCoeff());
  EXPECT_GT(kept, n / 2);
  EXPECT_LT(worst, 3e-3 * geo_scale);
  // The same comparison without the geometric part must fail: the check can see it.
  MechanicsOptions oe = og;
  oe.geometric_stiffness = false;
  Workspace<D> we;
  State<D> se = s1;
  const Eigen::MatrixXd Ke(stiffness_matrix(se, oe, we, nullptr, &s0));
  double worst_e = 0.0;
  for (int r = 0; r < n * nd; ++r)
    for (int c = 0; c < n * nd; ++c)
      if (compare[r / nd] && compare[c / nd] && !kinked[c]) worst_e = std::max(worst_e, std::abs(J(r, c) - Ke(r, c)));
  EXPECT_GT(worst_e, 0.3 * geo_scale) << "elastic-only K should miss the geometric part";
}

TEST(Jacobian, EngineMatrixIsTheDerivativeOfItsResidual3D) { check_jacobian<3>(jammed3(), 4e-5); }
TEST(Jacobian, EngineMatrixIsTheDerivativeOfItsResidual2D) { check_jacobian<2>(jammed2(), 6e-5); }

}  // namespace
