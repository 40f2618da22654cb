#include "granular/transport/rdf.hpp"

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <string>

namespace granular::transport {
namespace {

std::string num(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

// Checks shared by both paths; fills everything but the counts.
template <int D>
PairHistogram prepare(const Box<D>& box, std::size_t n, std::span<const double> radius, double rmax, int bins) {
  if (radius.size() != n) throw std::invalid_argument("rdf: positions and radii differ in number");
  if (n < 2) throw std::invalid_argument("rdf: need at least two particles");
  if (!(rmax > 0.0) || !std::isfinite(rmax))
    throw std::invalid_argument("rdf: --rmax must be positive, got " + num(rmax));
  if (bins < 1) throw std::invalid_argument("rdf: --bins must be at least 1, got " + std::to_string(bins));
  PairHistogram h;
  double sum = 0.0, lo = radius[0], hi = radius[0];
  for (double r : radius) {
    if (!(r > 0.0) || !std::isfinite(r)) throw std::invalid_argument("rdf: radius " + num(r) + " is not positive");
    sum += r;
    lo = std::min(lo, r);
    hi = std::max(hi, r);
  }
  h.mean_diameter = 2.0 * sum / static_cast<double>(n);
  h.polydisperse = hi - lo > 1e-9 * hi;
  h.volume = box.volume();
  h.particles = static_cast<int>(n);
  h.bin_width = rmax / bins;
  h.counts.assign(bins, 0.0);
  const double limit = max_rdf_range<D>(box, radius);
  if (!(rmax < limit))
    throw RangeError("--rmax " + num(rmax) + " mean diameters exceeds the minimum-image limit " + num(limit) +
                     " of this cell (half its smallest nearest-plane distance)");
  return h;
}

}  // namespace

template <int D>
double max_rdf_range(const Box<D>& box, std::span<const double> radius) {
  double sum = 0.0;
  for (double r : radius) sum += r;
  const double dbar = 2.0 * sum / static_cast<double>(radius.size());
  return 0.5 * box.nearest_plane_distances().minCoeff() / dbar;
}

template <int D>
double shell_volume(double r0, double r1) {
  if constexpr (D == 2) return M_PI * (r1 * r1 - r0 * r0);
  else return 4.0 / 3.0 * M_PI * (r1 * r1 * r1 - r0 * r0 * r0);
}

// Streaming cell list in fractional coordinates. With n_k = floor(m * plane_distance_k / rabs)
// cells along cell vector k, a cell is at least rabs / m wide across its faces, and two centres
// closer than rabs differ in fractional coordinate k by at most rabs / plane_distance_k, so by at
// most m cells: the stencil is +-m cells along each axis (deduplicated modulo n_k), for any cell
// shape. Since rabs < plane_distance / 2, the pair's true image has |ds_k| < 1/2 on every axis
// and is found by rounding the fractional difference; every other image is farther than rabs.
template <int D>
PairHistogram pair_histogram(const Box<D>& box, std::span<const Vec<D>> x, std::span<const double> radius, double rmax,
                             int bins) {
  PairHistogram h = prepare<D>(box, x.size(), radius, rmax, bins);
  const std::size_t n = x.size();
  for (std::size_t p = 0; p < n; ++p)
    if (!x[p].allFinite())
      throw std::invalid_argument("rdf: position of particle " + std::to_string(p) + " is not finite");
  const double rabs = rmax * h.mean_diameter, r2max = rabs * rabs;
  const double inv_bin = 1.0 / (h.bin_width * h.mean_diameter);
  constexpr int m = 2;  // half-width cells: 5^D stencil of smaller cells, fewer distance checks
  const Vec<D> pd = box.nearest_plane_distances();
  std::array<int, D> nc{};
  double total = 1.0;
  for (int k = 0; k < D; ++k) {
    nc[k] = std::max(1, static_cast<int>(std::floor(m * pd[k] / rabs)));
    total *= nc[k];
  }
  // Never more cells than a few per particle (memory), keeping every cell >= rabs / m wide.
  while (total > 4.0 * static_cast<double>(n) + 64) {
    total = 1.0;
    for (int k = 0; k < D; ++k) {
      nc[k] = std::max(1, nc[k] * 3 / 4);
      total *= nc[k];
    }
  }
  const int ncells = static_cast<int>(total);

  // Fractional coordinates in [0,1) and cell of each particle; counting sort by cell.
  std::vector<Vec<D>> s(n);
  std::vector<int> cell(n), start(ncells + 1, 0);
  for (std::size_t p = 0; p < n; ++p) {
    Vec<D> f = box.to_fractional(x[p]);
    int id = 0, stride = 1;
    for (int k = 0; k < D; ++k) {
      f[k] -= std::floor(f[k]);
      if (f[k] >= 1.0) f[k] = 0.0;
      const int ck = std::min(nc[k] - 1, static_cast<int>(f[k] * nc[k]));
      id += ck * stride;
      stride *= nc[k];
    }
    s[p] = f;
    cell[p] = id;
    ++start[id + 1];
  }
  for (int c = 0; c < ncells; ++c) start[c + 1] += start[c];
  std::vector<Vec<D>> sorted(n);
  {
    std::vector<int> fill(start.begin(), start.end() - 1);
    for (std::size_t p = 0; p < n; ++p) sorted[fill[cell[p]]++] = s[p];
  }

  // Per-axis distinct offsets modulo n_k.
  std::array<std::vector<int>, D> offs;
  for (int k = 0; k < D; ++k) {
    for (int o = -m; o <= m; ++o) {
      const int v = ((o % nc[k]) + nc[k]) % nc[k];
      if (std::find(offs[k].begin(), offs[k].end(), v) == offs[k].end()) offs[k].push_back(v);
    }
  }
  const Mat<D> HT = box.edges().transpose();

  std::vector<std::int64_t> total_counts(bins, 0);
#pragma omp parallel
  {
    std::vector<std::int64_t> local(bins, 0);
    auto count_pair = [&](const Vec<D>& a, const Vec<D>& b) {
      Vec<D> ds = b - a;
      for (int k = 0; k < D; ++k) ds[k] -= static_cast<double>(ds[k] > 0.5) - static_cast<double>(ds[k] < -0.5);
      const Vec<D> dx = HT * ds;
      const double r2 = dx.squaredNorm();
      if (r2 < r2max) {
        const int bin = std::min(bins - 1, static_cast<int>(std::sqrt(r2) * inv_bin));
        ++local[bin];
      }
    };
#pragma omp for schedule(dynamic, 64)
    for (int a = 0; a < ncells; ++a) {
      std::array<int, D> ca{};
      {
        int rest = a;
        for (int k = 0; k < D; ++k) {
          ca[k] = rest % nc[k];
          rest /= nc[k];
        }
      }
      std::array<std::size_t, D> it{};
      while (true) {
        int b = 0, stride = 1;
        for (int k = 0; k < D; ++k) {
          b += ((ca[k] + offs[k][it[k]]) % nc[k]) * stride;
          stride *= nc[k];
        }
        if (b == a) {
          for (int p = start[a]; p < start[a + 1]; ++p)
            for (int q = p + 1; q < start[a + 1]; ++q) count_pair(sorted[p], sorted[q]);
        } else if (b > a) {  // each pair of distinct cells once
          for (int p = start[a]; p < start[a + 1]; ++p)
            for (int q = start[b]; q < start[b + 1]; ++q) count_pair(sorted[p], sorted[q]);
        }
        int k = 0;
        while (k < D && ++it[k] == offs[k].size()) it[k++] = 0;
        if (k == D) break;
      }
    }
#pragma omp critical
    for (int b = 0; b < bins; ++b) total_counts[b] += local[b];
  }
  for (int b = 0; b < bins; ++b) h.counts[b] = static_cast<double>(total_counts[b]);
  return h;
}

template <int D>
PairHistogram pair_histogram(NeighborSearch<D>& search, const Box<D>& box, std::span<const Vec<D>> x,
                             std::span<const double> radius, double rmax, int bins) {
  PairHistogram h = prepare<D>(box, x.size(), radius, rmax, bins);
  const double rabs = rmax * h.mean_diameter;
  std::vector<Pair<D>> pairs;
  // Cutoff R_i + R_j + skin >= rabs for every pair; pairs beyond rabs are dropped below, and
  // within rabs < plane distance / 2 each pair has a single image, so nothing is counted twice.
  search.find(box, x, radius, rabs, pairs);
  for (const auto& p : pairs) {
    if (!(p.distance < rabs)) continue;
    const int bin = std::min(bins - 1, static_cast<int>(p.distance / (h.bin_width * h.mean_diameter)));
    h.counts[bin] += 1.0;
  }
  return h;
}

template <int D>
std::vector<double> normalise(const PairHistogram& h) {
  std::vector<double> g(h.counts.size());
  const double pairs = 0.5 * h.particles * (h.particles - 1.0);
  for (std::size_t b = 0; b < g.size(); ++b) {
    const double r0 = b * h.bin_width * h.mean_diameter, r1 = (b + 1) * h.bin_width * h.mean_diameter;
    g[b] = h.counts[b] / (pairs * shell_volume<D>(r0, r1) / h.volume);
  }
  return g;
}

RdfEnsemble::RdfEnsemble(double rmax, int bins, int dim) : rmax_(rmax), bins_(bins), dim_(dim) {
  if (!(rmax > 0.0)) throw std::invalid_argument("rdf: rmax must be positive");
  if (bins < 1) throw std::invalid_argument("rdf: bins must be at least 1");
  if (dim != 2 && dim != 3) throw std::invalid_argument("rdf: dimension must be 2 or 3");
  sum_.assign(bins, 0.0);
  sum2_.assign(bins, 0.0);
  counts_.assign(bins, 0.0);
}

void RdfEnsemble::add(const PairHistogram& h) {
  if (static_cast<int>(h.counts.size()) != bins_ || std::abs(h.bin_width * bins_ - rmax_) > 1e-12 * rmax_)
    throw std::invalid_argument("rdf: histogram does not match the ensemble's bins");
  const std::vector<double> g = dim_ == 2 ? normalise<2>(h) : normalise<3>(h);
  for (int b = 0; b < bins_; ++b) {
    sum_[b] += g[b];
    sum2_[b] += g[b] * g[b];
    counts_[b] += h.counts[b];
  }
  particles_ += h.particles;
  polydisperse_ = polydisperse_ || h.polydisperse;
  ++samples_;
}

std::vector<double> RdfEnsemble::r() const {
  std::vector<double> v(bins_);
  for (int b = 0; b < bins_; ++b) v[b] = (b + 0.5) * rmax_ / bins_;
  return v;
}
std::vector<double> RdfEnsemble::r_lower() const {
  std::vector<double> v(bins_);
  for (int b = 0; b < bins_; ++b) v[b] = b * rmax_ / bins_;
  return v;
}
std::vector<double> RdfEnsemble::r_upper() const {
  std::vector<double> v(bins_);
  for (int b = 0; b < bins_; ++b) v[b] = (b + 1) * rmax_ / bins_;
  return v;
}

std::vector<double> RdfEnsemble::g() const {
  std::vector<double> v(bins_, 0.0);
  if (samples_ == 0) return v;
  for (int b = 0; b < bins_; ++b) v[b] = sum_[b] / samples_;
  return v;
}

std::vector<double> RdfEnsemble::g_stderr() const {
  std::vector<double> v(bins_, 0.0);
  if (samples_ == 0) return v;
  for (int b = 0; b < bins_; ++b) {
    const double mean = sum_[b] / samples_;
    if (samples_ == 1) {
      v[b] = counts_[b] > 0 ? mean / std::sqrt(counts_[b]) : 0.0;
    } else {
      const double var = std::max(0.0, (sum2_[b] - samples_ * mean * mean) / (samples_ - 1));
      v[b] = std::sqrt(var / samples_);
    }
  }
  return v;
}

std::vector<double> RdfEnsemble::coordination() const {
  std::vector<double> v(bins_, 0.0);
  double cum = 0.0;
  for (int b = 0; b < bins_; ++b) {
    cum += counts_[b];
    v[b] = particles_ > 0 ? 2.0 * cum / particles_ : 0.0;
  }
  return v;
}

template double max_rdf_range<2>(const Box<2>&, std::span<const double>);
template double max_rdf_range<3>(const Box<3>&, std::span<const double>);
template double shell_volume<2>(double, double);
template double shell_volume<3>(double, double);
template PairHistogram pair_histogram<2>(const Box<2>&, std::span<const Vec<2>>, std::span<const double>, double, int);
template PairHistogram pair_histogram<3>(const Box<3>&, std::span<const Vec<3>>, std::span<const double>, double, int);
template PairHistogram pair_histogram<2>(NeighborSearch<2>&, const Box<2>&, std::span<const Vec<2>>,
                                         std::span<const double>, double, int);
template PairHistogram pair_histogram<3>(NeighborSearch<3>&, const Box<3>&, std::span<const Vec<3>>,
                                         std::span<const double>, double, int);
template std::vector<double> normalise<2>(const PairHistogram&);
template std::vector<double> normalise<3>(const PairHistogram&);

}  // namespace granular::transport
