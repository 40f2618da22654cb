#pragma once
// The `conduct` and `rdf` tools as library functions over in-memory files (io::FileModel): what
// each tool computes for every frame and how it lays the result out. No file access here; the
// tools' main() read, call and write.
//
// conduct output (kind "conductivity"): the input's frames (cell, positions, contacts) with
//   contact_fields  conductance [S] (0 = open), current [A], load [N]
//   particle_fields potential [V], cluster_rank (winding rank of the particle's cluster; 0 = floating)
// for a mean field of 1 V/m along the last axis (z in 3D, y in 2D), and one observable row per
// frame (same step and time as the input frame):
//   conductivity_exact, conductivity_mean_field, conductivity_mean_field_uniform [D][D] in S/m,
//   conductivity_exact_reduced, conductivity_mean_field_reduced [D][D] (K R Rbar_c, conduct.hpp),
//   mean_contact_resistance [ohm], conducting_contacts, spanning_cluster_particles,
//   spanning_cluster_contacts, spanning_rank, floating_particles, components,
//   kirchhoff_residual, solver_iterations, solver_converged.
// rdf output (kind "rdf"): table "rdf" with columns r, r_lower, r_upper (mean diameters), g,
//   g_stderr, counts (pairs summed over snapshots), coordination (neighbours per particle within
//   r_upper); parameters say rmax, bins, snapshots, polydisperse.
#include <functional>
#include <optional>
#include <ostream>
#include <string>
#include <vector>

#include "granular/io.hpp"
#include "granular/transport/conduct.hpp"
#include "granular/transport/rdf.hpp"
#include "granular/transport/resistance.hpp"

namespace granular::transport {

/// Options of `conduct`, defaults in one place (materials in Material).
struct ConductOptions {
  LawKind law = LawKind::kConstant;
  double resistance_ohm = 1.0;            // constant law R_c
  TableLaw table;                         // table law rows (parsed by the tool from its CSV)
  std::string table_name;                 // the CSV's path, for the record
  bool extrapolate = false;               // table law: extend the end segments log-log
  Material material;                      // Table I defaults
  std::optional<double> nondim_pressure;  // p R / k_n of the run; default: the input's "pressure"
  double bulk_resistance_ohm = 0.0;       // per particle half, radius 1, in series
  ConductionOptions solve;                // solver choice and tolerance

  /// Throws std::invalid_argument naming the option and the bad value.
  void validate() const;
};

/// The nondimensional pressure used for the force scaling and where it came from: the option,
/// the input's parameter "pressure" (written by deform), or the paper's default (4e-5 in 3D,
/// 6e-5 in 2D).
std::pair<double, std::string> resolve_nondim_pressure(const ConductOptions& o, const io::FileModel& input);

/// The resistance model for an input of dimension `dim` with nondimensional pressure p_nd.
ResistanceModel make_resistance_model(const ConductOptions& o, double p_nd, int dim);

/// Run `conduct` over every frame of `input`. `progress(done, total)` is called after each
/// frame. Throws OutOfRangeError naming the frame, std::invalid_argument on bad content.
io::FileModel conduct_file(const ConductOptions& o, const io::FileModel& input, const io::Provenance& prov,
                           const std::function<void(int, int)>& progress = {});

/// Which frames of each input `rdf` uses.
struct SnapshotSelection {
  enum class Kind { kLast, kAll, kIndex } kind = Kind::kLast;
  int index = -1;  // kIndex: 0-based frame, negative counts from the end
  /// Parse "last", "all" or an integer. Throws std::invalid_argument.
  static SnapshotSelection parse(const std::string& text);
  /// The frame indices of a file with `frames` frames. Throws std::invalid_argument if out of range.
  std::vector<int> frames(int frames, const std::string& name) const;
};

/// Options of `rdf`.
struct RdfOptions {
  double rmax = 3.0;  // mean diameters
  int bins = 120;
  SnapshotSelection snapshot;
  void validate() const;
};

/// `rdf` over several inputs, one file at a time so that only one is in memory.
class RdfRun {
 public:
  explicit RdfRun(const RdfOptions& o) : options_(o) { options_.validate(); }
  /// Add the selected frames of one input. Throws RangeError (rmax too large for a cell, naming
  /// the file and frame) or std::invalid_argument (mixed dimensions, no frames).
  void add(const std::string& name, const io::FileModel& model);
  /// The result file (kind "rdf"). Throws std::invalid_argument if nothing was added.
  io::FileModel model(const io::Provenance& prov) const;
  int snapshots() const { return ensemble_ ? ensemble_->snapshots() : 0; }

 private:
  RdfOptions options_;
  int dim_ = 0;
  std::optional<RdfEnsemble> ensemble_;
  std::vector<std::string> inputs_;
};

/// A table as CSV: a header of column names in `order` (then any others), one row per entry.
void write_table_csv(std::ostream& out, const std::map<std::string, std::vector<double>>& table,
                     const std::vector<std::string>& order);

}  // namespace granular::transport
