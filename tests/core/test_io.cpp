// State files: round trip of every field, atomic writes, refusal to overwrite, and one-line
// errors for missing, non-HDF5, truncated, wrong-schema and physically invalid files.
#include <gtest/gtest.h>

#include <fstream>

#include "granular/io.hpp"
#include "granular/pack.hpp"

using namespace granular;
namespace fs = std::filesystem;

namespace {

fs::path tmpdir() {
  fs::path d = fs::temp_directory_path() / ("granular_io_" + std::to_string(::getpid()));
  fs::create_directories(d);
  return d;
}

io::FileModel sample_model() {
  PackOptions o;
  o.n = 30;
  o.phi = 0.2;
  std::mt19937_64 rng(4);
  State<3> s = pack<3>(o, rng);
  s.contacts.push_back({0, 1, IVec<3>(0, 1, -1), 1e-4, Vec<3>(1e-6, 0, 0), true});
  s.rotation[3] = Rot<3>(0.1, 0.2, 0.3);
  io::Provenance p{"test", "0", "abc", "test --x 1", R"({"x":1})", {"in.h5"}, {"{}"}};
  io::FileModel m = io::model_from_state(s, "state", p, true);
  s.position[0][0] += 0.01;
  s.step = 7;
  s.time = 0.5;
  m.frames.push_back(io::to_frame(s, true));
  m.frames[1].contact_fields["current"] = {2.5};
  m.frames[0].contact_fields["current"] = {1.5};
  m.frames[0].particle_fields["potential"] = std::vector<double>(30, 1.0);
  m.frames[1].particle_fields["potential"] = std::vector<double>(30, 2.0);
  io::Series sr;
  sr.shape = {3, 3};
  sr.append(0, 0.0, std::vector<double>(9, 1.0));
  sr.append(7, 0.5, std::vector<double>(9, 2.0));
  m.observables["stress"] = sr;
  m.parameters["phi"] = "0.2";
  m.rng_state = rng_state_string(rng);
  m.tables["rdf"]["r"] = {1, 2, 3};
  m.tables["rdf"]["g"] = {0, 1, 1};
  return m;
}

std::string error_of(const fs::path& p) {
  try {
    io::read_state(p);
  } catch (const io::InputError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(IO, RoundTripEveryField) {
  const fs::path f = tmpdir() / "rt.h5";
  fs::remove(f);
  io::FileModel m = sample_model();
  io::write_file(f, m);
  io::FileModel r = io::read_file(f);
  EXPECT_EQ(r.kind, "state");
  EXPECT_EQ(r.dim, 3);
  EXPECT_EQ(r.radius, m.radius);
  ASSERT_EQ(r.frames.size(), 2u);
  for (int t = 0; t < 2; ++t) {
    EXPECT_EQ(r.frames[t].position, m.frames[t].position);
    EXPECT_EQ(r.frames[t].edges, m.frames[t].edges);
    EXPECT_EQ(r.frames[t].rotation, m.frames[t].rotation);
    EXPECT_EQ(r.frames[t].contact_shift, m.frames[t].contact_shift);
    EXPECT_EQ(r.frames[t].tangential_force, m.frames[t].tangential_force);
    EXPECT_EQ(r.frames[t].sliding, m.frames[t].sliding);
    EXPECT_EQ(r.frames[t].contact_fields, m.frames[t].contact_fields);
    EXPECT_EQ(r.frames[t].particle_fields, m.frames[t].particle_fields);
    EXPECT_EQ(r.frames[t].step, m.frames[t].step);
  }
  EXPECT_EQ(r.observables.at("stress").value, m.observables.at("stress").value);
  EXPECT_EQ(r.observables.at("stress").shape, (std::vector<size_t>{3, 3}));
  EXPECT_EQ(r.parameters.at("phi"), "0.2");
  EXPECT_EQ(r.rng_state, m.rng_state);
  EXPECT_EQ(r.provenance.command_line, "test --x 1");
  EXPECT_EQ(r.provenance.parents, std::vector<std::string>{"in.h5"});
  EXPECT_EQ(r.tables.at("rdf").at("g"), (std::vector<double>{0, 1, 1}));
  // The generator resumes exactly from the stored state.
  std::mt19937_64 a, b;
  std::istringstream(m.rng_state) >> a;
  std::istringstream(r.rng_state) >> b;
  EXPECT_EQ(a(), b());
  // And the state view of the last frame carries contacts and step.
  State<3> s = std::get<State<3>>(io::read_state(f));
  EXPECT_EQ(s.step, 7);
  ASSERT_EQ(s.contacts.size(), 1u);
  EXPECT_TRUE(s.contacts[0].sliding);
  EXPECT_EQ(s.contacts[0].shift, IVec<3>(0, 1, -1));
}

TEST(IO, RefusesToOverwriteUnlessForced) {
  const fs::path f = tmpdir() / "ow.h5";
  fs::remove(f);
  io::FileModel m = sample_model();
  io::write_file(f, m);
  const auto before = fs::last_write_time(f);
  EXPECT_THROW(io::write_file(f, m), io::OutputError);
  EXPECT_EQ(fs::last_write_time(f), before);
  m.parameters["phi"] = "0.3";
  io::write_file(f, m, {true});
  EXPECT_EQ(io::read_file(f).parameters.at("phi"), "0.3");
  // An incomplete file may be replaced by a resuming run, a complete one may not.
  EXPECT_THROW(io::write_file(f, m, {false, true}), io::OutputError);
  m.complete = false;
  io::write_file(f, m, {true});
  EXPECT_NO_THROW(io::write_file(f, m, {false, true}));
}

TEST(IO, UnwritableDirectoryIsReported) {
  EXPECT_THROW(io::write_file("/nonexistent-dir/x.h5", sample_model()), io::OutputError);
  // No temporary file is left behind after a failure in the directory we can write.
  const fs::path d = tmpdir();
  for (const auto& e : fs::directory_iterator(d)) EXPECT_EQ(e.path().string().find(".tmp."), std::string::npos);
}

TEST(IO, BadFilesGiveOneLineErrors) {
  const fs::path d = tmpdir();
  EXPECT_NE(error_of(d / "missing.h5").find("no such file"), std::string::npos);
  { std::ofstream(d / "text.h5") << "not hdf5 at all\n"; }
  EXPECT_NE(error_of(d / "text.h5").find("not an HDF5 file"), std::string::npos);
  // Truncated: the first half of a real file.
  const fs::path good = d / "good.h5";
  fs::remove(good);
  io::write_file(good, sample_model());
  {
    std::ifstream in(good, std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(in)), {});
    std::ofstream(d / "trunc.h5", std::ios::binary) << bytes.substr(0, bytes.size() / 2);
  }
  EXPECT_FALSE(error_of(d / "trunc.h5").empty());
  for (const std::string& e : {error_of(d / "missing.h5"), error_of(d / "text.h5"), error_of(d / "trunc.h5")})
    EXPECT_EQ(e.find('\n'), std::string::npos) << e;
}

TEST(IO, PhysicallyInvalidStatesAreRefused) {
  io::FileModel m = sample_model();
  auto err = [&](io::FileModel mm) {
    try {
      io::state_from_model(mm, "x.h5");
    } catch (const io::InputError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  {
    auto mm = m;
    mm.frames.back().position[4] = std::nan("");
    EXPECT_NE(err(mm).find("not finite"), std::string::npos);
  }
  {
    auto mm = m;
    mm.radius[2] = -1;
    EXPECT_NE(err(mm).find("radius of particle 2"), std::string::npos);
  }
  {
    auto mm = m;
    for (double& e : mm.frames.back().edges) e = 0;
    EXPECT_NE(err(mm).find("cell"), std::string::npos);
  }
  {
    auto mm = m;
    for (int k = 0; k < 3; ++k) mm.frames.back().position[3 + k] = mm.frames.back().position[k] + 0.1;
    EXPECT_NE(err(mm).find("overlap"), std::string::npos);
  }
  {
    auto mm = m;
    mm.dim = 2;
    EXPECT_FALSE(err(mm).empty());
  }
  EXPECT_EQ(err(m), "");
}
