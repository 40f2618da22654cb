#pragma once
// One value of a file's /parameters: text, a real number, an integer or a list of reals, stored as
// the HDF5 type it is (schema 2). Files of schema 1 hold every value as text; number() reads a
// number from either, so a resume of an older file works.
#include <cstdint>
#include <iosfwd>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

namespace granular::io {

class Parameter {
 public:
  using Value = std::variant<std::string, double, std::int64_t, std::vector<double>>;
  Parameter() = default;
  Parameter(std::string s) : v_(std::move(s)) {}
  Parameter(const char* s) : v_(std::string(s)) {}
  Parameter(std::string_view s) : v_(std::string(s)) {}
  Parameter(double x) : v_(x) {}
  Parameter(int i) : v_(std::int64_t{i}) {}
  Parameter(long i) : v_(std::int64_t{i}) {}
  Parameter(long long i) : v_(static_cast<std::int64_t>(i)) {}
  Parameter(unsigned long i) : v_(static_cast<std::int64_t>(i)) {}
  Parameter(bool b) : v_(std::int64_t{b ? 1 : 0}) {}
  Parameter(std::vector<double> v) : v_(std::move(v)) {}

  const Value& value() const { return v_; }
  bool is_text() const { return std::holds_alternative<std::string>(v_); }
  /// The text a value holds, or a number written out exactly (17 significant digits).
  std::string text() const;
  /// A real or integer value, or text that is one number (schema 1); nullopt otherwise.
  std::optional<double> number() const;
  /// An integer value, or a whole number held as real or text; nullopt otherwise.
  std::optional<long long> integer() const;
  /// Equal text (a number never equals a text).
  bool operator==(std::string_view s) const { return is_text() && std::get<std::string>(v_) == s; }
  bool operator==(const char* s) const { return *this == std::string_view(s); }
  bool operator==(const std::string& s) const { return *this == std::string_view(s); }
  bool operator==(const Parameter& o) const = default;

 private:
  Value v_;
};

using Parameters = std::map<std::string, Parameter>;

/// The value's text() (for messages and test output).
std::ostream& operator<<(std::ostream& os, const Parameter& p);

}  // namespace granular::io
