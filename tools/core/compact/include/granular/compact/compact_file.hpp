#pragma once
// The compaction's record in a state file: the history (observables compaction_<name>, one row
// per increment), the run's counters (parameters), and a checkpoint's cursor (parameters
// checkpoint_<name>, plus the state before the compression when it stopped within a relaxation),
// so that `compact --resume` repeats the uninterrupted run bit for bit.
#include <string>

#include "granular/io.hpp"
#include "granular/mechanics/compact.hpp"

namespace granular::compact_file {

/// The history and the counters of `r` into `m`.
template <int D>
void add_history(io::FileModel& m, const mechanics::CompactResult<D>& r);
/// A checkpoint's cursor into `m`'s parameters.
void add_cursor(io::FileModel& m, const mechanics::CompactCursor& c);
/// What a checkpoint file holds besides its state: the history so far, the counters and the
/// cursor. Throws io::InputError naming `file` and what is missing or inconsistent.
template <int D>
mechanics::CompactResume<D> resume_of(const io::FileModel& m, const std::string& file);

}  // namespace granular::compact_file
