// Elastic moduli from the engine's stiffness: the network without rattlers as a state of its own,
// the engine's assembly over the cell's strain modes, one factorisation of K with the rigid
// translations pinned, and the Schur complement K_ee - K_ex^T K^+ K_xe (moduli.hpp, docs/moduli.md).
#include "granular/mechanics/moduli.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <memory>
#include <numeric>
#include <stdexcept>
#include <vector>

#include "engine/workspace_impl.hpp"
#include "granular/mechanics/contact_law.hpp"
#include "granular/mechanics/solvers.hpp"

namespace granular::mechanics {
namespace {
using Clock = std::chrono::steady_clock;
double since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

// Shift of the factorised matrix, x K's mean diagonal: far below any physical stiffness of a
// balanced network (the softest modes near jamming are ~f / r ~ 1e-6 of it), so that after the
// refinement it changes no digit that matters, and large enough that a zero mode other than the
// pinned translations leaves the factorisation well defined.
constexpr double kShift = 1e-12;
constexpr int kRefinements = 4;
constexpr double kRefineUntil = 1e-14;
// CG's relative residual (options.solver == kCg, unless options.solver_tolerance): near jamming the
// Schur complement cancels most of the affine shear modulus (98 % for 10^4 spheres at P = 4e-5),
// so the solves must be far more accurate than the moduli wanted.
constexpr double kCgTolerance = 1e-12;

// The kept particles in their order (a pair's i < j stays so, as the neighbour search lists
// pairs), with the contacts among them and their tangential histories.
template <int D>
State<D> network_of(const State<D>& s, const std::vector<std::uint8_t>& keep, bool frictional) {
  State<D> net;
  net.box = s.box;
  std::vector<int> index(s.size(), -1);
  for (int i = 0; i < s.size(); ++i) {
    if (!keep[i]) continue;
    index[i] = net.size();
    net.position.push_back(s.position[i]);
    net.radius.push_back(s.radius[i]);
    if (frictional)
      net.rotation.push_back(static_cast<int>(s.rotation.size()) == s.size() ? s.rotation[i] : Rot<D>::Zero());
  }
  for (const auto& c : s.contacts) {
    if (index[c.i] < 0 || index[c.j] < 0) continue;
    Contact<D> k = c;
    k.i = index[c.i];
    k.j = index[c.j];
    net.contacts.push_back(k);
  }
  return net;
}

int find_root(std::vector<int>& parent, int i) {
  while (parent[i] != i) i = parent[i] = parent[parent[i]];
  return i;
}

// One particle of each group connected by the active pairs: the translations of a group are an
// exact zero mode of K, and the strain's loads and stresses are orthogonal to them (each contact's
// force acts on both particles with opposite signs), so pinning that particle removes the mode
// without changing the solution.
template <int D>
std::vector<int> pinned_particles(int n, const engine::ContactNetwork<D>& net) {
  std::vector<int> parent(n);
  std::iota(parent.begin(), parent.end(), 0);
  for (std::size_t p = 0; p < net.pairs.size(); ++p) {
    if (!net.ev[p].active) continue;
    const int a = find_root(parent, net.pairs[p].i), b = find_root(parent, net.pairs[p].j);
    if (a != b) parent[std::max(a, b)] = std::min(a, b);
  }
  std::vector<int> pinned;
  for (int i = 0; i < n; ++i)
    if (find_root(parent, i) == i) pinned.push_back(i);
  return pinned;
}

template <int D>
std::array<double, D * D * D * D> tensor_of(const Eigen::MatrixXd& M) {
  const Eigen::MatrixXd S = 0.5 * (M + M.transpose());
  std::array<double, D * D * D * D> C{};
  for (int i = 0; i < D; ++i)
    for (int j = 0; j < D; ++j)
      for (int k = 0; k < D; ++k)
        for (int l = 0; l < D; ++l) C[tensor_index<D>(i, j, k, l)] = S(voigt_index<D>(i, j), voigt_index<D>(k, l));
  return C;
}

template <int D>
void bulk_and_shear(const std::array<double, D * D * D * D>& C, double& B, double& G) {
  double iijj = 0.0, ijij = 0.0;
  for (int i = 0; i < D; ++i)
    for (int j = 0; j < D; ++j) {
      iijj += C[tensor_index<D>(i, i, j, j)];
      ijij += C[tensor_index<D>(i, j, i, j)];
    }
  B = iijj / (D * D);
  G = (ijij - iijj / D) / ((D - 1) * (D + 2));
}

// K with the pinned particles' translations replaced by identity rows and columns (scaled to
// K's mean diagonal), and `shift` added to every other diagonal entry.
SparseMatrix pinned_matrix(const SparseMatrix& K, const std::vector<std::uint8_t>& pinned_dof, double diag,
                           double shift) {
  SparseMatrix A = K;
  A.makeCompressed();
  double* value = A.valuePtr();
  for (int col = 0; col < A.outerSize(); ++col)
    for (int k = A.outerIndexPtr()[col]; k < A.outerIndexPtr()[col + 1]; ++k) {
      const int row = A.innerIndexPtr()[k];
      if (pinned_dof[row] || pinned_dof[col]) value[k] = row == col ? diag : 0.0;
      else if (row == col) value[k] += shift;
    }
  return A;
}

template <int D, int ND>
void compute(const State<D>& net_state, const MechanicsOptions& options, engine::WorkspaceState<D>& w, Moduli<D>& out) {
  constexpr int m = kVoigt<D>;
  const int n = net_state.size();
  const long rows = static_cast<long>(n) * ND;
  const double V = net_state.box.volume();
  StrainControl<D> modes;
  for (int r = 0; r < m; ++r) {
    const Mat<D> B = voigt_mode<D>(r);
    modes.controlled.push_back(StressTarget<D>{B, 0.5 * (B + B.transpose()), 0.0});
  }
  w.loop.template evaluate<ND>(net_state, w.net);
  w.active.clear(w.net.pairs.size());
  Eigen::MatrixXd Kee;
  // Geometric terms on (the pre-stress), every contact with its sticking stiffness, no shift.
  const engine::AssemblyChoice choice{0.0, true, true};
  w.assembly.template assemble<ND>(net_state, w.net, w.active, modes, Kee, choice);
  const SparseMatrix& K = w.assembly.K();
  const Eigen::MatrixXd& Kxe = w.assembly.Kxe;
  const Eigen::MatrixXd& Kex = w.assembly.Kex;

  out.stress = w.loop.sigmaV / V;
  out.pressure = out.stress.trace() / D;
  out.contacts_used = w.loop.n_active;
  out.unknowns = rows;
  out.symmetric = !w.assembly.nonsymmetric;
  const std::vector<int> pinned = pinned_particles<D>(n, w.net);
  std::vector<std::uint8_t> pinned_dof(rows, 0);
  for (int i : pinned)
    for (int a = 0; a < D; ++a) pinned_dof[static_cast<long>(i) * ND + a] = 1;
  out.zero_modes_pinned = D * static_cast<int>(pinned.size());
  double dsum = 0.0;
  long dcount = 0;
  for (long i = 0; i < rows; ++i) {
    const double d = K.coeff(i, i);
    if (d > 0.0) dsum += d, ++dcount;
  }
  const double dmean = dcount ? dsum / dcount : 1.0;
  out.shift = kShift * dmean;
  const SparseMatrix K0 = pinned_matrix(K, pinned_dof, dmean, 0.0);
  const SparseMatrix Ks = pinned_matrix(K, pinned_dof, dmean, out.shift);

  const auto t0 = Clock::now();
  std::unique_ptr<LinearSolver> solver;
  const bool iterative = out.symmetric && options.solver == SolverKind::kCg;
  const double cg_tolerance = options.solver_tolerance.value_or(kCgTolerance);
  const double refine_until = iterative ? std::max(kRefineUntil, cg_tolerance) : kRefineUntil;
  if (!out.symmetric) {
    solver = make_lu_solver();
  } else if (options.solver == SolverKind::kLdlt) {
    solver = make_solver(SolverKind::kLdlt, SolverSettings{});
  } else if (iterative) {
    solver = make_solver(SolverKind::kCg, SolverSettings{cg_tolerance, options.solver_max_iterations, ND});
  } else {
    solver = make_solver(SolverKind::kCholmod, SolverSettings{});
  }
  solver->analyze(Ks);
  if (!solver->factorize(Ks).ok) throw std::runtime_error("elastic_moduli: the factorisation of K failed");
  out.solver = solver->name();
  Eigen::MatrixXd Y(rows, m);
  Eigen::VectorXd b, y, r, dy;
  for (int c = 0; c < m; ++c) {
    b = Kxe.col(c);
    for (long i = 0; i < rows; ++i)
      if (pinned_dof[i]) b[i] = 0.0;
    const double bn = b.norm();
    y.setZero(rows);
    if (bn > 0.0) {
      // The shifted solve, then refinement against the unshifted K: a mode of stiffness lambda
      // keeps a relative error shift / (lambda + shift) per step.
      // An iterative solve short of its tolerance is kept: solve_residual reports it.
      solver->solve(b, y);
      if (!y.allFinite()) throw std::runtime_error("elastic_moduli: a solve with K failed");
      double res = (b - K0 * y).norm() / bn;
      for (int it = 0; it < kRefinements && res > refine_until; ++it) {
        r = b - K0 * y;
        dy.setZero(rows);
        solver->solve(r, dy);
        if (!dy.allFinite()) break;
        y += dy;
        const double next = (b - K0 * y).norm() / bn;
        if (!(next < res)) {
          y -= dy;
          break;
        }
        res = next;
      }
      out.solve_residual = std::max(out.solve_residual, res);
    }
    Y.col(c) = y;
  }
  out.seconds = since(t0);

  out.affine_voigt = Kee / V;
  out.relaxed_voigt = (Kee - Kex.transpose() * Y) / V;
  out.prestress_voigt.setZero(m, m);
  for (int r = 0; r < m; ++r)
    for (int c = 0; c < m; ++c)
      out.prestress_voigt(r, c) = (out.stress.cwiseProduct(voigt_mode<D>(r) * voigt_mode<D>(c))).sum();
}

}  // namespace

template <int D>
Mat<D> voigt_mode(int r) {
  if (r < 0 || r >= kVoigt<D>) throw std::out_of_range("voigt_mode: no such Voigt component");
  Mat<D> B = Mat<D>::Zero();
  for (int i = 0; i < D; ++i)
    for (int j = i; j < D; ++j)
      if (voigt_index<D>(i, j) == r) B(i, j) = 1.0;
  return B;
}

template <int D>
Moduli<D> elastic_moduli(const State<D>& state, const MechanicsOptions& options, Workspace<D>& ws) {
  const auto t0 = Clock::now();
  if (!(options.mu >= 0.0)) throw std::invalid_argument("elastic_moduli: friction mu must be >= 0");
  constexpr int m = kVoigt<D>;
  const bool frictional = options.mu > 0.0;
  const int n = state.size();
  Moduli<D> out;
  out.volume = state.box.volume();
  out.relaxed_voigt.setZero(m, m);
  out.affine_voigt.setZero(m, m);
  out.prestress_voigt.setZero(m, m);
  const Classification cl = classify(state, options);
  std::vector<std::uint8_t> keep(n);
  for (int i = 0; i < n; ++i) keep[i] = !cl.rattler[i] && !cl.floating[i];
  out.rattlers_excluded = cl.rattlers;
  out.floating_excluded = cl.floating_particles;
  const Measures<D> ms = measure(state, options);
  double excluded = 0.0;
  for (const auto& c : state.contacts)
    if (!keep[c.i] || !keep[c.j]) excluded = std::max(excluded, c.normal_force);
  if (ms.mean_normal_force > 0.0) {
    out.force_residual = std::max(ms.max_force_residual, ms.max_torque_residual) / ms.mean_normal_force;
    out.excluded_force = excluded / ms.mean_normal_force;
  }
  const State<D> net_state = network_of(state, keep, frictional);
  out.particles_used = net_state.size();
  if (out.particles_used > 0) {
    auto& w = engine::WorkspaceAccess<D>::state(ws);
    w.configure(net_state, options);
    // The law and the length scales of the whole packing: the kept particles' mean radius would
    // move the power law's reference force and the smoothed touch.
    const double mean_radius = std::accumulate(state.radius.begin(), state.radius.end(), 0.0) / n;
    w.scene.mean_radius = mean_radius;
    w.scene.skin = options.skin * mean_radius;
    w.scene.law = make_normal_law(options, D, mean_radius);
    w.scene.f_ref = reference_force(options, D, mean_radius);
    w.net.invalidate();  // another set of particles than the workspace's list
    w.net.ensure_list(net_state);
    w.net.load_refs(net_state);
    if (frictional) compute<D, D + kRotDofs<D>>(net_state, options, w, out);
    else compute<D, D>(net_state, options, w, out);
    w.net.invalidate();  // the caller's next engine call works on its own particles
  }
  const Eigen::MatrixXd& M = out.relaxed_voigt;
  out.stiffness_tensor = tensor_of<D>(M);
  out.affine_stiffness_tensor = tensor_of<D>(out.affine_voigt);
  bulk_and_shear<D>(out.stiffness_tensor, out.bulk_modulus, out.shear_modulus);
  bulk_and_shear<D>(out.affine_stiffness_tensor, out.affine_bulk_modulus, out.affine_shear_modulus);
  const Eigen::MatrixXd S = 0.5 * (M + M.transpose());
  out.min_eigenvalue = Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(S, Eigen::EigenvaluesOnly).eigenvalues()[0];
  const double top = M.cwiseAbs().maxCoeff();
  out.asymmetry = top > 0.0 ? (M - M.transpose()).cwiseAbs().maxCoeff() / top : 0.0;
  out.total_seconds = since(t0);
  return out;
}

template Mat<2> voigt_mode<2>(int);
template Mat<3> voigt_mode<3>(int);
template Moduli<2> elastic_moduli(const State<2>&, const MechanicsOptions&, Workspace<2>&);
template Moduli<3> elastic_moduli(const State<3>&, const MechanicsOptions&, Workspace<3>&);

}  // namespace granular::mechanics
