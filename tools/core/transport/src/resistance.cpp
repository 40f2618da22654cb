#include "granular/transport/resistance.hpp"

#include <algorithm>
#include <cstdio>
#include <sstream>

namespace granular::transport {
namespace {

std::string num(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

// Parse one CSV field as a double; false if it is not entirely a number.
bool parse_double(std::string s, double& out) {
  const auto b = s.find_first_not_of(" \t\r");
  const auto e = s.find_last_not_of(" \t\r");
  if (b == std::string::npos) return false;
  s = s.substr(b, e - b + 1);
  try {
    std::size_t used = 0;
    out = std::stod(s, &used);
    return used == s.size();
  } catch (const std::exception&) {
    return false;
  }
}

}  // namespace

ForceScale ForceScale::from(const Material& m, double nondim_pressure, int dim) {
  if (!(nondim_pressure > 0.0) || !std::isfinite(nondim_pressure))
    throw std::invalid_argument("nondimensional pressure must be positive, got " + num(nondim_pressure));
  if (!(m.radius_m > 0.0)) throw std::invalid_argument("radius must be positive, got " + num(m.radius_m));
  if (!(m.pressure_pa > 0.0)) throw std::invalid_argument("pressure must be positive, got " + num(m.pressure_pa));
  if (!(m.slab_thickness_radii > 0.0))
    throw std::invalid_argument("slab thickness must be positive, got " + num(m.slab_thickness_radii));
  ForceScale s;
  s.length_unit_m = m.radius_m;
  s.depth_m = dim == 2 ? m.slab_thickness_radii * m.radius_m : 1.0;
  // 3D: F0 = p R^2 / p_nd. 2D: F0 = p R t / p_nd (cylinders of length t).
  s.force_unit_n = m.pressure_pa * m.radius_m * (dim == 2 ? s.depth_m : m.radius_m) / nondim_pressure;
  return s;
}

double HertzLaw::contact_radius(double load_n, double ri_m, double rj_m) const {
  if (!(load_n > 0.0)) return 0.0;
  const double r_star = ri_m * rj_m / (ri_m + rj_m);
  const double e_star = youngs_modulus_pa / (2.0 * (1.0 - poisson * poisson));
  return std::cbrt(3.0 * load_n * r_star / (4.0 * e_star));
}

double HertzLaw::resistance(double load_n, double ri_m, double rj_m) const {
  const double a = contact_radius(load_n, ri_m, rj_m);
  if (!(a > 0.0)) return std::numeric_limits<double>::infinity();
  return 1.0 / (2.0 * a * particle_conductivity);
}

TableLaw TableLaw::parse_csv(std::istream& in, const std::string& name) {
  TableLaw t;
  std::string line;
  int lineno = 0;
  bool header_allowed = true;
  while (std::getline(in, line)) {
    ++lineno;
    const auto b = line.find_first_not_of(" \t\r");
    if (b == std::string::npos || line[b] == '#') continue;
    std::vector<std::string> fields;
    std::stringstream ss(line);
    std::string f;
    while (std::getline(ss, f, ',')) fields.push_back(f);
    double load = 0, res = 0;
    const bool ok = fields.size() >= 2 && parse_double(fields[0], load) && parse_double(fields[1], res);
    if (!ok) {
      if (header_allowed) {  // the first non-comment line may be a header such as "load_N,resistance_ohm"
        header_allowed = false;
        continue;
      }
      throw TableError(name + ":" + std::to_string(lineno) + ": expected two numbers 'load_N,resistance_ohm'");
    }
    if (fields.size() > 2) {
      double extra = 0;
      for (std::size_t k = 2; k < fields.size(); ++k)
        if (fields[k].find_first_not_of(" \t\r") != std::string::npos && parse_double(fields[k], extra))
          throw TableError(name + ":" + std::to_string(lineno) + ": more than two numeric columns");
    }
    header_allowed = false;
    t.load_n.push_back(load);
    t.resistance_ohm.push_back(res);
  }
  t.validate(name);
  return t;
}

void TableLaw::validate(const std::string& name) const {
  if (load_n.size() != resistance_ohm.size()) throw TableError(name + ": load and resistance columns differ in length");
  if (load_n.size() < 2) throw TableError(name + ": a load-resistance table needs at least two rows");
  for (std::size_t k = 0; k < load_n.size(); ++k) {
    if (!(load_n[k] > 0.0) || !std::isfinite(load_n[k]))
      throw TableError(name + ": row " + std::to_string(k + 1) + ": load " + num(load_n[k]) + " N is not positive");
    if (!(resistance_ohm[k] > 0.0) || !std::isfinite(resistance_ohm[k]))
      throw TableError(name + ": row " + std::to_string(k + 1) + ": resistance " + num(resistance_ohm[k]) +
                       " ohm is not positive");
    if (k > 0 && !(load_n[k] > load_n[k - 1]))
      throw TableError(name + ": row " + std::to_string(k + 1) + ": loads must be strictly increasing (" +
                       num(load_n[k - 1]) + " then " + num(load_n[k]) + ")");
    if (k > 0 && resistance_ohm[k] > resistance_ohm[k - 1])
      throw TableError(name + ": row " + std::to_string(k + 1) + ": resistance must not increase with load (" +
                       num(resistance_ohm[k - 1]) + " then " + num(resistance_ohm[k]) + " ohm)");
  }
}

double TableLaw::resistance(double load_n_, double, double) const {
  if (!(load_n_ > 0.0)) return std::numeric_limits<double>::infinity();
  const std::size_t n = load_n.size();
  if (!extrapolate && (load_n_ < load_n.front() || load_n_ > load_n.back()))
    throw OutOfRangeError("contact load " + num(load_n_) + " N is outside the table range [" + num(load_n.front()) +
                          ", " + num(load_n.back()) + "] N (use --extrapolate to extend it log-log)");
  // Segment k covers [load_k, load_k+1]; outside the range the end segments are extended.
  std::size_t k = std::upper_bound(load_n.begin(), load_n.end(), load_n_) - load_n.begin();
  k = std::clamp<std::size_t>(k, 1, n - 1) - 1;
  const double x0 = std::log(load_n[k]), x1 = std::log(load_n[k + 1]);
  const double y0 = std::log(resistance_ohm[k]), y1 = std::log(resistance_ohm[k + 1]);
  const double t = (std::log(load_n_) - x0) / (x1 - x0);
  return std::exp(y0 + t * (y1 - y0));
}

std::string_view law_name(LawKind k) {
  switch (k) {
    case LawKind::kConstant:
      return "constant";
    case LawKind::kHertz:
      return "hertz";
    case LawKind::kTable:
      return "table";
  }
  return "?";
}

LawKind law_kind(const ResistanceLaw& law) { return static_cast<LawKind>(law.index()); }

double ResistanceModel::resistance(double f_nd, double ri, double rj) const {
  const double ri_m = ri * scale.length_unit_m, rj_m = rj * scale.length_unit_m;
  const double load = scale.newtons(f_nd);
  const double rc = std::visit([&](const auto& l) { return l.resistance(load, ri_m, rj_m); }, law);
  if (bulk_resistance_ohm == 0.0) return rc;
  return rc + bulk_resistance_ohm * (1.0 / ri + 1.0 / rj);
}

}  // namespace granular::transport
