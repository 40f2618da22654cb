// pack: a random loose packing of disks or spheres (paper Sec. IV.B).
#include <nlohmann/json.hpp>

#include "granular/cli.hpp"
#include "granular/pack.hpp"

using namespace granular;

int main(int argc, char** argv) {
  return cli::main_guard("pack", [&] {
    CLI::App app{"pack: random loose packing by riffle-shuffled microcells (Zhuang et al. 1995, Sec. IV)", "pack"};
    cli::CommonOptions common;
    PackOptions opt;
    std::string radii;
    app.add_option("--dim", opt.dim, "2 (disks) or 3 (spheres)")->capture_default_str();
    app.add_option("--n", opt.n, "number of particles (monodisperse R = 1 unless --radii)");
    app.add_option("--phi", opt.phi, "solid fraction, below the random-sequential-addition limit")->required();
    app.add_option("--radii", radii, "size classes RADIUS:COUNT,... e.g. 0.8:27,1:14,1.25:7");
    app.add_option("--shuffles", opt.shuffles, "riffle shuffles of the microcell order")->capture_default_str();
    app.add_option("--trials", opt.trials_per_cell, "placement trials per microcell")->capture_default_str();
    cli::add_common(app, common, /*seed=*/true, /*threads=*/false);
    cli::parse(app, argc, argv);
    cli::set_log_level(common.log_level);
    if (app.count("--n") == 0 && radii.empty()) throw cli::UsageError("--n or --radii is required (see --help)");
    if (!radii.empty()) opt.radii = parse_radii(radii);
    opt.seed = common.seed.value_or(1);
    opt.validate();
    io::check_output_path(common.out, {common.force});

    const io::Provenance prov = cli::make_provenance(app, "pack", argc, argv, {{"seed", opt.seed}}, {});
    std::mt19937_64 rng(opt.seed);
    PackReport rep;
    io::FileModel model;
    auto finish = [&](auto&& state) {
      model = io::model_from_state(state, "state", prov, false);
      model.parameters["solid_fraction"] = state.solid_fraction();
    };
    try {
      if (opt.dim == 2) finish(pack<2>(opt, rng, &rep));
      else finish(pack<3>(opt, rng, &rep));
    } catch (const PackingFailed& e) {
      throw cli::RunFailed(e.what());
    }
    model.rng_state = rng_state_string(rng);
    model.parameters["microcells"] = rep.microcells;
    model.parameters["microcells_visited"] = rep.microcells_visited;
    model.parameters["placement_trials"] = rep.trials;
    io::write_file(common.out, model, {common.force});
    cli::log(cli::LogLevel::kInfo,
             "placed " + std::to_string(model.n_particles()) +
                 " particles, phi = " + std::to_string(*model.parameters["solid_fraction"].number()) + ", " +
                 std::to_string(rep.trials) + " trials in " + std::to_string(rep.microcells_visited) + " of " +
                 std::to_string(rep.microcells) + " microcells -> " + common.out.string());
    return 0;
  });
}
