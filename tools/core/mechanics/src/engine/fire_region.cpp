#include "engine/fire_region.hpp"

#include <algorithm>

#include "engine/balance.hpp"

namespace granular::mechanics::engine {

template <int D, int ND>
bool build_region(const ContactNetwork<D>& net, const Eigen::VectorXd& g, const std::vector<double>& radius,
                  double threshold, long max_seeds, int hops, double max_share, Region& region) {
  const int n = static_cast<int>(radius.size());
  auto none = [&] {
    region.mobile.clear();
    region.particles.clear();
    region.pairs.clear();
    region.member.assign(static_cast<std::size_t>(n), 0);
    return false;
  };
  none();
  std::vector<int>& found = region.particles;  // in the order found: seeds, then hop by hop
  for (int i = 0; i < n; ++i)
    if (particle_max<D, ND>(g, radius, i, i + 1, true) > threshold) {
      if (static_cast<long>(found.size()) >= max_seeds) return none();
      region.member[i] = Region::kMobile;
      found.push_back(i);
    }
  // Breadth first over the candidate pairs (a pair apart may touch once the region moves): `hops`
  // rings of mobile particles, then one of members that only feel them.
  std::size_t frontier = 0, mobile_end = 0;
  for (int hop = 0; hop <= hops; ++hop) {
    const std::size_t end = found.size();
    if (hop == hops) mobile_end = end;
    const std::uint8_t ring = hop < hops ? Region::kMobile : Region::kMember;
    for (std::size_t k = frontier; k < end; ++k) {
      const int i = found[k];
      for (int q = net.inc_off[i]; q < net.inc_off[i + 1]; ++q) {
        const auto& pr = net.pairs[static_cast<std::size_t>(net.inc[q] >> 1)];
        const int other = (net.inc[q] & 1) ? pr.i : pr.j;
        if (region.member[other]) continue;
        region.member[other] = ring;
        found.push_back(other);
      }
    }
    frontier = end;
  }
  region.mobile.assign(found.begin(), found.begin() + static_cast<long>(mobile_end));
  // Each pair once, in pair order: a pair with both ends in the region is listed on both sides.
  std::vector<std::uint8_t> listed(net.pairs.size(), 0);
  for (int i : found)
    for (int q = net.inc_off[i]; q < net.inc_off[i + 1]; ++q) {
      const std::size_t p = static_cast<std::size_t>(net.inc[q] >> 1);
      if (!listed[p]) listed[p] = 1, region.pairs.push_back(p);
    }
  std::sort(region.pairs.begin(), region.pairs.end());
  std::sort(region.mobile.begin(), region.mobile.end());
  std::sort(found.begin(), found.end());
  const bool worth = !region.mobile.empty() &&
                     static_cast<double>(region.pairs.size()) <= max_share * static_cast<double>(net.pairs.size());
  return worth || none();
}

#define GRANULAR_FIRE_REGION(D, ND)                                                                               \
  template bool build_region<D, ND>(const ContactNetwork<D>&, const Eigen::VectorXd&, const std::vector<double>&, \
                                    double, long, int, double, Region&);
GRANULAR_FIRE_REGION(2, 2)
GRANULAR_FIRE_REGION(2, 3)
GRANULAR_FIRE_REGION(3, 3)
GRANULAR_FIRE_REGION(3, 6)
#undef GRANULAR_FIRE_REGION

}  // namespace granular::mechanics::engine
