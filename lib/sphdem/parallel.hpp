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
// Threads for a light loop over n elements (a copy, a scan): below a few thousand elements a
// parallel region costs more than it saves, so such loops stay on one thread.
inline int threads_for(long long n, int nt) { return n < 16384 ? 1 : nt; }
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

