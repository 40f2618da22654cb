// Adaptive increments in a run (deform.cpp with increment_control.hpp): they land on the snapshot
// strains, meet the estimate they were sized by, undo and redo what is too large, resume bit for
// bit, and leave fixed-increment runs as they were.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <unistd.h>

#include "fixtures.hpp"
#include "granular/deform/run_file.hpp"
#include "granular/io.hpp"

using namespace granular;
using namespace granular::deform;
using granular::deform_test::packing;

namespace {

DeformOptions adaptive_triaxial(double mu, double tolerance) {
  DeformOptions o;
  o.mechanics.mu = mu;
  o.mechanics.tolerance = 1e-4;
  o.strain = 0.006;
  o.adaptive = IncrementControl{};
  o.adaptive->tolerance = tolerance;
  o.snapshot_strain = 0.002;
  return o;
}

std::vector<double> snapshot_times(const DeformOptions& o, State<3> s, DeformResult<3>* out = nullptr) {
  std::vector<double> t;
  Observer<3> obs;
  obs.snapshot = [&](const State<3>&, const Cursor<3>& c, SnapshotKind) { t.push_back(c.time); };
  auto r = run_deform<3>(o, s, obs);
  if (out) *out = std::move(r);
  return t;
}

}  // namespace

// Frames fall on the multiples of the snapshot strain, exactly (to round-off), however the
// increments grew and shrank; every accepted increment either meets reject_factor x tolerance or
// sits at the smallest size; the rows' increments add up to the strain.
TEST(AdaptiveIncrements, LandOnTheSnapshotStrainsAndMeetTheirEstimate) {
  for (double mu : {0.0, 0.5}) {
    SCOPED_TRACE("mu " + std::to_string(mu));
    const DeformOptions o = adaptive_triaxial(mu, 0.05);
    DeformResult<3> r;
    const auto t = snapshot_times(o, packing<3>({48, 1}), &r);
    ASSERT_TRUE(r.reached) << r.message;
    ASSERT_EQ(t.size(), 4u);  // initial, 0.002, 0.004, 0.006
    for (int k = 0; k < 4; ++k) EXPECT_NEAR(t[k], 0.002 * k, 1e-15);
    double sum = 0.0, smallest = 1.0, largest = 0.0;
    for (std::size_t k = 1; k < r.rows.size(); ++k) {
      const auto& row = r.rows[k];
      sum += row.increment;
      if (row.converged)
        EXPECT_TRUE(row.error_estimate <= o.adaptive->reject_factor * o.adaptive->tolerance ||
                    row.increment <= o.adaptive->min_increment * (1 + 1e-9))
            << "row " << row.step << ": estimate " << row.error_estimate << " at " << row.increment;
      smallest = std::min(smallest, row.increment);
      largest = std::max(largest, row.increment);
    }
    EXPECT_NEAR(sum, o.strain, 1e-15);
    EXPECT_GT(largest, 1.5 * smallest) << "the increments did not adapt";
  }
}

// A tolerance the first tries cannot meet: they are undone and redone smaller, and each redone
// increment is what the run would have done had it tried that size first (the undo restores the
// state and the predictor memory exactly).
TEST(AdaptiveIncrements, TooLargeIsUndoneAndRedoneSmaller) {
  DeformOptions o = adaptive_triaxial(0.5, 0.005);
  o.adaptive->first_increment = 2e-3;
  o.strain = 0.002;
  o.snapshot_strain.reset();
  DeformResult<3> r;
  snapshot_times(o, packing<3>({48, 1}), &r);
  ASSERT_TRUE(r.reached) << r.message;
  ASSERT_GT(r.rejected, 0);
  ASSERT_GE(r.rows.size(), 2u);
  EXPECT_GT(r.rows[1].rejected, 0);
  EXPECT_LT(r.rows[1].increment, 2e-3);
  // The first accepted increment, tried at its size from the start.
  DeformOptions direct = o;
  direct.adaptive->first_increment = r.rows[1].increment;
  direct.strain = r.rows[1].time;
  DeformResult<3> d;
  snapshot_times(direct, packing<3>({48, 1}), &d);
  ASSERT_GE(d.rows.size(), 2u);
  EXPECT_EQ(d.rows[1].rejected, 0);
  EXPECT_EQ(d.rows[1].measures.stress, r.rows[1].measures.stress);
  EXPECT_EQ(d.rows[1].volumetric_strain, r.rows[1].volumetric_strain);
}

