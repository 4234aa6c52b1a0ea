// sphdem — neighbour filtering for the gather loops: from the contiguous candidate ranges of the
// cell grid, keep the slots within the pair cut-off r < 2 max(h_a, h_b) (self excluded). The
// compressed list is then processed by a branch-free, vectorisable interaction loop. With AVX-512
// the distance test runs 8 candidates at a time.
#pragma once
#include <cstdint>
#include <vector>

#ifdef __AVX512F__
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"  // GCC 12 false positive in avx512fintrin.h
#include <immintrin.h>
#pragma GCC diagnostic pop
#endif

namespace sphdem {

// Appends to out (which must have room for e - b more entries) and returns the new count.
// ExcludeZero drops candidates at distance 0 (the particle itself in a gather over its own set).
template <bool ExcludeZero = true>
inline int filter_range(const double* __restrict x, const double* __restrict y, const double* __restrict z,
                        const double* __restrict hh4, std::int32_t b, std::int32_t e, double xa, double ya,
                        double za, double ha4, std::int32_t* __restrict out, int n) {
  std::int32_t k = b;
#ifdef __AVX512F__
  const __m512d vxa = _mm512_set1_pd(xa), vya = _mm512_set1_pd(ya), vza = _mm512_set1_pd(za);
  const __m512d vh = _mm512_set1_pd(ha4), zero = _mm512_setzero_pd();
  const __m256i iota = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
  for (; k + 8 <= e; k += 8) {
    const __m512d dx = _mm512_sub_pd(vxa, _mm512_loadu_pd(x + k));
    const __m512d dy = _mm512_sub_pd(vya, _mm512_loadu_pd(y + k));
    const __m512d dz = _mm512_sub_pd(vza, _mm512_loadu_pd(z + k));
    const __m512d r2 = _mm512_fmadd_pd(dz, dz, _mm512_fmadd_pd(dy, dy, _mm512_mul_pd(dx, dx)));
    const __m512d c = _mm512_max_pd(vh, _mm512_loadu_pd(hh4 + k));
    const __mmask8 m = ExcludeZero ? (_mm512_cmp_pd_mask(r2, c, _CMP_LT_OQ) & _mm512_cmp_pd_mask(r2, zero, _CMP_GT_OQ))
                                   : _mm512_cmp_pd_mask(r2, c, _CMP_LT_OQ);
    const __m256i ids = _mm256_add_epi32(_mm256_set1_epi32(k), iota);
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(out + n), _mm256_maskz_compress_epi32(m, ids));
    n += __builtin_popcount(static_cast<unsigned>(m));
  }
  // the last 1..7 candidates: masked loads (no scalar tail; a range holds ~11). A separate step
  // rather than a mask in every iteration: that form measured 4 % slower on the dam break.
  if (k < e) {
    const __mmask8 lm = static_cast<__mmask8>((1u << (e - k)) - 1u);
    const __m512d dx = _mm512_sub_pd(vxa, _mm512_maskz_loadu_pd(lm, x + k));
    const __m512d dy = _mm512_sub_pd(vya, _mm512_maskz_loadu_pd(lm, y + k));
    const __m512d dz = _mm512_sub_pd(vza, _mm512_maskz_loadu_pd(lm, z + k));
    const __m512d r2 = _mm512_fmadd_pd(dz, dz, _mm512_fmadd_pd(dy, dy, _mm512_mul_pd(dx, dx)));
    const __m512d c = _mm512_max_pd(vh, _mm512_maskz_loadu_pd(lm, hh4 + k));
    const __mmask8 m = ExcludeZero ? (_mm512_mask_cmp_pd_mask(lm, r2, c, _CMP_LT_OQ) & _mm512_cmp_pd_mask(r2, zero, _CMP_GT_OQ))
                                   : _mm512_mask_cmp_pd_mask(lm, r2, c, _CMP_LT_OQ);
    const __m256i ids = _mm256_add_epi32(_mm256_set1_epi32(k), iota);
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(out + n), _mm256_maskz_compress_epi32(m, ids));
    n += __builtin_popcount(static_cast<unsigned>(m));
    k = e;
  }
