#pragma once
// One snapshot's conduction in physical units: contact resistances from a law (resistance.hpp),
// the Kirchhoff solve (conduction.hpp), and the conversion of the nondimensional geometry to SI.
//
// Units of the result:
//  - K (exact, mean-field) in S/m. 3D: V = V_nd R^3, l = l_nd R. 2D: the disks are cylinders of
//    length t = Material::slab_thickness_radii R, so V = A_nd R^2 t and K is a 3D conductivity.
//  - Reduced K = (1/V_nd) sum_c (g_c Rbar_c) l_nd (x) l_nd: lengths in radii, conductances in units
//    of 1/Rbar_c, where Rbar_c is the number average of the conducting contacts' resistances (the
//    paper's Fig. 22 normalisation); in 2D per area in radii^2 (no thickness). For a uniform R_c
//    it is a pure number of the geometry (simple cubic 1/2, see docs/transport.md).
//  - Fields for a mean field of 1 V/m along field_axis: potential in V, current in A.
#include <vector>

#include "granular/state.hpp"
#include "granular/transport/conduction.hpp"
#include "granular/transport/resistance.hpp"

namespace granular::transport {

/// Everything computed for one snapshot.
template <int D>
struct SnapshotConduction {
  Mat<D> exact = Mat<D>::Zero();               // K* in S/m
  Mat<D> mean_field = Mat<D>::Zero();          // K_MF = (1/V) sum g l (x) l, S/m
  Mat<D> mean_field_uniform = Mat<D>::Zero();  // eq. 17: (1/V) sum l (x) l / Rbar_c, S/m
  Mat<D> exact_reduced = Mat<D>::Zero();       // K* V_nd-reduced (see header), dimensionless
  Mat<D> mean_field_reduced = Mat<D>::Zero();  // K_MF reduced, dimensionless
  double mean_resistance_ohm = 0.0;            // Rbar_c over conducting contacts (0 if none)
  ConductionResult<D> network;                 // counts, solver report; fields in SI (V, A)
  std::vector<double> resistance_ohm;          // per contact (+inf for an open contact)
  std::vector<double> load_n;                  // per contact normal force in newtons
};

/// Resistances of every contact of `s` under `model` (ohm; +inf when open).
template <int D>
std::vector<double> contact_resistances(const State<D>& s, const ResistanceModel& model);

/// Conduction of one state. Throws OutOfRangeError (table law without extrapolation) or
/// std::invalid_argument (bad state).
template <int D>
SnapshotConduction<D> conduct_snapshot(const State<D>& s, const ResistanceModel& model,
                                       const ConductionOptions& options = {});

extern template std::vector<double> contact_resistances<2>(const State<2>&, const ResistanceModel&);
extern template std::vector<double> contact_resistances<3>(const State<3>&, const ResistanceModel&);
extern template SnapshotConduction<2> conduct_snapshot<2>(const State<2>&, const ResistanceModel&,
                                                          const ConductionOptions&);
extern template SnapshotConduction<3> conduct_snapshot<3>(const State<3>&, const ResistanceModel&,
                                                          const ConductionOptions&);

}  // namespace granular::transport
