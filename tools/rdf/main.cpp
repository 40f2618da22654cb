// rdf: radial distribution function g(r) of disks or spheres, averaged over an ensemble of
// state/run files, with the standard error per bin.
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "granular/cli.hpp"
#include "granular/transport/files.hpp"

using namespace granular;
using namespace granular::transport;
namespace fs = std::filesystem;

int main(int argc, char** argv) {
  return cli::main_guard("rdf", [&] {
    CLI::App app{"rdf: g(r) in units of the mean diameter, ideal-gas normalised, averaged over all inputs", "rdf"};
    cli::CommonOptions common;
    RdfOptions opt;
    std::vector<std::string> inputs;
    std::string snapshot = "last";
    bool csv = false;
    app.add_option("inputs", inputs, "state or run files (HDF5), one realization each")->required();
    app.add_option("--snapshot", snapshot, "frames of each input: last | all | K (0-based, negative from the end)")
        ->capture_default_str();
    app.add_option("--rmax", opt.rmax, "largest r in mean diameters (below half the smallest plane distance)")
        ->required();
    app.add_option("--bins", opt.bins, "number of bins on [0, rmax)")->capture_default_str();
    app.add_flag("--csv", csv, "also write the table as CSV beside the output (same name, .csv)");
    cli::add_common(app, common, /*seed=*/false, /*threads=*/true);
    cli::parse(app, argc, argv);
    cli::set_log_level(common.log_level);
    cli::set_threads(common.threads);
    try {
      opt.snapshot = SnapshotSelection::parse(snapshot);
      opt.validate();
    } catch (const std::invalid_argument& e) {
      throw cli::UsageError(e.what());
    }
    const fs::path csv_path = fs::path(common.out).replace_extension(".csv");
    io::check_output_path(common.out, {common.force});
    if (csv) io::check_output_path(csv_path, {common.force});

    RdfRun run(opt);
    std::vector<std::string> parent_prov;
    cli::Progress progress("rdf inputs", static_cast<double>(inputs.size()), "inputs");
    for (std::size_t k = 0; k < inputs.size(); ++k) {
      const io::FileModel m = io::read_file(inputs[k]);
      parent_prov.push_back(cli::provenance_json(m.provenance));
      try {
        run.add(inputs[k], m);
      } catch (const RangeError& e) {
        throw cli::UsageError(e.what());
      } catch (const std::invalid_argument& e) {
        throw io::InputError(e.what());
      }
      progress.update(static_cast<double>(k + 1), static_cast<long long>(k) + 1);
    }
    progress.finish();
    const io::FileModel out = run.model(cli::make_provenance(app, "rdf", argc, argv, {}, inputs, parent_prov));
    io::write_file(common.out, out, {common.force});
    if (csv) {
      // Written to a temporary name and renamed, like every output.
      const fs::path tmp = fs::path(csv_path).concat(".tmp");
      {
        std::ofstream f(tmp);
        if (!f) throw io::OutputError(csv_path.string() + ": cannot write");
        write_table_csv(f, out.tables.at("rdf"),
                        {"r", "g", "g_stderr", "counts", "r_lower", "r_upper", "coordination"});
        if (!f) {
          fs::remove(tmp);
          throw io::OutputError(csv_path.string() + ": write failed");
        }
      }
      fs::rename(tmp, csv_path);
    }
    cli::log(cli::LogLevel::kInfo,
             out.parameters.at("snapshots").text() + " snapshots from " + std::to_string(inputs.size()) + " inputs" +
                 (out.parameters.at("polydisperse") == "true" ? " (polydisperse)" : "") + " -> " + common.out.string());
    return 0;
  });
}
