#include "engine/active_set.hpp"

#include "engine/kinematics.hpp"

namespace granular::mechanics::engine {

template <int D>
template <int ND>
Vec<D> ActiveSet<D>::step_motion(const State<D>& s, const ContactNetwork<D>& net, const StrainControl<D>& ctl,
                                 std::size_t p, const Eigen::VectorXd& dq, const Eigen::VectorXd& de) {
  const auto& e = net.ev[p];
  const Pair<D>& pr = net.pairs[p];
  const double Ri = s.radius[pr.i], Rj = s.radius[pr.j];
  Eigen::Matrix<double, D, ND> Bi, Bj;
  bmats<D, ND>(e.c.n, Ri, Rj, Bi, Bj);
  Vec<D> d = Bi * dq.template segment<ND>(static_cast<long>(pr.i) * ND) +
             Bj * dq.template segment<ND>(static_cast<long>(pr.j) * ND);
  for (int c = 0; c < static_cast<int>(ctl.controlled.size()); ++c) {
    Vec<D> a = ctl.controlled[c].mode * e.l;
    if constexpr (ND > D) a += (Ri + Rj) * (ncross<D>(e.c.n) * spin_of<D>(ctl.controlled[c].mode));
    d += de[c] * a;
  }
  return d;
}

template <int D>
template <int ND>
int ActiveSet<D>::flag_unloading(const State<D>& s, const ContactNetwork<D>& net, const StrainControl<D>& ctl,
                                 const Eigen::VectorXd& dq, const Eigen::VectorXd& de) {
  stick.resize(net.pairs.size(), 0);
  int flagged = 0;
  for (std::size_t p = 0; p < net.pairs.size(); ++p) {
    const auto& e = net.ev[p];
    if (!e.active || !e.c.sliding || stick[p]) continue;
    const Vec<D> d = step_motion<ND>(s, net, ctl, p, dq, de);
    const double ftn = e.c.ft.norm();
    if (ftn > 0.0 && e.c.ft.dot(d) > 0.0) {
      stick[p] = 1;
      ++flagged;
    }
  }
  return flagged;
}

template <int D>
template <int ND>
int ActiveSet<D>::flag_touch_release(const State<D>& s, const ContactNetwork<D>& net, const NormalLaw& law,
                                     const StrainControl<D>& ctl, const Eigen::VectorXd& dq,
                                     const Eigen::VectorXd& de) {
  stick.assign(net.pairs.size(), 0);
  int flagged = 0;
  for (std::size_t p = 0; p < net.pairs.size(); ++p) {
    const auto& e = net.ev[p];
    if (!e.active || !(e.c.overlap < law.eps) || !(e.c.kn > 0.0)) continue;
    const Vec<D> d = step_motion<ND>(s, net, ctl, p, dq, de);
    const double f_lin = e.c.fn - e.c.kn * e.c.n.dot(d);  // overlap shrinks by n . d
    if (f_lin < 0.05 * e.c.fn) {
      stick[p] = 1;
      ++flagged;
    }
  }
  return flagged;
}

template struct ActiveSet<2>;
template struct ActiveSet<3>;
#define GRANULAR_ACTIVE_SET(D, ND)                                                                                  \
  template int ActiveSet<D>::flag_unloading<ND>(const State<D>&, const ContactNetwork<D>&, const StrainControl<D>&, \
                                                const Eigen::VectorXd&, const Eigen::VectorXd&);                    \
  template int ActiveSet<D>::flag_touch_release<ND>(const State<D>&, const ContactNetwork<D>&, const NormalLaw&,    \
                                                    const StrainControl<D>&, const Eigen::VectorXd&,                \
                                                    const Eigen::VectorXd&);
GRANULAR_ACTIVE_SET(2, 2)
GRANULAR_ACTIVE_SET(2, 3)
GRANULAR_ACTIVE_SET(3, 3)
GRANULAR_ACTIVE_SET(3, 6)
#undef GRANULAR_ACTIVE_SET

}  // namespace granular::mechanics::engine
