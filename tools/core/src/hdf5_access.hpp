#pragma once
// Thin RAII and error handling over the HDF5 C API for io.cpp: handles that close themselves,
// errors that become OutputError while writing and InputError while reading (naming the file),
// typed datasets and attributes, and reads that refuse sizes a corrupt header claims. Only the
// file layout code (io.cpp) includes this header; nothing else in the project includes HDF5.
#include <hdf5.h>

#include <cmath>
#include <cstdint>
#include <functional>
#include <numeric>
#include <sstream>
#include <string>
#include <type_traits>
#include <variant>
#include <vector>

#include "granular/io.hpp"

namespace granular::io::hdf5 {

// ---- RAII for HDF5 handles ----
struct H {
  hid_t id = -1;
  herr_t (*close)(hid_t) = nullptr;
  H() = default;
  H(hid_t i, herr_t (*c)(hid_t)) : id(i), close(c) {}
  H(const H&) = delete;
  H& operator=(const H&) = delete;
  H(H&& o) noexcept : id(o.id), close(o.close) { o.id = -1; }
  ~H() {
    if (id >= 0 && close) close(id);
  }
  operator hid_t() const { return id; }
  bool ok() const { return id >= 0; }
};

// Errors while writing become OutputError, while reading InputError; `ctx` names the file.
struct Ctx {
  std::string file;
  bool writing;
  std::uintmax_t file_size = 0;  // when reading: no uncompressed dataset can be larger
  [[noreturn]] void fail(const std::string& what) const {
    if (writing) throw OutputError(file + ": " + what);
    throw InputError(file + ": " + what);
  }
  hid_t check(hid_t id, const std::string& what) const {
    if (id < 0) fail(what);
    return id;
  }
  void ok(herr_t r, const std::string& what) const {
    if (r < 0) fail(what);
  }
};

inline H lcpl() {
  H p(H5Pcreate(H5P_LINK_CREATE), H5Pclose);
  H5Pset_create_intermediate_group(p, 1);
  return p;
}

inline H make_group(const Ctx& c, hid_t loc, const std::string& name) {
  H l = lcpl();
  return H(c.check(H5Gcreate2(loc, name.c_str(), l, H5P_DEFAULT, H5P_DEFAULT), "cannot create group " + name),
           H5Gclose);
}

template <class T>
hid_t native();
template <>
inline hid_t native<double>() {
  return H5T_NATIVE_DOUBLE;
}
template <>
inline hid_t native<int>() {
  return H5T_NATIVE_INT;
}
template <>
inline hid_t native<std::int64_t>() {
  return H5T_NATIVE_INT64;
}
template <>
inline hid_t native<std::uint8_t>() {
  return H5T_NATIVE_UINT8;
}

template <class T>
void write_dataset(const Ctx& c, hid_t loc, const std::string& name, const std::vector<hsize_t>& dims, const T* data) {
  const hsize_t count = std::accumulate(dims.begin(), dims.end(), hsize_t{1}, std::multiplies<>());
  H space(c.check(H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr), "dataspace " + name),
          H5Sclose);
  H l = lcpl();
  H ds(c.check(H5Dcreate2(loc, name.c_str(), native<T>(), space, l, H5P_DEFAULT, H5P_DEFAULT),
               "cannot create dataset " + name),
       H5Dclose);
  if (count > 0)
    c.ok(H5Dwrite(ds, native<T>(), H5S_ALL, H5S_ALL, H5P_DEFAULT, data), "write failed (disk full or I/O error)");
}

inline H vlen_str() {
  H t(H5Tcopy(H5T_C_S1), H5Tclose);
  H5Tset_size(t, H5T_VARIABLE);
  H5Tset_cset(t, H5T_CSET_UTF8);
  return t;
}

inline void write_attr(const Ctx& c, hid_t loc, const std::string& name, const std::string& value) {
  H t = vlen_str();
  H space(H5Screate(H5S_SCALAR), H5Sclose);
  H a(c.check(H5Acreate2(loc, name.c_str(), t, space, H5P_DEFAULT, H5P_DEFAULT), "attribute " + name), H5Aclose);
  const char* p = value.c_str();
  c.ok(H5Awrite(a, t, &p), "write failed (attribute)");
}

inline void write_attr(const Ctx& c, hid_t loc, const std::string& name, const std::vector<std::string>& values) {
  H t = vlen_str();
  const hsize_t n = values.size();
  H space(H5Screate_simple(1, &n, nullptr), H5Sclose);
  H a(c.check(H5Acreate2(loc, name.c_str(), t, space, H5P_DEFAULT, H5P_DEFAULT), "attribute " + name), H5Aclose);
  std::vector<const char*> p;
  for (const auto& s : values) p.push_back(s.c_str());
  if (n) c.ok(H5Awrite(a, t, p.data()), "write failed (attribute)");
}

