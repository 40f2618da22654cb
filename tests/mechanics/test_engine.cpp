// The assembled stiffness, the solvers, the quasi-static increment on crystals with hand-derived
// affine responses, singular systems (planted rattlers, a detached cluster), and the physics of
// compacted packings (isostatic, rigid limit, pressure on target).
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "granular/mechanics/compact.hpp"
#include "granular/mechanics/quasistatic.hpp"
#include "granular/mechanics/solvers.hpp"
#include "granular/pack.hpp"

using namespace granular;
using namespace granular::mechanics;

namespace {

// FCC crystal of m^3 cubic cells, nearest-neighbour distance 2 s (s < 1 pre-compresses).
State<3> fcc(int m, double s) {
  State<3> st;
  const double A = 2.0 * std::sqrt(2.0) * s;
  st.box = Box<3>::cube(m * A);
  const double basis[4][3] = {{0, 0, 0}, {0.5, 0.5, 0}, {0.5, 0, 0.5}, {0, 0.5, 0.5}};
  for (int i = 0; i < m; ++i)
    for (int j = 0; j < m; ++j)
      for (int k = 0; k < m; ++k)
        for (const auto& b : basis) {
          st.position.push_back(A * Vec<3>(i + b[0] + 0.25, j + b[1] + 0.25, k + b[2] + 0.25));
          st.radius.push_back(1.0);
        }
  st.rotation.assign(st.size(), Rot<3>::Zero());
  return st;
}
// Simple cubic crystal of m^3 sites, spacing 2 s.
State<3> simple_cubic(int m, double s) {
  State<3> st;
  st.box = Box<3>::cube(2.0 * s * m);
  for (int i = 0; i < m; ++i)
    for (int j = 0; j < m; ++j)
      for (int k = 0; k < m; ++k) {
        st.position.push_back(2.0 * s * Vec<3>(i + 0.5, j + 0.5, k + 0.5));
        st.radius.push_back(1.0);
      }
  st.rotation.assign(st.size(), Rot<3>::Zero());
  return st;
}

// A compacted frictionless packing of 100 spheres at P = 4e-5, made once for several tests:
// compaction towards an unreachable target with no shear cycles stops at the jammed state
// equilibrated at P (and throws CompactFailed, as the tool's unreachable-target path does).
struct Jammed {
  State<3> state;
  double seconds = 0.0;
  std::string failure;
};
const Jammed& jammed100() {
  static const Jammed j = [] {
    Jammed r;
    PackOptions po;
    po.dim = 3;
    po.n = 100;
    po.phi = 0.3;
    std::mt19937_64 rng(11);
    r.state = pack<3>(po, rng);
    CompactOptions co;
    co.phi_target = 0.70;
    co.max_cycles = 0;
    const auto t0 = std::chrono::steady_clock::now();
    try {
      run_compact(co, r.state);
    } catch (const CompactFailed& e) {
      r.failure = e.what();
    }
    r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return r;
  }();
  return j;
}

MechanicsOptions frictionless() {
  MechanicsOptions o;
  o.reference_pressure = 4e-5;
  return o;
}

}  // namespace

// Hand derivation (linear law, k_n = 1, R = 1, nearest distance r = 2s): the response is affine
// because every site is a centre of inversion, so each particle's force change cancels. With
// compression-positive stress, d sigma_ab = -(1/V_p) sum_c k_n r^2 n_a n_b n_x^2 d eps_xx over the
// contacts of one particle (each counted once).
//  SC: contacts x, y, z; V_p = (2s)^3; sum n_x^4 = 1  =>  d sigma_xx / d eps_xx = -4 s^2 / 8 s^3 = -1/(2s),
//      d sigma_yy / d eps_xx = 0.
//  FCC: 6 contacts (1,+-1,0), (1,0,+-1), (0,1,+-1) / sqrt 2; V_p = (2 sqrt2 s)^3 / 4 = 4 sqrt2 s^3;
//      sum n_x^4 = 1, sum n_x^2 n_y^2 = 1/2  =>  C11 = 4 s^2 / (4 sqrt2 s^3) = 1/(sqrt2 s), C12 = C11 / 2.
//  Triaxial on FCC (eps_zz imposed, sigma_xx = sigma_yy held): by symmetry eps_xx = eps_yy = e with
//  (C11 + C12) e + C12 eps_zz = 0, so e = -eps_zz / 3.
TEST(Lattice, SimpleCubicAffineResponse) {
  const double s = 1.0 - 5e-4;
  State<3> st = simple_cubic(3, s);
  MechanicsOptions o = frictionless();
  Workspace<3> ws;
  refresh_contacts(st, o, ws);
  ASSERT_EQ(st.contacts.size(), 3u * 27u);
  const Measures<3> m0 = measure(st, o);
  const double eps = 1e-7;
  StrainControl<3> c;
  c.imposed(0, 0) = eps;
  const auto r = advance(st, c, o, ws);
  ASSERT_TRUE(r.converged) << r.message;
  const Measures<3> m1 = measure(st, o);
  EXPECT_NEAR((m1.stress(0, 0) - m0.stress(0, 0)) / eps, -1.0 / (2 * s), 2e-3);
  EXPECT_NEAR((m1.stress(1, 1) - m0.stress(1, 1)) / eps, 0.0, 2e-3);
}

