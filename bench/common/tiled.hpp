#pragma once
// A periodic packing tiled m x m x m: m^3 copies of the cell side by side in a cell m times larger.
// A jammed periodic packing tiled is a jammed packing of m^3 N particles with the same local
// structure (bench_threads, bench_solvers: large systems without a large compaction).
#include "granular/state.hpp"

namespace granular::bench {

inline State<3> tiled(const State<3>& s, int m) {
  if (m == 1) return s;
  State<3> t;
  const Mat<3> H = s.box.edges();  // cell vectors as rows
  t.box.set_edges(m * H);
  for (int a = 0; a < m; ++a)
    for (int b = 0; b < m; ++b)
      for (int c = 0; c < m; ++c)
        for (int i = 0; i < s.size(); ++i) {
          t.position.push_back(s.position[i] + H.transpose() * Vec<3>(a, b, c));
          t.radius.push_back(s.radius[i]);
        }
  return t;
}

}  // namespace granular::bench
