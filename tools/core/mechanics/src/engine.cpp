// The quasi-static increment (Fig. 1): contact evaluation from the reference convention in
// contact_law.hpp, exact residual, assembled stiffness over a pattern fixed between neighbour-list
// rebuilds, Newton iterations with a bordered (Schur complement) system for stress control, step
// caps, line search, sub-stepping and cuts. See docs/engine.md.
#include <algorithm>
#include <array>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <chrono>
#include <cmath>
#include <numeric>
#include <sstream>
#include <stdexcept>
#include <string>
#include <unordered_map>

#include "granular/mechanics/contact_law.hpp"
#include "granular/mechanics/quasistatic.hpp"
#include "granular/mechanics/solvers.hpp"
#include "granular/neighbors.hpp"

#include <omp.h>

namespace granular::mechanics {
namespace {

using Clock = std::chrono::steady_clock;
double since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

// A study's override of an option (GRANULAR_FIRE_FLOOR and the like): the number in the
// environment variable `name`, or -1 when it is not set. Callers keep it in a static (read once).
double env_number(const char* name) {
  const char* v = std::getenv(name);
  return v ? std::atof(v) : -1.0;
}

// Key of a contact: (i, j, shift) packed into one integer (shifts are small).
template <int D>
std::uint64_t key_of(int i, int j, const IVec<D>& s) {
  std::uint64_t k = (static_cast<std::uint64_t>(i) << 40) ^ (static_cast<std::uint64_t>(j) << 16);
  for (int a = 0; a < D; ++a) k ^= static_cast<std::uint64_t>((s[a] + 16) & 31) << (5 * a);
  return k;
}

// Axial vector of the spin (dE - dE^T)/2: the mean-field rotation of the particles.
template <int D>
Rot<D> spin_of(const Mat<D>& dE) {
  Rot<D> w;
  if constexpr (D == 2) {
    w[0] = 0.5 * (dE(1, 0) - dE(0, 1));
  } else {
    w[0] = 0.5 * (dE(2, 1) - dE(1, 2));
    w[1] = 0.5 * (dE(0, 2) - dE(2, 0));
    w[2] = 0.5 * (dE(1, 0) - dE(0, 1));
  }
  return w;
}

template <int D>
void check_upper(const Mat<D>& m, const char* what) {
  if (!m.allFinite()) throw std::invalid_argument(std::string(what) + " is not finite");
  for (int a = 0; a < D; ++a)
    for (int b = 0; b < a; ++b)
      if (m(a, b) != 0.0)
        throw std::invalid_argument(std::string(what) + " must be upper-triangular (keeps the cell lower-triangular)");
}

// Matrix form of n x (.) acting on rotations: D x R.
template <int D>
Eigen::Matrix<double, D, kRotDofs<D>> ncross(const Vec<D>& n) {
  Eigen::Matrix<double, D, kRotDofs<D>> M;
  if constexpr (D == 2) {
    M << n[1], -n[0];  // n x (w z) = w (n_y, -n_x)
  } else {
    M << 0, -n[2], n[1], n[2], 0, -n[0], -n[1], n[0], 0;
  }
  return M;
}

}  // namespace

// ---------------------------------------------------------------------------------------------
template <int D>
struct Workspace<D>::Impl {
  static constexpr int R = kRotDofs<D>;

  // Reference (tangential history) of a candidate pair, alive while the pair is in contact.
  struct Ref {
    bool has = false;
    Vec<D> ft = Vec<D>::Zero();
    Vec<D> l = Vec<D>::Zero();
    Rot<D> rho = Rot<D>::Zero();
  };
  // Evaluation of a candidate pair at the current configuration.
  struct Eval {
    bool active = false;
    bool was_active = false;  // at the previous accepted configuration
    double fn_prev = 0.0;     // normal force there
    Vec<D> l = Vec<D>::Zero();
    Vec<D> Delta = Vec<D>::Zero();  // relative contact-point displacement since the reference
    Rot<D> drho = Rot<D>::Zero();   // rho - rho_ref
    ContactResponse<D> c;
    bool c_default = true;  // c == ContactResponse{}: a separated pair then writes nothing (below)
  };

  // Options-derived constants.
  NormalLaw law;
  double mu = 0.0, kt_ratio = 0.8;
  bool frictional = false;
  int ndof = D;
  double mean_radius = 1.0, max_radius = 1.0;
  double skin = 0.3;
  double f_ref = 1e-4;

  // Neighbour list.
  MicrocellSearch<D> search{0.6};
  std::vector<Pair<D>> pairs;
  std::vector<Vec<D>> x_build;
  Mat<D> H_build = Mat<D>::Identity();
  bool list_valid = false;
  std::vector<Ref> ref;
  std::vector<Eval> ev;
  // Fingerprint of the state at the end of the last call (to detect a state changed outside).
  std::vector<Vec<D>> x_last;
  Mat<D> H_last = Mat<D>::Zero();
  // The last whole increment's imposed strain and each particle's non-affine displacement and
  // rotation in it (advance's predictor).
  bool motion_valid = false;
  Mat<D> motion_imposed = Mat<D>::Zero();
  std::vector<Vec<D>> motion_u;
  std::vector<Rot<D>> motion_rot;

  // Matrix with a fixed pattern between rebuilds.
  SparseMatrix K;
  std::vector<int> diag_block;                   // per particle: index into block_off
  std::vector<std::array<int, 2>> pair_block;    // per pair: (i,j) and (j,i) blocks, -1 if i == j
  std::vector<int> block_off;                    // per block, ndof column offsets into K.valuePtr()
  std::unique_ptr<LinearSolver> solver;
  // Sliding contacts make K non-symmetric (consistent tangent): LU takes those iterations.
  bool nonsymmetric = false;
  std::unique_ptr<LinearSolver> lu;
  bool lu_analyzed = false;
  bool allow_relax = false;  // this sub-step may use the relaxation fallback (Engine::relax)
  bool newton_after_relaxation = true;  // relaxation first: Newton may finish what FIRE left
  bool long_relaxation = false;  // all relaxation-first rounds, steady or not (advance: after two cuts)
  SolverKind solver_kind = SolverKind::kCholmod;
  long solver_dofs = -1;  // the unknowns `solver` and the list were configured for
  bool analyzed = false;

  // Per-iteration vectors (reused).
  Eigen::VectorXd g, dq, y0, tmp;
  Eigen::MatrixXd Kxe, Kex, Y;  // n x m each (Kex stored transposed)
  std::vector<std::uint8_t> connected;  // particle has an active contact
  std::vector<std::uint8_t> was;        // line-search scratch
  std::vector<Vec<D>> base_x;
  std::vector<Rot<D>> base_rot;
  Mat<D> base_H;
  Mat<D> sigmaV = Mat<D>::Zero();  // V sigma
  double mean_fn = 0.0;
  double mean_overlap = 0.0;
  double energy = 0.0;  // elastic energy of the active contacts (frictionless only)
  // Round-off scale of `energy`: sqrt(sum_c (f_c |l_c|)^2). Each contact's overlap is known to
  // about eps_mach |l_c| from the positions, so its energy to f_c eps_mach |l_c|.
  double energy_noise = 0.0;
  int n_active = 0;
  int changes = 0;

  // Statistics of the current advance() call.
  long long solver_iterations = 0;
  double solver_seconds = 0.0;

  void configure(const State<D>& s, const MechanicsOptions& o) {
    mu = o.mu;
    kt_ratio = o.kt_ratio;
    frictional = o.mu > 0.0;
    ndof = frictional ? D + R : D;
    const int n = s.size();
    mean_radius = n ? std::accumulate(s.radius.begin(), s.radius.end(), 0.0) / n : 1.0;
    max_radius = n ? *std::max_element(s.radius.begin(), s.radius.end()) : 1.0;
    skin = o.skin * mean_radius;
    law = make_normal_law(o, D, mean_radius);
    f_ref = reference_force(o, D, mean_radius);
    threads = o.threads > 0 ? o.threads : omp_get_max_threads();
    if (!solver || solver_kind != o.solver || solver_dofs != static_cast<long>(n) * ndof) {
      solver_dofs = static_cast<long>(n) * ndof;
      SolverSettings ss;
      ss.tolerance = o.solver_tolerance;
      ss.max_iterations = o.solver_max_iterations;
      ss.block = ndof;
      solver = make_solver(o.solver, ss);
      solver_kind = o.solver;
      analyzed = false;
      list_valid = false;
    }
    // A state changed outside (different size, cell or positions): rebuild everything.
    if (list_valid) {
      bool same = static_cast<int>(x_last.size()) == n && H_last == s.box.edges();
      for (int i = 0; same && i < n; ++i) same = x_last[i] == s.position[i];
      if (!same) list_valid = false;
    }
  }

  Rot<D> rho_of(const State<D>& s, int i, int j) const {
    if (!frictional || s.rotation.empty()) return Rot<D>::Zero();
    return s.radius[i] * s.rotation[i] + s.radius[j] * s.rotation[j];
  }
  Vec<D> branch(const State<D>& s, const Pair<D>& p) const {
    return s.position[p.j] + s.box.shift_vector(p.shift) - s.position[p.i];
  }

  // Rebuild the neighbour list if the motion since the last build could have brought a pair from
  // outside the skin into contact. Carries the contacts' references over.
  // `moved` (FIRE's steps): the caller's upper bound on every particle's distance from its
  // strained place at the build, kept up to date from its own step sizes. While that bound cannot
  // fail the test the O(N) distance check is skipped (it would decide the same: its distances are
  // below the bound); a check sets *moved to the measured maximum, a rebuild to 0.
  void ensure_list(const State<D>& s, double* moved = nullptr) {
    const int n = s.size();
    if (list_valid) {
      const Mat<D> F = s.box.edges().transpose() * H_build.transpose().inverse();
      const double strained = (F - Mat<D>::Identity()).norm() * (2.0 * max_radius + skin);
      if (moved && 2.0 * *moved + strained < 0.5 * skin) return;
      double dmax2 = 0.0;  // a maximum: the same in any order, so on threads
      const int nt = particle_threads(n);
      // Squared: one square root per check instead of one per particle (the same bits, sqrt is
      // monotonic); the check runs at every FIRE step.
#pragma omp parallel for schedule(static) reduction(max : dmax2) num_threads(nt) if (nt > 1)
      for (int i = 0; i < n; ++i) dmax2 = std::max(dmax2, (s.position[i] - F * x_build[i]).squaredNorm());
      const double dmax = std::sqrt(dmax2);
      const double bound = 2.0 * dmax + strained;
      if (moved) *moved = dmax;
      if (bound < 0.5 * skin) return;
    }
    if (moved) *moved = 0.0;
    // The references of the old list's pairs, carried over to the same (i, j, shift) in the new
    // one. Found through the new list's incidence, not a hash map of every pair: at 10^5 spheres
    // refilling that map took 0.3 s per rebuild, 80 % of the rebuild and most of compact's
    // approach (~1 M pairs, a node allocation each).
    std::vector<Carried> saved;
    for (std::size_t p = 0; p < pairs.size(); ++p)
      if (ref[p].has || ev[p].was_active) saved.push_back({pairs[p], ref[p], ev[p].was_active});
    search.find(s.box, s.position, s.radius, skin, pairs);
    x_build = s.position;
    H_build = s.box.edges();
    list_valid = true;
    ref.assign(pairs.size(), Ref{});
    ev.assign(pairs.size(), Eval{});
    build_incidence(n);
    for (const auto& c : saved) {
      const int p = pair_index(c.pair.i, c.pair.j, c.pair.shift);
      if (p < 0) continue;
      ref[p] = c.ref;
      ev[p].was_active = c.was_active;
    }
    // The matrix pattern waits for the next assemble(): FIRE's steps rebuild the list without
    // reading K, and at 10^5 spheres building it (triplets, compression, block offsets) was ~40 %
    // of compact's approach (perf).
    pattern_valid = false;
    lu_analyzed = false;
  }

  struct Carried {
    Pair<D> pair;
    Ref ref;
    bool was_active;
  };
  // The list's index of the pair (i, j, shift) in that orientation, -1 if it has none: a scan of
  // i's incidence (a few pairs), the list's own lookup since there is no map of keys.
  int pair_index(int i, int j, const IVec<D>& shift) const {
    if (i < 0 || static_cast<std::size_t>(i) + 1 >= inc_off.size()) return -1;
    for (int q = inc_off[i]; q < inc_off[i + 1]; ++q) {
      if (inc[q] & 1) continue;  // i is that pair's j
      const Pair<D>& pr = pairs[static_cast<std::size_t>(inc[q] >> 1)];
      if (pr.j == j && pr.shift == shift) return inc[q] >> 1;
    }
    return -1;
  }

  bool pattern_valid = false;  // K's pattern and block offsets match `pairs` (ensure_list resets it)

  void build_pattern(int n) {
    pattern_valid = true;
    const int nd = ndof;
    std::vector<Eigen::Triplet<double, int>> trip;
    trip.reserve(static_cast<std::size_t>(n + 2 * pairs.size()) * nd * nd);
    auto add_block = [&](int a, int b) {
      for (int r = 0; r < nd; ++r)
        for (int c = 0; c < nd; ++c) trip.emplace_back(a * nd + r, b * nd + c, 0.0);
    };
    for (int i = 0; i < n; ++i) add_block(i, i);
    for (const auto& p : pairs)
      if (p.i != p.j) {
        add_block(p.i, p.j);
        add_block(p.j, p.i);
      }
    K.resize(static_cast<long>(n) * nd, static_cast<long>(n) * nd);
    K.setFromTriplets(trip.begin(), trip.end());
    K.makeCompressed();
    // Offsets of every block's columns.
    block_off.clear();
    std::unordered_map<std::uint64_t, int> block_of;
    auto block = [&](int a, int b) -> int {
      const std::uint64_t k = (static_cast<std::uint64_t>(a) << 32) | static_cast<std::uint32_t>(b);
      auto it = block_of.find(k);
      if (it != block_of.end()) return it->second;
      const int id = static_cast<int>(block_off.size() / nd);
      for (int c = 0; c < nd; ++c) {
        const int col = b * nd + c;
        const int* rows = K.innerIndexPtr() + K.outerIndexPtr()[col];
        const int len = K.outerIndexPtr()[col + 1] - K.outerIndexPtr()[col];
        const int pos = static_cast<int>(std::lower_bound(rows, rows + len, a * nd) - rows);
        block_off.push_back(K.outerIndexPtr()[col] + pos);
      }
      block_of[k] = id;
      return id;
    };
    diag_block.resize(n);
    for (int i = 0; i < n; ++i) diag_block[i] = block(i, i);
    pair_block.resize(pairs.size());
    for (std::size_t p = 0; p < pairs.size(); ++p) {
      if (pairs[p].i == pairs[p].j) pair_block[p] = {-1, -1};
      else pair_block[p] = {block(pairs[p].i, pairs[p].j), block(pairs[p].j, pairs[p].i)};
    }
    analyzed = false;
  }

