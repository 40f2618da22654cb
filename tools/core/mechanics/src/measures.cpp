// Observables of a state from its stored contacts: stress, invariants, coordination with and
// without rattlers, floating clusters, fabric, overlaps, force/torque residuals.
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <array>
#include <cmath>
#include <numeric>

#include "granular/mechanics/contact_law.hpp"
#include "granular/mechanics/quasistatic.hpp"
#include "granular/mechanics/rattlers.hpp"

namespace granular::mechanics {
namespace {
// A stored contact counts as one (for Z, rattlers, clusters, fabric) only while the particles
// overlap (conduct, reading any state file, takes the contact list as it is): the smoothed first touch
// (MechanicsOptions::touch_smoothing) lets a pair at a gap below eps carry a vanishing force, which is kept in every
// balance and stress but is not a contact.
template <int D>
bool touching(const State<D>& s, const Contact<D>& c) {
  if (!(c.normal_force > 0.0)) return false;
  const Vec<D> l = s.position[c.j] + s.box.shift_vector(c.shift) - s.position[c.i];
  // A gap up to 1e-9 of the radii is touching: hand-made states list exactly touching pairs.
  const double sum = (s.radius[c.i] + s.radius[c.j]) * (1.0 + 1e-9);
  return l.squaredNorm() < sum * sum;
}
}  // namespace

template <int D>
Classification classify(const State<D>& s, const MechanicsOptions& o) {
  const int n = s.size();
  Classification c;
  c.rattler.assign(n, 0);
  c.cluster.assign(n, -1);
  c.floating.assign(n, 0);
  // The recursive rattler rule (rattlers.hpp) on the touching contacts.
  std::vector<std::vector<int>> adj(n);
  std::vector<std::array<int, 2>> touching_pairs;
  for (std::size_t k = 0; k < s.contacts.size(); ++k) {
    const auto& ct = s.contacts[k];
    if (!touching(s, ct)) continue;
    adj[ct.i].push_back(static_cast<int>(k));
    if (ct.j != ct.i) adj[ct.j].push_back(static_cast<int>(k));
    touching_pairs.push_back({ct.i, ct.j});
  }
  c.rattler = find_rattlers(n, contacts_to_bear_load(D, o.mu > 0.0), touching_pairs);
  std::vector<int> stack;
  for (int i = 0; i < n; ++i) c.rattlers += c.rattler[i];
  // Connected components of the load-bearing network, with image offsets: a component whose
  // contacts close a loop with a non-zero net image shift wraps the periodic cell (spans it);
  // one that never does is a floating cluster.
  std::vector<IVec<D>> image(n, IVec<D>::Zero());
  int ncl = 0;
  for (int root = 0; root < n; ++root) {
    if (c.rattler[root] || c.cluster[root] >= 0) continue;
    const int id = ncl++;
    bool wraps = false;
    std::vector<int> members{root};
    c.cluster[root] = id;
    stack.assign(1, root);
    while (!stack.empty()) {
      const int i = stack.back();
      stack.pop_back();
      for (int k : adj[i]) {
        const auto& ct = s.contacts[k];
        if (c.rattler[ct.i] || c.rattler[ct.j]) continue;
        // Unfolded position of j = x_j + H^T (image_i + shift) seen from i (and conversely).
        int j;
        IVec<D> want;
        if (ct.i == i) {
          j = ct.j;
          want = image[i] + ct.shift;
        } else {
          j = ct.i;
          want = image[i] - ct.shift;
        }
        if (j == i) {
          wraps = true;  // touches its own image
          continue;
        }
        if (c.cluster[j] < 0) {
          c.cluster[j] = id;
          image[j] = want;
          members.push_back(j);
          stack.push_back(j);
        } else if (image[j] != want) {
          wraps = true;
        }
      }
    }
    if (!wraps) {
      ++c.floating_clusters;
      c.floating_particles += static_cast<int>(members.size());
      for (int i : members) c.floating[i] = 1;
    }
  }
  return c;
}

template <int D>
Measures<D> measure(const State<D>& s, const MechanicsOptions& o) {
  Measures<D> m;
  const int n = s.size();
  m.particles = n;
  m.volume = s.box.volume();
  m.solid_fraction = s.solid_fraction();
  const bool frictional = o.mu > 0.0;
  std::vector<Vec<D>> F(n, Vec<D>::Zero());
  std::vector<Rot<D>> T(n, Rot<D>::Zero());
  Mat<D> sV = Mat<D>::Zero();
  double sum_fn = 0.0, sum_ov = 0.0;
  int sliding = 0;
  for (const auto& c : s.contacts) {
    if (!(c.normal_force > 0.0)) continue;
    const Vec<D> l = s.position[c.j] + s.box.shift_vector(c.shift) - s.position[c.i];
    const double r = l.norm();
    const Vec<D> nrm = l / r;
    const Vec<D> f = c.normal_force * nrm + c.tangential_force;
    sV += f * l.transpose();
    F[c.j] += f;
    F[c.i] -= f;
    if (frictional) {
      const Rot<D> t = cross_rot<D>(nrm, c.tangential_force);
      T[c.i] -= s.radius[c.i] * t;
      T[c.j] -= s.radius[c.j] * t;
      if (o.mu < INFINITY && c.normal_force > 0.0)
        m.max_cone_ratio = std::max(m.max_cone_ratio, c.tangential_force.norm() / (o.mu * c.normal_force));
    }
    if (!touching(s, c)) continue;
    ++m.contacts;
    sum_fn += c.normal_force;
    m.fabric += nrm * nrm.transpose();
    const double ov = s.radius[c.i] + s.radius[c.j] - r;
    sum_ov += ov / (0.5 * (s.radius[c.i] + s.radius[c.j]));
    m.max_overlap = std::max(m.max_overlap, ov / std::min(s.radius[c.i], s.radius[c.j]));
    sliding += c.sliding ? 1 : 0;
  }
  m.stress = sV / m.volume;
  m.pressure = m.stress.trace() / D;
  const Mat<D> sym = 0.5 * (m.stress + m.stress.transpose());
  Eigen::SelfAdjointEigenSolver<Mat<D>> es(sym);
  for (int k = 0; k < D; ++k) m.principal[k] = es.eigenvalues()[D - 1 - k];
  m.deviator = m.principal[0] - m.principal[D - 1];
  m.stress_ratio = m.pressure > 0.0 ? m.deviator / m.pressure : 0.0;
  if (m.contacts) {
    m.fabric /= m.contacts;
    m.mean_normal_force = sum_fn / m.contacts;
    m.mean_overlap = sum_ov / m.contacts;
    m.sliding_fraction = static_cast<double>(sliding) / m.contacts;
  }
  m.z = n ? 2.0 * m.contacts / n : 0.0;
  for (int i = 0; i < n; ++i) {
    m.max_force_residual = std::max(m.max_force_residual, F[i].norm());
    if (frictional) m.max_torque_residual = std::max(m.max_torque_residual, T[i].norm() / s.radius[i]);
  }
  const Classification cl = classify(s, o);
  m.rattlers = cl.rattlers;
  m.floating_clusters = cl.floating_clusters;
  m.floating_particles = cl.floating_particles;
  for (const auto& c : s.contacts)
    if (touching(s, c) && !cl.rattler[c.i] && !cl.rattler[c.j]) ++m.contacts_nonrattler;
  const int nb = n - cl.rattlers;
  m.z_nonrattler = nb > 0 ? 2.0 * m.contacts_nonrattler / nb : 0.0;
  return m;
}

template Classification classify(const State<2>&, const MechanicsOptions&);
template Classification classify(const State<3>&, const MechanicsOptions&);
template Measures<2> measure(const State<2>&, const MechanicsOptions&);
template Measures<3> measure(const State<3>&, const MechanicsOptions&);

}  // namespace granular::mechanics
