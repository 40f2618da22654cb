#pragma once
// A packing far from balance for the FIRE tests: `n` spheres packed loose (phi 0.30) and squeezed
// affinely to phi 0.66, deep overlaps everywhere.
#include <cmath>
#include <random>

#include "granular/pack.hpp"
#include "granular/state.hpp"

inline granular::State<3> squeezed_packing(int n, unsigned seed) {
  using namespace granular;
  PackOptions po;
  po.dim = 3;
  po.n = n;
  po.phi = 0.30;
  std::mt19937_64 rng(seed);
  State<3> s = pack<3>(po, rng);
  const double ev = std::log(0.66 / 0.30);
  const Mat<3> dE = (std::exp(-ev / 3) - 1.0) * Mat<3>::Identity();
  s.box.deform(dE);
  for (auto& x : s.position) x = Box<3>::affine(dE, x);
  s.rotation.assign(s.size(), Rot<3>::Zero());
  return s;
}
