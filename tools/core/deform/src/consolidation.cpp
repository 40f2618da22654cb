#include "consolidation.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <vector>

namespace granular::deform {
namespace {

std::string fmt(double v) {
  std::ostringstream os;
  os << v;
  return os.str();
}

// Adds one engine call's work to a running account and takes over its end state (residual,
// stress error, force scale, message): the consolidation's sub-steps and pressure stages report
// their sum as one IncrementResult.
template <int D>
void add_engine_work(mechanics::IncrementResult<D>& total, const mechanics::IncrementResult<D>& ir) {
  total.iterations += ir.iterations;
  total.solver_iterations += ir.solver_iterations;
  total.solver_seconds += ir.solver_seconds;
  total.seconds += ir.seconds;
  total.residual = ir.residual;
  total.stress_error = ir.stress_error;
  total.force_scale = ir.force_scale;
  total.message = ir.message;
}

// The last resort of a frictionless consolidation that neither Newton path reached: FIRE from the
// input with the cell's strains as degrees of freedom driven by their stress residuals
// (relax_under_control, the compaction's barostat), then Newton checks. Measured (60 spheres jammed
// at P = 1e-3 by run_compact, consolidated to 1e-6 in stages): at the stage
// p = 1e-4 Newton stalled at residual 9e-6 for 600 iterations without a contact change, and the
// stepped path too; the run then started from p = P in the input's cell shape (q/p 0.20).
constexpr long long kConsolidationRelaxationSteps = 1000000;  // as CompactOptions::final_relaxation_steps

template <int D>
mechanics::IncrementResult<D> consolidate_by_relaxation(const State<D>& input, State<D>& s, double P,
                                                        const mechanics::MechanicsOptions& m0,
                                                        mechanics::Workspace<D>& ws,
                                                        mechanics::IncrementResult<D> total) {
  s = input;
  ws = mechanics::Workspace<D>();
  const auto rr =
      mechanics::relax_under_control(s, hydrostatic_control<D>(P), m0, ws, m0.tolerance, kConsolidationRelaxationSteps);
  total.relaxation_steps += rr.steps;
  ws.substep_fraction = 1.0;
  const auto ir = mechanics::advance(s, hydrostatic_control<D>(P), m0, ws);
  add_engine_work(total, ir);
  ++total.substeps;
  total.converged = ir.converged;
  if (ir.converged) {
    total.message.clear();
    total.fraction_done = 1.0;
  }
  return total;
}

// Bring the input to the hydrostatic stress P I: the targets move from the input's stress to P I
// in steps of at most 5 % of P per component (a compacted packing at constant cell shape can hold
// a large deviator), a failing step is halved. With the run's friction and the input's contact
// history (tangential forces, sliding flags, rotations), so a frictionally prepared loose packing
// stays loose: a frictionless consolidation re-compacted packings jammed at mu_prep 0.15..1
// (phi 0.54-0.58) to 0.62-0.74 before the test began (docs/deform.md, "Row 0"). The result sums
// the engine's accounts.
template <int D>
mechanics::IncrementResult<D> consolidate(State<D>& s, double P, const DeformOptions& o,
                                          const mechanics::MechanicsOptions& mech, mechanics::Workspace<D>& ws) {
  mechanics::MechanicsOptions m0 = mech;
  m0.max_iterations = std::max(mech.max_iterations, 200);
  const auto meas = mechanics::measure(s, m0);
  const Mat<D> sig0 = 0.5 * (meas.stress + meas.stress.transpose());
  const Mat<D> goal = P * Mat<D>::Identity();
  const double dev = (sig0 - goal).cwiseAbs().maxCoeff() / P;
  mechanics::IncrementResult<D> total;
  total.converged = false;
  // Straight to P I first (frictionless: the engine minimises the enthalpy U + P V, which
  // converges reliably; frictional: pure stress control, Newton with the relaxation fallback).
  // The stepped path below is the fallback.
  {
    const State<D> before = s;
    ws.substep_fraction = 1.0;
    auto ir = mechanics::advance(s, hydrostatic_control<D>(P), m0, ws);
    if (ir.converged) {
      ir.substeps = 1;
      return ir;
    }
    s = before;
    ws = mechanics::Workspace<D>();
    total.iterations += ir.iterations;
  }
  const int n = std::max(1, static_cast<int>(std::ceil(dev / o.consolidation_step)));
  double t = 0.0, dt = 1.0 / n;
  const State<D> input = s;
  State<D> saved;
  while (t < 1.0 - 1e-12) {
    const double t1 = std::min(1.0, t + dt);
    const Mat<D> target = sig0 + t1 * (goal - sig0);
    auto c = hydrostatic_control<D>(P);
    for (auto& st : c.controlled) st.target = (st.weight.cwiseProduct(target)).sum();
    saved = s;
    ws.substep_fraction = 1.0;
    const auto ir = mechanics::advance(s, c, m0, ws);
    add_engine_work(total, ir);
    ++total.substeps;
    if (ir.converged) {
      t = t1;
    } else {
      s = saved;
      ++total.cuts;
      dt *= 0.5;
      if (dt < 1.0 / (64.0 * n)) return m0.mu > 0.0 ? total : consolidate_by_relaxation<D>(input, s, P, m0, ws, total);
    }
  }
  total.converged = true;
  total.message.clear();
  total.fraction_done = 1.0;
  return total;
}

// The pressures of a staged consolidation from the input's p_in to P: geometric, each stage changing
// the pressure by at most `factor` (finding 6 of docs/robustness.md: an input jammed at 1e-3 brought
// straight to 1e-6 lost its hydrostatic consolidation). {P} when p_in is within `factor` of P.
std::vector<double> pressure_stages(double p_in, double P, double factor) {
  const double span = std::abs(std::log(P / p_in));
  const int n = (std::isfinite(span) && span > std::log(factor))
                    ? static_cast<int>(std::ceil(span / std::log(factor) - 1e-9))
                    : 1;
  std::vector<double> stages;
  for (int k = 1; k < n; ++k) stages.push_back(p_in * std::pow(P / p_in, static_cast<double>(k) / n));
  stages.push_back(P);
  return stages;
}

// Run `stage(P_k)` for each pressure of `stages` in turn with a fresh workspace between stages,
// summing the engine's accounts; stops at the first stage that does not converge (its message
// then names the stage's pressure when there is more than one).
template <int D, class F>
mechanics::IncrementResult<D> staged(const std::vector<double>& stages, mechanics::Workspace<D>& ws, F&& stage) {
  mechanics::IncrementResult<D> total;
  for (std::size_t k = 0; k < stages.size(); ++k) {
    if (k > 0) ws = mechanics::Workspace<D>();
    const auto ir = stage(stages[k]);
    add_engine_work(total, ir);
    total.relaxation_steps += ir.relaxation_steps;
    total.substeps += ir.substeps;
    total.cuts += ir.cuts;
    total.contacts = ir.contacts;
    total.fraction_done = ir.fraction_done;
    total.applied += ir.applied;
    total.converged = ir.converged;
    total.message = ir.message;
    if (!ir.converged) {
      if (stages.size() > 1) total.message = "at stage p = " + fmt(stages[k]) + ": " + ir.message;
      break;
    }
  }
  return total;
}

}  // namespace

template <int D>
Consolidation<D> consolidate_to_pressure(State<D>& state, double p_in, double P, const DeformOptions& o,
                                         const mechanics::MechanicsOptions& mech, mechanics::Workspace<D>& ws) {
  Consolidation<D> c;
  // An input far from P (e.g. jammed at 1e-3 for a run at 1e-6) is brought there in geometric
  // stages of at most consolidation_factor each, every stage a full consolidation (finding 6).
  const State<D> input = state;
  const auto stages = pressure_stages(p_in, P, o.consolidation_factor);
  auto ir = staged<D>(stages, ws, [&](double Pk) { return consolidate<D>(state, Pk, o, mech, ws); });
  c.hydrostatic = ir.converged;
  if (!ir.converged) {
    // No hydrostatic state reachable along the path (the engine could not follow it): keep the
    // input's cell shape and only hold p = P, as the compaction did (in the same stages).
    c.message = ir.message;
    state = input;
    ws = mechanics::Workspace<D>();
    const int cons_iterations = ir.iterations;
    ir = staged<D>(stages, ws, [&](double Pk) {
      return mechanics::advance(state, mechanics::StrainControl<D>::isotropic_pressure(Pk), mech, ws);
    });
    ir.iterations += cons_iterations;
  }
  c.result = ir;
  return c;
}

template Consolidation<2> consolidate_to_pressure<2>(State<2>&, double, double, const DeformOptions&,
                                                     const mechanics::MechanicsOptions&, mechanics::Workspace<2>&);
template Consolidation<3> consolidate_to_pressure<3>(State<3>&, double, double, const DeformOptions&,
                                                     const mechanics::MechanicsOptions&, mechanics::Workspace<3>&);

}  // namespace granular::deform
