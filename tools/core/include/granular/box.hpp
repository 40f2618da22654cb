#pragma once
// Periodic simulation cell of any shape (paper Fig. 2), in 2D or 3D.
//
// Conventions (used everywhere in the project):
//  - The cell matrix `edges()` holds the cell vectors as ROWS (the H5MD `box/edges` layout):
//    row 0 = a, row 1 = b, row 2 = c. It is kept lower-triangular (a along x, b in the x-y
//    plane), which is what MDAnalysis' H5MD reader assumes; simple shear is therefore imposed
//    as x displaced in proportion to y (2D) or to z (3D: the xz component), see `deform`.
//  - Fractional coordinates s in [0,1)^D: x = H^T s (column vectors), i.e. x = s H with rows.
//  - An integer image shift n places a periodic copy at x + H^T n.
#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <cmath>
#include <stdexcept>

namespace granular {

template <int D>
using Vec = Eigen::Matrix<double, D, 1>;
template <int D>
using Mat = Eigen::Matrix<double, D, D>;
template <int D>
using IVec = Eigen::Matrix<int, D, 1>;

template <int D>
class Box {
  static_assert(D == 2 || D == 3, "Box is 2D or 3D");

 public:
  static constexpr int kDim = D;
  Box() : Box(Mat<D>::Identity()) {}
  /// A cell from its edge vectors as rows. Throws std::invalid_argument if singular or not finite.
  explicit Box(const Mat<D>& edges) { set_edges(edges); }
  /// A square or cubic cell of side L.
  static Box cube(double L) { return Box(Mat<D>::Identity() * L); }

  const Mat<D>& edges() const { return edges_; }
  void set_edges(const Mat<D>& edges) {
    if (!edges.allFinite()) throw std::invalid_argument("cell edges are not finite");
    const double det = edges.determinant();
    if (!(det > 0.0)) throw std::invalid_argument("cell edges are singular or left-handed (det <= 0)");
    edges_ = edges;
    inv_T_ = edges_.transpose().inverse();
  }

  /// Cell volume (area in 2D).
  double volume() const { return edges_.determinant(); }

  Vec<D> to_fractional(const Vec<D>& x) const { return inv_T_ * x; }
  Vec<D> to_cartesian(const Vec<D>& s) const { return edges_.transpose() * s; }
  /// Cartesian offset of the periodic image n.
  Vec<D> shift_vector(const IVec<D>& n) const { return edges_.transpose() * n.template cast<double>(); }

  /// Position folded back into the primary cell (fractional coordinates in [0,1)).
  Vec<D> wrap(const Vec<D>& x) const {
    Vec<D> s = to_fractional(x);
    for (int k = 0; k < D; ++k) {
      s[k] -= std::floor(s[k]);
      if (s[k] >= 1.0) s[k] = 0.0;  // -tiny wraps to 1.0 after floor in floating point
    }
    return to_cartesian(s);
  }

  /// The shortest periodic image of a displacement dx, exact for any cell shape. Rounding the
  /// fractional components gives a candidate v; in a strongly sheared cell it is not always the
  /// shortest, but any shorter image differs from it by |n_k| <= 2|v| / (plane distance k), so
  /// that finite set of images is searched.
  Vec<D> minimum_image(const Vec<D>& dx, IVec<D>* shift = nullptr) const {
    const Vec<D> s = to_fractional(dx);
    IVec<D> base;
    for (int k = 0; k < D; ++k) base[k] = -static_cast<int>(std::lround(s[k]));
    Vec<D> best = dx + shift_vector(base);
    IVec<D> best_n = base;
    double best_r2 = best.squaredNorm();
    const Vec<D> pd = nearest_plane_distances();
    IVec<D> reach;
    for (int k = 0; k < D; ++k) reach[k] = std::max(1, static_cast<int>(2.0 * std::sqrt(best_r2) / pd[k]));
    IVec<D> off = -reach;
    while (true) {
      const IVec<D> n = base + off;
      const Vec<D> v = dx + shift_vector(n);
      const double r2 = v.squaredNorm();
      if (r2 < best_r2) {
        best_r2 = r2;
        best = v;
        best_n = n;
      }
      int k = 0;
      while (k < D && off[k] == reach[k]) {
        off[k] = -reach[k];
        ++k;
      }
      if (k == D) break;
      ++off[k];
    }
    if (shift) *shift = best_n;
    return best;
  }

  /// Distances between opposite faces of the cell, per axis of the fractional frame
  /// (face k is spanned by the other cell vectors). A sphere of radius r fits without
  /// touching its own image iff 2r < min(nearest_plane_distances()).
  Vec<D> nearest_plane_distances() const {
    // The reciprocal vectors are the rows of inv(H^T)... their norms are 1/plane distance.
    Vec<D> d;
    for (int k = 0; k < D; ++k) d[k] = 1.0 / inv_T_.row(k).norm();
    return d;
  }

  /// Homogeneous deformation x -> (I + dE) x applied to the cell vectors. Particles are
  /// mapped affinely by the caller with `affine`. The edge rows stay lower-triangular as long as
  /// dE is UPPER-triangular (diagonal, dE(0,1): x moves with y, dE(0,2): x moves with z,
  /// dE(1,2)): the only kinds the project imposes. Simple shear in 3D is dE(0,2) = gamma.
  void deform(const Mat<D>& dE) { set_edges(edges_ * (Mat<D>::Identity() + dE).transpose()); }
  static Vec<D> affine(const Mat<D>& dE, const Vec<D>& x) { return x + dE * x; }

 private:
  Mat<D> edges_;
  Mat<D> inv_T_;  // inverse of edges^T: maps Cartesian to fractional
};

}  // namespace granular
