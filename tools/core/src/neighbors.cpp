#include "granular/neighbors.hpp"

#include <algorithm>
#include <cmath>
#include <omp.h>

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
        while (k < D && off[k] == reach[k]) {
          off[k] = -reach[k];
          ++k;
        }
        if (k == D) break;
        ++off[k];
      }
    }
  }
}

template <int D>
void MicrocellSearch<D>::find(const Box<D>& box, std::span<const Vec<D>> x, std::span<const double> radius, double skin,
                              std::vector<Pair<D>>& out) {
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
  // The standard cell list unless the paper's layout is asked for; and even then, strong polydispersity (d_max / d_min
  // well above 2) makes the paper's stencil explode: switch to the standard cell list, cells at least one cutoff wide,
  // 3^D stencil.
  const long long paper_limit = D == 2 ? 81 : 729;
  if (layout_ != CellLayout::kPaper || stencil > paper_limit) {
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
  wraps_.resize(n);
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
    cell_of_[p] = static_cast<int>(c);
  }
  // Counting sort of particles by cell: the occupancy map of eq. 3 as a compressed list. The
  // positions and radii are copied in cell order so that the neighbours of a cell are
  // contiguous in memory (the search is memory-bound at large N otherwise).
  if (out.capacity() < out.size() + 4 * static_cast<size_t>(n)) out.reserve(4 * static_cast<size_t>(n));
  cell_start_.assign(ncell + 1, 0);
  for (int p = 0; p < n; ++p) ++cell_start_[cell_of_[p] + 1];
  for (long long c = 0; c < ncell; ++c) cell_start_[c + 1] += cell_start_[c];
  sorted_.resize(n);
  scratch_.assign(cell_start_.begin(), cell_start_.end() - 1);
  for (int p = 0; p < n; ++p) sorted_[scratch_[cell_of_[p]]++] = p;
  xw_.resize(n);
  rs_.resize(n);
  for (int a = 0; a < n; ++a) {
    const int p = sorted_[a];
    xw_[a] = x[p] + box.shift_vector(wraps_[p]);
    rs_[a] = radius[p];
  }

  // Half stencil: the offsets whose first non-zero component is positive (offset 0 is handled
  // inside the cell), with their linear index offset for cells away from the boundary.
  offsets_.clear();
  linear_.clear();
  {
    IVec<D> o = -layers;
    while (true) {
      if (positive_shift<D>(o)) {
        offsets_.push_back(o);
        long long lin = 0;
        for (int k = D - 1; k >= 0; --k) lin = lin * cells[k] + o[k];
        linear_.push_back(lin);
      }
      int k = 0;
      while (k < D && o[k] == layers[k]) {
        o[k] = -layers[k];
        ++k;
      }
      if (k == D) break;
      ++o[k];
    }
  }

  // Threads take contiguous ranges of cells with about equal particle counts and write their
  // own buffers, concatenated in range order: the output order (and so everything downstream)
  // is the same for any thread count.
  const int nthreads = std::max(1, std::min(omp_get_max_threads(), n / 2000));
  if (static_cast<int>(thread_out_.size()) < nthreads) thread_out_.resize(nthreads);
  std::vector<long long> range(nthreads + 1, ncell);
  range[0] = 0;
  for (int t = 1; t < nthreads; ++t) {
    const int target = static_cast<int>(static_cast<long long>(n) * t / nthreads);
    range[t] = std::lower_bound(cell_start_.begin(), cell_start_.end(), target) - cell_start_.begin();
    range[t] = std::clamp(range[t], range[t - 1], ncell);
  }
  long long checks = 0;
#pragma omp parallel for num_threads(nthreads) schedule(static, 1) reduction(+ : checks) if (nthreads > 1)
  for (int t = 0; t < nthreads; ++t) {
    std::vector<Pair<D>>& local = nthreads == 1 ? out : thread_out_[t];
    if (nthreads > 1) local.clear();
    auto scan = [&](int b0, int e0, int b1, int e1, const IVec<D>& img, const Vec<D>& sv) {
      for (int a = b0; a < e0; ++a) {
        const Vec<D> xa = xw_[a] - sv;
        const double ra = rs_[a] + skin;
        for (int b = b1; b < e1; ++b) {
          ++checks;
          const Vec<D> l = xw_[b] - xa;
          const double cut = ra + rs_[b];
          const double r2 = l.squaredNorm();
          if (r2 < cut * cut) emit(sorted_[a], sorted_[b], img, l, r2, local);
        }
      }
    };
    IVec<D> cidx;
    const IVec<D> zero = IVec<D>::Zero();
    const Vec<D> zero_v = Vec<D>::Zero();
    for (long long c = range[t]; c < range[t + 1]; ++c) {
      const int b0 = cell_start_[c], e0 = cell_start_[c + 1];
      if (b0 == e0) continue;
      long long rem = c;
      bool interior = true;
      for (int k = 0; k < D; ++k) {
        cidx[k] = static_cast<int>(rem % cells[k]);
        rem /= cells[k];
        interior = interior && cidx[k] >= layers[k] && cidx[k] + layers[k] < cells[k];
      }
      // pairs inside the cell
      for (int a = b0; a < e0; ++a) scan(a, a + 1, a + 1, e0, zero, zero_v);
      for (size_t oi = 0; oi < offsets_.size(); ++oi) {
        long long c2;
        IVec<D> img = zero;
        if (interior) {
          c2 = c + linear_[oi];
        } else {
          const IVec<D>& o = offsets_[oi];
          c2 = 0;
          for (int k = D - 1; k >= 0; --k) {
            int w = cidx[k] + o[k];
            img[k] = w < 0 ? -1 : (w >= cells[k] ? 1 : 0);
            w -= img[k] * cells[k];
            c2 = c2 * cells[k] + w;
          }
        }
        const int b1 = cell_start_[c2], e1 = cell_start_[c2 + 1];
        if (b1 == e1) continue;
        // The neighbour's image sits at x + H^T img: shift the reference particle the other way.
        scan(b0, e0, b1, e1, img, interior ? zero_v : box.shift_vector(img));
      }
    }
  }
  if (nthreads > 1) {
    size_t total = 0;
    for (int t = 0; t < nthreads; ++t) total += thread_out_[t].size();
    out.reserve(total);
    for (int t = 0; t < nthreads; ++t) out.insert(out.end(), thread_out_[t].begin(), thread_out_[t].end());
  }
  stats_.distance_checks = checks;
}

template <int D>
void MicrocellSearch<D>::emit(int p, int q, const IVec<D>& cell_shift, const Vec<D>& l, double r2,
                              std::vector<Pair<D>>& out) const {
  // Shift relative to the caller's (possibly unwrapped) positions: x_w = x + H^T wraps.
  const IVec<D> shift = cell_shift + wraps_[q] - wraps_[p];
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
