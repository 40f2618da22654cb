// The local error of one strain increment, and what predicts it (docs/deform.md, "Adaptive
// increments"). Along a fine-increment triaxial path of one packing, at each of --strains the state
// is taken and advanced by one increment h (each of --increments) and, from the same state, by the
// same strain in increments of at most --truth: the difference of the two end states is the local
// error of the increment h. Beside it, the candidates for an estimate the increment itself can
// give: the relative stress change, the non-affine displacement against the mean overlap, the
// contacts made and broken, the contacts whose sliding state changed, the FIRE steps.
// CSV on stdout (bench_increment_error --header prints the header alone).
// Usage: bench_increment_error PACKING.h5 [--mu 0.5] [--tolerance 1e-2] [--base 1e-4]
//          [--strains 5e-4,2e-3,...] [--increments 1e-4,2e-4,...] [--truth 2.5e-5] [--label K]
//          [--history per-iteration|per-increment]
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <sstream>
#include <stdexcept>
#include <string>
#include <tuple>
#include <vector>

#include "granular/deform/deform.hpp"
#include "granular/io.hpp"
#include "../common/guarded_main.hpp"
#include "../common/number_list.hpp"

using namespace granular;
using namespace granular::deform;

namespace {

constexpr int D = 3;

constexpr const char* kHeader =
    "label,n,mu,tolerance,strain,h,truth_increments,err_stress,err_ratio,err_ev,err_z,"
    "dstress,nonaffine_overlap,turnover,sliding_changed,fire_steps,truth_fire_steps,"
    "ratio0,ratio_truth,z0,converged";

using Key = std::tuple<int, int, int, int, int>;
std::map<Key, bool> sliding_by_key(const State<D>& s) {
  std::map<Key, bool> m;
  for (const auto& c : s.contacts)
    if (c.normal_force > 0.0) m[{c.i, c.j, c.shift[0], c.shift[1], c.shift[2]}] = c.sliding;
  return m;
}

struct Point {
  State<D> state;
  Cursor<D> cursor;
};

struct End {
  State<D> state;
  Row<D> row;
  long long fire = 0;
};

End advance_by(const DeformOptions& base, const Point& p, double h, double step) {
  DeformOptions o = base;
  o.increment = step;
  o.strain = p.cursor.time + h;
  o.snapshot_every = 1 << 30;
  End e{p.state, {}, 0};
  const auto r = run_deform<D>(o, e.state, {}, &p.cursor);
  if (r.rows.empty()) throw std::runtime_error("no increment was done");
  e.row = r.rows.back();
  for (const auto& row : r.rows) e.fire += row.relaxation_steps;
  return e;
}

}  // namespace

