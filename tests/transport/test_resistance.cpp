// Contact resistance laws and the force scaling, against hand calculations.
#include <gtest/gtest.h>

#include <cmath>
#include <sstream>

#include "granular/transport/resistance.hpp"

using namespace granular::transport;

// Eq. 15 by hand for two Table I balls (R = 1.39e-3 m, E = 1.999e10 Pa as printed, nu = 0.29)
// under f = 10 N:
//   a^3 = 3 (1 - 0.29^2) * 10 * 1.39e-3 / (4 * 1.999e10) = 4.7765170e-13 m^3,
//   a   = 7.8169460e-05 m,
// eq. 16 with k_p = 166.7 S/m: R_c = 1 / (2 a k_p) = 38.370486 ohm.
TEST(Hertz, TableOneBallsByHand) {
  const HertzLaw h;  // defaults are Table I
  EXPECT_NEAR(h.contact_radius(10.0, 1.39e-3, 1.39e-3), 7.8169460e-05, 1e-12);
  EXPECT_NEAR(h.resistance(10.0, 1.39e-3, 1.39e-3), 38.370486, 1e-5);
}

// Unequal spheres R_i = 1 mm, R_j = 2 mm, E = 2e11 Pa, nu = 0.3, k_p = 1e6 S/m, f = 2 N:
//   R* = 2/3 mm, E* = E / (2 (1 - nu^2)) = 1.0989011e11 Pa,
//   a = (3 * 2 * R* / (4 E*))^(1/3) = 2.0877595e-05 m, R_c = 1 / (2 a k_p) = 0.023949119 ohm.
TEST(Hertz, UnequalSpheresUseEffectiveRadiusAndModulus) {
  const HertzLaw h{2e11, 0.3, 1e6};
  EXPECT_NEAR(h.contact_radius(2.0, 1e-3, 2e-3), 2.0877595e-05, 1e-12);
  EXPECT_NEAR(h.resistance(2.0, 1e-3, 2e-3), 0.023949119, 1e-9);
  // Symmetric in the radii, and a ~ f^(1/3): R_c ~ f^(-1/3).
  EXPECT_DOUBLE_EQ(h.resistance(2.0, 1e-3, 2e-3), h.resistance(2.0, 2e-3, 1e-3));
  EXPECT_NEAR(h.resistance(16.0, 1e-3, 2e-3) / h.resistance(2.0, 1e-3, 2e-3), 0.5, 1e-12);
}

TEST(Hertz, OpenContactDoesNotConduct) {
  const HertzLaw h;
  EXPECT_EQ(h.contact_radius(0.0, 1e-3, 1e-3), 0.0);
  EXPECT_TRUE(std::isinf(h.resistance(0.0, 1e-3, 1e-3)));
  EXPECT_TRUE(std::isinf(h.resistance(-1.0, 1e-3, 1e-3)));
}

TEST(Scaling, ForceUnitFromPressureAndRadius) {
  Material m;  // R = 1.39e-3 m, p = 1e5 Pa
  const ForceScale s3 = ForceScale::from(m, 4e-5, 3);
  EXPECT_NEAR(s3.force_unit_n, 1e5 * 1.39e-3 * 1.39e-3 / 4e-5, 1e-9);
  EXPECT_NEAR(s3.newtons(2.0), 2.0 * 1e5 * 1.39e-3 * 1.39e-3 / 4e-5, 1e-9);
  // 2D: cylinders of length t = R by default gives the same unit.
  const ForceScale s2 = ForceScale::from(m, 4e-5, 2);
  EXPECT_NEAR(s2.force_unit_n, s3.force_unit_n, 1e-12);
  m.slab_thickness_radii = 2.0;
  EXPECT_NEAR(ForceScale::from(m, 4e-5, 2).force_unit_n, 2.0 * s3.force_unit_n, 1e-12);
  EXPECT_THROW(ForceScale::from(m, 0.0, 3), std::invalid_argument);
}

TEST(Model, BulkResistanceInSeriesScalesWithRadius) {
  ResistanceModel model;
  model.law = ConstantLaw{3.0};
  model.bulk_resistance_ohm = 0.5;
  // R_c + R_b (1/R_i + 1/R_j) with R_b for radius 1: 3 + 0.5 (1 + 1/2).
  EXPECT_DOUBLE_EQ(model.resistance(1.0, 1.0, 2.0), 3.75);
  EXPECT_EQ(law_kind(model.law), LawKind::kConstant);
  EXPECT_EQ(law_name(LawKind::kTable), "table");
}

namespace {
TableLaw parse(const std::string& text) {
  std::istringstream in(text);
  return TableLaw::parse_csv(in, "t.csv");
}
}  // namespace

TEST(Table, InterpolatesLogLog) {
  const TableLaw t = parse("# measured\nload_N,resistance_ohm\n0.1,1000\n1,100\n10,20\n");
  EXPECT_NEAR(t.resistance(0.1, 0, 0), 1000.0, 1e-9);
  EXPECT_NEAR(t.resistance(1.0, 0, 0), 100.0, 1e-9);
  // Halfway in log load between 0.1 and 1: geometric mean of 1000 and 100.
  EXPECT_NEAR(t.resistance(std::sqrt(0.1), 0, 0), std::sqrt(1000.0 * 100.0), 1e-8);
  // Power law on the last segment: R = 100 (f/1)^(log(0.2)/log(10)).
  EXPECT_NEAR(t.resistance(3.0, 0, 0), 100.0 * std::pow(3.0, std::log10(0.2)), 1e-9);
  EXPECT_TRUE(std::isinf(t.resistance(0.0, 0, 0)));
}

TEST(Table, OutsideRangeIsAnErrorUnlessExtrapolating) {
  TableLaw t = parse("1,100\n10,10\n");
  EXPECT_THROW(t.resistance(20.0, 0, 0), OutOfRangeError);
  EXPECT_THROW(t.resistance(0.5, 0, 0), OutOfRangeError);
  t.extrapolate = true;
  EXPECT_NEAR(t.resistance(100.0, 0, 0), 1.0, 1e-9);  // R ~ 1/f continued
  EXPECT_NEAR(t.resistance(0.1, 0, 0), 1000.0, 1e-9);
}

TEST(Table, RefusesBadTables) {
  EXPECT_THROW(parse("1,100\n"), TableError);            // one row
  EXPECT_THROW(parse("1,100\n2,200\n"), TableError);     // resistance increases with load
  EXPECT_THROW(parse("2,100\n1,50\n"), TableError);      // loads not increasing
  EXPECT_THROW(parse("1,100\n1,50\n"), TableError);      // repeated load
  EXPECT_THROW(parse("0,100\n1,50\n"), TableError);      // zero load
  EXPECT_THROW(parse("1,100\n2,-5\n"), TableError);      // negative resistance
  EXPECT_THROW(parse("1,100\n2,0\n"), TableError);       // zero resistance
  EXPECT_THROW(parse("a,b\n1,100\nx,5\n"), TableError);  // garbage after the header
  EXPECT_THROW(parse("1,100,3\n2,50,4\n"), TableError);  // a third numeric column
  EXPECT_NO_THROW(parse("load,res\n1,100\n2,100\n"));    // flat is allowed
  try {
    parse("1,100\n2,200\n");
    FAIL();
  } catch (const TableError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("t.csv"), std::string::npos);
    EXPECT_EQ(msg.find('\n'), std::string::npos);  // one line
  }
}
