#pragma once
// The deterministic threaded pair loop: evaluates every candidate pair's contact at the current
// configuration and sums the out-of-balance generalised forces g, V sigma and the scalar sums,
// with the same bits on any thread count.
//
//  - Every particle's forces are added in pair order. Each thread takes a contiguous range of
//    pairs (a slice); a particle whose pairs all lie in one slice is added to directly by that
//    thread (as the serial loop does), and only the others (`shared`, a few per cent at 10^4
//    spheres) have their pairs' forces written to `pair_g` and gathered after the loop.
//  - The scalar sums (V sigma, mean force, energy) are taken per block of kReduceBlock pairs and
//    added block by block, whatever the thread count. The slices need not fall on block
//    boundaries (with 2 threads and 7 blocks a 4 : 3 split cost a third of the speed-up): the pairs
//    of a block that an earlier thread began keep their terms (`tail`), and those are added to
//    that block's sum after the loop, in pair order.
//  - Where the slices are cut moves with the time each thread spends on its pairs (rebalance): at
//    10^4 spheres on 2 threads, in the host's windows where a cache line takes 300-460 ns between
//    the two vCPUs, the second half of the pair list took 1.4x as long as the first whichever vCPU
//    ran it (840 us against 620 us per step), and the first thread waited that difference at every
//    step. The fastest fixed cut there was 0.54-0.56 of the pairs (940 us per step against 1 044 us
//    at 0.5); the timed cut settles at 0.53-0.54 (950 us). In the fast windows every cut from 0.47
//    to 0.53 is as fast (655-690 us). The cuts do not change the bits (test_threads.cpp).
#include <cstdint>
#include <optional>
#include <vector>

#include <Eigen/Core>

#include "engine/contact_network.hpp"

namespace granular::mechanics::engine {

/// What one evaluation computes and keeps of each pair.
enum class Evaluation {
  kFull,    // forces, stiffness and every pair's whole record (what K is assembled from)
  kSettle,  // kFull, then the configuration is accepted and (with friction) the history restarted
            // from it in the same pass, as a FIRE step does after every evaluation
  kLean,    // kSettle without the stiffness, keeping of each pair only what the next FIRE step and
            // the relaxation's callers read (active flags, forces, sliding, history): the branch,
            // displacements and the rest of the response are left stale, and the stiffness
            // assembly refuses to run until a full evaluation (rewriting the ~260-byte record at
            // every step cost ~6 % of a step at 10^4 frictionless spheres)
  kBare,    // kLean without friction, writing no per-pair record at all: g, the sums and the
            // active flags from the pairs and the positions alone (at 10^5 spheres the records
            // streamed through memory at every step; writing none made a step 11-18 % cheaper).
            // Without friction nothing carries from step to step, and the relaxation rewrites the
            // records from its final positions with one kLean evaluation.
};

/// A part of the packing a FIRE relaxation moves alone (engine/fire_region.hpp): the particles it
/// moves (`mobile`), the particles whose forces it evaluates (`particles`, flagged in `member`:
/// the mobile ones and all their neighbours), and every pair with one of those at an end, in pair
/// order.
struct Region {
  static constexpr std::uint8_t kMember = 1, kMobile = 2;  // `member`'s values (0: outside)
  std::vector<int> mobile;
  std::vector<int> particles;
  std::vector<std::uint8_t> member;  // per particle of the state: 0, kMember or kMobile
  std::vector<std::size_t> pairs;
};

template <int D>
class PairLoop {
 public:
  static constexpr int R = kRotDofs<D>;
  static constexpr std::size_t kReduceBlock = 8192;
  static constexpr int kBalanceEvery = 32;                   // lean evaluations between two rebalances
  static constexpr double kBalanceSlack = 0.03;              // the slowest thread's excess over the mean it tolerates
  static constexpr std::size_t kRegionParallelPairs = 2048;  // a region's evaluation on threads from this size

  explicit PairLoop(const Scene<D>& scene) : scene_(scene) {}

  /// Evaluate every pair of `net` at `s`; ND = D (frictionless) or D + R.
  template <int ND>
  void evaluate(const State<D>& s, ContactNetwork<D>& net, Evaluation mode = Evaluation::kFull);
  /// Evaluate only the region's pairs (a settling mode: FIRE's steps), after an evaluation of the
  /// whole network at which every particle outside the region was where it still is: the members'
  /// forces in g are then exactly those a whole evaluation would give, the others' are left as
  /// they were (as are their pairs' records), and the scalar sums (sigmaV, mean_fn, ...) are stale
  /// until the next whole evaluation.
  template <int ND>
  void evaluate_region(const State<D>& s, ContactNetwork<D>& net, const Region& region, Evaluation mode);

  /// Pin the cut of 2 threads at this fraction of the pairs (MechanicsOptions::pair_slice_cut).
  void set_pinned_cut(std::optional<double> at) {
    if (at == pinned_cut_) return;
    pinned_cut_ = at;
    cut_at_.clear();
  }

  // Settling evaluations (kSettle, kLean: FIRE's steps) leave the tangential references where the
  // sub-step began (TangentialHistory::kPerIncrement): the friction law then acts on the total
  // relative displacement of the sub-step, a return map, and not along the relaxation's path.
  bool keep_history = false;

  // Results of the last evaluation.
  Eigen::VectorXd g;                    // out-of-balance generalised forces (ND per particle)
  std::vector<std::uint8_t> connected;  // particle has an active contact
  Mat<D> sigmaV = Mat<D>::Zero();       // V sigma
  double mean_fn = 0.0;
  double mean_overlap = 0.0;
  double energy = 0.0;  // elastic energy of the active contacts (frictionless only)
  // Round-off scale of `energy`: sqrt(sum_c (f_c |l_c|)^2). Each contact's overlap is known to
  // about eps_mach |l_c| from the positions, so its energy to f_c eps_mach |l_c|.
  double energy_noise = 0.0;
  int n_active = 0;

 private:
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

  template <int ND, bool kRegion>
  void run(const State<D>& s, ContactNetwork<D>& net, Evaluation mode, const Region* region);
  bool parallel(std::size_t work) const { return scene_.threads > 1 && work >= 2 * kReduceBlock; }
  // A region's evaluation is worth the threads' fork and join from fewer pairs: FIRE waits on it.
  bool parallel_region(std::size_t pairs) const { return scene_.threads > 1 && pairs >= kRegionParallelPairs; }
  void cut_slices(const ContactNetwork<D>& net, int n, int nt);
  void rebalance_slices(int nt);

  const Scene<D>& scene_;
  std::vector<double> pair_g_;  // per pair: B_i^T f, then B_j^T f (shared particles' sides)
  std::vector<Partial> partials_;
  std::vector<std::uint8_t> pair_active_;  // ev[p].active, packed (the gather reads it per particle)
  std::vector<Slice> slices_;
  std::vector<std::uint8_t> owned_;    // per particle: all its pairs lie in one slice
  std::vector<int> shared_;            // the others
  int sliced_for_ = 0;                 // thread count the slices were cut for (0: none)
  long sliced_generation_ = -1;        // the network generation they were cut on
  std::vector<double> cut_at_;         // the cuts, as fractions of the pair list (0 ... 1)
  std::vector<double> slice_seconds_;  // per thread: time in its pairs since the last rebalance
  int timed_evaluations_ = 0;
  std::optional<double> pinned_cut_;
  bool cuts_pinned_ = false;
};

extern template class PairLoop<2>;
extern template class PairLoop<3>;

}  // namespace granular::mechanics::engine
