#include "granular/parameter.hpp"

#include <cmath>
#include <ostream>
#include <sstream>

#include "granular/exact_number.hpp"

namespace granular::io {

std::string Parameter::text() const {
  if (const auto* s = std::get_if<std::string>(&v_)) return *s;
  if (const auto* d = std::get_if<double>(&v_)) return exact_number(*d);
  if (const auto* i = std::get_if<std::int64_t>(&v_)) return std::to_string(*i);
  std::string out;
  for (double x : std::get<std::vector<double>>(v_)) out += (out.empty() ? "" : " ") + exact_number(x);
  return out;
}

std::optional<double> Parameter::number() const {
  if (const auto* d = std::get_if<double>(&v_)) return *d;
  if (const auto* i = std::get_if<std::int64_t>(&v_)) return static_cast<double>(*i);
  if (const auto* s = std::get_if<std::string>(&v_)) return parse_number(*s);
  return std::nullopt;
}

std::optional<long long> Parameter::integer() const {
  if (const auto* i = std::get_if<std::int64_t>(&v_)) return *i;
  const auto d = number();
  if (!d || !std::isfinite(*d) || *d != std::floor(*d) || std::abs(*d) > 9.0e15) return std::nullopt;
  return static_cast<long long>(*d);
}

std::ostream& operator<<(std::ostream& os, const Parameter& p) { return os << p.text(); }

}  // namespace granular::io
