#include "granular/compact/moduli_series.hpp"

#include <algorithm>

namespace granular::moduli_series {

const std::vector<std::string>& names() {
  static const std::vector<std::string> list{
      "stiffness_tensor",    "affine_stiffness_tensor", "bulk_modulus",          "shear_modulus",
      "affine_bulk_modulus", "affine_shear_modulus",    "moduli_pressure",       "moduli_min_eigenvalue",
      "moduli_asymmetry",    "moduli_force_residual",   "moduli_excluded_force", "moduli_solve_residual",
      "moduli_particles",    "moduli_contacts"};
  return list;
}

template <int D>
void add_row(io::FileModel& m, const mechanics::Moduli<D>& mod, std::int64_t step, double time) {
  const std::vector<std::size_t> scalar{}, tensor(4, std::size_t(D));
  auto put = [&](const std::string& name, const std::vector<double>& row) {
    io::Series& s = m.observables[name];
    if (s.rows() == 0) s.shape = row.size() == 1 ? scalar : tensor;
    if (s.rows() > 0 && s.step.back() == step) {
      s.time.back() = time;
      std::copy(row.begin(), row.end(), s.value.end() - static_cast<std::ptrdiff_t>(row.size()));
    } else {
      s.append(step, time, row);
    }
  };
  const auto& n = names();
  put(n[0], {mod.stiffness_tensor.begin(), mod.stiffness_tensor.end()});
  put(n[1], {mod.affine_stiffness_tensor.begin(), mod.affine_stiffness_tensor.end()});
  put(n[2], {mod.bulk_modulus});
  put(n[3], {mod.shear_modulus});
  put(n[4], {mod.affine_bulk_modulus});
  put(n[5], {mod.affine_shear_modulus});
  put(n[6], {mod.pressure});
  put(n[7], {mod.min_eigenvalue});
  put(n[8], {mod.asymmetry});
  put(n[9], {mod.force_residual});
  put(n[10], {mod.excluded_force});
  put(n[11], {mod.solve_residual});
  put(n[12], {static_cast<double>(mod.particles_used)});
  put(n[13], {static_cast<double>(mod.contacts_used)});
  m.parameters["moduli_unit"] = kUnit;
}

template void add_row<2>(io::FileModel&, const mechanics::Moduli<2>&, std::int64_t, double);
template void add_row<3>(io::FileModel&, const mechanics::Moduli<3>&, std::int64_t, double);

}  // namespace granular::moduli_series
