#pragma once
// A bench option's comma-separated numbers ("1e-4,2e-4,4e-4"); std::stod throws on a bad item.
#include <sstream>
#include <string>
#include <vector>

namespace granular::bench {

inline std::vector<double> parse_list(const std::string& s) {
  std::vector<double> v;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ',')) v.push_back(std::stod(item));
  return v;
}

}  // namespace granular::bench
