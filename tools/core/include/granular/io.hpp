#pragma once
// State and run files: one HDF5 file per state or run, laid out as H5MD 1.1 (README, "File
// format"). This header and io.cpp are the only places that know dataset names; only io.cpp
// includes HDF5. Tools build a FileModel in memory and write it atomically (temporary name in
// the same directory, then rename), so an output path either does not exist or holds a
// complete, readable file.
#include <cstdint>
#include <filesystem>
#include <map>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "granular/parameter.hpp"
#include "granular/state.hpp"

namespace granular::io {

/// Version of our layout inside the H5MD container (root attribute `granular_schema`). Version 2
/// stores each /parameters value as its own type (parameter.hpp); version 1 stored text. Both read.
inline constexpr int kSchemaVersion = 2;
inline constexpr int kOldestSchemaVersion = 1;

/// A file that cannot be read as one of ours: missing, not HDF5, truncated, wrong schema,
/// wrong dimension, or physically invalid content (NaN, negative radius, singular cell...).
struct InputError : std::runtime_error {
  using std::runtime_error::runtime_error;
};
/// An output that cannot be written: exists without --force, unwritable directory, full disk.
struct OutputError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// Who made a file, and from what.
struct Provenance {
  std::string tool;
  std::string version;                         // project version
  std::string git_describe;                    // `git describe` of the source tree at build time
  std::string command_line;                    // argv joined with spaces (shell-quoted where needed)
  std::string options_json;                    // the effective options, after defaults
  std::vector<std::string> parents;            // input files
  std::vector<std::string> parent_provenance;  // each parent's own provenance, as JSON
};

/// A time series (H5MD time-dependent element): T rows, each of shape `shape` (empty = scalar).
struct Series {
  std::vector<std::int64_t> step;
  std::vector<double> time;
  std::vector<std::size_t> shape;
  std::vector<double> value;  // row-major, T * prod(shape)
  std::size_t row_size() const;
  std::size_t rows() const { return step.size(); }
  void append(std::int64_t s, double t, const std::vector<double>& row);
};

/// One snapshot of the particles and their contacts, dimension-independent.
struct Frame {
  std::int64_t step = 0;
  double time = 0.0;
  std::vector<double> edges;     // D*D, row-major, rows = cell vectors
  std::vector<double> position;  // N*D
  std::vector<double> rotation;  // N*R (R = 1 in 2D, 3 in 3D), or empty when not tracked
  std::vector<int> contact_i, contact_j;
  std::vector<int> contact_shift;                              // M*D
  std::vector<double> normal_force;                            // M
  std::vector<double> tangential_force;                        // M*D
  std::vector<std::uint8_t> sliding;                           // M
  std::map<std::string, std::vector<double>> particle_fields;  // each N values
  std::map<std::string, std::vector<double>> contact_fields;   // each M values
  std::size_t contact_count() const { return contact_i.size(); }
};

/// The whole content of a file, as tools build it before writing.
struct FileModel {
  std::string kind;  // "state", "run", "conductivity", "rdf", ...
  int dim = 3;
  bool complete = true;  // false while a long run is still checkpointing into it
  Provenance provenance;
  std::vector<double> radius;  // N (time-independent)
  std::vector<Frame> frames;
  std::map<std::string, Series> observables;
  Parameters parameters;  // /parameters attributes, each of its own type
  std::string rng_state;  // generator state to resume exactly
  /// Column tables, e.g. the rdf: /tables/<name>/<column>, all columns the same length.
  std::map<std::string, std::map<std::string, std::vector<double>>> tables;

  int n_particles() const { return static_cast<int>(radius.size()); }
};

struct WriteOptions {
  bool force = false;               // replace an existing complete file
  bool replace_incomplete = false;  // replace an existing file whose `complete` flag is 0 (resume)
};

/// Write atomically. Throws OutputError if `path` exists and may not be replaced, or if writing
/// fails (the temporary file is removed; nothing at `path` changes).
void write_file(const std::filesystem::path& path, const FileModel& model, const WriteOptions& opt = {});

/// Read a whole file. Throws InputError with a one-line reason naming the file.
FileModel read_file(const std::filesystem::path& path);

/// Cheap checks before a tool starts work: output must not exist (unless force) and its
/// directory must be writable. Throws OutputError.
void check_output_path(const std::filesystem::path& path, const WriteOptions& opt = {});

/// Convert between the in-memory State and a Frame (radius lives in the FileModel).
template <int D>
Frame to_frame(const State<D>& s, bool with_rotation);
template <int D>
State<D> to_state(const FileModel& m, int frame_index);
/// The state in frame `frame_index` (negative counts from the end: -1 is the last frame),
/// validated: finite positions, positive radii, a non-singular cell, no overlap deeper than
/// `max_overlap` times the smaller radius. Throws InputError.
/// The default limit (kMaxOverlap) must pass every state the tools write at the pressures they
/// accept: at the softest tested P R / k_n = 1e-2 the mean overlap is ~0.02 R and the largest
/// 3-7x that (0.0596 R was measured), so 0.05 refused compact's own output. 0.25 still refuses
/// hand-edited files with particles inside each other.
inline constexpr double kMaxOverlap = 0.25;
AnyState read_state(const std::filesystem::path& path, int frame_index = -1, double max_overlap = kMaxOverlap);
/// The same checks on an in-memory model (used by read_state and the tests).
AnyState state_from_model(const FileModel& m, const std::string& name, int frame_index = -1,
                          double max_overlap = kMaxOverlap);

/// A FileModel holding one state as its only frame.
template <int D>
FileModel model_from_state(const State<D>& s, const std::string& kind, const Provenance& prov, bool with_rotation);

}  // namespace granular::io
