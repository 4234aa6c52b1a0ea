// sphdem — OpenMP helpers. Every loop over particles runs through these; each solver has its own
// thread count (no global setting is changed).
#pragma once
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
// The most threads a loop with a fixed-size table of per-thread parts uses (the work splits, the
// packs' two-pass fills): a larger request runs such loops on this many threads.
constexpr int kMaxTeam = 64;
inline int team_for_split(int nt) { return nt < kMaxTeam ? nt : kMaxTeam; }
// The first item of part `part` of `parts` contiguous ranges of items [0, n) with equal shares of
// work, where items [0, i) cost cost_before(i) (a non-decreasing prefix sum, such as a CSR start
// array) plus per_item each. The pair loops split their particles so instead of handing out
// dynamic chunks: the same thread then works on the same particles in every pass of a step and in
// the next steps, while their data stays in its core's cache.
template <class Prefix>
inline long long balanced_first(Prefix&& cost_before, long long n, long long per_item, int part, int parts) {
  if (part <= 0) return 0;
  if (part >= parts) return n;
  const long long total = static_cast<long long>(cost_before(n)) + per_item * n;
  const long long target = static_cast<long long>(static_cast<double>(total) * part / parts);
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
inline void split_by_cost(long long n, int parts, Cost&& cost, long long* bounds) {
  long long total = 0;
  for (long long i = 0; i < n; ++i) total += cost(i);
  bounds[0] = 0;
  long long acc = 0, i = 0;
  for (int t = 1; t < parts; ++t) {
    const long long target = static_cast<long long>(static_cast<double>(total) * t / parts);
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

