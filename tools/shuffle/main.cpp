// shuffle: a new realization of a loose packing by re-shuffling its microcells, or the
// autocorrelation study of the riffle shuffle (paper Fig. 3).
#include <fstream>
#include <nlohmann/json.hpp>

#include "granular/cli.hpp"
#include "granular/pack.hpp"
#include "granular/riffle.hpp"

using namespace granular;

namespace {

void write_text_atomically(const std::filesystem::path& out, const std::string& text, bool force) {
  io::check_output_path(out, {force});
  const std::filesystem::path tmp = out.string() + ".tmp";
  {
    std::ofstream f(tmp);
    f << text;
    f.flush();
    if (!f) {
      std::filesystem::remove(tmp);
      throw io::OutputError(out.string() + ": write failed (disk full or I/O error)");
    }
  }
  std::filesystem::rename(tmp, out);
}

}  // namespace

int main(int argc, char** argv) {
  return cli::main_guard("shuffle", [&] {
    CLI::App app{
        "shuffle: re-randomize a loose packing (same sizes, cell and density), or write the riffle-shuffle "
        "autocorrelation of Fig. 3",
        "shuffle"};
    cli::CommonOptions common;
    std::string input;
    bool autocorr = false;
    int length = 50, max_shuffles = 20, trials = 2000, shuffles = 7, trials_per_cell = 20;
    std::string speed_out;
    app.add_option("input", input, "loose packing to re-randomize (from pack)");
    app.add_flag("--autocorrelation", autocorr, "write the eq. 4 autocorrelation table (CSV) instead");
    app.add_option("--length", length, "sequence length for --autocorrelation")->capture_default_str();
    app.add_option("--max-shuffles", max_shuffles, "largest number of shuffles in the table")->capture_default_str();
    app.add_option("--trials", trials, "independent sequences averaged per row")->capture_default_str();
    app.add_option("--speed-out", speed_out, "also time riffle vs std::shuffle, CSV written here");
    app.add_option("--shuffles", shuffles, "riffle shuffles of the microcell order")->capture_default_str();
    cli::add_common(app, common, /*seed=*/true, /*threads=*/false);
    cli::parse(app, argc, argv);
    cli::set_log_level(common.log_level);
    const std::uint64_t seed = common.seed.value_or(1);

    if (autocorr) {
      if (!input.empty()) throw cli::UsageError("--autocorrelation takes no input file (got " + input + ")");
      if (length < 2) throw cli::UsageError("--length " + std::to_string(length) + ": must be >= 2");
      if (max_shuffles < 1) throw cli::UsageError("--max-shuffles must be >= 1");
      if (trials < 1) throw cli::UsageError("--trials must be >= 1");
      io::check_output_path(common.out, {common.force});
      if (!speed_out.empty()) io::check_output_path(speed_out, {common.force});
      std::ostringstream os;
      os << "shuffles,riffle_mean,riffle_std,rng_mean,rng_std,trials,length\n";
      for (const auto& r : autocorrelation_study(length, max_shuffles, trials, seed))
        os << r.shuffles << "," << r.riffle_mean << "," << r.riffle_std << "," << r.rng_mean << "," << r.rng_std << ","
           << trials << "," << length << "\n";
      if (!speed_out.empty()) {
        std::ostringstream sp;
        sp << "method,length,seconds_per_permutation\n";
        for (const auto& s : shuffle_speed(length, 7, 200000, seed))
          sp << '"' << s.method << "\"," << length << "," << s.seconds_per_permutation << "\n";
        write_text_atomically(speed_out, sp.str(), common.force);
      }
      write_text_atomically(common.out, os.str(), common.force);
      cli::log(cli::LogLevel::kInfo, "autocorrelation of " + std::to_string(length) + "-long sequences after 0 to " +
                                         std::to_string(max_shuffles) + " shuffles, " + std::to_string(trials) +
                                         " trials each -> " + common.out.string() +
                                         (speed_out.empty() ? "" : ", timings -> " + speed_out));
      return 0;
    }

    if (input.empty()) throw cli::UsageError("give an input packing, or --autocorrelation");
    if (shuffles < 0) throw cli::UsageError("--shuffles " + std::to_string(shuffles) + ": must be >= 0");
    io::check_output_path(common.out, {common.force});
    io::FileModel in = io::read_file(input);
    AnyState any = io::state_from_model(in, input);
    std::mt19937_64 rng(seed);
    const io::Provenance prov = cli::make_provenance(app, "shuffle", argc, argv, {{"seed", seed}}, {input},
                                                     {cli::provenance_json(in.provenance)});
    io::FileModel out = std::visit(
        [&](auto& s) {
          constexpr int D = std::decay_t<decltype(s.box)>::kDim;
          std::vector<double> radii = s.radius;
          std::stable_sort(radii.begin(), radii.end(), std::greater<>());
          try {
            auto fresh = pack_into<D>(s.box, radii, rng, shuffles, trials_per_cell);
            auto m = io::model_from_state(fresh, "state", prov, false);
            m.parameters["solid_fraction"] = fresh.solid_fraction();
            return m;
          } catch (const PackingFailed& e) {
            throw cli::RunFailed(e.what());
          }
        },
        any);
    out.rng_state = rng_state_string(rng);
    io::write_file(common.out, out, {common.force});
    cli::log(cli::LogLevel::kInfo, "new realization of " + input + " -> " + common.out.string());
    return 0;
  });
}
