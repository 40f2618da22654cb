// Run-file layout of deform: rows, snapshots, the resume cursor and the options check, through a
// real write/read of the HDF5 file (no engine needed).
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>

#include "granular/deform/run_file.hpp"

using namespace granular;
using namespace granular::deform;
namespace fs = std::filesystem;

namespace {

fs::path temp_path(const std::string& name) {
  return fs::temp_directory_path() / ("granular_test_deform_" + std::to_string(::getpid()) + "_" + name);
}

State<2> tiny_state() {
  State<2> s;
  s.box = Box<2>(Mat<2>{{4.0, 0.0}, {0.3, 4.0}});
  s.radius = {1.0, 0.9};
  s.position = {Vec<2>(0.5, 0.5), Vec<2>(2.3 + 1.0 / 3.0, 0.7)};
  s.rotation = {Rot<2>::Constant(0.1), Rot<2>::Constant(-1.0 / 7.0)};
  Contact<2> c;
  c.i = 0;
  c.j = 1;
  c.shift = IVec<2>(0, 0);
  c.normal_force = 1.0 / 3.0 * 1e-4;
  c.tangential_force = Vec<2>(1e-6 / 3.0, -2e-6 / 7.0);
  c.sliding = true;
  s.contacts = {c};
  return s;
}

Row<2> row(std::int64_t step, double time) {
  Row<2> r;
  r.step = step;
  r.time = time;
  r.strain = Mat<2>{{time / 3.0, time}, {0.0, -time / 7.0}};
  r.volumetric_strain = time / 11.0;
  r.measures.stress = Mat<2>{{1e-4, 2e-6}, {2e-6, 3e-5}};
  r.measures.pressure = 6.5e-5;
  r.measures.stress_ratio = 1.0 / 3.0;
  r.measures.z = 4.0 + time;
  r.converged = step != 2;
  r.iterations = static_cast<int>(step) + 3;
  return r;
}

}  // namespace

TEST(RunFile, ObservablesHaveTheDocumentedNamesAndShapes) {
  RunRecorder<3> rec(io::FileModel{});
  for (const char* n : {"strain", "stress", "pressure", "stress_ratio", "volumetric_strain", "solid_fraction",
                        "coordination", "coordination_nonrattler", "rattlers", "sliding_fraction", "fabric",
                        "iterations", "solver_iterations", "residual", "converged", "cuts"}) {
    ASSERT_TRUE(rec.model().observables.count(n)) << n;
  }
  EXPECT_EQ(rec.model().observables.at("stress").shape, (std::vector<std::size_t>{3, 3}));
  EXPECT_TRUE(rec.model().observables.at("pressure").shape.empty());
  EXPECT_EQ(rec.model().kind, "run");
}

TEST(RunFile, CheckpointRoundTripIsExactAndDropsLaterRows) {
  const State<2> s = tiny_state();
  io::FileModel base;
  base.radius = s.radius;
  DeformOptions o;
  o.mode = Mode::kSimpleShear;
  base.parameters = option_parameters(o, 2);
  RunRecorder<2> rec(base);
  Cursor<2> c;
  c.volume0 = 16.0 / 3.0;
  rec.add_row(row(0, 0.0));
  rec.add_snapshot(s, c);
  for (int k = 1; k <= 3; ++k) rec.add_row(row(k, k * 1e-4 / 3.0));
  c.step = 3;
  c.time = 3 * 1e-4 / 3.0;
  c.strain = row(3, c.time).strain;
  c.substep_fraction = 0.125;
  c.nonconverged = 1;
  rec.add_snapshot(s, c);
  rec.add_snapshot(s, c);  // same step again: replaces, does not duplicate
  EXPECT_EQ(rec.model().frames.size(), 2u);
  rec.add_row(row(4, 4e-4 / 3.0));  // a row after the snapshot (as if killed before the next one)
  rec.model().complete = false;

  const fs::path p = temp_path("ckpt.h5");
  io::write_file(p, rec.model(), {true});
  io::FileModel back = io::read_file(p);
  fs::remove(p);
  EXPECT_FALSE(back.complete);
  const ResumePoint<2> rp = resume_point<2>(back, "ckpt.h5");
  EXPECT_EQ(rp.cursor.step, 3);
  EXPECT_EQ(rp.cursor.time, c.time);  // exact
  EXPECT_EQ(rp.cursor.strain, c.strain);
  EXPECT_EQ(rp.cursor.volume0, c.volume0);
  EXPECT_EQ(rp.cursor.substep_fraction, 0.125);
  EXPECT_EQ(rp.cursor.nonconverged, 1);
  for (const auto& [n, ser] : rp.model.observables) {
    EXPECT_EQ(ser.rows(), 4u) << n;  // rows 0..3, row 4 dropped
    EXPECT_EQ(ser.step.back(), 3) << n;
  }
  EXPECT_EQ(rp.model.observables.at("converged").value[2], 0.0);
  EXPECT_EQ(rp.model.observables.at("strain").value[3 * 4 + 1], c.time);
  // The state comes back bit for bit, contact history included.
  ASSERT_EQ(rp.state.size(), 2);
  for (int i = 0; i < 2; ++i) {
    EXPECT_EQ(rp.state.position[i], s.position[i]);
    EXPECT_EQ(rp.state.rotation[i], s.rotation[i]);
  }
  EXPECT_EQ(rp.state.box.edges(), s.box.edges());
  ASSERT_EQ(rp.state.contacts.size(), 1u);
  EXPECT_EQ(rp.state.contacts[0].normal_force, s.contacts[0].normal_force);
  EXPECT_EQ(rp.state.contacts[0].tangential_force, s.contacts[0].tangential_force);
  EXPECT_TRUE(rp.state.contacts[0].sliding);
}

