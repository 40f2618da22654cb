// conduct: effective electrical conductivity of the contact network of every frame of a run,
// exact (Kirchhoff) and mean-field (Batchelor & O'Brien), paper Sec. VI and VIII.
#include <fstream>
#include <nlohmann/json.hpp>

#include "granular/cli.hpp"
#include "granular/transport/files.hpp"

using namespace granular;
using namespace granular::transport;

int main(int argc, char** argv) {
  return cli::main_guard("conduct", [&] {
    CLI::App app{"conduct: effective conductivity K* (exact and mean-field) of the contact network of every frame",
                 "conduct"};
    cli::CommonOptions common;
    ConductOptions opt;
    std::string input, law = "constant", solver = "auto";
    std::optional<double> nondim_pressure;
    Material& m = opt.material;
    app.add_option("input", input, "run or state file (HDF5) with contacts and normal forces")->required();
    app.add_option("--law", law, "contact resistance law: constant | hertz | table:FILE.csv (load N, resistance ohm)")
        ->capture_default_str();
    app.add_option("--resistance", opt.resistance_ohm, "constant law: contact resistance R_c [ohm]")
        ->capture_default_str();
    app.add_option("--radius-m", m.radius_m, "physical radius of a particle of radius 1 [m] (Table I)")
        ->capture_default_str();
    app.add_option("--pressure-pa", m.pressure_pa,
                   "physical confining pressure [Pa] (not in the paper; assumed) for the force scaling")
        ->capture_default_str();
    app.add_option("--nondim-pressure", nondim_pressure,
                   "the run's p R / k_n (default: the input's 'pressure' parameter, else 4e-5 3D / 6e-5 2D)");
    app.add_option("--youngs-modulus", m.youngs_modulus_pa, "Hertz: Young's modulus E [Pa] (Table I as printed)")
        ->capture_default_str();
    app.add_option("--poisson", m.poisson, "Hertz: Poisson's ratio (Table I)")->capture_default_str();
    app.add_option("--particle-conductivity", m.particle_conductivity,
                   "Hertz: particle conductivity k_p [S/m] (Table I as printed)")
        ->capture_default_str();
    app.add_option("--bulk-resistance", opt.bulk_resistance_ohm,
                   "centre-to-surface resistance of a radius-1 particle [ohm], in series, scaled 1/R")
        ->capture_default_str();
    app.add_option("--thickness", m.slab_thickness_radii, "2D: disks are cylinders this long, in radii")
        ->capture_default_str();
    app.add_flag("--extrapolate", opt.extrapolate, "table law: extend the end segments log-log beyond the table");
    app.add_option("--solver", solver, "auto | ldlt | cg")->capture_default_str();
    app.add_option("--tolerance", opt.solve.cg_tolerance, "cg: relative residual")->capture_default_str();
    cli::add_common(app, common, /*seed=*/false, /*threads=*/false);
    cli::parse(app, argc, argv);
    cli::set_log_level(common.log_level);

    opt.nondim_pressure = nondim_pressure;
    if (law == "constant") {
      opt.law = LawKind::kConstant;
    } else if (law == "hertz") {
      opt.law = LawKind::kHertz;
    } else if (law.rfind("table:", 0) == 0 && law.size() > 6) {
      opt.law = LawKind::kTable;
      opt.table_name = law.substr(6);
    } else {
      throw cli::UsageError("--law " + law + ": expected constant, hertz or table:FILE.csv");
    }
    if (solver == "auto") opt.solve.solver = Solver::kAuto;
    else if (solver == "ldlt") opt.solve.solver = Solver::kLdlt;
    else if (solver == "cg") opt.solve.solver = Solver::kCg;
    else throw cli::UsageError("--solver " + solver + ": expected auto, ldlt or cg");
    if (opt.law == LawKind::kTable) {
      std::ifstream csv(opt.table_name);
      if (!csv) throw io::InputError(opt.table_name + ": cannot open the load-resistance table");
      try {
        opt.table = TableLaw::parse_csv(csv, opt.table_name);
      } catch (const TableError& e) {
        throw io::InputError(e.what());
      }
    }
    try {
      opt.validate();
    } catch (const std::invalid_argument& e) {
      throw cli::UsageError(e.what());
    }
    io::check_output_path(common.out, {common.force});

    const io::FileModel in = io::read_file(input);
    const io::Provenance prov =
        cli::make_provenance(app, "conduct", argc, argv, {}, {input}, {cli::provenance_json(in.provenance)});

    cli::Progress progress("conduct frames", static_cast<double>(in.frames.size()), "frames");
    io::FileModel out;
    try {
      out = conduct_file(opt, in, prov, [&](int done, int) { progress.update(done, done); });
    } catch (const OutOfRangeError& e) {
      throw cli::RunFailed(input + ": " + e.what());
    } catch (const std::invalid_argument& e) {
      throw io::InputError(input + ": " + e.what());
    }
    progress.finish();
    io::write_file(common.out, out, {common.force});

    const auto& k = out.observables.at("conductivity_exact");
    const auto& mf = out.observables.at("conductivity_mean_field");
    const std::size_t last = (k.rows() - 1) * k.row_size() + k.row_size() - 1;  // K_zz (K_yy in 2D)
    cli::log(cli::LogLevel::kInfo,
             std::to_string(in.frames.size()) + " frames, last K_" + (in.dim == 2 ? "yy" : "zz") + " exact " +
                 std::to_string(k.value[last]) + " S/m, mean-field " + std::to_string(mf.value[last]) +
                 " S/m (pressure p R/k_n " + out.parameters.at("nondim_pressure").text() + " from " +
                 out.parameters.at("nondim_pressure_source").text() + ") -> " + common.out.string());
    return 0;
  });
}
