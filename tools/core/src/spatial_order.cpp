#include "granular/spatial_order.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <numeric>
#include <stdexcept>

#include "granular/neighbors.hpp"

namespace granular {

namespace {

// Bits per axis of the Morton key: 21 x 3 and 32 x 2 fit in 64 bits.
template <int D>
constexpr int kBits = D == 2 ? 32 : 21;

template <int D>
std::uint64_t morton(const std::array<std::uint32_t, D>& c) {
  std::uint64_t key = 0;
  for (int b = kBits<D> - 1; b >= 0; --b)
    for (int k = D - 1; k >= 0; --k) key = (key << 1) | ((c[k] >> b) & 1u);
  return key;
}

// The inverse of a permutation of 0..n-1; throws if `order` is not one.
std::vector<int> inverse_of(std::span<const int> order, int n) {
  if (static_cast<int>(order.size()) != n) throw std::invalid_argument("particle order: wrong length");
  std::vector<int> inverse(n, -1);
  for (int k = 0; k < n; ++k) {
    const int p = order[k];
    if (p < 0 || p >= n || inverse[p] >= 0) throw std::invalid_argument("particle order: not a permutation");
    inverse[p] = k;
  }
  return inverse;
}

// Particle k of the result = particle from[k] of s, and particle p of s = to[p] of the result
// (to is the inverse of from); contacts follow.
template <int D>
State<D> permuted(const State<D>& s, std::span<const int> from, std::span<const int> to) {
  const int n = s.size();
  State<D> r;
  r.box = s.box;
  r.step = s.step;
  r.time = s.time;
  r.position.resize(n);
  r.radius.resize(n);
  for (int k = 0; k < n; ++k) {
    r.position[k] = s.position[from[k]];
    r.radius[k] = s.radius[from[k]];
  }
  if (!s.rotation.empty()) {
    r.rotation.resize(n);
    for (int k = 0; k < n; ++k) r.rotation[k] = s.rotation[from[k]];
  }
  r.contacts = s.contacts;
  for (auto& c : r.contacts) {
    c.i = to[c.i];
    c.j = to[c.j];
  }
  canonicalize_contacts(r.contacts);
  return r;
}

}  // namespace

template <int D>
void canonicalize_contacts(std::vector<Contact<D>>& contacts) {
  for (auto& c : contacts)
    if (c.i > c.j) {
      std::swap(c.i, c.j);
      c.shift = -c.shift;
      c.tangential_force = -c.tangential_force;
    }
  std::sort(contacts.begin(), contacts.end(), bond_less<Contact<D>>);
}

template <int D>
std::vector<int> spatial_order(const State<D>& s) {
  const int n = s.size();
  // About one particle per grid cell: finer only splits ties, coarser leaves cells in random order.
  const double per_axis = std::ceil(std::pow(std::max(n, 1), 1.0 / D));
  const std::uint32_t g = static_cast<std::uint32_t>(std::min<double>(per_axis, std::ldexp(1.0, kBits<D>) - 1));
  std::vector<std::uint64_t> key(n);
  for (int p = 0; p < n; ++p) {
    const Vec<D> f = s.box.to_fractional(s.position[p]);
    std::array<std::uint32_t, D> c{};
    for (int k = 0; k < D; ++k) {
      const double u = f[k] - std::floor(f[k]);  // positions need not be wrapped
      c[k] = std::min(g - 1, static_cast<std::uint32_t>(std::isfinite(u) ? u * g : 0.0));
    }
    key[p] = morton<D>(c);
  }
  std::vector<int> order(n);
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return key[a] < key[b]; });
  return order;
}

template <int D>
State<D> renumbered(const State<D>& s, std::span<const int> order) {
  return permuted<D>(s, order, inverse_of(order, s.size()));
}

template <int D>
State<D> restored(const State<D>& r, std::span<const int> order) {
  return permuted<D>(r, inverse_of(order, r.size()), order);
}

template std::vector<int> spatial_order(const State<2>&);
template std::vector<int> spatial_order(const State<3>&);
template State<2> renumbered(const State<2>&, std::span<const int>);
template State<3> renumbered(const State<3>&, std::span<const int>);
template State<2> restored(const State<2>&, std::span<const int>);
template State<3> restored(const State<3>&, std::span<const int>);
template void canonicalize_contacts(std::vector<Contact<2>>&);
template void canonicalize_contacts(std::vector<Contact<3>>&);

}  // namespace granular
