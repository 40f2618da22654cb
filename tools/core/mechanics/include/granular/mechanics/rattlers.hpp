#pragma once
// The one rattler rule of the project: a particle with fewer than `need` load-bearing contacts
// (D + 1 without friction, 2 with) carries no load in equilibrium; removing it lowers its
// neighbours' counts, recursively. The rattlers are the complement of the largest sub-network in
// which every particle has at least `need` contacts (its `need`-core), so the result does not
// depend on the order the contacts come in. A contact of a particle with its own image counts
// twice for it, as it touches it on two sides.
#include <array>
#include <cstdint>
#include <span>
#include <vector>

namespace granular::mechanics {

/// Contacts a particle needs to bear load: D + 1 frictionless, 2 frictional.
inline int contacts_to_bear_load(int dim, bool frictional) { return frictional ? 2 : dim + 1; }

/// Per particle: 1 if a rattler. `contacts` are the (i, j) of the load-bearing contacts.
std::vector<std::uint8_t> find_rattlers(int n, int need, std::span<const std::array<int, 2>> contacts);

}  // namespace granular::mechanics