#endif
  for (; k < e; ++k) {
    const double dx = xa - x[k], dy = ya - y[k], dz = za - z[k];
    const double r2 = dx * dx + dy * dy + dz * dz;
    const double c = ha4 > hh4[k] ? ha4 : hh4[k];
    out[n] = k;
    n += ExcludeZero ? ((r2 < c) & (r2 > 0.0)) : (r2 < c);
  }
  return n;
}

// Same with one cut-off for every candidate (r^2 < cut2), self not excluded.
inline int filter_range_const(const double* __restrict x, const double* __restrict y, const double* __restrict z,
                              std::int32_t b, std::int32_t e, double xa, double ya, double za, double cut2,
                              std::int32_t* __restrict out, int n) {
  std::int32_t k = b;
#ifdef __AVX512F__
  const __m512d vxa = _mm512_set1_pd(xa), vya = _mm512_set1_pd(ya), vza = _mm512_set1_pd(za);
  const __m512d vc = _mm512_set1_pd(cut2);
  const __m256i iota = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
  for (; k + 8 <= e; k += 8) {
    const __m512d dx = _mm512_sub_pd(vxa, _mm512_loadu_pd(x + k));
    const __m512d dy = _mm512_sub_pd(vya, _mm512_loadu_pd(y + k));
    const __m512d dz = _mm512_sub_pd(vza, _mm512_loadu_pd(z + k));
    const __m512d r2 = _mm512_fmadd_pd(dz, dz, _mm512_fmadd_pd(dy, dy, _mm512_mul_pd(dx, dx)));
    const __mmask8 m = _mm512_cmp_pd_mask(r2, vc, _CMP_LT_OQ);
    const __m256i ids = _mm256_add_epi32(_mm256_set1_epi32(k), iota);
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(out + n), _mm256_maskz_compress_epi32(m, ids));
    n += __builtin_popcount(static_cast<unsigned>(m));
  }
  if (k < e) {
    const __mmask8 lm = static_cast<__mmask8>((1u << (e - k)) - 1u);
    const __m512d dx = _mm512_sub_pd(vxa, _mm512_maskz_loadu_pd(lm, x + k));
    const __m512d dy = _mm512_sub_pd(vya, _mm512_maskz_loadu_pd(lm, y + k));
    const __m512d dz = _mm512_sub_pd(vza, _mm512_maskz_loadu_pd(lm, z + k));
    const __m512d r2 = _mm512_fmadd_pd(dz, dz, _mm512_fmadd_pd(dy, dy, _mm512_mul_pd(dx, dx)));
    const __mmask8 m = _mm512_mask_cmp_pd_mask(lm, r2, vc, _CMP_LT_OQ);
    const __m256i ids = _mm256_add_epi32(_mm256_set1_epi32(k), iota);
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(out + n), _mm256_maskz_compress_epi32(m, ids));
    n += __builtin_popcount(static_cast<unsigned>(m));
    k = e;
  }
#endif
  for (; k < e; ++k) {
    const double dx = xa - x[k], dy = ya - y[k], dz = za - z[k];
    out[n] = k;
    n += (dx * dx + dy * dy + dz * dz < cut2);
  }
  return n;
}

// Per-thread scratch for neighbour lists (kept by the solver: no allocation in the step).
// One cache line at least per thread: the vectors' headers are written in the loops (false sharing).
struct alignas(64) NeighbourScratch {
  std::vector<std::int32_t> idx;
  std::vector<std::int32_t> out;  // a list build's entries found by this thread
  void ensure(std::size_t n) {
    if (idx.size() < n + 8) idx.resize(2 * n + 64);
  }
};

}  // namespace sphdem
