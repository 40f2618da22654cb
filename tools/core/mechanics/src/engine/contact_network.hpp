#pragma once
// The contact network of a state: the candidate pairs of the neighbour list (pairs closer than
// the skin), each pair's tangential history (Ref) and its evaluation record (Eval), the incidence
// of pairs on particles, and the bookkeeping of the accepted contact set. It decides when the list
// must be rebuilt, carries the histories over a rebuild, loads them from a state's stored contacts
// and stores the converged contacts back.
#include <cstdint>
#include <vector>

#include "engine/scene.hpp"
#include "granular/neighbors.hpp"

namespace granular::mechanics::engine {

template <int D>
class ContactNetwork {
 public:
  // Tangential history of a candidate pair, alive while the pair is in contact (Eval::has_ref;
  // all zeros without one).
  struct Ref {
    Vec<D> ft = Vec<D>::Zero();
    Vec<D> l = Vec<D>::Zero();
    Rot<D> rho = Rot<D>::Zero();
  };
  // Evaluation of a candidate pair at the current configuration.
  struct Eval {
    // What a separated pair reads and writes at every FIRE step comes first, in one cache line,
    // and nothing else of it or of its Ref: at 10^4 frictional spheres the load of c_default at the
    // record's end (256 bytes on) was a fifth of the pair loop's time, and that of Ref::has in the
    // other array a tenth.
    bool active = false;
    bool was_active = false;  // at the previous accepted configuration
    bool c_default = true;    // c == ContactResponse{}: a separated pair then writes nothing (PairLoop)
    bool has_ref = false;     // the pair's Ref holds a tangential history
    double fn_prev = 0.0;     // normal force there
    Vec<D> l = Vec<D>::Zero();
    Vec<D> Delta = Vec<D>::Zero();  // relative contact-point displacement since the reference
    Rot<D> drho = Rot<D>::Zero();   // rho - rho_ref
    ContactResponse<D> c;
  };

  explicit ContactNetwork(const Scene<D>& scene) : scene_(scene) {}

  std::vector<Pair<D>> pairs;
  std::vector<Ref> ref;
  std::vector<Eval> ev;
  // Per particle: its pairs, as 2 p + side (0: the particle is the pair's i), in pair order.
  std::vector<int> inc_off, inc;
  // The last evaluation kept only part of each record (PairLoop's lean FIRE steps): nothing may
  // read the rest (restart_history, the stiffness assembly) until a full evaluation.
  bool stale = false;

  bool valid() const { return list_valid_; }
  void invalidate() { list_valid_ = false; }
  /// Incremented at every rebuild: what was built on the pairs (K's pattern, the pair loop's
  /// slices) is stale when its generation differs.
  long generation() const { return generation_; }

  /// Rebuild the list if the motion since the last build could have brought a pair from outside
  /// the skin into contact; carries the contacts' references over. `moved` (FIRE's steps): the
  /// caller's upper bound on every particle's distance from its strained place at the build, kept
  /// up to date from its own step sizes. While that bound cannot fail the test the O(N) distance
  /// check is skipped (it would decide the same); a check sets *moved to the measured maximum, a
  /// rebuild to 0.
  void ensure_list(const State<D>& s, double* moved = nullptr);
  /// The list's index of the pair (i, j, shift) in that orientation, -1 if it has none.
  int pair_index(int i, int j, const IVec<D>& shift) const;
  void build_incidence(int n);

  /// (Re)create references for the contacts stored in the state. `before` (optional): the
  /// configuration the references belong to when `s` has already been strained affinely (the same
  /// pairs and images); the imposed motion is then part of Delta.
  void load_refs(const State<D>& s, const State<D>* before = nullptr);
  /// Contacts made or broken since the last accepted configuration. A contact whose force stays
  /// below `threshold` on both sides does not count: it cannot change any balance beyond the
  /// tolerance, and counting it would let round-off flip the set forever at zero overlap.
  int count_changes(double threshold) const;
  /// The current active set becomes the accepted one.
  void accept();
  /// Tangential history restarted from the current configuration (after each Newton iteration):
  /// the friction law then integrates along the iteration path, so a sliding contact whose contact
  /// points move back unloads elastically at once (a total-increment return map would first have
  /// to undo all the slip accumulated by earlier iterations, where the Newton matrix is wrong).
  void restart_history(const State<D>& s);
  /// The active contacts into the state (its history for the next increment).
  void store_contacts(State<D>& s) const;
  /// Wrap the particles into the cell, keeping every branch vector (contacts' and pairs' shifts).
  void wrap(State<D>& s);

  Rot<D> rho_of(const State<D>& s, int i, int j) const {
    if (!scene_.frictional || s.rotation.empty()) return Rot<D>::Zero();
    return s.radius[i] * s.rotation[i] + s.radius[j] * s.rotation[j];
  }
  Vec<D> branch(const State<D>& s, const Pair<D>& p) const {
    return s.position[p.j] + s.box.shift_vector(p.shift) - s.position[p.i];
  }

  // Where the last call left the state (to detect a state changed outside the engine).
  void remember(const State<D>& s) {
    last_positions = s.position;
    last_edges = s.box.edges();
  }
  bool continues(const State<D>& s) const { return last_edges == s.box.edges() && last_positions == s.position; }
  std::vector<Vec<D>> last_positions;
  Mat<D> last_edges = Mat<D>::Zero();

 private:
  struct Carried {
    Pair<D> pair;
    Ref ref;
    bool has_ref;
    bool was_active;
  };
  const Scene<D>& scene_;
  MicrocellSearch<D> search_{0.6};
  std::vector<Vec<D>> x_build_;
  Mat<D> H_build_ = Mat<D>::Identity();
  bool list_valid_ = false;
  long generation_ = 0;
};

/// Sorted keys (i, j, shift) of a state's stored contacts: what changed between two states.
template <int D>
std::vector<std::uint64_t> contact_keys(const State<D>& s);

extern template class ContactNetwork<2>;
extern template class ContactNetwork<3>;

}  // namespace granular::mechanics::engine