TEST(RunFile, ResumeRefusesOtherFiles) {
  io::FileModel m;
  m.kind = "state";
  m.dim = 2;
  EXPECT_THROW(resume_point<2>(m, "x.h5"), io::InputError);
  m.kind = "run";
  EXPECT_THROW(resume_point<2>(m, "x.h5"), io::InputError);  // no cursor
  m.dim = 3;
  EXPECT_THROW(resume_point<2>(m, "x.h5"), io::InputError);  // wrong dimension
}

TEST(RunFile, OptionsMismatchNamesTheFlag) {
  DeformOptions a;
  DeformOptions b = a;
  EXPECT_EQ(options_mismatch(option_parameters(a, 3), option_parameters(b, 3)), "");
  b.strain = 0.5;  // may change on resume (extend the run)
  b.strict = true;
  EXPECT_EQ(options_mismatch(option_parameters(a, 3), option_parameters(b, 3)), "");
  b.mechanics.mu = 0.3;
  EXPECT_NE(options_mismatch(option_parameters(a, 3), option_parameters(b, 3)).find("--mu"), std::string::npos);
  b = a;
  b.snapshot_every = 7;
  EXPECT_NE(options_mismatch(option_parameters(a, 3), option_parameters(b, 3)).find("--snapshot-every"),
            std::string::npos);
  b = a;
  b.mechanics.predictor = 0.25;
  EXPECT_NE(options_mismatch(option_parameters(a, 3), option_parameters(b, 3)).find("--predictor"), std::string::npos);
}

// A file written before --predictor existed ran with the affine start: it resumes with
// --predictor 0, and names the flag otherwise.
TEST(RunFile, OptionsAddedLaterMatchTheirValueBefore) {
  DeformOptions a;
  auto stored = option_parameters(a, 3);
  stored.erase("predictor");
  DeformOptions b = a;
  b.mechanics.predictor = 0.0;
  EXPECT_EQ(options_mismatch(stored, option_parameters(b, 3)), "");
  EXPECT_NE(options_mismatch(stored, option_parameters(a, 3)).find("--predictor: not recorded"), std::string::npos);
}

TEST(DeformOptions, ValidateNamesTheOption) {
  DeformOptions o;
  o.strain = -1;
  try {
    o.validate();
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("--strain"), std::string::npos);
  }
  o = DeformOptions{};
  o.mechanics.mu = -0.1;
  EXPECT_THROW(o.validate(), std::invalid_argument);
  o = DeformOptions{};
  o.increment = 0;
  EXPECT_THROW(o.validate(), std::invalid_argument);
  o = DeformOptions{};
  o.snapshot_every = 0;
  EXPECT_THROW(o.validate(), std::invalid_argument);
  EXPECT_EQ(default_pressure(2), 6e-5);
  EXPECT_EQ(default_pressure(3), 4e-5);
  for (const auto& [m, n] : kModeNames) EXPECT_EQ(mode_from_string(n), m);
  EXPECT_FALSE(mode_from_string("shear"));
}

TEST(DeformControl, SignsAndModes) {
  const double P = 4e-5;
  auto t = control_for<3>(Mode::kTriaxial, 1e-3, P);
  EXPECT_EQ(t.imposed(2, 2), -1e-3);   // axial compression
  EXPECT_EQ(t.controlled.size(), 2u);  // sigma_xx, sigma_yy held separately
  auto tm = control_for<3>(Mode::kTriaxialMeanPressure, 1e-3, P);
  EXPECT_EQ(tm.controlled.size(), 1u);
  auto ss = control_for<2>(Mode::kSimpleShear, 1e-3, P);
  EXPECT_EQ(ss.imposed(0, 1), 1e-3);  // x moves with y
  auto s3 = control_for<3>(Mode::kSimpleShear, 1e-3, P);
  EXPECT_EQ(s3.imposed(0, 2), 1e-3);  // x moves with z
  auto iso = control_for<3>(Mode::kTriaxial, 0.0, P);
  EXPECT_TRUE(iso.imposed.isZero());
  EXPECT_EQ(iso.controlled.size(), 6u);  // sigma_aa = P and sigma_ab = 0: hydrostatic start
}