  template <class M>
  void add_to_block(int id, const M& m) {
    double* v = K.valuePtr();
    const int nd = ndof;
    for (int c = 0; c < nd; ++c) {
      double* col = v + block_off[static_cast<std::size_t>(id) * nd + c];
      for (int r = 0; r < nd; ++r) col[r] += m(r, c);
    }
  }

  // (Re)create references for the contacts stored in the state.
  // `before` (optional): the configuration the references belong to when `s` has already been
  // strained affinely (the same pairs and images); the imposed motion is then part of Delta.
  void load_refs(const State<D>& s, const State<D>* before = nullptr) {
    const State<D>& b = before ? *before : s;
    for (auto& r : ref) r = Ref{};
    for (auto& e : ev) {
      e.was_active = false;
      e.fn_prev = 0.0;
    }
    for (const auto& c : s.contacts) {
      const int p = pair_index(c.i, c.j, c.shift);
      if (p < 0) continue;
      ref[p].has = true;
      ref[p].ft = frictional ? c.tangential_force : Vec<D>::Zero();
      ref[p].l = branch(b, pairs[p]);
      ref[p].rho = rho_of(b, c.i, c.j);
      ev[p].was_active = true;
      ev[p].fn_prev = c.normal_force;
    }
  }

  // Generalised displacement matrices of a contact: Delta = Bi q_i + Bj q_j.
  template <int ND>
  void bmats(const Vec<D>& n, double Ri, double Rj, Eigen::Matrix<double, D, ND>& Bi,
             Eigen::Matrix<double, D, ND>& Bj) const {
    Bi.setZero();
    Bj.setZero();
    Bi.template leftCols<D>() = -Mat<D>::Identity();
    Bj.template leftCols<D>() = Mat<D>::Identity();
    if constexpr (ND > D) {
      const auto nc = ncross<D>(n);
      Bi.template rightCols<R>() = Ri * nc;
      Bj.template rightCols<R>() = Rj * nc;
    }
  }

  // Exact residual at the current configuration: g (generalised out-of-balance forces), V sigma,
  // the active set and its change against the last accepted configuration.
  //
  // Threads (issue 7) without thread-count dependence, and the same bits as one serial pass:
  //  - every particle's forces are added in pair order. Each thread takes a contiguous range of
  //    pairs; a particle whose pairs all lie in one thread's range is added to directly by that
  //    thread (as the serial loop does), and only the others (`shared`, a few per cent at 10^4
  //    spheres) have their pairs' forces written to `pair_g` and gathered after the loop.
  //  - the scalar sums (V sigma, mean force, energy) are taken per block of kReduceBlock pairs and
  //    added block by block, whatever the thread count. The thread ranges need not fall on block
  //    boundaries (with 2 threads and 7 blocks a 4 : 3 split cost a third of the speed-up): the
  //    pairs of a block that an earlier thread began keep their terms (`tail`), and those are added
  //    to that block's sum after the loop, in pair order.
  static constexpr std::size_t kReduceBlock = 8192;
  static constexpr long kVecBlock = 1024;  // particles per block of the particle-wise passes (Engine::relax)
  // Particle-wise passes go on threads from two blocks of particles.
  int particle_threads(int n) const { return threads > 1 && n >= 2 * kVecBlock ? threads : 1; }
  struct PairTerms {  // one active pair's terms of the scalar sums
    double fn, overlap, energy, noise2;
    Vec<D> f, l;
  };
  struct Partial {
    double sum_fn = 0.0, sum_ov = 0.0, energy = 0.0, noise2 = 0.0;
    int n_active = 0;
    Mat<D> sigmaV = Mat<D>::Zero();
    void add(const PairTerms& t, bool frictional) {
      ++n_active;
      sum_fn += t.fn;
      sum_ov += t.overlap;
      if (!frictional) {
        energy += t.energy;
        noise2 += t.noise2;
      }
      sigmaV.noalias() += t.f * t.l.transpose();
    }
  };
  struct Slice {  // one thread's pairs [lo, hi)
    std::size_t lo = 0, hi = 0;
    std::vector<PairTerms> tail;  // active pairs of the block begun before lo, in pair order
  };
  std::vector<double> pair_g;          // per pair: B_i^T f, then B_j^T f (2 ND values; shared particles' sides)
  std::vector<Partial> partials;
  std::vector<int> inc_off, inc;       // per particle: its pairs, as 2 p + side, in pair order
  std::vector<std::uint8_t> pair_active;  // ev[p].active, packed (the gather reads it per particle)
  std::vector<Slice> slices;
  std::vector<std::uint8_t> owned;     // per particle: all its pairs lie in one slice
  std::vector<int> shared;             // the others
  int sliced_for = 0;                  // thread count the slices were cut for (0: none)
  // Where the slices are cut, as fractions of the pair list (threads + 1 values from 0 to 1), moved
  // by the time each thread spends on its pairs (rebalance_slices). At 10^4 spheres on 2 threads,
  // in the host's windows where a cache line takes 300-460 ns between the two vCPUs, the second
  // half of the pair list took 1.4x as long as the first whichever vCPU ran it (840 us against
  // 620 us per step), and the first thread waited that difference at every step. The fastest
  // fixed cut there was 0.54-0.56 of the pairs (940 us per step against 1 044 us at 0.5); the
  // timed cut settles at 0.53-0.54 (950 us). In the fast windows every cut from 0.47 to 0.53 is
  // as fast (655-690 us). Why the halves differ was not measured (session 29). The cuts do not
  // change the bits: each particle sums its pairs in pair order, and the blocks' sums go in block
  // order, wherever the cuts fall (test_threads.cpp).
  std::vector<double> cut_at;
  std::vector<double> slice_seconds;  // per thread: time in its pairs since the last rebalance
  int timed_evaluations = 0;
  bool cuts_pinned = false;  // GRANULAR_SLICE_CUT (cut_slices)
  static constexpr int kBalanceEvery = 32;       // lean evaluations between two rebalances
  static constexpr double kBalanceSlack = 0.03;  // the slowest thread's excess over the mean it tolerates
  int threads = 1;
  // The contacts' tangent stiffness (ContactResponse::k) is only needed to assemble K; FIRE steps
  // (Engine::relax) switch it off (a tenth of their time, measured with perf on 3000 spheres).
  bool need_stiffness = true;
  bool stale = false;  // the last evaluate() was a lean FIRE step (evaluate() says what it keeps)
  // Frictionless FIRE steps write no per-pair record at all (Engine::relax sets it and settles the
  // last step's records with one lean evaluation when it stops): nothing reads them between steps.
  bool bare_fire_steps = false;

  void build_incidence(int n) {
    inc_off.assign(static_cast<std::size_t>(n) + 1, 0);
    for (const auto& pr : pairs) ++inc_off[pr.i + 1], ++inc_off[pr.j + 1];
    for (int i = 0; i < n; ++i) inc_off[i + 1] += inc_off[i];
    inc.resize(2 * pairs.size());
    std::vector<int> fill(inc_off.begin(), inc_off.end() - 1);
    for (std::size_t p = 0; p < pairs.size(); ++p) {
      inc[fill[pairs[p].i]++] = static_cast<int>(2 * p);
      inc[fill[pairs[p].j]++] = static_cast<int>(2 * p + 1);
    }
    sliced_for = 0;
  }
  // Cut the pairs into `nt` ranges at cut_at (equal ranges to begin with) and find the particles
  // each range owns. The incidence lists are in pair order, so a particle's first and last pairs
  // say which ranges it touches.
  void cut_slices(int n, int nt) {
    const std::size_t np = pairs.size();
    if (cut_at.size() != static_cast<std::size_t>(nt) + 1) {
      cut_at.resize(static_cast<std::size_t>(nt) + 1);
      for (int t = 0; t <= nt; ++t) cut_at[t] = static_cast<double>(t) / nt;
      // GRANULAR_SLICE_CUT pins the cut of 2 threads where it says (a fraction of the pairs), for
      // the test that the cuts do not change the bits (test_threads.cpp).
      const char* pin = std::getenv("GRANULAR_SLICE_CUT");
      cuts_pinned = pin && nt == 2;
      if (cuts_pinned) cut_at[1] = std::clamp(std::atof(pin), 0.0, 1.0);
      slice_seconds.assign(static_cast<std::size_t>(nt), 0.0);
      timed_evaluations = 0;
    }
    slices.resize(static_cast<std::size_t>(nt));
    auto cut = [&](int t) {
      if (t == 0) return std::size_t{0};
      if (t == nt) return np;
      return std::min(np, static_cast<std::size_t>(std::llround(cut_at[t] * static_cast<double>(np))));
    };
    for (int t = 0; t < nt; ++t) {
      slices[t].lo = cut(t);
      slices[t].hi = std::max(slices[t].lo, cut(t + 1));
      slices[t].tail.reserve(std::min(np, kReduceBlock));
    }
    auto slice_of = [&](std::size_t p) {
      int t = 0;
      while (p >= slices[t].hi) ++t;
      return t;
    };
    owned.assign(static_cast<std::size_t>(n), 1);
    shared.clear();
    for (int i = 0; i < n; ++i) {
      if (inc_off[i] == inc_off[i + 1]) continue;  // no pairs: zeroed, never added to
      const std::size_t first = static_cast<std::size_t>(inc[inc_off[i]] >> 1);
      const std::size_t last = static_cast<std::size_t>(inc[inc_off[i + 1] - 1] >> 1);
      if (slice_of(first) != slice_of(last)) {
        owned[i] = 0;
        shared.push_back(i);
      }
    }
    sliced_for = nt;
  }
  // Move the cuts so that each thread would have taken the mean time, the cost per pair taken as
  // even within each slice, and halfway there (it is not even: the cut moves the border's pairs).
  void rebalance_slices(int nt) {
    double total = 0.0, worst = 0.0;
    for (int t = 0; t < nt; ++t) total += slice_seconds[t], worst = std::max(worst, slice_seconds[t]);
    const double mean = total / nt;
    if (!cuts_pinned && mean > 0.0 && worst > (1.0 + kBalanceSlack) * mean) {
      std::vector<double> next(cut_at);
      double before = 0.0;  // the time of the slices before t
      int t = 0;
      for (int k = 1; k < nt; ++k) {
        const double target = k * mean;
        while (t < nt - 1 && before + slice_seconds[t] < target) before += slice_seconds[t++];
        const double share = slice_seconds[t] > 0.0 ? std::clamp((target - before) / slice_seconds[t], 0.0, 1.0) : 0.5;
        const double even = cut_at[t] + share * (cut_at[t + 1] - cut_at[t]);
        next[k] = cut_at[k] + 0.5 * (even - cut_at[k]);
      }
      for (int k = 1; k < nt; ++k) next[k] = std::clamp(next[k], next[k - 1], 1.0);
      cut_at = next;
      sliced_for = 0;  // cut again at the next evaluation
    }
    std::fill(slice_seconds.begin(), slice_seconds.end(), 0.0);
    timed_evaluations = 0;
  }
  bool parallel(std::size_t work) const { return threads > 1 && work >= 2 * kReduceBlock; }

