#include "engine/newton.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>

#include <Eigen/LU>

#include "engine/kinematics.hpp"
#include "granular/mechanics/diagnostics.hpp"

namespace granular::mechanics::engine {
namespace {
using Clock = std::chrono::steady_clock;

// Move from the saved base by alpha times the step (fluctuations dq, strain de).
template <int D, int ND>
void apply(Context<D>& ctx, NewtonMemory<D>& mem, double alpha, const Eigen::VectorXd& de) {
  auto& w = ctx.w;
  State<D>& s = ctx.s;
  const Eigen::VectorXd& dq = w.dq;
  Mat<D> dE = Mat<D>::Zero();
  for (int k = 0; k < ctx.modes(); ++k) dE += alpha * de[k] * ctx.ctl.controlled[k].mode;
  mem.trial_dE = dE;
  s.box.set_edges(w.base_H * (Mat<D>::Identity() + dE).transpose());
  const int n = s.size();
  const Rot<D> spin = spin_of<D>(dE);
  for (int i = 0; i < n; ++i) {
    s.position[i] = w.base_x[i] + dE * w.base_x[i] + alpha * dq.template segment<D>(static_cast<long>(i) * ND);
    if constexpr (ND > D)
      s.rotation[i] = w.base_rot[i] + spin + alpha * dq.template segment<ND - D>(static_cast<long>(i) * ND + D);
  }
}
}  // namespace

NewtonParams NewtonParams::from(const MechanicsOptions& o) {
  NewtonParams p;
  p.max_iterations = o.max_iterations;
  p.shift = o.shift;
  p.max_displacement = o.max_displacement;
  p.max_strain_step = o.max_strain_step;
  p.overlap_cap = o.overlap_cap;
  p.line_search = o.line_search;
  p.geometric_stiffness = o.geometric_stiffness;
  p.touch_release = o.touch_release;
  return p;
}

template <int D, int ND>
bool solve_correction(Context<D>& ctx, const NewtonParams& p, NewtonMemory<D>& mem, const Eigen::VectorXd& ge,
                      Eigen::VectorXd& de) {
  auto& w = ctx.w;
  State<D>& s = ctx.s;
  const int n = s.size();
  const int mm = ctx.modes();
  Eigen::MatrixXd Kee, S;
  // Frictional: up to two re-solves with the active-set guess of flag_unloading.
  w.active.clear(w.net.pairs.size());
  for (int pass = 0;; ++pass) {
    bool solved = false;
    for (int attempt = 0; attempt < 3 && !solved; ++attempt) {
      // attempt 0: as configured; 1: elastic K only (an indefinite K refused); 2: a larger shift.
      if (attempt == 1 && !mem.geometric) continue;
      if (attempt >= 1) mem.geometric = false;
      const AssemblyChoice choice{attempt == 2 ? 1e3 * std::max(mem.lm, 1e-9) : mem.lm, mem.geometric, false};
      w.assembly.template assemble<ND>(s, w.net, w.active, ctx.ctl, Kee, choice);
      const auto t0 = Clock::now();
      const SparseMatrix& K = w.assembly.K();
      LinearSolver& ls = w.solvers.prepare(K, w.assembly.nonsymmetric, w.assembly.pattern_generation());
      const SolveStats fst = ls.factorize(K);
      bool ok = fst.ok;
      // Inexact Newton: an iterative solve that ran out of budget short of its tolerance but cut
      // the residual by half still gives a descent direction (relaxation and CG lower the
      // quadratic model from x = 0); the line search takes care of the rest. (Southwell
      // relaxation needs O(n cond K) relaxations: near jamming, with the 1e-9 shift, it never
      // reaches a tight tolerance.)
      const bool iterative = w.solvers.iterative(ls);
      auto usable = [&](const SolveStats& st) { return st.ok || (iterative && st.residual < 0.5); };
      if (ok) {
        w.y0.setZero(static_cast<long>(n) * ND);
        const SolveStats st = ls.solve(w.loop.g, w.y0);
        w.solver_iterations += st.iterations;
        ok = usable(st);
        w.Y.resize(static_cast<long>(n) * ND, mm);
        for (int k = 0; k < mm && ok; ++k) {
          w.tmp.setZero(static_cast<long>(n) * ND);
          const SolveStats sk = ls.solve(w.assembly.Kxe.col(k), w.tmp);
          w.solver_iterations += sk.iterations;
          ok = usable(sk);
          w.Y.col(k) = w.tmp;
        }
        ok = ok && w.y0.allFinite() && w.Y.allFinite();
      }
      w.solver_seconds += std::chrono::duration<double>(Clock::now() - t0).count();
      solved = ok;
    }
    if (!solved) return false;
    if (mm > 0) {
      const Eigen::MatrixXd& Kex = w.assembly.Kex;
      S = Kee - Kex.transpose() * w.Y;
      for (int k = 0; k < mm; ++k) {
        const double floor = std::max(1e-9 * std::abs(Kee(k, k)), 1e-14 * s.box.volume());
        if (S(k, k) < floor) S(k, k) = floor;  // unjammed: no resistance, the strain cap limits it
      }
      de = S.fullPivLu().solve(ge - Kex.transpose() * w.y0);
      if (!de.allFinite()) de.setZero();
      // Cap the strain first, then take the fluctuations that go with the capped strain: a floppy
      // controlled mode must not shrink the equilibrating part of the step.
      const double emax0 = de.cwiseAbs().maxCoeff();
      if (emax0 > p.max_strain_step) de *= p.max_strain_step / emax0;
      w.dq = w.y0 - w.Y * de;
    } else {
      w.dq = w.y0;
    }
    if (!w.scene.frictional) {
      if (pass >= 1 || w.scene.law.eps <= 0.0 || !p.touch_release ||
          w.active.template flag_touch_release<ND>(s, w.net, w.scene.law, ctx.ctl, w.dq, de) == 0)
        return true;
      continue;
    }
    if (pass >= 2) return true;
    if (w.active.template flag_unloading<ND>(s, w.net, ctx.ctl, w.dq, de) == 0) return true;
  }
}

template <int D, int ND>
void remove_rigid_translation(Context<D>& ctx) {
  auto& w = ctx.w;
  const int n = ctx.s.size();
  Vec<D> mean = Vec<D>::Zero();
  int nc = 0;
  for (int i = 0; i < n; ++i)
    if (w.loop.connected[i]) {
      mean += w.dq.template segment<D>(static_cast<long>(i) * ND);
      ++nc;
    }
  if (nc) mean /= nc;
  for (int i = 0; i < n; ++i) {
    if (w.loop.connected[i]) w.dq.template segment<D>(static_cast<long>(i) * ND) -= mean;
    else w.dq.template segment<ND>(static_cast<long>(i) * ND).setZero();
  }
}

template <int D, int ND>
double capped_step(const Context<D>& ctx, const NewtonParams& p, const Eigen::VectorXd& de) {
  const auto& w = ctx.w;
  const State<D>& s = ctx.s;
  const int n = s.size();
  double umax = 0.0;
  for (int i = 0; i < n; ++i) {
    umax = std::max(umax, w.dq.template segment<D>(static_cast<long>(i) * ND).norm());
    if constexpr (ND > D)
      umax = std::max(umax, s.radius[i] * w.dq.template segment<ND - D>(static_cast<long>(i) * ND + D).norm());
  }
  double alpha = 1.0;
  double cap = p.max_displacement * w.scene.mean_radius;
  if (p.overlap_cap > 0.0)
    cap = std::min(cap, std::max(p.overlap_cap * w.loop.mean_overlap, 1e-6 * w.scene.mean_radius));
  if (umax > cap) alpha = cap / umax;
  const double emax = ctx.modes() ? de.cwiseAbs().maxCoeff() : 0.0;
  if (emax * alpha > p.max_strain_step) alpha = p.max_strain_step / emax;
  return alpha;
}

template <int D, int ND>
bool line_search(Context<D>& ctx, const NewtonParams& p, NewtonMemory<D>& mem, const Eigen::VectorXd& ge, double alpha,
                 const Eigen::VectorXd& de) {
  auto& w = ctx.w;
  State<D>& s = ctx.s;
  const int n = s.size();
  const bool potential = ctx.stress.potential();
  const double mean_radius = w.scene.mean_radius;
  for (int i = 0; i < n; ++i) w.base_x[i] = s.position[i];
  if constexpr (ND > D)
    for (int i = 0; i < n; ++i) w.base_rot[i] = s.rotation[i];
  w.base_H = s.box.edges();
  // Energy differences below round-off of the enthalpy (close to convergence) cannot rank trial
  // points: there the residual norm decides. The band is the enthalpy's actual round-off
  // (16 eps_mach sqrt(sum_c (f_c |l_c|)^2), PairLoop::energy_noise). A band 1000x wider
  // (1e-13 |U + P V|) let Newton cycle at a frictionless saddle (a particle whose contacts are
  // nearly coplanar, held only by a contact at the edge of opening): the enthalpy drop of the step
  // that leaves the saddle (~4e-17 at a residual of 1e-6, 48 spheres) was inside the band, and
  // the residual norm, which the saddle attracts, decided.
  mem.trial_dE.setZero();
  const double r0 = ctx.stress.merit(w.loop.g, ge, mean_radius);
  const double m0 = potential ? ctx.stress.enthalpy(w.loop.energy, w.base_H, mem.trial_dE) : r0;
  const double band = potential ? 16.0 * std::numeric_limits<double>::epsilon() * w.loop.energy_noise + 1e-300 : 0.0;
  apply<D, ND>(ctx, mem, alpha, de);
  if (!p.line_search) return true;
  double best_alpha = alpha, best_m = std::numeric_limits<double>::quiet_NaN();
  for (int ls = 0; ls < (potential ? 8 : 4); ++ls) {
    // No list rebuild here: the step caps keep every move within the skin margin that
    // ensure_list leaves (it rebuilds at half the skin). A trial evaluation must not disturb the
    // "was_active" bookkeeping of the accepted state.
    ctx.template evaluate<ND>();
    const double rt = ctx.stress.merit(w.loop.g, ctx.stress_residual(), mean_radius);
    double mt = potential ? ctx.stress.enthalpy(w.loop.energy, w.base_H, mem.trial_dE) : rt;
    // Within the band the residual ranks the trials (so the least bad trial is the one with the
    // smallest residual, not the first, when none improves).
    if (potential && std::abs(mt - m0) <= band) mt = m0 + band * std::tanh(std::log((rt + 1e-300) / (r0 + 1e-300)));
    if (std::isnan(best_m) || mt < best_m) {
      best_m = mt;
      best_alpha = alpha;
    }
    if (mt < m0) break;
    alpha *= 0.5;
    apply<D, ND>(ctx, mem, alpha, de);
  }
  if (alpha != best_alpha) apply<D, ND>(ctx, mem, best_alpha, de);
  const bool improved = best_m < m0;
  if (improved) mem.lm = std::max(p.shift, 0.1 * mem.lm);
  else mem.lm = std::min(1e-1, 100.0 * mem.lm);
  if (debug_enabled()) {
    char line[240];
    std::snprintf(line, sizeof line, "newton: alpha %.3e, merit %.3e -> %.3e, shift %.1e, active %d, geometric %d",
                  best_alpha, m0, best_m, mem.lm, w.loop.n_active, int(mem.geometric));
    debug_line(line);
  }
  return improved;
}

#define GRANULAR_NEWTON(D, ND)                                                                                         \
  template bool solve_correction<D, ND>(Context<D>&, const NewtonParams&, NewtonMemory<D>&, const Eigen::VectorXd&,    \
                                        Eigen::VectorXd&);                                                             \
  template void remove_rigid_translation<D, ND>(Context<D>&);                                                          \
  template double capped_step<D, ND>(const Context<D>&, const NewtonParams&, const Eigen::VectorXd&);                  \
  template bool line_search<D, ND>(Context<D>&, const NewtonParams&, NewtonMemory<D>&, const Eigen::VectorXd&, double, \
                                   const Eigen::VectorXd&);
GRANULAR_NEWTON(2, 2)
GRANULAR_NEWTON(2, 3)
GRANULAR_NEWTON(3, 3)
GRANULAR_NEWTON(3, 6)
#undef GRANULAR_NEWTON

}  // namespace granular::mechanics::engine
