#pragma once
// The elastic moduli as observables of a state or run file: what `compact --moduli` writes for its
// final state and `deform --moduli` at every snapshot. One row per trajectory frame, with that
// frame's step and time, so the series are as long as the trajectory (docs/file-format.md,
// "Elastic moduli"); every modulus in k_n / R, recorded as the parameter `moduli_unit`.
#include <cstdint>
#include <string>
#include <vector>

#include "granular/io.hpp"
#include "granular/mechanics/moduli.hpp"

namespace granular::moduli_series {

/// The unit of every modulus (the pressure's: radius ~ 1, k_n = 1 for the linear law).
inline constexpr const char* kUnit = "k_n/R";

/// The observables, in the documented order: stiffness_tensor and affine_stiffness_tensor
/// [D][D][D][D] (C_ijkl with minor and major symmetry, mechanics/moduli.hpp), bulk_modulus,
/// shear_modulus, affine_bulk_modulus, affine_shear_modulus, then what they were computed from and
/// how well: moduli_pressure, moduli_min_eigenvalue, moduli_asymmetry, moduli_force_residual,
/// moduli_excluded_force, moduli_solve_residual, moduli_particles, moduli_contacts.
const std::vector<std::string>& names();

/// One row of every moduli observable at (step, time), the frame the moduli describe. A row of the
/// same step as the last one replaces it (deform takes the snapshot it resumes from again). Sets
/// the parameter `moduli_unit`.
template <int D>
void add_row(io::FileModel& m, const mechanics::Moduli<D>& moduli, std::int64_t step, double time);

}  // namespace granular::moduli_series