  // settle: also accept() and, with friction, restart_history() in the same pass, as a FIRE step
  // does after every evaluation (pair by pair they are independent, so the result is the same
  // bits). At 10^4 spheres the per-pair records no longer fit in cache and each of those two
  // passes cost about as much as the evaluation itself.
  template <int ND>
  void evaluate(const State<D>& s, bool settle = false) {
    const int n = s.size();
    const std::size_t np = pairs.size();
    if (inc_off.size() != static_cast<std::size_t>(n) + 1 || inc.size() != 2 * np) build_incidence(n);
    const int nt = parallel(np) ? threads : 1;
    if (sliced_for != nt) cut_slices(n, nt);
    // A FIRE step (settle, forces only) keeps of each pair only what the next step and the
    // relaxation's callers read: the active flags, the normal and tangential force and the sliding
    // flag (accept(), count_changes(), store_contacts()) and the history (settle). The branch, the
    // displacements and the rest of the response (n, k, overlap) are left stale, and assemble()
    // refuses to run until a full evaluation (relax() ends with need_stiffness back on, and every
    // caller evaluates before it assembles). Rewriting the full record (~260 bytes per pair) at
    // every step cost ~6 % of a step at 10^4 frictionless spheres (1.59 -> 1.50 ms).
    const bool lean = settle && !need_stiffness;
    stale = lean;
    // A bare step (frictionless FIRE, bare_fire_steps) computes g, the sums and pair_active from the
    // pairs and the positions alone and leaves every Eval record as it was: at 10^5 spheres the
    // records (~260 bytes, ~6 x 10^5 pairs) streamed through memory at every step, and writing none
    // made a step 11-18 % cheaper (session 28). Without friction nothing else carries from step to
    // step (no history), and relax() rewrites the records from its final positions.
    const bool bare = lean && !frictional && bare_fire_steps;
    g.resize(static_cast<long>(n) * ND);
    connected.resize(n);
    if (nt > 1) pair_g.resize(np * 2 * ND);
    pair_active.resize(np);
    const std::size_t nblocks = (np + kReduceBlock - 1) / kReduceBlock;
    partials.assign(nblocks, Partial{});
    // FIRE's steps time their slices (the same evaluation thousands of times); the others do not.
    const bool timed = nt > 1 && lean;
#pragma omp parallel num_threads(nt) if (nt > 1)
    {
      const int t = omp_get_thread_num();
      for (int i = static_cast<int>(static_cast<long>(n) * t / nt); i < static_cast<int>(static_cast<long>(n) * (t + 1) / nt); ++i) {
        g.template segment<ND>(static_cast<long>(i) * ND).setZero();
        connected[i] = 0;
      }
#pragma omp barrier
      const double started = timed ? omp_get_wtime() : 0.0;
      Slice& sl = slices[t];
      sl.tail.clear();
      for (std::size_t p = sl.lo; p < sl.hi;) {
        const std::size_t b = p / kReduceBlock;
        const std::size_t end = std::min(sl.hi, (b + 1) * kReduceBlock);
        const bool begun = p == b * kReduceBlock;  // this thread sums block b (else: its tail)
        Partial acc;
        for (; p < end; ++p) {
          const Pair<D>& pr = pairs[p];
          Eval& e = ev[p];
          const Vec<D> l = branch(s, pr);
          if (!lean) e.l = l;
          const double Ri = s.radius[pr.i], Rj = s.radius[pr.j];
          const double sum = Ri + Rj + law.eps;
          bool active = l.squaredNorm() < sum * sum;
          Rot<D> rho = Rot<D>::Zero();  // set when active
          ContactResponse<D> c;         // the response when active (else unused)
          if (active) {
            rho = rho_of(s, pr.i, pr.j);
            Vec<D> Delta = Vec<D>::Zero();
            Vec<D> ft_ref = Vec<D>::Zero();
            Rot<D> rho_ref = Rot<D>::Zero();
            // The normal as evaluate_contact takes it (l / |l|: the bits of l.normalized()), once.
            const double r = l.norm();
            const Vec<D> nn = l / r;
            // Without friction nothing reads a contact's reference (the force is the normal one
            // alone, rho is zero, and every call reloads the references from the state's
            // contacts), so the pair's Ref is not touched: at 125 000 spheres a frictionless FIRE
            // step waited on that load for about a tenth of this loop's time (perf, session 25).
            if (frictional) {
              Ref& rf = ref[p];
              if (!rf.has) {  // a contact born in this increment: its reference is where it was found
                rf.has = true;
                rf.ft.setZero();
                rf.l = l;
                rf.rho = rho;
              }
              Delta = (l - rf.l) - rot_cross<D>(rho - rf.rho, nn);
              ft_ref = rf.ft;
              rho_ref = rf.rho;
            }
            c = evaluate_contact_along<D>(law, mu, kt_ratio, r, nn, Ri, Rj, ft_ref, Delta, need_stiffness);
            if (!bare) {
              if (lean) {  // what accept(), count_changes() and store_contacts() read
                e.c.fn = c.fn;
                e.c.ft = c.ft;
                e.c.sliding = c.sliding;
              } else {
                e.Delta = Delta;
                e.drho = rho - rho_ref;
                e.c = c;
              }
              e.c_default = false;
            }
            if (c.fn <= 0.0) active = false;
          } else if (!bare && !e.c_default) {
            // Most candidate pairs are separated, and a FIRE step is memory-bound at 10^4 spheres:
            // rewriting their 200-byte response every step cost as much as evaluating it.
            e.c = ContactResponse<D>{};
            e.c_default = true;
          }
          if (!bare) e.active = active;
          pair_active[p] = active;
          if (settle && !bare) {
            e.was_active = active;
            e.fn_prev = active ? c.fn : 0.0;
            if (frictional) {
              Ref& rf = ref[p];
              if (active) {
                rf.has = true;
                rf.ft = c.ft;
                rf.l = l;
                rf.rho = rho;
              } else if (rf.has) {  // (a Ref without history is all zeros already)
                rf = Ref{};
              }
            }
          }
          if (!active) continue;  // the gather skips it (pair_active), as the direct sums do
          const Vec<D> f = c.force();
          const PairTerms terms{c.fn, c.overlap, frictional ? 0.0 : law.energy(c.overlap),
                                frictional ? 0.0 : c.fn * c.fn * l.squaredNorm(), f, l};
          if (begun) acc.add(terms, frictional);
          else sl.tail.push_back(terms);
          // B_i^T f and B_j^T f (bmats) written out: (-f, R_i t) and (f, R_j t) with t = (n x)^T f = f x n,
          // the contact's moment arm per unit radius (the dense D x ND products were a fifth of a FIRE
          // step, most of it multiplications by the zeros of B). Each goes into g in its force and its
          // torque part: a 6-vector assembled on the stack from two 3-vectors was read back in 16-byte
          // halves straddling both writes, which the CPU cannot forward from its store buffer (perf,
          // session 27; g + (-f) is g - f, the same bits).
          Rot<D> tq;  // (set and read only with rotations)
          if constexpr (ND > D) tq = cross_rot<D>(f, c.n);
          double* gp = nt > 1 ? pair_g.data() + p * 2 * ND : nullptr;
          if (owned[pr.i]) {
            auto gs = g.template segment<ND>(static_cast<long>(pr.i) * ND);
            gs.template head<D>() -= f;
            if constexpr (ND > D) gs.template tail<R>() += Ri * tq;
            connected[pr.i] = 1;
          } else {
            Eigen::Map<Eigen::Matrix<double, ND, 1>> mi(gp);
            mi.template head<D>() = -f;
            if constexpr (ND > D) mi.template tail<R>() = Ri * tq;
          }
          if (owned[pr.j]) {
            auto gs = g.template segment<ND>(static_cast<long>(pr.j) * ND);
            gs.template head<D>() += f;
            if constexpr (ND > D) gs.template tail<R>() += Rj * tq;
            connected[pr.j] = 1;
          } else {
            Eigen::Map<Eigen::Matrix<double, ND, 1>> mj(gp + ND);
            mj.template head<D>() = f;
            if constexpr (ND > D) mj.template tail<R>() = Rj * tq;
          }
        }
        if (begun) partials[b] = acc;
      }
      if (timed) slice_seconds[t] += omp_get_wtime() - started;
      if (nt > 1) {
#pragma omp barrier
#pragma omp for schedule(static)
        for (std::size_t k = 0; k < shared.size(); ++k) {
          const int i = shared[k];
          Eigen::Matrix<double, ND, 1> gi = Eigen::Matrix<double, ND, 1>::Zero();
          std::uint8_t any = 0;
          for (int q = inc_off[i]; q < inc_off[i + 1]; ++q) {
            const int code = inc[q];
            if (!pair_active[code >> 1]) continue;  // its pair_g is stale: it adds nothing
            any = 1;
            gi += Eigen::Map<const Eigen::Matrix<double, ND, 1>>(pair_g.data() + static_cast<std::size_t>(code >> 1) * 2 * ND +
                                                                 (code & 1) * ND);
          }
          g.template segment<ND>(static_cast<long>(i) * ND) = gi;
          connected[i] = any;
        }
      }
    }
    if (timed && ++timed_evaluations >= kBalanceEvery) rebalance_slices(nt);
    // The blocks begun by an earlier thread, finished in pair order.
    for (int t = 1; t < nt; ++t) {
      const Slice& sl = slices[t];
      if (sl.lo % kReduceBlock == 0) continue;
      Partial& acc = partials[sl.lo / kReduceBlock];
      for (const PairTerms& terms : sl.tail) acc.add(terms, frictional);
    }
    sigmaV.setZero();
    double sum_fn = 0.0, sum_ov = 0.0, noise2 = 0.0;
    energy = 0.0;
    n_active = 0;
    changes = 0;
    for (const Partial& a : partials) {
      sum_fn += a.sum_fn;
      sum_ov += a.sum_ov;
      energy += a.energy;
      noise2 += a.noise2;
      n_active += a.n_active;
      sigmaV += a.sigmaV;
    }
    energy_noise = std::sqrt(noise2);
    mean_fn = n_active ? sum_fn / n_active : 0.0;
    mean_overlap = n_active ? sum_ov / n_active : 0.0;
  }
  int n_connected() const {
    int c = 0;
    for (auto v : connected) c += v;
    return c;
  }

  // Contacts made or broken since the last accepted configuration. A contact whose force stays
  // below `threshold` on both sides does not count: it cannot change any balance beyond the
  // tolerance, and counting it would let round-off flip the set forever at zero overlap.
  int count_changes(double threshold) const {
    int c = 0;
    for (const auto& e : ev)
      if (e.active != e.was_active && std::max(e.c.fn, e.fn_prev) > threshold) ++c;
    return c;
  }
  void accept() {
    for (auto& e : ev) {
      e.was_active = e.active;
      e.fn_prev = e.active ? e.c.fn : 0.0;
    }
  }
  // Tangential history restarted from the current configuration (after each Newton iteration):
  // the friction law then integrates along the iteration path, so a sliding contact whose contact
  // points move back unloads elastically at once (a total-increment return map would first have
  // to undo all the slip accumulated by earlier iterations, where the Newton matrix is wrong).
  void restart_history(const State<D>& s) {
    if (stale) throw std::logic_error("engine: history restarted after a lean FIRE evaluation");
    for (std::size_t p = 0; p < pairs.size(); ++p) {
      const Eval& e = ev[p];
      Ref& rf = ref[p];
      if (!e.active) {
        rf = Ref{};
        continue;
      }
      rf.has = true;
      rf.ft = e.c.ft;
      rf.l = e.l;
      rf.rho = rho_of(s, pairs[p].i, pairs[p].j);
    }
  }

  // Active-set guess for sliding contacts. The consistent tangent gives a sliding contact no
  // stiffness along its sliding direction, which is right only if the step keeps it sliding
  // (loading). A step that moves its contact points back (t . dDelta > 0: the trial force shrinks)
  // unloads it elastically, so that contact is re-assembled with its sticking stiffness and the
  // step solved again. Without this, a particle whose contacts all slide has a zero-stiffness
  // rotation and Newton throws it arbitrarily far along it.
  std::vector<std::uint8_t> stick;
  // Relative motion of pair p's contact points under the solved step (fluctuations dq, controlled
  // strains de, with the mean spin of each strain mode when rotations are unknowns).
  template <int ND>
  Vec<D> step_motion(const State<D>& s, const StrainControl<D>& ctl, std::size_t p, const Eigen::VectorXd& dq,
                     const Eigen::VectorXd& de) const {
    const Eval& e = ev[p];
    const Pair<D>& pr = pairs[p];
    const double Ri = s.radius[pr.i], Rj = s.radius[pr.j];
    Eigen::Matrix<double, D, ND> Bi, Bj;
    bmats<ND>(e.c.n, Ri, Rj, Bi, Bj);
    Vec<D> d = Bi * dq.template segment<ND>(static_cast<long>(pr.i) * ND) +
               Bj * dq.template segment<ND>(static_cast<long>(pr.j) * ND);
    for (int c = 0; c < static_cast<int>(ctl.controlled.size()); ++c) {
      Vec<D> a = ctl.controlled[c].mode * e.l;
      if constexpr (ND > D) a += (Ri + Rj) * (ncross<D>(e.c.n) * spin_of<D>(ctl.controlled[c].mode));
      d += de[c] * a;
    }
    return d;
  }
  template <int ND>
  int flag_unloading(const State<D>& s, const StrainControl<D>& ctl, const Eigen::VectorXd& dq,
                     const Eigen::VectorXd& de) {
    stick.resize(pairs.size(), 0);
    int flagged = 0;
    for (std::size_t p = 0; p < pairs.size(); ++p) {
      const Eval& e = ev[p];
      if (!e.active || !e.c.sliding || stick[p]) continue;
      const Vec<D> d = step_motion<ND>(s, ctl, p, dq, de);
      const double ftn = e.c.ft.norm();
      if (ftn > 0.0 && e.c.ft.dot(d) > 0.0) {
        stick[p] = 1;
        ++flagged;
      }
    }
    return flagged;
  }

  // Frictionless contacts in the smoothed-touch zone that the step releases. There the force is
  // c (delta + eps)^2 and a contact whose equilibrium is at zero force (every contact of a
  // rattler, a contact about to open) is a double root: Newton with the tangent 2 c (delta + eps)
  // only halves delta + eps per iteration, the force drops by 4 per iteration, and so does the
  // residual (measured: the last 3-5 iterations of every increment of the 48-sphere shear went
  // 1e-6, 2.5e-7, 6e-8, 1.5e-8, 3.7e-9). If the solved step brings such a contact's linearised
  // force below 5 % of its force, it is re-assembled with the secant stiffness c (delta + eps)
  // (half the tangent), which lands a zero-force target in one step, and the step solved again.
  // Option `touch_release` (deform turns it on; off by default: the compaction then leaves rattler
  // contacts exactly at the edge of the smoothed zone, and the linear-response tests of
  // test_mechanics_physics, which assume no contact opens under a 1e-7 strain, fail on the fixture
  // that the compaction builds with 2 OpenBLAS threads).
  template <int ND>
  int flag_touch_release(const State<D>& s, const StrainControl<D>& ctl, const Eigen::VectorXd& dq,
                         const Eigen::VectorXd& de) {
    stick.assign(pairs.size(), 0);
    int flagged = 0;
    for (std::size_t p = 0; p < pairs.size(); ++p) {
      const Eval& e = ev[p];
      if (!e.active || !(e.c.overlap < law.eps) || !(e.c.kn > 0.0)) continue;
      const Vec<D> d = step_motion<ND>(s, ctl, p, dq, de);
      const double f_lin = e.c.fn - e.c.kn * e.c.n.dot(d);  // overlap shrinks by n . d
      if (f_lin < 0.05 * e.c.fn) {
        stick[p] = 1;
        ++flagged;
      }
    }
    return flagged;
  }

  // Rattlers of the current active set (recursive rule of `classify`): the geometric stiffness is
  // left out of their contacts, where it is destabilising (a particle pushed by fewer than D+1
  // contacts sits at a maximum of the energy sideways) and would make K indefinite.
  std::vector<std::uint8_t> rattler;
  std::vector<int> rcount;
  void mark_rattlers(int n) {
    const int need = frictional ? 2 : D + 1;
    rattler.assign(n, 0);
    rcount.assign(n, 0);
    for (std::size_t p = 0; p < pairs.size(); ++p)
      if (ev[p].active) {
        ++rcount[pairs[p].i];
        ++rcount[pairs[p].j];
      }
    bool again = true;
    while (again) {
      again = false;
      for (int i = 0; i < n; ++i)
        if (!rattler[i] && rcount[i] < need) {
          rattler[i] = 1;
          again = true;
        }
      if (!again) break;
      std::fill(rcount.begin(), rcount.end(), 0);
      for (std::size_t p = 0; p < pairs.size(); ++p)
        if (ev[p].active && !rattler[pairs[p].i] && !rattler[pairs[p].j]) {
          ++rcount[pairs[p].i];
          ++rcount[pairs[p].j];
        }
    }
  }

