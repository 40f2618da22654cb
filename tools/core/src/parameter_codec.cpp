#include "granular/parameter_codec.hpp"

#include <cmath>
#include <sstream>

namespace granular::io {

double get_exact(const Parameters& p, const std::string& key, const std::string& file) {
  auto it = p.find(key);
  if (it == p.end()) throw InputError(file + ": no parameter '" + key + "' to resume from");
  const auto v = it->second.number();
  if (!v) throw InputError(file + ": parameter '" + key + "' = '" + it->second.text() + "' is not a number");
  return *v;
}

long long get_count(const Parameters& p, const std::string& key, const std::string& file) {
  auto it = p.find(key);
  if (it == p.end()) throw InputError(file + ": no parameter '" + key + "' to resume from");
  const auto v = it->second.integer();
  if (!v || *v < 0) throw InputError(file + ": parameter '" + key + "' = '" + it->second.text() + "' is not a count");
  return *v;
}

std::vector<double> get_exact_list(const Parameters& p, const std::string& key, std::size_t n,
                                   const std::string& file) {
  auto it = p.find(key);
  if (it == p.end()) throw InputError(file + ": no parameter '" + key + "' to resume from");
  if (const auto* v = std::get_if<std::vector<double>>(&it->second.value())) {
    if (v->size() != n)
      throw InputError(file + ": parameter '" + key + "' holds " + std::to_string(v->size()) + " values, not " +
                       std::to_string(n));
    return *v;
  }
  std::istringstream is(it->second.text());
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
