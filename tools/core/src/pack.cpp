#include "granular/pack.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "granular/riffle.hpp"

namespace granular {

std::vector<RadiusClass> parse_radii(const std::string& text) {
  std::vector<RadiusClass> out;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    const auto colon = item.find(':');
    if (colon == std::string::npos) throw std::invalid_argument("--radii '" + item + "': expected RADIUS:COUNT");
    RadiusClass c;
    try {
      size_t used = 0;
      c.radius = std::stod(item.substr(0, colon), &used);
      if (used != colon) throw std::invalid_argument("");
      const std::string cnt = item.substr(colon + 1);
      c.count = std::stoi(cnt, &used);
      if (used != cnt.size()) throw std::invalid_argument("");
    } catch (const std::exception&) {
      throw std::invalid_argument("--radii '" + item + "': expected RADIUS:COUNT with numbers");
    }
    if (!(c.radius > 0) || !std::isfinite(c.radius))
      throw std::invalid_argument("--radii '" + item + "': radius must be > 0");
    if (c.count < 1) throw std::invalid_argument("--radii '" + item + "': count must be >= 1");
    out.push_back(c);
  }
  if (out.empty()) throw std::invalid_argument("--radii '" + text + "': no size classes");
  return out;
}

void PackOptions::validate() const {
  auto bad = [](const std::string& m) { throw std::invalid_argument(m); };
  if (dim != 2 && dim != 3) bad("--dim " + std::to_string(dim) + ": must be 2 or 3");
  if (!(phi > 0.0 && phi < 1.0)) bad("--phi " + std::to_string(phi) + ": must be in (0, 1)");
  long long total = 0;
  for (const auto& c : radii) total += c.count;
  if (radii.empty() && n < 1) bad("--n " + std::to_string(n) + ": must be >= 1");
  if (!radii.empty() && n != 0 && n != total)
    bad("--n " + std::to_string(n) + " contradicts --radii, whose counts add up to " + std::to_string(total));
  if (shuffles < 0) bad("--shuffles must be >= 0");
  if (trials_per_cell < 1) bad("--trials must be >= 1");
  if (total > 50'000'000 || n > 50'000'000) bad("--n: more than 5e7 particles is not supported");
}

std::vector<double> PackOptions::expanded_radii() const {
  std::vector<double> r;
  if (radii.empty()) r.assign(n, 1.0);
  for (const auto& c : radii) r.insert(r.end(), c.count, c.radius);
  std::stable_sort(r.begin(), r.end(), std::greater<>());
  return r;
}

std::string rng_state_string(const std::mt19937_64& rng) {
  std::ostringstream os;
  os << rng;
  return os.str();
}

