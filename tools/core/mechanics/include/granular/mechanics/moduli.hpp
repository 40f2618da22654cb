#pragma once
// Elastic moduli of a balanced packing from the engine's stiffness matrix (docs/moduli.md).
//
// Modes and Voigt order. The strain modes are the cell's own: upper-triangular displacement
// gradients B_r = e_a e_b^T (a <= b), in the order 00, 11, 01 (2D) and 00, 11, 22, 01, 02, 12
// (3D); voigt_index() gives it. A strain sum_c e_c B_c moves the cell and every particle
// x -> (I + sum_c e_c B_c) x, rotations with the mean spin (as advance() imposes strain), and e_c
// of a shear mode is the engineering shear strain. The stress functional of mode r is
// sigma V : S_r with S_r = (B_r + B_r^T) / 2, i.e. V sigma_ab of the symmetric stress.
//
// Definition. With sigma compression positive (quasistatic.hpp), along the equilibrated path
//     d(sigma V : S_r) = -V sum_c relaxed_voigt(r, c) de_c        (first order, exact)
// and affine_voigt is the same with every particle carried affinely (no relaxation). Both are
// (1/V) [K_ee - K_ex^T K^+ K_xe] and K_ee / V from the engine's assembly (stiffness_assembly.hpp)
// over the cell's modes with targets 0, the geometric (pre-stress) terms of the contacts included:
// K over the particles' unknowns, K_xe the forces a mode makes, K_ex the stress a fluctuation
// makes. They are the engine's own tangent, so they predict what advance() does to first order.
// Pre-stress makes them slightly non-symmetric: frictionless, relaxed_voigt + prestress_voigt is
// the symmetric Hessian (1/V) d^2U / de_r de_c of the energy with the strain added to the
// positions, prestress_voigt(r, c) = sigma : (B_r B_c), so that relaxed_voigt - relaxed_voigt^T =
// -sigma : [B_r, B_c] (zero when sigma is isotropic).
//
// Tensors. stiffness_tensor is C_ijkl = M_{v(ij) v(kl)} of the symmetric part of relaxed_voigt
// (minor and major symmetry), stored row-major in i, j, k, l (tensor_index()); likewise the affine
// one. B = (1/d^2) sum C_iijj and G = (sum C_ijij - (1/d) sum C_iijj) / ((d - 1)(d + 2)) are the
// isotropic (Voigt-averaged) bulk and shear moduli of that tensor. Under isotropic compression
// -V dp/dV = B + p (the pre-stress term of the modes' definition).
//
// Units: k_n / R as everywhere (radii ~ 1, k_n = 1 for the linear law): moduli are in the units of
// the pressure, in 2D per unit length.
//
// Network. Rattlers and floating clusters (classify(), the one rattler rule of rattlers.hpp) are
// left out with their contacts: the moduli are those of the load-bearing network in the whole
// cell's volume. Frictionless: D translations per particle. Frictional (mu > 0): translations and
// rotations, every contact sticking with its tangential spring k_t = kt_ratio k_n, also the ones
// the state records as sliding (the moduli of the elastic network, what an infinitesimal probe
// sees when no contact slips). The stored tangential forces are kept as the pre-stress.
// The state must be balanced and its contacts current (advance, a relaxation, refresh_contacts):
// force_residual says how well it is. A rattler by the rule may still carry force (held by three
// nearly coplanar contacts and a fourth in the smoothed-touch zone, which the rule does not count):
// excluded_force says how much the network's balance lost with it.
//
// Zero modes. Each connected group of the network has D rigid translations, which K_xe and K_ex
// are orthogonal to: one particle of each group is pinned, which removes them exactly. Any other
// zero mode (a frictional sphere held by two contacts can roll) is handled by a diagonal shift of
// 1e-12 of K's mean diagonal and iterative refinement against the unshifted K; solve_residual
// reports how well the solves hold. One factorisation (CHOLMOD's LL^T, or LDL^T for an indefinite
// K; options.solver == kLdlt: Eigen's simplicial LDL^T; sparse LU when the tangential pre-stress
// makes K non-symmetric) and d(d+1)/2 solves. options.solver == kCg: block-Jacobi CG to a relative
// residual of 1e-12 (options.solver_tolerance) instead, for a symmetric K: far cheaper for sticking
// networks, which are well conditioned; near jamming frictionless it needs many iterations, and an
// indefinite K (a packing unstable somewhere) stops it (solve_residual then says so).
#include <array>
#include <string>

