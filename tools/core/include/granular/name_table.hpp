#pragma once
// Lookups in the tools' name tables (enum value <-> command-line name), one definition for all of
// them: solvers, contact laws, deform modes, --equilibrate.
#include <array>
#include <cstddef>
#include <optional>
#include <string>
#include <string_view>
#include <utility>

namespace granular {

template <class E, std::size_t N>
std::string_view name_in(const std::array<std::pair<E, std::string_view>, N>& table, E value) {
  for (const auto& [k, n] : table)
    if (k == value) return n;
  return "?";
}

template <class E, std::size_t N>
std::optional<E> value_in(const std::array<std::pair<E, std::string_view>, N>& table, std::string_view name) {
  for (const auto& [k, n] : table)
    if (n == name) return k;
  return std::nullopt;
}

/// Every name of a table, joined by "|" (for --help and error messages: "a|b|c").
template <class E, std::size_t N>
std::string joined_names(const std::array<std::pair<E, std::string_view>, N>& table) {
  std::string out;
  for (const auto& [k, n] : table) (out += out.empty() ? "" : "|") += n;
  return out;
}

}  // namespace granular
