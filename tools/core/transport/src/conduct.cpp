#include "granular/transport/conduct.hpp"

#include <cmath>
#include <stdexcept>

namespace granular::transport {

template <int D>
std::vector<double> contact_resistances(const State<D>& s, const ResistanceModel& model) {
  std::vector<double> r(s.contacts.size());
  for (std::size_t c = 0; c < s.contacts.size(); ++c) {
    const auto& k = s.contacts[c];
    r[c] = model.resistance(k.normal_force, s.radius[k.i], s.radius[k.j]);
  }
  return r;
}

template <int D>
SnapshotConduction<D> conduct_snapshot(const State<D>& s, const ResistanceModel& model,
                                       const ConductionOptions& options) {
  SnapshotConduction<D> out;
  out.resistance_ohm = contact_resistances(s, model);
  out.load_n.resize(s.contacts.size());
  std::vector<double> g(s.contacts.size());
  double rsum = 0.0;
  int nc = 0;
  for (std::size_t c = 0; c < s.contacts.size(); ++c) {
    out.load_n[c] = model.scale.newtons(s.contacts[c].normal_force);
    const double r = out.resistance_ohm[c];
    if (!(r > 0.0)) throw std::invalid_argument("contact " + std::to_string(c) + " has a non-positive resistance");
    g[c] = std::isfinite(r) ? 1.0 / r : 0.0;
    if (g[c] > 0.0) {
      rsum += r;
      ++nc;
    }
  }
  out.mean_resistance_ohm = nc > 0 ? rsum / nc : 0.0;

  // The kernel works in radii (lengths) and siemens: K_kernel = (1/V_nd) sum g l_nd l_nd.
  out.network = solve_conduction<D>(s.box, s.position, s.contacts, g, options);
  const double R = model.scale.length_unit_m;
  const double to_si = 1.0 / (D == 3 ? R : model.scale.depth_m);
  out.exact = out.network.exact * to_si;
  out.mean_field = out.network.mean_field * to_si;
  out.exact_reduced = out.network.exact * out.mean_resistance_ohm;
  out.mean_field_reduced = out.network.mean_field * out.mean_resistance_ohm;
  if (nc > 0) {
    Mat<D> ll = Mat<D>::Zero();
    for (std::size_t c = 0; c < s.contacts.size(); ++c) {
      if (!(g[c] > 0.0)) continue;
      const auto& k = s.contacts[c];
      const Vec<D> l = s.position[k.j] + s.box.shift_vector(k.shift) - s.position[k.i];
      ll += l * l.transpose();
    }
    out.mean_field_uniform = ll / (s.box.volume() * out.mean_resistance_ohm) * to_si;
  }
  // A unit kernel gradient is 1 V per radius; 1 V/m is R times smaller, and the problem is linear.
  for (double& p : out.network.potential) p *= R;
  for (double& q : out.network.current) q *= R;
  return out;
}

template std::vector<double> contact_resistances<2>(const State<2>&, const ResistanceModel&);
template std::vector<double> contact_resistances<3>(const State<3>&, const ResistanceModel&);
template SnapshotConduction<2> conduct_snapshot<2>(const State<2>&, const ResistanceModel&, const ConductionOptions&);
template SnapshotConduction<3> conduct_snapshot<3>(const State<3>&, const ResistanceModel&, const ConductionOptions&);

}  // namespace granular::transport
