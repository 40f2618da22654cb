#pragma once
// The active-set guesses of a Newton step: contacts whose stiffness in the solved step's matrix is
// not the one the step will see, flagged so the step is assembled and solved again.
//
//  - Sliding contacts that the step unloads (flag_unloading). The consistent tangent gives a
//    sliding contact no stiffness along its sliding direction, which is right only if the step
//    keeps it sliding (loading). A step that moves its contact points back (t . dDelta > 0: the
//    trial force shrinks) unloads it elastically, so that contact is re-assembled with its
//    sticking stiffness. Without this, a particle whose contacts all slide has a zero-stiffness
//    rotation and Newton throws it arbitrarily far along it.
//  - Frictionless contacts in the smoothed-touch zone that the step releases (flag_touch_release).
//    There the force is c (delta + eps)^2 and a contact whose equilibrium is at zero force (every
//    contact of a rattler, a contact about to open) is a double root: Newton with the tangent
//    2 c (delta + eps) only halves delta + eps per iteration, and the residual drops by 4 per
//    iteration (the last 3-5 iterations of every increment of a 48-sphere shear went 1e-6,
//    2.5e-7, 6e-8, 1.5e-8, 3.7e-9). If the solved step brings such a contact's linearised force
//    below 5 % of its force, it is re-assembled with the secant stiffness c (delta + eps) (half
//    the tangent), which lands a zero-force target in one step. Option `touch_release` (deform
//    turns it on; off by default: the compaction then leaves rattler contacts exactly at the edge
//    of the smoothed zone, which the linear-response tests assume).
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "engine/contact_network.hpp"

namespace granular::mechanics::engine {

template <int D>
struct ActiveSet {
  /// Per pair: 1 if flagged (sticking stiffness for a sliding contact, secant for a released one).
  std::vector<std::uint8_t> stick;

  void clear(std::size_t pairs) { stick.assign(pairs, 0); }
  bool flagged(std::size_t p) const { return p < stick.size() && stick[p]; }

  /// Relative motion of pair p's contact points under the solved step (fluctuations dq, controlled
  /// strains de, with the mean spin of each strain mode when rotations are unknowns).
  template <int ND>
  static Vec<D> step_motion(const State<D>& s, const ContactNetwork<D>& net, const StrainControl<D>& ctl, std::size_t p,
                            const Eigen::VectorXd& dq, const Eigen::VectorXd& de);
  template <int ND>
  int flag_unloading(const State<D>& s, const ContactNetwork<D>& net, const StrainControl<D>& ctl,
                     const Eigen::VectorXd& dq, const Eigen::VectorXd& de);
  template <int ND>
  int flag_touch_release(const State<D>& s, const ContactNetwork<D>& net, const NormalLaw& law,
                         const StrainControl<D>& ctl, const Eigen::VectorXd& dq, const Eigen::VectorXd& de);
};

}  // namespace granular::mechanics::engine
