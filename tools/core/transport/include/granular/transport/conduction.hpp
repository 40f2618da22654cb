#pragma once
// Effective conductivity of a periodic resistor network of particles (paper Sec. VI, eqs. 8-14,
// 17; docs/transport.md, "Formulation").
//
// Formulation (the sign conventions used everywhere in transport):
//  - A mean field G = -<grad phi> drives the current. Particle potentials are
//    phi_i = -G . x_i + phi'_i with phi' periodic (the same for every image of a particle).
//  - Contact c joins i to the image of j at x_j + H^T shift; its branch vector is
//    l_c = x_j + H^T shift - x_i and the current from i to j is Q_c = g_c (phi_i - phi_j(image))
//    = g_c (G . l_c + phi'_i - phi'_j).
//  - Kirchhoff: the net current out of every particle is zero. This fixes phi' up to one constant
//    per connected component (one node grounded per component).
//  - Mean current <J> = (1/V) sum_c Q_c l_c = K* G (eq. 13 with x_c the contact points; with the
//    branch vector it is exactly symmetric and obeys the variational bound below). Unit G along
//    each axis gives K* column by column.
//  - Mean field (Batchelor & O'Brien): phi' = 0, K_MF = (1/V) sum_c g_c l_c (x) l_c. Thomson's
//    principle (K* minimises the dissipation over periodic phi') gives K_MF - K* >= 0 (Loewner).
//  - Spanning: walking a connected component's spanning tree assigns every particle an integer
//    image w_i (unwrapped position x_i + H^T w_i); every other contact closes a cycle whose
//    winding is w_i + shift - w_j. The rank of the windings of a component is the number of
//    independent cell directions it wraps around. A component of rank 0 (finite cluster,
//    isolated particle) carries no current and is not solved: its potentials are set so that its
//    currents are exactly zero (the cluster equipotential at its root's mean-field potential).
//  - Units: whatever the caller uses (conductances in S and lengths in m give K in S/m). In 2D,
//    V is the cell area, so K is a sheet conductance unless the caller divides by a thickness.
#include <span>
#include <string_view>
#include <vector>

#include "granular/box.hpp"
#include "granular/state.hpp"

namespace granular::transport {

/// Linear solver for the grounded Laplacian.
enum class Solver {
  kAuto,  // sparse LDL^T below ConductionOptions::ldlt_max_unknowns unknowns, CG above
  kLdlt,  // Eigen SimplicialLDLT (exact, direct)
  kCg,    // Jacobi-preconditioned conjugate gradients, all D right-hand sides in one pass
};
/// Name of a solver ("auto", "ldlt", "cg").
std::string_view solver_name(Solver s);

/// How to solve; defaults in one place.
struct ConductionOptions {
  Solver solver = Solver::kAuto;
  int ldlt_max_unknowns = 20000;  // kAuto switches to CG above this
  double cg_tolerance = 1e-10;    // relative residual |r| / |b| of each CG solve
  int cg_max_iterations = 0;      // 0 = 10 * unknowns + 100
  int field_axis = -1;            // axis of the unit gradient whose fields are returned (-1: last)
  bool fields = true;             // return per-particle potential and per-contact current
};

/// Result of one network, in the caller's units.
template <int D>
struct ConductionResult {
  Mat<D> exact = Mat<D>::Zero();       // K*, column k = <J> for a unit G along axis k
  Mat<D> mean_field = Mat<D>::Zero();  // K_MF = (1/V) sum_c g_c l_c (x) l_c
  int conducting_contacts = 0;         // contacts with g > 0 (self-contacts with a particle's own image included)
  int components = 0;                  // connected components of the conducting graph (isolated particles count)
  int spanning_rank = 0;               // largest winding rank of any component (0: nothing wraps the cell)
  int spanning_particles = 0;          // particles in components of winding rank >= 1
  int spanning_contacts = 0;           // conducting contacts inside those components
  int floating_particles = 0;          // particles in components of rank 0 (finite clusters and isolated)
  int unknowns = 0;                    // size of the grounded system solved
  Solver solver_used = Solver::kLdlt;
  int iterations = 0;               // CG iterations (largest over the D solves); 0 for LDL^T
  bool converged = true;            // false if CG stopped at its iteration limit
  double kirchhoff_residual = 0;    // max over particles and axes of |net current| / largest contact current
  std::vector<double> potential;    // phi_i for the unit G along field_axis (empty unless fields)
  std::vector<double> current;      // Q_c for that G, from i to j (0 for open contacts)
  std::vector<int> component;       // component id of each particle
  std::vector<int> component_rank;  // winding rank of each component
};

/// Solve Kirchhoff on the contact network for unit mean fields along every axis. `conductance`
/// holds g_c >= 0 per contact (0 = open). Positions in any image; contacts use (i, j, shift) only.
/// Throws std::invalid_argument on mismatched sizes, bad indices or non-finite conductances.
template <int D>
ConductionResult<D> solve_conduction(const Box<D>& box, std::span<const Vec<D>> position,
                                     std::span<const Contact<D>> contacts, std::span<const double> conductance,
                                     const ConductionOptions& options = {});

extern template ConductionResult<2> solve_conduction<2>(const Box<2>&, std::span<const Vec<2>>,
                                                        std::span<const Contact<2>>, std::span<const double>,
                                                        const ConductionOptions&);
extern template ConductionResult<3> solve_conduction<3>(const Box<3>&, std::span<const Vec<3>>,
                                                        std::span<const Contact<3>>, std::span<const double>,
                                                        const ConductionOptions&);

}  // namespace granular::transport
