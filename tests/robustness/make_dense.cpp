// make_dense: a stand-in for `compact` used by the robustness tests while the tool is missing
// (tests/robustness/conftest.py uses the real `compact` when it is built). Compacts a state file
// through the mechanics library's public API (run_compact) and writes the dense state.
//   make_dense IN OUT PHI [PRESSURE [keep]]  exit 0 written, 1 target unreachable, 3 bad input
// With `keep`, a target beyond reach writes the densest jammed state instead (as tests/deform/fixtures.hpp).
#include <cstdio>
#include <cstdlib>
#include <string>
#include <type_traits>
#include <variant>

#include "granular/cli.hpp"
#include "granular/io.hpp"
#include "granular/mechanics/compact.hpp"

using namespace granular;

int main(int argc, char** argv) {
  return cli::main_guard("make_dense", [&] {
    if (argc < 4) throw cli::UsageError("usage: make_dense IN OUT PHI [PRESSURE]");
    mechanics::CompactOptions co;
    co.phi_target = std::atof(argv[3]);
    if (argc > 4 && std::atof(argv[4]) > 0) co.pressure = std::atof(argv[4]);
    const bool keep = argc > 5 && std::string(argv[5]) == "keep";
    if (keep) co.stall_cycles = 4;
    if (keep) co.max_cycles = 8;
    const AnyState any = io::read_state(argv[1]);
    const auto prov = cli::make_provenance("make_dense", argc, argv, "{}", {argv[1]});
    return std::visit(
        [&](auto s) {
          constexpr int D = std::is_same_v<std::decay_t<decltype(s)>, State<2>> ? 2 : 3;
          io::FileModel m;
          try {
            auto r = mechanics::run_compact<D>(co, s);
            m = io::model_from_state<D>(s, "state", prov, false);
            m.parameters["jammed"] = r.jammed ? "true" : "false";
            m.parameters["pressure_carried"] = std::to_string(r.pressure);
          } catch (const mechanics::CompactFailed& e) {
            if (!keep) throw cli::RunFailed(e.what());
            m = io::model_from_state<D>(s, "state", prov, false);
            m.parameters["jammed"] = "true";
            m.parameters["note"] = e.what();
          }
          m.parameters["pressure"] = std::to_string(co.pressure.value_or(mechanics::default_compact_pressure(D)));
          io::write_file(argv[2], m);
          return 0;
        },
        any);
  });
}
