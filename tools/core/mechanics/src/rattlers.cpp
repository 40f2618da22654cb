#include "granular/mechanics/rattlers.hpp"

namespace granular::mechanics {

std::vector<std::uint8_t> find_rattlers(int n, int need, std::span<const std::array<int, 2>> contacts) {
  std::vector<std::vector<int>> adj(n);
  std::vector<int> count(n, 0);
  for (std::size_t k = 0; k < contacts.size(); ++k) {
    const auto [i, j] = contacts[k];
    adj[i].push_back(static_cast<int>(k));
    if (j != i) adj[j].push_back(static_cast<int>(k));
    ++count[i];
    ++count[j];
  }
  std::vector<std::uint8_t> rattler(n, 0);
  std::vector<int> stack;
  for (int i = 0; i < n; ++i)
    if (count[i] < need) {
      rattler[i] = 1;
      stack.push_back(i);
    }
  while (!stack.empty()) {
    const int i = stack.back();
    stack.pop_back();
    for (int k : adj[i]) {
      const int j = contacts[k][0] == i ? contacts[k][1] : contacts[k][0];
      if (j == i || rattler[j]) continue;
      if (--count[j] < need) {
        rattler[j] = 1;
        stack.push_back(j);
      }
    }
  }
  return rattler;
}

}  // namespace granular::mechanics
