#pragma once
// Small kinematic pieces shared by the engine's modules: the mean spin of a strain, the matrix of
// n x (.) on rotations, and a contact's generalised displacement matrices.
#include <stdexcept>
#include <string>

#include "granular/mechanics/contact_law.hpp"

namespace granular::mechanics::engine {

/// Axial vector of the spin (dE - dE^T)/2: the mean-field rotation of the particles.
template <int D>
Rot<D> spin_of(const Mat<D>& dE) {
  Rot<D> w;
  if constexpr (D == 2) {
    w[0] = 0.5 * (dE(1, 0) - dE(0, 1));
  } else {
    w[0] = 0.5 * (dE(2, 1) - dE(1, 2));
    w[1] = 0.5 * (dE(0, 2) - dE(2, 0));
    w[2] = 0.5 * (dE(1, 0) - dE(0, 1));
  }
  return w;
}

/// Throws std::invalid_argument unless m is finite and upper-triangular (keeps the cell lower-triangular).
template <int D>
void check_upper(const Mat<D>& m, const char* what) {
  if (!m.allFinite()) throw std::invalid_argument(std::string(what) + " is not finite");
  for (int a = 0; a < D; ++a)
    for (int b = 0; b < a; ++b)
      if (m(a, b) != 0.0)
        throw std::invalid_argument(std::string(what) + " must be upper-triangular (keeps the cell lower-triangular)");
}

/// Matrix form of n x (.) acting on rotations: D x R.
template <int D>
Eigen::Matrix<double, D, kRotDofs<D>> ncross(const Vec<D>& n) {
  Eigen::Matrix<double, D, kRotDofs<D>> M;
  if constexpr (D == 2) {
    M << n[1], -n[0];  // n x (w z) = w (n_y, -n_x)
  } else {
    M << 0, -n[2], n[1], n[2], 0, -n[0], -n[1], n[0], 0;
  }
  return M;
}

/// Generalised displacement matrices of a contact: Delta = Bi q_i + Bj q_j.
template <int D, int ND>
void bmats(const Vec<D>& n, double Ri, double Rj, Eigen::Matrix<double, D, ND>& Bi, Eigen::Matrix<double, D, ND>& Bj) {
  constexpr int R = kRotDofs<D>;
  Bi.setZero();
  Bj.setZero();
  Bi.template leftCols<D>() = -Mat<D>::Identity();
  Bj.template leftCols<D>() = Mat<D>::Identity();
  if constexpr (ND > D) {
    const auto nc = ncross<D>(n);
    Bi.template rightCols<R>() = Ri * nc;
    Bj.template rightCols<R>() = Rj * nc;
  }
}

}  // namespace granular::mechanics::engine
