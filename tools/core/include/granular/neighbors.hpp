#pragma once
// Contact candidate search (paper Sec. III) behind one interface.
//
// A query returns every pair (i < j, or i == j with a non-zero image for a particle touching its
// own periodic copy) whose centre distance r satisfies r < R_i + R_j + skin, with the image shift
// and the branch vector l = x_j + H^T shift - x_i. Two implementations pass the same tests:
//  - MicrocellSearch: the paper's microcells (eq. 5) with a fixed adjacency stencil, falling back
//    to a standard cell list (cells at least one cutoff wide) when polydispersity would make the
//    paper's stencil huge;
//  - BruteForceSearch: all pairs and all images in range, O(N^2), the reference.
#include <span>
#include <string>
#include <vector>

#include "granular/box.hpp"

namespace granular {

/// One candidate pair, as a bond record.
template <int D>
struct Pair {
  int i = 0;
  int j = 0;
  IVec<D> shift = IVec<D>::Zero();
  Vec<D> branch = Vec<D>::Zero();  // x_j + H^T shift - x_i
  double distance = 0.0;
};

/// Order of bonds (candidate pairs, contacts: anything with i, j and an image shift) by
/// (i, j, shift), so that bond sets from different sources compare equal.
template <class Bond>
bool bond_less(const Bond& a, const Bond& b) {
  if (a.i != b.i) return a.i < b.i;
  if (a.j != b.j) return a.j < b.j;
  for (int k = 0; k < a.shift.size(); ++k)
    if (a.shift[k] != b.shift[k]) return a.shift[k] < b.shift[k];
  return false;
}

/// Sort key so that pair sets from different searches compare equal.
template <int D>
bool pair_less(const Pair<D>& a, const Pair<D>& b) {
  return bond_less(a, b);
}

template <int D>
class NeighborSearch {
 public:
  virtual ~NeighborSearch() = default;
  /// All pairs with distance < R_i + R_j + skin, written to `out` (cleared first) in a
  /// deterministic order (sort with pair_less to compare sets). Positions need not be wrapped.
  virtual void find(const Box<D>& box, std::span<const Vec<D>> x, std::span<const double> radius, double skin,
                    std::vector<Pair<D>>& out) = 0;
  virtual std::string name() const = 0;
};

template <int D>
class BruteForceSearch final : public NeighborSearch<D> {
 public:
  void find(const Box<D>& box, std::span<const Vec<D>> x, std::span<const double> radius, double skin,
            std::vector<Pair<D>>& out) override;
  std::string name() const override { return "brute-force"; }
};

/// Statistics of the last microcell query, for benchmarks and the paper's "searches per particle".
struct MicrocellStats {
  int cells_per_axis[3] = {0, 0, 0};
  int stencil_cells = 0;          // adjacency size (24 in the paper's 2D monodisperse case)
  long long distance_checks = 0;  // "searches" in the paper's sense
  bool paper_microcells = true;   // false when the standard cell-list fallback is in use
};

/// How the cells are sized. kPaper: the paper's microcells (eq. 5: largest diagonal at gamma_max
/// equals the smallest diameter, one centre per cell, a 5^D stencil for monodisperse grains).
/// kCellList: the standard cell list (cells at least one cutoff wide, 3^D stencil), measured
/// 2-4x faster (bench_search) because it visits far fewer empty cells. kAuto = kCellList.
/// kPaper falls back to kCellList when polydispersity would make its stencil huge.
enum class CellLayout { kAuto, kPaper, kCellList };

template <int D>
class MicrocellSearch final : public NeighborSearch<D> {
 public:
  /// gamma_max is the largest shear strain the microcell grid must stay valid for (eq. 5).
  explicit MicrocellSearch(double gamma_max = 0.5, CellLayout layout = CellLayout::kAuto)
      : gamma_max_(gamma_max), layout_(layout) {}
  void find(const Box<D>& box, std::span<const Vec<D>> x, std::span<const double> radius, double skin,
            std::vector<Pair<D>>& out) override;
  std::string name() const override { return layout_ == CellLayout::kPaper ? "microcell" : "cell-list"; }
  const MicrocellStats& stats() const { return stats_; }

 private:
  void emit(int p, int q, const IVec<D>& cell_shift, const Vec<D>& l, double r2, std::vector<Pair<D>>& out) const;

  double gamma_max_;
  CellLayout layout_;
  MicrocellStats stats_;
  // Reused between calls so a query in a hot loop allocates nothing once warm.
  std::vector<int> cell_of_;
  std::vector<int> cell_start_;
  std::vector<int> sorted_;
  std::vector<int> scratch_;
  std::vector<Vec<D>> xw_;         // wrapped Cartesian positions, in cell order
  std::vector<double> rs_;         // radii, in cell order
  std::vector<long long> linear_;  // linear index offset of each stencil offset (interior cells)
  std::vector<IVec<D>> wraps_;     // integer image that wraps each particle into the cell
  std::vector<IVec<D>> offsets_;
  std::vector<std::vector<Pair<D>>> thread_out_;  // per-thread output, concatenated in order
};

extern template class BruteForceSearch<2>;
extern template class BruteForceSearch<3>;
extern template class MicrocellSearch<2>;
extern template class MicrocellSearch<3>;

}  // namespace granular
