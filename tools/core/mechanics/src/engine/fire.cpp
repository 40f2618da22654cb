#include "engine/fire.hpp"

#include <array>
#include <cmath>
#include <cstdio>
#include <limits>
#include <vector>

#include "engine/fire_region.hpp"
#include "engine/kinematics.hpp"
#include "granular/mechanics/diagnostics.hpp"

namespace granular::mechanics::engine {
namespace {

// FIRE's masses, adapted at its resets (the power g . v turned negative): the particles that each
// carry more than `share` of the negative power (and kHeavyOverAverage times the average) get
// kHeavyFactor heavier, up to kHeavyCap times their starting mass. A reset zeroes the velocities,
// so nothing else changes. With the stiffness diagonal as masses, a sphere with no or weak contacts
// when the relaxation starts is massed at the floor, and once it touches a neighbour it is unstable
// at dt_max (omega^2 = k / m ~ 100 against (2 / dt)^2 = 16): its overshoot resets FIRE for the
// whole packing, again and again, and halves dt each time. A heavier floor for everyone cured that
// but stalled one 48-sphere test; this makes heavier only the spheres that overshoot. In a small
// packing 5 % is no more than a sphere's fair share, so the share must also be kHeavyOverAverage
// times the average (48 spheres, DeformPhysics.FireCycleFixesMeetTheToleranceInFewerSteps's run:
// 13 458 FIRE steps with fixed masses, 19 360 at a share of 0.05, 30 125 at 0.1, 14 841 at 0.2).
constexpr double kHeavyOverAverage = 10.0;
constexpr double kHeavyFactor = 4.0;
constexpr double kHeavyCap = 64.0;
// A FIRE round that still cuts the miss to this fraction of the last round's is converging steadily.
constexpr double kSteadyRoundGain = 2.0 / 3.0;
// Debug lines: FIRE's state every this many steps.
constexpr long long kTraceEvery = 10000;

template <int D, int ND>
long make_heavier(const Context<D>& ctx, const Eigen::VectorXd& v, double share, Eigen::VectorXd& mass,
                  const Eigen::VectorXd& mass0) {
  const int n = ctx.s.size();
  const Eigen::VectorXd& g = ctx.w.loop.g;
  auto power = [&](int i) {
    return g.template segment<ND>(static_cast<long>(i) * ND).dot(v.template segment<ND>(static_cast<long>(i) * ND));
  };
  double negative = 0.0;
  for (int i = 0; i < n; ++i) negative += std::min(power(i), 0.0);
  const double over = std::max(share, kHeavyOverAverage / n) * negative;
  long made = 0;
  for (int i = 0; i < n; ++i) {
    if (!(power(i) < over)) continue;
    for (long d = static_cast<long>(i) * ND; d < static_cast<long>(i + 1) * ND; ++d)
      mass[d] = std::min(kHeavyFactor * mass[d], kHeavyCap * mass0[d]);
    ++made;
  }
  return made;
}

// FIRE's masses: the stiffness diagonal (Jacobi), at least `floor` times its mean, and for the
// controlled strains their diagonal stiffness. Fixed for the whole relaxation (but for
// make_heavier).
template <int D, int ND>
void jacobi_masses(Context<D>& ctx, double floor_fraction, Eigen::VectorXd& mass, Eigen::VectorXd& me) {
  auto& w = ctx.w;
  const int mm = ctx.modes();
  Eigen::MatrixXd Kee;
  w.net.ensure_list(ctx.s);
  ctx.template evaluate<ND>();
  me.resize(mm);
  w.assembly.template assemble_diagonal<ND>(ctx.s, w.net, w.active, ctx.ctl, Kee, AssemblyChoice{0.0, false, true},
                                            mass);
  double dsum = 0.0;
  int dc = 0;
  for (long d = 0; d < mass.size(); ++d)
    if (mass[d] > 0.0) dsum += mass[d], ++dc;
  const double floor = floor_fraction * (dc ? dsum / dc : 1.0);
  for (long d = 0; d < mass.size(); ++d) mass[d] = std::max(mass[d], floor);
  for (int k = 0; k < mm; ++k) me[k] = std::max(Kee(k, k), 1e-12);
}

// One FIRE step's motion: the cell strains by dE, every particle moves affinely with it (and spins
// with its mean spin) plus its own step dq, both scaled by `scale` (with the velocities) when the
// step was capped. Block by block on threads, as the step's other passes.
template <int D, int ND>
void move_by(State<D>& s, const Mat<D>& dE, double scale, Eigen::VectorXd& dq, Eigen::VectorXd& v, int nt) {
  const long n = s.size();
  const long nb = (n + kVecBlock - 1) / kVecBlock;
  s.box.deform(dE);
  const Rot<D> spin = spin_of<D>(dE);
#pragma omp parallel for schedule(static) num_threads(nt) if (nt > 1)
  for (long b = 0; b < nb; ++b) {
    const long first = b * kVecBlock, end = std::min<long>(n, (b + 1) * kVecBlock);
    if (scale < 1.0) {
      dq.segment(first * ND, end * ND - first * ND) *= scale;
      v.segment(first * ND, end * ND - first * ND) *= scale;
    }
    for (long i = first; i < end; ++i) {
      s.position[i] = Box<D>::affine(dE, s.position[i]) + dq.template segment<D>(static_cast<long>(i) * ND);
      if constexpr (ND > D) s.rotation[i] += spin + dq.template segment<ND - D>(static_cast<long>(i) * ND + D);
    }
  }
}

// The region relaxed alone (fire_region.hpp): the particles above the tolerance and those within
// kRegionHops candidate pairs of them; tried when at most one particle in kRegionSeedRoom is above
// it, again kRegionPause steps after a try that was not worth it or after a region's relaxation.
// Measured on 10^4 spheres (triaxial, mu 0.5, increments 4e-4 at 2e-2, 5 increments; FIRE steps
// with each region step counted at its share of the pairs): 1667 without regions; 1346, 1402,
// 1427 and 1417 at 1, 2, 3 and 4 hops. A region's motion unbalances the held particles around
// it (a few hundred above the tolerance after a region of 700), so a wider one does not pay.
constexpr int kRegionHops = 1;
constexpr long kRegionSeedRoom = 256;
constexpr long long kRegionPause = 10;

// FIRE's dynamic state, shared by the whole relaxation's steps and a region's.
struct FireMotion {
  double dt, alpha;
  int npos = 0;
  long long resets = 0;
};

enum class RegionEnd { kBalanced, kGrow, kStopped };

// A region's relaxation: FIRE's steps on the region's mobile particles alone, the cell and every
// other particle held, until every member is in balance (kBalanced), or the mobile ones are and
// some of their neighbours are not (kGrow: a region around those comes next), or the step budget,
// a cycle's restarts or a rebuild of the neighbour list ends it (kStopped). The members' forces are
// exact at every step (PairLoop::evaluate_region), and no other particle's changes.
template <int D, int ND>
RegionEnd relax_region(Context<D>& ctx, const FireParams& prm, const Region& rg, const Eigen::VectorXd& mass, double fs,
                       Evaluation mode, Eigen::VectorXd& v, FireMotion& m, double& moved, long long& steps,
                       long long max_steps) {
  auto& w = ctx.w;
  State<D>& s = ctx.s;
  Eigen::VectorXd& g = w.loop.g;
  const double cap = 0.01 * w.scene.mean_radius;
  const double extent = 2.0 * s.box.edges().cwiseAbs().sum() + 2.0 * w.scene.max_radius;
  auto seg = [](Eigen::VectorXd& x, int i) { return x.template segment<ND>(static_cast<long>(i) * ND); };
  auto mass_of = [&](int i) { return mass.template segment<ND>(static_cast<long>(i) * ND); };
  for (; steps < max_steps; ++steps) {
    if ((steps & 63) == 0) heartbeat();
    double P = 0.0, r_mobile = 0.0, r_all = 0.0;
    for (int i : rg.mobile) P += seg(g, i).dot(seg(v, i));
    for (int i : rg.particles) {
      const double r = particle_max<D, ND>(g, s.radius, i, i + 1, true);
      r_all = std::max(r_all, r);
      if (rg.member[i] == Region::kMobile) r_mobile = std::max(r_mobile, r);
    }
    if (r_all / fs <= prm.handoff) return RegionEnd::kBalanced;
    if (r_mobile / fs <= prm.handoff) return RegionEnd::kGrow;
    if (P > 0.0) {
      if (++m.npos > prm.n_delay) {
        m.dt = std::min(1.1 * m.dt, prm.dt_max);
        m.alpha *= 0.99;
      }
    } else {
      if (prm.cycle_resets > 0 && m.resets >= prm.cycle_resets) return RegionEnd::kStopped;
      ++m.resets;
      m.npos = 0;
      m.dt *= 0.5;
      m.alpha = prm.alpha_start;
      for (int i : rg.mobile) seg(v, i).setZero();
    }
    double v2 = 0.0, f2 = 0.0;
    for (int i : rg.mobile) {
      auto vi = seg(v, i);
      const auto gi = seg(g, i);
      vi += m.dt * gi.cwiseQuotient(mass_of(i));
      v2 += vi.cwiseProduct(vi).dot(mass_of(i));
      f2 += gi.cwiseProduct(gi).cwiseQuotient(mass_of(i)).sum();
    }
    const double vn = std::sqrt(v2), fn = std::sqrt(f2);
    const double keep = 1.0 - m.alpha, mix = fn > 0.0 ? m.alpha * vn / fn : 0.0;
    double umax = 0.0;
    for (int i : rg.mobile) {
      auto vi = seg(v, i);
      if (fn > 0.0) vi = keep * vi + mix * seg(g, i).cwiseQuotient(mass_of(i));
      umax = std::max(umax, (m.dt * vi).template head<D>().norm());  // the moves the cap bounds
    }
    const double scale = umax > cap ? cap / umax : 1.0;
    for (int i : rg.mobile) {
      auto vi = seg(v, i);
      if (scale < 1.0) vi *= scale;
      s.position[i] += m.dt * vi.template head<D>();
      if constexpr (ND > D) s.rotation[i] += m.dt * vi.template tail<ND - D>();
    }
    moved = (moved + umax * scale) * (1.0 + 1e-12) + 1e-12 * extent;
    const long generation = w.net.generation();
    w.net.ensure_list(s, &moved);
    if (w.net.generation() != generation) {
      ++steps;
      return RegionEnd::kStopped;  // the region's pair indices are gone with the old list
    }
    ctx.template evaluate_region<ND>(rg, mode);
    bool finite = true;
    for (int i : rg.particles) finite = finite && seg(g, i).allFinite();
    if (!finite) {
      ++steps;
      return RegionEnd::kStopped;
    }
  }
  return RegionEnd::kStopped;
}

}  // namespace

FireParams FireParams::relaxation_first(const MechanicsOptions& o, long long steps) {
  FireParams p;
  p.max_steps = steps;
  p.handoff = o.tolerance;
  p.stress_handoff = o.stress_tolerance;
  p.mass_floor = o.relaxation_first_mass_floor;
  p.cycle_resets = o.relaxation_first_cycle_resets;
  p.heavy_share = o.relaxation_heavy_share;
  p.dt_max = o.relaxation_first_dt_max;
  p.dt_start = o.relaxation_first_dt_start;
  p.alpha_start = o.relaxation_first_alpha_start;
  p.n_delay = o.relaxation_first_delay;
  p.region_share = o.relaxation_region_share;
  return p;
}

FireParams FireParams::fallback(const MechanicsOptions& o) {
  FireParams p;
  p.max_steps = o.relaxation_steps;
  p.handoff = o.relaxation_handoff;
  return p;
}

template <int D, int ND>
FireOutcome fire_relax(Context<D>& ctx, const FireParams& prm) {
  auto& w = ctx.w;
  State<D>& s = ctx.s;
  const auto& ctl = ctx.ctl;
  FireOutcome out;
  const double stress_handoff = prm.stress_handoff < 0.0 ? prm.handoff : prm.stress_handoff;
  const int n = s.size();
  const int mm = ctx.modes();
  Eigen::VectorXd mass, me;
  jacobi_masses<D, ND>(ctx, prm.mass_floor, mass, me);
  const Eigen::VectorXd mass0 =
      prm.heavy_share > 0.0 ? mass : Eigen::VectorXd();  // the masses the growth is capped against
  long heavier = 0;
  Eigen::VectorXd v = Eigen::VectorXd::Zero(mass.size()), ve = Eigen::VectorXd::Zero(mm);
  Eigen::VectorXd dq(mass.size()), de(mm);  // the step, allocated once (6 N doubles: no mmap per step)
  // FIRE 2.0's third change (Guenole et al. 2020), half a step back when the power turns negative,
  // took more steps here (1000-sphere triaxial, 48 851 -> 50 711) and is not used.
  double dt = std::min(prm.dt_start, prm.dt_max), alpha = prm.alpha_start;
  int npos = 0;
  long long step = 0, resets = 0, capped = 0;
  const double cap = 0.01 * w.scene.mean_radius;  // largest move per step
  // The list's displacement bound (ContactNetwork::ensure_list's `moved`): unknown until the first
  // check. Each step adds its largest particle move, after the strain step's stretch of what was
  // there; the relative and absolute margins cover the round-off of the positions (|x| <~ the
  // cell's size).
  double moved = std::numeric_limits<double>::infinity();
  const double extent = 2.0 * s.box.edges().cwiseAbs().sum() + 2.0 * w.scene.max_radius;
  // Forces only at every step, and without friction no per-pair record (Evaluation::kBare).
  const Evaluation step_mode = !ctx.o.lean_fire_steps ? Evaluation::kSettle
                               : w.scene.frictional   ? Evaluation::kLean
                                                      : Evaluation::kBare;
  bool bare_records = false;  // the last evaluation was a bare step
  const bool trace = debug_enabled();
  // The vector work of a step in three fused passes over blocks of kVecBlock particles, on
  // threads. Sums are taken per block with Eigen's own reductions and added in block order, so
  // they do not depend on the thread count, and a single block gives the bits of the whole-vector
  // expressions. Maxima and element-wise updates are exact in any order.
  const long nb = (n + kVecBlock - 1) / kVecBlock;
  const int nt = w.scene.particle_threads(n);
  std::vector<std::array<double, 2>> part(static_cast<std::size_t>(nb));
  std::vector<double> part_max(static_cast<std::size_t>(nb));
  auto first_of = [&](long b) { return b * kVecBlock; };                         // block b's particles
  auto end_of = [&](long b) { return std::min<long>(n, (b + 1) * kVecBlock); };  // are [first, end)
  auto lo_of = [&](long b) { return first_of(b) * ND; };                         // and its dofs
  auto len_of = [&](long b) { return end_of(b) * ND - lo_of(b); };
  Eigen::VectorXd& g = w.loop.g;
  Region region;
  long long next_region = 0;  // the first step a region may be tried at
  for (; step < prm.max_steps; ++step) {
    if ((step & 63) == 0) heartbeat();
    const Eigen::VectorXd ge = ctx.stress_residual();
    const double fs = ctx.force_scale();
    double rmax = 0.0, P = 0.0;  // the residual norm (x fs) and the power g . v
#pragma omp parallel for schedule(static) num_threads(nt) if (nt > 1)
    for (long b = 0; b < nb; ++b) {
      part[b][0] = g.segment(lo_of(b), len_of(b)).dot(v.segment(lo_of(b), len_of(b)));
      part_max[b] = particle_max<D, ND>(g, s.radius, first_of(b), end_of(b), true);
    }
    for (long b = 0; b < nb; ++b) {
      P += part[b][0];
      rmax = std::max(rmax, part_max[b]);
    }
    const double residual = rmax / fs;
    if (trace && step % kTraceEvery == 0) {
      char line[200];
      std::snprintf(line, sizeof line, "fire %lld: residual %.3e, stress error %.3e, p %.6e, dt %.3g, resets %lld",
                    step, residual, ctx.stress_error(ge), ctx.pressure(), dt, resets);
      debug_line(line);
    }
    if (residual <= prm.handoff && ctx.stress_error(ge) <= stress_handoff) break;
    if (prm.unloaded_below > 0.0 && ctx.pressure() < prm.unloaded_below) {
      out.unloaded = true;
      break;
    }
    if (prm.region_share > 0.0 && step >= next_region && ctx.stress_error(ge) <= stress_handoff) {
      next_region = step + kRegionPause;
      const double threshold = prm.handoff * fs;
      auto build = [&](long max_seeds) {
        return build_region<D, ND>(w.net, g, s.radius, threshold, max_seeds, kRegionHops, prm.region_share, region);
      };
      if (build(n / kRegionSeedRoom)) {
        // The region moves alone: everything else, and the cell, at rest where it is. A region
        // whose mobile particles balance but not all their neighbours is followed by one around
        // those, however many, while its pairs stay within the share (every force is exact
        // throughout: nothing outside a region moves).
        ve.setZero();
        FireMotion m{dt, alpha, npos, resets};
        const long long before = step;
        RegionEnd end;
        do {
          for (int i = 0; i < n; ++i)
            if (region.member[i] != Region::kMobile) v.template segment<ND>(static_cast<long>(i) * ND).setZero();
          end = relax_region<D, ND>(ctx, prm, region, mass, fs, step_mode, v, m, moved, step, prm.max_steps);
          ++out.regions;
        } while (end == RegionEnd::kGrow && build(n));
        out.region_steps += step - before;
        dt = m.dt, alpha = m.alpha, npos = m.npos, resets = m.resets;
        ctx.template evaluate<ND>(step_mode);  // the whole network again: every sum, every particle
        bare_records = step_mode == Evaluation::kBare;
        next_region = step + kRegionPause;
        continue;
      }
    }
    P += ge.dot(ve);
    if (P > 0.0) {
      if (++npos > prm.n_delay) {
        dt = std::min(1.1 * dt, prm.dt_max);
        alpha *= 0.99;
      }
    } else {
      if (prm.cycle_resets > 0 && resets >= prm.cycle_resets) {
        out.cycled = true;
        break;
      }
      ++resets;
      if (prm.heavy_share > 0.0) heavier += make_heavier<D, ND>(ctx, v, prm.heavy_share, mass, mass0);
      npos = 0;
      dt *= 0.5;
      alpha = prm.alpha_start;
      v.setZero();
      ve.setZero();
    }
    // v += dt M^-1 g, then the sums of |v|_M^2 and |g|_M^-1^2.
#pragma omp parallel for schedule(static) num_threads(nt) if (nt > 1)
    for (long b = 0; b < nb; ++b) {
      auto vb = v.segment(lo_of(b), len_of(b));
      const auto gb = g.segment(lo_of(b), len_of(b));
      const auto mb = mass.segment(lo_of(b), len_of(b));
      vb += dt * gb.cwiseQuotient(mb);
      part[b][0] = vb.cwiseProduct(vb).dot(mb);
      part[b][1] = gb.cwiseProduct(gb).cwiseQuotient(mb).sum();
    }
    ve += dt * ge.cwiseQuotient(me);
    double v2 = 0.0, f2 = 0.0;
    for (long b = 0; b < nb; ++b) v2 += part[b][0], f2 += part[b][1];
    const double vn = std::sqrt(v2 + ve.cwiseProduct(ve).dot(me));
    const double fn = std::sqrt(f2 + ge.cwiseProduct(ge).cwiseQuotient(me).sum());
    // The FIRE mixing, the step dq = dt v and its largest particle move.
    const double keep = 1.0 - alpha, mix = fn > 0.0 ? alpha * vn / fn : 0.0;
#pragma omp parallel for schedule(static) num_threads(nt) if (nt > 1)
    for (long b = 0; b < nb; ++b) {
      auto vb = v.segment(lo_of(b), len_of(b));
      if (fn > 0.0)
        vb = keep * vb + mix * g.segment(lo_of(b), len_of(b)).cwiseQuotient(mass.segment(lo_of(b), len_of(b)));
      dq.segment(lo_of(b), len_of(b)) = dt * vb;
      part_max[b] = particle_max<D, ND>(dq, s.radius, first_of(b), end_of(b), false);
    }
    if (fn > 0.0) ve = keep * ve + mix * ge.cwiseQuotient(me);
    de = dt * ve;
    double umax = 0.0;
    for (long b = 0; b < nb; ++b) umax = std::max(umax, part_max[b]);
    const double emax = mm ? de.cwiseAbs().maxCoeff() : 0.0;
    double scale = 1.0;
    if (umax > cap) scale = cap / umax;
    if (emax * scale > 1e-3 * ctx.o.max_strain_step) scale = 1e-3 * ctx.o.max_strain_step / emax;
    if (scale < 1.0) {
      ++capped;
      de *= scale;
      ve *= scale;
    }
    Mat<D> dE = Mat<D>::Zero();
    for (int k = 0; k < mm; ++k) dE += de[k] * ctl.controlled[k].mode;
    move_by<D, ND>(s, dE, scale, dq, v, nt);
    moved = (moved * (1.0 + dE.norm()) + umax * scale) * (1.0 + 1e-12) + 1e-12 * extent;
    w.net.ensure_list(s, &moved);
    ctx.template evaluate<ND>(step_mode);  // accept() and restart_history() fused in
    bare_records = step_mode == Evaluation::kBare;
    // Block by block, on the threads whose blocks they are (the same decision as one scan of g).
    bool finite = true;
#pragma omp parallel for schedule(static) reduction(&& : finite) num_threads(nt) if (nt > 1)
    for (long b = 0; b < nb; ++b) finite = finite && g.segment(lo_of(b), len_of(b)).allFinite();
    if (!finite) break;
  }
  // The records of the last bare step: the same lean evaluation at the same positions writes what
  // the steps used to (the active flags, the forces, the accepted set), so what follows the
  // relaxation (count_changes, store_contacts, a list rebuild's carried contacts) sees the same bits.
  if (bare_records) ctx.template evaluate<ND>(Evaluation::kLean);
  if (trace) {
    char line[200];
    std::snprintf(
        line, sizeof line,
        "fire: %lld steps (%lld in %lld regions), %lld resets, %lld capped, dt %.3g, residual %.3e, %ld made heavier",
        step, out.region_steps, out.regions, resets, capped, dt, ctx.template residual_norm<ND>(ctx.force_scale()),
        heavier);
    debug_line(line);
  }
  out.steps = step;
  return out;
}

template <int D, int ND>
long long relax_first_rounds(Context<D>& ctx, bool& relaxed) {
  const MechanicsOptions& o = ctx.o;
  relaxed = false;
  long long steps = 0;
  double before = std::numeric_limits<double>::infinity();
  long long in_round = 0;
  for (int round = 0; !relaxed; ++round) {
    const FireOutcome f = fire_relax<D, ND>(ctx, FireParams::relaxation_first(o, o.relaxation_first_steps - in_round));
    steps += f.steps;
    ctx.w.region_steps += f.region_steps;
    in_round += f.steps;
    const double miss = std::max(ctx.template residual_norm<ND>(ctx.force_scale()) / o.tolerance,
                                 ctx.stress_error(ctx.stress_residual()) / o.stress_tolerance);
    relaxed = miss <= 1.0;
    if (!relaxed && f.cycled && in_round < o.relaxation_first_steps) {
      --round;  // the same round, started again from rest
      continue;
    }
    in_round = 0;
    const bool steady = miss < kSteadyRoundGain * before;
    before = miss;
    const int budget = ctx.w.long_relaxation ? o.relaxation_first_max_rounds : o.relaxation_first_rounds;
    if (round + 1 >= budget && (!steady || round + 1 >= o.relaxation_first_max_rounds)) break;
  }
  return steps;
}

#define GRANULAR_FIRE(D, ND)                                              \
  template FireOutcome fire_relax<D, ND>(Context<D>&, const FireParams&); \
  template long long relax_first_rounds<D, ND>(Context<D>&, bool&);
GRANULAR_FIRE(2, 2)
GRANULAR_FIRE(2, 3)
GRANULAR_FIRE(3, 3)
GRANULAR_FIRE(3, 6)
#undef GRANULAR_FIRE

}  // namespace granular::mechanics::engine
