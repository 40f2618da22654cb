#include "granular/parameter_codec.hpp"

#include <cmath>
#include <sstream>

namespace granular::io {

double get_exact(const Parameters& p, const std::string& key, const std::string& file) {
  auto it = p.find(key);
  if (it == p.end()) throw InputError(file + ": no parameter '" + key + "' to resume from");
  const auto v = parse_number(it->second);
  if (!v) throw InputError(file + ": parameter '" + key + "' = '" + it->second + "' is not a number");
  return *v;
}

long long get_count(const Parameters& p, const std::string& key, const std::string& file) {
  const double v = get_exact(p, key, file);
  if (!(v >= 0) || v != std::floor(v) || v > 9.0e15)
    throw InputError(file + ": parameter '" + key + "' = '" + p.at(key) + "' is not a count");
  return static_cast<long long>(v);
}

std::vector<double> get_exact_list(const Parameters& p, const std::string& key, std::size_t n, const std::string& file) {
  auto it = p.find(key);
  if (it == p.end()) throw InputError(file + ": no parameter '" + key + "' to resume from");
  std::istringstream is(it->second);
  std::vector<double> out;
  std::string tok;
  while (is >> tok) {
    const auto v = parse_number(tok);
    if (!v) throw InputError(file + ": parameter '" + key + "' holds '" + tok + "', not a number");
    out.push_back(*v);
  }
  if (out.size() != n)
    throw InputError(file + ": parameter '" + key + "' holds " + std::to_string(out.size()) + " values, not " +
                     std::to_string(n));
  return out;
}

}  // namespace granular::io
