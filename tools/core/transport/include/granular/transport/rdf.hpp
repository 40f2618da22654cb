#pragma once
// Radial distribution function g(r) of disks (2D) and spheres (3D) in a periodic cell of any
// shape, averaged over an ensemble of snapshots.
//
// Conventions:
//  - r is measured in units of the snapshot's mean diameter dbar = 2 <R>; bins are uniform on
//    [0, rmax). All particles are one species, also when polydisperse (the result says so).
//  - Minimum image only: rmax * dbar must be below half the smallest nearest-plane distance of
//    the cell, where every pair has at most one image within rmax; a larger rmax is refused
//    (RangeError) rather than extended with further images. This is the same guard as
//    MDAnalysis' InterRDF and freud, and keeps the cell-list kernel simple and exact.
//  - Normalisation per ideal-gas shell: g_b = n_b / (N (N-1) / 2 * v_b / V), with n_b the
//    number of unordered pairs in bin b and v_b the shell volume (area in 2D). With N(N-1)
//    (not N^2) a uniform random (Poisson) configuration has <g_b> = 1 exactly.
//  - Ensemble: g is averaged over snapshots with equal weight; the standard error per bin is
//    the sample standard deviation / sqrt(S) for S >= 2 snapshots, and the Poisson counting
//    estimate g_b / sqrt(n_b) for a single snapshot (0 where the bin is empty).
#include <span>
#include <stdexcept>
#include <vector>

#include "granular/box.hpp"
#include "granular/neighbors.hpp"

namespace granular::transport {

/// rmax beyond what the minimum image allows for a cell.
struct RangeError : std::invalid_argument {
  using std::invalid_argument::invalid_argument;
};

/// Pair counts of one snapshot.
struct PairHistogram {
  std::vector<double> counts;  // unordered pairs per bin
  double bin_width = 0.0;      // in mean diameters
  double mean_diameter = 0.0;  // dbar of this snapshot, in its length units
  double volume = 0.0;         // cell volume (area in 2D)
  int particles = 0;
  bool polydisperse = false;  // radii differ by more than 1e-9 relative
};

/// The largest rmax (in mean diameters) the minimum image allows for this cell and radii.
template <int D>
double max_rdf_range(const Box<D>& box, std::span<const double> radius);

/// Pair histogram by the streaming cell-list kernel: O(N) memory, no pair list. Throws
/// RangeError if rmax (mean diameters) is too large, std::invalid_argument on bad input.
template <int D>
PairHistogram pair_histogram(const Box<D>& box, std::span<const Vec<D>> x, std::span<const double> radius, double rmax,
                             int bins);

/// The same histogram from a NeighborSearch pair list (microcell or brute force): the reference
/// path for tests, O(pairs) memory.
template <int D>
PairHistogram pair_histogram(NeighborSearch<D>& search, const Box<D>& box, std::span<const Vec<D>> x,
                             std::span<const double> radius, double rmax, int bins);

/// g(r) of one snapshot from its histogram (ideal-gas shell normalisation).
template <int D>
std::vector<double> normalise(const PairHistogram& h);

/// Ideal-gas shell volume of bin [r0, r1) in absolute lengths, D-dimensional.
template <int D>
double shell_volume(double r0, double r1);

/// Ensemble of snapshots, accumulated one at a time.
class RdfEnsemble {
 public:
  /// rmax in mean diameters, bins > 0. Throws std::invalid_argument.
  RdfEnsemble(double rmax, int bins, int dim);
  /// Add one snapshot's histogram (same rmax and bins).
  void add(const PairHistogram& h);
  int snapshots() const { return samples_; }
  bool polydisperse() const { return polydisperse_; }
  /// Bin centres, lower and upper edges, in mean diameters.
  std::vector<double> r() const;
  std::vector<double> r_lower() const;
  std::vector<double> r_upper() const;
  /// Ensemble mean of g per bin.
  std::vector<double> g() const;
  /// Standard error of g per bin (see header for the single-snapshot rule).
  std::vector<double> g_stderr() const;
  /// Total pair counts per bin over all snapshots.
  const std::vector<double>& counts() const { return counts_; }
  /// Mean number of neighbours per particle with centre distance below r_upper (all snapshots).
  std::vector<double> coordination() const;

 private:
  double rmax_;
  int bins_, dim_;
  int samples_ = 0;
  bool polydisperse_ = false;
  std::vector<double> sum_, sum2_, counts_;
  double particles_ = 0.0;  // sum of N over snapshots, for coordination
};

extern template double max_rdf_range<2>(const Box<2>&, std::span<const double>);
extern template double max_rdf_range<3>(const Box<3>&, std::span<const double>);
extern template PairHistogram pair_histogram<2>(const Box<2>&, std::span<const Vec<2>>, std::span<const double>, double,
                                                int);
extern template PairHistogram pair_histogram<3>(const Box<3>&, std::span<const Vec<3>>, std::span<const double>, double,
                                                int);
extern template PairHistogram pair_histogram<2>(NeighborSearch<2>&, const Box<2>&, std::span<const Vec<2>>,
                                                std::span<const double>, double, int);
extern template PairHistogram pair_histogram<3>(NeighborSearch<3>&, const Box<3>&, std::span<const Vec<3>>,
                                                std::span<const double>, double, int);
extern template std::vector<double> normalise<2>(const PairHistogram&);
extern template std::vector<double> normalise<3>(const PairHistogram&);

}  // namespace granular::transport
