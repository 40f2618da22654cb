// The space-filling particle order (spatial_order.hpp): a permutation, local (contact partners
// get near indices), and renumbering is invisible: restoring gives the state back bit for bit and
// every contact keeps its two particles, its branch vector and the force each particle feels.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>

#include "granular/neighbors.hpp"
#include "granular/spatial_order.hpp"

using namespace granular;

namespace {

// A random cloud (overlaps allowed) in a sheared cell, with contacts from the microcell search
// carrying random forces, in the canonical order, and random rotations.
template <int D>
State<D> make_state(int n, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  State<D> s;
  const double L = std::pow(n * (D == 2 ? M_PI : 4.0 / 3.0 * M_PI) / 0.5, 1.0 / D);
  Mat<D> h = Mat<D>::Identity() * L;
  h(D - 1, 0) = 0.3 * L;
  s.box = Box<D>(h);
  for (int p = 0; p < n; ++p) {
    Vec<D> f;
    for (int k = 0; k < D; ++k) f[k] = u(rng);
    s.position.push_back(s.box.edges().transpose() * f);
    s.radius.push_back(0.8 + 0.4 * u(rng));
    s.rotation.push_back(Rot<D>::Random());
  }
  std::vector<Pair<D>> pairs;
  MicrocellSearch<D>().find(s.box, s.position, s.radius, 0.0, pairs);
  for (const auto& pr : pairs) {
    Contact<D> c;
    c.i = pr.i;
    c.j = pr.j;
    c.shift = pr.shift;
    c.normal_force = u(rng);
    c.tangential_force = Vec<D>::Random();
    c.sliding = u(rng) < 0.2;
    s.contacts.push_back(c);
  }
  canonicalize_contacts(s.contacts);
  s.step = 7;
  s.time = 0.0123;
  return s;
}

template <int D>
Vec<D> branch(const State<D>& s, const Contact<D>& c) {
  return s.position[c.j] + s.box.shift_vector(c.shift) - s.position[c.i];
}

template <int D>
void expect_identical(const State<D>& a, const State<D>& b) {
  ASSERT_EQ(a.size(), b.size());
  EXPECT_EQ(a.box.edges(), b.box.edges());
  EXPECT_EQ(a.step, b.step);
  EXPECT_EQ(a.time, b.time);
  for (int p = 0; p < a.size(); ++p) {
    EXPECT_EQ(a.position[p], b.position[p]);
    EXPECT_EQ(a.radius[p], b.radius[p]);
    EXPECT_EQ(a.rotation[p], b.rotation[p]);
  }
  ASSERT_EQ(a.contacts.size(), b.contacts.size());
  for (std::size_t c = 0; c < a.contacts.size(); ++c) {
    EXPECT_EQ(a.contacts[c].i, b.contacts[c].i);
    EXPECT_EQ(a.contacts[c].j, b.contacts[c].j);
    EXPECT_EQ(a.contacts[c].shift, b.contacts[c].shift);
    EXPECT_EQ(a.contacts[c].normal_force, b.contacts[c].normal_force);
    EXPECT_EQ(a.contacts[c].tangential_force, b.contacts[c].tangential_force);
    EXPECT_EQ(a.contacts[c].sliding, b.contacts[c].sliding);
  }
}

template <class T>
class SpatialOrder : public ::testing::Test {};
using Dims = ::testing::Types<std::integral_constant<int, 2>, std::integral_constant<int, 3>>;
TYPED_TEST_SUITE(SpatialOrder, Dims);

TYPED_TEST(SpatialOrder, IsADeterministicPermutationBlindToPeriodicImages) {
  constexpr int D = TypeParam::value;
  State<D> s = make_state<D>(3000, 1);
  const auto order = spatial_order(s);
  std::vector<int> sorted = order;
  std::sort(sorted.begin(), sorted.end());
  for (int k = 0; k < s.size(); ++k) ASSERT_EQ(sorted[k], k);
  EXPECT_EQ(spatial_order(s), order);
  // The same particles, some moved by a cell vector: the same order.
  for (int p = 0; p < s.size(); p += 3) s.position[p] += s.box.shift_vector(IVec<D>::Constant(p % 2 ? 1 : -2));
  EXPECT_EQ(spatial_order(s), order);
}

// What the order is for: the two particles of a contact get near indices. In random order the
// mean index distance of a contact is N/3; along the curve it is a small fraction of that.
TYPED_TEST(SpatialOrder, GivesContactPartnersNearIndices) {
  constexpr int D = TypeParam::value;
  const int n = 8000;
  const State<D> s = make_state<D>(n, 2);
  const State<D> r = renumbered(s, spatial_order(s));
  auto mean_gap = [](const State<D>& st) {
    double sum = 0;
    for (const auto& c : st.contacts) sum += std::abs(c.i - c.j);
    return sum / st.contacts.size();
  };
  std::printf("%dD, %d particles: mean index distance of a contact %.0f in random order, %.0f along the curve\n", D, n,
              mean_gap(s), mean_gap(r));
  EXPECT_GT(mean_gap(s), 0.25 * n);  // random order: ~N/3
  // Measured: 2685 -> 66 (2D), 2656 -> 386 (3D).
  EXPECT_LT(mean_gap(r), (D == 2 ? 0.02 : 0.08) * n) << "before: " << mean_gap(s);
}

TYPED_TEST(SpatialOrder, RenumberingKeepsEveryContactAndRestoringIsExact) {
  constexpr int D = TypeParam::value;
  const State<D> s = make_state<D>(1500, 3);
  const auto order = spatial_order(s);
  const State<D> r = renumbered(s, order);
  ASSERT_EQ(r.contacts.size(), s.contacts.size());
  for (int k = 0; k < r.size(); ++k) {
    EXPECT_EQ(r.position[k], s.position[order[k]]);
    EXPECT_EQ(r.radius[k], s.radius[order[k]]);
  }
  // Each renumbered contact is one of the originals: the same particles, the same branch vector
  // and the same force on each particle (negated with the ends when they swap).
  int swapped = 0;
  for (std::size_t c = 0; c < r.contacts.size(); ++c) {
    const Contact<D>& rc = r.contacts[c];
    EXPECT_LE(rc.i, rc.j);
    if (c > 0) EXPECT_TRUE(r.contacts[c - 1].i < rc.i || r.contacts[c - 1].i == rc.i) << c;
    const int a = order[rc.i], b = order[rc.j];
    const bool swap = a > b;
    swapped += swap;
    const auto it = std::find_if(s.contacts.begin(), s.contacts.end(), [&](const Contact<D>& sc) {
      return swap ? sc.i == b && sc.j == a && sc.shift == -rc.shift : sc.i == a && sc.j == b && sc.shift == rc.shift;
    });
    ASSERT_NE(it, s.contacts.end()) << "contact " << c << " has no original";
    EXPECT_EQ(it->normal_force, rc.normal_force);
    EXPECT_EQ(it->sliding, rc.sliding);
    EXPECT_EQ(swap ? Vec<D>(-it->tangential_force) : it->tangential_force, rc.tangential_force);
    EXPECT_LT((branch(r, rc) - (swap ? Vec<D>(-branch(s, *it)) : branch(s, *it))).norm(), 1e-12);
  }
  EXPECT_GT(swapped, 0);  // the sign rule was exercised
  expect_identical(restored(r, order), s);
}

// Per-particle values and a second state of the same particles follow the working numbering
// (deform's predictor memory, compact's state before a compression, across a checkpoint).
TYPED_TEST(SpatialOrder, ValuesAndOtherStatesFollowTheWorkingOrder) {
  constexpr int D = TypeParam::value;
  const State<D> s = make_state<D>(200, 5);
  WorkingOrder<D> order(100);
  const State<D> work = order.enter(s);
  ASSERT_TRUE(order.active());
  std::vector<Vec<D>> user_values(s.position);  // values that name their particle
  const auto work_values = order.enter_values(user_values);
  for (int k = 0; k < work.size(); ++k) EXPECT_EQ(work_values[k], work.position[k]) << k;
  EXPECT_EQ(order.leave_values(work_values), user_values);
  expect_identical(order.apply(s), work);
  EXPECT_TRUE(order.enter_values(std::vector<double>()).empty());
  // below the threshold nothing is renumbered
  WorkingOrder<D> small(1000);
  small.enter(s);
  EXPECT_FALSE(small.active());
  EXPECT_EQ(small.enter_values(user_values), user_values);
}

TYPED_TEST(SpatialOrder, RejectsAnOrderThatIsNotAPermutation) {
  constexpr int D = TypeParam::value;
  const State<D> s = make_state<D>(10, 4);
  std::vector<int> bad(10, 0);
  EXPECT_THROW(renumbered(s, bad), std::invalid_argument);
  EXPECT_THROW(restored(s, std::vector<int>(9, 0)), std::invalid_argument);
}

}  // namespace