template <class T>
void write_attr_num(const Ctx& c, hid_t loc, const std::string& name, const std::vector<T>& v, bool scalar) {
  const hsize_t n = v.size();
  H space(scalar ? H5Screate(H5S_SCALAR) : H5Screate_simple(1, &n, nullptr), H5Sclose);
  H a(c.check(H5Acreate2(loc, name.c_str(), native<T>(), space, H5P_DEFAULT, H5P_DEFAULT), "attribute " + name),
      H5Aclose);
  c.ok(H5Awrite(a, native<T>(), v.data()), "write failed (attribute)");
}

// A time-dependent H5MD element: step, time, value[T][shape...].
inline void write_series(const Ctx& c, hid_t loc, const std::string& name, const std::vector<std::int64_t>& step,
                         const std::vector<double>& time, const std::vector<hsize_t>& row_shape, const double* value) {
  H g = make_group(c, loc, name);
  const hsize_t T = step.size();
  write_dataset<std::int64_t>(c, g, "step", {T}, step.data());
  write_dataset<double>(c, g, "time", {T}, time.data());
  std::vector<hsize_t> dims{T};
  dims.insert(dims.end(), row_shape.begin(), row_shape.end());
  write_dataset<double>(c, g, "value", dims, value);
}

// ---- reading ----
inline bool exists(hid_t loc, const std::string& path) {
  // Check each component so intermediate groups that are missing are not an HDF5 error.
  std::string cur;
  std::stringstream ss(path);
  std::string part;
  if (!path.empty() && path[0] == '/') cur = "";
  while (std::getline(ss, part, '/')) {
    if (part.empty()) continue;
    cur += "/" + part;
    if (H5Lexists(loc, cur.c_str(), H5P_DEFAULT) <= 0) return false;
  }
  return true;
}

inline std::vector<hsize_t> dims_of(const Ctx& c, hid_t ds) {
  H space(c.check(H5Dget_space(ds), "dataspace"), H5Sclose);
  const int nd = H5Sget_simple_extent_ndims(space);
  if (nd < 0) c.fail("bad dataspace");
  std::vector<hsize_t> d(nd);
  H5Sget_simple_extent_dims(space, d.data(), nullptr);
  return d;
}

template <class T>
std::vector<T> read_dataset(const Ctx& c, hid_t loc, const std::string& name,
                            std::vector<hsize_t>* dims_out = nullptr) {
  if (!exists(loc, name)) c.fail("missing dataset " + name);
  H ds(c.check(H5Dopen2(loc, name.c_str(), H5P_DEFAULT), "cannot open dataset " + name), H5Dclose);
  const auto dims = dims_of(c, ds);
  const hsize_t count = std::accumulate(dims.begin(), dims.end(), hsize_t{1}, std::multiplies<>());
  // We never compress, so a dataset larger than the file is a corrupt header, not data.
  if (count > (hsize_t{1} << 34) || (c.file_size > 0 && count * sizeof(T) > c.file_size + (1u << 20)))
    c.fail("dataset " + name + " claims more data than the file holds (corrupt file?)");
  std::vector<T> out(count);
  if (count)
    c.ok(H5Dread(ds, native<T>(), H5S_ALL, H5S_ALL, H5P_DEFAULT, out.data()),
         "cannot read dataset " + name + " (truncated file?)");
  if (dims_out) *dims_out = dims;
  return out;
}

inline std::string read_str_attr(const Ctx& c, hid_t loc, const std::string& name) {
  if (H5Aexists(loc, name.c_str()) <= 0) c.fail("missing attribute " + name);
  H a(c.check(H5Aopen(loc, name.c_str(), H5P_DEFAULT), "attribute " + name), H5Aclose);
  H ft(H5Aget_type(a), H5Tclose);
  if (H5Tget_class(ft) != H5T_STRING) c.fail("attribute " + name + " is not a string");
  H space(H5Aget_space(a), H5Sclose);
  if (H5Sget_simple_extent_npoints(space) != 1) c.fail("attribute " + name + " is not a scalar string");
  if (H5Tis_variable_str(ft) > 0) {
    H t = vlen_str();
    char* p = nullptr;
    c.ok(H5Aread(a, t, &p), "cannot read attribute");
    std::string s = p ? p : "";
    H5free_memory(p);
    return s;
  }
  const size_t n = H5Tget_size(ft);
  std::string s(n, '\0');
  H t(H5Tcopy(H5T_C_S1), H5Tclose);
  H5Tset_size(t, n);
  c.ok(H5Aread(a, t, s.data()), "cannot read attribute");
  return s.substr(0, s.find('\0'));
}

