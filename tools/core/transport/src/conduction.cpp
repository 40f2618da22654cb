#include "granular/transport/conduction.hpp"

#include <Eigen/IterativeLinearSolvers>
#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>
#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace granular::transport {
namespace {

// Rank of a set of integer winding vectors, grown one vector at a time (Gram-Schmidt: exact
// enough for small integers, whose independent residuals are O(1/|v|), far above round-off).
template <int D>
struct WindingRank {
  std::array<Vec<D>, D> basis;
  int rank = 0;
  void add(const IVec<D>& n) {
    if (rank == D || n.isZero()) return;
    Vec<D> v = n.template cast<double>();
    const double scale = v.norm();
    for (int k = 0; k < rank; ++k) v -= v.dot(basis[k]) * basis[k];
    if (v.norm() > 1e-9 * scale) basis[rank++] = v.normalized();
  }
};

struct CgReport {
  int iterations = 0;
  bool converged = true;
};

// Jacobi-preconditioned conjugate gradients on the D right-hand sides at once: D independent
// recurrences sharing one pass over the matrix per iteration (the pass, not the flops, is what
// costs on these memory-bound sparse products). On packing-like 3D networks this beats Eigen's
// incomplete Cholesky (fewer but far dearer iterations) and D separate solves. Each column stops
// when |r_k| <= tol |b_k|.
template <int D>
CgReport block_jacobi_cg(const Eigen::SparseMatrix<double>& A, const Eigen::MatrixXd& B, Eigen::MatrixXd& X, double tol,
                         int max_iterations) {
  using Block = Eigen::Matrix<double, Eigen::Dynamic, D, Eigen::RowMajor>;
  const Eigen::Index u = A.rows();
  // Column-major symmetric A: column c's entries are row c's, so the product reads columns.
  const int* outer = A.outerIndexPtr();
  const int* inner = A.innerIndexPtr();
  const double* val = A.valuePtr();
  Eigen::VectorXd dinv = A.diagonal().cwiseInverse();
  Block x = Block::Zero(u, D), r = B, z(u, D), p(u, D), ap(u, D);
  Eigen::Matrix<double, 1, D> rz, bnorm, alpha, beta;
  std::array<bool, D> done{};
  for (int k = 0; k < D; ++k) {
    bnorm[k] = r.col(k).norm();
    done[k] = bnorm[k] == 0.0;
  }
  z = dinv.asDiagonal() * r;
  p = z;
  rz = (r.cwiseProduct(z)).colwise().sum();
  CgReport rep;
  auto all_done = [&] { return std::all_of(done.begin(), done.end(), [](bool b) { return b; }); };
  while (!all_done()) {
    if (rep.iterations >= max_iterations) {
      rep.converged = false;
      break;
    }
    ++rep.iterations;
    for (Eigen::Index c = 0; c < u; ++c) {
      Eigen::Matrix<double, 1, D> acc = Eigen::Matrix<double, 1, D>::Zero();
      for (int e = outer[c]; e < outer[c + 1]; ++e) acc += val[e] * p.row(inner[e]);
      ap.row(c) = acc;
    }
    const Eigen::Matrix<double, 1, D> pap = (p.cwiseProduct(ap)).colwise().sum();
    for (int k = 0; k < D; ++k) alpha[k] = done[k] || !(pap[k] > 0.0) ? 0.0 : rz[k] / pap[k];
    x += p * alpha.asDiagonal();
    r -= ap * alpha.asDiagonal();
    for (int k = 0; k < D; ++k)
      if (!done[k] && r.col(k).norm() <= tol * bnorm[k]) done[k] = true;
    z = dinv.asDiagonal() * r;
    const Eigen::Matrix<double, 1, D> rz_new = (r.cwiseProduct(z)).colwise().sum();
    for (int k = 0; k < D; ++k) beta[k] = done[k] || rz[k] == 0.0 ? 0.0 : rz_new[k] / rz[k];
    rz = rz_new;
    p = z + p * beta.asDiagonal();
  }
  X = x;
  return rep;
}
}  // namespace

std::string_view solver_name(Solver s) {
  switch (s) {
    case Solver::kAuto:
      return "auto";
    case Solver::kLdlt:
      return "ldlt";
    case Solver::kCg:
      return "cg";
  }
  return "?";
}

