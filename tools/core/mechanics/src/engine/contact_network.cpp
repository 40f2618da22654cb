#include "engine/contact_network.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace granular::mechanics::engine {
namespace {
// Key of a contact: (i, j, shift) packed into one integer (shifts are small).
template <int D>
std::uint64_t key_of(int i, int j, const IVec<D>& s) {
  std::uint64_t k = (static_cast<std::uint64_t>(i) << 40) ^ (static_cast<std::uint64_t>(j) << 16);
  for (int a = 0; a < D; ++a) k ^= static_cast<std::uint64_t>((s[a] + 16) & 31) << (5 * a);
  return k;
}
}  // namespace

template <int D>
void ContactNetwork<D>::ensure_list(const State<D>& s, double* moved) {
  const int n = s.size();
  const double skin = scene_.skin;
  if (list_valid_) {
    const Mat<D> F = s.box.edges().transpose() * H_build_.transpose().inverse();
    const double strained = (F - Mat<D>::Identity()).norm() * (2.0 * scene_.max_radius + skin);
    if (moved && 2.0 * *moved + strained < 0.5 * skin) return;
    double dmax2 = 0.0;  // a maximum: the same in any order, so on threads
    const int nt = scene_.particle_threads(n);
    // Squared: one square root per check instead of one per particle (the same bits, sqrt is
    // monotonic); the check runs at every FIRE step.
#pragma omp parallel for schedule(static) reduction(max : dmax2) num_threads(nt) if (nt > 1)
    for (int i = 0; i < n; ++i) dmax2 = std::max(dmax2, (s.position[i] - F * x_build_[i]).squaredNorm());
    const double dmax = std::sqrt(dmax2);
    const double bound = 2.0 * dmax + strained;
    if (moved) *moved = dmax;
    if (bound < 0.5 * skin) return;
  }
  if (moved) *moved = 0.0;
  // The references of the old list's pairs, carried over to the same (i, j, shift) in the new
  // one. Found through the new list's incidence, not a hash map of every pair: at 10^5 spheres
  // refilling that map took 0.3 s per rebuild, 80 % of the rebuild and most of compact's
  // approach (~1 M pairs, a node allocation each).
  std::vector<Carried> saved;
  for (std::size_t p = 0; p < pairs.size(); ++p)
    if (ev[p].has_ref || ev[p].was_active) saved.push_back({pairs[p], ref[p], ev[p].has_ref, ev[p].was_active});
  search_.find(s.box, s.position, s.radius, skin, pairs);
  x_build_ = s.position;
  H_build_ = s.box.edges();
  list_valid_ = true;
  ++generation_;
  ref.assign(pairs.size(), Ref{});
  ev.assign(pairs.size(), Eval{});
  build_incidence(n);
  for (const auto& c : saved) {
    const int p = pair_index(c.pair.i, c.pair.j, c.pair.shift);
    if (p < 0) continue;
    ref[p] = c.ref;
    ev[p].has_ref = c.has_ref;
    ev[p].was_active = c.was_active;
  }
}

template <int D>
int ContactNetwork<D>::pair_index(int i, int j, const IVec<D>& shift) const {
  // A scan of i's incidence (a few pairs): the list's own lookup, since there is no map of keys.
  if (i < 0 || static_cast<std::size_t>(i) + 1 >= inc_off.size()) return -1;
  for (int q = inc_off[i]; q < inc_off[i + 1]; ++q) {
    if (inc[q] & 1) continue;  // i is that pair's j
    const Pair<D>& pr = pairs[static_cast<std::size_t>(inc[q] >> 1)];
    if (pr.j == j && pr.shift == shift) return inc[q] >> 1;
  }
  return -1;
}

template <int D>
void ContactNetwork<D>::build_incidence(int n) {
  inc_off.assign(static_cast<std::size_t>(n) + 1, 0);
  for (const auto& pr : pairs) ++inc_off[pr.i + 1], ++inc_off[pr.j + 1];
  for (int i = 0; i < n; ++i) inc_off[i + 1] += inc_off[i];
  inc.resize(2 * pairs.size());
  std::vector<int> fill(inc_off.begin(), inc_off.end() - 1);
  for (std::size_t p = 0; p < pairs.size(); ++p) {
    inc[fill[pairs[p].i]++] = static_cast<int>(2 * p);
    inc[fill[pairs[p].j]++] = static_cast<int>(2 * p + 1);
  }
}

