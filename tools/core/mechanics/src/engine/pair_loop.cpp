#include "engine/pair_loop.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <omp.h>

namespace granular::mechanics::engine {

template <int D>
void PairLoop<D>::cut_slices(const ContactNetwork<D>& net, int n, int nt) {
  // Cut the pairs into `nt` ranges at cut_at (equal ranges to begin with) and find the particles
  // each range owns. The incidence lists are in pair order, so a particle's first and last pairs
  // say which ranges it touches.
  const std::size_t np = net.pairs.size();
  if (cut_at_.size() != static_cast<std::size_t>(nt) + 1) {
    cut_at_.resize(static_cast<std::size_t>(nt) + 1);
    for (int t = 0; t <= nt; ++t) cut_at_[t] = static_cast<double>(t) / nt;
    cuts_pinned_ = pinned_cut_.has_value() && nt == 2;
    if (cuts_pinned_) cut_at_[1] = std::clamp(*pinned_cut_, 0.0, 1.0);
    slice_seconds_.assign(static_cast<std::size_t>(nt), 0.0);
    timed_evaluations_ = 0;
  }
  slices_.resize(static_cast<std::size_t>(nt));
  auto cut = [&](int t) {
    if (t == 0) return std::size_t{0};
    if (t == nt) return np;
    return std::min(np, static_cast<std::size_t>(std::llround(cut_at_[t] * static_cast<double>(np))));
  };
  for (int t = 0; t < nt; ++t) {
    slices_[t].lo = cut(t);
    slices_[t].hi = std::max(slices_[t].lo, cut(t + 1));
    slices_[t].tail.reserve(std::min(np, kReduceBlock));
  }
  auto slice_of = [&](std::size_t p) {
    int t = 0;
    while (p >= slices_[t].hi) ++t;
    return t;
  };
  owned_.assign(static_cast<std::size_t>(n), 1);
  shared_.clear();
  for (int i = 0; i < n; ++i) {
    if (net.inc_off[i] == net.inc_off[i + 1]) continue;  // no pairs: zeroed, never added to
    const std::size_t first = static_cast<std::size_t>(net.inc[net.inc_off[i]] >> 1);
    const std::size_t last = static_cast<std::size_t>(net.inc[net.inc_off[i + 1] - 1] >> 1);
    if (slice_of(first) != slice_of(last)) {
      owned_[i] = 0;
      shared_.push_back(i);
    }
  }
  sliced_for_ = nt;
  sliced_generation_ = net.generation();
}

template <int D>
void PairLoop<D>::rebalance_slices(int nt) {
  // Move the cuts so that each thread would have taken the mean time, the cost per pair taken as
  // even within each slice, and halfway there (it is not even: the cut moves the border's pairs).
  double total = 0.0, worst = 0.0;
  for (int t = 0; t < nt; ++t) total += slice_seconds_[t], worst = std::max(worst, slice_seconds_[t]);
  const double mean = total / nt;
  if (!cuts_pinned_ && mean > 0.0 && worst > (1.0 + kBalanceSlack) * mean) {
    std::vector<double> next(cut_at_);
    double before = 0.0;  // the time of the slices before t
    int t = 0;
    for (int k = 1; k < nt; ++k) {
      const double target = k * mean;
      while (t < nt - 1 && before + slice_seconds_[t] < target) before += slice_seconds_[t++];
      const double share = slice_seconds_[t] > 0.0 ? std::clamp((target - before) / slice_seconds_[t], 0.0, 1.0) : 0.5;
      const double even = cut_at_[t] + share * (cut_at_[t + 1] - cut_at_[t]);
      next[k] = cut_at_[k] + 0.5 * (even - cut_at_[k]);
    }
    for (int k = 1; k < nt; ++k) next[k] = std::clamp(next[k], next[k - 1], 1.0);
    cut_at_ = next;
    sliced_for_ = 0;  // cut again at the next evaluation
  }
  std::fill(slice_seconds_.begin(), slice_seconds_.end(), 0.0);
  timed_evaluations_ = 0;
}

template <int D>
template <int ND>
void PairLoop<D>::evaluate(const State<D>& s, ContactNetwork<D>& net, Evaluation mode) {
  run<ND, false>(s, net, mode, nullptr);
}

template <int D>
template <int ND>
void PairLoop<D>::evaluate_region(const State<D>& s, ContactNetwork<D>& net, const Region& region, Evaluation mode) {
  if (mode == Evaluation::kFull) throw std::logic_error("engine: a region's evaluation settles (FIRE's steps)");
  run<ND, true>(s, net, mode, &region);
}

// One function, though long: with the per-pair work in a function of its own (always inlined) and
// the gather in another, a frictional compaction of 300 spheres took 2.5 % more instructions
// (callgrind: 6.08e9 against 5.93e9), the pair loop being most of every FIRE step; as a lambda
// shared with the region's loop, 10^4 frictional spheres took 4.4 % more (cachegrind). A region's
// evaluation (kRegion) is the same loop over the region's list of pairs; on threads each takes a
// contiguous part of that list and every contribution goes through pair_g_, gathered per member in
// pair order: the serial sums' order, so the same bits on any thread count.
template <int D>
template <int ND, bool kRegion>
void PairLoop<D>::run(const State<D>& s, ContactNetwork<D>& net, Evaluation mode, const Region* region) {
  const int n = s.size();
  auto& pairs = net.pairs;
  auto& ev = net.ev;
  auto& ref = net.ref;
  const bool frictional = scene_.frictional;
  const NormalLaw& law = scene_.law;
  const std::size_t np = pairs.size();
  if (net.inc_off.size() != static_cast<std::size_t>(n) + 1 || net.inc.size() != 2 * np) {
    net.build_incidence(n);
    sliced_for_ = 0;
  }
  const int nt = (kRegion ? parallel_region(region->pairs.size()) : parallel(np)) ? scene_.threads : 1;
  if (!kRegion && (sliced_for_ != nt || sliced_generation_ != net.generation())) cut_slices(net, n, nt);
  const bool settle = mode != Evaluation::kFull;
  const bool need_stiffness = mode == Evaluation::kFull || mode == Evaluation::kSettle;
  const bool lean = settle && !need_stiffness;
  net.stale = lean;
  const bool bare = mode == Evaluation::kBare && !frictional;
  if constexpr (kRegion) {
    if (g.size() != static_cast<long>(n) * ND || pair_active_.size() != np)
      throw std::logic_error("engine: a region evaluated before the whole network");
  }
  g.resize(static_cast<long>(n) * ND);
  connected.resize(n);
  if (nt > 1) pair_g_.resize(np * 2 * ND);
  pair_active_.resize(np);
  const std::size_t nblocks = (np + kReduceBlock - 1) / kReduceBlock;
  if constexpr (!kRegion) partials_.assign(nblocks, Partial{});
  // FIRE's steps time their slices (the same evaluation thousands of times); the others do not.
  const bool timed = !kRegion && nt > 1 && lean;
#pragma omp parallel num_threads(nt) if (nt > 1)
  {
    const int t = omp_get_thread_num();
    if constexpr (kRegion) {  // the members' forces are summed afresh (gathered on threads), the others' kept
      if (nt == 1)
        for (int i : region->particles) {
          g.template segment<ND>(static_cast<long>(i) * ND).setZero();
          connected[i] = 0;
        }
    } else {
      for (int i = static_cast<int>(static_cast<long>(n) * t / nt);
           i < static_cast<int>(static_cast<long>(n) * (t + 1) / nt); ++i) {
        g.template segment<ND>(static_cast<long>(i) * ND).setZero();
        connected[i] = 0;
      }
    }
#pragma omp barrier
    const double started = timed ? omp_get_wtime() : 0.0;
    Slice& sl = slices_[kRegion ? 0 : t];
    if constexpr (!kRegion) sl.tail.clear();
    // Positions k in the list of pairs: the network's own (k = p), or the region's.
    const std::size_t nr = kRegion ? region->pairs.size() : 0;
    const std::size_t lo = kRegion ? nr * t / nt : sl.lo, hi = kRegion ? nr * (t + 1) / nt : sl.hi;
    for (std::size_t k = lo; k < hi;) {
      const std::size_t b = k / kReduceBlock;
      const std::size_t end = std::min(hi, (b + 1) * kReduceBlock);
      const bool begun = k == b * kReduceBlock;  // this thread sums block b (else: its tail)
      Partial acc;
      for (; k < end; ++k) {
        const std::size_t p = kRegion ? region->pairs[k] : k;
        const Pair<D>& pr = pairs[p];
        auto& e = ev[p];
        const Vec<D> l = net.branch(s, pr);
        if (!lean) e.l = l;
        const double Ri = s.radius[pr.i], Rj = s.radius[pr.j];
        const double sum = Ri + Rj + law.eps;
        bool active = l.squaredNorm() < sum * sum;
        Rot<D> rho = Rot<D>::Zero();  // set when active
        ContactResponse<D> c;         // the response when active (else unused)
        if (active) {
          rho = net.rho_of(s, pr.i, pr.j);
          Vec<D> Delta = Vec<D>::Zero();
          Vec<D> ft_ref = Vec<D>::Zero();
          Rot<D> rho_ref = Rot<D>::Zero();
          // The normal as evaluate_contact takes it (l / |l|: the bits of l.normalized()), once.
          const double r = l.norm();
          const Vec<D> nn = l / r;
          // Without friction nothing reads a contact's reference (the force is the normal one
          // alone, rho is zero, and every call reloads the references from the state's contacts),
          // so the pair's Ref is not touched: at 125 000 spheres a frictionless FIRE step waited
          // on that load for about a tenth of this loop's time.
          if (frictional) {
            auto& rf = ref[p];
            if (!e.has_ref) {  // a contact born in this increment: its reference is where it was found
              e.has_ref = true;
              rf.ft.setZero();
              rf.l = l;
              rf.rho = rho;
            }
            Delta = (l - rf.l) - rot_cross<D>(rho - rf.rho, nn);
            ft_ref = rf.ft;
            rho_ref = rf.rho;
          }
          c = evaluate_contact_along<D>(law, scene_.mu, scene_.kt_ratio, r, nn, Ri, Rj, ft_ref, Delta, need_stiffness);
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
        pair_active_[p] = active;
        if (settle && !bare) {
          e.was_active = active;
          e.fn_prev = active ? c.fn : 0.0;
          if (frictional && !keep_history) {
            auto& rf = ref[p];
            if (active) {
              e.has_ref = true;
              rf.ft = c.ft;
              rf.l = l;
              rf.rho = rho;
            } else if (e.has_ref) {  // (a Ref without history is all zeros already)
              e.has_ref = false;
              rf = typename ContactNetwork<D>::Ref{};
            }
          }
        }
        if (!active) continue;  // the gather skips it (pair_active), as the direct sums do
        const Vec<D> f = c.force();
        if constexpr (!kRegion) {  // (a region's evaluation leaves the scalar sums stale)
          const PairTerms terms{c.fn,
                                c.overlap,
                                frictional ? 0.0 : law.energy(c.overlap),
                                frictional ? 0.0 : c.fn * c.fn * l.squaredNorm(),
                                f,
                                l};
          if (begun) acc.add(terms, frictional);
          else sl.tail.push_back(terms);
        }
        // B_i^T f and B_j^T f written out: (-f, R_i t) and (f, R_j t) with t = (n x)^T f = f x n,
        // the contact's moment arm per unit radius (the dense D x ND products were a fifth of a
        // FIRE step, most of it multiplications by the zeros of B). Each goes into g in its force
        // and its torque part: a 6-vector assembled on the stack from two 3-vectors was read back in
        // 16-byte halves straddling both writes, which the CPU cannot forward from its store buffer
        // (g + (-f) is g - f, the same bits).
        Rot<D> tq;  // (set and read only with rotations)
        if constexpr (ND > D) tq = cross_rot<D>(f, c.n);
        double* gp = nt > 1 ? pair_g_.data() + p * 2 * ND : nullptr;
        // Added here: a region's members (serial), else the particles this thread owns.
        if (kRegion ? nt == 1 && region->member[pr.i] != 0 : owned_[pr.i] != 0) {
          auto gs = g.template segment<ND>(static_cast<long>(pr.i) * ND);
          gs.template head<D>() -= f;
          if constexpr (ND > D) gs.template tail<R>() += Ri * tq;
          connected[pr.i] = 1;
        } else if (nt > 1 && (!kRegion || region->member[pr.i] != 0)) {  // (only members are gathered)
          Eigen::Map<Eigen::Matrix<double, ND, 1>> mi(gp);
          mi.template head<D>() = -f;
          if constexpr (ND > D) mi.template tail<R>() = Ri * tq;
        }
        if (kRegion ? nt == 1 && region->member[pr.j] != 0 : owned_[pr.j] != 0) {
          auto gs = g.template segment<ND>(static_cast<long>(pr.j) * ND);
          gs.template head<D>() += f;
          if constexpr (ND > D) gs.template tail<R>() += Rj * tq;
          connected[pr.j] = 1;
        } else if (nt > 1 && (!kRegion || region->member[pr.j] != 0)) {
          Eigen::Map<Eigen::Matrix<double, ND, 1>> mj(gp + ND);
          mj.template head<D>() = f;
          if constexpr (ND > D) mj.template tail<R>() = Rj * tq;
        }
      }
      if (!kRegion && begun) partials_[b] = acc;
    }
    if (timed) slice_seconds_[t] += omp_get_wtime() - started;
    if (nt > 1) {
      // The particles whose pairs more than one thread evaluated: the shared ones, or every member.
      const std::vector<int>& gathered = kRegion ? region->particles : shared_;
#pragma omp barrier
#pragma omp for schedule(static)
      for (std::size_t k = 0; k < gathered.size(); ++k) {
        const int i = gathered[k];
        Eigen::Matrix<double, ND, 1> gi = Eigen::Matrix<double, ND, 1>::Zero();
        std::uint8_t any = 0;
        for (int q = net.inc_off[i]; q < net.inc_off[i + 1]; ++q) {
          const int code = net.inc[q];
          if (!pair_active_[code >> 1]) continue;  // its pair_g is stale: it adds nothing
          any = 1;
          gi += Eigen::Map<const Eigen::Matrix<double, ND, 1>>(
              pair_g_.data() + static_cast<std::size_t>(code >> 1) * 2 * ND + (code & 1) * ND);
        }
        g.template segment<ND>(static_cast<long>(i) * ND) = gi;
        connected[i] = any;
      }
    }
  }
  if constexpr (kRegion) return;  // the scalar sums stay those of the last whole evaluation
  if (timed && ++timed_evaluations_ >= kBalanceEvery) rebalance_slices(nt);
  // The blocks begun by an earlier thread, finished in pair order.
  for (int t = 1; t < nt; ++t) {
    const Slice& sl = slices_[t];
    if (sl.lo % kReduceBlock == 0) continue;
    Partial& acc = partials_[sl.lo / kReduceBlock];
    for (const PairTerms& terms : sl.tail) acc.add(terms, frictional);
  }
  sigmaV.setZero();
  double sum_fn = 0.0, sum_ov = 0.0, noise2 = 0.0;
  energy = 0.0;
  n_active = 0;
  for (const Partial& a : partials_) {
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

template class PairLoop<2>;
template class PairLoop<3>;
template void PairLoop<2>::evaluate<2>(const State<2>&, ContactNetwork<2>&, Evaluation);
template void PairLoop<2>::evaluate<3>(const State<2>&, ContactNetwork<2>&, Evaluation);
template void PairLoop<3>::evaluate<3>(const State<3>&, ContactNetwork<3>&, Evaluation);
template void PairLoop<3>::evaluate<6>(const State<3>&, ContactNetwork<3>&, Evaluation);
template void PairLoop<2>::evaluate_region<2>(const State<2>&, ContactNetwork<2>&, const Region&, Evaluation);
template void PairLoop<2>::evaluate_region<3>(const State<2>&, ContactNetwork<2>&, const Region&, Evaluation);
template void PairLoop<3>::evaluate_region<3>(const State<3>&, ContactNetwork<3>&, const Region&, Evaluation);
template void PairLoop<3>::evaluate_region<6>(const State<3>&, ContactNetwork<3>&, const Region&, Evaluation);

}  // namespace granular::mechanics::engine