  // Geometric (initial-stress) part of a contact's Newton matrix: how its generalised forces change
  // when the relative translation dl = du_j - du_i turns the contact (the normal force, the
  // tangent plane the tangential force is kept in, the lever arms of the torques, and the
  // rotation term of Delta): dg_i = Ci dl, dg_j = Cj dl, and the force on j changes by Gf dl.
  // Derived in docs/engine.md ("Geometric stiffness"); checked against finite differences of the
  // residual (tests/mechanics_physics/test_stiffness.cpp). Non-symmetric when f_t != 0.
  template <int ND>
  void geometric_blocks(const Eval& e, double Ri, double Rj, bool sticky,
                        const Eigen::Matrix<double, D, ND>& Bi, const Eigen::Matrix<double, D, ND>& Bj, Mat<D>& Gf,
                        Eigen::Matrix<double, ND, D>& Ci, Eigen::Matrix<double, ND, D>& Cj) const {
    const Vec<D>& n = e.c.n;
    const Mat<D> Pr = (Mat<D>::Identity() - n * n.transpose()) / e.l.norm();  // dn = Pr dl
    Gf = e.c.fn * Pr;
    if constexpr (ND > D) {
      // f_t stays in the turning tangent plane: its normal component -n (f_t . dn).
      Gf -= n * (e.c.ft.transpose() * Pr);
      // -k_t P(n) Delta turns with P: k_t (n . Delta) dn, through the return map when sliding.
      Mat<D> M = Mat<D>::Identity();
      if (e.c.sliding && !sticky) {
        const Vec<D> t = e.c.ft.normalized();
        M = e.c.ratio * (Mat<D>::Identity() - t * t.transpose());
      }
      Gf += (e.c.kt * n.dot(e.Delta)) * M * Pr;
      // Delta's rotation term (rho - rho_ref) x n turns with n; only the tangential spring sees
      // Delta (the normal force is a function of the overlap alone).
      Mat<D> X;
      for (int a = 0; a < D; ++a) X.col(a) = rot_cross<D>(e.drho, Vec<D>::Unit(a));
      Gf += e.c.kt * M * (Mat<D>::Identity() - n * n.transpose()) * X * Pr;
    }
    Ci = Bi.transpose() * Gf;
    Cj = Bj.transpose() * Gf;
    if constexpr (ND > D) {
      // Lever arms: the torque R (f x n) turns with n, R f x dn = -R ncross(f)^T dn.
      const Eigen::Matrix<double, R, D> Tq = -ncross<D>(e.c.force()).transpose() * Pr;
      Ci.template bottomRows<R>() += Ri * Tq;
      Cj.template bottomRows<R>() += Rj * Tq;
    }
  }

  // Stiffness values on the fixed pattern, plus the strain couplings of the controlled modes.
  // With `diagonal`, only K's diagonal, into *diagonal (the same sums in the same order: the same
  // bits as K.coeff(d, d)), with no pattern: FIRE's masses (relax) need no more, and building the
  // pattern for them was most of a short relaxation's cost at 10^5 spheres.
  template <int ND>
  void assemble(const State<D>& s, const StrainControl<D>& ctl, Eigen::MatrixXd& Kee, double shift_rel,
                double& shift_abs, bool geometric, bool elastic_sliding = false, Eigen::VectorXd* diagonal = nullptr) {
    if (stale) throw std::logic_error("engine: K assembled after a lean FIRE evaluation (evaluate() first)");
    const int n = s.size();
    const int m = static_cast<int>(ctl.controlled.size());
    if (diagonal) {
      diagonal->setZero(static_cast<long>(n) * ND);
    } else {
      if (!pattern_valid) build_pattern(n);
      std::fill(K.valuePtr(), K.valuePtr() + K.nonZeros(), 0.0);
    }
    auto add_diagonal = [&](int i, const Eigen::Matrix<double, ND, ND>& blk) {
      for (int c = 0; c < ND; ++c) (*diagonal)[static_cast<long>(i) * ND + c] += blk(c, c);
    };
    nonsymmetric = false;
    Kxe.setZero(static_cast<long>(n) * ND, m);
    Kex.setZero(static_cast<long>(n) * ND, m);
    Kee.setZero(m, m);
    if (geometric) mark_rattlers(n);
    Eigen::Matrix<double, D, ND> Bi, Bj;
    std::vector<Vec<D>> a(m), kSl(m);
    std::vector<Rot<D>> spins(m);
    for (int k = 0; k < m; ++k) spins[k] = spin_of<D>(ctl.controlled[k].mode);
    for (std::size_t p = 0; p < pairs.size(); ++p) {
      const Eval& e = ev[p];
      if (!e.active) continue;
      const Pair<D>& pr = pairs[p];
      const double Ri = s.radius[pr.i], Rj = s.radius[pr.j];
      bmats<ND>(e.c.n, Ri, Rj, Bi, Bj);
      // elastic_sliding: sliding contacts enter with their sticking stiffness (stiffer than the
      // consistent tangent, so the step is conservative; see Engine::run).
      const bool sticky = e.c.sliding && (elastic_sliding || (p < stick.size() && stick[p]));
      // A smoothed-touch contact the step releases (flag_touch_release): its secant stiffness.
      const bool release = !frictional && p < stick.size() && stick[p];
      const Mat<D> k = sticky
                           ? (e.c.kn * e.c.n * e.c.n.transpose() + e.c.kt * (Mat<D>::Identity() - e.c.n * e.c.n.transpose())).eval()
                           : release ? (0.5 * e.c.k).eval() : e.c.k;
      const Eigen::Matrix<double, ND, D> BiTk = Bi.transpose() * k, BjTk = Bj.transpose() * k;
      // Geometric (initial-stress) part: left out on rattlers, where it is destabilising, and for
      // a particle's contact with its own image (its l does not change with its own motion).
      const bool geo_c = geometric && pr.i != pr.j && !rattler[pr.i] && !rattler[pr.j];
      Eigen::Matrix<double, ND, D> Ci = Eigen::Matrix<double, ND, D>::Zero(), Cj = Ci;
      Mat<D> Gf = Mat<D>::Zero();
      if (geo_c) geometric_blocks<ND>(e, Ri, Rj, sticky, Bi, Bj, Gf, Ci, Cj);
      if (pr.i == pr.j) {
        const Eigen::Matrix<double, D, ND> B = Bi + Bj;
        const Eigen::Matrix<double, ND, ND> kii = B.transpose() * k * B;
        if (diagonal) add_diagonal(pr.i, kii);
        else add_to_block(diag_block[pr.i], kii);
      } else if (diagonal) {
        Eigen::Matrix<double, ND, ND> kii = BiTk * Bi, kjj = BjTk * Bj;
        if (geo_c) {
          kii.template leftCols<D>() += Ci;
          kjj.template leftCols<D>() -= Cj;
        }
        add_diagonal(pr.i, kii);
        add_diagonal(pr.j, kjj);
      } else {
        Eigen::Matrix<double, ND, ND> kii = BiTk * Bi, kjj = BjTk * Bj, kij = BiTk * Bj, kji = BjTk * Bi;
        if (geo_c) {
          kii.template leftCols<D>() += Ci;
          kij.template leftCols<D>() -= Ci;
          kjj.template leftCols<D>() -= Cj;
          kji.template leftCols<D>() += Cj;
        }
        add_to_block(diag_block[pr.i], kii);
        add_to_block(diag_block[pr.j], kjj);
        add_to_block(pair_block[p][0], kij);
        const double scale = kij.cwiseAbs().maxCoeff() + kii.cwiseAbs().maxCoeff();
        if ((kji - kij.transpose()).cwiseAbs().maxCoeff() > 1e-14 * scale) {
          add_to_block(pair_block[p][1], kji);
          nonsymmetric = true;
        } else {
          add_to_block(pair_block[p][1], kij.transpose().eval());
        }
      }
      for (int c = 0; c < m; ++c) {
        const auto& st = ctl.controlled[c];
        a[c] = st.mode * e.l;
        if constexpr (ND > D) a[c] += (Ri + Rj) * (ncross<D>(e.c.n) * spins[c]);
        kSl[c] = k.transpose() * (st.weight * e.l);  // d(sigma V : S)/dDelta = -k^T S l
      }
      for (int c = 0; c < m; ++c) {
        const Vec<D> ka = k * a[c];
        Kxe.col(c).template segment<ND>(static_cast<long>(pr.i) * ND) += Bi.transpose() * ka;
        Kxe.col(c).template segment<ND>(static_cast<long>(pr.j) * ND) += Bj.transpose() * ka;
        Kex.col(c).template segment<ND>(static_cast<long>(pr.i) * ND) += Bi.transpose() * kSl[c];
        Kex.col(c).template segment<ND>(static_cast<long>(pr.j) * ND) += Bj.transpose() * kSl[c];
        for (int r = 0; r < m; ++r) Kee(r, c) += (ctl.controlled[r].weight * e.l).dot(ka);
      }
      if (geo_c) {
        // The strain turns the contact too (dl = mode l), and sigma V = sum f l^T changes with l
        // itself, not only with f.
        const Vec<D> f = e.c.force();
        for (int c = 0; c < m; ++c) {
          const auto& st = ctl.controlled[c];
          const Vec<D> dl = st.mode * e.l;
          Kxe.col(c).template segment<ND>(static_cast<long>(pr.i) * ND) -= Ci * dl;
          Kxe.col(c).template segment<ND>(static_cast<long>(pr.j) * ND) -= Cj * dl;
          const Vec<D> Sl = st.weight * e.l;
          const Vec<D> h = Gf.transpose() * Sl + st.weight.transpose() * f;  // d(f . S l)/d(dl)
          Kex.col(c).template segment<D>(static_cast<long>(pr.i) * ND) += h;
          Kex.col(c).template segment<D>(static_cast<long>(pr.j) * ND) -= h;
          for (int r = 0; r < m; ++r) {
            const Vec<D> Srl = ctl.controlled[r].weight * e.l;
            Kee(r, c) -= Srl.dot(Gf * dl) + f.dot(ctl.controlled[r].weight * dl);
          }
        }
      }
    }
    // The target's own work term: V t changes with the volume the mode makes.
    if (geometric)
      for (int c = 0; c < m; ++c)
        for (int r = 0; r < m; ++r)
          Kee(r, c) += ctl.controlled[r].target * s.box.volume() * ctl.controlled[c].mode.trace();
    if (diagonal) {  // no shift: the caller floors its masses itself
      shift_abs = 0.0;
      return;
    }
    // Diagonal shift for floppy modes (rattlers, clusters, the rigid translations).
    double dsum = 0.0;
    int dcount = 0;
    for (int i = 0; i < n * ND; ++i) {
      const double d = K.coeff(i, i);
      if (d > 0.0) {
        dsum += d;
        ++dcount;
      }
    }
    const double dmean = dcount ? dsum / dcount : 1.0;
    shift_abs = shift_rel * dmean;
    for (int i = 0; i < n; ++i) {
      double* v = K.valuePtr();
      for (int c = 0; c < ND; ++c) v[block_off[static_cast<std::size_t>(diag_block[i]) * ND + c] + c] += shift_abs;
    }
  }
};

template <int D>
Workspace<D>::Workspace() : impl(std::make_unique<Impl>()) {}

template <int D>
PredictorMemory<D> Workspace<D>::predictor_memory() const {
  PredictorMemory<D> m;
  if (!impl->motion_valid) return m;
  m.imposed = impl->motion_imposed;
  m.u = impl->motion_u;
  m.rot = impl->motion_rot;
  return m;
}

template <int D>
void Workspace<D>::set_predictor_memory(const PredictorMemory<D>& m, const State<D>& ended_at) {
  Impl& w = *impl;
  w.motion_valid = !m.u.empty() && static_cast<int>(m.u.size()) == ended_at.size();
  if (!w.motion_valid) return;
  w.motion_imposed = m.imposed;
  w.motion_u = m.u;
  w.motion_rot = m.rot;
  // What advance compares with the state to know it continues from where the increment ended.
  // (A fresh workspace has no list, so configure() does not read these for anything else.)
  w.x_last = ended_at.position;
  w.H_last = ended_at.box.edges();
}
template <int D>
Workspace<D>::~Workspace() = default;
template <int D>
Workspace<D>::Workspace(Workspace&&) noexcept = default;
template <int D>
Workspace<D>& Workspace<D>::operator=(Workspace&&) noexcept = default;

template class Workspace<2>;
template class Workspace<3>;

// ---------------------------------------------------------------------------------------------
namespace {

// Per-sub-step outcome.
struct SubResult {
  bool converged = false;
  int iterations = 0;
  long long relaxation_steps = 0;  // FIRE steps of the relaxation fallback
  double residual = 0.0;
  double stress_error = 0.0;
  double force_scale = 0.0;
  std::string message;
};

template <int D>
struct Engine {
  using Impl = typename Workspace<D>::Impl;
  Impl& w;
  State<D>& s;
  const MechanicsOptions& o;
  const StrainControl<D>& ctl;  // controlled modes (imposed part applied by the caller)

  int m() const { return static_cast<int>(ctl.controlled.size()); }