// Resumed from a checkpoint file at a snapshot, an adaptive run takes the same increments and
// reaches the same states, bit for bit (the next increment's size is in the cursor).
TEST(AdaptiveIncrements, ResumeIsBitForBit) {
  const DeformOptions o = adaptive_triaxial(0.5, 0.05);
  const State<3>& s0 = packing<3>({48, 1});
  State<3> full = s0;
  const auto ref = run_deform<3>(o, full);
  ASSERT_TRUE(ref.reached) << ref.message;

  io::FileModel base;
  base.radius = s0.radius;
  base.parameters = option_parameters(o, 3);
  RunRecorder<3> rec(base);
  io::FileModel checkpoint;
  Observer<3> obs;
  obs.increment = [&](const Row<3>& r) { rec.add_row(r); };
  obs.snapshot = [&](const State<3>& st, const Cursor<3>& c, SnapshotKind) {
    rec.add_snapshot(st, c);
    if (std::abs(c.time - 0.004) < 1e-12) checkpoint = rec.model();
  };
  State<3> first = s0;
  run_deform<3>(o, first, obs);
  ASSERT_FALSE(checkpoint.frames.empty());
  ASSERT_TRUE(checkpoint.observables.count("increment"));
  checkpoint.complete = false;
  const auto path =
      std::filesystem::temp_directory_path() / ("granular_adaptive_resume_" + std::to_string(::getpid()) + ".h5");
  io::write_file(path, checkpoint, {true});
  auto rp = resume_point<3>(io::read_file(path), path.string());
  std::filesystem::remove(path);
  EXPECT_GT(rp.cursor.next_increment, 0.0);
  State<3> resumed = rp.state;
  const auto res = run_deform<3>(o, resumed, {}, &rp.cursor);
  const std::size_t done = rp.model.observables.at("increment").rows();
  ASSERT_EQ(res.rows.size(), ref.rows.size() - done);
  for (std::size_t k = 0; k < res.rows.size(); ++k) {
    const auto &x = res.rows[k], &y = ref.rows[k + done];
    SCOPED_TRACE("row " + std::to_string(y.step));
    EXPECT_EQ(x.step, y.step);
    EXPECT_EQ(x.time, y.time);
    EXPECT_EQ(x.increment, y.increment);
    EXPECT_EQ(x.error_estimate, y.error_estimate);
    EXPECT_EQ(x.measures.stress, y.measures.stress);
  }
  for (int i = 0; i < full.size(); ++i) EXPECT_EQ(resumed.position[i], full.position[i]);
}

// Fixed increments with --snapshot-strain a multiple of them: the run of --snapshot-every, bit for
// bit (the stops fall on increments already).
TEST(AdaptiveIncrements, FixedIncrementsBySnapshotStrainAreTheRunBySnapshotCount) {
  DeformOptions every;
  every.mechanics.mu = 0.5;
  every.mechanics.tolerance = 1e-4;
  every.strain = 0.003;
  every.increment = 5e-4;
  every.snapshot_every = 2;
  DeformOptions by_strain = every;
  by_strain.snapshot_strain = 1e-3;
  DeformResult<3> a, b;
  const auto ta = snapshot_times(every, packing<3>({48, 1}), &a);
  const auto tb = snapshot_times(by_strain, packing<3>({48, 1}), &b);
  ASSERT_EQ(ta.size(), tb.size());
  ASSERT_EQ(a.rows.size(), b.rows.size());
  for (std::size_t k = 0; k < a.rows.size(); ++k) {
    EXPECT_EQ(a.rows[k].time, b.rows[k].time);
    EXPECT_EQ(a.rows[k].measures.stress, b.rows[k].measures.stress);
  }
}