TEST(Lattice, FccAffineResponseAndTriaxialStressControl) {
  const double s = 1.0 - 5e-4;
  State<3> st = fcc(2, s);
  MechanicsOptions o = frictionless();
  Workspace<3> ws;
  refresh_contacts(st, o, ws);
  ASSERT_EQ(st.contacts.size(), 6u * 32u);
  const Measures<3> m0 = measure(st, o);
  const double eps = 1e-7, C11 = 1.0 / (std::sqrt(2.0) * s);
  State<3> uni = st;
  StrainControl<3> c;
  c.imposed(0, 0) = eps;
  auto r = advance(uni, c, o, ws);
  ASSERT_TRUE(r.converged) << r.message;
  const Measures<3> m1 = measure(uni, o);
  EXPECT_NEAR((m1.stress(0, 0) - m0.stress(0, 0)) / eps, -C11, 2e-3 * C11);
  EXPECT_NEAR((m1.stress(1, 1) - m0.stress(1, 1)) / eps, -C11 / 2, 2e-3 * C11);
  // Triaxial: axial strain imposed, lateral stresses held at their initial value.
  Workspace<3> ws2;
  const auto tri = StrainControl<3>::triaxial(-1e-6, m0.stress(0, 0));
  r = advance(st, tri, o, ws2);
  ASSERT_TRUE(r.converged) << r.message;
  EXPECT_NEAR(r.applied(0, 0) / -1e-6, -1.0 / 3.0, 5e-3);
  EXPECT_NEAR(r.applied(1, 1) / -1e-6, -1.0 / 3.0, 5e-3);
  const Measures<3> m2 = measure(st, o);
  EXPECT_NEAR(m2.stress(0, 0), m0.stress(0, 0), 1e-6 * m0.stress(0, 0));
}

TEST(Stiffness, SymmetricWithTranslationsInNullSpace) {
  for (double mu : {0.0, 0.5}) {
    State<3> st = jammed100().state;
    MechanicsOptions o = frictionless();
    o.mu = mu;
    o.geometric_stiffness = false;
    Workspace<3> ws;
    const SparseMatrix K = stiffness_matrix(st, o, ws);
    const int nd = mu > 0 ? 6 : 3;
    ASSERT_EQ(K.rows(), st.size() * nd);
    const SparseMatrix Kt = K.transpose();
    EXPECT_LT((K - Kt).norm(), 1e-12 * K.norm());
    for (int a = 0; a < 3; ++a) {
      Eigen::VectorXd t = Eigen::VectorXd::Zero(K.rows());
      for (int i = 0; i < st.size(); ++i) t[i * nd + a] = 1.0;
      EXPECT_LT((K * t).norm(), 1e-12 * K.norm() * t.norm()) << "translation " << a << " mu " << mu;
    }
  }
}

