// sphdem — OpenMP helpers. Every loop over particles runs through these; each solver has its own
// thread count (no global setting is changed).
#pragma once
#include <atomic>
#include <chrono>
#include <exception>
#include <mutex>
#ifdef _OPENMP
#include <omp.h>
#endif

namespace sphdem {
inline int resolve_threads(int requested) {
#ifdef _OPENMP
  return requested > 0 ? requested : omp_get_max_threads();
#else
  (void)requested;
  return 1;
#endif
}
// Threads for a light loop over n elements (a copy, a scan): below about two thousand elements a
// parallel region costs more than it saves, so such loops stay on one thread. (At 16384, a bed of
// 10k grains ran its light loops on one thread while the other waited: 2 threads were no faster
// than one.)
inline int threads_for(long long n, int nt) { return n < 2048 ? 1 : nt; }

// Part `part` of `parts` of [0, n) as `omp for schedule(static)` splits it (libgomp: the first
// n % parts parts one element longer), for a region that must work on the same elements as those
// loops: [b, e).
inline void static_part(long long n, int part, int parts, long long& b, long long& e) {
  const long long q = n / parts, r = n % parts;
  b = part * q + (part < r ? part : r);
  e = b + q + (part < r ? 1 : 0);
}
// An exception may not leave an OpenMP region (the runtime terminates the process, the host's
// with it): where a region's work can throw (its scratch grows: std::bad_alloc), each part between
// its barriers runs through run(), which catches the exception; the threads skip the parts after
// one failed (they still meet at the barriers), and rethrow() raises the first after the region.
class RegionFailure {
 public:
  template <class F>
  void run(F&& f) noexcept {
    if (failed()) return;
    try {
      f();
    } catch (...) {
      std::lock_guard<std::mutex> lock(m_);
      if (!ep_) ep_ = std::current_exception();
      failed_.store(true, std::memory_order_relaxed);
    }
  }
  bool failed() const { return failed_.load(std::memory_order_relaxed); }
  void rethrow() {
    if (ep_) std::rethrow_exception(ep_);
  }

 private:
  std::atomic<bool> failed_{false};
  std::mutex m_;
  std::exception_ptr ep_;
};
// The most threads a loop with a fixed-size table of per-thread parts uses (the work splits, the
// packs' two-pass fills): a larger request runs such loops on this many threads.
constexpr int kMaxTeam = 64;
inline int team_for_split(int nt) { return nt < kMaxTeam ? nt : kMaxTeam; }
// The shares of a loop's work that its contiguous parts take (balanced_first, split_by_cost),
// learned from the threads' own times: each thread times its part, and a part that took longer per
// unit of work than the others (its core slower or busier: a hybrid CPU, a shared host) is given
// less work the next time. Equal shares until a first timing, and whenever the thread count
// changes. A loop's results never depend on its split (each item is computed by one thread alone).
class SplitShares {
 public:
  // the share of the work before part `part` of `parts` (0 for the first, 1 past the last)
  double before(int part, int parts) const {
    if (parts != parts_ || part <= 0) return part <= 0 ? 0.0 : static_cast<double>(part) / parts;
    if (part >= parts) return 1.0;
    return cum_[part];
  }
  // by each thread after its part (the time from the split to the end of its part)
  void record(int part, double seconds) {
    if (part >= 0 && part < kCap) sec_[part] = seconds;
  }
  // equal shares only (no learning: threadShares equal)
  void set_fixed(bool f) {
    fixed_ = f;
    if (f) parts_ = 0;
  }
  // once after the loop, from the times recorded
  void update(int parts) {
    if (fixed_ || parts < 2 || parts > kCap) return;
    if (parts != parts_) {
      parts_ = parts;
      for (int t = 0; t < parts; ++t) share_[t] = 1.0 / parts;
    } else {
      // the work per second of each part, then half way from the shares to those proportions
      // (the timings are noisy); no part below a quarter of an equal share
      double v[kCap], vs = 0, tmax = 0;
      for (int t = 0; t < parts; ++t) tmax = sec_[t] > tmax ? sec_[t] : tmax;
      if (!(tmax > 2e-5)) return;  // (too short a loop to tell the cores apart)
      for (int t = 0; t < parts; ++t) {
        v[t] = share_[t] / (sec_[t] > 1e-3 * tmax ? sec_[t] : 1e-3 * tmax);
        vs += v[t];
      }
      const double floor = 0.25 / parts;
      double rest = 0, held = 0;  // (the shares above the floor, and the room left to them)
      for (int t = 0; t < parts; ++t) {
        share_[t] = 0.5 * share_[t] + 0.5 * v[t] / vs;  // (these sum to 1)
        if (share_[t] > floor) rest += share_[t];
        else held += floor;
      }
      for (int t = 0; t < parts; ++t) share_[t] = share_[t] > floor ? share_[t] * (1.0 - held) / rest : floor;
    }
    double c = 0;
    for (int t = 0; t < parts; ++t) {
      cum_[t] = c;
      c += share_[t];
    }
  }
  // the current share of part t (for reports)
  double share(int part) const { return parts_ > 0 && part < parts_ ? share_[part] : 0.0; }

