// compact: dense random packing by frictionless compaction under isotropic pressure with cyclic
// shear (paper Sec. V). Parses, reads, calls run_compact, writes.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <sstream>

#include "granular/cli.hpp"
#include "granular/compact/compact_file.hpp"
#include "granular/compact/moduli_series.hpp"
#include "granular/parameter_codec.hpp"
#include "granular/mechanics/diagnostics.hpp"
#include "granular/mechanics/options_record.hpp"
#include "granular/mechanics/compact.hpp"
#include "granular/mechanics/moduli.hpp"
#include "granular/name_table.hpp"

using namespace granular;
namespace mech = granular::mechanics;
namespace fs = std::filesystem;

namespace {

std::string num(double v) {
  std::ostringstream os;
  os.precision(6);
  os << v;
  return os.str();
}

// How the run was asked for, as a checkpoint records it: a resume must ask for the same run.
// --threads and --log-level may change (the result does not depend on them), and so may the input
// path (the checkpoint holds the state).
struct Run {
  io::Provenance prov;
  std::string options;           // the effective options (JSON) that must match
  io::Parameters resume_params;  // resume_count, resume_command_lines
  const mech::CompactResume<2>* resume2 = nullptr;
  const mech::CompactResume<3>* resume3 = nullptr;
  fs::path out;
  bool force = false;
  bool strict = false;  // a result that does not carry P is a failure (exit 1, the state still written)
  bool moduli = false;  // the elastic moduli of the final state into the output
};

// The moduli of the final state, in the series deform writes at its snapshots (moduli_series.hpp):
// one row, with the step and time of the file's one frame. A failure leaves the state written without
// them, and the run failed.
template <int D>
void add_moduli(io::FileModel& m, const State<D>& s, const mech::MechanicsOptions& options, std::string& failure) {
  try {
    mech::Workspace<D> ws;
    const mech::Moduli<D> mod = mech::elastic_moduli(s, options, ws);
    moduli_series::add_row<D>(m, mod, s.step, s.time);
    cli::log(cli::LogLevel::kInfo,
             "moduli (" + std::string(moduli_series::kUnit) + "): B = " + num(mod.bulk_modulus) +
                 ", G = " + num(mod.shear_modulus) +
                 ", G/B = " + num(mod.bulk_modulus != 0.0 ? mod.shear_modulus / mod.bulk_modulus : 0.0) + " (affine " +
                 num(mod.affine_bulk_modulus) + ", " + num(mod.affine_shear_modulus) + "), network " +
                 std::to_string(mod.particles_used) + "/" + std::to_string(s.size()) + " particles, force residual " +
                 num(mod.force_residual) + ", largest force left out " + num(mod.excluded_force) + ", " +
                 num(mod.total_seconds) + " s");
  } catch (const std::runtime_error& e) {
    failure = std::string("--moduli: ") + e.what();
  }
}

template <int D>
io::FileModel compact_state(State<D>& s, const mech::CompactOptions& opt, const Run& run, std::string& failure) {
  const bool frictional = opt.mechanics.mu > 0;
  auto stamp = [&](io::FileModel& m) {
    m.parameters["compact_options"] = run.options;
    for (const auto& [k, v] : run.resume_params) m.parameters[k] = v;
  };
  // Each checkpoint replaces the last one at the output path, atomically, with complete = 0.
  bool checkpointed = run.resume2 || run.resume3;  // the output path holds our checkpoint
  const mech::CompactCheckpoint<D> checkpoint = [&](const State<D>& user, const mech::CompactCursor& c,
                                                    const mech::CompactResult<D>& so_far, const State<D>* before) {
    io::FileModel m = io::model_from_state(user, "state", run.prov, frictional);
    // Within an approach relaxation the first frame is the state before its compression.
    if (before) m.frames.insert(m.frames.begin(), io::to_frame(*before, frictional));
    m.complete = false;
    compact_file::add_history(m, so_far);
    compact_file::add_cursor(m, c);
    stamp(m);
    m.parameters["status"] = "checkpoint (phase " + std::string(mech::to_string(c.phase)) + "): continue with --resume";
    io::write_file(run.out, m, {run.force, /*replace_incomplete=*/true});
    checkpointed = true;
    cli::log(cli::LogLevel::kInfo,
             "checkpoint in phase " + std::string(mech::to_string(c.phase)) +
                 (before ? " (within a relaxation: " + std::to_string(c.relax_steps) + " steps)" : "") + " after " +
                 std::to_string(so_far.relaxation_steps) + " FIRE steps: " + run.out.string());
  };
  const mech::CompactResume<D>* resume = nullptr;
  if constexpr (D == 2) resume = run.resume2;
  else resume = run.resume3;
  // Progress: the solid fraction and the stage of the last record, the pressure it carries.
  mech::CompactOptions o = opt;
  cli::Progress progress("compact phi", 0.0, "increments");
  o.on_record = [&](const mech::CompactRecord& c) {
    progress.stage(c.stage + ", p/P " + num(c.pressure / *opt.pressure));
    progress.update(c.phi, c.increment);
  };
  const mech::ScopedHeartbeat beat([&] { progress.tick(); });
  mech::CompactResult<D> r;
  try {
    r = mech::run_compact<D>(o, s, checkpoint, resume);
    progress.finish();
  } catch (const mech::CompactFailed& e) {
    // A checkpoint of a run that cannot reach its target would only fail again: it goes.
    std::error_code ec;
    if (checkpointed) fs::remove(run.out, ec);
    throw cli::RunFailed(e.what());
  }
  io::FileModel m = io::model_from_state(s, "state", run.prov, frictional);
  compact_file::add_history(m, r);
  stamp(m);
  const auto& f = r.final;
  m.parameters["solid_fraction"] = r.phi;
  m.parameters["pressure"] = r.pressure_target;
  m.parameters["pressure_carried"] = r.pressure;
  m.parameters["jammed"] = r.jammed;
  m.parameters["converged"] = r.converged;
  m.parameters["coordination"] = f.z;
  m.parameters["coordination_nonrattler"] = f.z_nonrattler;
  m.parameters["rattlers"] = f.rattlers;
  m.parameters["mean_overlap"] = f.mean_overlap;
  m.parameters["compaction_mu"] = opt.mechanics.mu;
  m.parameters["compaction_equilibrate"] = std::string(mech::to_string(opt.equilibrate));
  if (!r.note.empty()) m.parameters["note"] = r.note;
  std::ostringstream os;
  os << "phi = " << num(r.phi) << ", p = " << num(r.pressure) << " (target " << num(r.pressure_target) << ")"
     << (r.jammed ? "" : " NOT JAMMED") << ", Z = " << num(f.z) << ", Z without rattlers = " << num(f.z_nonrattler)
     << ", rattlers " << f.rattlers << "/" << f.particles << ", " << r.cycles << " shear cycles, " << r.increments
     << " increments, " << num(r.seconds) << " s";
  if (!r.note.empty()) os << "; " << r.note;
  cli::log(cli::LogLevel::kInfo, os.str());
  if (run.moduli) add_moduli(m, s, opt.mechanics, failure);
  // The state is kept (hours of compaction are not thrown away) but the run failed: an unattended
  // sweep must not take an unbalanced packing for a result (docs/robustness.md, finding 10).
  const std::string carries = "carries p = " + num(r.pressure) + " of P = " + num(r.pressure_target);
  if (!r.jammed) {
    cli::log(cli::LogLevel::kWarn,
             "not jammed: " + carries + " (deform refuses it: compact without --phi jams it at P)");
    if (run.strict) failure = "not jammed: " + carries;
  }
  if (!r.converged) {
    const auto& last = r.history.empty() ? mech::CompactRecord{} : r.history.back();
    std::ostringstream fs;
    fs << "the final equilibrium did not converge (" << last.iterations
       << " Newton iterations; p/P = " << num(r.pressure / r.pressure_target) << "): state written with converged = 0";
    failure = fs.str();
  }
  m.parameters["status"] = !failure.empty() ? "failed: " + failure
                           : !r.jammed      ? "done: not jammed, " + carries
                                            : "done";
  return m;
}

}  // namespace

