#pragma once
// A block-sparse matrix over particles: nd x nd blocks on the diagonal and at (i, j) and (j, i) of
// every pair, stored full (both triangles) in an Eigen column-major matrix whose pattern stays
// fixed between neighbour-list rebuilds, with each block's column offsets into the value array so
// that an assembly adds into it without searching.
#include <array>
#include <vector>

#include "granular/mechanics/solvers.hpp"

namespace granular::mechanics::engine {

class BlockPattern {
 public:
  /// The pattern of n particles with nd unknowns each and the pairs (first[p], second[p]); a pair of
  /// a particle with itself (its own image) adds to the diagonal block only.
  template <class PairRange>
  void build(int n, int nd, const PairRange& pairs) {
    std::vector<std::array<int, 2>> ij;
    ij.reserve(pairs.size());
    for (const auto& p : pairs) ij.push_back({p.i, p.j});
    build_from(n, nd, ij);
  }
  void build_from(int n, int nd, const std::vector<std::array<int, 2>>& ij);

  /// Zero every value, keep the pattern.
  void clear_values();
  /// Add the dense nd x nd block m at block `id` (diagonal(i) or pair_blocks(p)).
  template <class M>
  void add(int id, const M& m) {
    double* v = K.valuePtr();
    for (int c = 0; c < nd_; ++c) {
      double* col = v + block_off_[static_cast<std::size_t>(id) * nd_ + c];
      for (int r = 0; r < nd_; ++r) col[r] += m(r, c);
    }
  }
  /// Add `value` to every diagonal entry.
  void shift_diagonal(double value);

  int diagonal(int i) const { return diag_block_[i]; }
  /// Blocks (i, j) and (j, i) of pair p; -1 for a pair of a particle with its own image.
  const std::array<int, 2>& pair_blocks(std::size_t p) const { return pair_block_[p]; }

  SparseMatrix K;

 private:
  int nd_ = 0;
  std::vector<int> diag_block_;                 // per particle: its diagonal block
  std::vector<std::array<int, 2>> pair_block_;  // per pair: (i,j) and (j,i) blocks
  std::vector<int> block_off_;                  // per block, nd column offsets into K.valuePtr()
};

}  // namespace granular::mechanics::engine
