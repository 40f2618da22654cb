#pragma once
// Newton's method for one sub-step's equilibrium (the paper's Fig. 1 loop): the correction
// K [dq, de] = [g, g_e] with a bordered (Schur complement) system for the stress-controlled
// strains, the active-set passes, the rigid translation fixed, the step caps (a trust region), and
// the line search on the enthalpy (frictionless, with a potential) or on the residual norm.
#include "engine/context.hpp"

namespace granular::mechanics::engine {

/// Newton's settings, from the options (MechanicsOptions says what each is for).
struct NewtonParams {
  int max_iterations = 60;
  double shift = 1e-9;
  double max_displacement = 0.05;
  double max_strain_step = 0.02;
  double overlap_cap = 0.0;
  bool line_search = true;
  bool geometric_stiffness = false;
  bool touch_release = false;
  static NewtonParams from(const MechanicsOptions& o);
};

/// What carries from one Newton iteration of a sub-step to the next.
template <int D>
struct NewtonMemory {
  // Levenberg-Marquardt style shift: `shift` while full steps work, raised x100 after a step that
  // could not reduce the residual (unjammed, floppy or chattering configurations), lowered x10
  // after each successful one.
  double lm = 1e-9;
  bool geometric = false;            // still assembling the geometric stiffness (off once a solver refused it)
  Mat<D> trial_dE = Mat<D>::Zero();  // the line search's trial controlled strain (the enthalpy's dV)
};

/// Solve for the Newton correction into ctx.w.dq and `de`; false if the linear solver failed.
template <int D, int ND>
bool solve_correction(Context<D>& ctx, const NewtonParams& p, NewtonMemory<D>& mem, const Eigen::VectorXd& ge,
                      Eigen::VectorXd& de);

/// The correction's rigid part: the connected particles' mean fluctuation to zero, the particles
/// without contacts carried affinely (exactly zero fluctuation).
template <int D, int ND>
void remove_rigid_translation(Context<D>& ctx);

/// The step length the caps allow: no particle moves more than max_displacement (and, with
/// overlap_cap, that many mean overlaps), no controlled strain more than max_strain_step.
template <int D, int ND>
double capped_step(const Context<D>& ctx, const NewtonParams& p, const Eigen::VectorXd& de);

/// Take alpha times the correction from the current configuration, backtracking (halving) while
/// the merit does not decrease; ends at the best trial. Returns whether it improved on the start.
template <int D, int ND>
bool line_search(Context<D>& ctx, const NewtonParams& p, NewtonMemory<D>& mem, const Eigen::VectorXd& ge, double alpha,
                 const Eigen::VectorXd& de);

}  // namespace granular::mechanics::engine
