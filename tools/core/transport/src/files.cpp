#include "granular/transport/files.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "granular/paper_pressure.hpp"

namespace granular::transport {
namespace {

// Shortest text that reads back as the same double.
std::string num(double v) {
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

template <int D>
std::vector<double> flat(const Mat<D>& m) {
  std::vector<double> v(D * D);
  for (int a = 0; a < D; ++a)
    for (int b = 0; b < D; ++b) v[a * D + b] = m(a, b);
  return v;
}

void positive(const char* option, double v) {
  if (!(v > 0.0) || !std::isfinite(v))
    throw std::invalid_argument(std::string(option) + " " + num(v) + ": must be positive");
}

template <int D>
void conduct_frames(const ConductOptions& o, const ResistanceModel& model, const io::FileModel& in, io::FileModel& out,
                    const std::function<void(int, int)>& progress) {
  const std::vector<std::size_t> scalar{}, tensor{std::size_t(D), std::size_t(D)};
  auto& obs = out.observables;
  for (const char* n : {"conductivity_exact", "conductivity_mean_field", "conductivity_mean_field_uniform",
                        "conductivity_exact_reduced", "conductivity_mean_field_reduced"})
    obs[n].shape = tensor;
  for (const char* n : {"mean_contact_resistance", "conducting_contacts", "spanning_cluster_particles",
                        "spanning_cluster_contacts", "spanning_rank", "floating_particles", "components",
                        "kirchhoff_residual", "solver_iterations", "solver_converged"})
    obs[n].shape = scalar;
  const int T = static_cast<int>(in.frames.size());
  for (int t = 0; t < T; ++t) {
    // Validated like every tool's input (finite, positive radii, forces >= 0, sane overlaps).
    const State<D> s = std::get<State<D>>(io::state_from_model(in, "frame " + std::to_string(t), t));
    SnapshotConduction<D> r;
    try {
      r = conduct_snapshot<D>(s, model, o.solve);
    } catch (const OutOfRangeError& e) {
      throw OutOfRangeError("frame " + std::to_string(t) + " (step " + std::to_string(in.frames[t].step) +
                            "): " + e.what());
    }
    const auto& f = in.frames[t];
    auto put = [&](const char* n, std::vector<double> v) { obs.at(n).append(f.step, f.time, v); };
    put("conductivity_exact", flat<D>(r.exact));
    put("conductivity_mean_field", flat<D>(r.mean_field));
    put("conductivity_mean_field_uniform", flat<D>(r.mean_field_uniform));
    put("conductivity_exact_reduced", flat<D>(r.exact_reduced));
    put("conductivity_mean_field_reduced", flat<D>(r.mean_field_reduced));
    put("mean_contact_resistance", {r.mean_resistance_ohm});
    put("conducting_contacts", {double(r.network.conducting_contacts)});
    put("spanning_cluster_particles", {double(r.network.spanning_particles)});
    put("spanning_cluster_contacts", {double(r.network.spanning_contacts)});
    put("spanning_rank", {double(r.network.spanning_rank)});
    put("floating_particles", {double(r.network.floating_particles)});
    put("components", {double(r.network.components)});
    put("kirchhoff_residual", {r.network.kirchhoff_residual});
    put("solver_iterations", {double(r.network.iterations)});
    put("solver_converged", {r.network.converged ? 1.0 : 0.0});

    io::Frame fr = f;
    std::vector<double> conductance(r.resistance_ohm.size());
    for (std::size_t c = 0; c < conductance.size(); ++c)
      conductance[c] = std::isfinite(r.resistance_ohm[c]) ? 1.0 / r.resistance_ohm[c] : 0.0;
    fr.contact_fields["conductance"] = std::move(conductance);
    fr.contact_fields["current"] = r.network.current;
    fr.contact_fields["load"] = r.load_n;
    fr.particle_fields["potential"] = r.network.potential;
    std::vector<double> rank(s.size());
    for (int p = 0; p < s.size(); ++p) rank[p] = r.network.component_rank[r.network.component[p]];
    fr.particle_fields["cluster_rank"] = std::move(rank);
    out.frames.push_back(std::move(fr));
    if (progress) progress(t + 1, T);
  }
}

}  // namespace

void ConductOptions::validate() const {
  if (law == LawKind::kConstant) positive("--resistance", resistance_ohm);
  if (law == LawKind::kTable) table.validate(table_name.empty() ? "--law table" : table_name);
  positive("--radius-m", material.radius_m);
  positive("--pressure-pa", material.pressure_pa);
  positive("--youngs-modulus", material.youngs_modulus_pa);
  positive("--particle-conductivity", material.particle_conductivity);
  positive("--thickness", material.slab_thickness_radii);
  if (!(material.poisson > -1.0 && material.poisson < 0.5))
    throw std::invalid_argument("--poisson " + num(material.poisson) + ": must be in (-1, 0.5)");
  if (nondim_pressure) positive("--nondim-pressure", *nondim_pressure);
  if (!(bulk_resistance_ohm >= 0.0) || !std::isfinite(bulk_resistance_ohm))
    throw std::invalid_argument("--bulk-resistance " + num(bulk_resistance_ohm) + ": must be >= 0");
  if (!(solve.cg_tolerance > 0.0 && solve.cg_tolerance < 1.0))
    throw std::invalid_argument("--tolerance " + num(solve.cg_tolerance) + ": must be in (0, 1)");
}

std::pair<double, std::string> resolve_nondim_pressure(const ConductOptions& o, const io::FileModel& input) {
  if (o.nondim_pressure) return {*o.nondim_pressure, "option"};
  auto it = input.parameters.find("pressure");
  if (it != input.parameters.end()) {
    const auto p = it->second.number();
    if (p && *p > 0.0 && std::isfinite(*p)) return {*p, "input parameter 'pressure'"};
  }
  return {paper_pressure(input.dim), "paper default"};
}

ResistanceModel make_resistance_model(const ConductOptions& o, double p_nd, int dim) {
  ResistanceModel m;
  switch (o.law) {
    case LawKind::kConstant:
      m.law = ConstantLaw{o.resistance_ohm};
      break;
    case LawKind::kHertz:
      m.law = HertzLaw{o.material.youngs_modulus_pa, o.material.poisson, o.material.particle_conductivity};
      break;
    case LawKind::kTable: {
      TableLaw t = o.table;
      t.extrapolate = o.extrapolate;
      m.law = std::move(t);
      break;
    }
  }
  m.scale = ForceScale::from(o.material, p_nd, dim);
  m.bulk_resistance_ohm = o.bulk_resistance_ohm;
  return m;
}

io::FileModel conduct_file(const ConductOptions& o, const io::FileModel& input, const io::Provenance& prov,
                           const std::function<void(int, int)>& progress) {
  o.validate();
  if (input.frames.empty()) throw std::invalid_argument("the input holds no frames");
  const auto [p_nd, p_source] = resolve_nondim_pressure(o, input);
  const ResistanceModel model = make_resistance_model(o, p_nd, input.dim);

  io::FileModel out;
  out.kind = "conductivity";
  out.dim = input.dim;
  out.provenance = prov;
  out.radius = input.radius;
  auto& par = out.parameters;
  par["law"] = std::string(law_name(o.law));
  if (o.law == LawKind::kConstant) par["resistance_ohm"] = o.resistance_ohm;
  if (o.law == LawKind::kTable) {
    par["table"] = o.table_name;
    par["extrapolate"] = o.extrapolate ? "true" : "false";
  }
  par["radius_m"] = o.material.radius_m;
  par["pressure_pa"] = o.material.pressure_pa;
  par["youngs_modulus_pa"] = o.material.youngs_modulus_pa;
  par["poisson"] = o.material.poisson;
  par["particle_conductivity_s_per_m"] = o.material.particle_conductivity;
  if (input.dim == 2) par["slab_thickness_radii"] = o.material.slab_thickness_radii;
  par["bulk_resistance_ohm"] = o.bulk_resistance_ohm;
  par["nondim_pressure"] = p_nd;
  par["nondim_pressure_source"] = p_source;
  par["force_unit_n"] = model.scale.force_unit_n;
  par["field"] = std::string("1 V/m along ") + (input.dim == 2 ? "y" : "z");
  par["solver"] = std::string(solver_name(o.solve.solver));
  par["cg_tolerance"] = o.solve.cg_tolerance;
  par["units"] = "conductivity S/m; reduced = K R Rbar_c (dimensionless); potential V; current A; load N";

  ConductionOptions solve = o.solve;
  solve.field_axis = input.dim - 1;
  solve.fields = true;
  ConductOptions local = o;
  local.solve = solve;
  if (input.dim == 2) conduct_frames<2>(local, model, input, out, progress);
  else conduct_frames<3>(local, model, input, out, progress);
  return out;
}

SnapshotSelection SnapshotSelection::parse(const std::string& text) {
  SnapshotSelection s;
  if (text == "last") return s;
  if (text == "all") {
    s.kind = Kind::kAll;
    return s;
  }
  try {
    std::size_t used = 0;
    const int k = std::stoi(text, &used);
    if (used != text.size()) throw std::invalid_argument("trailing characters");
    s.kind = Kind::kIndex;
    s.index = k;
    return s;
  } catch (const std::exception&) {
    throw std::invalid_argument("--snapshot " + text + ": expected last, all or a frame index");
  }
}

std::vector<int> SnapshotSelection::frames(int frames, const std::string& name) const {
  if (frames <= 0) throw std::invalid_argument(name + ": holds no frames");
  switch (kind) {
    case Kind::kLast:
      return {frames - 1};
    case Kind::kAll: {
      std::vector<int> v(frames);
      for (int t = 0; t < frames; ++t) v[t] = t;
      return v;
    }
    case Kind::kIndex: {
      const int t = index < 0 ? frames + index : index;
      if (t < 0 || t >= frames)
        throw std::invalid_argument(name + ": --snapshot " + std::to_string(index) + " is out of range (" +
                                    std::to_string(frames) + " frames)");
      return {t};
    }
  }
  return {};
}

void RdfOptions::validate() const {
  positive("--rmax", rmax);
  if (bins < 1) throw std::invalid_argument("--bins " + std::to_string(bins) + ": must be at least 1");
}

void RdfRun::add(const std::string& name, const io::FileModel& model) {
  if (dim_ == 0) {
    dim_ = model.dim;
    ensemble_.emplace(options_.rmax, options_.bins, dim_);
  } else if (model.dim != dim_) {
    throw std::invalid_argument(name + ": is " + std::to_string(model.dim) + "D, earlier inputs are " +
                                std::to_string(dim_) + "D");
  }
  for (int t : options_.snapshot.frames(static_cast<int>(model.frames.size()), name)) {
    try {
      if (dim_ == 2) {
        // Validated like every tool's input: finite positions, positive radii, no deep overlaps.
        const State<2> s = std::get<State<2>>(io::state_from_model(model, name, t));
        ensemble_->add(pair_histogram<2>(s.box, s.position, s.radius, options_.rmax, options_.bins));
      } else {
        const State<3> s = std::get<State<3>>(io::state_from_model(model, name, t));
        ensemble_->add(pair_histogram<3>(s.box, s.position, s.radius, options_.rmax, options_.bins));
      }
    } catch (const RangeError& e) {
      throw RangeError(name + ": frame " + std::to_string(t) + ": " + e.what());
    } catch (const std::invalid_argument& e) {
      // pair_histogram's messages start with "rdf: " (the tool adds its own prefix): name the file
      std::string what = e.what();
      if (what.rfind("rdf: ", 0) == 0) what.erase(0, 5);
      throw std::invalid_argument(name + ": " + what);
    }
  }
  inputs_.push_back(name);
}

io::FileModel RdfRun::model(const io::Provenance& prov) const {
  if (!ensemble_ || ensemble_->snapshots() == 0) throw std::invalid_argument("rdf: no snapshots");
  io::FileModel m;
  m.kind = "rdf";
  m.dim = dim_;
  m.provenance = prov;
  auto& t = m.tables["rdf"];
  t["r"] = ensemble_->r();
  t["r_lower"] = ensemble_->r_lower();
  t["r_upper"] = ensemble_->r_upper();
  t["g"] = ensemble_->g();
  t["g_stderr"] = ensemble_->g_stderr();
  t["counts"] = ensemble_->counts();
  t["coordination"] = ensemble_->coordination();
  auto& p = m.parameters;
  p["rmax"] = options_.rmax;
  p["bins"] = options_.bins;
  p["snapshots"] = ensemble_->snapshots();
  p["inputs"] = inputs_.size();
  p["polydisperse"] = ensemble_->polydisperse() ? "true" : "false";
  p["r_unit"] = "mean diameter of each snapshot";
  p["normalisation"] = "ideal-gas shell, N(N-1)/2 pairs; g_stderr = std/sqrt(S) over snapshots (Poisson if S = 1)";
  p["dimension"] = dim_;
  return m;
}

void write_table_csv(std::ostream& out, const std::map<std::string, std::vector<double>>& table,
                     const std::vector<std::string>& order) {
  std::vector<std::string> cols;
  for (const auto& c : order)
    if (table.count(c)) cols.push_back(c);
  for (const auto& [c, v] : table)
    if (std::find(cols.begin(), cols.end(), c) == cols.end()) cols.push_back(c);
  const std::size_t rows = cols.empty() ? 0 : table.at(cols.front()).size();
  for (std::size_t k = 0; k < cols.size(); ++k) out << (k ? "," : "") << cols[k];
  out << "\n";
  char buf[64];
  for (std::size_t r = 0; r < rows; ++r) {
    for (std::size_t k = 0; k < cols.size(); ++k) {
      std::snprintf(buf, sizeof buf, "%.10g", table.at(cols[k]).at(r));
      out << (k ? "," : "") << buf;
    }
    out << "\n";
  }
}

}  // namespace granular::transport