#include <Eigen/Core>

#include "granular/mechanics/quasistatic.hpp"

namespace granular::mechanics {

/// Number of Voigt components (cell strain modes): d(d+1)/2.
template <int D>
inline constexpr int kVoigt = D*(D + 1) / 2;

/// Voigt index of the component (i, j) (either order): 00, 11, (22), 01, (02, 12).
template <int D>
constexpr int voigt_index(int i, int j) {
  if (i > j) {
    const int t = i;
    i = j;
    j = t;
  }
  if (i == j) return i;
  if constexpr (D == 2) return 2;
  else return i == 0 ? 2 + j : 5;  // 01 -> 3, 02 -> 4, 12 -> 5
}

/// Row-major index of C_ijkl in a D^4 array.
template <int D>
constexpr int tensor_index(int i, int j, int k, int l) {
  return ((i * D + j) * D + k) * D + l;
}

/// The cell's strain mode r: the upper-triangular unit gradient e_a e_b^T of Voigt component r.
template <int D>
Mat<D> voigt_mode(int r);

template <int D>
struct Moduli {
  // Voigt matrices (kVoigt x kVoigt), rows the stress component, columns the strain mode.
  Eigen::MatrixXd relaxed_voigt, affine_voigt;
  Eigen::MatrixXd prestress_voigt;  // sigma : (B_r B_c); see the header comment
  std::array<double, D * D * D * D> stiffness_tensor{}, affine_stiffness_tensor{};
  double bulk_modulus = 0.0, shear_modulus = 0.0;  // B, G of stiffness_tensor
  double affine_bulk_modulus = 0.0, affine_shear_modulus = 0.0;
  double min_eigenvalue = 0.0;  // smallest eigenvalue of relaxed_voigt's symmetric part
  double asymmetry = 0.0;       // max |M - M^T| / max |M| of relaxed_voigt

  Mat<D> stress = Mat<D>::Zero();  // sigma of the network used (compression positive)
  double pressure = 0.0;
  double volume = 0.0;

  int particles_used = 0, rattlers_excluded = 0, floating_excluded = 0;
  int contacts_used = 0;        // active contacts of the network (force > 0)
  long unknowns = 0;            // rows of K (particles_used x unknowns per particle)
  int zero_modes_pinned = 0;    // D per connected group of the network
  double force_residual = 0.0;  // the state's balance: max |net force| (torque / R) / mean contact force
  double excluded_force = 0.0;  // largest normal force on a contact left out / mean contact force
  double solve_residual = 0.0;  // max over the modes of |K y - K_xe| / |K_xe| (unshifted K)
  double shift = 0.0;           // absolute diagonal shift of the factorised matrix
  bool symmetric = true;        // K symmetric (false: LU; the tangential pre-stress)
  std::string solver;           // the factorisation used
  double seconds = 0.0;         // factorisation + solves
  double total_seconds = 0.0;   // the whole call (classification, assembly, factorisation, solves)
};

/// The relaxed and affine elastic moduli of `state` (header comment; docs/moduli.md). Uses the
/// workspace's engine modules and leaves its neighbour list invalid (the next engine call rebuilds
/// it). Throws std::invalid_argument for a negative or NaN mu, std::runtime_error if the
/// factorisation fails.
template <int D>
Moduli<D> elastic_moduli(const State<D>& state, const MechanicsOptions& options, Workspace<D>& ws);

extern template Moduli<2> elastic_moduli(const State<2>&, const MechanicsOptions&, Workspace<2>&);
extern template Moduli<3> elastic_moduli(const State<3>&, const MechanicsOptions&, Workspace<3>&);

}  // namespace granular::mechanics
