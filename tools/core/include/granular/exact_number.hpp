#pragma once
// The one text form of a double that must come back exactly (resume cursors, the options a resume
// compares): 17 significant digits, which strtod reads back to the same bits.
#include <cstdio>
#include <cstdlib>
#include <optional>
#include <string>

namespace granular {

inline std::string exact_number(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

/// The double a text holds (decimal, or the hexadecimal %a form older checkpoints wrote); nullopt
/// unless the whole text is one number.
inline std::optional<double> parse_number(const std::string& s) {
  if (s.empty()) return std::nullopt;
  char* end = nullptr;
  const double v = std::strtod(s.c_str(), &end);
  if (end != s.c_str() + s.size()) return std::nullopt;
  return v;
}

}  // namespace granular