TEST(Solvers, AllAgreeOnTheSameSystem) {
  State<3> st = jammed100().state;
  MechanicsOptions o = frictionless();
  Workspace<3> ws;
  SparseMatrix K = stiffness_matrix(st, o, ws);
  double dmean = 0;
  for (int i = 0; i < K.rows(); ++i) dmean += K.coeff(i, i);
  dmean /= K.rows();
  // A shift of 1e-2 of the mean diagonal keeps the test fast: Southwell relaxation on the jammed
  // K itself needs millions of relaxations (measured: residual 3e-2 after 600000 at shift 1e-6).
  for (int i = 0; i < K.rows(); ++i) K.coeffRef(i, i) += 1e-2 * dmean;
  std::mt19937_64 rng(3);
  std::normal_distribution<double> nd;
  Eigen::VectorXd b(K.rows());
  for (int i = 0; i < b.size(); ++i) b[i] = nd(rng);
  b = K * b;  // in the range of K
  Eigen::VectorXd ref;
  for (SolverKind kind : {SolverKind::kCholmod, SolverKind::kLdlt, SolverKind::kCg, SolverKind::kRelaxation}) {
    SolverSettings ss;
    ss.block = 3;
    ss.tolerance = kind == SolverKind::kRelaxation ? 1e-4 : 1e-12;  // relaxation is slow near jamming
    auto solver = make_solver(kind, ss);
    solver->analyze(K);
    ASSERT_TRUE(solver->factorize(K).ok) << solver->name();
    Eigen::VectorXd x = Eigen::VectorXd::Zero(K.rows());
    const SolveStats s = solver->solve(b, x);
    ASSERT_TRUE(s.ok) << solver->name() << " residual " << s.residual << " iterations " << s.iterations;
    const bool relax = kind == SolverKind::kRelaxation;
    EXPECT_LT((K * x - b).norm(), (relax ? 1.01e-4 : 1e-10) * b.norm()) << solver->name();
    EXPECT_GE(s.iterations, 1) << solver->name();
    if (ref.size() == 0) ref = x;
    // Agreement in the energy norm (the soft modes are what an iterative solve leaves behind).
    const Eigen::VectorXd d = x - ref;
    EXPECT_LT(std::sqrt(d.dot(K * d)), (relax ? 1e-2 : 1e-6) * std::sqrt(ref.dot(K * ref))) << solver->name();
  }
}

TEST(Engine, PlantedRattlersAndDetachedDimer) {
  const double s = 1.0 - 5e-4;
  State<3> st = fcc(2, s);
  st.radius[0] = 0.3;  // a rattler at a lattice site: no contact
  const double A = 2.0 * std::sqrt(2.0) * s;
  const Vec<3> hole = A * Vec<3>(0.75, 0.75, 0.75);  // an octahedral hole, 1.414 s from its neighbours
  st.position.push_back(hole - Vec<3>(0.19, 0, 0));
  st.position.push_back(hole + Vec<3>(0.19, 0, 0));
  st.radius.push_back(0.2);
  st.radius.push_back(0.2);  // overlapping dimer (overlap 0.02) inside the hole
  st.rotation.assign(st.size(), Rot<3>::Zero());
  const Vec<3> x0 = st.position[0];
  for (SolverKind kind : {SolverKind::kCholmod, SolverKind::kCg, SolverKind::kRelaxation}) {
    State<3> t = st;
    MechanicsOptions o = frictionless();
    o.solver = kind;
    Workspace<3> ws;
    const auto r = advance(t, StrainControl<3>::isotropic_pressure(measure(fcc(2, s), o).pressure * 0 + 4e-4), o, ws);
    ASSERT_TRUE(r.converged) << to_string(kind) << ": " << r.message;
    const Measures<3> m = measure(t, o);
    EXPECT_EQ(m.rattlers, 3) << to_string(kind);
    EXPECT_NEAR(m.pressure, 4e-4, 1e-9);
    EXPECT_LT(m.max_force_residual, 1e-5 * m.mean_normal_force);
    for (const auto& x : t.position) ASSERT_TRUE(x.allFinite());
    // The contactless rattler is carried affinely: it stays at its (scaled) lattice site.
    const double scale = std::cbrt(t.box.volume() / st.box.volume());
    EXPECT_LT((t.position[0] - scale * x0).norm(), 1e-9);
    // The dimer pushed itself apart: its contact carries nothing beyond the tolerance.
    for (const auto& c : t.contacts)
      if (c.i >= 32 && c.j >= 32) EXPECT_LT(c.normal_force, 1e-5 * m.mean_normal_force);
  }
}

