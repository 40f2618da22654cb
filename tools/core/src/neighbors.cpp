#include "granular/neighbors.hpp"

#include <algorithm>
#include <cmath>

namespace granular {
namespace {

template <int D>
double max_radius(std::span<const double> radius) {
  return radius.empty() ? 0.0 : *std::max_element(radius.begin(), radius.end());
}
template <int D>
double min_radius(std::span<const double> radius) {
  return radius.empty() ? 0.0 : *std::min_element(radius.begin(), radius.end());
}

// True when the image shift n is "positive": its first non-zero component is > 0. A particle
// touching its own image is reported once, with the positive shift.
template <int D>
bool positive_shift(const IVec<D>& n) {
  for (int k = 0; k < D; ++k)
    if (n[k] != 0) return n[k] > 0;
  return false;
}

}  // namespace

template <int D>
void BruteForceSearch<D>::find(const Box<D>& box, std::span<const Vec<D>> x, std::span<const double> radius,
                               double skin, std::vector<Pair<D>>& out) {
  out.clear();
  const int n = static_cast<int>(x.size());
  const double rc = 2.0 * max_radius<D>(radius) + skin;
  const Vec<D> pd = box.nearest_plane_distances();
  IVec<D> reach;
  for (int k = 0; k < D; ++k) reach[k] = static_cast<int>(std::ceil(rc / pd[k])) + 1;

  for (int i = 0; i < n; ++i) {
    for (int j = i; j < n; ++j) {
      const Vec<D> dx = x[j] - x[i];
      const Vec<D> ds = box.to_fractional(dx);
      IVec<D> base;
      for (int k = 0; k < D; ++k) base[k] = -static_cast<int>(std::lround(ds[k]));
      const double cut = radius[i] + radius[j] + skin;
      IVec<D> off = -reach;
      while (true) {
        const IVec<D> shift = base + off;
        if (i != j || positive_shift<D>(shift)) {
          const Vec<D> l = dx + box.shift_vector(shift);
          const double r2 = l.squaredNorm();
          if (r2 < cut * cut) out.push_back({i, j, shift, l, std::sqrt(r2)});
        }
        int k = 0;
        while (k < D && off[k] == reach[k]) { off[k] = -reach[k]; ++k; }
        if (k == D) break;
        ++off[k];
      }
    }
  }
}

template <int D>
void MicrocellSearch<D>::find(const Box<D>& box, std::span<const Vec<D>> x, std::span<const double> radius,
                              double skin, std::vector<Pair<D>>& out) {
  out.clear();
  const int n = static_cast<int>(x.size());
  if (n == 0) return;
  const double rc = 2.0 * max_radius<D>(radius) + skin;
  const double dmin = 2.0 * min_radius<D>(radius);
  const Vec<D> pd = box.nearest_plane_distances();

  // Paper eq. 5 (generalised to D): the microcell side h keeps the largest diagonal of a cell
  // sheared by gamma_max below the smallest diameter, so no two centres can share a cell.
  const double h = dmin / std::sqrt((gamma_max_ + 1.0) * (gamma_max_ + 1.0) + (D - 1));
  IVec<D> cells, layers;
  long long stencil = 1;
  for (int k = 0; k < D; ++k) {
    cells[k] = std::max(1, static_cast<int>(std::floor(pd[k] / h)));
    layers[k] = static_cast<int>(std::ceil(rc * cells[k] / pd[k]));
    stencil *= 2 * layers[k] + 1;
  }
  stats_.paper_microcells = true;
  // Strong polydispersity (d_max / d_min well above 2) makes the paper's stencil explode:
  // switch to the standard cell list, cells at least one cutoff wide, 3^D stencil.
  const long long paper_limit = D == 2 ? 81 : 729;
  if (stencil > paper_limit) {
    stats_.paper_microcells = false;
    stencil = 1;
    for (int k = 0; k < D; ++k) {
      cells[k] = std::max(1, static_cast<int>(std::floor(pd[k] / rc)));
      layers[k] = static_cast<int>(std::ceil(rc * cells[k] / pd[k]));
      stencil *= 2 * layers[k] + 1;
    }
  }
  for (int k = 0; k < D; ++k) stats_.cells_per_axis[k] = cells[k];
  stats_.stencil_cells = static_cast<int>(stencil) - 1;
  // A cell too small for its own stencil would meet its own images: the reference handles it.
  for (int k = 0; k < D; ++k) {
    if (cells[k] < 2 * layers[k] + 1) {
      BruteForceSearch<D> brute;
      brute.find(box, x, radius, skin, out);
      stats_.distance_checks = static_cast<long long>(n) * n;
      return;
    }
  }

  long long ncell = 1;
  for (int k = 0; k < D; ++k) ncell *= cells[k];
  cell_of_.resize(n);
  frac_.resize(n);
  wraps_.resize(n);
  xw_.resize(n);
  for (int p = 0; p < n; ++p) {
    Vec<D> s = box.to_fractional(x[p]);
    long long c = 0;
    for (int k = D - 1; k >= 0; --k) {
      const double f = std::floor(s[k]);
      wraps_[p][k] = -static_cast<int>(f);
      s[k] -= f;
      int ck = static_cast<int>(s[k] * cells[k]);
      ck = std::clamp(ck, 0, cells[k] - 1);
      c = c * cells[k] + ck;
    }
    frac_[p] = s;
    xw_[p] = box.to_cartesian(s);
    cell_of_[p] = static_cast<int>(c);
  }
  // Counting sort of particles by cell: the occupancy map of eq. 3 as a compressed list.
  cell_start_.assign(ncell + 1, 0);
  for (int p = 0; p < n; ++p) ++cell_start_[cell_of_[p] + 1];
  for (long long c = 0; c < ncell; ++c) cell_start_[c + 1] += cell_start_[c];
  sorted_.resize(n);
  {
    std::vector<int>& fill = scratch_;
    fill.assign(cell_start_.begin(), cell_start_.end() - 1);
    for (int p = 0; p < n; ++p) sorted_[fill[cell_of_[p]]++] = p;
  }

  // Half stencil: offset 0 plus the offsets whose first non-zero component is positive.
  offsets_.clear();
  {
    IVec<D> o = -layers;
    while (true) {
      if (positive_shift<D>(o)) offsets_.push_back(o);
      int k = 0;
      while (k < D && o[k] == layers[k]) { o[k] = -layers[k]; ++k; }
      if (k == D) break;
      ++o[k];
    }
  }

  long long checks = 0;
  IVec<D> cidx;
  for (long long c = 0; c < ncell; ++c) {
    long long rem = c;
    for (int k = 0; k < D; ++k) { cidx[k] = static_cast<int>(rem % cells[k]); rem /= cells[k]; }
    const int b0 = cell_start_[c], e0 = cell_start_[c + 1];
    if (b0 == e0) continue;
    // pairs inside the cell
    for (int a = b0; a < e0; ++a) {
      const int p = sorted_[a];
      for (int b = a + 1; b < e0; ++b) {
        const int q = sorted_[b];
        ++checks;
        const Vec<D> l = xw_[q] - xw_[p];
        const double cut = radius[p] + radius[q] + skin;
        const double r2 = l.squaredNorm();
        if (r2 < cut * cut) emit(p, q, IVec<D>::Zero(), l, r2, out);
      }
    }
    for (const IVec<D>& o : offsets_) {
      long long c2 = 0;
      IVec<D> img;
      for (int k = D - 1; k >= 0; --k) {
        int w = cidx[k] + o[k];
        img[k] = w < 0 ? -1 : (w >= cells[k] ? 1 : 0);
        w -= img[k] * cells[k];
        c2 = c2 * cells[k] + w;
      }
      const int b1 = cell_start_[c2], e1 = cell_start_[c2 + 1];
      if (b1 == e1) continue;
      const Vec<D> sv = box.shift_vector(img);
      for (int a = b0; a < e0; ++a) {
        const int p = sorted_[a];
        for (int b = b1; b < e1; ++b) {
          const int q = sorted_[b];
          ++checks;
          const Vec<D> l = xw_[q] + sv - xw_[p];
          const double cut = radius[p] + radius[q] + skin;
          const double r2 = l.squaredNorm();
          if (r2 < cut * cut) emit(p, q, img, l, r2, out);
        }
      }
    }
  }
  stats_.distance_checks = checks;
}

template <int D>
void MicrocellSearch<D>::emit(int p, int q, const IVec<D>& cell_shift, const Vec<D>& l, double r2,
                              std::vector<Pair<D>>& out) const {
  // Shift relative to the caller's (possibly unwrapped) positions: x_w = x + H^T wraps.
  IVec<D> shift = cell_shift + wraps_[q] - wraps_[p];
  if (p < q) {
    out.push_back({p, q, shift, l, std::sqrt(r2)});
  } else {
    out.push_back({q, p, IVec<D>(-shift), Vec<D>(-l), std::sqrt(r2)});
  }
}

template class BruteForceSearch<2>;
template class BruteForceSearch<3>;
template class MicrocellSearch<2>;
template class MicrocellSearch<3>;

}  // namespace granular