int main(int argc, char** argv) {
  return cli::main_guard("compact", [&] {
    CLI::App app{
        "compact: dense random packing by compaction under isotropic pressure with cyclic shear "
        "(Zhuang et al. 1995, Sec. V)",
        "compact"};
    cli::CommonOptions common;
    mech::CompactOptions opt;
    std::string input, solver = std::string(mech::to_string(opt.mechanics.solver));
    std::optional<double> pressure;
    app.add_option("input", input, "loose packing (from pack or shuffle)")->required();
    std::optional<double> phi;
    app.add_option("--phi", phi,
                   "target solid fraction, reached by shear cycles at P (the paper's protocol); without it the "
                   "packing is compressed to jamming at P and written there, whatever its solid fraction");
    app.add_option("--pressure", pressure, "confining pressure P R / k_n (default 4e-5 in 3D, 6e-5 in 2D)");
    app.add_option("--mu", opt.mechanics.mu, "compaction friction (0: frictionless, as in the paper)")
        ->capture_default_str();
    app.add_option("--solver", solver, "relaxation|cg|ldlt|cholmod")->capture_default_str();
    app.add_option("--tolerance", opt.mechanics.tolerance, "force balance relative to the mean contact force")
        ->capture_default_str();
    app.add_option("--shear-amplitude", opt.shear_amplitude, "cyclic shear amplitude")->capture_default_str();
    app.add_option("--cycles", opt.max_cycles, "largest number of shear cycles")->capture_default_str();
    app.add_flag("--stop-at-jamming", opt.stop_at_jamming,
                 "with --phi: compress to the pressure and stop there, no shear cycles (--phi then only caps the "
                 "approach); without --phi this is what compact does");
    bool strict = false;
    app.add_flag("--strict", strict, "exit 1 when the result does not carry the pressure P (the state is written)");
    std::string approach = "relaxation";
    app.add_option("--approach", approach,
                   "frictionless approach to jamming: relaxation (FIRE at fixed cell, fast) or newton (the "
                   "paper's equilibrated compression, one Newton solve per increment)")
        ->capture_default_str();
    std::string equilibrate(mech::to_string(opt.equilibrate));
    const std::string ways = joined_names(mech::kEquilibrateNames);
    app.add_option("--equilibrate", equilibrate,
                   ways +
                       ": how a frictional increment reaches equilibrium (auto: relaxation first with "
                       "friction, as deform; newton: the paper's Newton loop)")
        ->capture_default_str();
    app.add_option("--checkpoint-every", opt.checkpoint_every,
                   "a checkpoint (the state so far, in --out with complete = 0) every K FIRE steps; 0: none. "
                   "Relaxations then run in chunks of K steps, in a resumed run alike")
        ->capture_default_str();
    app.add_option("--spatial-order-from", opt.mechanics.spatial_order_from,
                   "work on the particles renumbered along a space-filling curve from this many on (faster "
                   "memory access at large N; changes the round-off, not the physics)")
        ->capture_default_str()
        ->group("Numerics");
    bool moduli = false;
    app.add_flag("--moduli", moduli,
                 "the elastic moduli of the final state: relaxed and affine stiffness tensors, B and G of the "
                 "load-bearing network at fixed cell (k_n/R), as observables (docs/file-format.md)");
    bool resume = false;
    app.add_flag("--resume", resume, "continue an interrupted run from the checkpoint in --out (same options)");
    cli::add_common(app, common, /*seed=*/false, /*threads=*/true);
    cli::parse(app, argc, argv);
    cli::set_log_level(common.log_level);
    opt.mechanics.threads = cli::set_threads(common.threads);
    const auto sk = mech::solver_from_string(solver);
    if (!sk) throw cli::UsageError("--solver " + solver + ": expected relaxation|cg|ldlt|cholmod");
    opt.mechanics.solver = *sk;
    if (approach != "relaxation" && approach != "newton")
      throw cli::UsageError("--approach " + approach + ": expected relaxation|newton");
    opt.newton_approach = approach == "newton";
    const auto eq = mech::equilibrate_from_string(equilibrate);
    if (!eq) throw cli::UsageError("--equilibrate " + equilibrate + ": expected " + ways);
    opt.equilibrate = *eq;
    opt.pressure = pressure;
    try {
      opt.validate();
    } catch (const std::invalid_argument& e) {
      throw cli::UsageError(e.what());
    }

    io::FileModel in = io::read_file(input);
    AnyState any = io::state_from_model(in, input);
    const int dim = std::visit([](auto& s) { return std::decay_t<decltype(s.box)>::kDim; }, any);
    opt.pressure = pressure.value_or(mech::default_compact_pressure(dim));
    // Without a target: jam at P, the approach capped only by the densest packing of equal spheres.
    if (phi) {
      opt.phi_target = *phi;
    } else {
      opt.phi_target = mech::close_packing_fraction(dim);
      opt.stop_at_jamming = true;
    }
    opt.mechanics.reference_pressure = *opt.pressure;
    if (common.log_level == "debug") {
      opt.log = [](const std::string& s) { cli::log(cli::LogLevel::kDebug, s); };
      opt.debug = true;
      mech::set_debug_sink([](const std::string& s) { cli::log(cli::LogLevel::kDebug, s); });
    }

    std::visit(
        [&](auto& s) {
          if (phi && opt.phi_target <= s.solid_fraction() + 1e-12)
            throw cli::UsageError("--phi " + num(opt.phi_target) + " is not above the input's current solid fraction " +
                                  num(s.solid_fraction()) + " (compaction only densifies)");
        },
        any);

    // The options that decide the result (a resume must repeat them), then the provenance's.
    nlohmann::json j = {{"phi", opt.phi_target},
                        {"pressure", *opt.pressure},
                        {"mu", opt.mechanics.mu},
                        {"solver", solver},
                        {"tolerance", opt.mechanics.tolerance},
                        {"shear_amplitude", opt.shear_amplitude},
                        {"cycles", opt.max_cycles},
                        {"stop_at_jamming", opt.stop_at_jamming},
                        {"approach", approach},
                        {"equilibrate", equilibrate},
                        {"checkpoint_every", opt.checkpoint_every}};
    // (Recorded only when not the default, so that checkpoints written before the option existed resume.)
    if (opt.mechanics.spatial_order_from != mech::MechanicsOptions{}.spatial_order_from)
      j["spatial_order_from"] = opt.mechanics.spatial_order_from;
    if (moduli) j["moduli"] = true;
    Run run;
    run.options = j.dump();
    run.out = common.out;
    run.force = common.force;
    run.strict = strict;
    run.moduli = moduli;
    const nlohmann::json resolved = {
        {"pressure", *opt.pressure}, {"compact", mech::to_json(opt)}, {"mechanics", mech::to_json(opt.mechanics)}};
    run.prov =
        cli::make_provenance(app, "compact", argc, argv, resolved, {input}, {cli::provenance_json(in.provenance)});
    run.resume_params = {{"resume_count", 0}, {"resume_command_lines", ""}};

    // --resume: the checkpoint in --out, if there is one, replaces the input.
    std::optional<mech::CompactResume<2>> resume2;
    std::optional<mech::CompactResume<3>> resume3;
    if (resume) cli::remove_stale_temporaries(common.out);
    if (resume && fs::exists(common.out)) {
      io::FileModel prev = io::read_file(common.out);
      auto opts = prev.parameters.find("compact_options");
      if (opts == prev.parameters.end())
        throw cli::UsageError("--resume " + common.out.string() + ": not a file compact wrote");
      if (opts->second != run.options)
        throw cli::UsageError("--resume " + common.out.string() +
                              ": options differ (the file's: " + opts->second.text() + "; asked: " + run.options + ")");
      if (prev.complete) {
        auto st = prev.parameters.find("status");
        if (st != prev.parameters.end() && st->second.text().rfind("done", 0) != 0)
          throw cli::RunFailed(common.out.string() + ": the run already ended: " + st->second.text());
        cli::log(cli::LogLevel::kInfo, common.out.string() + " is complete: nothing to resume");
        return 0;
      }
      any = io::state_from_model(prev, common.out.string());
      if (std::visit([](auto& s) { return std::decay_t<decltype(s.box)>::kDim; }, any) != dim)
        throw cli::UsageError("--resume " + common.out.string() + ": the checkpoint's dimension is not the input's");
      if (dim == 2) resume2 = compact_file::resume_of<2>(prev, common.out.string());
      else resume3 = compact_file::resume_of<3>(prev, common.out.string());
      run.prov = prev.provenance;
      const std::string lines = prev.parameters["resume_command_lines"].text();
      run.resume_params["resume_count"] = io::get_count(prev.parameters, "resume_count", common.out.string()) + 1;
      run.resume_params["resume_command_lines"] =
          (lines.empty() ? "" : lines + "\n") + cli::make_provenance("compact", argc, argv, "", {}).command_line;
      run.resume2 = resume2 ? &*resume2 : nullptr;
      run.resume3 = resume3 ? &*resume3 : nullptr;
    } else {
      io::check_output_path(common.out, {common.force});
    }
    std::string failure;
    io::FileModel out = std::visit([&](auto& s) { return compact_state(s, opt, run, failure); }, any);
    io::write_file(common.out, out, {common.force, /*replace_incomplete=*/opt.checkpoint_every > 0 || resume});
    if (!failure.empty()) throw cli::RunFailed(common.out.string() + ": " + failure);
    return 0;
  });
}
