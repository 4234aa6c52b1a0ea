// sphdem — neighbour filtering for the gather loops: from the contiguous candidate ranges of the
// cell grid, keep the slots within the pair cut-off r < 2 max(h_a, h_b) (self excluded). The
// compressed list is then processed by a branch-free, vectorisable interaction loop. With AVX-512
// or AVX2 the distance test runs 8 candidates at a time (AVX2: two 4-wide tests and a permutation
// from a table in place of the compress instruction).
#pragma once
#include <cstdint>
#include <cstring>
#include <new>
#include <vector>

#if defined(__AVX512F__) || (defined(__AVX2__) && defined(__FMA__))
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"  // GCC 12 false positive in avx512fintrin.h
#include <immintrin.h>
#pragma GCC diagnostic pop
#endif

namespace sphdem {

namespace detail {
// the pair cut-off of a block: max(ha4, hh4[k]), or the min (MinCut)
#ifdef __AVX512F__
template <bool MinCut>
inline __m512d cut(__m512d a, __m512d b) {
  if constexpr (MinCut) return _mm512_min_pd(a, b);
  else return _mm512_max_pd(a, b);
}
#elif defined(__AVX2__) && defined(__FMA__)
template <bool MinCut>
inline __m256d cut(__m256d a, __m256d b) {
  if constexpr (MinCut) return _mm256_min_pd(a, b);
  else return _mm256_max_pd(a, b);
}
#endif
}  // namespace detail

#if !defined(__AVX512F__) && defined(__AVX2__) && defined(__FMA__)
namespace detail {
// AVX2 has no compress instruction: for each 8-bit mask of kept candidates, the permutation that
// moves the kept lanes to the front (an 8 KiB table, computed at compile time).
struct CompressTable {
  alignas(32) std::int32_t perm[256][8];
  constexpr CompressTable() : perm{} {
    for (int m = 0; m < 256; ++m) {
      int n = 0;
      for (int l = 0; l < 8; ++l)
        if (m & (1 << l)) perm[m][n++] = l;
      for (; n < 8; ++n) perm[m][n] = 0;
    }
  }
};
inline constexpr CompressTable compress_table{};

// Writes the candidate ids k .. k+7 whose bit is set in m to out[n..] (8 entries written), and
// returns the new count.
inline int compress8(unsigned m, std::int32_t k, std::int32_t* __restrict out, int n) {
  const __m256i iota = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
  const __m256i perm = _mm256_load_si256(reinterpret_cast<const __m256i*>(compress_table.perm[m]));
  const __m256i ids = _mm256_add_epi32(_mm256_set1_epi32(k), _mm256_permutevar8x32_epi32(iota, perm));
  _mm256_storeu_si256(reinterpret_cast<__m256i*>(out + n), ids);
  return n + __builtin_popcount(m);
}

// r^2 of four candidates from (xa, ya, za).
inline __m256d r2_4(__m256d xa, __m256d ya, __m256d za, const double* x, const double* y, const double* z) {
  const __m256d dx = _mm256_sub_pd(xa, _mm256_loadu_pd(x));
  const __m256d dy = _mm256_sub_pd(ya, _mm256_loadu_pd(y));
  const __m256d dz = _mm256_sub_pd(za, _mm256_loadu_pd(z));
  return _mm256_fmadd_pd(dz, dz, _mm256_fmadd_pd(dy, dy, _mm256_mul_pd(dx, dx)));
}
// The same for the last 1..7 candidates of a range: lanes at or past 'rem' are not read (their
// mask bits are cleared by tail_bits).
inline __m256i lanes(int rem, int first) {
  return _mm256_cmpgt_epi64(_mm256_set1_epi64x(rem), _mm256_setr_epi64x(first, first + 1, first + 2, first + 3));
}
inline __m256d r2_4m(__m256d xa, __m256d ya, __m256d za, const double* x, const double* y, const double* z, __m256i lm) {
  const __m256d dx = _mm256_sub_pd(xa, _mm256_maskload_pd(x, lm));
  const __m256d dy = _mm256_sub_pd(ya, _mm256_maskload_pd(y, lm));
  const __m256d dz = _mm256_sub_pd(za, _mm256_maskload_pd(z, lm));
  return _mm256_fmadd_pd(dz, dz, _mm256_fmadd_pd(dy, dy, _mm256_mul_pd(dx, dx)));
}
inline unsigned tail_bits(int rem) { return (1u << rem) - 1u; }
// The kept bits of 8 candidates from their two 4-wide tests r2 < cut (and r2 > 0: ExcludeZero).
template <bool ExcludeZero>
inline unsigned keep8(__m256d r2a, __m256d r2b, __m256d ca, __m256d cb) {
  __m256d ka = _mm256_cmp_pd(r2a, ca, _CMP_LT_OQ), kb = _mm256_cmp_pd(r2b, cb, _CMP_LT_OQ);
  if constexpr (ExcludeZero) {
    const __m256d zero = _mm256_setzero_pd();
    ka = _mm256_and_pd(ka, _mm256_cmp_pd(r2a, zero, _CMP_GT_OQ));
    kb = _mm256_and_pd(kb, _mm256_cmp_pd(r2b, zero, _CMP_GT_OQ));
  }
  return static_cast<unsigned>(_mm256_movemask_pd(ka)) | (static_cast<unsigned>(_mm256_movemask_pd(kb)) << 4);
}
}  // namespace detail
#endif

// The kept/dropped bits of every candidate a filter tested, a byte per block of up to 8 candidates
// in the order tested, so that a second pass over the same candidates (the same query point, the
// same cut-offs, the same cell ranges) rebuilds the same neighbour list without the distance tests:
// the continuity pass records, the momentum pass replays (~45 bytes per particle, where the list
// itself would take ~300).
struct NoRecord {
  inline void operator()(unsigned) const {}
};
struct MaskWriter {
  std::uint8_t* p;
  inline void operator()(unsigned m) { *p++ = static_cast<std::uint8_t>(m); }
};
// Blocks a filter over [b, e) records.
inline std::int32_t mask_blocks(std::int32_t b, std::int32_t e) { return (e - b + 7) >> 3; }

// Writes the ids k + l of the set bits l of m (8 bits) to out[n..] and returns the new count; out
// must have room for 8 entries past n.
inline int compress_ids(unsigned m, std::int32_t k, std::int32_t* __restrict out, int n) {
#ifdef __AVX512F__
  const __m256i ids = _mm256_add_epi32(_mm256_set1_epi32(k), _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7));
  _mm256_storeu_si256(reinterpret_cast<__m256i*>(out + n), _mm256_maskz_compress_epi32(static_cast<__mmask8>(m), ids));
  return n + __builtin_popcount(m);
#elif defined(__AVX2__) && defined(__FMA__)
  return detail::compress8(m, k, out, n);
#else
  for (int l = 0; l < 8; ++l) {
    out[n] = k + l;
    n += (m >> l) & 1u;
  }
  return n;
#endif
}

