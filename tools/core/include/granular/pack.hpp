#pragma once
// Random loose packings (paper Sec. IV.B): microcells visited in riffle-shuffled order, one
// particle placed at a random point of each chosen microcell, with successive trials to avoid
// overlaps. The microcell side is d_min / sqrt(D) (largest diagonal = smallest diameter), so a
// microcell holds at most one centre and its occupancy is a single index.
#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "granular/state.hpp"

namespace granular {

/// A size class of `--radii R:N,...`.
struct RadiusClass {
  double radius = 1.0;
  int count = 0;
};

/// Parse "0.8:27,1:14,1.25:7". Throws std::invalid_argument naming the bad part.
std::vector<RadiusClass> parse_radii(const std::string& text);

/// Options of `pack` (defaults in one place).
struct PackOptions {
  int dim = 3;
  int n = 0;                       // total particles; must match the radii counts if both given
  double phi = 0.0;                // target solid fraction
  std::vector<RadiusClass> radii;  // empty: monodisperse R = 1
  std::uint64_t seed = 1;
  int shuffles = 7;          // riffle shuffles of the microcell sequence (the paper's seven)
  int trials_per_cell = 20;  // random points tried in one microcell before moving on
  /// Checked once, with an error that names the option and the bad value.
  void validate() const;
  /// The radius of every particle, largest first (random sequential addition fills best that way).
  std::vector<double> expanded_radii() const;
};

/// What the placement did, for the file's observables and the log.
struct PackReport {
  long long microcells = 0;
  long long microcells_visited = 0;
  long long trials = 0;
};

/// Place `radii` in `box` (any shape). Throws cli-independent std::runtime_error subclasses:
/// PackingFailed when the microcell sequence runs out (random sequential addition limit).
struct PackingFailed : std::runtime_error {
  using std::runtime_error::runtime_error;
};
template <int D>
State<D> pack_into(const Box<D>& box, const std::vector<double>& radii, std::mt19937_64& rng, int shuffles,
                   int trials_per_cell, PackReport* report = nullptr);

/// A cubic (square) cell sized for options.phi, filled by pack_into.
template <int D>
State<D> pack(const PackOptions& options, std::mt19937_64& rng, PackReport* report = nullptr);

/// The generator state as text, so a run can record and resume it.
std::string rng_state_string(const std::mt19937_64& rng);

}  // namespace granular
