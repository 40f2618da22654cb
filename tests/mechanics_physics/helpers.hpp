#pragma once
// Shared, engine-independent machinery of the mechanics physics tests.
//
// Everything here is written from the physics, not copied from the engine:
//  - per-particle force and torque from the stored contacts, with the torque taken as
//    (contact point - centre) x force, the contact point of i at x_i + R_i n and of j at x_j - R_j n;
//  - the stress (1/V) sum_c f_c (x) l_c, compression positive (f_c the force on j, l_c from i to j);
//  - the relative displacement of the two material contact points under small rigid motions of
//    both particles (translation u, rotation w):  point on i moves u_i + w_i x (R_i n),
//    point on j moves u_j + w_j x (-R_j n);  Delta = (their difference);
//  - a test-side stiffness matrix K = sum_c B_c^T k_c B_c built from those kinematics and the
//    contact tangent k_c of the public law (contact_law.hpp), the affine (Voigt) stiffness and the
//    coupling of a strain mode to the fluctuations.
// Lattices and planted packings are generated here; nothing is read from files.
#include <Eigen/Dense>
#include <algorithm>
#include <Eigen/Sparse>
#include <cmath>
#include <functional>
#include <random>
#include <vector>

#include "granular/mechanics/compact.hpp"
#include "granular/mechanics/contact_law.hpp"
#include "granular/mechanics/quasistatic.hpp"
#include "granular/pack.hpp"
#include "granular/state.hpp"