// The neighbour list a recording filter_range call built over [b, e), from its masks (advances rd).
inline int replay_range(const std::uint8_t*& rd, std::int32_t b, std::int32_t e, std::int32_t* __restrict out, int n) {
#ifdef __AVX512F__
  // (the block's ids advanced by 8 in a register, the mask byte read once)
  __m256i ids = _mm256_add_epi32(_mm256_set1_epi32(b), _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7));
  const __m256i eight = _mm256_set1_epi32(8);
  const std::uint8_t* p = rd;
  for (std::int32_t k = b; k < e; k += 8) {
    const unsigned m = *p++;
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(out + n), _mm256_maskz_compress_epi32(static_cast<__mmask8>(m), ids));
    n += __builtin_popcount(m);
    ids = _mm256_add_epi32(ids, eight);
  }
  rd = p;
#else
  for (std::int32_t k = b; k < e; k += 8) n = compress_ids(*rd++, k, out, n);
#endif
  return n;
}

// Appends to out (which must have room for e - b + 8 more entries: blocks are stored 8 wide) and
// returns the new count.
// ExcludeZero drops candidates at distance 0 (the particle itself in a gather over its own set).
// MinCut: the cut-off is min(ha4, hh4[k]) instead of the max, so that an array holding +inf for the
// candidates wanted and -1 for the others filters by the query's own support and by kind at once.
// rec(m) receives the kept bits of each block of 8 candidates, the last one of the range shorter
// (see MaskWriter).
// ConstCut: the cut-off is ha4 for every candidate (one smoothing length; hh4 is not read and may
// be null).
// FromH: hh4 holds the candidates' smoothing lengths h, and their cut-offs are (2 h + skin)^2, as
// filter_cut2 gives them (the packs hold no array of the squares).
// FluidOnly: the cut-off is ha4, and only the candidates whose kind[k] >= 0 (the packs' source
// index: fluid, not wall) are kept; hh4 is not read.
template <bool ExcludeZero = true, bool MinCut = false, bool ConstCut = false, class Rec = NoRecord, bool FromH = false,
          bool FluidOnly = false>
