// Run file layout of `deform` (run_file.hpp).
#include "granular/deform/run_file.hpp"
#include "granular/parameter_codec.hpp"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <sstream>

namespace granular::deform {
namespace {

template <int D>
std::vector<double> flat(const Mat<D>& m) {
  std::vector<double> v;
  for (int r = 0; r < D; ++r)
    for (int c = 0; c < D; ++c) v.push_back(m(r, c));
  return v;
}
template <int D>
Mat<D> unflat(const std::vector<double>& v) {
  Mat<D> m;
  for (int r = 0; r < D; ++r)
    for (int c = 0; c < D; ++c) m(r, c) = v[static_cast<std::size_t>(r) * D + c];
  return m;
}

const char* const kCursorStep = "resume_step";
const char* const kCursorTime = "resume_time";
const char* const kCursorStrain = "resume_strain";
const char* const kCursorSubstep = "resume_substep_fraction";
const char* const kCursorNonconv = "resume_nonconverged";
const char* const kCursorStalled = "resume_stalled";
const char* const kCursorNext = "resume_next_increment";  // adaptive increments only
const char* const kCursorRejected = "resume_rejected";    // adaptive increments only
const char* const kVolume0 = "volume0";
const char* const kInitial = "initial_state";                      // hydrostatic | isotropic-pressure
const char* const kPredictorImposed = "resume_predictor_imposed";  // D*D, with the table below
const char* const kPredictorTable = "resume_predictor";            // columns u0.., rot0.. (caller's numbering)

}  // namespace

const std::vector<std::string>& observable_names() {
  static const std::vector<std::string> names{"strain",
                                              "stress",
                                              "pressure",
                                              "stress_ratio",
                                              "volumetric_strain",
                                              "solid_fraction",
                                              "coordination",
                                              "coordination_nonrattler",
                                              "rattlers",
                                              "sliding_fraction",
                                              "fabric",
                                              "iterations",
                                              "solver_iterations",
                                              "residual",
                                              "converged",
                                              "cuts",
                                              "contacts",
                                              "max_overlap",
                                              "stress_error",
                                              "substeps",
                                              "relaxation_steps"};
  return names;
}

const std::vector<std::string>& adaptive_observable_names() {
  static const std::vector<std::string> names{"increment", "error_estimate", "rejected_increments"};
  return names;
}

namespace {
bool is_adaptive(const io::Parameters& p) {
  auto it = p.find("increment_control");
  return it != p.end() && it->second.text() == "adaptive";
}
}  // namespace

nlohmann::json to_json(const DeformOptions& o, int dim) {
  nlohmann::json j;
  j["mode"] = std::string(to_string(o.mode));
  j["strain"] = o.strain;
  j["pressure"] = o.pressure_for(dim);
  j["increment"] = o.increment;
  j["accuracy"] = o.accuracy ? std::string(to_string(*o.accuracy)) : std::string("none");
  j["increment_control"] = "fixed";
  if (o.adaptive) {
    const auto& a = *o.adaptive;
    j["increment_control"] = {{"kind", "adaptive"},
                              {"tolerance", a.tolerance},
                              {"min_increment", a.min_increment},
                              {"max_increment", a.max_increment},
                              {"first_increment", a.first_increment},
                              {"reject_factor", a.reject_factor},
                              {"safety", a.safety},
                              {"order", a.order},
                              {"max_growth", a.max_growth},
                              {"max_shrink", a.max_shrink},
                              {"estimate", "contact turnover"}};
  }
  j["snapshot_every"] = o.snapshot_every;
  j["snapshot_strain"] = o.snapshot_strain.value_or(0.0);
  j["strict"] = o.strict;
  j["max_stalled"] = o.max_stalled;
  j["min_input_pressure"] = o.min_input_pressure;
  j["consolidation_step"] = o.consolidation_step;
  j["consolidation_factor"] = o.consolidation_factor;
  j["stress_tolerance"] = o.stress_tolerance_used();
  j["equilibrate"] = std::string(to_string(o.equilibrate));
  return j;
}

io::Parameters option_parameters(const DeformOptions& o, int dim, bool moduli) {
  const auto& m = o.mechanics;
  io::Parameters p{
      {"mode", std::string(to_string(o.mode))},
      {"strain", o.strain},
      {"pressure", o.pressure_for(dim)},
      {"increment", o.increment},
      {"increment_control", std::string(o.adaptive ? "adaptive" : "fixed")},
      {"snapshot_every", o.snapshot_every},
      {"snapshot_strain", o.snapshot_strain.value_or(0.0)},
      {"strict", o.strict},
      {"mu", m.mu},
      {"law", std::string(mechanics::to_string(m.law))},
      {"lambda", m.law == mechanics::LawKind::kPower ? m.lambda : 0.0},
      {"kt_ratio", m.kt_ratio},
      {"tolerance", m.tolerance},
      {"predictor", m.predictor},
      {"stress_tolerance", o.stress_tolerance_used()},
      {"solver", std::string(mechanics::to_string(m.solver))},
      {"equilibrate", std::string(to_string(o.equilibrate))},
      {"max_iterations", m.max_iterations},
      {"max_cuts", m.max_cuts},
      {"moduli", moduli},
  };
  if (o.adaptive) {
    p["increment_tolerance"] = o.adaptive->tolerance;
    p["min_increment"] = o.adaptive->min_increment;
    p["max_increment"] = o.adaptive->max_increment;
    p["first_increment"] = o.adaptive->first_increment;
  }
  return p;
}

namespace {
// The same value: equal numbers (a schema-1 file holds them as exact text), else equal text.
bool same(const io::Parameter& a, const io::Parameter& b) {
  const auto x = a.number(), y = b.number();
  if (x && y && (!a.is_text() || !b.is_text())) return *x == *y;
  return a.text() == b.text();
}
// Two --equilibrate names that take the same path at the run's friction (auto is relaxation
// with friction): a run written with the one resumes with the other.
bool same_path(const io::Parameters& stored, const io::Parameters& now) {
  const auto a = stored.find("equilibrate"), b = now.find("equilibrate"), mu = now.find("mu");
  if (a == stored.end() || b == now.end() || mu == now.end() || !mu->second.number()) return false;
  const auto ea = mechanics::equilibrate_from_string(a->second.text()),
             eb = mechanics::equilibrate_from_string(b->second.text());
  return ea && eb && relaxes_first(*ea, *mu->second.number()) == relaxes_first(*eb, *mu->second.number());
}
}  // namespace

std::string options_mismatch(const io::Parameters& stored, const io::Parameters& now) {
  static const char* const kFree[] = {"strain", "strict"};
  // Options added later: a file written before them ran at the value given here.
  static const io::Parameters kBefore = {
      {"predictor", 0.0}, {"moduli", false}, {"increment_control", std::string("fixed")}, {"snapshot_strain", 0.0}};
  for (const auto& [k, v] : now) {
    bool free = false;
    for (const char* f : kFree) free = free || k == f;
    if (free) continue;
    auto it = stored.find(k);
    std::string flag = "--" + k;
    for (char& ch : flag)
      if (ch == '_') ch = '-';
    if (it == stored.end() && kBefore.count(k) && same(kBefore.at(k), v)) continue;
    if (it == stored.end()) return flag + ": not recorded in the file";
    if (k == "equilibrate" && same_path(stored, now)) continue;
    if (!same(it->second, v)) return flag + ": file has " + it->second.text() + ", command line " + v.text();
  }
  return "";
}

template <int D>
RunRecorder<D>::RunRecorder(io::FileModel base) : model_(std::move(base)) {
  model_.kind = "run";
  model_.dim = D;
  const std::vector<std::size_t> scalar{}, tensor{std::size_t(D), std::size_t(D)};
  for (const auto& n : observable_names()) {
    io::Series& s = model_.observables[n];
    s.shape = (n == "strain" || n == "stress" || n == "fabric") ? tensor : scalar;
  }
  if (is_adaptive(model_.parameters))
    for (const auto& n : adaptive_observable_names()) model_.observables[n].shape = scalar;
}

template <int D>
void RunRecorder<D>::add_row(const Row<D>& r) {
  const auto& m = r.measures;
  auto put = [&](const char* name, std::vector<double> v) { model_.observables.at(name).append(r.step, r.time, v); };
  put("strain", flat<D>(r.strain));
  put("stress", flat<D>(m.stress));
  put("pressure", {m.pressure});
  put("stress_ratio", {m.stress_ratio});
  put("volumetric_strain", {r.volumetric_strain});
  put("solid_fraction", {m.solid_fraction});
  put("coordination", {m.z});
  put("coordination_nonrattler", {m.z_nonrattler});
  put("rattlers", {double(m.rattlers)});
  put("sliding_fraction", {m.sliding_fraction});
  put("fabric", flat<D>(m.fabric));
  put("iterations", {double(r.iterations)});
  put("solver_iterations", {double(r.solver_iterations)});
  put("residual", {r.residual});
  put("converged", {r.converged ? 1.0 : 0.0});
  put("cuts", {double(r.cuts)});
  put("contacts", {double(m.contacts)});
  put("max_overlap", {m.max_overlap});
  put("stress_error", {r.stress_error});
  put("substeps", {double(r.substeps)});
  put("relaxation_steps", {double(r.relaxation_steps)});
  if (model_.observables.count("increment")) {
    put("increment", {r.increment});
    put("error_estimate", {r.error_estimate});
    put("rejected_increments", {double(r.rejected)});
  }
}

template <int D>
void RunRecorder<D>::add_snapshot(const State<D>& s, const Cursor<D>& c) {
  io::Frame fr = io::to_frame(s, /*with_rotation=*/true);
  fr.step = c.step;
  fr.time = c.time;
  if (!model_.frames.empty() && model_.frames.back().step == c.step) model_.frames.back() = std::move(fr);
  else model_.frames.push_back(std::move(fr));
  auto& p = model_.parameters;
  io::put_count(p, kCursorStep, c.step);
  io::put_exact(p, kCursorTime, c.time);
  io::put_exact_list(p, kCursorStrain, flat<D>(c.strain));
  io::put_exact(p, kCursorSubstep, c.substep_fraction);
  io::put_count(p, kCursorNonconv, c.nonconverged);
  io::put_count(p, kCursorStalled, c.stalled);
  io::put_exact(p, kVolume0, c.volume0);
  p[kInitial] = c.consolidated ? "hydrostatic" : "isotropic-pressure";
  if (c.next_increment > 0.0) {
    io::put_exact(p, kCursorNext, c.next_increment);
    io::put_count(p, kCursorRejected, c.rejected);
  }
  // The predictor memory of the last snapshot only (a resume starts from there).
  model_.tables.erase(kPredictorTable);
  p.erase(kPredictorImposed);
  if (!c.predictor.u.empty()) {
    io::put_exact_list(p, kPredictorImposed, flat<D>(c.predictor.imposed));
    auto& t = model_.tables[kPredictorTable];
    for (int a = 0; a < D; ++a) {
      auto& col = t["u" + std::to_string(a)];
      for (const auto& u : c.predictor.u) col.push_back(u[a]);
    }
    for (int a = 0; !c.predictor.rot.empty() && a < static_cast<int>(Rot<D>::RowsAtCompileTime); ++a) {
      auto& col = t["rot" + std::to_string(a)];
      for (const auto& r : c.predictor.rot) col.push_back(r[a]);
    }
  }
}

template <int D>
ResumePoint<D> resume_point(io::FileModel m, const std::string& name) {
  if (m.kind != "run") throw io::InputError(name + ": not a deform run file (kind " + m.kind + ")");
  if (m.dim != D) throw io::InputError(name + ": holds a " + std::to_string(m.dim) + "D run");
  const auto& p = m.parameters;
  for (const char* k : {kCursorStep, kCursorTime, kCursorStrain, kCursorSubstep, kCursorNonconv, kVolume0})
    if (!p.count(k)) throw io::InputError(name + ": no resume point (parameter " + std::string(k) + " missing)");
  if (m.frames.empty()) throw io::InputError(name + ": no snapshot to resume from");
  ResumePoint<D> rp;
  Cursor<D>& c = rp.cursor;
  c.step = io::get_count(p, kCursorStep, name);
  c.time = io::get_exact(p, kCursorTime, name);
  c.strain = unflat<D>(io::get_exact_list(p, kCursorStrain, D * D, name));
  c.substep_fraction = io::get_exact(p, kCursorSubstep, name);
  c.nonconverged = static_cast<int>(io::get_count(p, kCursorNonconv, name));
  c.stalled = p.count(kCursorStalled) ? static_cast<int>(io::get_count(p, kCursorStalled, name)) : 0;
  c.volume0 = io::get_exact(p, kVolume0, name);
  c.consolidated = p.count(kInitial) && p.at(kInitial) == "hydrostatic";
  if (p.count(kCursorNext)) {
    c.next_increment = io::get_exact(p, kCursorNext, name);
    c.rejected = io::get_count(p, kCursorRejected, name);
  }
  if (p.count(kPredictorImposed)) {  // (a run without predictor memory has none: the affine start)
    c.predictor.imposed = unflat<D>(io::get_exact_list(p, kPredictorImposed, D * D, name));
    auto t = m.tables.find(kPredictorTable);
    const std::size_t n = m.radius.size();
    auto column = [&](const std::string& col) -> const std::vector<double>* {
      if (t == m.tables.end()) return nullptr;
      auto it = t->second.find(col);
      return it != t->second.end() && it->second.size() == n ? &it->second : nullptr;
    };
    c.predictor.u.assign(n, Vec<D>::Zero());
    for (int a = 0; a < D; ++a) {
      const auto* col = column("u" + std::to_string(a));
      if (!col) throw io::InputError(name + ": resume predictor table misses column u" + std::to_string(a));
      for (std::size_t i = 0; i < n; ++i) c.predictor.u[i][a] = (*col)[i];
    }
    if (column("rot0")) {
      c.predictor.rot.assign(n, Rot<D>::Zero());
      for (int a = 0; a < static_cast<int>(Rot<D>::RowsAtCompileTime); ++a) {
        const auto* col = column("rot" + std::to_string(a));
        if (!col) throw io::InputError(name + ": resume predictor table misses column rot" + std::to_string(a));
        for (std::size_t i = 0; i < n; ++i) c.predictor.rot[i][a] = (*col)[i];
      }
    }
  }
  if (m.frames.back().step != c.step)
    throw io::InputError(name + ": last snapshot (step " + std::to_string(m.frames.back().step) +
                         ") does not match the resume point (step " + std::to_string(c.step) + ")");
  // Drop anything recorded after the snapshot (a checkpoint holds none, but be safe).
  for (auto& [n, s] : m.observables) {
    io::Series t;
    t.shape = s.shape;
    const std::size_t w = s.row_size();
    for (std::size_t i = 0; i < s.rows(); ++i)
      if (s.step[i] <= c.step)
        t.append(s.step[i], s.time[i], std::vector<double>(s.value.begin() + i * w, s.value.begin() + (i + 1) * w));
    s = std::move(t);
  }
  rp.state = io::to_state<D>(m, -1);
  rp.state.step = c.step;
  rp.state.time = c.time;
  rp.model = std::move(m);
  return rp;
}

template class RunRecorder<2>;
template class RunRecorder<3>;
template ResumePoint<2> resume_point<2>(io::FileModel, const std::string&);
template ResumePoint<3> resume_point<3>(io::FileModel, const std::string&);

}  // namespace granular::deform