  // The mean contact force, floored by f_ref when a reference pressure is set (unjammed states at a
  // pressure target) and by an absolute 1e-8 k_n R otherwise (a cluster relaxing to zero force must
  // still converge).
  double force_scale() const {
    double fs = w.mean_fn;
    fs = std::max(fs, o.reference_pressure > 0.0 ? w.f_ref : 1e-8 * w.mean_radius);
    return fs;
  }
  // Max particle residual (force, torque / R) relative to the force scale.
  template <int ND>
  double residual_norm(double fs) const {
    return particle_max<ND>(w.g, 0, s.size(), true) / fs;
  }
  // Largest per-particle norm of x over particles [i0, i1): the translational part and, with
  // `torques`, the rotational part / R (the residual's scaling).
  template <int ND>
  double particle_max(const Eigen::VectorXd& x, long i0, long i1, bool torques) const {
    double r = 0.0;
    for (long i = i0; i < i1; ++i) {
      r = std::max(r, x.template segment<D>(i * ND).norm());
      if constexpr (ND > D)
        if (torques) r = std::max(r, x.template segment<ND - D>(i * ND + D).norm() / s.radius[i]);
    }
    return r;
  }
  Eigen::VectorXd stress_residual() const {  // g_e = V (sigma:S - t)
    Eigen::VectorXd ge(m());
    const double V = s.box.volume();
    for (int k = 0; k < m(); ++k)
      ge[k] = (w.sigmaV.cwiseProduct(ctl.controlled[k].weight)).sum() - V * ctl.controlled[k].target;
    return ge;
  }
  double stress_error(const Eigen::VectorXd& ge) const {
    if (m() == 0) return 0.0;
    const double V = s.box.volume();
    const double p = w.sigmaV.trace() / (D * V);
    double err = 0.0;
    for (int k = 0; k < m(); ++k) {
      const double scale = std::max({std::abs(ctl.controlled[k].target), std::abs(p), o.reference_pressure, 1e-300});
      err = std::max(err, std::abs(ge[k]) / (V * scale));
    }
    return err;
  }
  // Frictionless scenes whose controlled modes have weight = c mode (c > 0) and a volume change
  // derive from a potential, Pi = U + P_eff V with P_eff = t_k / (c_k tr(mode_k)) (the enthalpy U + P V for
  // isotropic pressure; it exists when all t_k / (c_k tr(mode_k)) are equal). The Newton direction with the positive semi-definite K is a descent
  // direction for it, so the line search on Pi cannot be fooled into an unstable equilibrium the
  // way a residual-norm search can near jamming.
  bool potential = false;
  std::vector<double> work_coef{};
  void setup_potential() {
    potential = !w.frictional;
    work_coef.assign(m(), 0.0);
    for (int k = 0; k < m() && potential; ++k) {
      const auto& st = ctl.controlled[k];
      const double tr = st.mode.trace();
      const double nm = st.mode.squaredNorm();
      // A volume-preserving mode held at zero stress (the free shears of a hydrostatic state) does
      // no work: it needs no term in Pi.
      if (!(std::abs(tr) > 1e-12) && st.target == 0.0 && nm > 0.0) {
        work_coef[k] = std::numeric_limits<double>::quiet_NaN();
        continue;
      }
      if (!(std::abs(tr) > 1e-12) || nm == 0.0) {
        potential = false;
        break;
      }
      const double c = (st.weight.cwiseProduct(st.mode)).sum() / nm;
      if (!(c > 0.0) || (st.weight - c * st.mode).norm() > 1e-12 * st.weight.norm()) {
        potential = false;
        break;
      }
      work_coef[k] = st.target / (c * tr);
    }
    // One work term P_eff V must give every mode its target: all t_k / (c_k tr B_k) equal.
    p_eff = 0.0;
    bool first = true;
    for (int k = 0; k < m() && potential; ++k) {
      if (std::isnan(work_coef[k])) continue;
      if (first) p_eff = work_coef[k], first = false;
      else if (std::abs(work_coef[k] - p_eff) > 1e-12 * (std::abs(p_eff) + 1e-300)) potential = false;
    }
  }
  double p_eff = 0.0;
  // Enthalpy relative to the line search's base cell: U + P_eff (V - V_base), with V - V_base =
  // V_base (det(I + dE) - 1) evaluated without cancellation (dE the trial's controlled strain).
  // Evaluating P_eff V itself loses eps_mach P V ~ 1e-18 (48 spheres at P = 4e-5), as much as the
  // enthalpy changes of the last Newton steps.
  Mat<D> trial_dE = Mat<D>::Zero();
  static double det_minus_one(const Mat<D>& A) {
    if constexpr (D == 2) return A.trace() + A.determinant();
    else return A.trace() + 0.5 * (A.trace() * A.trace() - (A * A).trace()) + A.determinant();
  }
  double enthalpy() const { return w.energy + p_eff * std::abs(w.base_H.determinant()) * det_minus_one(trial_dE); }

  // Line-search merit: squared out-of-balance forces plus the squared stress residuals V(sigma:S-t)
  // turned into forces by the particle diameter.
  template <int ND>
  double merit(const Eigen::VectorXd& ge, double fs) const {
    (void)fs;
    double mm = w.g.squaredNorm();
    const double L = 2.0 * w.mean_radius;
    for (int k = 0; k < m(); ++k) mm += (ge[k] / L) * (ge[k] / L);
    return mm;
  }

  // dPi/dalpha at alpha = 0 along the step (dq, de): -g . dq + sum_k (P_eff V tr B_k - V sigma : B_k) de_k
  // (g is the out-of-balance generalised force, -dU/dq; a free shear held at zero has tr B_k = 0).
  int reversed = 0;
  template <int ND>
  double descent_slope(const Eigen::VectorXd& dq, const Eigen::VectorXd& de) const {
    double d = -w.g.dot(dq);
    const double V = s.box.volume();
    for (int k = 0; k < m(); ++k) {
      const Mat<D>& B = ctl.controlled[k].mode;
      d += (p_eff * V * B.trace() - (w.sigmaV.cwiseProduct(B)).sum()) * de[k];
    }
    return d;
  }

  // Move from the saved base by alpha times the step (fluctuations dq, strain de).
  template <int ND>
  void apply(double alpha, const Eigen::VectorXd& dq, const Eigen::VectorXd& de) {
    Mat<D> dE = Mat<D>::Zero();
    for (int k = 0; k < m(); ++k) dE += alpha * de[k] * ctl.controlled[k].mode;
    trial_dE = dE;
    s.box.set_edges(w.base_H * (Mat<D>::Identity() + dE).transpose());
    const int n = s.size();
    const Rot<D> spin = spin_of<D>(dE);
    for (int i = 0; i < n; ++i) {
      s.position[i] = w.base_x[i] + dE * w.base_x[i] + alpha * dq.template segment<D>(static_cast<long>(i) * ND);
      if constexpr (ND > D)
        s.rotation[i] = w.base_rot[i] + spin + alpha * dq.template segment<ND - D>(static_cast<long>(i) * ND + D);
    }
  }

  // FIRE's masses, adapted at its resets (the power g . v turned negative): the particles that each
  // carry more than `share` of the negative power (and kHeavyOverAverage times the average) get
  // kHeavyFactor heavier, up to kHeavyCap times their starting mass. A reset zeroes the
  // velocities, so nothing else changes. With the stiffness diagonal as masses, a sphere with no
  // or weak contacts when the relaxation starts is massed at the floor, and once it touches a
  // neighbour it is unstable at dt_max (omega^2 = k / m ~ 100 against (2 / dt)^2 = 16, Session
  // 14): its overshoot resets FIRE for the whole packing, again and again, and halves dt each time.
  // A heavier floor for everyone cured that but stalled one 48-sphere test; this makes heavier
  // only the spheres that overshoot. Returns how many.
  // In a small packing 5 % is no more than a sphere's fair share, so the share must also be
  // kHeavyOverAverage times the average (48 spheres, DeformPhysics.FireCycleFixesMeetTheToleranceInFewerSteps's run:
  // 13 458 FIRE steps with fixed masses, 19 360 at a share of 0.05, 30 125 at 0.1, 14 841 at 0.2).
  static constexpr double kHeavyOverAverage = 10.0;
  static constexpr double kHeavyFactor = 4.0;
  static constexpr double kHeavyCap = 64.0;
  template <int ND>
  long make_heavier(const Eigen::VectorXd& v, double share, Eigen::VectorXd& mass, const Eigen::VectorXd& mass0) const {
    const int n = s.size();
    auto power = [&](int i) {
      return w.g.template segment<ND>(static_cast<long>(i) * ND).dot(v.template segment<ND>(static_cast<long>(i) * ND));
    };
    double negative = 0.0;
    for (int i = 0; i < n; ++i) negative += std::min(power(i), 0.0);
    const double over = std::max(share, kHeavyOverAverage / n) * negative;
    long made = 0;
    for (int i = 0; i < n; ++i) {
      if (!(power(i) < over)) continue;
      for (long d = static_cast<long>(i) * ND; d < static_cast<long>(i + 1) * ND; ++d)
        mass[d] = std::min(kHeavyFactor * mass[d], kHeavyCap * mass0[d]);
      ++made;
    }
    return made;
  }

  // Relaxation fallback (FIRE: Bitzek et al., PRL 97, 170201, 2006). When Newton finds no
  // equilibrium near the current configuration (a plastic instability: the packing must
  // rearrange, and the equilibrium it reaches lies far along a path Newton's local model cannot
  // follow), the configuration is relaxed by damped pseudo-dynamics driven by the residual itself:
  // the controlled strains move with their stress residuals, the tangential history is restarted
  // after every step (the friction law integrates along the relaxation path, as in DEM), and the
  // masses are the diagonal of the stiffness (Jacobi scaling: every mode has omega <= ~2, so one
  // time step fits all). It stops once the residual is below `handoff` of the force scale, and
  // Newton then converges the last digits. Returns the FIRE steps taken. `stress_handoff` (< 0:
  // the same as `handoff`) is the stop for the controlled stresses' relative error.
  bool unloaded = false;  // relax stopped because p fell below `unloaded_below`
  bool cycled = false;    // relax stopped after `cycle_resets` restarts (a cycle: start again from rest)
  template <int ND>
  long long relax(long long max_steps, double handoff, double unloaded_below = 0.0, double mass_floor = 1e-2,
                  double stress_handoff = -1.0, long long cycle_resets = 0, double heavy_share = 0.0,
                  double dt_max = 0.5, double dt_start = 0.1, double alpha0 = 0.1, int n_delay = 5) {
    cycled = false;
    if (stress_handoff < 0.0) stress_handoff = handoff;
    const int n = s.size();
    const int mm = m();
    Eigen::MatrixXd Kee;
    double shift_abs = 0.0;
    w.ensure_list(s);
    w.template evaluate<ND>(s);
    Eigen::VectorXd mass, me(mm);
    w.template assemble<ND>(s, ctl, Kee, 0.0, shift_abs, false, true, &mass);
    double dsum = 0.0;
    int dc = 0;
    for (long d = 0; d < mass.size(); ++d)
      if (mass[d] > 0.0) dsum += mass[d], ++dc;
    // The masses are fixed for the whole relaxation. `mass_floor` (x mean diagonal) is the mass of
    // a particle without contacts at the start: where contacts keep forming (compaction), one that
    // touches another later must still be stable at dt_max (omega^2 = k / m < (2 / dt)^2 = 16).
    const double floor = mass_floor * (dc ? dsum / dc : 1.0);
    for (long d = 0; d < mass.size(); ++d) mass[d] = std::max(mass[d], floor);
    for (int k = 0; k < mm; ++k) me[k] = std::max(Kee(k, k), 1e-12);
    const Eigen::VectorXd mass0 = heavy_share > 0.0 ? mass : Eigen::VectorXd();  // the masses the growth is capped against
    long heavier = 0;
    Eigen::VectorXd v = Eigen::VectorXd::Zero(mass.size()), ve = Eigen::VectorXd::Zero(mm);
    Eigen::VectorXd dq(mass.size()), de(mm);  // the step, allocated once (6 N doubles: no mmap per step)
    // FIRE 2.0's third change (Guenole et al. 2020), half a step back when the power turns negative,
    // took more steps here (1000-sphere triaxial, 48 851 -> 50 711) and is not used
    // (docs/performance.md, session 27).
    double dt = std::min(dt_start, dt_max), alpha = alpha0;
    int npos = 0;
    long long step = 0, resets = 0, capped = 0;
    const double cap = 0.01 * w.mean_radius;  // largest move per step
    // The list's displacement bound (ensure_list's `moved`): unknown until the first check. Each
    // step adds its largest particle move, after the strain step's stretch of what was there; the
    // relative and absolute margins cover the round-off of the positions (|x| <~ the cell's size).
    double moved = std::numeric_limits<double>::infinity();
    const double extent = 2.0 * s.box.edges().cwiseAbs().sum() + 2.0 * w.max_radius;
    w.need_stiffness = !o.lean_fire_steps;  // forces only, until the end of the relaxation
    w.bare_fire_steps = !w.frictional && !w.need_stiffness;  // and no per-pair records (evaluate())
    bool bare_records = false;  // the last evaluation was a bare step
    static const bool trace = std::getenv("GRANULAR_FIRE_DEBUG") && std::string(std::getenv("GRANULAR_FIRE_DEBUG")) == "2";
    static const bool trace_tail = std::getenv("GRANULAR_FIRE_DEBUG") && std::string(std::getenv("GRANULAR_FIRE_DEBUG")) == "3";
    // The vector work of a step in three fused passes over blocks of kVecBlock particles, on
    // threads (issue 7: serial, its ten passes were an eighth of a 10^4-sphere step and capped the
    // 2-thread speed-up). Sums are taken per block with Eigen's own reductions and added in block
    // order, so they do not depend on the thread count, and a single block gives the bits of the
    // whole-vector expressions. Maxima and element-wise updates are exact in any order.
    constexpr long kVecBlock = Impl::kVecBlock;
    const long nb = (n + kVecBlock - 1) / kVecBlock;
    const int nt = w.particle_threads(n);
    std::vector<std::array<double, 2>> part(static_cast<std::size_t>(nb));
    std::vector<double> part_max(static_cast<std::size_t>(nb));
    auto first_of = [&](long b) { return b * kVecBlock; };                         // block b's particles
    auto end_of = [&](long b) { return std::min<long>(n, (b + 1) * kVecBlock); };  // are [first, end)
    auto lo_of = [&](long b) { return first_of(b) * ND; };                         // and its dofs
    auto len_of = [&](long b) { return end_of(b) * ND - lo_of(b); };
    for (; step < max_steps; ++step) {
      const Eigen::VectorXd ge = stress_residual();
      const double fs = force_scale();
      double rmax = 0.0, P = 0.0;  // the residual norm (x fs) and the power g . v
#pragma omp parallel for schedule(static) num_threads(nt) if (nt > 1)
      for (long b = 0; b < nb; ++b) {
        part[b][0] = w.g.segment(lo_of(b), len_of(b)).dot(v.segment(lo_of(b), len_of(b)));
        part_max[b] = particle_max<ND>(w.g, first_of(b), end_of(b), true);
      }
      for (long b = 0; b < nb; ++b) {
        P += part[b][0];
        rmax = std::max(rmax, part_max[b]);
      }
      const double residual = rmax / fs;
      if (trace && step % 10000 == 0)
        std::fprintf(stderr, "fire %lld: residual %.3e, stress error %.3e, p %.6e, dt %.3g, resets %lld\n", step,
                     residual, stress_error(ge), w.sigmaV.trace() / (D * s.box.volume()), dt, resets);
      if (trace_tail && step % 25 == 0) {  // how many particles still miss the tolerance
        long above = 0;
        double ss = 0.0;
        for (int i = 0; i < n; ++i) {
          const double r = particle_max<ND>(w.g, i, i + 1, true) / fs;
          ss += r * r;
          if (r > handoff) ++above;
        }
        std::fprintf(stderr, "fire %lld: residual %.3e, RMS %.3e, %ld above the tolerance, dt %.3g\n", step, residual,
                     std::sqrt(ss / n), above, dt);
      }
      if (residual <= handoff && stress_error(ge) <= stress_handoff) break;
      if (unloaded_below > 0.0 && w.sigmaV.trace() / (D * s.box.volume()) < unloaded_below) {
        unloaded = true;
        break;
      }
      P += ge.dot(ve);
      if (P > 0.0) {
        if (++npos > n_delay) {
          dt = std::min(1.1 * dt, dt_max);
          alpha *= 0.99;
        }
      } else {
        if (cycle_resets > 0 && resets >= cycle_resets) {
          cycled = true;
          break;
        }
        ++resets;
        if (heavy_share > 0.0) heavier += make_heavier<ND>(v, heavy_share, mass, mass0);
        npos = 0;
        dt *= 0.5;
        alpha = alpha0;
        v.setZero();
        ve.setZero();
      }
      // v += dt M^-1 g, then the sums of |v|_M^2 and |g|_M^-1^2.
#pragma omp parallel for schedule(static) num_threads(nt) if (nt > 1)
      for (long b = 0; b < nb; ++b) {
        auto vb = v.segment(lo_of(b), len_of(b));
        const auto gb = w.g.segment(lo_of(b), len_of(b));
        const auto mb = mass.segment(lo_of(b), len_of(b));
        vb += dt * gb.cwiseQuotient(mb);
        part[b][0] = vb.cwiseProduct(vb).dot(mb);
        part[b][1] = gb.cwiseProduct(gb).cwiseQuotient(mb).sum();
      }
      ve += dt * ge.cwiseQuotient(me);
      double v2 = 0.0, f2 = 0.0;
      for (long b = 0; b < nb; ++b) v2 += part[b][0], f2 += part[b][1];
      const double vn = std::sqrt(v2 + ve.cwiseProduct(ve).dot(me));
      const double fn = std::sqrt(f2 + ge.cwiseProduct(ge).cwiseQuotient(me).sum());
      // The FIRE mixing, the step dq = dt v and its largest particle move.
      const double keep = 1.0 - alpha, mix = fn > 0.0 ? alpha * vn / fn : 0.0;
#pragma omp parallel for schedule(static) num_threads(nt) if (nt > 1)
      for (long b = 0; b < nb; ++b) {
        auto vb = v.segment(lo_of(b), len_of(b));
        if (fn > 0.0) vb = keep * vb + mix * w.g.segment(lo_of(b), len_of(b)).cwiseQuotient(mass.segment(lo_of(b), len_of(b)));
        dq.segment(lo_of(b), len_of(b)) = dt * vb;
        part_max[b] = particle_max<ND>(dq, first_of(b), end_of(b), false);
      }
      if (fn > 0.0) ve = keep * ve + mix * ge.cwiseQuotient(me);
      de = dt * ve;
      double umax = 0.0;
      for (long b = 0; b < nb; ++b) umax = std::max(umax, part_max[b]);
      const double emax = mm ? de.cwiseAbs().maxCoeff() : 0.0;
      double scale = 1.0;
      if (umax > cap) scale = cap / umax;
      if (emax * scale > 1e-3 * o.max_strain_step) scale = 1e-3 * o.max_strain_step / emax;
      if (scale < 1.0) {
        ++capped;
        de *= scale;
        ve *= scale;
      }
      Mat<D> dE = Mat<D>::Zero();
      for (int k = 0; k < mm; ++k) dE += de[k] * ctl.controlled[k].mode;
      s.box.deform(dE);
      const Rot<D> spin = spin_of<D>(dE);
#pragma omp parallel for schedule(static) num_threads(nt) if (nt > 1)
      for (long b = 0; b < nb; ++b) {
        if (scale < 1.0) {
          dq.segment(lo_of(b), len_of(b)) *= scale;
          v.segment(lo_of(b), len_of(b)) *= scale;
        }
        for (long i = first_of(b), i1 = end_of(b); i < i1; ++i) {
          s.position[i] = Box<D>::affine(dE, s.position[i]) + dq.template segment<D>(static_cast<long>(i) * ND);
          if constexpr (ND > D) s.rotation[i] += spin + dq.template segment<ND - D>(static_cast<long>(i) * ND + D);
        }
      }
      moved = (moved * (1.0 + dE.norm()) + umax * scale) * (1.0 + 1e-12) + 1e-12 * extent;
      w.ensure_list(s, &moved);
      w.template evaluate<ND>(s, /*settle=*/true);  // accept() and restart_history() fused in
      bare_records = w.bare_fire_steps;
      // Block by block, on the threads whose blocks they are (the same decision as one scan of g).
      // Serial, the scan read every cache line of g the other thread had just written, which costs
      // when the host's cores are far apart: ~3 % of a 2-thread step at 8 000 spheres there
      // (docs/performance.md, session 25).
      bool finite = true;
#pragma omp parallel for schedule(static) reduction(&& : finite) num_threads(nt) if (nt > 1)
      for (long b = 0; b < nb; ++b) finite = finite && w.g.segment(lo_of(b), len_of(b)).allFinite();
      if (!finite) break;
    }
    // The records of the last bare step: the same lean evaluation at the same positions writes what
    // the steps used to (the active flags, the forces, the accepted set), so what follows the
    // relaxation (count_changes, store_contacts, a list rebuild's carried contacts) sees the same bits.
    w.bare_fire_steps = false;
    if (bare_records) w.template evaluate<ND>(s, /*settle=*/true);
    w.need_stiffness = true;  // every caller evaluates again before it assembles
    static const bool debug = std::getenv("GRANULAR_FIRE_DEBUG") != nullptr;
    if (debug)
      std::fprintf(stderr, "fire: %lld steps, %lld resets, %lld capped, dt %.3g, residual %.3e, %ld made heavier\n", step, resets,
                   capped, dt, residual_norm<ND>(force_scale()), heavier);
    return step;
  }