inline int filter_range(const double* __restrict x, const double* __restrict y, const double* __restrict z,
                        const double* __restrict hh4, std::int32_t b, std::int32_t e, double xa, double ya,
                        double za, double ha4, std::int32_t* __restrict out, int n, Rec&& rec = Rec(),
                        double skin = 0.0, const std::int32_t* __restrict kind = nullptr) {
  static_assert(!(FluidOnly && (MinCut || FromH)), "filter_range: FluidOnly takes the constant cut-off");
  constexpr bool Const = ConstCut || FluidOnly;
  std::int32_t k = b;
#ifdef __AVX512F__
  const __m512d vxa = _mm512_set1_pd(xa), vya = _mm512_set1_pd(ya), vza = _mm512_set1_pd(za);
  const __m512d vh = _mm512_set1_pd(ha4), zero = _mm512_setzero_pd();
  const __m512d vtwo = _mm512_set1_pd(2.0), vskin = _mm512_set1_pd(skin);
  auto own = [&](__m512d hv) {  // a block's own cut-offs
    if constexpr (FromH) {
      const __m512d t = _mm512_fmadd_pd(vtwo, hv, vskin);
      return _mm512_mul_pd(t, t);
    } else {
      return hv;
    }
  };
  const __m256i iota = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
  for (; k + 8 <= e; k += 8) {
    const __m512d dx = _mm512_sub_pd(vxa, _mm512_loadu_pd(x + k));
    const __m512d dy = _mm512_sub_pd(vya, _mm512_loadu_pd(y + k));
    const __m512d dz = _mm512_sub_pd(vza, _mm512_loadu_pd(z + k));
    const __m512d r2 = _mm512_fmadd_pd(dz, dz, _mm512_fmadd_pd(dy, dy, _mm512_mul_pd(dx, dx)));
    const __m512d c = Const ? vh : detail::cut<MinCut>(vh, own(_mm512_loadu_pd(hh4 + k)));
    __mmask8 m = ExcludeZero ? (_mm512_cmp_pd_mask(r2, c, _CMP_LT_OQ) & _mm512_cmp_pd_mask(r2, zero, _CMP_GT_OQ))
                             : _mm512_cmp_pd_mask(r2, c, _CMP_LT_OQ);
    if constexpr (FluidOnly)
      m &= static_cast<__mmask8>(_mm512_mask_cmpge_epi32_mask(
          0xFF, _mm512_castsi256_si512(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(kind + k))), _mm512_setzero_si512()));
    rec(static_cast<unsigned>(m));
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
    const __m512d c = Const ? vh : detail::cut<MinCut>(vh, own(_mm512_maskz_loadu_pd(lm, hh4 + k)));
    __mmask8 m = ExcludeZero ? (_mm512_mask_cmp_pd_mask(lm, r2, c, _CMP_LT_OQ) & _mm512_cmp_pd_mask(r2, zero, _CMP_GT_OQ))
                             : _mm512_mask_cmp_pd_mask(lm, r2, c, _CMP_LT_OQ);
    if constexpr (FluidOnly)
      m &= static_cast<__mmask8>(_mm512_mask_cmpge_epi32_mask(lm, _mm512_maskz_loadu_epi32(lm, kind + k), _mm512_setzero_si512()));
    rec(static_cast<unsigned>(m));
    const __m256i ids = _mm256_add_epi32(_mm256_set1_epi32(k), iota);
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(out + n), _mm256_maskz_compress_epi32(m, ids));
    n += __builtin_popcount(static_cast<unsigned>(m));
    k = e;
  }
