#pragma once
// Particles in a space-filling order, for memory locality.
//
// Packings come out of `pack` in random order, so the engine's loops over contacts read the two
// particles' data (and the per-particle gather reads the contacts' data) at random addresses: at
// 10^4 spheres the per-pair arrays no longer fit in cache and a FIRE step cost 18x the
// 1000-sphere one. Runs therefore work on a copy renumbered along a Z-order (Morton) curve of
// the cell's fractional coordinates, and give the caller back its own numbering: the order is
// an internal detail, never visible in a file.
//
// Contacts stay canonical under renumbering: i < j (or i == j for a self-image), with the image
// shift and the tangential force (the force on j) negated when the ends swap; the list is sorted
// by (i, j, shift), so a state with canonical contacts and its renumbered-and-restored copy are
// identical, bit for bit.
#include <span>
#include <vector>

#include "granular/state.hpp"

namespace granular {

/// order[k] = the index in `s` of the particle that comes k-th along the Z-order curve of the
/// fractional coordinates (grid of about one particle per cell; ties by index). Deterministic.
template <int D>
std::vector<int> spatial_order(const State<D>& s);

/// The state with particle k = s's particle order[k]; contacts renumbered and canonical.
template <int D>
State<D> renumbered(const State<D>& s, std::span<const int> order);

/// The inverse of renumbered(): particle order[k] = r's particle k.
template <int D>
State<D> restored(const State<D>& r, std::span<const int> order);

/// A run's working numbering: the space-filling order for states of at least `from` particles
/// (below, the caller's own order: everything fits in cache there, and small runs then keep
/// their bits), chosen by enter() and undone by leave().
template <int D>
class WorkingOrder {
 public:
  explicit WorkingOrder(int from) : from_(from) {}
  /// The working copy of `user` (a new order is chosen from it).
  State<D> enter(const State<D>& user) {
    active_ = user.size() >= from_;
    if (!active_) return user;
    order_ = spatial_order(user);
    return renumbered(user, order_);
  }
  /// `work` in the numbering of the state last given to enter().
  State<D> leave(const State<D>& work) const { return active_ ? restored(work, order_) : work; }
  /// Another state of the same particles in the current working numbering (enter() without
  /// choosing a new order).
  State<D> apply(const State<D>& user) const { return active_ ? renumbered(user, order_) : user; }
  /// Per-particle values (one per particle, or none) between the two numberings.
  template <class T>
  std::vector<T> enter_values(const std::vector<T>& user) const {
    if (!active_ || user.empty()) return user;
    std::vector<T> work(user.size());
    for (std::size_t k = 0; k < order_.size(); ++k) work[k] = user[static_cast<std::size_t>(order_[k])];
    return work;
  }
  template <class T>
  std::vector<T> leave_values(const std::vector<T>& work) const {
    if (!active_ || work.empty()) return work;
    std::vector<T> user(work.size());
    for (std::size_t k = 0; k < order_.size(); ++k) user[static_cast<std::size_t>(order_[k])] = work[k];
    return user;
  }
  bool active() const { return active_; }

 private:
  int from_;
  bool active_ = false;
  std::vector<int> order_;
};

/// The contacts in canonical form (i <= j; shift and tangential force negated on a swap) and
/// sorted by (i, j, shift).
template <int D>
void canonicalize_contacts(std::vector<Contact<D>>& contacts);

}  // namespace granular
