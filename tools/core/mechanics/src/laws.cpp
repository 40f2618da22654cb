// Names, reference force and the strain-control presets.
#include <cmath>
#include <cstdlib>
#include <stdexcept>

#include "granular/mechanics/contact_law.hpp"
#include "granular/mechanics/quasistatic.hpp"
#include "granular/name_table.hpp"

namespace granular::mechanics {

std::string_view to_string(SolverKind s) { return name_in(kSolverNames, s); }
std::string_view to_string(LawKind s) { return name_in(kLawNames, s); }
std::optional<SolverKind> solver_from_string(std::string_view name) { return value_in(kSolverNames, name); }
std::optional<LawKind> law_from_string(std::string_view name) { return value_in(kLawNames, name); }
std::string_view to_string(Equilibrate e) { return name_in(kEquilibrateNames, e); }
std::optional<Equilibrate> equilibrate_from_string(std::string_view name) { return value_in(kEquilibrateNames, name); }

// Relaxation first with friction: measured on triaxial tests (mu = 0.5, increments 1e-4), 200
// spheres to 1 % strain in 8.2 s against more than 25 min with Newton first, and 1000 spheres
// converge every increment where Newton first stalls (docs/deform.md, "Relaxation first"); a
// frictional compaction of 48 spheres (mu 0.15) in 0.14 s against 10.5 s (docs/engine.md,
// "Compaction"). Without friction Newton converges in a few iterations and is kept (the paper's
// loop).
bool relaxes_first(Equilibrate e, double mu) {
  return e == Equilibrate::kRelaxation || (e == Equilibrate::kAuto && mu > 0.0);
}

double reference_force(const MechanicsOptions& o, int dim, double R) {
  if (o.reference_force) return *o.reference_force;
  if (!(o.reference_pressure.value_or(0.0) > 0.0)) return 1e-4;
  // Mean contact force of an isostatic packing (Z = 2d) at jamming (phi_J) carrying p:
  // p = N Z f (2R) / (2 d V)  =>  f = p v_p / (2 phi_J R).
  const double c = dim == 3 ? 2.0 * M_PI / (3.0 * 0.64) : M_PI / (2.0 * 0.84);
  return c * *o.reference_pressure * std::pow(R, dim - 1);
}

NormalLaw make_normal_law(const MechanicsOptions& o, int dim, double R) {
  if (!(o.touch_smoothing >= 0.0 && o.touch_smoothing <= 1e-2))
    throw std::invalid_argument("touch_smoothing must be in [0, 1e-2]");
  NormalLaw L;
  if (o.law == LawKind::kLinear) {
    L = NormalLaw::linear(1.0);
  } else {
    if (!(o.lambda >= 0.0 && o.lambda <= 1.0)) throw std::invalid_argument("power-law lambda must be in [0, 1]");
    if (!(o.floor_fraction > 0.0 && o.floor_fraction <= 1.0))
      throw std::invalid_argument("floor_fraction must be in (0, 1]");
    L = NormalLaw::power(o.lambda, reference_force(o, dim, R), o.floor_fraction);
  }
  // The zone ends where the force reaches touch_smoothing f_ref; for the power law it stays inside
  // the floor's linear part (f_floor >= 1e-2 f_ref would need touch_smoothing <= f_floor / f_ref).
  L.eps = o.touch_smoothing * reference_force(o, dim, R) / L.k0();
  if (o.law != LawKind::kLinear) L.eps = std::min(L.eps, 0.5 * L.delta0);
  return L;
}

template <int D>
StrainControl<D> StrainControl<D>::fixed() {
  return {};
}
template <int D>
StrainControl<D> StrainControl<D>::isotropic_pressure(double P) {
  StrainControl c;
  c.controlled.push_back({Mat<D>::Identity(), Mat<D>::Identity() / D, P});
  return c;
}
template <int D>
StrainControl<D> StrainControl<D>::triaxial(double d_axial, double P) {
  StrainControl c;
  c.imposed(D - 1, D - 1) = d_axial;
  for (int a = 0; a < D - 1; ++a) {
    Mat<D> m = Mat<D>::Zero();
    m(a, a) = 1.0;
    c.controlled.push_back({m, m, P});
  }
  return c;
}
template <int D>
StrainControl<D> StrainControl<D>::triaxial_mean_pressure(double d_axial, double P) {
  StrainControl c;
  c.imposed(D - 1, D - 1) = d_axial;
  Mat<D> m = Mat<D>::Identity();
  m(D - 1, D - 1) = 0.0;
  c.controlled.push_back({m, Mat<D>::Identity() / D, P});
  return c;
}
template <int D>
StrainControl<D> StrainControl<D>::simple_shear(double d_gamma, double P) {
  StrainControl c = isotropic_pressure(P);
  c.imposed(0, D - 1) = d_gamma;
  return c;
}

template struct StrainControl<2>;
template struct StrainControl<3>;

}  // namespace granular::mechanics