 private:
  static constexpr int kCap = kMaxTeam;
  int parts_ = 0;
  bool fixed_ = false;
  double share_[kCap] = {}, cum_[kCap] = {}, sec_[kCap] = {};
};
inline double wall_seconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

// The first item of part `part` of `parts` contiguous ranges of items [0, n) with equal shares of
// work (or the shares `sh` holds), where items [0, i) cost cost_before(i) (a non-decreasing prefix
// sum, such as a CSR start array) plus per_item each. The pair loops split their particles so
// instead of handing out dynamic chunks: the same thread then works on the same particles in every
// pass of a step and in the next steps, while their data stays in its core's cache.
template <class Prefix>
inline long long balanced_first(Prefix&& cost_before, long long n, long long per_item, int part, int parts,
                                const SplitShares* sh = nullptr) {
  if (part <= 0) return 0;
  if (part >= parts) return n;
  const long long total = static_cast<long long>(cost_before(n)) + per_item * n;
  const double frac = sh ? sh->before(part, parts) : static_cast<double>(part) / parts;
  const long long target = static_cast<long long>(static_cast<double>(total) * frac);
  long long lo = 0, hi = n;  // the first i whose cost before it reaches the target
  while (lo < hi) {
    const long long mid = lo + (hi - lo) / 2;
    if (static_cast<long long>(cost_before(mid)) + per_item * mid < target) lo = mid + 1;
    else hi = mid;
  }
  return lo;
}
// The same split from per-item costs, when no prefix sum is at hand: bounds[0 .. parts] (bounds[t]
// is balanced_first's part t), found in one serial pass (parts <= kMaxTeam).
template <class Cost>
inline void split_by_cost(long long n, int parts, Cost&& cost, long long* bounds, const SplitShares* sh = nullptr) {
  long long total = 0;
  for (long long i = 0; i < n; ++i) total += cost(i);
  bounds[0] = 0;
  long long acc = 0, i = 0;
  for (int t = 1; t < parts; ++t) {
    const double frac = sh ? sh->before(t, parts) : static_cast<double>(t) / parts;
    const long long target = static_cast<long long>(static_cast<double>(total) * frac);
    while (i < n && acc < target) acc += cost(i++);
    bounds[t] = i;
  }
  bounds[parts] = n;
}
inline int omp_thread() {
#ifdef _OPENMP
  return omp_get_thread_num();
#else
  return 0;
#endif
}
inline int omp_threads() {  // the threads of the enclosing parallel region
#ifdef _OPENMP
  return omp_get_num_threads();
#else
  return 1;
#endif
}
}  // namespace sphdem

