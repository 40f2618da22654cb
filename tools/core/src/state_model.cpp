// Conversions between the in-memory State and a file's frames, and the physical validation of a
// state read from a file (io.hpp: to_frame, to_state, state_from_model, read_state,
// model_from_state).
#include <cmath>
#include <sstream>

#include "granular/io.hpp"
#include "granular/neighbors.hpp"

namespace granular::io {
namespace fs = std::filesystem;

template <int D>
Frame to_frame(const State<D>& s, bool with_rotation) {
  Frame fr;
  fr.step = s.step;
  fr.time = s.time;
  for (int r = 0; r < D; ++r)
    for (int k = 0; k < D; ++k) fr.edges.push_back(s.box.edges()(r, k));
  fr.position.reserve(s.position.size() * D);
  for (const auto& x : s.position)
    for (int k = 0; k < D; ++k) fr.position.push_back(x[k]);
  if (with_rotation) {
    for (int p = 0; p < s.size(); ++p)
      for (int k = 0; k < kRotDofs<D>; ++k)
        fr.rotation.push_back(p < static_cast<int>(s.rotation.size()) ? s.rotation[p][k] : 0.0);
  }
  for (const auto& c : s.contacts) {
    fr.contact_i.push_back(c.i);
    fr.contact_j.push_back(c.j);
    for (int k = 0; k < D; ++k) fr.contact_shift.push_back(c.shift[k]);
    fr.normal_force.push_back(c.normal_force);
    for (int k = 0; k < D; ++k) fr.tangential_force.push_back(c.tangential_force[k]);
    fr.sliding.push_back(c.sliding ? 1 : 0);
  }
  return fr;
}

template <int D>
State<D> to_state(const FileModel& m, int frame_index) {
  if (m.dim != D)
    throw InputError("file holds a " + std::to_string(m.dim) + "D state, expected " + std::to_string(D) + "D");
  const int T = static_cast<int>(m.frames.size());
  if (T == 0) throw InputError("file holds no frames");
  const int t = frame_index < 0 ? T + frame_index : frame_index;
  if (t < 0 || t >= T)
    throw InputError("frame " + std::to_string(frame_index) + " out of range (file has " + std::to_string(T) + ")");
  const Frame& fr = m.frames[t];
  State<D> s;
  Mat<D> h;
  for (int r = 0; r < D; ++r)
    for (int k = 0; k < D; ++k) h(r, k) = fr.edges[r * D + k];
  try {
    s.box = Box<D>(h);
  } catch (const std::invalid_argument& e) {
    throw InputError(std::string("invalid cell: ") + e.what());
  }
  const int N = m.n_particles();
  s.radius = m.radius;
  s.position.resize(N);
  s.rotation.assign(N, Rot<D>::Zero());
  for (int p = 0; p < N; ++p)
    for (int k = 0; k < D; ++k) s.position[p][k] = fr.position[p * D + k];
  if (!fr.rotation.empty())
    for (int p = 0; p < N; ++p)
      for (int k = 0; k < kRotDofs<D>; ++k) s.rotation[p][k] = fr.rotation[p * kRotDofs<D> + k];
  const size_t M = fr.contact_count();
  s.contacts.resize(M);
  for (size_t c = 0; c < M; ++c) {
    Contact<D>& ct = s.contacts[c];
    ct.i = fr.contact_i[c];
    ct.j = fr.contact_j[c];
    for (int k = 0; k < D; ++k) ct.shift[k] = fr.contact_shift[c * D + k];
    ct.normal_force = fr.normal_force[c];
    for (int k = 0; k < D; ++k) ct.tangential_force[k] = fr.tangential_force[c * D + k];
    ct.sliding = fr.sliding[c] != 0;
  }
  s.step = fr.step;
  s.time = fr.time;
  return s;
}

namespace {
template <int D>
void validate(const State<D>& s, const std::string& name, double max_overlap) {
  auto bad = [&](const std::string& what) { throw InputError(name + ": " + what); };
  const int N = s.size();
  if (N < 1) bad("no particles");
  for (int p = 0; p < N; ++p) {
    if (!s.position[p].allFinite()) bad("position of particle " + std::to_string(p) + " is not finite");
    if (!std::isfinite(s.radius[p]) || !(s.radius[p] > 0))
      bad("radius of particle " + std::to_string(p) + " is " + std::to_string(s.radius[p]) + " (must be > 0)");
    if (!s.rotation[p].allFinite()) bad("rotation of particle " + std::to_string(p) + " is not finite");
  }
  for (size_t c = 0; c < s.contacts.size(); ++c) {
    const auto& ct = s.contacts[c];
    if (ct.i < 0 || ct.j < 0 || ct.i >= N || ct.j >= N)
      bad("contact " + std::to_string(c) + " names a particle out of range");
    if (!std::isfinite(ct.normal_force) || ct.normal_force < 0 || !ct.tangential_force.allFinite())
      bad("contact " + std::to_string(c) + " has a non-finite or tensile force");
  }
  // A cell too thin for the largest particle would let it overlap itself many times.
  std::vector<Pair<D>> pairs;
  MicrocellSearch<D> search;
  search.find(s.box, s.position, s.radius, 0.0, pairs);
  for (const auto& pr : pairs) {
    const double overlap = s.radius[pr.i] + s.radius[pr.j] - pr.distance;
    const double rmin = std::min(s.radius[pr.i], s.radius[pr.j]);
    if (overlap > max_overlap * rmin) {
      std::ostringstream os;
      os << "particles " << pr.i << " and " << pr.j << " overlap by " << overlap / rmin
         << " of the smaller radius (more than " << max_overlap << ")";
      bad(os.str());
    }
  }
}
}  // namespace

AnyState state_from_model(const FileModel& m, const std::string& name, int frame_index, double max_overlap) {
  if (m.frames.empty()) throw InputError(name + ": holds no particle frames (kind " + m.kind + ")");
  if (m.dim == 2) {
    State<2> s = to_state<2>(m, frame_index);
    validate(s, name, max_overlap);
    return s;
  }
  State<3> s = to_state<3>(m, frame_index);
  validate(s, name, max_overlap);
  return s;
}

AnyState read_state(const fs::path& path, int frame_index, double max_overlap) {
  FileModel m = read_file(path);
  try {
    return state_from_model(m, path.string(), frame_index, max_overlap);
  } catch (const InputError& e) {
    const std::string w = e.what();
    if (w.rfind(path.string(), 0) == 0) throw;
    throw InputError(path.string() + ": " + w);
  }
}

template <int D>
FileModel model_from_state(const State<D>& s, const std::string& kind, const Provenance& prov, bool with_rotation) {
  FileModel m;
  m.kind = kind;
  m.dim = D;
  m.provenance = prov;
  m.radius = s.radius;
  m.frames.push_back(to_frame(s, with_rotation));
  return m;
}

template Frame to_frame<2>(const State<2>&, bool);
template Frame to_frame<3>(const State<3>&, bool);
template State<2> to_state<2>(const FileModel&, int);
template State<3> to_state<3>(const FileModel&, int);
template FileModel model_from_state<2>(const State<2>&, const std::string&, const Provenance&, bool);
template FileModel model_from_state<3>(const State<3>&, const std::string&, const Provenance&, bool);

}  // namespace granular::io