template <int D>
void ContactNetwork<D>::load_refs(const State<D>& s, const State<D>* before) {
  const State<D>& b = before ? *before : s;
  for (auto& r : ref) r = Ref{};
  for (auto& e : ev) {
    e.has_ref = false;
    e.was_active = false;
    e.fn_prev = 0.0;
  }
  for (const auto& c : s.contacts) {
    const int p = pair_index(c.i, c.j, c.shift);
    if (p < 0) continue;
    ev[p].has_ref = true;
    ref[p].ft = scene_.frictional ? c.tangential_force : Vec<D>::Zero();
    ref[p].l = branch(b, pairs[p]);
    ref[p].rho = rho_of(b, c.i, c.j);
    ev[p].was_active = true;
    ev[p].fn_prev = c.normal_force;
  }
}

template <int D>
int ContactNetwork<D>::count_changes(double threshold) const {
  int c = 0;
  for (const auto& e : ev)
    if (e.active != e.was_active && std::max(e.c.fn, e.fn_prev) > threshold) ++c;
  return c;
}

template <int D>
void ContactNetwork<D>::accept() {
  for (auto& e : ev) {
    e.was_active = e.active;
    e.fn_prev = e.active ? e.c.fn : 0.0;
  }
}

template <int D>
void ContactNetwork<D>::restart_history(const State<D>& s) {
  if (stale) throw std::logic_error("engine: history restarted after a lean FIRE evaluation");
  for (std::size_t p = 0; p < pairs.size(); ++p) {
    Eval& e = ev[p];
    Ref& rf = ref[p];
    e.has_ref = e.active;
    if (!e.active) {
      rf = Ref{};
      continue;
    }
    rf.ft = e.c.ft;
    rf.l = e.l;
    rf.rho = rho_of(s, pairs[p].i, pairs[p].j);
  }
}

template <int D>
void ContactNetwork<D>::store_contacts(State<D>& s) const {
  s.contacts.clear();
  for (std::size_t p = 0; p < pairs.size(); ++p) {
    const auto& e = ev[p];
    if (!e.active) continue;
    Contact<D> c;
    c.i = pairs[p].i;
    c.j = pairs[p].j;
    c.shift = pairs[p].shift;
    c.normal_force = e.c.fn;
    c.tangential_force = e.c.ft;
    c.sliding = e.c.sliding;
    s.contacts.push_back(c);
  }
}

template <int D>
void ContactNetwork<D>::wrap(State<D>& s) {
  const int n = s.size();
  std::vector<IVec<D>> wraps(n, IVec<D>::Zero());
  bool any = false;
  for (int i = 0; i < n; ++i) {
    const Vec<D> f = s.box.to_fractional(s.position[i]);
    IVec<D> wv;
    for (int a = 0; a < D; ++a) wv[a] = -static_cast<int>(std::floor(f[a]));
    if (wv != IVec<D>::Zero()) {
      any = true;
      wraps[i] = wv;
      s.position[i] = s.box.wrap(s.position[i]);
    }
  }
  if (!any) return;
  // New shift so that l is unchanged: x_j' = x_j + H^T w_j  =>  shift' = shift - w_j + w_i.
  for (auto& c : s.contacts) c.shift = c.shift - wraps[c.j] + wraps[c.i];
  if (list_valid_) {
    for (auto& p : pairs) p.shift = p.shift - wraps[p.j] + wraps[p.i];
    for (int i = 0; i < n; ++i) x_build_[i] += H_build_.transpose() * wraps[i].template cast<double>();
  }
}

template <int D>
std::vector<std::uint64_t> contact_keys(const State<D>& s) {
  std::vector<std::uint64_t> k;
  k.reserve(s.contacts.size());
  for (const auto& c : s.contacts) k.push_back(key_of<D>(c.i, c.j, c.shift));
  std::sort(k.begin(), k.end());
  return k;
}

template class ContactNetwork<2>;
template class ContactNetwork<3>;
template std::vector<std::uint64_t> contact_keys(const State<2>&);
template std::vector<std::uint64_t> contact_keys(const State<3>&);

}  // namespace granular::mechanics::engine
