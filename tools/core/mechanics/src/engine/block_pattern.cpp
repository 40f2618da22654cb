#include "engine/block_pattern.hpp"

#include <algorithm>
#include <cstdint>
#include <unordered_map>

namespace granular::mechanics::engine {

void BlockPattern::build_from(int n, int nd, const std::vector<std::array<int, 2>>& ij) {
  nd_ = nd;
  std::vector<Eigen::Triplet<double, int>> trip;
  trip.reserve(static_cast<std::size_t>(n + 2 * ij.size()) * nd * nd);
  auto add_block = [&](int a, int b) {
    for (int r = 0; r < nd; ++r)
      for (int c = 0; c < nd; ++c) trip.emplace_back(a * nd + r, b * nd + c, 0.0);
  };
  for (int i = 0; i < n; ++i) add_block(i, i);
  for (const auto& p : ij)
    if (p[0] != p[1]) {
      add_block(p[0], p[1]);
      add_block(p[1], p[0]);
    }
  K.resize(static_cast<long>(n) * nd, static_cast<long>(n) * nd);
  K.setFromTriplets(trip.begin(), trip.end());
  K.makeCompressed();
  // Offsets of every block's columns.
  block_off_.clear();
  std::unordered_map<std::uint64_t, int> block_of;
  auto block = [&](int a, int b) -> int {
    const std::uint64_t k = (static_cast<std::uint64_t>(a) << 32) | static_cast<std::uint32_t>(b);
    auto it = block_of.find(k);
    if (it != block_of.end()) return it->second;
    const int id = static_cast<int>(block_off_.size() / nd);
    for (int c = 0; c < nd; ++c) {
      const int col = b * nd + c;
      const int* rows = K.innerIndexPtr() + K.outerIndexPtr()[col];
      const int len = K.outerIndexPtr()[col + 1] - K.outerIndexPtr()[col];
      const int pos = static_cast<int>(std::lower_bound(rows, rows + len, a * nd) - rows);
      block_off_.push_back(K.outerIndexPtr()[col] + pos);
    }
    block_of[k] = id;
    return id;
  };
  diag_block_.resize(n);
  for (int i = 0; i < n; ++i) diag_block_[i] = block(i, i);
  pair_block_.resize(ij.size());
  for (std::size_t p = 0; p < ij.size(); ++p) {
    if (ij[p][0] == ij[p][1]) pair_block_[p] = {-1, -1};
    else pair_block_[p] = {block(ij[p][0], ij[p][1]), block(ij[p][1], ij[p][0])};
  }
}

void BlockPattern::clear_values() { std::fill(K.valuePtr(), K.valuePtr() + K.nonZeros(), 0.0); }

void BlockPattern::shift_diagonal(double value) {
  double* v = K.valuePtr();
  const int n = static_cast<int>(diag_block_.size());
  for (int i = 0; i < n; ++i)
    for (int c = 0; c < nd_; ++c) v[block_off_[static_cast<std::size_t>(diag_block_[i]) * nd_ + c] + c] += value;
}

}  // namespace granular::mechanics::engine
