#pragma once
// The region of a FIRE relaxation's tail. Past its first steps a relaxation of 10^4 frictional
// spheres often has a handful of particles out of balance (1 to 20 above the tolerance for a
// fifth of its steps, one of them for over 100 steps on end), while every FIRE step still evaluates
// every pair. Those particles and their neighbourhood are then relaxed alone, the rest held
// where it is (in balance), at a cost in proportion to the region (engine/fire.cpp).
#include <vector>

#include <Eigen/Core>

#include "engine/contact_network.hpp"
#include "engine/pair_loop.hpp"

namespace granular::mechanics::engine {

/// Mobile: the particles whose residual (balance.hpp's per-particle norm of g) exceeds
/// `threshold` (the seeds) and those within `hops` candidate pairs of them; members: those and
/// their neighbours (one candidate pair further), whose forces the mobile ones change; and every
/// pair with a member at an end. False (and `region` empty) when there is no seed or more than
/// `max_seeds`, or the region's pairs would be more than `max_share` of the network's: relaxing it
/// alone would then save little.
template <int D, int ND>
bool build_region(const ContactNetwork<D>& net, const Eigen::VectorXd& g, const std::vector<double>& radius,
                  double threshold, long max_seeds, int hops, double max_share, Region& region);

}  // namespace granular::mechanics::engine