inline std::vector<std::string> read_str_list_attr(const Ctx& c, hid_t loc, const std::string& name) {
  std::vector<std::string> out;
  if (H5Aexists(loc, name.c_str()) <= 0) return out;
  H a(c.check(H5Aopen(loc, name.c_str(), H5P_DEFAULT), "attribute " + name), H5Aclose);
  H space(H5Aget_space(a), H5Sclose);
  const hssize_t n = H5Sget_simple_extent_npoints(space);
  H ft(H5Aget_type(a), H5Tclose);
  if (H5Tget_class(ft) != H5T_STRING || H5Tis_variable_str(ft) <= 0 || n < 0 ||
      (c.file_size > 0 && static_cast<std::uintmax_t>(n) > c.file_size))
    c.fail("attribute " + name + " is not a string list");
  std::vector<char*> p(n, nullptr);
  H t = vlen_str();
  if (n) c.ok(H5Aread(a, t, p.data()), "cannot read attribute");
  for (char* s : p) {
    out.emplace_back(s ? s : "");
    H5free_memory(s);
  }
  return out;
}

template <class T>
T read_num_attr(const Ctx& c, hid_t loc, const std::string& name) {
  if (H5Aexists(loc, name.c_str()) <= 0) c.fail("missing attribute " + name);
  H a(c.check(H5Aopen(loc, name.c_str(), H5P_DEFAULT), "attribute " + name), H5Aclose);
  H space(H5Aget_space(a), H5Sclose);
  if (H5Sget_simple_extent_npoints(space) != 1) c.fail("attribute " + name + " is not a scalar");
  T v{};
  c.ok(H5Aread(a, native<T>(), &v), "cannot read attribute");
  return v;
}

// A /parameters value as the HDF5 type it holds: a string, a scalar double or int64, a 1-D double array.
inline void write_parameter(const Ctx& c, hid_t loc, const std::string& name, const Parameter& p) {
  std::visit(
      [&](const auto& v) {
        using T = std::decay_t<decltype(v)>;
        if constexpr (std::is_same_v<T, std::string>) write_attr(c, loc, name, v);
        // A non-finite real (mu = inf: never sliding) is written as its text, so that no file holds
        // a non-finite number; number() reads it back.
        else if constexpr (std::is_same_v<T, double>) {
          if (std::isfinite(v)) write_attr_num<double>(c, loc, name, {v}, true);
          else write_attr(c, loc, name, p.text());
        } else if constexpr (std::is_same_v<T, std::vector<double>>) write_attr_num<double>(c, loc, name, v, false);
        else write_attr_num<T>(c, loc, name, {v}, true);
      },
      p.value());
}

inline Parameter read_parameter(const Ctx& c, hid_t loc, const std::string& name) {
  H a(c.check(H5Aopen(loc, name.c_str(), H5P_DEFAULT), "attribute " + name), H5Aclose);
  H ft(H5Aget_type(a), H5Tclose);
  H space(H5Aget_space(a), H5Sclose);
  const hssize_t n = H5Sget_simple_extent_npoints(space);
  const bool scalar = H5Sget_simple_extent_type(space) == H5S_SCALAR;
  switch (H5Tget_class(ft)) {
    case H5T_STRING:
      return read_str_attr(c, loc, name);
    case H5T_INTEGER:
      if (!scalar) c.fail("parameter " + name + " is an integer array");
      return read_num_attr<std::int64_t>(c, loc, name);
    case H5T_FLOAT: {
      if (scalar) return read_num_attr<double>(c, loc, name);
      if (n < 0 || (c.file_size > 0 && static_cast<std::uintmax_t>(n) * 8 > c.file_size))
        c.fail("parameter " + name + " has an impossible size");
      std::vector<double> v(static_cast<std::size_t>(n));
      if (n) c.ok(H5Aread(a, H5T_NATIVE_DOUBLE, v.data()), "cannot read attribute " + name);
      return v;
    }
    default:
      c.fail("parameter " + name + " is neither text nor a number");
  }
  return {};
}

inline std::vector<std::string> list_names(const Ctx& c, hid_t loc, const std::string& group) {
  std::vector<std::string> names;
  if (!exists(loc, group)) return names;
  H g(c.check(H5Gopen2(loc, group.c_str(), H5P_DEFAULT), "group " + group), H5Gclose);
  H5G_info_t info;
  if (H5Gget_info(g, &info) < 0 || (c.file_size > 0 && info.nlinks > c.file_size)) c.fail("cannot list " + group);
  for (hsize_t k = 0; k < info.nlinks; ++k) {
    const ssize_t len = H5Lget_name_by_idx(g, ".", H5_INDEX_NAME, H5_ITER_INC, k, nullptr, 0, H5P_DEFAULT);
    if (len < 0) c.fail("cannot list " + group);
    std::string s(len + 1, '\0');
    H5Lget_name_by_idx(g, ".", H5_INDEX_NAME, H5_ITER_INC, k, s.data(), len + 1, H5P_DEFAULT);
    s.resize(len);
    names.push_back(s);
  }
  return names;
}

}  // namespace granular::io::hdf5