#elif defined(__AVX2__) && defined(__FMA__)
  // 8 candidates at a time
  const __m256d vxa = _mm256_set1_pd(xa), vya = _mm256_set1_pd(ya), vza = _mm256_set1_pd(za);
  const __m256d vh = _mm256_set1_pd(ha4);
  const __m256d vtwo = _mm256_set1_pd(2.0), vskin = _mm256_set1_pd(skin);
  auto own = [&](__m256d hv) {  // a block's own cut-offs
    if constexpr (FromH) {
      const __m256d t = _mm256_fmadd_pd(vtwo, hv, vskin);
      return _mm256_mul_pd(t, t);
    } else {
      return hv;
    }
  };
  for (; k + 8 <= e; k += 8) {
    const __m256d r2a = detail::r2_4(vxa, vya, vza, x + k, y + k, z + k);
    const __m256d r2b = detail::r2_4(vxa, vya, vza, x + k + 4, y + k + 4, z + k + 4);
    const __m256d ca = Const ? vh : detail::cut<MinCut>(vh, own(_mm256_loadu_pd(hh4 + k)));
    const __m256d cb = Const ? vh : detail::cut<MinCut>(vh, own(_mm256_loadu_pd(hh4 + k + 4)));
    unsigned m = detail::keep8<ExcludeZero>(r2a, r2b, ca, cb);
    if constexpr (FluidOnly)
      m &= static_cast<unsigned>(_mm256_movemask_ps(_mm256_castsi256_ps(_mm256_cmpgt_epi32(
          _mm256_loadu_si256(reinterpret_cast<const __m256i*>(kind + k)), _mm256_set1_epi32(-1)))));
    rec(m);
    n = detail::compress8(m, k, out, n);
  }
  // the last 1..7 candidates with masked loads, as for AVX-512 (a range holds ~11)
  if (k < e) {
    const int rem = e - k;
    const __m256i la = detail::lanes(rem, 0), lb = detail::lanes(rem, 4);
    const __m256d r2a = detail::r2_4m(vxa, vya, vza, x + k, y + k, z + k, la);
    const __m256d r2b = detail::r2_4m(vxa, vya, vza, x + k + 4, y + k + 4, z + k + 4, lb);
    const __m256d ca = Const ? vh : detail::cut<MinCut>(vh, own(_mm256_maskload_pd(hh4 + k, la)));
    const __m256d cb = Const ? vh : detail::cut<MinCut>(vh, own(_mm256_maskload_pd(hh4 + k + 4, lb)));
    unsigned m = detail::keep8<ExcludeZero>(r2a, r2b, ca, cb) & detail::tail_bits(rem);
    if constexpr (FluidOnly) {
      const __m256i li = _mm256_cmpgt_epi32(_mm256_set1_epi32(rem), _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7));
      m &= static_cast<unsigned>(_mm256_movemask_ps(_mm256_castsi256_ps(_mm256_cmpgt_epi32(
          _mm256_maskload_epi32(kind + k, li), _mm256_set1_epi32(-1)))));
    }
    rec(m);
    n = detail::compress8(m, k, out, n);
    k = e;
  }
