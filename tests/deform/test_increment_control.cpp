// The controller of adaptive increments on its own (increment_control.hpp): growth and shrink
// bounds, landing on stops, the estimate's arithmetic, and the options' validation.
#include <gtest/gtest.h>

#include <stdexcept>

#include "granular/deform/increment_control.hpp"

using namespace granular::deform;

TEST(IncrementControl, NextIncrementAimsAtTheToleranceWithinItsBounds) {
  IncrementControl c;
  c.tolerance = 0.1;
  c.safety = 1.0;
  c.order = 0.5;
  // An estimate at a quarter of the tolerance with e ~ h^0.5: the increment that meets it is 16x,
  // capped at the growth limit.
  EXPECT_DOUBLE_EQ(next_increment(c, 1e-4, 0.025), c.max_growth * 1e-4);
  // Just below the tolerance: e ~ h^0.5 gives h (0.1 / 0.09)^2.
  EXPECT_NEAR(next_increment(c, 1e-4, 0.09), 1e-4 * (0.1 / 0.09) * (0.1 / 0.09), 1e-18);
  // Far above: shrink at most to max_shrink.
  EXPECT_DOUBLE_EQ(next_increment(c, 1e-4, 100.0), c.max_shrink * 1e-4);
  // No estimate (nothing changed): the largest growth; and never beyond the bounds.
  EXPECT_DOUBLE_EQ(next_increment(c, 1e-4, 0.0), c.max_growth * 1e-4);
  EXPECT_DOUBLE_EQ(next_increment(c, 0.9 * c.max_increment, 0.0), c.max_increment);
  EXPECT_DOUBLE_EQ(next_increment(c, 1.1 * c.min_increment, 100.0), c.min_increment);
}

TEST(IncrementControl, IncrementsLandOnTheStopWithoutSlivers) {
  EXPECT_DOUBLE_EQ(landed_increment(1e-3, 5e-3), 1e-3);                              // far: the wanted size
  EXPECT_DOUBLE_EQ(landed_increment(1e-3, 1.5e-3), 7.5e-4);                          // two would leave a sliver: halves
  EXPECT_DOUBLE_EQ(landed_increment(1e-3, 1e-3 * (1 + 1e-12)), 1e-3 * (1 + 1e-12));  // round-off: lands
  EXPECT_DOUBLE_EQ(landed_increment(1e-3, 2e-4), 2e-4);                              // what is left
}

TEST(IncrementControl, TurnoverIsMadeAndBrokenOverTheContactsAtTheStart) {
  // 100 at the start, 10 broken, 5 made: 95 at the end, turnover 15 / 100.
  EXPECT_DOUBLE_EQ(turnover_estimate(95, 5, 10), 0.15);
  EXPECT_DOUBLE_EQ(turnover_estimate(0, 0, 0), 0.0);
  IncrementControl c;
  c.order = 0.5;
  // One shortened to a quarter predicts twice its estimate at the wanted size.
  EXPECT_DOUBLE_EQ(estimate_at(c, 0.05, 2.5e-4, 1e-3), 0.1);
}

TEST(IncrementControl, ValidateNamesTheOption) {
  auto message = [](IncrementControl c) {
    try {
      c.validate();
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  IncrementControl c;
  EXPECT_EQ(message(c), "");
  c.tolerance = -1.0;
  EXPECT_NE(message(c).find("--increment-tolerance -1"), std::string::npos) << message(c);
  c = IncrementControl{};
  c.max_increment = 1e-6;
  EXPECT_NE(message(c).find("--max-increment"), std::string::npos);
  c = IncrementControl{};
  c.min_increment = 0.0;
  EXPECT_NE(message(c).find("--min-increment 0"), std::string::npos);
  c = IncrementControl{};
  c.max_increment = 0.1;
  EXPECT_NE(message(c).find("at most 0.05"), std::string::npos);
}
