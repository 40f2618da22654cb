#pragma once
// The Newton matrix of the current evaluation: K over the particles' unknowns on the block pattern
// of the pairs, the couplings Kxe, Kex, Kee of the stress-controlled strain modes (the bordered
// system), and, for FIRE's masses, K's diagonal alone.
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "engine/active_set.hpp"
#include "engine/block_pattern.hpp"
#include "engine/contact_network.hpp"

namespace granular::mechanics::engine {

/// How assemble() treats the contacts' stiffness.
struct AssemblyChoice {
  double shift_rel = 0.0;        // diagonal shift for floppy modes, x the mean positive diagonal
  bool geometric = false;        // add the geometric (initial-stress) stiffness (off on rattlers)
  bool elastic_sliding = false;  // sliding contacts with their sticking stiffness (FIRE's masses)
};

template <int D>
class StiffnessAssembly {
 public:
  explicit StiffnessAssembly(const Scene<D>& scene) : scene_(scene) {}

  /// K (on the pattern, rebuilt when the network was), Kxe, Kex and Kee from the last full
  /// evaluation of `net`. Returns the absolute diagonal shift applied.
  template <int ND>
  double assemble(const State<D>& s, const ContactNetwork<D>& net, const ActiveSet<D>& active,
                  const StrainControl<D>& ctl, Eigen::MatrixXd& Kee, const AssemblyChoice& choice);
  /// Only K's diagonal (the same sums in the same order: the same bits as K.coeff(d, d)), with no
  /// pattern and no shift: FIRE's masses need no more, and building the pattern for them was most
  /// of a short relaxation's cost at 10^5 spheres. Kee as assemble() gives it.
  template <int ND>
  void assemble_diagonal(const State<D>& s, const ContactNetwork<D>& net, const ActiveSet<D>& active,
                         const StrainControl<D>& ctl, Eigen::MatrixXd& Kee, const AssemblyChoice& choice,
                         Eigen::VectorXd& diagonal);

  const SparseMatrix& K() const { return pattern_.K; }
  /// Incremented whenever K's pattern is rebuilt (a solver's analysis is stale then).
  long pattern_generation() const { return pattern_generation_; }

  Eigen::MatrixXd Kxe, Kex;   // n x m each (Kex stored transposed)
  bool nonsymmetric = false;  // sliding contacts make K non-symmetric (consistent tangent)

 private:
  template <int ND>
  void assemble_into(const State<D>& s, const ContactNetwork<D>& net, const ActiveSet<D>& active,
                     const StrainControl<D>& ctl, Eigen::MatrixXd& Kee, const AssemblyChoice& choice,
                     Eigen::VectorXd* diagonal);
  void mark_rattlers(const ContactNetwork<D>& net, int n);

  const Scene<D>& scene_;
  BlockPattern pattern_;
  long built_on_ = -1;  // the network generation the pattern was built on
  long pattern_generation_ = 0;
  std::vector<std::uint8_t> rattler_;
};

extern template class StiffnessAssembly<2>;
extern template class StiffnessAssembly<3>;

}  // namespace granular::mechanics::engine
