// deform: simple shear or triaxial compression of a dense packing at constant confining stress,
// with friction (paper Sec. VII, Figs. 12-20). Parses, reads, calls run_deform, writes.
#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>
#include <sstream>

#include "granular/cli.hpp"
#include "granular/compact/moduli_series.hpp"
#include "granular/mechanics/diagnostics.hpp"
#include "granular/mechanics/moduli.hpp"
#include "granular/mechanics/options_record.hpp"
#include "granular/deform/deform.hpp"
#include "granular/deform/run_file.hpp"
#include "granular/name_table.hpp"
#include "granular/parameter_codec.hpp"

using namespace granular;
namespace fs = std::filesystem;

namespace {

std::string num(double v) {
  std::ostringstream os;
  os.precision(4);
  os << v;
  return os.str();
}

struct Cmd {
  std::string input;
  deform::DeformOptions opt;
  cli::CommonOptions common;
  bool resume = false;
  bool moduli = false;  // the elastic moduli of every snapshot into the run file
  const CLI::App* app = nullptr;
  int argc;
  char** argv;
};

template <int D>
int run(const Cmd& cmd, const io::FileModel& in, State<D> state) {
  const deform::DeformOptions& opt = cmd.opt;
  const fs::path& out = cmd.common.out;
  const auto params = deform::option_parameters(opt, D, cmd.moduli);

  // Resume point, if asked and there is something to resume.
  std::optional<deform::ResumePoint<D>> rp;
  if (cmd.resume) cli::remove_stale_temporaries(out);
  if (cmd.resume && fs::exists(out)) {
    io::FileModel prev = io::read_file(out);
    const std::string why = deform::options_mismatch(prev.parameters, params);
    if (!why.empty()) throw cli::UsageError("--resume " + out.string() + ": options differ (" + why + ")");
    if (prev.complete) {
      auto st = prev.parameters.find("status");
      if (st != prev.parameters.end() && st->second != "done")
        throw cli::RunFailed(out.string() + ": the run already ended: " + st->second.text());
      cli::log(cli::LogLevel::kInfo, out.string() + " is complete: nothing to resume");
      return 0;
    }
    rp = deform::resume_point<D>(std::move(prev), out.string());
    state = rp->state;
  } else {
    io::check_output_path(out, {cmd.common.force});
  }

  io::FileModel base;
  if (rp) {
    base = std::move(rp->model);
    base.parameters["resume_count"] = io::get_count(base.parameters, "resume_count", out.string()) + 1;
    const std::string lines = base.parameters["resume_command_lines"].text();
    base.parameters["resume_command_lines"] =
        (lines.empty() ? "" : lines + "\n") + cli::make_provenance("deform", cmd.argc, cmd.argv, "", {}).command_line;
  } else {
    const nlohmann::json resolved = {{"pressure", opt.pressure_for(D)},
                                     {"deform", deform::to_json(opt, D)},
                                     {"mechanics", mechanics::to_json(opt.engine_options(D))}};
    base.provenance = cli::make_provenance(*cmd.app, "deform", cmd.argc, cmd.argv, resolved, {cmd.input},
                                           {cli::provenance_json(in.provenance)});
    base.radius = state.radius;
    base.parameters = params;
    base.parameters["input"] = cmd.input;
    base.parameters["resume_count"] = 0;
    base.parameters["resume_command_lines"] = "";
    base.rng_state = in.rng_state;  // deform draws no random numbers; the parent's state is kept
  }
  deform::RunRecorder<D> rec(std::move(base));

  const double S = opt.strain;
  cli::Progress progress("deform " + std::string(deform::to_string(opt.mode)) + " strain", S, "increments");
  progress.stage(rp ? "" : "consolidating to P");
  const mechanics::ScopedHeartbeat beat([&] { progress.tick(); });
  const io::WriteOptions checkpoint{cmd.common.force, /*replace_incomplete=*/true};
  bool wrote_once = false;
  deform::Observer<D> obs;
  obs.increment = [&](const deform::Row<D>& r) {
    rec.add_row(r);
    if (!r.converged)
      cli::log(cli::LogLevel::kWarn, "increment " + std::to_string(r.step) + " (strain " + num(r.time) +
                                         ") did not converge: " + r.message + " (residual " + num(r.residual) + ")");
    cli::log(cli::LogLevel::kDebug, "increment " + std::to_string(r.step) + " strain " + num(r.time) + " p " +
                                        num(r.measures.pressure) + " q/p " + num(r.measures.stress_ratio) + " ev " +
                                        num(r.volumetric_strain) + " Z " + num(r.measures.z) + " it " +
                                        std::to_string(r.iterations));
    progress.stage("");
    progress.update(r.time, r.step);
  };
  // The moduli get a workspace of their own, outside the run: its rows are then the same bits with
  // and without --moduli.
  const mechanics::MechanicsOptions moduli_options = opt.engine_options(D);
  mechanics::Workspace<D> moduli_ws;
  obs.snapshot = [&](const State<D>& s, const deform::Cursor<D>& c, deform::SnapshotKind kind) {
    rec.add_snapshot(s, c);
    if (cmd.moduli) {
      const auto mod = mechanics::elastic_moduli(s, moduli_options, moduli_ws);
      moduli_series::add_row<D>(rec.model(), mod, c.step, c.time);
      cli::log(cli::LogLevel::kDebug, "moduli at step " + std::to_string(c.step) + ": B " + num(mod.bulk_modulus) +
                                          " G " + num(mod.shear_modulus) + " (" + num(mod.total_seconds) + " s)");
    }
    if (kind == deform::SnapshotKind::kFinal) return;
    rec.model().complete = false;
    rec.model().parameters["status"] = "running";
    io::write_file(out, rec.model(), wrote_once ? io::WriteOptions{true, true} : checkpoint);
    wrote_once = true;
  };

  deform::DeformResult<D> res;
  try {
    res = deform::run_deform<D>(opt, state, obs, rp ? &rp->cursor : nullptr);
  } catch (const std::invalid_argument& e) {
    throw cli::UsageError(e.what());
  } catch (const deform::InputStateError& e) {
    throw io::InputError(cmd.input + ": " + e.what());
  }
  progress.finish();
  if (!rp) {
    if (!res.consolidated)
      cli::log(cli::LogLevel::kWarn, "the input could not be consolidated to the hydrostatic stress P I (" +
                                         res.consolidation_message + "): starting from p = P with its cell shape");
  }
  auto& m = rec.model();
  m.complete = true;
  m.parameters["status"] = res.failed ? "failed: " + res.message : "done";
  m.parameters["increments"] = res.cursor.step;
  m.parameters["nonconverged"] = res.nonconverged;
  if (opt.adaptive) m.parameters["rejected_increments"] = res.cursor.rejected;
  io::write_file(out, m, wrote_once ? io::WriteOptions{true, true} : checkpoint);
  const auto& last = res.rows.empty() ? deform::Row<D>{} : res.rows.back();
  cli::log(cli::LogLevel::kInfo, std::to_string(res.increments) + " increments in " + num(res.seconds) + " s (" +
                                     num(res.increments ? 1e3 * res.seconds / res.increments : 0.0) + " ms each), " +
                                     std::to_string(res.nonconverged) + " not converged" +
                                     (opt.adaptive ? ", " + std::to_string(res.rejected) + " redone smaller" : "") +
                                     "; strain " + num(res.cursor.time) + ": q/p " + num(last.measures.stress_ratio) +
                                     ", ev " + num(last.volumetric_strain) + ", Z " + num(last.measures.z) + " -> " +
                                     out.string());
  if (cmd.moduli && m.observables.count("bulk_modulus")) {
    const auto& b = m.observables.at("bulk_modulus");
    const auto& g = m.observables.at("shear_modulus");
    cli::log(cli::LogLevel::kInfo, "moduli at " + std::to_string(b.rows()) + " snapshots; at strain " +
                                       num(b.time.back()) + ": B " + num(b.value.back()) + ", G " +
                                       num(g.value.back()) + " (" + moduli_series::kUnit + ")");
  }
  if (res.failed) throw cli::RunFailed(res.message);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  return cli::main_guard("deform", [&] {
    CLI::App app{
        "deform: quasi-static simple shear or triaxial compression of a packing at constant confining stress "
        "(Zhuang et al. 1995, Sec. VII)",
        "deform"};
    Cmd cmd;
    cmd.argc = argc;
    cmd.argv = argv;
    cmd.app = &app;
    deform::DeformOptions& opt = cmd.opt;
    std::string mode = "triaxial", solver(mechanics::to_string(opt.mechanics.solver));
    std::optional<double> lambda;
    const std::string modes = joined_names(deform::kModeNames), solvers = joined_names(mechanics::kSolverNames),
                      ways = joined_names(deform::kEquilibrateNames);
    app.add_option("input", cmd.input, "dense packing (from compact)")->required();
    app.add_option("--mode", mode, modes)->capture_default_str();
    app.add_option("--strain", opt.strain, "total control strain: shear gamma, or axial compression")->required();
    app.add_option("--mu", opt.mechanics.mu, "Coulomb friction coefficient (inf: no sliding)")->capture_default_str();
    app.add_option("--pressure", opt.pressure, "confining pressure p R / k_n (default 4e-5 in 3D, 6e-5 in 2D)");
    app.add_option("--lambda", lambda, "power-law contact k_n = C f_n^lambda (0 = linear, 1/3 Hertz-like)");
    std::string accuracy(deform::to_string(deform::Accuracy::kStandard));
    const std::string accuracies = joined_names(deform::kAccuracyNames);
    app.add_option(
           "--accuracy", accuracy,
           accuracies +
               ": the increment and tolerance of a measured point of the speed/accuracy front. "
               "draft (1e-3, 1e-1): a first look, peak q/p biased low; standard (adaptive increments at "
               "a contact turnover of 0.06, tolerance 2e-2): "
               "ensemble curves within the scatter between packings of the reference at 1000 spheres; reference "
               "(1e-4, 1e-2): the yardstick, ~2.5x standard's CPU at 1000 spheres (docs/deform.md, \"Accuracy "
               "presets\")")
        ->capture_default_str();
    std::optional<double> increment, tolerance;
    app.add_option("--increment", increment, "control strain per increment (overrides --accuracy's)");
    app.add_option("--tolerance", tolerance,
                   "force/torque balance relative to the mean contact force (overrides --accuracy's)");
    app.add_option("--stress-tolerance", opt.stress_tolerance,
                   "controlled (lateral, normal) stresses relative to max(|target|, p) (default: max(1e-6, "
                   "tolerance / 10))");
    app.add_option("--solver", solver, solvers)->capture_default_str();
    std::string equilibrate(deform::to_string(opt.equilibrate));
    app.add_option(
           "--equilibrate", equilibrate,
           ways +
               ": how each increment reaches equilibrium. relaxation: FIRE from the affine start "
               "to the tolerance, Newton only if it stops short; newton: Newton iterations from the affine start (the "
               "paper's Fig. 1 loop), FIRE only after cuts; auto: relaxation with friction, newton without (the "
               "older default)")
        ->capture_default_str();
    app.add_option("--predictor", opt.mechanics.predictor,
                   "start each relaxation-first increment (--equilibrate) from the affine motion plus this share of "
                   "the last increment's non-affine motion (0: the affine start, the paper's)")
        ->capture_default_str();
    app.add_option("--snapshot-every", opt.snapshot_every, "a snapshot (frame + checkpoint) every K increments")
        ->capture_default_str();
    app.add_option("--snapshot-strain", opt.snapshot_strain,
                   "a snapshot (frame + checkpoint) at every multiple of this control strain, the increments "
                   "landing on them (instead of --snapshot-every)");
    std::optional<double> increment_tolerance, min_increment, max_increment;
    app.add_option("--increment-tolerance", increment_tolerance,
                   "adaptive increments: each sized so that it makes and breaks about this fraction of the "
                   "contacts, which is about its error in q/p (overrides --accuracy's; "
                   "docs/adaptive-increments.md)");
    app.add_option("--min-increment", min_increment, "adaptive increments: the smallest (default 1e-5)");
    app.add_option("--max-increment", max_increment, "adaptive increments: the largest (default 5e-3)");
    app.add_option("--spatial-order-from", opt.mechanics.spatial_order_from,
                   "work on the particles renumbered along a space-filling curve from this many on (faster "
                   "memory access at large N; changes the round-off, not the physics)")
        ->capture_default_str()
        ->group("Numerics");
    app.add_flag("--resume", cmd.resume, "continue an interrupted run from the last snapshot in --out");
    app.add_flag("--strict", opt.strict, "stop with exit 1 at the first increment that does not converge");
    app.add_flag("--moduli", cmd.moduli,
                 "at every snapshot, the elastic moduli of the load-bearing network at fixed cell (relaxed and "
                 "affine stiffness tensors, B, G; k_n/R) as series of their own, one row per frame "
                 "(docs/file-format.md)");
    cli::add_common(app, cmd.common, /*seed=*/true, /*threads=*/true);
    cli::parse(app, argc, argv);
    cli::set_log_level(cmd.common.log_level);
    if (cmd.common.log_level == "debug")
      mechanics::set_debug_sink([](const std::string& s) { cli::log(cli::LogLevel::kDebug, s); });
    if (opt.mechanics.spatial_order_from < 1)
      throw cli::UsageError("--spatial-order-from " + std::to_string(opt.mechanics.spatial_order_from) +
                            ": must be >= 1");

    const auto acc = deform::accuracy_from_string(accuracy);
    if (!acc) throw cli::UsageError("--accuracy " + accuracy + ": expected " + accuracies);
    opt.apply(*acc);
    if (increment && increment_tolerance)
      throw cli::UsageError("--increment " + num(*increment) + " and --increment-tolerance " +
                            num(*increment_tolerance) + ": fixed or adaptive increments, not both");
    if (app.count("--snapshot-every") && opt.snapshot_strain)
      throw cli::UsageError("--snapshot-every and --snapshot-strain: give one");
    if (increment) {
      opt.increment = *increment;
      opt.adaptive.reset();
    }
    if (increment_tolerance) {
      if (!opt.adaptive) opt.adaptive = deform::IncrementControl{};
      opt.adaptive->tolerance = *increment_tolerance;
    }
    if ((min_increment || max_increment) && !opt.adaptive)
      throw cli::UsageError(std::string(min_increment ? "--min-increment" : "--max-increment") +
                            ": only with adaptive increments (not with --increment or a fixed preset)");
    if (opt.adaptive) {
      auto& a = *opt.adaptive;
      if (min_increment) a.min_increment = *min_increment;
      if (max_increment) a.max_increment = *max_increment;
      if (a.min_increment <= a.max_increment)
        a.first_increment = std::clamp(a.first_increment, a.min_increment, a.max_increment);
    }
    // Set by hand (the preset only filled the rest).
    if (increment || tolerance || increment_tolerance || min_increment || max_increment) opt.accuracy.reset();
    if (tolerance) opt.mechanics.tolerance = *tolerance;
    auto m = deform::mode_from_string(mode);
    if (!m) throw cli::UsageError("--mode " + mode + ": expected " + modes);
    opt.mode = *m;
    auto s = mechanics::solver_from_string(solver);
    if (!s) throw cli::UsageError("--solver " + solver + ": expected " + solvers);
    opt.mechanics.solver = *s;
    auto eq = deform::equilibrate_from_string(equilibrate);
    if (!eq) throw cli::UsageError("--equilibrate " + equilibrate + ": expected " + ways);
    opt.equilibrate = *eq;
    if (lambda) {
      opt.mechanics.lambda = *lambda;
      opt.mechanics.law = *lambda == 0.0 ? mechanics::LawKind::kLinear : mechanics::LawKind::kPower;
    }
    if (cmd.common.threads < 0)
      throw cli::UsageError("--threads " + std::to_string(cmd.common.threads) + ": must be >= 0");
    opt.mechanics.threads = cli::set_threads(cmd.common.threads);
    try {
      opt.validate();
    } catch (const std::invalid_argument& e) {
      throw cli::UsageError(e.what());
    }
    if (!cmd.resume) io::check_output_path(cmd.common.out, {cmd.common.force});

    io::FileModel in = io::read_file(cmd.input);
    AnyState any = io::state_from_model(in, cmd.input);
    if (auto* s2 = std::get_if<State<2>>(&any)) return run<2>(cmd, in, std::move(*s2));
    return run<3>(cmd, in, std::move(std::get<State<3>>(any)));
  });
}
