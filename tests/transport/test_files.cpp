// The conduct and rdf tools' library functions over in-memory files: layout of the results,
// frame alignment, snapshot selection, errors; and a round trip through the HDF5 writer.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <sstream>

#include "granular/neighbors.hpp"
#include "granular/transport/files.hpp"

using namespace granular;
using namespace granular::transport;

namespace {

// A run-like file: simple cubic lattice (touching, R = 1) in `frames` frames whose cell is
// stretched along z by 0, 1, 2 ... percent, contacts carrying normal force f_nd.
io::FileModel cubic_run(int reps, int frames, double f_nd) {
  io::FileModel m;
  m.kind = "run";
  m.dim = 3;
  m.parameters["pressure"] = "4e-05";
  for (int t = 0; t < frames; ++t) {
    State<3> s;
    s.box = Box<3>(Mat<3>::Identity() * 2.0 * reps);
    for (int k = 0; k < reps; ++k)
      for (int j = 0; j < reps; ++j)
        for (int i = 0; i < reps; ++i) s.position.push_back(2.0 * Vec<3>(i, j, k));
    s.radius.assign(s.position.size(), 1.0);
    s.rotation.assign(s.position.size(), Rot<3>::Zero());
    BruteForceSearch<3> search;
    std::vector<Pair<3>> pairs;
    search.find(s.box, s.position, s.radius, 1e-6, pairs);
    for (const auto& p : pairs) s.contacts.push_back({p.i, p.j, p.shift, f_nd * (1 + t), Vec<3>::Zero(), false});
    s.step = 10 * t;
    s.time = 0.01 * t;
    m.radius = s.radius;
    m.frames.push_back(io::to_frame(s, false));
  }
  return m;
}

}  // namespace

TEST(ConductFile, ObservablesAlignedWithFramesAndFieldsPresent) {
  const io::FileModel in = cubic_run(3, 3, 1e-4);
  ConductOptions o;
  o.law = LawKind::kConstant;
  o.resistance_ohm = 2.0;
  o.material.radius_m = 1e-3;
  int calls = 0;
  const io::FileModel out = conduct_file(o, in, {}, [&](int, int) { ++calls; });
  EXPECT_EQ(calls, 3);
  EXPECT_EQ(out.kind, "conductivity");
  ASSERT_EQ(out.frames.size(), 3u);
  const auto& k = out.observables.at("conductivity_exact");
  ASSERT_EQ(k.rows(), 3u);
  EXPECT_EQ(k.step, (std::vector<std::int64_t>{0, 10, 20}));
  EXPECT_DOUBLE_EQ(k.time[2], 0.02);
  EXPECT_EQ(k.shape, (std::vector<std::size_t>{3, 3}));
  for (std::size_t t = 0; t < 3; ++t) {
    EXPECT_NEAR(k.value[9 * t + 8], 250.0, 1e-6);  // simple cubic: 1/(2 R R_c) in S/m
    EXPECT_NEAR(out.observables.at("conductivity_exact_reduced").value[9 * t + 0], 0.5, 1e-9);
    EXPECT_EQ(out.observables.at("spanning_cluster_particles").value[t], 27.0);
    EXPECT_EQ(out.observables.at("spanning_rank").value[t], 3.0);
    EXPECT_EQ(out.observables.at("solver_converged").value[t], 1.0);
  }
  const auto& f = out.frames[1];
  EXPECT_EQ(f.contact_fields.at("current").size(), f.contact_count());
  EXPECT_EQ(f.contact_fields.at("conductance").size(), f.contact_count());
  EXPECT_EQ(f.particle_fields.at("potential").size(), 27u);
  EXPECT_EQ(f.particle_fields.at("cluster_rank").size(), 27u);
  EXPECT_EQ(out.parameters.at("nondim_pressure_source"), "input parameter 'pressure'");
  EXPECT_EQ(out.radius.size(), 27u);
}

