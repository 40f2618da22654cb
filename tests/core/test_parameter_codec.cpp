// The codec of the values a resume reads back (parameter_codec.hpp): every double comes back with
// its bits, older checkpoints' hexadecimal form still reads, and a missing or malformed value is an
// InputError that names the file and the key.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "granular/parameter_codec.hpp"

using namespace granular;

TEST(ParameterCodec, DoublesComeBackBitForBit) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  io::Parameters p;
  for (int k = 0; k < 2000; ++k) {
    const double v = u(rng) * std::pow(10.0, static_cast<int>(rng() % 600) - 300);
    io::put_exact(p, "x", v);
    EXPECT_EQ(io::get_exact(p, "x", "f.h5"), v) << p["x"];
  }
  for (double v :
       {0.0, -0.0, std::numeric_limits<double>::denorm_min(), std::numeric_limits<double>::max(), 1.0 / 3.0}) {
    io::put_exact(p, "x", v);
    EXPECT_EQ(std::signbit(io::get_exact(p, "x", "f.h5")), std::signbit(v));
    EXPECT_EQ(io::get_exact(p, "x", "f.h5"), v);
  }
}

TEST(ParameterCodec, ReadsTheHexadecimalFormOfOlderCheckpoints) {
  io::Parameters p{{"x", "0x1.5555555555555p-2"}};
  EXPECT_EQ(io::get_exact(p, "x", "f.h5"), 1.0 / 3.0);
}

TEST(ParameterCodec, ListsAndCounts) {
  io::Parameters p;
  io::put_exact_list(p, "m", {0.1, -2.5e-300, 7.0});
  EXPECT_EQ(io::get_exact_list(p, "m", 3, "f.h5"), (std::vector<double>{0.1, -2.5e-300, 7.0}));
  io::put_count(p, "n", 123456789012LL);
  EXPECT_EQ(io::get_count(p, "n", "f.h5"), 123456789012LL);
}

TEST(ParameterCodec, MissingOrMalformedValuesNameTheFileAndTheKey) {
  io::Parameters p{{"x", "1.5abc"}, {"n", "-3"}, {"m", "1 2"}};
  auto message = [&](auto&& f) {
    try {
      f();
    } catch (const io::InputError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(message([&] { io::get_exact(p, "x", "f.h5"); }).find("f.h5: parameter 'x'"), std::string::npos);
  EXPECT_NE(message([&] { io::get_exact(p, "y", "f.h5"); }).find("'y'"), std::string::npos);
  EXPECT_NE(message([&] { io::get_count(p, "n", "f.h5"); }).find("not a count"), std::string::npos);
  EXPECT_NE(message([&] { io::get_exact_list(p, "m", 3, "f.h5"); }).find("2 values, not 3"), std::string::npos);
}
