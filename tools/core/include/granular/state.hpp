#pragma once
// The in-memory state of a granular assembly: what every tool reads, advances and writes.
//
// Conventions:
//  - Nondimensional units: lengths in particle radii (monodisperse R = 1), forces in units of
//    k_n R (k_n = 1), so pressure is p R / k_n.
//  - Stress is COMPRESSION POSITIVE: sigma = (1/V) sum_c f_c (x) l_c, with f_c the force that i
//    exerts on j and l_c the branch vector from i to j; a repulsive contact gives positive p.
//  - Rotation: accumulated rotation increments, 1 component (about z) in 2D, 3 in 3D. Spheres
//    need no orientation for their physics; it is carried for output and tangential kinematics.
//  - A contact (i, j, shift) has branch vector l = x_j + H^T shift - x_i, normal n = l/|l| from i
//    to j. It stores the tangential force history (force on j) and whether it slides.
#include <cstdint>
#include <string>
#include <variant>
#include <vector>

#include "granular/box.hpp"

namespace granular {

/// Rotation vector type: scalar (as a 1-vector) in 2D, 3-vector in 3D.
template <int D>
using Rot = Eigen::Matrix<double, D == 2 ? 1 : 3, 1>;

/// Number of rotational degrees of freedom per particle.
template <int D>
inline constexpr int kRotDofs = D == 2 ? 1 : 3;

/// One persistent contact: identity and the history the tangential law needs.
template <int D>
struct Contact {
  int i = 0;
  int j = 0;
  IVec<D> shift = IVec<D>::Zero();
  double normal_force = 0.0;                 // f_n >= 0
  Vec<D> tangential_force = Vec<D>::Zero();  // force on j, in the tangent plane
  bool sliding = false;
};

/// A full state: cell, particles, contact history and the strain bookkeeping.
template <int D>
struct State {
  Box<D> box;
  std::vector<Vec<D>> position;  // Cartesian, wrapped into the primary cell
  std::vector<Rot<D>> rotation;  // accumulated rotations (zero when frictionless)
  std::vector<double> radius;
  std::vector<Contact<D>> contacts;  // empty for a loose state
  std::int64_t step = 0;             // increments done since the packing was made
  double time = 0.0;                 // accumulated control strain (H5MD "time")

  int size() const { return static_cast<int>(position.size()); }
  /// Solid fraction: particle volume / cell volume.
  double solid_fraction() const;
  /// Total particle volume (area in 2D).
  double particle_volume() const;
};

/// A state whose dimension is known only at run time (after reading a file).
using AnyState = std::variant<State<2>, State<3>>;

/// Volume of one particle of radius r (area in 2D).
template <int D>
inline double particle_volume(double r) {
  if constexpr (D == 2) return M_PI * r * r;
  else return 4.0 / 3.0 * M_PI * r * r * r;
}

template <int D>
double State<D>::particle_volume() const {
  double v = 0.0;
  for (double r : radius) v += granular::particle_volume<D>(r);
  return v;
}

template <int D>
double State<D>::solid_fraction() const {
  return particle_volume() / box.volume();
}

/// Call f.template operator()<D>(state) on whichever dimension the variant holds.
template <class F>
decltype(auto) visit_dim(AnyState& s, F&& f) {
  return std::visit([&](auto& st) -> decltype(auto) { return f(st); }, s);
}

}  // namespace granular
