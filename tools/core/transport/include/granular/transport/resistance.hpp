#pragma once
// Contact resistance laws (paper Sec. VI, eqs. 15-16, and Sec. VIII) and the scaling of the
// simulation's nondimensional forces to newtons.
//
// Conventions:
//  - Every law is a small value type with `resistance(load_N, radius_i_m, radius_j_m)` returning
//    the contact resistance in ohm. SI units throughout this header.
//  - An open contact (load <= 0 for a load-dependent law) has infinite resistance: it carries no
//    current and does not count as conducting. The constant law conducts at any load, so that a
//    purely geometric contact list (no forces) can be studied.
//  - A particle-bulk resistance may be put in series: the total resistance of contact c between
//    particles i and j is R_c(f) + R_b(i) + R_b(j), where R_b is the centre-to-surface resistance
//    of one particle, given for a particle of the reference radius and scaled as 1/R for others
//    (a conductor's spreading resistance scales as 1/(k R)).
#include <cmath>
#include <istream>
#include <limits>
#include <stdexcept>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

namespace granular::transport {

/// A load-resistance table that cannot be used (unreadable, non-monotonic, non-positive).
struct TableError : std::runtime_error {
  using std::runtime_error::runtime_error;
};
/// A contact load outside a table's range while extrapolation was not allowed.
struct OutOfRangeError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// Physical properties and the force/length scaling, with the paper's steel balls (Table I) as
/// defaults. This struct is the ONE place these values live; tools and docs refer to it.
///
/// Table I as printed, and what we read it as:
///  - diameter 2.78 mm (+-0.00064 mm) -> radius_m = 1.39e-3 m;
///  - "Elastic modulus (MPa) 1.999e4" -> 1.999e10 Pa as printed. Doubtful: bearing steel is
///    ~2e11 Pa; 1.999e4 is the usual value in kgf/mm^2 (= 1.96e11 Pa). Kept as printed.
///  - "Electrical conductivity (ohm.m^-1) 166.7" -> 166.7 S/m as printed. Doubtful both in unit
///    (ohm.m^-1 is no conductivity unit) and size (steel is ~1e6-1e7 S/m). Kept as printed.
///  - Poisson's ratio 0.29. (Density "0.007667" and friction 0.15 are not used here.)
/// The physical confining pressure is NOT printed in the paper: pressure_pa = 1e5 Pa (about one
/// atmosphere, typical of a membrane/vacuum-confined triaxial test) is our assumption. It is
/// roughly self-consistent: with it, the linear contact stiffness implied by p R / k_n = 4e-5 is
/// ~3.5e6 N/m, close to the Hertz stiffness of 200 GPa steel balls at the mean contact load.
struct Material {
  double radius_m = 1.39e-3;             // physical radius of a particle of nondimensional radius 1
  double pressure_pa = 1.0e5;            // physical confining pressure (assumed, see above)
  double youngs_modulus_pa = 1.999e10;   // E, Table I as printed
  double poisson = 0.29;                 // nu, Table I
  double particle_conductivity = 166.7;  // k_p in S/m, Table I as printed
  double slab_thickness_radii = 1.0;     // 2D only: disks are read as cylinders this long (in radii)
};

/// Nondimensional -> SI scaling (Sec. VIII: "a scaling based on the particle radius and ambient
/// confining pressure"). The simulation measures lengths in radii and forces in k_n R, so its
/// pressure is p_nd = p R / k_n (3D). Equating the physical confining pressure with the
/// simulation's gives the force unit F0 = k_n R = p_phys R^2 / p_nd, hence
///     f_phys = f_nd * p_phys * R^2 / p_nd.
/// In 2D the nondimensional "pressure" is a force per length; reading the disks as cylinders of
/// length t (slab_thickness_radii * R) under the 3D pressure p_phys gives F0 = p_phys R t / p_nd,
/// the same formula when t = R.
struct ForceScale {
  double force_unit_n = 1.0;   // F0: newtons per nondimensional force
  double length_unit_m = 1.0;  // R: metres per nondimensional length
  double depth_m = 1.0;        // 2D: cylinder length t in metres (unused in 3D)