template <int D>
ConductionResult<D> solve_conduction(const Box<D>& box, std::span<const Vec<D>> position,
                                     std::span<const Contact<D>> contacts, std::span<const double> conductance,
                                     const ConductionOptions& options) {
  const int n = static_cast<int>(position.size());
  const int m = static_cast<int>(contacts.size());
  if (static_cast<int>(conductance.size()) != m)
    throw std::invalid_argument("solve_conduction: " + std::to_string(conductance.size()) + " conductances for " +
                                std::to_string(m) + " contacts");
  for (int c = 0; c < m; ++c) {
    const auto& k = contacts[c];
    if (k.i < 0 || k.i >= n || k.j < 0 || k.j >= n)
      throw std::invalid_argument("solve_conduction: contact " + std::to_string(c) + " joins a particle out of range");
    if (!(conductance[c] >= 0.0) || !std::isfinite(conductance[c]))
      throw std::invalid_argument("solve_conduction: contact " + std::to_string(c) +
                                  " has a negative or non-finite conductance");
    if (k.i == k.j && k.shift.isZero())
      throw std::invalid_argument("solve_conduction: contact " + std::to_string(c) + " joins a particle to itself");
  }
  const int axis = options.field_axis < 0 ? D - 1 : options.field_axis;
  if (axis >= D) throw std::invalid_argument("solve_conduction: field axis out of range");

  ConductionResult<D> res;
  const double volume = box.volume();

  // Branch vectors and the mean field.
  std::vector<Vec<D>> l(m);
  for (int c = 0; c < m; ++c) {
    const auto& k = contacts[c];
    l[c] = position[k.j] + box.shift_vector(k.shift) - position[k.i];
    if (conductance[c] > 0.0) {
      res.mean_field += conductance[c] * l[c] * l[c].transpose();
      ++res.conducting_contacts;
    }
  }
  res.mean_field /= volume;

  // Adjacency (CSR) of the conducting graph; self-contacts (a particle touching its own image)
  // join nothing but wind around the cell by their shift.
  std::vector<int> start(n + 1, 0), adj;
  for (int c = 0; c < m; ++c)
    if (conductance[c] > 0.0 && contacts[c].i != contacts[c].j) {
      ++start[contacts[c].i + 1];
      ++start[contacts[c].j + 1];
    }
  for (int p = 0; p < n; ++p) start[p + 1] += start[p];
  adj.resize(start[n]);
  {
    std::vector<int> fill(start.begin(), start.end() - 1);
    for (int c = 0; c < m; ++c)
      if (conductance[c] > 0.0 && contacts[c].i != contacts[c].j) {
        adj[fill[contacts[c].i]++] = c;
        adj[fill[contacts[c].j]++] = c;
      }
  }
  std::vector<int> self_contacts_of;  // (particle, contact) pairs, rare
  for (int c = 0; c < m; ++c)
    if (conductance[c] > 0.0 && contacts[c].i == contacts[c].j) self_contacts_of.push_back(c);

  // Components by breadth-first search, with the unwrapping images w and the winding rank.
  std::vector<int> comp(n, -1), root_of;
  std::vector<IVec<D>> w(n, IVec<D>::Zero());
  std::vector<char> tree(m, 0), closed(m, 0);
  std::vector<WindingRank<D>> ranks;
  // All components' breadth-first orders, one after the other: numbering the unknowns in this
  // order keeps neighbours close in memory (a Cuthill-McKee-like band), which the solvers like.
  std::vector<int> queue;
  queue.reserve(n);
  for (int r = 0; r < n; ++r) {
    if (comp[r] >= 0) continue;
    const int id = static_cast<int>(root_of.size());
    root_of.push_back(r);
    ranks.emplace_back();
    comp[r] = id;
    const std::size_t first = queue.size();
    queue.push_back(r);
    for (std::size_t q = first; q < queue.size(); ++q) {
      const int u = queue[q];
      for (int a = start[u]; a < start[u + 1]; ++a) {
        const int c = adj[a];
        const auto& k = contacts[c];
        const bool forward = k.i == u;
        const int v = forward ? k.j : k.i;
        const IVec<D> off = forward ? IVec<D>(k.shift) : IVec<D>(-k.shift);
        if (comp[v] < 0) {
          comp[v] = id;
          w[v] = w[u] + off;
          tree[c] = 1;
          queue.push_back(v);
        } else if (!tree[c] && !closed[c]) {
          closed[c] = 1;  // a cycle: its winding is how often it wraps around each cell vector
          ranks[id].add(w[u] + off - w[v]);
        }
      }
    }
  }
  for (int c : self_contacts_of) ranks[comp[contacts[c].i]].add(contacts[c].shift);
  const int ncomp = static_cast<int>(root_of.size());
  res.components = ncomp;
  res.component = comp;
  res.component_rank.resize(ncomp);
  for (int id = 0; id < ncomp; ++id) {
    res.component_rank[id] = ranks[id].rank;
    res.spanning_rank = std::max(res.spanning_rank, ranks[id].rank);
  }
  auto spanning = [&](int p) { return ranks[comp[p]].rank > 0; };
  for (int p = 0; p < n; ++p) (spanning(p) ? res.spanning_particles : res.floating_particles)++;
  for (int c = 0; c < m; ++c)
    if (conductance[c] > 0.0 && spanning(contacts[c].i)) ++res.spanning_contacts;

  // Grounded system over the spanning components: one root per component is held at phi' = 0.
  std::vector<int> index(n, -1);
  int u = 0;
  for (int p : queue)
    if (spanning(p) && root_of[comp[p]] != p) index[p] = u++;
  res.unknowns = u;

  Eigen::MatrixXd phi = Eigen::MatrixXd::Zero(n, D);  // phi' per particle and axis
  if (u > 0) {
    using SpMat = Eigen::SparseMatrix<double>;
    std::vector<Eigen::Triplet<double>> trip;
    trip.reserve(4 * static_cast<std::size_t>(res.spanning_contacts));
    Eigen::MatrixXd rhs = Eigen::MatrixXd::Zero(u, D);
    for (int c = 0; c < m; ++c) {
      const double g = conductance[c];
      const auto& k = contacts[c];
      if (!(g > 0.0) || k.i == k.j || !spanning(k.i)) continue;
      const int a = index[k.i], b = index[k.j];
      // Kirchhoff at i: sum_c g (G.l + phi'_i - phi'_j) = 0  =>  (L phi')_i = -sum g G.l
      if (a >= 0) {
        trip.emplace_back(a, a, g);
        rhs.row(a) -= g * l[c].transpose();
      }
      if (b >= 0) {
        trip.emplace_back(b, b, g);
        rhs.row(b) += g * l[c].transpose();
      }
      if (a >= 0 && b >= 0) {
        trip.emplace_back(a, b, -g);
        trip.emplace_back(b, a, -g);
      }
    }
    SpMat L(u, u);
    L.setFromTriplets(trip.begin(), trip.end());
    L.makeCompressed();

    Eigen::MatrixXd sol(u, D);
    Solver s = options.solver;
    if (s == Solver::kAuto) s = u <= options.ldlt_max_unknowns ? Solver::kLdlt : Solver::kCg;
    res.solver_used = s;
    if (s == Solver::kLdlt) {
      Eigen::SimplicialLDLT<SpMat> ldlt(L);
      if (ldlt.info() != Eigen::Success) throw std::runtime_error("solve_conduction: LDL^T factorisation failed");
      sol = ldlt.solve(rhs);
    } else {
      const CgReport rep = block_jacobi_cg<D>(L, rhs, sol, options.cg_tolerance,
                                              options.cg_max_iterations > 0 ? options.cg_max_iterations : 10 * u + 100);
      res.iterations = rep.iterations;
      res.converged = rep.converged;
    }
    for (int p = 0; p < n; ++p)
      if (index[p] >= 0) phi.row(p) = sol.row(index[p]);
  }
  // Rank-0 components: equipotential on their unwrapped positions, so no current flows.
  for (int p = 0; p < n; ++p) {
    if (spanning(p)) continue;
    const Vec<D> unwrapped = position[p] + box.shift_vector(w[p]);
    phi.row(p) = (unwrapped - position[root_of[comp[p]]]).transpose();
  }

  // Currents, K*, and the Kirchhoff check (every axis).
  //
  // K* is evaluated in its dissipation form K*_ab = (1/V) sum_c Q_c^(a) Q_c^(b) / g_c, where
  // Q^(a) are the currents for a unit G along axis a. With Kirchhoff satisfied it equals the
  // flux form (1/V) sum_c Q_c^(a) l_c,b (eq. 13): expand Q = g (l + dphi') and use
  // sum_c g dphi'^(a) (l_b + dphi'^(b)) = sum_i phi'^(a)_i (net current out of i) = 0. Unlike the
  // flux form it is symmetric and positive semidefinite by construction, and its error is
  // quadratic in the solver's error (it is stationary at the solution), so an iterative
  // solve at a modest tolerance already gives K* to near machine precision.
  //
  // The imbalance is measured against the largest contact current of that axis: a node whose
  // currents all vanish by symmetry would otherwise compare round-off with round-off.
  std::vector<double> net(n);
  std::vector<Vec<D>> q(m, Vec<D>::Zero());
  for (int c = 0; c < m; ++c) {
    const double g = conductance[c];
    const auto& ct = contacts[c];
    if (!(g > 0.0) || !spanning(ct.i)) continue;  // floating clusters carry exactly nothing
    for (int k = 0; k < D; ++k) q[c][k] = g * (l[c][k] + phi(ct.i, k) - phi(ct.j, k));
    res.exact += q[c] * q[c].transpose() / g;
  }
  res.exact /= volume;
  for (int k = 0; k < D; ++k) {
    std::fill(net.begin(), net.end(), 0.0);
    double qmax = 0.0;
    for (int c = 0; c < m; ++c) {
      net[contacts[c].i] += q[c][k];
      net[contacts[c].j] -= q[c][k];
      qmax = std::max(qmax, std::abs(q[c][k]));
    }
    if (qmax > 0.0)
      for (int p = 0; p < n; ++p) res.kirchhoff_residual = std::max(res.kirchhoff_residual, std::abs(net[p]) / qmax);
  }
  if (options.fields) {
    res.current.resize(m);
    for (int c = 0; c < m; ++c) res.current[c] = q[c][axis];
  }
  if (options.fields) {
    res.potential.resize(n);
    for (int p = 0; p < n; ++p) res.potential[p] = -position[p][axis] + phi(p, axis);
  }
  return res;
}

template ConductionResult<2> solve_conduction<2>(const Box<2>&, std::span<const Vec<2>>, std::span<const Contact<2>>,
                                                 std::span<const double>, const ConductionOptions&);
template ConductionResult<3> solve_conduction<3>(const Box<3>&, std::span<const Vec<3>>, std::span<const Contact<3>>,
                                                 std::span<const double>, const ConductionOptions&);

}  // namespace granular::transport