TEST(ConductFile, HertzForcesScaleAndTableRangeIsChecked) {
  const io::FileModel in = cubic_run(2, 2, 1e-4);
  ConductOptions o;
  o.law = LawKind::kHertz;
  const io::FileModel out = conduct_file(o, in, {});
  // Uniform loads: every contact has the Hertz resistance at f = 1e-4 (1 + t) F0.
  const double F0 = 1e5 * 1.39e-3 * 1.39e-3 / 4e-5;
  const HertzLaw h;
  EXPECT_NEAR(out.observables.at("mean_contact_resistance").value[1], h.resistance(2e-4 * F0, 1.39e-3, 1.39e-3), 1e-9);
  EXPECT_NEAR(out.frames[0].contact_fields.at("load")[0], 1e-4 * F0, 1e-12);
  // A table that does not reach the loads is an error naming the frame, unless extrapolating.
  o.law = LawKind::kTable;
  o.table.load_n = {1e-3, 1e-2};
  o.table.resistance_ohm = {10.0, 5.0};
  EXPECT_THROW(conduct_file(o, in, {}), OutOfRangeError);
  o.extrapolate = true;
  EXPECT_NO_THROW(conduct_file(o, in, {}));
  o.table.resistance_ohm = {5.0, 10.0};
  EXPECT_THROW(conduct_file(o, in, {}), TableError);
}

TEST(ConductFile, PressureFallsBackToThePaperDefault) {
  io::FileModel in = cubic_run(2, 1, 1e-4);
  in.parameters.clear();
  ConductOptions o;
  EXPECT_EQ(resolve_nondim_pressure(o, in).first, 4e-5);
  EXPECT_EQ(resolve_nondim_pressure(o, in).second, "paper default");
  o.nondim_pressure = 1e-3;
  EXPECT_EQ(resolve_nondim_pressure(o, in).first, 1e-3);
  o.resistance_ohm = -1;
  EXPECT_THROW(o.validate(), std::invalid_argument);
}

TEST(RdfFile, SnapshotsTablesAndErrors) {
  const io::FileModel a = cubic_run(4, 3, 1e-4), b = cubic_run(4, 2, 1e-4);
  RdfOptions o;
  o.rmax = 1.9;  // the cell is 8 wide: half is 4 = 2 mean diameters
  o.bins = 19;
  o.snapshot = SnapshotSelection::parse("all");
  RdfRun run(o);
  run.add("a", a);
  run.add("b", b);
  EXPECT_EQ(run.snapshots(), 5);
  const io::FileModel m = run.model({});
  const auto& t = m.tables.at("rdf");
  for (const char* c : {"r", "r_lower", "r_upper", "g", "g_stderr", "counts", "coordination"})
    EXPECT_EQ(t.at(c).size(), 19u);
  // Simple cubic shells at 1 and sqrt2 diameters: 6 and 12 neighbours; identical snapshots -> stderr 0.
  EXPECT_DOUBLE_EQ(t.at("coordination")[10], 6.0);
  EXPECT_DOUBLE_EQ(t.at("coordination")[14], 18.0);
  EXPECT_EQ(t.at("g_stderr")[10], 0.0);
  EXPECT_EQ(m.parameters.at("polydisperse"), "false");
  EXPECT_EQ(SnapshotSelection::parse("-1").frames(3, "x"), std::vector<int>{2});
  EXPECT_THROW(SnapshotSelection::parse("5").frames(3, "x"), std::invalid_argument);
  EXPECT_THROW(SnapshotSelection::parse("lst"), std::invalid_argument);
  o.rmax = 2.5;
  RdfRun too_far(o);
  EXPECT_THROW(too_far.add("a", a), RangeError);
  std::ostringstream csv;
  write_table_csv(csv, t, {"r", "g", "g_stderr"});
  EXPECT_EQ(csv.str().substr(0, 11), "r,g,g_stder");
}

// Round trip through the real writer and reader, so the layout is what h5py will see. With
// GRANULAR_KEEP_TEST_FILES set, the input is left in the temp dir for trying the tools by hand.
TEST(ConductFile, WritesAndReadsBack) {
  const auto dir = std::filesystem::temp_directory_path() / "granular_test_transport";
  std::filesystem::create_directories(dir);
  const io::FileModel in = cubic_run(3, 2, 1e-4);
  io::write_file(dir / "cubic.h5", in, {true});
  ConductOptions o;
  const io::FileModel out = conduct_file(o, io::read_file(dir / "cubic.h5"), {});
  io::write_file(dir / "cubic-k.h5", out, {true});
  const io::FileModel back = io::read_file(dir / "cubic-k.h5");
  EXPECT_EQ(back.kind, "conductivity");
  EXPECT_EQ(back.observables.at("conductivity_exact").value, out.observables.at("conductivity_exact").value);
  EXPECT_EQ(back.frames[1].contact_fields.at("current"), out.frames[1].contact_fields.at("current"));
  if (!std::getenv("GRANULAR_KEEP_TEST_FILES")) std::filesystem::remove_all(dir);
}
