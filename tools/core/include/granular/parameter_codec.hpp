#pragma once
// The one codec of the values a resume reads back from a file's /parameters (a checkpoint's or a
// run's cursor): doubles as doubles (schema 1 files: their exact text form), counts as integers,
// a missing or malformed value an InputError naming the file and the key. compact's checkpoints
// and deform's run files both use it.
#include <map>
#include <string>
#include <vector>

#include "granular/exact_number.hpp"
#include "granular/io.hpp"

namespace granular::io {

inline void put_exact(Parameters& p, const std::string& key, double v) { p[key] = v; }
inline void put_count(Parameters& p, const std::string& key, long long v) { p[key] = v; }
/// Several doubles in one value (a strain tensor, row-major).
inline void put_exact_list(Parameters& p, const std::string& key, const std::vector<double>& v) { p[key] = v; }

/// The double under `key`; throws InputError if it is missing or not a number.
double get_exact(const Parameters& p, const std::string& key, const std::string& file);
/// A non-negative integer under `key`; throws InputError if missing, negative or not whole.
long long get_count(const Parameters& p, const std::string& key, const std::string& file);
/// Exactly `n` space-separated doubles under `key`; throws InputError otherwise.
std::vector<double> get_exact_list(const Parameters& p, const std::string& key, std::size_t n, const std::string& file);

}  // namespace granular::io
