// Cached jammed packings shared by the tests (made once per test binary, a few seconds).
#include "helpers.hpp"

#include <cstdio>
#include <cstdlib>
#include <stdexcept>

namespace mphys {
namespace {

// mu > 0: jammed with that preparation friction, stopping at jamming.
template <int D>
State<D> make_jammed(const PackOptions& po, double P, double mu = 0.0) {
  std::mt19937_64 rng(po.seed);
  State<D> s = pack<D>(po, rng);
  CompactOptions co;
  co.phi_target = D == 3 ? 0.66 : 0.86;  // above what the approach reaches: stop after it
  co.pressure = P;
  co.max_cycles = 0;
  co.mechanics.mu = mu;
  co.stop_at_jamming = mu > 0.0;
  if (std::getenv("MPHYS_LOG")) co.log = [](const std::string& l) { std::fprintf(stderr, "%s\n", l.c_str()); };
  try {
    run_compact(co, s);
  } catch (const CompactFailed&) {
    // Expected: the state holds the packing equilibrated at P (before any shear cycle).
  }
  return s;
}

}  // namespace

const State<3>& jammed3() {
  static const State<3> s = [] {
    PackOptions po;
    po.dim = 3;
    po.n = 64;
    po.phi = 0.3;
    po.seed = 3;
    return make_jammed<3>(po, 4e-5);
  }();
  return s;
}

const State<3>& jammed3_frictional() {
  static const State<3> s = [] {
    PackOptions po;
    po.dim = 3;
    po.n = 1000;
    po.phi = 0.3;
    po.seed = 1;
    return make_jammed<3>(po, 4e-5, 0.1);
  }();
  return s;
}

PackOptions jammed2_recipe() {
  PackOptions po;
  po.dim = 2;
  po.n = 60;
  po.phi = 0.45;
  po.radii = {{1.4, 30}, {1.0, 30}};
  po.seed = 5;
  return po;
}

const State<2>& jammed2() {
  static const State<2> s = make_jammed<2>(jammed2_recipe(), 6e-5);
  return s;
}

}  // namespace mphys
