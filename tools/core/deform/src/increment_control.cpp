// Adaptive increments: the controller and the estimate (increment_control.hpp).
#include "granular/deform/increment_control.hpp"

#include <algorithm>
#include <sstream>
#include <stdexcept>
#include <string>
#include <cmath>

namespace granular::deform {

void IncrementControl::validate() const {
  auto bad = [](const std::string& opt, double v, const std::string& why) {
    std::ostringstream os;
    os << opt << " " << v << ": " << why;
    throw std::invalid_argument(os.str());
  };
  if (!(std::isfinite(tolerance) && tolerance > 0.0)) bad("--increment-tolerance", tolerance, "must be positive");
  if (!(std::isfinite(min_increment) && min_increment > 0.0)) bad("--min-increment", min_increment, "must be positive");
  if (!(std::isfinite(max_increment) && max_increment >= min_increment))
    bad("--max-increment", max_increment, "must be at least --min-increment");
  if (max_increment > 0.05) bad("--max-increment", max_increment, "must be at most 0.05");
  if (!(first_increment >= min_increment && first_increment <= max_increment))
    bad("first increment", first_increment, "must lie in [--min-increment, --max-increment]");
  if (!(reject_factor > 1.0)) bad("reject_factor", reject_factor, "must be > 1");
  if (!(safety > 0.0 && safety <= 1.0)) bad("safety", safety, "must be in (0, 1]");
  if (!(order > 0.0)) bad("order", order, "must be > 0");
  if (!(max_growth > 1.0)) bad("max_growth", max_growth, "must be > 1");
  if (!(max_shrink > 0.0 && max_shrink < 1.0)) bad("max_shrink", max_shrink, "must be in (0, 1)");
}

double next_increment(const IncrementControl& c, double h, double e) {
  double factor = c.max_growth;
  if (e > 0.0) factor = std::clamp(std::pow(c.safety * c.tolerance / e, 1.0 / c.order), c.max_shrink, c.max_growth);
  return std::clamp(h * factor, c.min_increment, c.max_increment);
}

double landed_increment(double h, double left) {
  if (left <= h * (1.0 + 1e-9)) return left;
  if (left < 2.0 * h) return 0.5 * left;
  return h;
}

double turnover_estimate(int contacts_end, int made, int broken) {
  const int start = contacts_end - made + broken;
  return start > 0 ? static_cast<double>(made + broken) / start : 0.0;
}

double estimate_at(const IncrementControl& c, double e, double d, double h) {
  return d > 0.0 ? e * std::pow(h / d, c.order) : e;
}

}  // namespace granular::deform