template <int D>
State<D> pack_into(const Box<D>& box, const std::vector<double>& radii, std::mt19937_64& rng, int shuffles,
                   int trials_per_cell, PackReport* report) {
  const int n = static_cast<int>(radii.size());
  const double rmax = *std::max_element(radii.begin(), radii.end());
  const double rmin = *std::min_element(radii.begin(), radii.end());
  const Vec<D> pd = box.nearest_plane_distances();
  if (2 * rmax >= pd.minCoeff())
    throw PackingFailed("the cell (" + std::to_string(pd.minCoeff()) +
                        " between faces) is too small for a particle of radius " + std::to_string(rmax) +
                        " to avoid its own periodic image");
  // Microcell side h = d_min / sqrt(D): its diagonal is the smallest diameter. In a sheared
  // cell the grid is laid in fractional coordinates with the same number of cells per axis.
  const double h = 2.0 * rmin / std::sqrt(static_cast<double>(D));
  IVec<D> cells, layers;
  long long ncell = 1;
  for (int k = 0; k < D; ++k) {
    cells[k] = std::max(1, static_cast<int>(std::floor(pd[k] / h)));
    layers[k] = static_cast<int>(std::ceil(2.0 * rmax * cells[k] / pd[k]));
    ncell *= cells[k];
  }
  if (ncell > (1LL << 31) - 1) throw PackingFailed("too many microcells (" + std::to_string(ncell) + ")");
  if (ncell < n)
    throw PackingFailed("only " + std::to_string(ncell) + " microcells for " + std::to_string(n) +
                        " particles: the density is beyond what one centre per microcell allows");

  std::vector<int> order(ncell), scratch;
  for (long long c = 0; c < ncell; ++c) order[c] = static_cast<int>(c);
  for (int s = 0; s < shuffles; ++s) riffle_shuffle(order, rng, scratch);

  std::vector<int> occupant(ncell, -1);
  State<D> st;
  st.box = box;
  st.radius = radii;
  st.position.resize(n);
  st.rotation.assign(n, Rot<D>::Zero());
  std::uniform_real_distribution<double> u01(0.0, 1.0);

  // Stencil of neighbouring microcells within reach of the largest pair distance, nearest
  // first so that a rejected trial usually stops at the first cell it checks. In an orthogonal
  // cell, offsets whose nearest points are farther apart than the cutoff are dropped.
  const bool orthogonal = (box.edges() - Mat<D>(box.edges().diagonal().asDiagonal())).norm() == 0.0;
  Vec<D> cell_h;
  for (int k = 0; k < D; ++k) cell_h[k] = pd[k] / cells[k];
  std::vector<std::pair<double, IVec<D>>> ranked;
  {
    IVec<D> o = -layers;
    while (true) {
      double gap2 = 0, centre2 = 0;
      for (int k = 0; k < D; ++k) {
        const double g = std::max(std::abs(o[k]) - 1, 0) * cell_h[k];
        gap2 += g * g;
        centre2 += o[k] * o[k] * cell_h[k] * cell_h[k];
      }
      if (!orthogonal || gap2 < 4.0 * rmax * rmax) ranked.push_back({centre2, o});
      int k = 0;
      while (k < D && o[k] == layers[k]) {
        o[k] = -layers[k];
        ++k;
      }
      if (k == D) break;
      ++o[k];
    }
  }
  std::stable_sort(ranked.begin(), ranked.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  std::vector<IVec<D>> stencil;
  for (const auto& r : ranked) stencil.push_back(r.second);
  bool thin = false;
  for (int k = 0; k < D; ++k) thin = thin || cells[k] < 2 * layers[k] + 1;

  // In a cell only a few microcells wide the stencil wraps onto itself: use the minimum image
  // (the only image that can overlap, since 2 r_max < plane distance). Otherwise the image of a
  // neighbour follows from how its microcell index wrapped.
  auto overlaps = [&](const Vec<D>& x, double r, const IVec<D>& cidx) {
    for (const IVec<D>& o : stencil) {
      long long c2 = 0;
      IVec<D> img;
      for (int k = D - 1; k >= 0; --k) {
        int w = cidx[k] + o[k];
        img[k] = w < 0 ? -1 : (w >= cells[k] ? 1 : 0);
        w -= img[k] * cells[k];
        if (thin) w = ((w % cells[k]) + cells[k]) % cells[k];
        c2 = c2 * cells[k] + w;
      }
      const int q = occupant[c2];
      if (q < 0) continue;
      const Vec<D> d =
          thin ? box.minimum_image(st.position[q] - x) : Vec<D>(st.position[q] + box.shift_vector(img) - x);
      const double cut = r + st.radius[q];
      if (d.squaredNorm() < cut * cut) return true;
    }
    return false;
  };

  long long trials = 0, visited = 0;
  int placed = 0;
  for (long long idx = 0; idx < ncell && placed < n; ++idx) {
    const int c = order[idx];
    ++visited;
    IVec<D> cidx;
    long long rem = c;
    for (int k = 0; k < D; ++k) {
      cidx[k] = static_cast<int>(rem % cells[k]);
      rem /= cells[k];
    }
    for (int t = 0; t < trials_per_cell; ++t) {
      ++trials;
      Vec<D> s;
      for (int k = 0; k < D; ++k) s[k] = (cidx[k] + u01(rng)) / cells[k];
      const Vec<D> x = box.to_cartesian(s);
      if (!overlaps(x, radii[placed], cidx)) {
        st.position[placed] = x;
        occupant[c] = placed;
        ++placed;
        break;
      }
    }
  }
  if (report) *report = {ncell, visited, trials};
  if (placed < n) {
    double vol = 0, want = 0;
    for (int p = 0; p < n; ++p) (p < placed ? vol : want) += particle_volume<D>(radii[p]);
    const double phi_reached = vol / box.volume(), phi_target = (vol + want) / box.volume();
    std::ostringstream os;
    os.precision(3);
    os << "random placement reached phi = " << phi_reached << " (" << placed << " of " << n
       << " particles) and cannot reach phi = " << phi_target
       << "; random sequential addition jams near phi = " << (D == 2 ? "0.547" : "0.38") << " for monodisperse "
       << (D == 2 ? "disks" : "spheres") << " (use compact for denser states)";
    throw PackingFailed(os.str());
  }
  // Number the particles in microcell order, so that neighbours in space are neighbours in
  // memory for every tool downstream (the contact search is memory-bound at large N otherwise).
  State<D> sorted = st;
  int k = 0;
  for (long long c = 0; c < ncell; ++c) {
    const int q = occupant[c];
    if (q < 0) continue;
    sorted.position[k] = st.position[q];
    sorted.radius[k] = st.radius[q];
    ++k;
  }
  return sorted;
}

template <int D>
State<D> pack(const PackOptions& o, std::mt19937_64& rng, PackReport* report) {
  const std::vector<double> radii = o.expanded_radii();
  double vol = 0;
  for (double r : radii) vol += particle_volume<D>(r);
  const double L = std::pow(vol / o.phi, 1.0 / D);
  return pack_into<D>(Box<D>::cube(L), radii, rng, o.shuffles, o.trials_per_cell, report);
}

template State<2> pack_into<2>(const Box<2>&, const std::vector<double>&, std::mt19937_64&, int, int, PackReport*);
template State<3> pack_into<3>(const Box<3>&, const std::vector<double>&, std::mt19937_64&, int, int, PackReport*);
template State<2> pack<2>(const PackOptions&, std::mt19937_64&, PackReport*);
template State<3> pack<3>(const PackOptions&, std::mt19937_64&, PackReport*);

}  // namespace granular