#endif
  for (; k < e; k += 8) {  // blocks of 8, as the vector forms, for the masks recorded
    unsigned m = 0;
    const std::int32_t kend = k + 8 < e ? k + 8 : e;
    for (std::int32_t l = k; l < kend; ++l) {
      const double dx = xa - x[l], dy = ya - y[l], dz = za - z[l];
      const double r2 = dx * dx + dy * dy + dz * dz;
      const double t = Const ? 0.0 : 2.0 * hh4[l] + skin, hk = Const ? 0.0 : FromH ? t * t : hh4[l];
      const double c = Const ? ha4 : MinCut ? (ha4 < hk ? ha4 : hk) : (ha4 > hk ? ha4 : hk);
      const unsigned keep = (ExcludeZero ? ((r2 < c) & (r2 > 0.0)) : (r2 < c)) & (FluidOnly ? kind[l] >= 0 : 1);
      m |= keep << (l - k);
      out[n] = l;
      n += keep;
    }
    rec(m);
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
#elif defined(__AVX2__) && defined(__FMA__)
  const __m256d vxa = _mm256_set1_pd(xa), vya = _mm256_set1_pd(ya), vza = _mm256_set1_pd(za);
  const __m256d vc = _mm256_set1_pd(cut2);
  for (; k + 8 <= e; k += 8) {
    const __m256d r2a = detail::r2_4(vxa, vya, vza, x + k, y + k, z + k);
    const __m256d r2b = detail::r2_4(vxa, vya, vza, x + k + 4, y + k + 4, z + k + 4);
    n = detail::compress8(detail::keep8<false>(r2a, r2b, vc, vc), k, out, n);
  }
  if (k < e) {
    const int rem = e - k;
    const __m256d r2a = detail::r2_4m(vxa, vya, vza, x + k, y + k, z + k, detail::lanes(rem, 0));
    const __m256d r2b = detail::r2_4m(vxa, vya, vza, x + k + 4, y + k + 4, z + k + 4, detail::lanes(rem, 4));
    n = detail::compress8(detail::keep8<false>(r2a, r2b, vc, vc) & detail::tail_bits(rem), k, out, n);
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

// The grains' contact list search over one range [b, e): the candidates q whose key is above the
// grain's own (kown: the other grain lists the pair) and that are closer than r_i + r_q + skin
// (ris = r_i + skin, r the candidates' radii), appended to out (room for e - b + 8 more) in the
// order tested; returns the new count.
inline int filter_range_contact(const double* __restrict x, const double* __restrict y, const double* __restrict z,
                              const double* __restrict r, const std::int64_t* __restrict key, std::int32_t b,
                              std::int32_t e, double xi, double yi, double zi, double ris, std::int64_t kown,
                              std::int32_t* __restrict out, int n) {
  std::int32_t q = b;
#ifdef __AVX512F__
  const __m512d vx = _mm512_set1_pd(xi), vy = _mm512_set1_pd(yi), vz = _mm512_set1_pd(zi), vr = _mm512_set1_pd(ris);
  const __m512i vk = _mm512_set1_epi64(kown);
  const __m256i iota = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
  for (; q < e; q += 8) {
    const __mmask8 lm = static_cast<__mmask8>(e - q >= 8 ? 0xFFu : (1u << (e - q)) - 1u);
    const __m512d dx = _mm512_sub_pd(vx, _mm512_maskz_loadu_pd(lm, x + q));
    const __m512d dy = _mm512_sub_pd(vy, _mm512_maskz_loadu_pd(lm, y + q));
    const __m512d dz = _mm512_sub_pd(vz, _mm512_maskz_loadu_pd(lm, z + q));
    const __m512d r2 = _mm512_add_pd(_mm512_add_pd(_mm512_mul_pd(dx, dx), _mm512_mul_pd(dy, dy)), _mm512_mul_pd(dz, dz));
    const __m512d reach = _mm512_add_pd(vr, _mm512_maskz_loadu_pd(lm, r + q));
    const __mmask8 m = _mm512_mask_cmp_pd_mask(lm, r2, _mm512_mul_pd(reach, reach), _CMP_LT_OQ) &
                       _mm512_mask_cmpgt_epi64_mask(lm, _mm512_maskz_loadu_epi64(lm, key + q), vk);
    const __m256i ids = _mm256_add_epi32(_mm256_set1_epi32(q), iota);
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(out + n), _mm256_maskz_compress_epi32(m, ids));
    n += __builtin_popcount(static_cast<unsigned>(m));
  }
#endif
  for (; q < e; ++q) {
    const double dx = xi - x[q], dy = yi - y[q], dz = zi - z[q];
    const double reach = ris + r[q];
    out[n] = q;
    n += (key[q] > kown) & (dx * dx + dy * dy + dz * dz < reach * reach);
  }
  return n;
}

// The slot ranges of a query cell, kept while the queries that follow have the same cell (the
// particles are queried in the grid's order: the slots of a cell one after the other). One per
// thread, in its NeighbourScratch. (The ranges' arithmetic and the scratch's size check for each
// range were a third of the replay's instructions.) A pass sets cell = -1 before its first query.
struct CellRanges {
  static constexpr int kMax = 49;  // (a reach of up to 3 cells)
  std::int32_t cell = -1;
  int n = 0;
  std::int64_t total = 0;
  std::int32_t b[kMax], e[kMax];
};

// A thread's neighbour ids and its cell ranges in one block that starts on a page: the ranges at
// its head, the ids from byte kHead on. The replay loads a range's bounds, then stores its ids,
// range after range. With the ranges on each thread's stack and the ids wherever the heap put
// them, a 300k-particle dam break on two threads ran 5 % slower or faster as unrelated
// allocations moved (a timer's map entry, 96 bytes: 3.32 -> 3.52 s, reproducibly, one thread
// unchanged); the ids on a page of their own made it fast again (3.27 ... 3.32 s), on a 64-byte
// boundary only half so. The likely cause is 4 KiB aliasing: a load whose address agrees in its
// lowest 12 bits with a store still pending waits for it, as the ranges' loads would when the
// ids' stores pass over their page offset. In one block the ids begin kHead bytes after the
// ranges and reach their offset again only past (4096 - kHead) / 4 ids, beyond any query's
// neighbours, whatever the layout of the heap and the stacks.
class NeighbourIds {
 public:
  static constexpr std::size_t kPage = 4096, kHead = 512;
  static_assert(sizeof(CellRanges) <= kHead, "the cell ranges fit the block's head");
  // (with a block from the start: a thread's scratch always holds its ranges; may throw
  // std::bad_alloc, where the solver sizes its threads' scratch, outside the parallel loops)
  NeighbourIds() { resize(64); }
  NeighbourIds(const NeighbourIds&) = delete;
  NeighbourIds& operator=(const NeighbourIds&) = delete;
  NeighbourIds(NeighbourIds&& o) noexcept : block_(o.block_), n_(o.n_) { o.block_ = nullptr; o.n_ = 0; }
  NeighbourIds& operator=(NeighbourIds&& o) noexcept {
    if (this != &o) {
      free_block();
      block_ = o.block_;
      n_ = o.n_;
      o.block_ = nullptr;
      o.n_ = 0;
    }
    return *this;
  }
  ~NeighbourIds() { free_block(); }
  std::int32_t* data() { return block_ ? reinterpret_cast<std::int32_t*>(block_ + kHead) : nullptr; }
  std::size_t size() const { return n_; }
  // room for n ids, the ids and ranges held kept (may throw std::bad_alloc)
  void resize(std::size_t n) {
    if (n <= n_ && block_) return;
    unsigned char* b = static_cast<unsigned char*>(::operator new(kHead + n * sizeof(std::int32_t), std::align_val_t(kPage)));
    if (block_) {
      std::memcpy(b, block_, kHead + n_ * sizeof(std::int32_t));
      free_block();
    } else {
      new (b) CellRanges();
    }
    block_ = b;
    n_ = n;
  }
  CellRanges& ranges() { return *std::launder(reinterpret_cast<CellRanges*>(block_)); }

 private:
  void free_block() {
    if (block_) ::operator delete(block_, std::align_val_t(kPage));
    block_ = nullptr;
  }
  unsigned char* block_ = nullptr;
  std::size_t n_ = 0;
};

// Per-thread scratch for neighbour lists (kept by the solver: no allocation in the step).
// One cache line at least per thread: the vectors' headers are written in the loops (false sharing).
struct alignas(64) NeighbourScratch {
  NeighbourIds idx;
  std::vector<std::int32_t> out;  // a list build's entries found by this thread
  void ensure(std::size_t n) {
    if (idx.size() < n + 8) idx.resize(2 * n + 64);
  }
  // the cell ranges' cache of the replay, reset for a new pass (the scratch must be sized)
  CellRanges& fresh_ranges() {
    CellRanges& cr = idx.ranges();
    cr.cell = -1;
    return cr;
  }
};

}  // namespace sphdem
