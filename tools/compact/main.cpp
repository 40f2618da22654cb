// compact: dense random packing by frictionless compaction under isotropic pressure with cyclic
// shear (paper Sec. V). Parses, reads, calls run_compact, writes.
#include <cmath>
#include <nlohmann/json.hpp>
#include <sstream>

#include "granular/cli.hpp"
#include "granular/mechanics/compact.hpp"
#include "granular/name_table.hpp"

using namespace granular;
namespace mech = granular::mechanics;

namespace {

std::string num(double v) {
  std::ostringstream os;
  os.precision(6);
  os << v;
  return os.str();
}

template <int D>
io::FileModel compact_state(State<D>& s, const mech::CompactOptions& opt, const io::Provenance& prov,
                            std::string& failure) {
  mech::CompactResult<D> r;
  try {
    r = mech::run_compact<D>(opt, s);
  } catch (const mech::CompactFailed& e) {
    throw cli::RunFailed(e.what());
  }
  const bool frictional = opt.mechanics.mu > 0;
  io::FileModel m = io::model_from_state(s, "state", prov, frictional);
  // The compaction history, one row per increment (time = increment index).
  auto series = [&](const std::string& name, auto get) {
    io::Series sr;
    for (const auto& h : r.history) sr.append(h.increment, static_cast<double>(h.increment), {get(h)});
    m.observables["compaction_" + name] = sr;
  };
  series("solid_fraction", [](const mech::CompactRecord& h) { return h.phi; });
  series("pressure", [](const mech::CompactRecord& h) { return h.pressure; });
  series("coordination", [](const mech::CompactRecord& h) { return h.z; });
  series("coordination_nonrattler", [](const mech::CompactRecord& h) { return h.z_nonrattler; });
  series("rattlers", [](const mech::CompactRecord& h) { return double(h.rattlers); });
  series("iterations", [](const mech::CompactRecord& h) { return double(h.iterations); });
  series("converged", [](const mech::CompactRecord& h) { return h.converged ? 1.0 : 0.0; });
  const auto& f = r.final;
  m.parameters["solid_fraction"] = num(r.phi);
  m.parameters["pressure"] = num(r.pressure_target);
  m.parameters["pressure_carried"] = num(r.pressure);
  m.parameters["jammed"] = r.jammed ? "1" : "0";
  m.parameters["converged"] = r.converged ? "1" : "0";
  m.parameters["coordination"] = num(f.z);
  m.parameters["coordination_nonrattler"] = num(f.z_nonrattler);
  m.parameters["rattlers"] = std::to_string(f.rattlers);
  m.parameters["mean_overlap"] = num(f.mean_overlap);
  m.parameters["compaction_mu"] = num(opt.mechanics.mu);
  m.parameters["compaction_equilibrate"] = std::string(mech::to_string(opt.equilibrate));
  m.parameters["cycles"] = std::to_string(r.cycles);
  m.parameters["increments"] = std::to_string(r.increments);
  m.parameters["seconds"] = num(r.seconds);
  m.parameters["iterations"] = std::to_string(r.iterations);
  m.parameters["relaxation_steps"] = std::to_string(r.relaxation_steps);
  m.parameters["solver_iterations"] = std::to_string(r.solver_iterations);
  m.parameters["solver_seconds"] = num(r.solver_seconds);
  m.parameters["cuts"] = std::to_string(r.cuts);
  if (!r.note.empty()) m.parameters["note"] = r.note;
  std::ostringstream os;
  os << "phi = " << num(r.phi) << ", p = " << num(r.pressure) << " (target " << num(r.pressure_target) << ")"
     << (r.jammed ? "" : " NOT JAMMED") << ", Z = " << num(f.z) << ", Z without rattlers = " << num(f.z_nonrattler)
     << ", rattlers " << f.rattlers << "/" << f.particles << ", " << r.cycles << " shear cycles, " << r.increments
     << " increments, " << num(r.seconds) << " s";
  if (!r.note.empty()) os << "; " << r.note;
  cli::log(cli::LogLevel::kInfo, os.str());
  // The state is kept (hours of compaction are not thrown away) but the run failed: an unattended
  // sweep must not take an unbalanced packing for a result (issue 8).
  if (!r.converged) {
    const auto& last = r.history.empty() ? mech::CompactRecord{} : r.history.back();
    std::ostringstream fs;
    fs << "the final equilibrium did not converge (" << last.iterations << " Newton iterations; p/P = "
       << num(r.pressure / r.pressure_target) << "): state written with converged = 0";
    failure = fs.str();
    m.parameters["status"] = "failed: " + failure;
  } else {
    m.parameters["status"] = "done";
  }
  return m;
}

}  // namespace