  static constexpr double kSteadyRoundGain = 2.0 / 3.0;  // a FIRE round that still converges
  static constexpr int kFallbackRounds = 2;               // relaxation fallbacks per sub-step

  template <int ND>
  SubResult run() {
    SubResult res;
    const int n = s.size();
    const int mm = m();
    Eigen::MatrixXd Kee, S;
    Eigen::VectorXd de(mm), ge;
    w.base_x.resize(n);
    if constexpr (ND > D) w.base_rot.resize(n);
    // Levenberg-Marquardt style shift: o.shift while full steps work, raised x100 after a step
    // that could not reduce the residual (unjammed, floppy or chattering configurations), lowered
    // x10 after each successful one.
    double lm = o.shift;
    double fs_step = 1.0;
    setup_potential();
    bool geo = o.geometric_stiffness;
    // Newton with the consistent sliding tangent is fast but can cycle when contacts switch
    // between sticking and sliding (the residual is only piecewise smooth). After a step the line
    // search could not improve, the next iterations use the sticking stiffness for sliding
    // contacts instead (the "initial stiffness" iteration of elasto-plasticity: slower, but it
    // never overshoots a sliding contact), then Newton is tried again.
    int elastic_left = 0;
    int it_limit = o.max_iterations, relax_rounds = 0;
    static const bool incremental = !std::getenv("GRANULAR_TOTAL_HISTORY");
    for (int it = 0;; ++it) {
      w.ensure_list(s);
      w.template evaluate<ND>(s);
      ge = stress_residual();
      const double fs = force_scale();
      fs_step = fs;
      res.force_scale = fs;
      res.residual = residual_norm<ND>(fs);
      res.stress_error = stress_error(ge);
      // Contact set unchanged since the last accepted configuration (at it == 0: since the stored
      // converged state).
      w.changes = w.count_changes(o.tolerance * fs);
      const bool settled = w.changes == 0;
      w.accept();
      if (w.frictional && incremental) w.restart_history(s);
      if (!w.g.allFinite() || !w.sigmaV.allFinite()) {
        res.message = "non-finite forces";
        return res;
      }
      if (res.residual <= o.tolerance && res.stress_error <= o.stress_tolerance && settled) {
        res.converged = true;
        res.iterations = it;
        return res;
      }
      // Relaxation first (MechanicsOptions::relaxation_first): FIRE from the affine start to the
      // tolerance itself, Newton only for what it leaves (a stalled relaxation, a contact change).
      if (it == 0 && o.relaxation_first && o.relaxation_first_steps > 0) {
        // In rounds: a frictional relaxation can fall into a cycle (the power changes sign every
        // ~10 steps and dt shrinks: 1000 spheres, 1845 restarts in 20 000 steps, residual 7e-3),
        // and starting FIRE afresh from rest gets out of it (the next round converged in 431 steps).
        // Past the budget of rounds, a relaxation that still converges steadily (a soft mode: the
        // residual falling by ~0.6 per round at dt_max with a few restarts; 1000 spheres at 4 % strain,
        // 1e-3 increments: 1.8e-4 -> 3.5e-5 over the last 4 of 8 rounds) goes on, up to
        // relaxation_first_max_rounds, while each round cuts the residual by a third.
        bool relaxed = false;
        double before = std::numeric_limits<double>::infinity();
        static const long long cycle_env = static_cast<long long>(env_number("GRANULAR_FIRE_CYCLE"));
        const long long cycle_resets = cycle_env >= 0 ? cycle_env : o.relaxation_first_cycle_resets;
        static const double floor_env = env_number("GRANULAR_FIRE_FLOOR");
        const double mass_floor = floor_env > 0.0 ? floor_env : o.relaxation_first_mass_floor;
        static const double heavy_env = env_number("GRANULAR_FIRE_HEAVY");
        const double heavy_share = heavy_env >= 0.0 ? heavy_env : o.relaxation_heavy_share;
        static const double dt_env = env_number("GRANULAR_FIRE_DT_MAX");
        const double dt_max = dt_env > 0.0 ? dt_env : o.relaxation_first_dt_max;
        static const double dt0_env = env_number("GRANULAR_FIRE_DT0");
        const double dt_start = dt0_env > 0.0 ? dt0_env : o.relaxation_first_dt_start;
        static const double alpha_env = env_number("GRANULAR_FIRE_ALPHA0");
        const double alpha_start = alpha_env > 0.0 ? alpha_env : o.relaxation_first_alpha_start;
        static const double delay_env = env_number("GRANULAR_FIRE_NDELAY");
        const int delay = delay_env >= 0.0 ? static_cast<int>(delay_env) : o.relaxation_first_delay;
        long long in_round = 0;
        for (int round = 0; !relaxed; ++round) {
          const long long st = relax<ND>(o.relaxation_first_steps - in_round, o.tolerance, 0.0, mass_floor,
                                         o.stress_tolerance, cycle_resets, heavy_share, dt_max, dt_start,
                                         alpha_start, delay);
          res.relaxation_steps += st;
          in_round += st;
          const double miss = std::max(residual_norm<ND>(force_scale()) / o.tolerance,
                                       stress_error(stress_residual()) / o.stress_tolerance);
          relaxed = miss <= 1.0;
          if (!relaxed && cycled && in_round < o.relaxation_first_steps) {
            --round;  // the same round, started again from rest
            continue;
          }
          in_round = 0;
          const bool steady = miss < kSteadyRoundGain * before;
          before = miss;
          const int budget = w.long_relaxation ? o.relaxation_first_max_rounds : o.relaxation_first_rounds;
          if (round + 1 >= budget && (!steady || round + 1 >= o.relaxation_first_max_rounds)) break;
        }
        // Missed: cut the sub-step and relax again before handing it to Newton, whose frictional
        // iterations at large N cost a non-symmetric LU each and may not converge (1000 spheres at
        // increments of 1e-3: minutes in SparseLU on one sub-step; MechanicsOptions).
        if (!relaxed && !w.newton_after_relaxation) {  // relax() leaves its last residual in w.g
          res.residual = residual_norm<ND>(force_scale());
          res.stress_error = stress_error(stress_residual());
          std::ostringstream msg;
          msg << "relaxation did not converge in " << res.relaxation_steps << " steps (residual " << res.residual
              << ", stress error " << res.stress_error << ")";
          res.message = msg.str();
          return res;
        }
        // Newton finishes what the rounds left, on a short budget and without the relaxation
        // fallback (the rounds were that): near a converged state it needs a few iterations, and at
        // N = 1000 each frictional iteration is 1-3 LU factorisations of 6000 unknowns (1.5 s each);
        // with the full budget and the fallback's rounds one sub-step took ~15 min (session 11).
        if (!relaxed) {
          it_limit = std::min(it_limit, it + o.relaxation_first_newton_iterations);
          relax_rounds = kFallbackRounds;  // no fallback: the rounds were that
        }
        continue;
      }
      if (it >= it_limit && w.allow_relax && relax_rounds < kFallbackRounds && o.relaxation_steps > 0) {
        ++relax_rounds;
        res.relaxation_steps += relax<ND>(o.relaxation_steps, o.relaxation_handoff);
        it_limit = it + o.max_iterations;
        lm = o.shift;
        continue;
      }
      if (it >= it_limit) {
        if (std::getenv("GRANULAR_ENGINE_DEBUG")) {
          int worst = 0;
          double wr = -1;
          for (int i = 0; i < n; ++i) {
            const double r = w.g.template segment<D>(static_cast<long>(i) * ND).norm();
            if (r > wr) { wr = r; worst = i; }
          }
          {
            int wt = 0;
            double wtr = -1;
            for (int i = 0; i < n; ++i) {
              double r = w.g.template segment<D>(static_cast<long>(i) * ND).norm();
              if constexpr (ND > D) r = std::max(r, w.g.template segment<ND - D>(static_cast<long>(i) * ND + D).norm() / s.radius[i]);
              if (r > wtr) { wtr = r; wt = i; }
            }
            worst = wt;
            std::fprintf(stderr, "worst particle %d g:", worst);
            for (int c = 0; c < ND; ++c) std::fprintf(stderr, " %.3e", w.g[static_cast<long>(worst) * ND + c]);
            std::fprintf(stderr, "\n");
          }
          std::fprintf(stderr, "worst particle %d |g| %.3e fs %.3e\n", worst, wr, fs);
          for (std::size_t p = 0; p < w.pairs.size(); ++p) {
            const auto& pr = w.pairs[p];
            if (pr.i != worst && pr.j != worst) continue;
            const auto& e = w.ev[p];
            std::fprintf(stderr, "  pair %d-%d active %d r %.8f ov %.3e fn %.3e n %.3f %.3f %.3f |ft| %.3e slide %d\n", pr.i, pr.j, e.active,
                         e.l.norm(), s.radius[pr.i] + s.radius[pr.j] - e.l.norm(), e.c.fn, e.c.n[0], e.c.n[1], D == 3 ? e.c.n[D - 1] : 0.0,
                         e.c.ft.norm(), int(e.c.sliding));
          }
        }
        std::ostringstream msg;
        msg << "not converged after " << it << " iterations";
        if (res.relaxation_steps) msg << " and " << res.relaxation_steps << " relaxation steps";
        msg << " (residual " << res.residual << ", stress error " << res.stress_error << ", contact changes "
            << w.changes << ")";
        res.message = msg.str();
        res.iterations = it;
        return res;
      }
      // Newton correction: K_xx [y0 Y] = [g Kxe]; Schur complement for the strain unknowns.
      // Frictional: up to two re-solves with the active-set guess of flag_unloading.
      w.stick.assign(w.pairs.size(), 0);
      for (int pass = 0;; ++pass) {
      double shift_abs = 0.0;
      bool solved = false;
      for (int attempt = 0; attempt < 3 && !solved; ++attempt) {
        // attempt 0: as configured; 1: elastic K only (indefinite K refused); 2: larger shift.
        if (attempt == 1 && !geo) continue;
        if (attempt >= 1) geo = false;
        w.template assemble<ND>(s, ctl, Kee, attempt == 2 ? 1e3 * std::max(lm, 1e-9) : lm, shift_abs, geo,
                                elastic_left > 0);
        const auto t0 = Clock::now();
        LinearSolver* ls = w.solver.get();
        if (w.nonsymmetric) {
          if (!w.lu) w.lu = make_lu_solver();
          ls = w.lu.get();
          if (!w.lu_analyzed) {
            ls->analyze(w.K);
            w.lu_analyzed = true;
          }
        } else if (!w.analyzed) {
          w.solver->analyze(w.K);
          w.analyzed = true;
        }
        const SolveStats fst = ls->factorize(w.K);
        bool ok = fst.ok;
        // Inexact Newton: an iterative solve that ran out of budget short of its tolerance but cut
        // the residual by half still gives a descent direction (relaxation and CG lower the
        // quadratic model from x = 0); the line search takes care of the rest. (Southwell
        // relaxation needs O(n cond K) relaxations: near jamming, with the 1e-9 shift, it never
        // reaches a tight tolerance.)
        const bool iterative = ls == w.solver.get() && (w.solver_kind == SolverKind::kRelaxation || w.solver_kind == SolverKind::kCg);
        auto usable = [&](const SolveStats& st) { return st.ok || (iterative && st.residual < 0.5); };
        if (ok) {
          w.y0.setZero(static_cast<long>(n) * ND);
          const SolveStats st = ls->solve(w.g, w.y0);
          w.solver_iterations += st.iterations;
          ok = usable(st);
          w.Y.resize(static_cast<long>(n) * ND, mm);
          for (int k = 0; k < mm && ok; ++k) {
            w.tmp.setZero(static_cast<long>(n) * ND);
            const SolveStats sk = ls->solve(w.Kxe.col(k), w.tmp);
            w.solver_iterations += sk.iterations;
            ok = usable(sk);
            w.Y.col(k) = w.tmp;
          }
          ok = ok && w.y0.allFinite() && w.Y.allFinite();
        }
        w.solver_seconds += std::chrono::duration<double>(Clock::now() - t0).count();
        solved = ok;
      }
      if (!solved) {
        res.message = "linear solver failed";
        res.iterations = it;
        return res;
      }
      if (mm > 0) {
        S = Kee - w.Kex.transpose() * w.Y;
        for (int k = 0; k < mm; ++k) {
          const double floor = std::max(1e-9 * std::abs(Kee(k, k)), 1e-14 * s.box.volume());
          if (S(k, k) < floor) S(k, k) = floor;  // unjammed: no resistance, the strain cap limits it
        }
        de = S.fullPivLu().solve(ge - w.Kex.transpose() * w.y0);
        if (!de.allFinite()) de.setZero();
        // Cap the strain first, then take the fluctuations that go with the capped strain: a floppy
        // controlled mode must not shrink the equilibrating part of the step.
        const double emax0 = de.cwiseAbs().maxCoeff();
        if (emax0 > o.max_strain_step) de *= o.max_strain_step / emax0;
        w.dq = w.y0 - w.Y * de;
      } else {
        w.dq = w.y0;
      }
      if (!w.frictional) {
        if (pass >= 1 || w.law.eps <= 0.0 || !o.touch_release || w.template flag_touch_release<ND>(s, ctl, w.dq, de) == 0) break;
        continue;
      }
      if (elastic_left > 0 || pass >= 2) break;
      if (w.template flag_unloading<ND>(s, ctl, w.dq, de) == 0) break;
      }
      // Fix the mean fluctuation of the connected particles (rigid translation) to zero; particles
      // without contacts are carried affinely (exactly zero fluctuation).
      Vec<D> mean = Vec<D>::Zero();
      int nc = 0;
      for (int i = 0; i < n; ++i)
        if (w.connected[i]) {
          mean += w.dq.template segment<D>(static_cast<long>(i) * ND);
          ++nc;
        }
      if (nc) mean /= nc;
      for (int i = 0; i < n; ++i) {
        if (w.connected[i]) w.dq.template segment<D>(static_cast<long>(i) * ND) -= mean;
        else w.dq.template segment<ND>(static_cast<long>(i) * ND).setZero();
      }
      // With a potential, the step must go down the enthalpy. With the geometric stiffness K is
      // indefinite at a saddle (a particle pushed by nearly coplanar contacts is unstable out of
      // their plane, stiffness -sum f_n / r), and the Newton step then heads for the saddle or the
      // maximum: an ascent direction the line search can only shrink. Measured on the 48-sphere
      // simple shear at 1.15 %: steps of 3e-5 R towards the saddle rejected, the shift raised to
      // 1e-2 for gradient-sized steps, lowered again, rejected again, for 60 iterations x 11 cuts.
      // Reversed, the step follows the negative curvature down to the next equilibrium (a real
      // rearrangement); near a stable minimum K is positive and nothing changes.
      if (potential && descent_slope<ND>(w.dq, de) > 0.0) {
        w.dq = -w.dq;
        de = -de;
        ++reversed;
      }
      // Step caps.
      double umax = 0.0;
      for (int i = 0; i < n; ++i) {
        umax = std::max(umax, w.dq.template segment<D>(static_cast<long>(i) * ND).norm());
        if constexpr (ND > D)
          umax = std::max(umax, s.radius[i] * w.dq.template segment<ND - D>(static_cast<long>(i) * ND + D).norm());
      }
      double alpha = 1.0;
      // Trust region: no particle moves more than max_displacement (and, if overlap_cap > 0, more
      // than overlap_cap mean overlaps) per iteration.
      double cap = o.max_displacement * w.mean_radius;
      if (o.overlap_cap > 0.0) cap = std::min(cap, std::max(o.overlap_cap * w.mean_overlap, 1e-6 * w.mean_radius));
      if (umax > cap) alpha = cap / umax;
      const double emax = mm ? de.cwiseAbs().maxCoeff() : 0.0;
      if (emax * alpha > o.max_strain_step) alpha = o.max_strain_step / emax;
      // Line search on the residual norm from the saved base.
      for (int i = 0; i < n; ++i) w.base_x[i] = s.position[i];
      if constexpr (ND > D)
        for (int i = 0; i < n; ++i) w.base_rot[i] = s.rotation[i];
      w.base_H = s.box.edges();
      // Energy differences below round-off of the enthalpy (close to convergence) cannot rank
      // trial points: there the residual norm decides. The band is the enthalpy's actual
      // round-off (16 eps_mach sqrt(sum_c (f_c |l_c|)^2), see energy_noise). It used to be
      // 1e-13 |U + P V|, ~1000x wider: at a frictionless saddle (a particle whose contacts are
      // nearly coplanar, held only by a contact at the edge of opening) the enthalpy drop of the
      // step that leaves the saddle (~4e-17 at a residual of 1e-6, 48 spheres) was inside the band,
      // the residual norm, which the saddle attracts, decided, and Newton cycled at 1.0-1.1x the
      // tolerance for ever (simple shear of a dense 48-sphere packing stopped at 1.15 %).
      trial_dE.setZero();
      const double r0 = merit<ND>(ge, fs_step);
      const double m0 = potential ? enthalpy() : r0;
      const double band = potential ? 16.0 * std::numeric_limits<double>::epsilon() * w.energy_noise + 1e-300 : 0.0;
      apply<ND>(alpha, w.dq, de);
      if (o.line_search) {
        double best_alpha = alpha, best_m = std::numeric_limits<double>::quiet_NaN();
        static const bool dbg_ls = std::getenv("GRANULAR_ENGINE_DEBUG_LS") != nullptr;
        double dbg_rt = 0.0;
        for (int ls = 0; ls < (potential ? 8 : 4); ++ls) {
          // No list rebuild here: the step caps keep every move within the skin margin that
          // ensure_list leaves (it rebuilds at half the skin). A trial evaluation must not disturb
          // the "was_active" bookkeeping of the accepted state.
          w.template evaluate<ND>(s);
          const double rt = merit<ND>(stress_residual(), fs_step);
          double mt = potential ? enthalpy() : rt;
          if (dbg_ls) std::fprintf(stderr, "  ls %d alpha %.3e rt/r0 %.4e dm %.3e band %.1e\n", ls, alpha, rt / r0, mt - m0, band);
          if (ls == 0) dbg_rt = rt;
          // Within the band the residual ranks the trials (so the least bad trial is the one with
          // the smallest residual, not the first, when none improves).
          if (potential && std::abs(mt - m0) <= band) mt = m0 + band * std::tanh(std::log((rt + 1e-300) / (r0 + 1e-300)));
          if (std::isnan(best_m) || mt < best_m) {
            best_m = mt;
            best_alpha = alpha;
          }
          if (mt < m0) break;
          alpha *= 0.5;
          apply<ND>(alpha, w.dq, de);
        }
        if (alpha != best_alpha) apply<ND>(best_alpha, w.dq, de);
        const bool improved = best_m < m0;
        if (elastic_left > 0) --elastic_left;
        // The sticking-stiffness fallback helped while K missed the geometric terms; with the
        // exact Jacobian it turns a stalled line search into a slow linear tail (48-sphere
        // triaxial, increments 5e-4: 5 of 21 increments failed with it, 0 of 20 without), so it
        // is off unless GRANULAR_ELASTIC_FALLBACK is set.
        static const bool elastic_fallback = std::getenv("GRANULAR_ELASTIC_FALLBACK") != nullptr;
        if (w.frictional && !improved && elastic_fallback) elastic_left = std::min(elastic_left + 4, 16);
        if (improved) lm = std::max(o.shift, 0.1 * lm);
        else lm = std::min(1e-1, 100.0 * lm);
        if (std::getenv("GRANULAR_ENGINE_DEBUG")) {
          int sl = 0, stk = 0;
          for (std::size_t p = 0; p < w.ev.size(); ++p) {
            sl += w.ev[p].active && w.ev[p].c.sliding;
            stk += p < w.stick.size() && w.stick[p];
          }
          std::fprintf(stderr, "it %d res %.3e serr %.3e changes %d umax %.3e emax %.3e alpha %.3e best %.3e m0 %.3e m %.3e lm %.1e act %d slide %d stick %d el %d geo %d rt %.3e r0 %.3e\n", it,
                       res.residual, res.stress_error, w.changes, umax, emax, alpha, best_alpha, m0, best_m, lm, w.n_active, sl, stk, elastic_left, int(geo), dbg_rt, r0);
        }
      }
    }
  }
};

template <int D>
void wrap_state(State<D>& s, typename Workspace<D>::Impl& w) {
  const int n = s.size();
  std::vector<IVec<D>> wraps(n, IVec<D>::Zero());
  bool any = false;
  for (int i = 0; i < n; ++i) {
    const Vec<D> f = s.box.to_fractional(s.position[i]);
    IVec<D> wv;
    for (int a = 0; a < D; ++a) wv[a] = -static_cast<int>(std::floor(f[a]));
    if (wv != IVec<D>::Zero()) {
      any = true;
      wraps[i] = wv;
      s.position[i] = s.box.wrap(s.position[i]);
    }
  }
  if (!any) return;
  // New shift so that l is unchanged: x_j' = x_j + H^T w_j  =>  shift' = shift - w_j + w_i.
  for (auto& c : s.contacts) c.shift = c.shift - wraps[c.j] + wraps[c.i];
  if (w.list_valid) {
    for (auto& p : w.pairs) p.shift = p.shift - wraps[p.j] + wraps[p.i];
    for (int i = 0; i < n; ++i) w.x_build[i] += w.H_build.transpose() * wraps[i].template cast<double>();
  }
}

// Store the converged contacts into the state (history for the next increment).
template <int D>
void store_contacts(State<D>& s, typename Workspace<D>::Impl& w) {
  s.contacts.clear();
  for (std::size_t p = 0; p < w.pairs.size(); ++p) {
    const auto& e = w.ev[p];
    if (!e.active) continue;
    Contact<D> c;
    c.i = w.pairs[p].i;
    c.j = w.pairs[p].j;
    c.shift = w.pairs[p].shift;
    c.normal_force = e.c.fn;
    c.tangential_force = e.c.ft;
    c.sliding = e.c.sliding;
    s.contacts.push_back(c);
  }
}

template <int D>
std::vector<std::uint64_t> contact_keys(const State<D>& s) {
  std::vector<std::uint64_t> k;
  k.reserve(s.contacts.size());
  for (const auto& c : s.contacts) k.push_back(key_of<D>(c.i, c.j, c.shift));
  std::sort(k.begin(), k.end());
  return k;
}

template <int D>
SubResult run_engine(typename Workspace<D>::Impl& w, State<D>& s, const MechanicsOptions& o,
                     const StrainControl<D>& ctl) {
  Engine<D> e{w, s, o, ctl};
  if (w.frictional) return e.template run<D + kRotDofs<D>>();
  return e.template run<D>();
}

}  // namespace

// ---------------------------------------------------------------------------------------------
template <int D>
IncrementResult<D> advance(State<D>& state, const StrainControl<D>& control, const MechanicsOptions& options,
                           Workspace<D>& workspace) {
  const auto t0 = Clock::now();
  check_upper<D>(control.imposed, "imposed strain increment");
  for (const auto& c : control.controlled) {
    check_upper<D>(c.mode, "controlled strain mode");
    if (!c.weight.allFinite() || !std::isfinite(c.target)) throw std::invalid_argument("stress target not finite");
  }
  if (options.mu < 0.0 || std::isnan(options.mu)) throw std::invalid_argument("friction mu must be >= 0");
  auto& w = *workspace.impl;
  const int n = state.size();
  w.configure(state, options);
  if (w.frictional && static_cast<int>(state.rotation.size()) != n) state.rotation.assign(n, Rot<D>::Zero());
  w.solver_iterations = 0;
  w.solver_seconds = 0.0;

  IncrementResult<D> r;
  const auto keys0 = contact_keys(state);
  const Mat<D> H0 = state.box.edges();
  double done = 0.0;
  double frac = std::clamp(workspace.substep_fraction, 1.0 / 1024.0, 1.0);
  int cuts = 0;
  double miss_first = std::numeric_limits<double>::infinity();  // the first failed sub-step's miss
  double frac_first = 1.0;                                       // ... and its size
  double kept_residual = 0.0, kept_stress_error = 0.0;
  std::string kept_message;
  bool last_kept = false;
  SubResult last;
  State<D> saved;
  const bool zero_imposed = control.imposed.isZero(0.0);
  // The predictor (MechanicsOptions::predictor): the first sub-step of a relaxation-first
  // increment starts from the affine increment plus a share of the last increment's non-affine
  // motion, if this increment repeats that one's imposed strain from where it ended (a state
  // changed outside, a renumbering or a fresh workspace has no memory: the affine start). Newton-
  // first increments keep the affine start: it is not measured there, and in 2D frictionless shear
  // it moved where the rotated copy's path parts (DeformPhysics.RigidRotationChangesNoInvariant).
  static const double predict_env = env_number("GRANULAR_PREDICT");
  const double predict = !options.relaxation_first ? 0.0 : predict_env >= 0.0 ? predict_env : options.predictor;
  // (x_last is where the recorded increment ended, with motion_u's size: equal positions mean the same particles.)
  const bool predicted = predict > 0.0 && w.motion_valid && !zero_imposed && w.motion_imposed == control.imposed &&
                         w.H_last == H0 && w.x_last == state.position;
  const std::vector<Vec<D>> x0 = predict > 0.0 ? state.position : std::vector<Vec<D>>();  // to measure this
  const std::vector<Rot<D>> rot0 = predict > 0.0 ? state.rotation : std::vector<Rot<D>>();  // one's motion
  while (done < 1.0 - 1e-12) {
    const double f = zero_imposed ? 1.0 : std::min(frac, 1.0 - done);
    saved.box = state.box;
    saved.position = state.position;
    saved.rotation = state.rotation;
    saved.contacts = state.contacts;
    saved.radius = state.radius;
    // Impose the mean deformation on the cell and affinely on every particle (and the mean spin).
    // Sub-steps compose exactly to the increment: the one from `done` to `done + f` is
    // (I + (done + f) dE)(I + done dE)^-1 - I = f dE (I + done dE)^-1.
    const Mat<D> dE = f * control.imposed;
    if (!zero_imposed) {
      state.box.deform(dE);
      for (auto& x : state.position) x = Box<D>::affine(dE, x);
      if (w.frictional) {
        const Rot<D> spin = spin_of<D>(dE);
        for (auto& t : state.rotation) t += spin;
      }
    }
    if (predicted && done == 0.0 && f == 1.0 && cuts == 0) {
      for (int i = 0; i < n; ++i) state.position[i] += predict * w.motion_u[i];
      if (w.frictional && static_cast<int>(w.motion_rot.size()) == n)
        for (int i = 0; i < n; ++i) state.rotation[i] += predict * w.motion_rot[i];
    }
    // The tangential references are the contact geometry BEFORE the imposed strain: the affine
    // motion is part of the relative displacement a frictional contact must feel.
    w.ensure_list(state);
    w.load_refs(state, &saved);
    // The relaxation fallback only once halving has not helped: a step that is merely too large
    // is better cut (it stays on the quasi-static path), an instability is not cured by cutting.
    // A step that imposes no strain (pure stress control) cannot be cut: it may relax at once.
    // Frictionless sub-steps only with `relax_frictionless` (deform sets it): frictionless shear has
    // plastic instabilities too (48-sphere simple shear: seeds 1 and 2 stopped at 3.0 % and 1.1 %
    // without it, after the line-search fixes below; both reach 4 % with it). Off by default so
    // that the compaction, which halves its way through, keeps its packings.
    w.allow_relax = zero_imposed || ((w.frictional || options.relax_frictionless) && cuts >= options.relaxation_after_cuts);
    w.newton_after_relaxation =
        zero_imposed || (cuts >= options.relaxation_first_newton_after_cuts &&
                         static_cast<long>(n) * w.ndof <= options.relaxation_first_newton_max_unknowns);
    // After two halvings the relaxation gets all its rounds, steady or not: what the halvings did
    // not cure may be a rearrangement that needs time to run its course (1000 spheres at 7.8 %,
    // 1e-4: ~200 restarts per round at residual 2e-4..3e-4 on normally loaded spheres).
    w.long_relaxation = cuts == 2;
    last = run_engine<D>(w, state, options, control);
    r.iterations += last.iterations;
    r.relaxation_steps += last.relaxation_steps;
    ++r.substeps;
    const double miss = std::max(last.residual / options.tolerance, last.stress_error / options.stress_tolerance);
    // Keep a relaxed near miss that halving did not bring closer (MechanicsOptions::
    // relaxation_accept_factor): the next sub-step goes on from it, the increment is unconverged.
    // "Not closer": two halvings (a quarter of the sub-step) did not cut the miss by 4, as they
    // would a miss that scales with the step.
    if (!last.converged && !std::isfinite(miss_first)) {
      miss_first = miss;
      frac_first = f;
    }
    const bool keep = !last.converged && options.relaxation_first && !zero_imposed && cuts >= 2 &&
                      (w.newton_after_relaxation || static_cast<long>(n) * w.ndof > options.relaxation_first_newton_max_unknowns) &&
                      miss <= options.relaxation_accept_factor && miss > 0.25 * miss_first && std::isfinite(miss);
    last_kept = keep;
    if (last.converged || keep) {
      store_contacts(state, w);
      done += f;
      if (keep) {
        ++r.kept;
        frac = frac_first;  // cutting did not help: go on at the sub-step size before the cuts
        kept_residual = std::max(kept_residual, last.residual);
        kept_stress_error = std::max(kept_stress_error, last.stress_error);
        kept_message = "sub-step kept unconverged (cutting did not help): " + last.message;
      }
      else if (last.iterations <= options.max_iterations / 4) frac = std::min(1.0, 2.0 * frac);
    } else {
      // Back to the last converged sub-step, cut the increment.
      state.box = saved.box;
      state.position = saved.position;
      state.rotation = saved.rotation;
      state.contacts = saved.contacts;
      w.list_valid = false;
      ++cuts;
      frac = std::max(f * 0.5, 1e-12);
      if (cuts > options.max_cuts || zero_imposed) break;
    }
  }
  workspace.substep_fraction = frac;
  wrap_state(state, w);
  w.x_last = state.position;
  w.H_last = state.box.edges();

  r.converged = last.converged && r.kept == 0 && done >= 1.0 - 1e-12;
  r.fraction_done = std::min(1.0, done);
  // A kept sub-step's miss is the increment's: the rows record the worst residual, not the last.
  r.residual = std::max(last.residual, kept_residual);
  r.stress_error = std::max(last.stress_error, kept_stress_error);
  r.force_scale = last.force_scale;
  r.cuts = cuts;
  r.message = r.converged ? std::string() : (last.converged || last_kept) ? kept_message : last.message;
  r.solver_iterations = w.solver_iterations;
  r.solver_seconds = w.solver_seconds;
  r.contacts = static_cast<int>(state.contacts.size());
  const auto keys1 = contact_keys(state);
  std::vector<std::uint64_t> diff;
  std::set_difference(keys1.begin(), keys1.end(), keys0.begin(), keys0.end(), std::back_inserter(diff));
  r.contacts_made = static_cast<int>(diff.size());
  diff.clear();
  std::set_difference(keys0.begin(), keys0.end(), keys1.begin(), keys1.end(), std::back_inserter(diff));
  r.contacts_broken = static_cast<int>(diff.size());
  // Applied strain: F = H1^T H0^{-T} = I + applied.
  r.applied = state.box.edges().transpose() * H0.transpose().inverse() - Mat<D>::Identity();
  // Record this increment's non-affine motion (beyond the applied strain, imposed and controlled)
  // for the next one's predictor: only a whole increment, converged without cuts.
  w.motion_valid = predict > 0.0 && r.converged && cuts == 0 && r.kept == 0 && !zero_imposed;
  if (w.motion_valid) {
    w.motion_imposed = control.imposed;
    const Mat<D> F = Mat<D>::Identity() + r.applied;
    w.motion_u.resize(n);
    for (int i = 0; i < n; ++i) w.motion_u[i] = state.box.minimum_image(state.position[i] - F * x0[i]);
    w.motion_rot.clear();
    if (w.frictional && static_cast<int>(rot0.size()) == n) {
      const Rot<D> spin = spin_of<D>(r.applied);
      w.motion_rot.resize(n);
      for (int i = 0; i < n; ++i) w.motion_rot[i] = state.rotation[i] - rot0[i] - spin;
    }
  }
  r.seconds = since(t0);
  return r;
}

template <int D>
RelaxResult relax_under_control(State<D>& state, const StrainControl<D>& control, const MechanicsOptions& options,
                                Workspace<D>& workspace, double tolerance, long long max_steps, double unloaded_below) {
  if (options.mu != 0.0) throw std::invalid_argument("relax_fixed_cell / relax_under_control are frictionless (mu = 0)");
  if (!control.imposed.isZero(0.0)) throw std::invalid_argument("relax_under_control: no imposed strain (stress targets only)");
  for (const auto& c : control.controlled) {
    check_upper<D>(c.mode, "controlled strain mode");
    if (!c.weight.allFinite() || !std::isfinite(c.target)) throw std::invalid_argument("stress target not finite");
  }
  auto& w = *workspace.impl;
  w.configure(state, options);
  w.ensure_list(state);
  w.load_refs(state);
  Engine<D> e{w, state, options, control};
  RelaxResult r;
  // Mass floor 0.25 (x mean diagonal): k / m < ~8 for a particle that gains its first contact. It
  // cut the FIRE steps of a 100-sphere compaction 16x (165 466 -> 9 873); with the fallback's 1e-2
  // the velocities were reset every 11 steps and FIRE never gathered speed.
  r.steps = e.template relax<D>(max_steps, tolerance, unloaded_below, 0.25);
  w.template evaluate<D>(state);
  w.accept();
  r.unloaded = e.unloaded;
  r.residual = e.template residual_norm<D>(e.force_scale());
  r.stress_error = e.stress_error(e.stress_residual());
  r.balanced = r.residual <= tolerance && r.stress_error <= tolerance;
  r.pressure = w.sigmaV.trace() / (D * state.box.volume());
  store_contacts(state, w);
  wrap_state(state, w);
  w.x_last = state.position;
  w.H_last = state.box.edges();
  w.motion_valid = false;  // the particles moved since the last increment: nothing for advance to repeat
  return r;
}

template <int D>
RelaxResult relax_fixed_cell(State<D>& state, const MechanicsOptions& options, Workspace<D>& workspace,
                             double tolerance, long long max_steps, double unloaded_below) {
  return relax_under_control(state, StrainControl<D>::fixed(), options, workspace, tolerance, max_steps, unloaded_below);
}

template <int D>
void refresh_contacts(State<D>& state, const MechanicsOptions& options, Workspace<D>& workspace) {
  auto& w = *workspace.impl;
  w.configure(state, options);
  if (w.frictional && static_cast<int>(state.rotation.size()) != state.size())
    state.rotation.assign(state.size(), Rot<D>::Zero());
  w.ensure_list(state);
  w.load_refs(state);
  if (w.frictional) w.template evaluate<D + kRotDofs<D>>(state);
  else w.template evaluate<D>(state);
  w.accept();
  store_contacts(state, w);
  w.x_last = state.position;
  w.H_last = state.box.edges();
}

template <int D>
SparseMatrix stiffness_matrix(State<D>& state, const MechanicsOptions& options, Workspace<D>& workspace,
                              Eigen::VectorXd* g, const State<D>* reference) {
  auto& w = *workspace.impl;
  w.configure(state, options);
  if (w.frictional && static_cast<int>(state.rotation.size()) != state.size())
    state.rotation.assign(state.size(), Rot<D>::Zero());
  w.ensure_list(state);
  if (reference) {
    if (reference->size() != state.size()) throw std::invalid_argument("stiffness_matrix: reference has other particles");
    State<D> r = *reference;
    if (w.frictional && static_cast<int>(r.rotation.size()) != r.size()) r.rotation.assign(r.size(), Rot<D>::Zero());
    const auto contacts = state.contacts;
    state.contacts = r.contacts;  // the pairs whose history is loaded
    w.load_refs(state, &r);
    state.contacts = contacts;
  } else {
    w.load_refs(state);
  }
  Eigen::MatrixXd Kee;
  double shift = 0.0;
  const StrainControl<D> none;
  if (w.frictional) {
    w.template evaluate<D + kRotDofs<D>>(state);
    w.template assemble<D + kRotDofs<D>>(state, none, Kee, 0.0, shift, options.geometric_stiffness);
  } else {
    w.template evaluate<D>(state);
    w.template assemble<D>(state, none, Kee, 0.0, shift, options.geometric_stiffness);
  }
  if (g) *g = w.g;
  w.list_valid = false;  // the caller may change the state freely afterwards
  return w.K;
}
template SparseMatrix stiffness_matrix(State<2>&, const MechanicsOptions&, Workspace<2>&, Eigen::VectorXd*,
                                       const State<2>*);
template SparseMatrix stiffness_matrix(State<3>&, const MechanicsOptions&, Workspace<3>&, Eigen::VectorXd*,
                                       const State<3>*);

template IncrementResult<2> advance(State<2>&, const StrainControl<2>&, const MechanicsOptions&, Workspace<2>&);
template IncrementResult<3> advance(State<3>&, const StrainControl<3>&, const MechanicsOptions&, Workspace<3>&);
template RelaxResult relax_fixed_cell(State<2>&, const MechanicsOptions&, Workspace<2>&, double, long long, double);
template RelaxResult relax_under_control(State<2>&, const StrainControl<2>&, const MechanicsOptions&, Workspace<2>&, double,
                                        long long, double);
template RelaxResult relax_under_control(State<3>&, const StrainControl<3>&, const MechanicsOptions&, Workspace<3>&, double,
                                        long long, double);
template RelaxResult relax_fixed_cell(State<3>&, const MechanicsOptions&, Workspace<3>&, double, long long, double);
template void refresh_contacts(State<2>&, const MechanicsOptions&, Workspace<2>&);
template void refresh_contacts(State<3>&, const MechanicsOptions&, Workspace<3>&);

}  // namespace granular::mechanics
