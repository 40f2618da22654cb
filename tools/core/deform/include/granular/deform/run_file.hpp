#pragma once
// The run file of `deform` as an in-memory io::FileModel (kind "run"): one row per increment in
// /observables, snapshots as frames of the particle trajectory, options and the resume cursor in
// /parameters. The names of the observables live here (and in analysis/, the Python twin):
//
//   strain [D][D], stress [D][D], pressure, stress_ratio, volumetric_strain, solid_fraction,
//   coordination, coordination_nonrattler, rattlers, sliding_fraction, fabric [D][D],
//   iterations, solver_iterations, residual, converged, cuts
//   (+ contacts, max_overlap, stress_error, substeps: diagnostics)
//
// every one an H5MD series with step = increment number and time = accumulated control strain;
// with adaptive increments also increment, error_estimate, rejected_increments.
// With --moduli the tool adds the elastic moduli of each snapshot, series of their own with one
// row per frame (granular/compact/moduli_series.hpp).
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "granular/deform/deform.hpp"
#include "granular/io.hpp"

namespace granular::deform {

/// The observable names every run file holds, in the documented order.
const std::vector<std::string>& observable_names();

/// The series a run with adaptive increments adds: the control strain asked of each increment,
/// its error estimate and the larger tries of it undone (increment_control.hpp).
const std::vector<std::string>& adaptive_observable_names();

/// Every field of a run's options but the engine's (mechanics::to_json), for the provenance.
nlohmann::json to_json(const DeformOptions& o, int dim);

/// The /parameters entries that describe the options of a run (compared on --resume); `moduli`:
/// the tool computes the elastic moduli at every snapshot (--moduli), which adds series to the file.
io::Parameters option_parameters(const DeformOptions& o, int dim, bool moduli = false);

/// "" if a run with `now` may continue one made with `stored`, else the first difference
/// ("--mu: file has 0.3, command line 0.5"). --strain, --strict and threads may change.
std::string options_mismatch(const io::Parameters& stored, const io::Parameters& now);

/// Builds the run file: add rows and snapshots as the run goes; `model()` is what gets written.
template <int D>
class RunRecorder {
 public:
  /// Start from `base` (kind, dim, radius, provenance, parameters filled by the caller).
  explicit RunRecorder(io::FileModel base);
  /// Append one row of observables.
  void add_row(const Row<D>& row);
  /// Add a snapshot frame (replacing one of the same step) and record the cursor to resume from it.
  void add_snapshot(const State<D>& state, const Cursor<D>& cursor);
  io::FileModel& model() { return model_; }
  const io::FileModel& model() const { return model_; }

 private:
  io::FileModel model_;
};

/// Where an incomplete run file can be continued from: its last snapshot.
template <int D>
struct ResumePoint {
  State<D> state;  // the last snapshot, with its contact history
  Cursor<D> cursor;
  io::FileModel model;  // the file content truncated to that snapshot (no later rows)
};

/// Resume point of a run file. Throws io::InputError if it is not a deform run of dimension D
/// or holds no resume cursor.
template <int D>
ResumePoint<D> resume_point(io::FileModel model, const std::string& name);

}  // namespace granular::deform