int main(int argc, char** argv) {
  return cli::main_guard("compact", [&] {
    CLI::App app{"compact: dense random packing by compaction under isotropic pressure with cyclic shear "
                 "(Zhuang et al. 1995, Sec. V)",
                 "compact"};
    cli::CommonOptions common;
    mech::CompactOptions opt;
    std::string input, solver = std::string(mech::to_string(opt.mechanics.solver));
    std::optional<double> pressure;
    app.add_option("input", input, "loose packing (from pack or shuffle)")->required();
    app.add_option("--phi", opt.phi_target, "target solid fraction")->required();
    app.add_option("--pressure", pressure, "confining pressure P R / k_n (default 4e-5 in 3D, 6e-5 in 2D)");
    app.add_option("--mu", opt.mechanics.mu, "compaction friction (0: frictionless, as in the paper)")
        ->capture_default_str();
    app.add_option("--solver", solver, "relaxation|cg|ldlt|cholmod")->capture_default_str();
    app.add_option("--tolerance", opt.mechanics.tolerance, "force balance relative to the mean contact force")
        ->capture_default_str();
    app.add_option("--shear-amplitude", opt.shear_amplitude, "cyclic shear amplitude")->capture_default_str();
    app.add_option("--cycles", opt.max_cycles, "largest number of shear cycles")->capture_default_str();
    app.add_flag("--stop-at-jamming", opt.stop_at_jamming,
                 "compress to the pressure and stop there, no shear cycles: writes the jammed state at P "
                 "whatever its solid fraction (--phi then only caps the approach)");
    std::string approach = "relaxation";
    app.add_option("--approach", approach,
                   "frictionless approach to jamming: relaxation (FIRE at fixed cell, fast) or newton (the "
                   "paper's equilibrated compression, one Newton solve per increment)")
        ->capture_default_str();
    std::string equilibrate(mech::to_string(opt.equilibrate));
    const std::string ways = joined_names(mech::kEquilibrateNames);
    app.add_option("--equilibrate", equilibrate,
                   ways + ": how a frictional increment reaches equilibrium (auto: relaxation first with "
                          "friction, as deform; newton: the paper's Newton loop)")
        ->capture_default_str();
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
    if (!(opt.phi_target > 0 && opt.phi_target < 1))
      throw cli::UsageError("--phi " + num(opt.phi_target) + ": must be in (0, 1)");
    if (pressure && !(*pressure > 0 && std::isfinite(*pressure)))
      throw cli::UsageError("--pressure " + num(*pressure) + ": must be > 0");
    if (!(opt.mechanics.mu >= 0)) throw cli::UsageError("--mu " + num(opt.mechanics.mu) + ": must be >= 0");
    if (!(opt.mechanics.tolerance > 0)) throw cli::UsageError("--tolerance must be > 0");
    if (!(opt.shear_amplitude > 0 && opt.shear_amplitude < 0.5))
      throw cli::UsageError("--shear-amplitude " + num(opt.shear_amplitude) + ": must be in (0, 0.5)");
    if (opt.max_cycles < 0) throw cli::UsageError("--cycles must be >= 0");
    io::check_output_path(common.out, {common.force});

    io::FileModel in = io::read_file(input);
    AnyState any = io::state_from_model(in, input);
    const int dim = std::visit([](auto& s) { return std::decay_t<decltype(s.box)>::kDim; }, any);
    opt.pressure = pressure.value_or(mech::default_compact_pressure(dim));
    opt.mechanics.reference_pressure = *opt.pressure;
    if (common.log_level == "debug") {
      opt.log = [](const std::string& s) { cli::log(cli::LogLevel::kDebug, s); };
      opt.debug = true;
    }
    std::visit(
        [&](auto& s) {
          if (opt.phi_target <= s.solid_fraction() + 1e-12)
            throw cli::UsageError("--phi " + num(opt.phi_target) + " is not above the input's current solid fraction " +
                                  num(s.solid_fraction()) + " (compaction only densifies)");
        },
        any);

    nlohmann::json j = {{"input", input},           {"phi", opt.phi_target},  {"pressure", *opt.pressure},
                        {"mu", opt.mechanics.mu},   {"solver", solver},       {"tolerance", opt.mechanics.tolerance},
                        {"shear_amplitude", opt.shear_amplitude}, {"cycles", opt.max_cycles},
                        {"stop_at_jamming", opt.stop_at_jamming}, {"approach", approach},
                        {"threads", opt.mechanics.threads}};
    const io::Provenance prov =
        cli::make_provenance("compact", argc, argv, j.dump(), {input}, {cli::provenance_json(in.provenance)});
    std::string failure;
    io::FileModel out = std::visit([&](auto& s) { return compact_state(s, opt, prov, failure); }, any);
    io::write_file(common.out, out, {common.force});
    if (!failure.empty()) throw cli::RunFailed(common.out.string() + ": " + failure);
    return 0;
  });
}
