// H5MD state and run files: the layout (every dataset and attribute name) and the atomic write.
// With hdf5_access.hpp the only code that includes HDF5.
#include "granular/io.hpp"

#include "hdf5_access.hpp"

#include <fcntl.h>
#include <hdf5.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <csignal>
#include <cstdio>

#include <cmath>
#include <cstring>
#include <numeric>
#include <sstream>

#include "granular/neighbors.hpp"

namespace granular::io {
namespace fs = std::filesystem;
namespace {

// ---- names (the README's File format section lists the same) ----
constexpr const char* kGroup = "/particles/trajectory";
constexpr const char* kContacts = "/connectivity/contacts";

using namespace hdf5;

void write_contents(const Ctx& c, hid_t f, const FileModel& m) {
  const int D = m.dim;
  const hsize_t N = m.radius.size();
  const hsize_t T = m.frames.size();
  const hsize_t R = D == 2 ? 1 : 3;
  H root(H5Gopen2(f, "/", H5P_DEFAULT), H5Gclose);
  write_attr_num<int>(c, root, "granular_schema", {kSchemaVersion}, true);
  write_attr(c, root, "granular_kind", m.kind);
  write_attr_num<int>(c, root, "complete", {m.complete ? 1 : 0}, true);

  {
    H h5md = make_group(c, f, "/h5md");
    write_attr_num<int>(c, h5md, "version", {1, 1}, false);
    H author = make_group(c, h5md, "author");
    write_attr(c, author, "name", "granular");
    H creator = make_group(c, h5md, "creator");
    write_attr(c, creator, "name", m.provenance.tool.empty() ? "granular" : m.provenance.tool);
    write_attr(c, creator, "version", m.provenance.version);
  }

  if (N > 0 || T > 0) {
    H g = make_group(c, f, kGroup);
    write_dataset<double>(c, g, "radius", {N}, m.radius.data());
    std::vector<std::int64_t> step;
    std::vector<double> time, edges, pos, rot;
    bool any_rot = false;
    for (const Frame& fr : m.frames) {
      if (fr.position.size() != N * D || fr.edges.size() != static_cast<size_t>(D) * static_cast<size_t>(D))
        c.fail("internal: frame shape does not match the particle count");
      step.push_back(fr.step);
      time.push_back(fr.time);
      edges.insert(edges.end(), fr.edges.begin(), fr.edges.end());
      pos.insert(pos.end(), fr.position.begin(), fr.position.end());
      any_rot = any_rot || !fr.rotation.empty();
    }
    if (T > 0) {
      H box = make_group(c, g, "box");
      write_attr_num<int>(c, box, "dimension", {D}, true);
      write_attr(c, box, "boundary", std::vector<std::string>(D, "periodic"));
      write_series(c, box, "edges", step, time, {hsize_t(D), hsize_t(D)}, edges.data());
      write_series(c, g, "position", step, time, {N, hsize_t(D)}, pos.data());
      if (any_rot) {
        for (const Frame& fr : m.frames) {
          if (fr.rotation.empty()) rot.insert(rot.end(), N * R, 0.0);
          else if (fr.rotation.size() == N * R) rot.insert(rot.end(), fr.rotation.begin(), fr.rotation.end());
          else c.fail("internal: rotation shape does not match the particle count");
        }
        write_series(c, g, "rotation", step, time, {N, R}, rot.data());
      }
      // Per-particle fields present in every frame.
      for (const auto& [name, first] : m.frames.front().particle_fields) {
        std::vector<double> v;
        for (const Frame& fr : m.frames) {
          auto it = fr.particle_fields.find(name);
          if (it == fr.particle_fields.end() || it->second.size() != N)
            c.fail("internal: particle field " + name + " missing or misshapen in a frame");
          v.insert(v.end(), it->second.begin(), it->second.end());
        }
        write_series(c, g, name, step, time, {N}, v.data());
      }

      // Contacts of every frame, concatenated; offset[t] .. offset[t+1] are frame t's rows.
      H cg = make_group(c, f, kContacts);
      std::vector<std::int64_t> offset{0};
      std::vector<int> ci, cj, cs;
      std::vector<double> fnv, ftv;
      std::vector<std::uint8_t> sl;
      std::map<std::string, std::vector<double>> fields;
      for (const Frame& fr : m.frames) {
        const size_t M = fr.contact_i.size();
        if (fr.contact_j.size() != M || fr.contact_shift.size() != M * D || fr.normal_force.size() != M ||
            fr.tangential_force.size() != M * D || fr.sliding.size() != M)
          c.fail("internal: contact arrays of a frame differ in length");
        ci.insert(ci.end(), fr.contact_i.begin(), fr.contact_i.end());
        cj.insert(cj.end(), fr.contact_j.begin(), fr.contact_j.end());
        cs.insert(cs.end(), fr.contact_shift.begin(), fr.contact_shift.end());
        fnv.insert(fnv.end(), fr.normal_force.begin(), fr.normal_force.end());
        ftv.insert(ftv.end(), fr.tangential_force.begin(), fr.tangential_force.end());
        sl.insert(sl.end(), fr.sliding.begin(), fr.sliding.end());
        offset.push_back(offset.back() + static_cast<std::int64_t>(M));
      }
      for (const auto& [name, first] : m.frames.front().contact_fields) {
        std::vector<double> v;
        for (const Frame& fr : m.frames) {
          auto it = fr.contact_fields.find(name);
          if (it == fr.contact_fields.end() || it->second.size() != fr.contact_i.size())
            c.fail("internal: contact field " + name + " missing or misshapen in a frame");
          v.insert(v.end(), it->second.begin(), it->second.end());
        }
        fields[name] = std::move(v);
      }
      const hsize_t M = ci.size();
      write_dataset<std::int64_t>(c, cg, "offset", {T + 1}, offset.data());
      write_dataset<std::int64_t>(c, cg, "step", {T}, step.data());
      write_dataset<double>(c, cg, "time", {T}, time.data());
      write_dataset<int>(c, cg, "i", {M}, ci.data());
      write_dataset<int>(c, cg, "j", {M}, cj.data());
      write_dataset<int>(c, cg, "shift", {M, hsize_t(D)}, cs.data());
      write_dataset<double>(c, cg, "normal_force", {M}, fnv.data());
      write_dataset<double>(c, cg, "tangential_force", {M, hsize_t(D)}, ftv.data());
      write_dataset<std::uint8_t>(c, cg, "sliding", {M}, sl.data());
      for (const auto& [name, v] : fields) write_dataset<double>(c, cg, name, {M}, v.data());
    }
  }

  if (!m.observables.empty()) {
    H og = make_group(c, f, "/observables");
    for (const auto& [name, s] : m.observables) {
      if (s.time.size() != s.rows() || s.value.size() != s.rows() * s.row_size())
        c.fail("internal: observable " + name + " has inconsistent lengths");
      std::vector<hsize_t> shape(s.shape.begin(), s.shape.end());
      write_series(c, og, name, s.step, s.time, shape, s.value.data());
    }
  }

  {
    H pg = make_group(c, f, "/parameters");
    for (const auto& [k, v] : m.parameters) write_parameter(c, pg, k, v);
    if (!m.rng_state.empty()) write_attr(c, pg, "rng_state", m.rng_state);
    H prov = make_group(c, pg, "provenance");
    const Provenance& p = m.provenance;
    write_attr(c, prov, "tool", p.tool);
    write_attr(c, prov, "version", p.version);
    write_attr(c, prov, "git_describe", p.git_describe);
    write_attr(c, prov, "command_line", p.command_line);
    write_attr(c, prov, "options", p.options_json.empty() ? "{}" : p.options_json);
    write_attr(c, prov, "parents", p.parents);
    write_attr(c, prov, "parent_provenance", p.parent_provenance);
  }

  for (const auto& [tname, cols] : m.tables) {
    H tg = make_group(c, f, "/tables/" + tname);
    size_t len = cols.empty() ? 0 : cols.begin()->second.size();
    for (const auto& [col, v] : cols) {
      if (v.size() != len) c.fail("internal: table " + tname + " has columns of different lengths");
      write_dataset<double>(c, tg, col, {hsize_t(v.size())}, v.data());
    }
  }
}

bool file_is_incomplete(const fs::path& path) {
  H5E_auto2_t fn;
  void* data;
  H5Eget_auto2(H5E_DEFAULT, &fn, &data);
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  bool incomplete = false;
  if (H5Fis_hdf5(path.c_str()) > 0) {
    H f(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose);
    if (f.ok() && H5Aexists(f, "complete") > 0) {
      Ctx c{path.string(), false};
      try {
        incomplete = read_num_attr<int>(c, f, "complete") == 0;
      } catch (...) {
      }
    }
  }
  H5Eset_auto2(H5E_DEFAULT, fn, data);
  return incomplete;
}

}  // namespace

std::size_t Series::row_size() const {
  return std::accumulate(shape.begin(), shape.end(), std::size_t{1}, std::multiplies<>());
}

void Series::append(std::int64_t s, double t, const std::vector<double>& row) {
  if (row.size() != row_size()) throw std::logic_error("Series::append: row has the wrong size");
  step.push_back(s);
  time.push_back(t);
  value.insert(value.end(), row.begin(), row.end());
}

void check_output_path(const fs::path& path, const WriteOptions& opt) {
  if (path.empty()) throw OutputError("no output file given (--out)");
  std::error_code ec;
  if (fs::exists(path, ec)) {
    if (fs::is_directory(path, ec)) throw OutputError(path.string() + ": is a directory");
    const bool replaceable = opt.force || (opt.replace_incomplete && file_is_incomplete(path));
    if (!replaceable) throw OutputError(path.string() + ": exists (use --force to replace it)");
  }
  fs::path dir = path.parent_path();
  if (dir.empty()) dir = ".";
  if (!fs::is_directory(dir, ec)) throw OutputError(path.string() + ": directory " + dir.string() + " does not exist");
  if (::access(dir.c_str(), W_OK) != 0)
    throw OutputError(path.string() + ": directory " + dir.string() + " is not writable");
}

// The file is built in memory (HDF5's core driver, no backing store) and its image written with
// plain POSIX calls: a full disk or an I/O error is then ours to report, and HDF5 never holds a
// half-closed file on disk (which made it crash in its exit handler after ENOSPC).
void write_file(const fs::path& path, const FileModel& model, const WriteOptions& opt) {
  check_output_path(path, opt);
  fs::path dir = path.parent_path();
  // (Appended piece by piece: GCC 12 warns, wrongly, of an overlapping memcpy in "." + name + ...)
  std::string name = ".";
  name += path.filename().string();
  name += ".tmp.";
  name += std::to_string(::getpid());
  const fs::path tmp = (dir.empty() ? fs::path(".") : dir) / name;
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  Ctx c{path.string(), true};
  std::vector<char> image;
  {
    H fapl(H5Pcreate(H5P_FILE_ACCESS), H5Pclose);
    if (H5Pset_fapl_core(fapl, 1 << 20, 0) < 0) c.fail("cannot set up the in-memory HDF5 driver");
    H f(H5Fcreate(tmp.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, fapl), H5Fclose);
    if (!f.ok()) c.fail("cannot create the in-memory HDF5 file");
    write_contents(c, f, model);
    if (H5Fflush(f, H5F_SCOPE_GLOBAL) < 0) c.fail("HDF5 flush failed");
    const ssize_t size = H5Fget_file_image(f, nullptr, 0);
    if (size <= 0) c.fail("cannot get the HDF5 file image");
    image.resize(size);
    if (H5Fget_file_image(f, image.data(), image.size()) != size) c.fail("cannot get the HDF5 file image");
  }
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_TRUNC, 0644);
  if (fd < 0) c.fail("cannot create temporary file " + tmp.string() + ": " + std::strerror(errno));
  auto abandon = [&](const std::string& what) {
    const int err = errno;
    ::close(fd);
    std::error_code ec;
    fs::remove(tmp, ec);
    c.fail(what + ": " + std::strerror(err));
  };
  size_t done = 0;
  while (done < image.size()) {
    const ssize_t w = ::write(fd, image.data() + done, image.size() - done);
    if (w < 0 && errno == EINTR) continue;
    if (w <= 0) abandon("write failed (disk full?)");
    done += static_cast<size_t>(w);
  }
  if (::fsync(fd) != 0) abandon("write failed (disk full?)");
  if (::close(fd) != 0) {
    std::error_code ec;
    fs::remove(tmp, ec);
    c.fail(std::string("write failed (disk full?): ") + std::strerror(errno));
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) {
    fs::remove(tmp, ec);
    c.fail("cannot rename temporary file into place: " + ec.message());
  }
}