static int run(int argc, char** argv) {
  if (argc == 2 && std::string(argv[1]) == "--header") {
    std::printf("%s\n", kHeader);
    return 0;
  }
  if (argc < 2) throw std::invalid_argument("usage: bench_increment_error PACKING.h5 [options] | --header");
  double mu = 0.5, tol = 1e-2, base_inc = 1e-4, truth = 2.5e-5;
  std::vector<double> strains{5e-4, 2e-3, 5e-3, 1e-2, 3e-2, 6e-2};
  std::vector<double> hs{1e-4, 2e-4, 4e-4, 1e-3, 2e-3};
  std::string label = "0";
  bool per_increment = false;
  for (int a = 2; a < argc; ++a) {
    const std::string k = argv[a];
    auto next = [&]() -> std::string {
      if (a + 1 >= argc) throw std::invalid_argument(k + " needs a value");
      return argv[++a];
    };
    if (k == "--mu") mu = std::stod(next());
    else if (k == "--tolerance") tol = std::stod(next());
    else if (k == "--base") base_inc = std::stod(next());
    else if (k == "--truth") truth = std::stod(next());
    else if (k == "--strains") strains = granular::bench::parse_list(next());
    else if (k == "--increments") hs = granular::bench::parse_list(next());
    else if (k == "--label") label = next();
    else if (k == "--history") per_increment = next() == "per-increment";
    else throw std::invalid_argument("unknown option " + k);
  }
  std::sort(strains.begin(), strains.end());
  const io::FileModel model = io::read_file(argv[1]);
  if (model.dim != D) throw std::invalid_argument("a 3D packing is needed");
  State<D> state = io::to_state<D>(model, -1);

  DeformOptions base;
  base.mechanics.mu = mu;
  base.mechanics.tolerance = tol;
  if (per_increment) base.mechanics.history = mechanics::TangentialHistory::kPerIncrement;
  base.increment = base_inc;
  base.strain = strains.back();
  base.snapshot_every = 1;

  // The fine path, and the states on it at the requested strains.
  std::vector<Point> points;
  std::size_t next = 0;
  Observer<D> obs;
  obs.snapshot = [&](const State<D>& s, const Cursor<D>& c, SnapshotKind) {
    if (next < strains.size() && std::abs(c.time - strains[next]) < 1e-3 * base_inc) {
      points.push_back({s, c});
      ++next;
    }
  };
  run_deform<D>(base, state, obs);
  const mechanics::MechanicsOptions mech = base.engine_options(D);

  for (const Point& p : points) {
    const auto m0 = mechanics::measure(p.state, mech);
    const auto keys0 = sliding_by_key(p.state);
    const double p0 = m0.pressure;
    for (double h : hs) {
      const End trial = advance_by(base, p, h, h);
      const int m = std::max(1, static_cast<int>(std::ceil(h / truth - 1e-9)));
      const End ref = advance_by(base, p, h, h / m);
      const auto& a = trial.row.measures;
      const auto& b = ref.row.measures;
      // Candidates for an estimate, from the trial increment alone.
      const Mat<D> F = Mat<D>::Identity() + (trial.row.strain - p.cursor.strain);
      double na2 = 0.0;
      for (int i = 0; i < p.state.size(); ++i)
        na2 += trial.state.box.minimum_image(trial.state.position[i] - F * p.state.position[i]).squaredNorm();
      double mean_r = 0.0;
      for (double r : p.state.radius) mean_r += r / p.state.size();
      const double nonaffine = std::sqrt(na2 / p.state.size()) / (m0.mean_overlap * mean_r);
      const auto keys1 = sliding_by_key(trial.state);
      int made = 0, broken = 0, changed = 0;
      for (const auto& [k, sl] : keys1) {
        auto it = keys0.find(k);
        if (it == keys0.end()) {
          ++made;
          if (sl) ++changed;
        } else if (it->second != sl) {
          ++changed;
        }
      }
      for (const auto& kv : keys0)
        if (!keys1.count(kv.first)) ++broken;
      const double nc = std::max<double>(1.0, static_cast<double>(keys0.size()));
      std::printf("%s,%d,%g,%g,%.6g,%g,%d,%.6e,%.6e,%.6e,%.6e,%.6e,%.6e,%.6e,%.6e,%lld,%lld,%.6f,%.6f,%.6f,%d\n",
                  label.c_str(), p.state.size(), mu, tol, p.cursor.time, h, m, (a.stress - b.stress).norm() / p0,
                  std::abs(a.stress_ratio - b.stress_ratio),
                  std::abs(trial.row.volumetric_strain - ref.row.volumetric_strain), std::abs(a.z - b.z),
                  (a.stress - m0.stress).norm() / p0, nonaffine, (made + broken) / nc, changed / nc, trial.fire,
                  ref.fire, m0.stress_ratio, b.stress_ratio, m0.z, trial.row.converged ? 1 : 0);
      std::fflush(stdout);
    }
  }
  return 0;
}

int main(int argc, char** argv) { return granular::bench::guarded_main("bench_increment_error", run, argc, argv); }
