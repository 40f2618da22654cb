#include "engine/substep.hpp"

#include <algorithm>
#include <cstdio>
#include <sstream>

#include "engine/fire.hpp"
#include "engine/newton.hpp"
#include "granular/mechanics/diagnostics.hpp"

namespace granular::mechanics::engine {
namespace {

constexpr int kFallbackRounds = 2;  // relaxation fallbacks per sub-step

// The particle with the largest residual and its pairs, for the debug log of a sub-step Newton
// could not converge.
template <int D, int ND>
void log_worst_particle(const Context<D>& ctx, double fs) {
  const auto& w = ctx.w;
  const State<D>& s = ctx.s;
  int worst = 0;
  double wr = -1.0;
  for (int i = 0; i < s.size(); ++i) {
    double r = w.loop.g.template segment<D>(static_cast<long>(i) * ND).norm();
    if constexpr (ND > D)
      r = std::max(r, w.loop.g.template segment<ND - D>(static_cast<long>(i) * ND + D).norm() / s.radius[i]);
    if (r > wr) wr = r, worst = i;
  }
  char line[240];
  std::snprintf(line, sizeof line, "newton: worst particle %d, |g| %.3e, force scale %.3e", worst, wr, fs);
  debug_line(line);
  for (std::size_t p = 0; p < w.net.pairs.size(); ++p) {
    const auto& pr = w.net.pairs[p];
    if (pr.i != worst && pr.j != worst) continue;
    const auto& e = w.net.ev[p];
    std::snprintf(line, sizeof line, "  pair %d-%d active %d r %.8f overlap %.3e fn %.3e |ft| %.3e sliding %d", pr.i,
                  pr.j, int(e.active), e.l.norm(), s.radius[pr.i] + s.radius[pr.j] - e.l.norm(), e.c.fn, e.c.ft.norm(),
                  int(e.c.sliding));
    debug_line(line);
  }
}

template <int D, int ND>
SubResult run(Context<D>& ctx) {
  auto& w = ctx.w;
  State<D>& s = ctx.s;
  const MechanicsOptions& o = ctx.o;
  SubResult res;
  const int n = s.size();
  const int mm = ctx.modes();
  Eigen::VectorXd de(mm), ge;
  w.base_x.resize(n);
  if constexpr (ND > D) w.base_rot.resize(n);
  const NewtonParams np = NewtonParams::from(o);
  NewtonMemory<D> mem;
  mem.lm = np.shift;
  mem.geometric = np.geometric_stiffness;
  int it_limit = np.max_iterations, relax_rounds = 0;
  const bool restart_history = w.scene.frictional && o.history == TangentialHistory::kPerIteration;
  for (int it = 0;; ++it) {
    heartbeat();
    w.net.ensure_list(s);
    ctx.template evaluate<ND>();
    ge = ctx.stress_residual();
    const double fs = ctx.force_scale();
    res.force_scale = fs;
    res.residual = ctx.template residual_norm<ND>(fs);
    res.stress_error = ctx.stress_error(ge);
    // Contact set unchanged since the last accepted configuration (at it == 0: since the stored
    // converged state).
    const int changes = w.net.count_changes(o.tolerance * fs);
    w.net.accept();
    if (restart_history) w.net.restart_history(s);
    if (!w.loop.g.allFinite() || !w.loop.sigmaV.allFinite()) {
      res.message = "non-finite forces";
      return res;
    }
    if (res.residual <= o.tolerance && res.stress_error <= o.stress_tolerance && changes == 0) {
      res.converged = true;
      res.iterations = it;
      return res;
    }
    if (it == 0 && o.relaxation_first && o.relaxation_first_steps > 0) {
      bool relaxed = false;
      res.relaxation_steps += relax_first_rounds<D, ND>(ctx, relaxed);
      // Missed: the driver cuts the sub-step and relaxes again before handing it to Newton, whose
      // frictional iterations at large N cost a non-symmetric LU each and may not converge.
      if (!relaxed && !w.newton_after_relaxation) {  // the relaxation leaves its last residual in g
        res.residual = ctx.template residual_norm<ND>(ctx.force_scale());
        res.stress_error = ctx.stress_error(ctx.stress_residual());
        std::ostringstream msg;
        msg << "relaxation did not converge in " << res.relaxation_steps << " steps (residual " << res.residual
            << ", stress error " << res.stress_error << ")";
        res.message = msg.str();
        return res;
      }
      // Newton finishes what the rounds left, on a short budget and without the relaxation
      // fallback (the rounds were that): near a converged state it needs a few iterations, and at
      // N = 1000 each frictional iteration is 1-3 LU factorisations of 6000 unknowns (1.5 s each).
      if (!relaxed) {
        it_limit = std::min(it_limit, it + o.relaxation_first_newton_iterations);
        relax_rounds = kFallbackRounds;
      }
      continue;
    }
    if (it >= it_limit && w.allow_relax && relax_rounds < kFallbackRounds && o.relaxation_steps > 0) {
      ++relax_rounds;
      res.relaxation_steps += fire_relax<D, ND>(ctx, FireParams::fallback(o)).steps;
      it_limit = it + np.max_iterations;
      mem.lm = np.shift;
      continue;
    }
    if (it >= it_limit) {
      if (debug_enabled()) log_worst_particle<D, ND>(ctx, fs);
      std::ostringstream msg;
      msg << "not converged after " << it << " iterations";
      if (res.relaxation_steps) msg << " and " << res.relaxation_steps << " relaxation steps";
      msg << " (residual " << res.residual << ", stress error " << res.stress_error << ", contact changes " << changes
          << ")";
      res.message = msg.str();
      res.iterations = it;
      return res;
    }
    if (!solve_correction<D, ND>(ctx, np, mem, ge, de)) {
      res.message = "linear solver failed";
      res.iterations = it;
      return res;
    }
    remove_rigid_translation<D, ND>(ctx);
    // With a potential, the step must go down the enthalpy. With the geometric stiffness K is
    // indefinite at a saddle (a particle pushed by nearly coplanar contacts is unstable out of
    // their plane, stiffness -sum f_n / r), and the Newton step then heads for the saddle or the
    // maximum: an ascent direction the line search can only shrink (a 48-sphere simple shear at
    // 1.15 %: steps of 3e-5 R towards the saddle rejected for 60 iterations x 11 cuts). Reversed,
    // the step follows the negative curvature down to the next equilibrium (a real
    // rearrangement); near a stable minimum K is positive and nothing changes.
    if (ctx.stress.potential() && ctx.stress.descent_slope(w.loop.g, w.loop.sigmaV, s.box.volume(), w.dq, de) > 0.0) {
      w.dq = -w.dq;
      de = -de;
    }
    const double alpha = capped_step<D, ND>(ctx, np, de);
    line_search<D, ND>(ctx, np, mem, ge, alpha, de);
    if (debug_enabled()) {
      char line[200];
      std::snprintf(line, sizeof line, "newton %d: residual %.3e, stress error %.3e, contact changes %d, step %.3e", it,
                    res.residual, res.stress_error, changes, alpha);
      debug_line(line);
    }
  }
}

}  // namespace

template <int D>
SubResult equilibrate(WorkspaceState<D>& w, State<D>& s, const MechanicsOptions& o, const StrainControl<D>& ctl) {
  Context<D> ctx(w, s, o, ctl);
  if (w.scene.frictional) return run<D, D + kRotDofs<D>>(ctx);
  return run<D, D>(ctx);
}

template SubResult equilibrate<2>(WorkspaceState<2>&, State<2>&, const MechanicsOptions&, const StrainControl<2>&);
template SubResult equilibrate<3>(WorkspaceState<3>&, State<3>&, const MechanicsOptions&, const StrainControl<3>&);

}  // namespace granular::mechanics::engine
