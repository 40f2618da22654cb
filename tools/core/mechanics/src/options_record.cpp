#include "granular/mechanics/options_record.hpp"

#include <cmath>

namespace granular::mechanics {
namespace {
// A field added to MechanicsOptions must be added to to_json below: its size changes, and this
// check stops the build until the record and the expected size are updated together.
static_assert(sizeof(MechanicsOptions) == 376, "MechanicsOptions changed: record the new field in to_json");

nlohmann::json optional_number(const std::optional<double>& v) { return v ? nlohmann::json(*v) : nlohmann::json(); }
}  // namespace

nlohmann::json to_json(const MechanicsOptions& o) {
  nlohmann::json j;
  j["mu"] = std::isinf(o.mu) ? nlohmann::json("inf") : nlohmann::json(o.mu);
  j["law"] = std::string(to_string(o.law));
  j["lambda"] = o.lambda;
  j["kt_ratio"] = o.kt_ratio;
  j["reference_pressure"] = optional_number(o.reference_pressure);
  j["reference_force"] = optional_number(o.reference_force);
  j["touch_smoothing"] = o.touch_smoothing;
  j["floor_fraction"] = o.floor_fraction;
  j["tolerance"] = o.tolerance;
  j["stress_tolerance"] = o.stress_tolerance;
  j["solver"] = std::string(to_string(o.solver));
  j["solver_tolerance"] = optional_number(o.solver_tolerance);
  j["solver_max_iterations"] = o.solver_max_iterations ? nlohmann::json(*o.solver_max_iterations) : nlohmann::json();
  j["max_iterations"] = o.max_iterations;
  j["max_cuts"] = o.max_cuts;
  j["max_displacement"] = o.max_displacement;
  j["max_strain_step"] = o.max_strain_step;
  j["overlap_cap"] = o.overlap_cap;
  j["skin"] = o.skin;
  j["shift"] = o.shift;
  j["line_search"] = o.line_search;
  j["geometric_stiffness"] = o.geometric_stiffness;
  j["relaxation_steps"] = o.relaxation_steps;
  j["relaxation_after_cuts"] = o.relaxation_after_cuts;
  j["relax_frictionless"] = o.relax_frictionless;
  j["touch_release"] = o.touch_release;
  j["relaxation_handoff"] = o.relaxation_handoff;
  j["relaxation_first"] = o.relaxation_first;
  j["relaxation_first_steps"] = o.relaxation_first_steps;
  j["relaxation_first_cycle_resets"] = o.relaxation_first_cycle_resets;
  j["relaxation_first_mass_floor"] = o.relaxation_first_mass_floor;
  j["relaxation_heavy_share"] = o.relaxation_heavy_share;
  j["relaxation_first_dt_max"] = o.relaxation_first_dt_max;
  j["relaxation_first_dt_start"] = o.relaxation_first_dt_start;
  j["relaxation_first_alpha_start"] = o.relaxation_first_alpha_start;
  j["relaxation_first_delay"] = o.relaxation_first_delay;
  j["predictor"] = o.predictor;
  j["lean_fire_steps"] = o.lean_fire_steps;
  j["relaxation_region_share"] = o.relaxation_region_share;
  j["relaxation_first_rounds"] = o.relaxation_first_rounds;
  j["relaxation_first_max_rounds"] = o.relaxation_first_max_rounds;
  j["relaxation_first_newton_after_cuts"] = o.relaxation_first_newton_after_cuts;
  j["relaxation_first_newton_iterations"] = o.relaxation_first_newton_iterations;
  j["relaxation_first_newton_max_unknowns"] = o.relaxation_first_newton_max_unknowns;
  j["relaxation_accept_factor"] = o.relaxation_accept_factor;
  j["threads"] = o.threads;
  j["spatial_order_from"] = o.spatial_order_from;
  j["history"] = o.history == TangentialHistory::kPerIteration ? "per-iteration" : "per-increment";
  j["pair_slice_cut"] = optional_number(o.pair_slice_cut);
  return j;
}

nlohmann::json to_json(const CompactOptions& o) {
  nlohmann::json j;
  j["phi_target"] = o.phi_target;
  j["pressure"] = optional_number(o.pressure);
  j["shear_amplitude"] = o.shear_amplitude;
  j["shear_increment"] = o.shear_increment;
  j["approach_increment"] = o.approach_increment;
  j["approach_tolerance"] = o.approach_tolerance;
  j["jam_fraction"] = o.jam_fraction;
  j["frictional_jam_fraction"] = o.frictional_jam_fraction;
  j["max_cycles"] = o.max_cycles;
  j["stall_cycles"] = o.stall_cycles;
  j["stall_dphi"] = o.stall_dphi;
  j["phi_tolerance"] = o.phi_tolerance;
  j["stop_at_jamming"] = o.stop_at_jamming;
  j["fire_jam_fraction"] = o.fire_jam_fraction;
  j["fire_overshoot"] = o.fire_overshoot;
  j["fire_approach_tolerance"] = o.fire_approach_tolerance;
  j["final_relaxation_steps"] = o.final_relaxation_steps;
  j["barostat_ladder_ratio"] = o.barostat_ladder_ratio;
  j["newton_approach"] = o.newton_approach;
  j["equilibrate"] = std::string(to_string(o.equilibrate));
  j["checkpoint_every"] = o.checkpoint_every;
  return j;
}

}  // namespace granular::mechanics
