#include "engine/stiffness_assembly.hpp"

#include <array>
#include <stdexcept>

#include "engine/kinematics.hpp"
#include "granular/mechanics/rattlers.hpp"

namespace granular::mechanics::engine {
namespace {

// Geometric (initial-stress) part of a contact's Newton matrix: how its generalised forces change
// when the relative translation dl = du_j - du_i turns the contact (the normal force, the tangent
// plane the tangential force is kept in, the lever arms of the torques, and the rotation term of
// Delta): dg_i = Ci dl, dg_j = Cj dl, and the force on j changes by Gf dl. Derived in
// docs/engine.md ("Formulation", geometric stiffness); checked against finite differences of the
// residual (tests/mechanics_physics/test_stiffness.cpp). Non-symmetric when f_t != 0.
template <int D, int ND, class Eval>
void geometric_blocks(const Eval& e, double Ri, double Rj, bool sticky, const Eigen::Matrix<double, D, ND>& Bi,
                      const Eigen::Matrix<double, D, ND>& Bj, Mat<D>& Gf, Eigen::Matrix<double, ND, D>& Ci,
                      Eigen::Matrix<double, ND, D>& Cj) {
  constexpr int R = kRotDofs<D>;
  const Vec<D>& n = e.c.n;
  const Mat<D> Pr = (Mat<D>::Identity() - n * n.transpose()) / e.l.norm();  // dn = Pr dl
  Gf = e.c.fn * Pr;
  if constexpr (ND > D) {
    // f_t stays in the turning tangent plane: its normal component -n (f_t . dn).
    Gf -= n * (e.c.ft.transpose() * Pr);
    // -k_t P(n) Delta turns with P: k_t (n . Delta) dn, through the return map when sliding.
    Mat<D> M = Mat<D>::Identity();
    if (e.c.sliding && !sticky) {
      const Vec<D> t = e.c.ft.normalized();
      M = e.c.ratio * (Mat<D>::Identity() - t * t.transpose());
    }
    Gf += (e.c.kt * n.dot(e.Delta)) * M * Pr;
    // Delta's rotation term (rho - rho_ref) x n turns with n; only the tangential spring sees
    // Delta (the normal force is a function of the overlap alone).
    Mat<D> X;
    for (int a = 0; a < D; ++a) X.col(a) = rot_cross<D>(e.drho, Vec<D>::Unit(a));
    Gf += e.c.kt * M * (Mat<D>::Identity() - n * n.transpose()) * X * Pr;
  }
  Ci = Bi.transpose() * Gf;
  Cj = Bj.transpose() * Gf;
  if constexpr (ND > D) {
    // Lever arms: the torque R (f x n) turns with n, R f x dn = -R ncross(f)^T dn.
    const Eigen::Matrix<double, R, D> Tq = -ncross<D>(e.c.force()).transpose() * Pr;
    Ci.template bottomRows<R>() += Ri * Tq;
    Cj.template bottomRows<R>() += Rj * Tq;
  }
}

}  // namespace

template <int D>
void StiffnessAssembly<D>::mark_rattlers(const ContactNetwork<D>& net, int n) {
  // The rattlers of the current active set: the geometric stiffness is left out of their
  // contacts, where it is destabilising (a particle pushed by fewer than D+1 contacts sits at a
  // maximum of the energy sideways) and would make K indefinite.
  std::vector<std::array<int, 2>> active;
  for (std::size_t p = 0; p < net.pairs.size(); ++p)
    if (net.ev[p].active) active.push_back({net.pairs[p].i, net.pairs[p].j});
  rattler_ = find_rattlers(n, contacts_to_bear_load(D, scene_.frictional), active);
}

template <int D>
template <int ND>
double StiffnessAssembly<D>::assemble(const State<D>& s, const ContactNetwork<D>& net, const ActiveSet<D>& active,
                                      const StrainControl<D>& ctl, Eigen::MatrixXd& Kee, const AssemblyChoice& choice) {
  assemble_into<ND>(s, net, active, ctl, Kee, choice, nullptr);
  // Diagonal shift for floppy modes (rattlers, clusters, the rigid translations).
  const int n = s.size();
  double dsum = 0.0;
  int dcount = 0;
  for (int i = 0; i < n * ND; ++i) {
    const double d = pattern_.K.coeff(i, i);
    if (d > 0.0) {
      dsum += d;
      ++dcount;
    }
  }
  const double dmean = dcount ? dsum / dcount : 1.0;
  const double shift_abs = choice.shift_rel * dmean;
  pattern_.shift_diagonal(shift_abs);
  return shift_abs;
}

template <int D>
template <int ND>
void StiffnessAssembly<D>::assemble_diagonal(const State<D>& s, const ContactNetwork<D>& net,
                                             const ActiveSet<D>& active, const StrainControl<D>& ctl,
                                             Eigen::MatrixXd& Kee, const AssemblyChoice& choice,
                                             Eigen::VectorXd& diagonal) {
  assemble_into<ND>(s, net, active, ctl, Kee, choice, &diagonal);
}

template <int D>
template <int ND>
void StiffnessAssembly<D>::assemble_into(const State<D>& s, const ContactNetwork<D>& net, const ActiveSet<D>& active,
                                         const StrainControl<D>& ctl, Eigen::MatrixXd& Kee,
                                         const AssemblyChoice& choice, Eigen::VectorXd* diagonal) {
  if (net.stale) throw std::logic_error("engine: K assembled after a lean FIRE evaluation (evaluate() first)");
  const int n = s.size();
  const int m = static_cast<int>(ctl.controlled.size());
  const bool geometric = choice.geometric;
  const bool frictional = scene_.frictional;
  if (diagonal) {
    diagonal->setZero(static_cast<long>(n) * ND);
  } else {
    if (built_on_ != net.generation()) {
      pattern_.build(n, ND, net.pairs);
      built_on_ = net.generation();
      ++pattern_generation_;
    }
    pattern_.clear_values();
  }
  auto add_diagonal = [&](int i, const Eigen::Matrix<double, ND, ND>& blk) {
    for (int c = 0; c < ND; ++c) (*diagonal)[static_cast<long>(i) * ND + c] += blk(c, c);
  };
  nonsymmetric = false;
  Kxe.setZero(static_cast<long>(n) * ND, m);
  Kex.setZero(static_cast<long>(n) * ND, m);
  Kee.setZero(m, m);
  if (geometric) mark_rattlers(net, n);
  Eigen::Matrix<double, D, ND> Bi, Bj;
  std::vector<Vec<D>> a(m), kSl(m);
  std::vector<Rot<D>> spins(m);
  for (int k = 0; k < m; ++k) spins[k] = spin_of<D>(ctl.controlled[k].mode);
  for (std::size_t p = 0; p < net.pairs.size(); ++p) {
    const auto& e = net.ev[p];
    if (!e.active) continue;
    const Pair<D>& pr = net.pairs[p];
    const double Ri = s.radius[pr.i], Rj = s.radius[pr.j];
    bmats<D, ND>(e.c.n, Ri, Rj, Bi, Bj);
    // elastic_sliding: sliding contacts enter with their sticking stiffness (stiffer than the
    // consistent tangent, so the step is conservative).
    const bool sticky = e.c.sliding && (choice.elastic_sliding || active.flagged(p));
    // A smoothed-touch contact the step releases (ActiveSet::flag_touch_release): its secant stiffness.
    const bool release = !frictional && active.flagged(p);
    const Mat<D> k =
        sticky ? (e.c.kn * e.c.n * e.c.n.transpose() + e.c.kt * (Mat<D>::Identity() - e.c.n * e.c.n.transpose())).eval()
        : release ? (0.5 * e.c.k).eval()
                  : e.c.k;
    const Eigen::Matrix<double, ND, D> BiTk = Bi.transpose() * k, BjTk = Bj.transpose() * k;
    // Geometric (initial-stress) part: left out on rattlers, where it is destabilising, and for a
    // particle's contact with its own image (its l does not change with its own motion).
    const bool geo_c = geometric && pr.i != pr.j && !rattler_[pr.i] && !rattler_[pr.j];
    Eigen::Matrix<double, ND, D> Ci = Eigen::Matrix<double, ND, D>::Zero(), Cj = Ci;
    Mat<D> Gf = Mat<D>::Zero();
    if (geo_c) geometric_blocks<D, ND>(e, Ri, Rj, sticky, Bi, Bj, Gf, Ci, Cj);
    if (pr.i == pr.j) {
      const Eigen::Matrix<double, D, ND> B = Bi + Bj;
      const Eigen::Matrix<double, ND, ND> kii = B.transpose() * k * B;
      if (diagonal) add_diagonal(pr.i, kii);
      else pattern_.add(pattern_.diagonal(pr.i), kii);
    } else if (diagonal) {
      Eigen::Matrix<double, ND, ND> kii = BiTk * Bi, kjj = BjTk * Bj;
      if (geo_c) {
        kii.template leftCols<D>() += Ci;
        kjj.template leftCols<D>() -= Cj;
      }
      add_diagonal(pr.i, kii);
      add_diagonal(pr.j, kjj);
    } else {
      Eigen::Matrix<double, ND, ND> kii = BiTk * Bi, kjj = BjTk * Bj, kij = BiTk * Bj, kji = BjTk * Bi;
      if (geo_c) {
        kii.template leftCols<D>() += Ci;
        kij.template leftCols<D>() -= Ci;
        kjj.template leftCols<D>() -= Cj;
        kji.template leftCols<D>() += Cj;
      }
      pattern_.add(pattern_.diagonal(pr.i), kii);
      pattern_.add(pattern_.diagonal(pr.j), kjj);
      pattern_.add(pattern_.pair_blocks(p)[0], kij);
      const double scale = kij.cwiseAbs().maxCoeff() + kii.cwiseAbs().maxCoeff();
      if ((kji - kij.transpose()).cwiseAbs().maxCoeff() > 1e-14 * scale) {
        pattern_.add(pattern_.pair_blocks(p)[1], kji);
        nonsymmetric = true;
      } else {
        pattern_.add(pattern_.pair_blocks(p)[1], kij.transpose().eval());
      }
    }
    for (int c = 0; c < m; ++c) {
      const auto& st = ctl.controlled[c];
      a[c] = st.mode * e.l;
      if constexpr (ND > D) a[c] += (Ri + Rj) * (ncross<D>(e.c.n) * spins[c]);
      kSl[c] = k.transpose() * (st.weight * e.l);  // d(sigma V : S)/dDelta = -k^T S l
    }
    for (int c = 0; c < m; ++c) {
      const Vec<D> ka = k * a[c];
      Kxe.col(c).template segment<ND>(static_cast<long>(pr.i) * ND) += Bi.transpose() * ka;
      Kxe.col(c).template segment<ND>(static_cast<long>(pr.j) * ND) += Bj.transpose() * ka;
      Kex.col(c).template segment<ND>(static_cast<long>(pr.i) * ND) += Bi.transpose() * kSl[c];
      Kex.col(c).template segment<ND>(static_cast<long>(pr.j) * ND) += Bj.transpose() * kSl[c];
      for (int r = 0; r < m; ++r) Kee(r, c) += (ctl.controlled[r].weight * e.l).dot(ka);
    }
    if (geo_c) {
      // The strain turns the contact too (dl = mode l), and sigma V = sum f l^T changes with l
      // itself, not only with f.
      const Vec<D> f = e.c.force();
      for (int c = 0; c < m; ++c) {
        const auto& st = ctl.controlled[c];
        const Vec<D> dl = st.mode * e.l;
        Kxe.col(c).template segment<ND>(static_cast<long>(pr.i) * ND) -= Ci * dl;
        Kxe.col(c).template segment<ND>(static_cast<long>(pr.j) * ND) -= Cj * dl;
        const Vec<D> Sl = st.weight * e.l;
        const Vec<D> h = Gf.transpose() * Sl + st.weight.transpose() * f;  // d(f . S l)/d(dl)
        Kex.col(c).template segment<D>(static_cast<long>(pr.i) * ND) += h;
        Kex.col(c).template segment<D>(static_cast<long>(pr.j) * ND) -= h;
        for (int r = 0; r < m; ++r) {
          const Vec<D> Srl = ctl.controlled[r].weight * e.l;
          Kee(r, c) -= Srl.dot(Gf * dl) + f.dot(ctl.controlled[r].weight * dl);
        }
      }
    }
  }
  // The target's own work term: V t changes with the volume the mode makes.
  if (geometric)
    for (int c = 0; c < m; ++c)
      for (int r = 0; r < m; ++r)
        Kee(r, c) += ctl.controlled[r].target * s.box.volume() * ctl.controlled[c].mode.trace();
}

template class StiffnessAssembly<2>;
template class StiffnessAssembly<3>;
#define GRANULAR_ASSEMBLY(D, ND)                                                                                     \
  template double StiffnessAssembly<D>::assemble<ND>(const State<D>&, const ContactNetwork<D>&, const ActiveSet<D>&, \
                                                     const StrainControl<D>&, Eigen::MatrixXd&,                      \
                                                     const AssemblyChoice&);                                         \
  template void StiffnessAssembly<D>::assemble_diagonal<ND>(                                                         \
      const State<D>&, const ContactNetwork<D>&, const ActiveSet<D>&, const StrainControl<D>&, Eigen::MatrixXd&,     \
      const AssemblyChoice&, Eigen::VectorXd&);
GRANULAR_ASSEMBLY(2, 2)
GRANULAR_ASSEMBLY(2, 3)
GRANULAR_ASSEMBLY(3, 3)
GRANULAR_ASSEMBLY(3, 6)
#undef GRANULAR_ASSEMBLY

}  // namespace granular::mechanics::engine