TEST(Classify, FloatingFrictionalTriangleAndSpanningChain) {
  State<3> st;
  st.box = Box<3>::cube(20.0);
  const double r = 1.999;
  st.position = {Vec<3>(5, 5, 5), Vec<3>(5 + r, 5, 5), Vec<3>(5 + r / 2, 5 + r * std::sqrt(3.0) / 2, 5)};
  // A chain that wraps x: 10 particles spaced 1.999 in a cell of side 19.99.
  State<3> chain;
  chain.box = Box<3>(Vec<3>(10 * r, 20, 20).asDiagonal());
  for (int i = 0; i < 10; ++i) chain.position.push_back(Vec<3>(1 + i * r, 10, 10));
  for (State<3>* p : {&st, &chain}) {
    p->radius.assign(p->size(), 1.0);
    p->rotation.assign(p->size(), Rot<3>::Zero());
  }
  MechanicsOptions o;
  o.mu = 0.5;
  Workspace<3> w1, w2;
  refresh_contacts(st, o, w1);
  refresh_contacts(chain, o, w2);
  const Classification a = classify(st, o), b = classify(chain, o);
  EXPECT_EQ(a.rattlers, 0);
  EXPECT_EQ(a.floating_clusters, 1);
  EXPECT_EQ(a.floating_particles, 3);
  EXPECT_EQ(b.rattlers, 0);
  EXPECT_EQ(b.floating_clusters, 0);
  // Frictionless, the same particles are all rattlers (fewer than 4 contacts).
  EXPECT_EQ(classify(st, MechanicsOptions{}).rattlers, 3);
  // The engine handles the floating triangle (it pushes itself apart) without NaN.
  const auto res = advance(st, StrainControl<3>::fixed(), o, w1);
  EXPECT_TRUE(res.converged) << res.message;
  for (const auto& x : st.position) ASSERT_TRUE(x.allFinite());
}

// Physics of the compacted packing: rigid limit, isostatic, few rattlers, P on target.
TEST(Compaction, FrictionlessJammedPackingIsIsostatic) {
  const Jammed& j = jammed100();
  EXPECT_NE(j.failure.find("not reached"), std::string::npos) << j.failure;
  EXPECT_NE(j.failure.find("densest 0.6"), std::string::npos) << j.failure;  // names the density reached
  const MechanicsOptions o = frictionless();
  const Measures<3> m = measure(j.state, o);
  RecordProperty("phi", std::to_string(m.solid_fraction));
  RecordProperty("seconds", std::to_string(j.seconds));
  EXPECT_GT(m.solid_fraction, 0.60);
  EXPECT_LT(m.solid_fraction, 0.66);
  EXPECT_NEAR(m.pressure, 4e-5, 4e-5 * 1e-5);  // pressure on target (stress tolerance 1e-6)
  EXPECT_LT(m.mean_overlap, 1e-3);             // rigid limit: overlaps ~ 0.01 % of R
  EXPECT_GT(m.z_nonrattler, 5.85);             // isostatic: Z = 2d = 6 without rattlers
  EXPECT_LT(m.z_nonrattler, 6.3);
  EXPECT_LE(m.rattlers, 8);                                                // a few percent rattlers
  EXPECT_LT(m.max_force_residual, 2e-6 * m.mean_normal_force);             // every particle balanced
  EXPECT_LT((m.stress - m.stress.transpose()).norm(), 1e-6 * m.pressure);  // sigma symmetric
}

TEST(Compaction, TargetBelowJammingIsBalancedButCarriesLessThanP) {
  PackOptions po;
  po.dim = 3;
  po.n = 48;
  po.phi = 0.3;
  std::mt19937_64 rng(5);
  State<3> st = pack<3>(po, rng);
  CompactOptions co;
  co.phi_target = 0.52;
  const auto r = run_compact(co, st);
  EXPECT_FALSE(r.jammed);
  EXPECT_NEAR(r.phi, 0.52, 1e-9);
  EXPECT_LT(r.pressure, 1e-3 * 4e-5);
  EXPECT_NE(r.note.find("below jamming"), std::string::npos);
  EXPECT_TRUE(r.converged);
}

TEST(Compaction, DisksJamIsostatic) {
  PackOptions po;
  po.dim = 2;
  po.radii = {{1.0, 50}, {1.4, 50}};  // bidisperse: monodisperse disks crystallise
  po.n = 100;
  po.phi = 0.45;
  std::mt19937_64 rng(2);
  State<2> st = pack<2>(po, rng);
  CompactOptions co;
  co.phi_target = 0.95;
  co.max_cycles = 0;
  EXPECT_THROW(run_compact(co, st), CompactFailed);
  const MechanicsOptions o = [] {
    MechanicsOptions m;
    m.reference_pressure = 6e-5;
    return m;
  }();
  const Measures<2> m = measure(st, o);
  EXPECT_NEAR(m.pressure, 6e-5, 6e-5 * 1e-5);
  EXPECT_GT(m.z_nonrattler, 3.85);
  EXPECT_LT(m.z_nonrattler, 4.3);
  EXPECT_GT(m.solid_fraction, 0.78);
}
