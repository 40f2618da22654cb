// Fuzz test of the state reader: seeded byte mutations of small valid files must give either a
// valid state or an io::InputError, never a crash, a hang or another exception. Runs one
// hundred mutations in `make test`; GRANULAR_FUZZ_ITERATIONS sets more (make bench runs 3000).
#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>
#include <random>

#include "granular/io.hpp"
#include "granular/pack.hpp"

using namespace granular;
namespace fs = std::filesystem;

namespace {

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), {});
}

int iterations() {
  const char* env = std::getenv("GRANULAR_FUZZ_ITERATIONS");
  return env ? std::max(1, std::atoi(env)) : 100;
}

}  // namespace

TEST(FuzzReader, MutatedFilesAreRefusedCleanly) {
  const fs::path dir = fs::temp_directory_path() / ("granular_fuzz_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  PackOptions o;
  o.n = 12;
  o.phi = 0.2;
  std::mt19937_64 prng(1);
  State<3> s = pack<3>(o, prng);
  s.contacts.push_back({0, 1, IVec<3>(0, 0, 1), 1e-4, Vec<3>(1e-6, 0, 0), false});
  io::FileModel m = io::model_from_state(s, "state", {"fuzz", "0", "x", "fuzz", "{}", {}, {}}, true);
  m.observables["p"].append(0, 0.0, {1.0});
  const fs::path seed = dir / "seed.h5";
  fs::remove(seed);
  io::write_file(seed, m);
  const std::string bytes = slurp(seed);

  std::mt19937_64 rng(2024);
  int accepted = 0, refused = 0;
  const int n = iterations();
  for (int it = 0; it < n; ++it) {
    std::string mutated = bytes;
    const int kind = static_cast<int>(rng() % 4);
    const int edits = 1 + static_cast<int>(rng() % 8);
    for (int e = 0; e < edits; ++e) {
      const size_t at = rng() % mutated.size();
      if (kind == 0) mutated[at] = static_cast<char>(rng());                    // random byte
      else if (kind == 1) mutated[at] ^= static_cast<char>(1u << (rng() % 8));  // bit flip
      else if (kind == 2) mutated.resize(std::max<size_t>(1, at));              // truncation
      else mutated[at] = static_cast<char>(0xff);                               // saturate
    }
    const fs::path f = dir / "mutated.h5";
    std::ofstream(f, std::ios::binary | std::ios::trunc) << mutated;
    try {
      io::FileModel r = io::read_file(f);
      (void)io::state_from_model(r, f.string());
      ++accepted;
    } catch (const io::InputError& e) {
      ++refused;
      EXPECT_EQ(std::string(e.what()).find('\n'), std::string::npos);
    } catch (const std::exception& e) {
      ADD_FAILURE() << "mutation " << it << " raised " << typeid(e).name() << ": " << e.what();
    }
  }
  RecordProperty("accepted", accepted);
  RecordProperty("refused", refused);
  EXPECT_EQ(accepted + refused, n);
  EXPECT_GT(refused, 0);
  fs::remove_all(dir);
}