FileModel read_file_unguarded(const fs::path& path) {
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  Ctx c{path.string(), false};
  std::error_code ec;
  if (!fs::exists(path, ec)) c.fail("no such file");
  if (fs::is_directory(path, ec)) c.fail("is a directory");
  c.file_size = fs::file_size(path, ec);
  if (H5Fis_hdf5(path.c_str()) <= 0) c.fail("not an HDF5 file");
  H f(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose);
  if (!f.ok()) c.fail("cannot open (truncated or corrupt HDF5 file?)");

  FileModel m;
  if (H5Aexists(f, "granular_schema") <= 0) c.fail("not a granular file (no granular_schema attribute)");
  const int schema = read_num_attr<int>(c, f, "granular_schema");
  if (schema < kOldestSchemaVersion || schema > kSchemaVersion)
    c.fail("schema version " + std::to_string(schema) + ", this build reads " + std::to_string(kOldestSchemaVersion) +
           " to " + std::to_string(kSchemaVersion));
  m.kind = read_str_attr(c, f, "granular_kind");
  m.complete = H5Aexists(f, "complete") > 0 ? read_num_attr<int>(c, f, "complete") != 0 : true;

  if (exists(f, "/parameters")) {
    H pg(H5Gopen2(f, "/parameters", H5P_DEFAULT), H5Gclose);
    H5O_info_t info;
    H5Oget_info2(pg, &info, H5O_INFO_NUM_ATTRS);
    for (hsize_t k = 0; k < info.num_attrs; ++k) {
      const ssize_t len = H5Aget_name_by_idx(pg, ".", H5_INDEX_NAME, H5_ITER_INC, k, nullptr, 0, H5P_DEFAULT);
      std::string name(len + 1, '\0');
      H5Aget_name_by_idx(pg, ".", H5_INDEX_NAME, H5_ITER_INC, k, name.data(), len + 1, H5P_DEFAULT);
      name.resize(len);
      if (name == "rng_state") m.rng_state = read_str_attr(c, pg, name);
      else m.parameters[name] = read_parameter(c, pg, name);
    }
    if (exists(f, "/parameters/provenance")) {
      H prov(H5Gopen2(f, "/parameters/provenance", H5P_DEFAULT), H5Gclose);
      Provenance& p = m.provenance;
      p.tool = read_str_attr(c, prov, "tool");
      p.version = read_str_attr(c, prov, "version");
      p.git_describe = read_str_attr(c, prov, "git_describe");
      p.command_line = read_str_attr(c, prov, "command_line");
      p.options_json = read_str_attr(c, prov, "options");
      p.parents = read_str_list_attr(c, prov, "parents");
      p.parent_provenance = read_str_list_attr(c, prov, "parent_provenance");
    }
  }

  const std::string g = kGroup;
  if (exists(f, g + "/radius")) {
    std::vector<hsize_t> rd;
    m.radius = read_dataset<double>(c, f, g + "/radius", &rd);
    if (rd.size() != 1) c.fail("radius is not one-dimensional");
  }
  const hsize_t N = m.radius.size();
  if (exists(f, g + "/box")) {
    H box(H5Gopen2(f, (g + "/box").c_str(), H5P_DEFAULT), H5Gclose);
    m.dim = read_num_attr<int>(c, box, "dimension");
    if (m.dim != 2 && m.dim != 3) c.fail("box dimension " + std::to_string(m.dim) + " (expected 2 or 3)");
    const hsize_t D = m.dim, R = D == 2 ? 1 : 3;
    std::vector<hsize_t> ed, pd, sd;
    auto edges = read_dataset<double>(c, f, g + "/box/edges/value", &ed);
    auto steps = read_dataset<std::int64_t>(c, f, g + "/position/step", &sd);
    auto times = read_dataset<double>(c, f, g + "/position/time");
    auto pos = read_dataset<double>(c, f, g + "/position/value", &pd);
    const hsize_t T = steps.size();
    if (ed.size() != 3 || ed[0] != T || ed[1] != D || ed[2] != D)
      c.fail("box/edges has the wrong shape for a " + std::to_string(D) + "D cell");
    if (pd.size() != 3 || pd[0] != T || pd[1] != N || pd[2] != D)
      c.fail("position has the wrong shape (expected [T][N][D] with N = radius count)");
    if (times.size() != T) c.fail("position/time has the wrong length");
    std::vector<double> rot;
    if (exists(f, g + "/rotation/value")) {
      std::vector<hsize_t> rd;
      rot = read_dataset<double>(c, f, g + "/rotation/value", &rd);
      if (rd.size() != 3 || rd[0] != T || rd[1] != N || rd[2] != R) c.fail("rotation has the wrong shape");
    }
    m.frames.resize(T);
    for (hsize_t t = 0; t < T; ++t) {
      Frame& fr = m.frames[t];
      fr.step = steps[t];
      fr.time = times[t];
      fr.edges.assign(edges.begin() + t * D * D, edges.begin() + (t + 1) * D * D);
      fr.position.assign(pos.begin() + t * N * D, pos.begin() + (t + 1) * N * D);
      if (!rot.empty()) fr.rotation.assign(rot.begin() + t * N * R, rot.begin() + (t + 1) * N * R);
    }
    for (const std::string& name : list_names(c, f, g)) {
      if (name == "box" || name == "position" || name == "rotation" || name == "radius") continue;
      std::vector<hsize_t> vd;
      auto v = read_dataset<double>(c, f, g + "/" + name + "/value", &vd);
      if (vd.size() != 2 || vd[0] != T || vd[1] != N) c.fail("particle field " + name + " has the wrong shape");
      for (hsize_t t = 0; t < T; ++t)
        m.frames[t].particle_fields[name].assign(v.begin() + t * N, v.begin() + (t + 1) * N);
    }
    if (exists(f, kContacts) && T > 0) {
      const std::string cg = kContacts;
      auto offset = read_dataset<std::int64_t>(c, f, cg + "/offset");
      if (offset.size() != T + 1 || offset.front() != 0) c.fail("contacts/offset has the wrong length");
      auto ci = read_dataset<int>(c, f, cg + "/i");
      auto cj = read_dataset<int>(c, f, cg + "/j");
      std::vector<hsize_t> shd, ftd;
      auto cs = read_dataset<int>(c, f, cg + "/shift", &shd);
      auto fnv = read_dataset<double>(c, f, cg + "/normal_force");
      auto ftv = read_dataset<double>(c, f, cg + "/tangential_force", &ftd);
      auto sl = read_dataset<std::uint8_t>(c, f, cg + "/sliding");
      const hsize_t M = ci.size();
      if (cj.size() != M || cs.size() != M * D || fnv.size() != M || ftv.size() != M * D || sl.size() != M)
        c.fail("contact arrays differ in length");
      for (hsize_t t = 0; t < T; ++t)
        if (offset[t + 1] < offset[t] || static_cast<hsize_t>(offset[t + 1]) > M)
          c.fail("contacts/offset is not monotonic or exceeds the contact count");
      std::map<std::string, std::vector<double>> fields;
      for (const std::string& name : list_names(c, f, cg)) {
        if (name == "offset" || name == "step" || name == "time" || name == "i" || name == "j" || name == "shift" ||
            name == "normal_force" || name == "tangential_force" || name == "sliding")
          continue;
        fields[name] = read_dataset<double>(c, f, cg + "/" + name);
        if (fields[name].size() != M) c.fail("contact field " + name + " has the wrong length");
      }
      for (hsize_t t = 0; t < T; ++t) {
        Frame& fr = m.frames[t];
        const auto b = offset[t], e = offset[t + 1];
        fr.contact_i.assign(ci.begin() + b, ci.begin() + e);
        fr.contact_j.assign(cj.begin() + b, cj.begin() + e);
        fr.contact_shift.assign(cs.begin() + b * D, cs.begin() + e * D);
        fr.normal_force.assign(fnv.begin() + b, fnv.begin() + e);
        fr.tangential_force.assign(ftv.begin() + b * D, ftv.begin() + e * D);
        fr.sliding.assign(sl.begin() + b, sl.begin() + e);
        for (auto& [name, v] : fields) fr.contact_fields[name].assign(v.begin() + b, v.begin() + e);
      }
    }
  }

  for (const std::string& name : list_names(c, f, "/observables")) {
    const std::string base = "/observables/" + name;
    Series s;
    std::vector<hsize_t> vd;
    s.step = read_dataset<std::int64_t>(c, f, base + "/step");
    s.time = read_dataset<double>(c, f, base + "/time");
    s.value = read_dataset<double>(c, f, base + "/value", &vd);
    if (vd.empty() || vd[0] != s.step.size() || s.time.size() != s.step.size())
      c.fail("observable " + name + " has inconsistent lengths");
    s.shape.assign(vd.begin() + 1, vd.end());
    m.observables[name] = std::move(s);
  }
  for (const std::string& tname : list_names(c, f, "/tables")) {
    for (const std::string& col : list_names(c, f, "/tables/" + tname))
      m.tables[tname][col] = read_dataset<double>(c, f, "/tables/" + tname + "/" + col);
  }
  return m;
}

