#include "granular/compact/compact_file.hpp"

#include <cmath>
#include <sstream>

#include "granular/name_table.hpp"
#include "granular/parameter_codec.hpp"

namespace granular::compact_file {
namespace mech = granular::mechanics;
const char* const kHistory[] = {"solid_fraction", "pressure",   "coordination", "coordination_nonrattler",
                                "rattlers",       "iterations", "converged"};

template <int D>
void add_history(io::FileModel& m, const mech::CompactResult<D>& r) {
  auto series = [&](const std::string& name, auto get) {
    io::Series sr;
    for (const auto& h : r.history) sr.append(h.increment, static_cast<double>(h.increment), {get(h)});
    m.observables["compaction_" + name] = sr;
  };
  series(kHistory[0], [](const mech::CompactRecord& h) { return h.phi; });
  series(kHistory[1], [](const mech::CompactRecord& h) { return h.pressure; });
  series(kHistory[2], [](const mech::CompactRecord& h) { return h.z; });
  series(kHistory[3], [](const mech::CompactRecord& h) { return h.z_nonrattler; });
  series(kHistory[4], [](const mech::CompactRecord& h) { return double(h.rattlers); });
  series(kHistory[5], [](const mech::CompactRecord& h) { return double(h.iterations); });
  series(kHistory[6], [](const mech::CompactRecord& h) { return h.converged ? 1.0 : 0.0; });
  m.parameters["cycles"] = r.cycles;
  m.parameters["increments"] = r.increments;
  m.parameters["seconds"] = r.seconds;
  m.parameters["iterations"] = r.iterations;
  m.parameters["relaxation_steps"] = r.relaxation_steps;
  m.parameters["solver_iterations"] = r.solver_iterations;
  m.parameters["solver_seconds"] = r.solver_seconds;
  m.parameters["cuts"] = r.cuts;
}

template <int D>
mech::CompactResume<D> resume_of(const io::FileModel& m, const std::string& file) {
  mech::CompactResume<D> rs;
  auto& r = rs.so_far;
  const auto& p = m.parameters;
  r.cycles = static_cast<int>(io::get_count(p, "cycles", file));
  r.increments = static_cast<int>(io::get_count(p, "increments", file));
  r.seconds = io::get_exact(p, "seconds", file);
  r.iterations = io::get_count(p, "iterations", file);
  r.relaxation_steps = io::get_count(p, "relaxation_steps", file);
  r.solver_iterations = io::get_count(p, "solver_iterations", file);
  r.solver_seconds = io::get_exact(p, "solver_seconds", file);
  r.cuts = static_cast<int>(io::get_count(p, "cuts", file));
  std::vector<const io::Series*> cols;
  for (const char* name : kHistory) {
    auto it = m.observables.find(std::string("compaction_") + name);
    if (it == m.observables.end()) throw io::InputError(file + ": checkpoint has no compaction_" + name);
    if (!cols.empty() && it->second.rows() != cols[0]->rows())
      throw io::InputError(file + ": checkpoint's compaction history has columns of different lengths");
    cols.push_back(&it->second);
  }
  for (std::size_t k = 0; k < cols[0]->rows(); ++k) {
    mech::CompactRecord h;
    h.increment = cols[0]->step[k];
    h.phi = cols[0]->value[k];
    h.pressure = cols[1]->value[k];
    h.z = cols[2]->value[k];
    h.z_nonrattler = cols[3]->value[k];
    h.rattlers = static_cast<int>(cols[4]->value[k]);
    h.iterations = static_cast<int>(cols[5]->value[k]);
    h.converged = cols[6]->value[k] != 0.0;
    r.history.push_back(h);
  }
  auto& c = rs.cursor;
  auto phase = p.find("checkpoint_phase");
  if (phase == p.end()) throw io::InputError(file + ": checkpoint has no 'checkpoint_phase'");
  const auto known = mech::compact_phase_from_string(phase->second.text());
  if (!known)
    throw io::InputError(file + ": checkpoint phase '" + phase->second.text() + "' is not " +
                         joined_names(mech::kCompactPhaseNames));
  c.phase = *known;
  c.approach_step = io::get_exact(p, "checkpoint_approach_step", file);
  c.approach_attempts = io::get_count(p, "checkpoint_approach_attempts", file);
  c.relax_steps = io::get_count(p, "checkpoint_relax_steps", file);
  if (c.relax_steps > 0) {
    if (m.frames.size() != 2)
      throw io::InputError(file + ": checkpoint within a relaxation without the state before it");
    rs.before = std::get<State<D>>(io::state_from_model(m, file + " (state before the compression)", 0));
  } else if (m.frames.size() != 1) {
    throw io::InputError(file + ": checkpoint has " + std::to_string(m.frames.size()) + " frames, expected 1");
  }
  c.rung_target = io::get_exact(p, "checkpoint_rung_target", file);
  c.rung_steps = io::get_count(p, "checkpoint_rung_steps", file);
  c.since_best = static_cast<int>(io::get_count(p, "checkpoint_since_best", file));
  c.best_phi = io::get_exact(p, "checkpoint_best_phi", file);
  c.records = io::get_count(p, "checkpoint_records", file);
  if (c.records != static_cast<long long>(r.history.size()))
    throw io::InputError(file + ": checkpoint's cursor and history disagree");
  return rs;
}

void add_cursor(io::FileModel& m, const mech::CompactCursor& c) {
  m.parameters["checkpoint_phase"] = std::string(mech::to_string(c.phase));
  m.parameters["checkpoint_approach_step"] = c.approach_step;
  m.parameters["checkpoint_approach_attempts"] = c.approach_attempts;
  m.parameters["checkpoint_relax_steps"] = c.relax_steps;
  m.parameters["checkpoint_rung_target"] = c.rung_target;
  m.parameters["checkpoint_rung_steps"] = c.rung_steps;
  m.parameters["checkpoint_since_best"] = c.since_best;
  m.parameters["checkpoint_best_phi"] = c.best_phi;
  m.parameters["checkpoint_records"] = c.records;
}

template void add_history<2>(io::FileModel&, const mech::CompactResult<2>&);
template void add_history<3>(io::FileModel&, const mech::CompactResult<3>&);
template mech::CompactResume<2> resume_of<2>(const io::FileModel&, const std::string&);
template mech::CompactResume<3> resume_of<3>(const io::FileModel&, const std::string&);

}  // namespace granular::compact_file