  /// The scaling for a D-dimensional run whose controlled nondimensional pressure is p_nd.
  static ForceScale from(const Material& m, double nondim_pressure, int dim);
  /// Newtons for a nondimensional force.
  double newtons(double f_nd) const { return f_nd * force_unit_n; }
};

/// Constant contact resistance R_c (the paper's eq. 17 case). The reference law: the others
/// follow its layout.
struct ConstantLaw {
  double resistance_ohm = 1.0;  // R_c > 0
  /// R_c, whatever the load (a listed contact conducts even at zero force).
  double resistance(double /*load_n*/, double /*ri_m*/, double /*rj_m*/) const { return resistance_ohm; }
};

/// Hertz contact of two elastic spheres of the same material, eqs. 15-16 generalised to unequal
/// radii. Hertz theory for spheres of radii R_i, R_j gives the contact radius
///     a = [3 f R* / (4 E*)]^(1/3),  R* = R_i R_j / (R_i + R_j),  1/E* = 2 (1 - nu^2) / E;
/// for equal radii R* = R/2 and E* = E / (2(1-nu^2)), so 3 f R* / (4 E*) = 3 (1-nu^2) f R / (4 E):
/// exactly the paper's eq. 15. The constriction (Holm) resistance of a circular spot of radius
/// a << R between two bodies of conductivity k_p is 1/(4 a k_p) per side, R_c = 1/(2 a k_p) (eq. 16).
struct HertzLaw {
  double youngs_modulus_pa = Material{}.youngs_modulus_pa;
  double poisson = Material{}.poisson;
  double particle_conductivity = Material{}.particle_conductivity;  // k_p in S/m

  /// Hertz contact radius a in metres (0 for load <= 0).
  double contact_radius(double load_n, double ri_m, double rj_m) const;
  /// R_c = 1 / (2 a k_p) in ohm; +infinity for an open contact.
  double resistance(double load_n, double ri_m, double rj_m) const;
};

/// A measured load-resistance relation (paper Fig. 11): rows (load in N, resistance in ohm),
/// interpolated linearly in log(load)-log(resistance). Loads must be strictly increasing and
/// positive, resistances positive and non-increasing with load. A load outside the table is an
/// OutOfRangeError unless `extrapolate`, which extends the end segments' power laws.
struct TableLaw {
  std::vector<double> load_n;
  std::vector<double> resistance_ohm;
  bool extrapolate = false;

  /// Parse CSV text: two columns (load N, resistance ohm); a header line of non-numbers, blank
  /// lines and lines starting with '#' are skipped. `name` labels errors. Throws TableError.
  static TableLaw parse_csv(std::istream& in, const std::string& name);
  /// Check the rows (at least two, positive, monotonic). Throws TableError naming `name`.
  void validate(const std::string& name) const;
  /// Interpolated resistance in ohm; +infinity for load <= 0. Throws OutOfRangeError.
  double resistance(double load_n, double ri_m, double rj_m) const;
};

/// Which law, as a closed set.
using ResistanceLaw = std::variant<ConstantLaw, HertzLaw, TableLaw>;

/// The law names shared by parser, help and the file attribute.
enum class LawKind { kConstant, kHertz, kTable };
/// Name of a law kind ("constant", "hertz", "table").
std::string_view law_name(LawKind k);
/// Kind of a law value.
LawKind law_kind(const ResistanceLaw& law);

/// Everything that turns one contact's nondimensional load and radii into a resistance in ohm.
struct ResistanceModel {
  ResistanceLaw law = ConstantLaw{};
  ForceScale scale;                  // nondimensional -> SI
  double bulk_resistance_ohm = 0.0;  // centre-to-surface resistance of a reference particle (radius 1)

  /// Total resistance (ohm) of a contact with nondimensional load f_nd and radii ri, rj (in radii).
  double resistance(double f_nd, double ri, double rj) const;
};

}  // namespace granular::transport