// The HDF5 library can crash (segfault in its heap code) on a maliciously or accidentally
// corrupted file, which no check of ours can prevent. So a file is first read in a forked child:
// if the child dies, or takes more than a minute, the file is refused with a one-line error and
// the tool itself never crashes. Only then is it read for real.
FileModel read_file(const fs::path& path) {
  int fds[2];
  if (::pipe(fds) != 0) return read_file_unguarded(path);
  std::fflush(nullptr);
  const pid_t pid = ::fork();
  if (pid < 0) {
    ::close(fds[0]);
    ::close(fds[1]);
    return read_file_unguarded(path);
  }
  if (pid == 0) {
    ::close(fds[0]);
    ::alarm(60);
    int code = 0;
    std::string msg;
    try {
      (void)read_file_unguarded(path);
    } catch (const std::exception& e) {
      code = 3;
      msg = e.what();
    }
    if (!msg.empty()) {
      ssize_t w = ::write(fds[1], msg.data(), msg.size());
      (void)w;
    }
    ::close(fds[1]);
    ::_exit(code);
  }
  ::close(fds[1]);
  std::string msg;
  char buf[512];
  ssize_t got;
  while ((got = ::read(fds[0], buf, sizeof buf)) > 0) msg.append(buf, got);
  ::close(fds[0]);
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  if (WIFSIGNALED(status)) {
    if (WTERMSIG(status) == SIGALRM) throw InputError(path.string() + ": reading timed out (corrupt HDF5 file?)");
    throw InputError(path.string() + ": corrupt HDF5 file (the HDF5 library failed reading it, signal " +
                     std::to_string(WTERMSIG(status)) + ")");
  }
  if (WIFEXITED(status) && WEXITSTATUS(status) != 0) {
    if (msg.empty()) msg = path.string() + ": unreadable file";
    throw InputError(msg);
  }
  return read_file_unguarded(path);
}

}  // namespace granular::io