namespace mphys {

using namespace granular;
using namespace granular::mechanics;

/// Net force and torque on every particle from the stored contacts (physical definitions).
template <int D>
struct Balance {
  std::vector<Vec<D>> force;
  std::vector<Rot<D>> torque;  // 2D: z component
};

/// Branch vector of a stored contact.
template <int D>
Vec<D> branch(const State<D>& s, const Contact<D>& c) {
  return s.position[c.j] + s.box.shift_vector(c.shift) - s.position[c.i];
}

/// (a x b) as a rotation vector (2D: the z component a_x b_y - a_y b_x).
template <int D>
Rot<D> cross_z(const Vec<D>& a, const Vec<D>& b) {
  Rot<D> t;
  if constexpr (D == 2) {
    t[0] = a[0] * b[1] - a[1] * b[0];
  } else {
    t = a.cross(b);
  }
  return t;
}
/// w x a for a rotation vector w (2D: w about z, w x a = w (-a_y, a_x)).
template <int D>
Vec<D> rot_times(const Rot<D>& w, const Vec<D>& a) {
  if constexpr (D == 2) {
    return Vec<D>(-w[0] * a[1], w[0] * a[0]);
  } else {
    return w.cross(a);
  }
}

template <int D>
Balance<D> balance(const State<D>& s) {
  Balance<D> b;
  b.force.assign(s.size(), Vec<D>::Zero());
  b.torque.assign(s.size(), Rot<D>::Zero());
  for (const auto& c : s.contacts) {
    const Vec<D> l = branch(s, c);
    const Vec<D> n = l.normalized();
    const Vec<D> f = c.normal_force * n + c.tangential_force;  // on j
    b.force[c.j] += f;
    b.force[c.i] -= f;
    b.torque[c.i] += cross_z<D>(Vec<D>(s.radius[c.i] * n), Vec<D>(-f));  // point x_i + R_i n, force -f
    b.torque[c.j] += cross_z<D>(Vec<D>(-s.radius[c.j] * n), f);          // point x_j - R_j n, force f
  }
  return b;
}

/// sigma = (1/V) sum f (x) l, compression positive.
template <int D>
Mat<D> stress(const State<D>& s) {
  Mat<D> sv = Mat<D>::Zero();
  for (const auto& c : s.contacts) {
    const Vec<D> l = branch(s, c);
    sv += (c.normal_force * l.normalized() + c.tangential_force) * l.transpose();
  }
  return sv / s.box.volume();
}

/// Mean contact normal force of the stored contacts.
template <int D>
double mean_fn(const State<D>& s) {
  double sum = 0.0;
  int n = 0;
  for (const auto& c : s.contacts)
    if (c.normal_force > 0.0) {
      sum += c.normal_force;
      ++n;
    }
  return n ? sum / n : 0.0;
}

/// Largest out-of-balance force or torque / R on a particle, from the stored contacts, relative
/// to the engine's force scale max(mean f_n, f_ref): the quantity `tolerance` bounds.
template <int D>
double max_particle_residual(const State<D>& s, const MechanicsOptions& o) {
  const auto b = balance(s);
  const double fs = std::max(mean_fn(s), reference_force(o, D, 1.0));
  double worst = 0.0;
  for (int i = 0; i < s.size(); ++i) worst = std::max({worst, b.force[i].norm(), b.torque[i].norm() / s.radius[i]});
  return worst / fs;
}

/// Elastic energy of the normal springs of a linear law (k_n = 1): sum f_n^2 / 2.
template <int D>
double normal_energy(const State<D>& s) {
  double e = 0.0;
  for (const auto& c : s.contacts) e += 0.5 * c.normal_force * c.normal_force;
  return e;
}

/// Degrees of freedom per particle of the test-side K.
template <int D>
constexpr int dofs(bool frictional) {
  return frictional ? D + kRotDofs<D> : D;
}

/// B matrices of a contact (Delta = Bi q_i + Bj q_j, q = (u, w)) from the material-point motion:
/// Delta = u_j + w_j x (-R_j n) - u_i - w_i x (R_i n).  Built column by column by applying that
/// formula to unit motions, so no cross-product matrix is written by hand.
template <int D>
void contact_b(const Vec<D>& n, double Ri, double Rj, bool frictional, Eigen::MatrixXd& Bi, Eigen::MatrixXd& Bj) {
  const int nd = dofs<D>(frictional);
  Bi.setZero(D, nd);
  Bj.setZero(D, nd);
  for (int a = 0; a < D; ++a) {
    Bi(a, a) = -1.0;
    Bj(a, a) = 1.0;
  }
  if (frictional)
    for (int r = 0; r < kRotDofs<D>; ++r) {
      Rot<D> w = Rot<D>::Zero();
      w[r] = 1.0;
      Bi.col(D + r) = -rot_times<D>(w, Vec<D>(Ri * n));
      Bj.col(D + r) = rot_times<D>(w, Vec<D>(-Rj * n));
    }
}

/// Test-side linearisation of a state's contacts (stored forces as the reference, Delta = 0):
/// the stiffness K (dense; small systems only), the coupling of strain modes to the particles and
/// the affine stiffness. Contact tangents come from the public law evaluate_contact.
template <int D>
struct Linearisation {
  Eigen::MatrixXd K;  // n*nd square
  int nd = D;
  std::vector<ContactResponse<D>> resp;  // per stored contact
};

template <int D>
Linearisation<D> linearise(const State<D>& s, const MechanicsOptions& o) {
  Linearisation<D> L;
  const bool fr = o.mu > 0.0;
  L.nd = dofs<D>(fr);
  const int N = s.size();
  L.K.setZero(N * L.nd, N * L.nd);
  const double meanR = [&] {
    double r = 0.0;
    for (double x : s.radius) r += x;
    return r / N;
  }();
  const NormalLaw law = make_normal_law(o, D, meanR);
  Eigen::MatrixXd Bi, Bj;
  for (const auto& c : s.contacts) {
    const Vec<D> l = branch(s, c);
    const auto r = evaluate_contact<D>(law, o.mu, o.kt_ratio, l, s.radius[c.i], s.radius[c.j],
                                       fr ? c.tangential_force : Vec<D>::Zero(), Vec<D>::Zero());
    L.resp.push_back(r);
    if (!(r.fn > 0.0)) continue;
    contact_b<D>(r.n, s.radius[c.i], s.radius[c.j], fr, Bi, Bj);
    const Eigen::MatrixXd k = r.k;
    const int a = c.i * L.nd, b = c.j * L.nd;
    L.K.block(a, a, L.nd, L.nd) += Bi.transpose() * k * Bi;
    L.K.block(b, b, L.nd, L.nd) += Bj.transpose() * k * Bj;
    L.K.block(a, b, L.nd, L.nd) += Bi.transpose() * k * Bj;
    L.K.block(b, a, L.nd, L.nd) += Bj.transpose() * k * Bi;
  }
  return L;
}

/// Generalised force change on the particles (first order) when every contact's relative
/// displacement is Delta_c = eps l_c (the affine field of a SYMMETRIC strain eps, with the
/// particles spinning with the mean spin, which drops out): dF = -sum B^T k eps l.
template <int D>
Eigen::VectorXd affine_load(const State<D>& s, const Linearisation<D>& L, const Mat<D>& eps, bool frictional) {
  Eigen::VectorXd f = Eigen::VectorXd::Zero(s.size() * L.nd);
  Eigen::MatrixXd Bi, Bj;
  for (std::size_t k = 0; k < s.contacts.size(); ++k) {
    const auto& c = s.contacts[k];
    const auto& r = L.resp[k];
    if (!(r.fn > 0.0)) continue;
    contact_b<D>(r.n, s.radius[c.i], s.radius[c.j], frictional, Bi, Bj);
    const Vec<D> df = -(r.k * (eps * branch(s, c)));  // force change on j
    f.segment(c.i * L.nd, L.nd) += Bi.transpose() * df;
    f.segment(c.j * L.nd, L.nd) += Bj.transpose() * df;
  }
  return f;
}

/// Affine (Voigt) stress change for a symmetric strain eps, compression positive, leading order
/// in the contact stiffness (pre-stress terms O(f_n / (k_n r)) dropped):
///   d sigma = -(1/V) sum_c (k_c eps l_c) (x) l_c.
template <int D>
Mat<D> affine_stress_change(const State<D>& s, const Linearisation<D>& L, const Mat<D>& eps) {
  Mat<D> ds = Mat<D>::Zero();
  for (std::size_t k = 0; k < s.contacts.size(); ++k) {
    const auto& r = L.resp[k];
    if (!(r.fn > 0.0)) continue;
    const Vec<D> l = branch(s, s.contacts[k]);
    ds -= (r.k * (eps * l)) * l.transpose();
  }
  return ds / s.box.volume();
}

/// Simple cubic crystal of n^3 spheres of radius R at spacing a (< 2R: compressed).
inline State<3> simple_cubic(int n, double a, double R = 1.0) {
  State<3> s;
  s.box = Box<3>::cube(n * a);
  for (int x = 0; x < n; ++x)
    for (int y = 0; y < n; ++y)
      for (int z = 0; z < n; ++z) {
        s.position.push_back(Vec<3>((x + 0.5) * a, (y + 0.5) * a, (z + 0.5) * a));
        s.radius.push_back(R);
      }
  s.rotation.assign(s.size(), Rot<3>::Zero());
  return s;
}

/// FCC crystal: n^3 conventional cubes of side A = sqrt(2) L (4 spheres each), nearest-neighbour
/// distance L (< 2R: compressed).
inline State<3> fcc(int n, double L, double R = 1.0) {
  const double A = std::sqrt(2.0) * L;
  State<3> s;
  s.box = Box<3>::cube(n * A);
  const double basis[4][3] = {{0, 0, 0}, {0.5, 0.5, 0}, {0.5, 0, 0.5}, {0, 0.5, 0.5}};
  for (int x = 0; x < n; ++x)
    for (int y = 0; y < n; ++y)
      for (int z = 0; z < n; ++z)
        for (const auto& b : basis) {
          s.position.push_back(Vec<3>((x + b[0] + 0.25) * A, (y + b[1] + 0.25) * A, (z + b[2] + 0.25) * A));
          s.radius.push_back(R);
        }
  s.rotation.assign(s.size(), Rot<3>::Zero());
  return s;
}

/// A frictionless 3D packing jammed at P = 4e-5 (N = 64): loose pack, then the compaction's
/// approach and pressure equilibrium (no shear cycles: max_cycles = 0 makes run_compact stop
/// with CompactFailed right after the equilibrium at P, the state left at P). Computed once.
const State<3>& jammed3();
/// Same for 2D: 60 bidisperse disks (radii 1 and 1.4, 30 each), P = 6e-5.
const State<2>& jammed2();
/// 1000 spheres jammed at P = 4e-5 with a preparation friction of 0.1 (`compact --stop-at-jamming
/// --mu 0.1`, as bench/scaling_triaxial.py prepares its triaxial tests): near isostatic, with
/// weakly held spheres. Computed once (~5 s).
const State<3>& jammed3_frictional();
/// The loose packing jammed2() is made from: 60 disks, 30 of R = 1.4 and 30 of R = 1, phi 0.45.
PackOptions jammed2_recipe();

/// Max |x| over a vector of vectors.
template <class V>
double max_norm(const std::vector<V>& v) {
  double m = 0.0;
  for (const auto& x : v) m = std::max(m, x.norm());
  return m;
}

}  // namespace mphys
