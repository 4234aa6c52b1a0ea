// sphdem — the grains (physics.md §2): packing with periodic images; normal contact between
// grains and against wall planes (linear spring-dashpot, or Hertz with Tsuji-type damping);
// tangential friction with history (Cundall-Strack spring and Coulomb limit) and rolling
// resistance (constant torque), both of which make the grains rotate; DEM sub-stepping.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <type_traits>

#ifdef __AVX512F__
#include <immintrin.h>
#endif
// GCC 12 warns, wrongly, that the undefined pass-through operand inside AVX-512 intrinsics
// (_mm512_undefined_pd) may be used uninitialized (GCC bug 105593, fixed in GCC 13): silenced from
// the vector contact kernel to the end of the contact pass that inlines it
#if defined(__AVX512F__) && defined(__GNUC__) && !defined(__clang__) && __GNUC__ < 13
#define SPHDEM_GCC105593 1
#endif

#include "filter.hpp"
#include "parallel.hpp"
#include "solver.hpp"

// a lambda the compiler must inline (the contact pass's per-pair law, called from several places)
#if defined(__GNUC__)
#define SPHDEM_ALWAYS_INLINE __attribute__((always_inline))
#else
#define SPHDEM_ALWAYS_INLINE
#endif

namespace sphdem {

void Solver::pack_grains(GrainPacked& g, double range, bool natural) {
  const int nt = resolve_threads(mdl_.threads);
  const std::size_t n = gr_.size();
  g.natural = natural;
  g.cand.resize(n);
  const std::int64_t ni = static_cast<std::int64_t>(n);
#pragma omp parallel for schedule(static) num_threads(threads_for(ni, nt))
  for (std::int64_t i = 0; i < ni; ++i) g.cand[i] = {static_cast<std::int32_t>(i), {0, 0, 0}};
  make_ghosts(gr_.x, box_, range, g.cand, false, nt);
  const std::size_t nc = g.cand.size();
  const Vec3 L = box_.length();
  auto pos_of = [&](std::size_t c) -> Vec3 { return image_position(gr_.x[g.cand[c].src], g.cand[c], L); };
  clip_grid(g.grid);
  g.grid.build_with(nc, pos_of, range, g.order, 1, nt);
  reserve_scratch(g.grid);
  auto rs = [nc](std::vector<double>& v) { v.resize(nc); };
  g.src.resize(nc);
  const std::int64_t nci = static_cast<std::int64_t>(nc);
  if (natural) {
    // slots in candidate order (the owned grains first, in their own order, then the images); the
    // grid's order serves the search only, through the positions copied in grid order
    rs(g.bx); rs(g.by); rs(g.bz);
    g.cs.resize(nc);
#pragma omp parallel for schedule(static) num_threads(threads_for(nci, nt))
    for (std::int64_t s = 0; s < nci; ++s) {
      const std::int32_t i = g.cand[s].src;
      g.cs[s].set_grain(gr_.d[i], gr_.m[i]);
      g.src[s] = i;  // (owned grain i is slot i: no owned_slot)
      const Vec3 p = pos_of(static_cast<std::size_t>(g.order[s]));
      g.bx[s] = p[0];
      g.by[s] = p[1];
      g.bz[s] = p[2];
    }
  } else {
    rs(g.x); rs(g.y); rs(g.z); rs(g.vx); rs(g.vy); rs(g.vz); rs(g.d); rs(g.m); rs(g.V);
    g.owned_slot.resize(n);
#pragma omp parallel for schedule(static) num_threads(nt)
    for (std::int64_t s = 0; s < nci; ++s) {
      const std::int32_t c = g.order[s];
      const std::int32_t i = g.cand[c].src;
      g.d[s] = gr_.d[i];
      g.m[s] = gr_.m[i];
      g.V[s] = kPi * gr_.d[i] * gr_.d[i] * gr_.d[i] / 6.0;
      g.src[s] = i;
      if (static_cast<std::size_t>(c) < n) g.owned_slot[i] = static_cast<std::int32_t>(s);
    }
  }
  fill_grain_slots(g);
}

// Which thread fills which image slot while the contact list stands (fill_grain_slots).
void Solver::split_contact_images(int team) {
  ContactList& cl = cl_;
  const GrainPacked& g = gpc_;
  const std::int64_t n = static_cast<std::int64_t>(gr_.size());
  const std::int64_t nimg = static_cast<std::int64_t>(g.src.size()) - n;
  std::vector<std::int32_t>& mark = cl.img_slot;  // (first the thread of each image, then the lists)
  mark.assign(static_cast<std::size_t>(std::max<std::int64_t>(nimg, 0)), -1);
  cl.img_at.assign(static_cast<std::size_t>(team) + 1, 0);
  const std::int32_t* CST = cl.start.data();
  // the thread of the static split of the grains that holds the image's source grain
  const std::int64_t qn = n / team, rn = n % team;
  auto owner = [&](std::int64_t i) -> int {
    return static_cast<int>(i < rn * (qn + 1) ? i / (qn + 1) : rn + (i - rn * (qn + 1)) / std::max<std::int64_t>(qn, 1));
  };
  for (std::int32_t c = 0; c < CST[n]; ++c) {
    const std::int64_t q = cl.slot[c] - n;
    if (q >= 0 && mark[q] < 0) {
      const int t = owner(g.src[cl.slot[c]]);
      mark[q] = t;
      ++cl.img_at[t + 1];
    }
  }
  for (int t = 0; t < team; ++t) cl.img_at[t + 1] += cl.img_at[t];
  // (the cursors and the lists: the list's scratch, swapped with img_slot, so that a call allocates
  // nothing once they have grown)
  std::vector<std::int32_t>& pos = cl.img_pos;
  pos.assign(cl.img_at.begin(), cl.img_at.end() - 1);
  std::vector<std::int32_t>& list = cl.img_list;
  list.resize(static_cast<std::size_t>(cl.img_at[team]));
  for (std::int64_t q = 0; q < nimg; ++q)
    if (mark[q] >= 0) list[pos[mark[q]]++] = static_cast<std::int32_t>(n + q);
  mark.swap(list);
  cl.img_team = team;
  cl.img_epoch = cl.epoch;
}

// Positions (images shifted by their periodic lengths) and mid-step velocities of the packed slots,
// in the slot order of the last packing: every step, also when the contact list is reused.
void Solver::fill_grain_slots(GrainPacked& g, const std::int8_t* wrap, bool list) {
  const int nt = resolve_threads(mdl_.threads);
  const Vec3 L = box_.length();
  const double half = grain_half();
  const bool moving = t_ >= mdl_.release_time;
  const std::int64_t nci = static_cast<std::int64_t>(g.src.size());
  if (g.natural) {
    const bool rot = !gr_.w.empty(), fric = eff_.friction;
    const std::int64_t nown = static_cast<std::int64_t>(gr_.size());
    auto fill = [&](std::int64_t s) {
      PackSource c = g.cand[s];
      const std::int32_t i = c.src;
      if (wrap)  // where the grain was at the packing, continued across the faces it crossed since
        for (int ax = 0; ax < 3; ++ax) c.shift[ax] = static_cast<std::int8_t>(c.shift[ax] - wrap[3 * i + ax]);
      GrainPacked::Slot& q = g.cs[s];
      const Vec3 x = image_position(gr_.x[i], c, L);
      q.x = x[0];
      q.y = x[1];
      q.z = x[2];
      const Vec3 v = moving ? Vec3(gr_.v[i] + half * gr_.a[i]) : Vec3::Zero();
      q.vx = v[0];
      q.vy = v[1];
      q.vz = v[2];
      if (rot) {
        q.wx = gr_.w[i][0];
        q.wy = gr_.w[i][1];
        q.wz = gr_.w[i][2];
      }
      if (fric) {
        q.ux = gr_.v[i][0];
        q.uy = gr_.v[i][1];
        q.uz = gr_.v[i][2];
      }
    };
    // (the owned slots split as the loops over the grains split them, the images apart: a core
    // then writes the slots of the grains whose data it holds, and the images of those grains)
    const int team = threads_for(nci, nt);
    if (list && (cl_.img_epoch != cl_.epoch || cl_.img_team != team)) split_contact_images(team);
    const std::int32_t* IA = cl_.img_at.data();
    const std::int32_t* IL = cl_.img_slot.data();
    // the owned slots (slot i: grain i, no image shift but the crossings since the build) in a
    // loop of their own, over the component arrays: the same arithmetic as fill(), to the bit
    const double* __restrict X = vec_data(gr_.x);
    const double* __restrict Vv = vec_data(gr_.v);
    const double* __restrict Av = vec_data(gr_.a);
    const double* __restrict Wv = rot ? vec_data(gr_.w) : nullptr;
    GrainPacked::Slot* __restrict CSo = g.cs.data();
    const double L0 = L[0], L1 = L[1], L2 = L[2];
    auto owned = [&](auto mv, auto rt, auto fr) {
      constexpr bool Mv = decltype(mv)::value, Rt = decltype(rt)::value, Fr = decltype(fr)::value;
#pragma omp for schedule(static) nowait
      for (std::int64_t i = 0; i < nown; ++i) {
        GrainPacked::Slot& q = CSo[i];
        const std::int64_t k = 3 * i;
        const int w0 = wrap ? wrap[k] : 0, w1 = wrap ? wrap[k + 1] : 0, w2 = wrap ? wrap[k + 2] : 0;
        q.x = X[k] + static_cast<double>(static_cast<std::int8_t>(-w0)) * L0;
        q.y = X[k + 1] + static_cast<double>(static_cast<std::int8_t>(-w1)) * L1;
        q.z = X[k + 2] + static_cast<double>(static_cast<std::int8_t>(-w2)) * L2;
        if constexpr (Mv) {
          q.vx = Vv[k] + half * Av[k];
          q.vy = Vv[k + 1] + half * Av[k + 1];
          q.vz = Vv[k + 2] + half * Av[k + 2];
        } else {
          q.vx = 0.0;
          q.vy = 0.0;
          q.vz = 0.0;
        }
        if constexpr (Rt) {
          q.wx = Wv[k];
          q.wy = Wv[k + 1];
          q.wz = Wv[k + 2];
        }
        if constexpr (Fr) {
          q.ux = Vv[k];
          q.uy = Vv[k + 1];
          q.uz = Vv[k + 2];
        }
      }
    };
    using T = std::true_type;
    using F = std::false_type;
#pragma omp parallel num_threads(team)
    {
      if (moving && rot && fric) owned(T{}, T{}, T{});
      else if (moving && !rot && !fric) owned(T{}, F{}, F{});
      else
#pragma omp for schedule(static) nowait
        for (std::int64_t s = 0; s < nown; ++s) fill(s);
      if (list && omp_threads() == team) {
        const int t = omp_thread();
        for (std::int32_t q = IA[t]; q < IA[t + 1]; ++q) fill(IL[q]);
      } else {
#pragma omp for schedule(static) nowait
        for (std::int64_t s = nown; s < nci; ++s) fill(s);
      }
    }
    return;
  }
#pragma omp parallel for schedule(static) num_threads(threads_for(nci, nt))
  for (std::int64_t s = 0; s < nci; ++s) {
    const PackSource& c = g.cand[g.order[s]];
    const std::int32_t i = c.src;
    const Vec3 x = image_position(gr_.x[i], c, L);
    g.x[s] = x[0];
    g.y[s] = x[1];
    g.z[s] = x[2];
    const Vec3 v = moving ? Vec3(gr_.v[i] + half * gr_.a[i]) : Vec3::Zero();
    g.vx[s] = v[0];
    g.vy[s] = v[1];
    g.vz[s] = v[2];
  }
}

namespace {
// The two largest of a set of squared displacements (of different grains), for the contact list's
// reuse test.
struct Top2 {
  double a = 0, b = 0;  // a >= b
  void add(double s) {
    if (s > a) {
      b = a;
      a = s;
    } else if (s > b) {
      b = s;
    }
  }
  void merge(const Top2& o) {
    add(o.a);
    add(o.b);
  }
};
#pragma omp declare reduction(top2 : Top2 : omp_out.merge(omp_in)) initializer(omp_priv = Top2{})

#ifdef __AVX512F__
// Eight interleaved 3-vectors (24 doubles x0 y0 z0 x1 ... in s0, s1, s2) into one register per
// component.
inline void deinterleave3(__m512d s0, __m512d s1, __m512d s2, __m512d& x, __m512d& y, __m512d& z) {
  const __m512i ix1 = _mm512_setr_epi64(0, 3, 6, 9, 12, 15, 0, 0), ix2 = _mm512_setr_epi64(0, 1, 2, 3, 4, 5, 10, 13);
  const __m512i iy1 = _mm512_setr_epi64(1, 4, 7, 10, 13, 0, 0, 0), iy2 = _mm512_setr_epi64(0, 1, 2, 3, 4, 8, 11, 14);
  const __m512i iz1 = _mm512_setr_epi64(2, 5, 8, 11, 14, 0, 0, 0), iz2 = _mm512_setr_epi64(0, 1, 2, 3, 4, 9, 12, 15);
  x = _mm512_permutex2var_pd(_mm512_permutex2var_pd(s0, ix1, s1), ix2, s2);
  y = _mm512_permutex2var_pd(_mm512_permutex2var_pd(s0, iy1, s1), iy2, s2);
  z = _mm512_permutex2var_pd(_mm512_permutex2var_pd(s0, iz1, s1), iz2, s2);
}
// lane-wise max and min by compare and blend (g++ 12's _mm512_max_pd and _mm512_min_pd warn of
// their undefined pass-through operand)
inline __m512d vmax(__m512d a, __m512d b) { return _mm512_mask_blend_pd(_mm512_cmp_pd_mask(b, a, _CMP_GT_OQ), a, b); }
inline __m512d vmin(__m512d a, __m512d b) { return _mm512_mask_blend_pd(_mm512_cmp_pd_mask(b, a, _CMP_LT_OQ), a, b); }
#endif
}  // namespace

// The contacts' packing and Verlet list: reused (positions and velocities refreshed) while the two
// grains that moved most since the last build, relative to their common displacement u (any vector
// will do; the test takes the centre of the displacements' box), have moved by less than the skin
// together: a pair left out of the list was then r_i + r_j + skin apart or more, and its two grains
// have closed that gap by at most |d_i - d_j| <= |d_i - u| + |d_j - u|, so that no pair closer than
// r_i + r_j now can be missing from it (the usual test, every grain within skin/2, is the case of
// u = 0 and two equal largest displacements; a grain and its own periodic image keep their
// distance). Each grain's own displacement stays below the clearance from the wall planes that the
// grains left out of the planes' test had at the build, and below a quarter of each periodic length.
// A grain that crossed a periodic face has moved by a box length, which the test takes off; any
// change of the grains' indices or sizes forces the rebuild. The forces do not depend on when the
// list was built (each grain sums its entries in the order of the partners' keys, the entries out
// of contact adding nothing).
void Solver::update_contact_pack(double dmax) {
  ContactList& cl = cl_;
  const std::int64_t n = static_cast<std::int64_t>(gr_.size());
  const int nt = resolve_threads(mdl_.threads);
  const double skin = mdl_.contact_skin * dmax;
  bool reuse = skin > 0 && cl.valid && cl.gen == grain_gen_ && cl.dmax == dmax &&
               static_cast<std::int64_t>(cl.x_ref.size()) == n;
  if (reuse) {
    // the displacement since the build, less the box lengths of the periodic faces crossed (a
    // grain moves by less than a box length between builds: |x - x_ref| < L on each axis)
    const Vec3 L = box_.length();
    // Two grains' relative displacement d_i - d_j is (d_i - u) - (d_j - u) for any vector u: the
    // test takes the two largest |d - u| (u the centre of the box that held the displacements at
    // the step before), so that a packing that moves as a whole, or compacts (its top sinking, its
    // floor at rest), keeps its list; each grain's own |d| is bounded apart (below).
    Top2 m2;
    double raw = 0;  // the largest |d|^2
    constexpr double inf = std::numeric_limits<double>::infinity();
    double lo[3] = {inf, inf, inf}, hi[3] = {-inf, -inf, -inf};  // the box of the displacements
    const double u[3] = {cl.u_shift[0], cl.u_shift[1], cl.u_shift[2]};
    int crossed = 0;
    const bool per[3] = {box_.periodic[0], box_.periodic[1], box_.periodic[2]};
    const double len[3] = {L[0], L[1], L[2]};
    // (a byte more: the contact pass reads each grain's three codes as a 32-bit word)
    cl.wrap.resize(3 * static_cast<std::size_t>(n) + 1, 0);
    std::int8_t* __restrict W = cl.wrap.data();
    const double* __restrict X = vec_data(gr_.x);
    const double* __restrict XR = vec_data(cl.x_ref);
    auto scalar = [&](std::int64_t i, Top2& top, double& rw, double* l, double* h, int& cr) {
      double s2 = 0, su = 0;
      for (int ax = 0; ax < 3; ++ax) {
        double d = X[3 * i + ax] - XR[3 * i + ax];
        int k = 0;
        if (per[ax] && 2.0 * std::abs(d) > len[ax]) {
          k = d > 0 ? 1 : -1;
          d -= k * len[ax];
          cr = 1;
        }
        W[3 * i + ax] = static_cast<std::int8_t>(k);
        s2 += d * d;
        const double e = d - u[ax];
        su += e * e;
        l[ax] = std::min(l[ax], d);
        h[ax] = std::max(h[ax], d);
      }
      rw = std::max(rw, s2);
      top.add(su);
    };
#pragma omp parallel num_threads(threads_for(n, nt)) reduction(top2 : m2) reduction(max : raw, hi[:3]) reduction(min : lo[:3]) reduction(| : crossed)
    {
      long long ib, ie;  // (the static split of the loops over the grains)
      static_part(n, omp_thread(), omp_threads(), ib, ie);
      std::int64_t i = ib;
#ifdef __AVX512F__
      // eight grains (24 interleaved components) at a time: lane l of register j holds axis
      // (8 j + l) mod 3
      const __m512d zero = _mm512_setzero_pd(), one = _mm512_set1_pd(1.0), mone = _mm512_set1_pd(-1.0);
      __m512d Lv[3];
      __mmask8 Pm[3];
      for (int j = 0; j < 3; ++j) {
        alignas(64) double lv[8];
        unsigned pm = 0;
        for (int l = 0; l < 8; ++l) {
          const int ax = (8 * j + l) % 3;
          lv[l] = len[ax];
          pm |= per[ax] ? 1u << l : 0u;
        }
        Lv[j] = _mm512_load_pd(lv);
        Pm[j] = static_cast<__mmask8>(pm);
      }
      const __m512d ux = _mm512_set1_pd(u[0]), uy = _mm512_set1_pd(u[1]), uz = _mm512_set1_pd(u[2]);
      const __m512d pinf = _mm512_set1_pd(inf), minf = _mm512_set1_pd(-inf);
      __m512d vraw = zero, vlo[3] = {pinf, pinf, pinf}, vhi[3] = {minf, minf, minf};
      for (; i + 8 <= ie; i += 8) {
        __m512d d[3];
        __mmask8 w[3];
        for (int j = 0; j < 3; ++j) {
          d[j] = _mm512_sub_pd(_mm512_loadu_pd(X + 3 * i + 8 * j), _mm512_loadu_pd(XR + 3 * i + 8 * j));
          const __m512d ad = _mm512_abs_pd(d[j]);
          w[j] = _mm512_mask_cmp_pd_mask(Pm[j], _mm512_add_pd(ad, ad), Lv[j], _CMP_GT_OQ);
        }
        std::memset(W + 3 * i, 0, 24);
        if (w[0] | w[1] | w[2]) {  // (a crossing: rare)
          crossed = 1;
          for (int j = 0; j < 3; ++j) {
            const __mmask8 pos = _mm512_cmp_pd_mask(d[j], zero, _CMP_GT_OQ);
            const __m512d k = _mm512_maskz_mov_pd(w[j], _mm512_mask_blend_pd(pos, mone, one));
            d[j] = _mm512_sub_pd(d[j], _mm512_mul_pd(k, Lv[j]));
            for (int l = 0; l < 8; ++l)
              if ((w[j] >> l) & 1u) W[3 * i + 8 * j + l] = static_cast<std::int8_t>(((pos >> l) & 1u) ? 1 : -1);
          }
        }
        __m512d dx, dy, dz;
        deinterleave3(d[0], d[1], d[2], dx, dy, dz);
        vraw = vmax(vraw, _mm512_add_pd(_mm512_add_pd(_mm512_mul_pd(dx, dx), _mm512_mul_pd(dy, dy)), _mm512_mul_pd(dz, dz)));
        vlo[0] = vmin(vlo[0], dx); vhi[0] = vmax(vhi[0], dx);
        vlo[1] = vmin(vlo[1], dy); vhi[1] = vmax(vhi[1], dy);
        vlo[2] = vmin(vlo[2], dz); vhi[2] = vmax(vhi[2], dz);
        const __m512d ex = _mm512_sub_pd(dx, ux), ey = _mm512_sub_pd(dy, uy), ez = _mm512_sub_pd(dz, uz);
        const __m512d s2 = _mm512_add_pd(_mm512_add_pd(_mm512_mul_pd(ex, ex), _mm512_mul_pd(ey, ey)), _mm512_mul_pd(ez, ez));
        const __mmask8 above = _mm512_cmp_pd_mask(s2, _mm512_set1_pd(m2.b), _CMP_GT_OQ);
        if (above) {
          alignas(64) double v[8];
          _mm512_store_pd(v, s2);
          for (int l = 0; l < 8; ++l)
            if ((above >> l) & 1u) m2.add(v[l]);
        }
      }
      {  // (through memory: g++ 12's _mm512_reduce_*, like its _mm512_max_pd, warn of undefined lanes)
        alignas(64) double t[4][8];
        _mm512_store_pd(t[0], vraw);
        for (int l = 0; l < 8; ++l) raw = std::max(raw, t[0][l]);
        for (int ax = 0; ax < 3; ++ax) {
          _mm512_store_pd(t[1], vlo[ax]);
          _mm512_store_pd(t[2], vhi[ax]);
          for (int l = 0; l < 8; ++l) {
            lo[ax] = std::min(lo[ax], t[1][l]);
            hi[ax] = std::max(hi[ax], t[2][l]);
          }
        }
      }
#endif
      for (; i < ie; ++i) scalar(i, m2, raw, lo, hi, crossed);
    }
    // each grain's own displacement: below the clearance that the grains left out of the planes'
    // test had from every plane at the build, and below a quarter of each periodic length, so that a
    // grain's displacement is the nearest image's (the crossings' count above) however long the list stands
    double lim = cl.plane_clear;
    for (int ax = 0; ax < 3; ++ax)
      if (per[ax]) lim = std::min(lim, 0.25 * len[ax]);
    reuse = std::sqrt(m2.a) + std::sqrt(m2.b) <= skin && std::sqrt(raw) <= lim;
    for (int ax = 0; ax < 3; ++ax) cl.u_shift[ax] = n > 0 ? 0.5 * (lo[ax] + hi[ax]) : 0.0;
    cl.wrapped = crossed != 0;
    if (reuse && cl.wrapped) ++cl.crossed_reuses;
  }
  GrainPacked& g = gpc_;
  if (reuse) {
    fill_grain_slots(g, cl.wrapped ? cl.wrap.data() : nullptr, true);
    return;
  }
  cl.wrapped = false;
  ScopedTimer tb(prof_["grains.pack/rebuild"]);
  // springs held by the old list: carried to the new one below (the grains keep their indices)
  const bool carry = springs_hot_;
  if (carry && static_cast<std::int64_t>(cl.start.size()) != n + 1)
    throw Error(Status::SPHDEM_ERR_INTERNAL, "contact list: the springs' list does not cover the grains");
  // the carry reads the old rows and their partner ids: the backup's, where it took them
  const bool adopt = backup_takes_rows();
  std::vector<std::int32_t>& ostart = adopt ? backup_.old_start : cl.old_start;
  std::vector<Index>& opid = adopt ? backup_.old_pid : cl.old_pid;
  std::vector<Vec3>& ospr = cl.old_spr;
  std::vector<std::uint8_t>& oson = cl.old_son;
  if (carry) {
    if (!adopt) list_rows(ostart, opid);  // (the list's scratch, kept between builds)
    ospr.swap(cl.spr);
    oson.swap(cl.son);
  }
  ++cl.epoch;
  pack_grains(g, dmax + skin, true);
  ++cl.builds;
  cl.dmax = dmax;
  cl.gen = grain_gen_;
  cl.x_ref = gr_.x;
  cl.u_shift[0] = cl.u_shift[1] = cl.u_shift[2] = 0;
  {
    // (the margin: the contact pass's test of a grain near a plane takes r (1 + 1e-9); 1e-9 r more
    // for the rounding of the two distances)
    const std::size_t np = mdl_.planes.size();
    const Model::Plane* __restrict pls = mdl_.planes.data();
    cl.near_plane.resize(static_cast<std::size_t>(n));
    std::uint8_t* __restrict NPL = cl.near_plane.data();
    // the smallest clearance of the others: their distance to the nearest plane less r (1 + 2e-9),
    // at least the skin (a grain that has not crossed a periodic face comes closer to a plane by at
    // most its displacement)
    double clear = std::numeric_limits<double>::infinity();
#pragma omp parallel for schedule(static) num_threads(threads_for(n, nt)) reduction(min : clear)
    for (std::int64_t i = 0; i < n; ++i) {
      const double r = 0.5 * gr_.d[i] * (1.0 + 2e-9), reach = r + skin;
      bool near = false;
      double gap = std::numeric_limits<double>::infinity();
      for (std::size_t q = 0; q < np; ++q) {
        const double dist = (gr_.x[i] - pls[q].p).dot(pls[q].n);
        near |= dist < reach;
        gap = std::min(gap, dist - r);
      }
      NPL[i] = near ? 1 : 0;
      if (!near) clear = std::min(clear, gap);
    }
    cl.plane_clear = std::max(clear, skin);
  }
  cl.start.assign(static_cast<std::size_t>(n) + 1, 0);
  if (static_cast<int>(scratch_.size()) < nt) scratch_.resize(nt);
  const GrainPacked::Slot* __restrict CS = g.cs.data();
  const double *__restrict BX = g.bx.data(), *__restrict BY = g.by.data(), *__restrict BZ = g.bz.data();
  const std::int32_t* __restrict ORD = g.order.data();
  // the key of each packed slot: the source grain's id, then the image; a pair is listed by the
  // grain whose own key is the smaller of the two (a grain and its own image: by the image's sign)
  {
    const std::int64_t nc = static_cast<std::int64_t>(g.src.size());
    cl.key.resize(static_cast<std::size_t>(nc));
#pragma omp parallel for schedule(static) num_threads(threads_for(nc, nt))
    for (std::int64_t s = 0; s < nc; ++s) {
      const PackSource& c = g.cand[s];
      cl.key[s] = ContactList::make_key(gr_.id[c.src], ContactList::image_code(c.shift));
    }
  }
  const std::int64_t* __restrict KEY = cl.key.data();
  // the keys and radii in the grid's order too: the search runs in the grid's order, over data
  // laid out in it (the rows it visits are those of its neighbours in the previous query)
  const std::int64_t nc = static_cast<std::int64_t>(g.src.size());
  g.bk.resize(static_cast<std::size_t>(nc));
  g.br.resize(static_cast<std::size_t>(nc));
#pragma omp parallel for schedule(static) num_threads(threads_for(nc, nt))
  for (std::int64_t p = 0; p < nc; ++p) {
    g.bk[p] = KEY[ORD[p]];
    g.br[p] = CS[ORD[p]].r;
  }
  const std::int64_t* __restrict BK = g.bk.data();
  const double* __restrict BR = g.br.data();
  // Each thread searches the partners of a contiguous range of grains, in the grains' own order
  // (the contact pass's split, near enough: each core writes the rows it will read), into its own
  // buffer, each row in a canonical order (partner id, then image): the contact forces are then
  // summed in an order that does not depend on when the list was built, so that a run restarted
  // from a file stays bitwise equal to the uninterrupted one. The rows are then concatenated, and
  // a carried spring goes to the first entry naming the same partner grain (by id: a pair whose
  // image changed, a grain having crossed a periodic face, keeps its spring).
  // (the search used to run in the grid's order, with a dynamic schedule: rows found by one core
  // and read by the other, and each grain's row start written next to the other core's.)
  if (carry) hist_mirrored_ = false;
  RegionFailure fail;  // (the rows and the list grow: an allocation may fail)
#pragma omp parallel num_threads(threads_for(n, nt))
  {
    const int t = omp_thread(), nth = omp_threads();
    const std::int64_t ib = n * t / nth, ie = n * (t + 1) / nth;
    NeighbourScratch& nb = scratch(t);
    nb.out.clear();
    fail.run([&] {
    for (std::int64_t i = ib; i < ie; ++i) {
      const GrainPacked::Slot& own = CS[i];  // natural slots: the owned grain i is slot i
      const double xi = own.x, yi = own.y, zi = own.z, ri = own.r;
      const std::int64_t kown = KEY[i];
      int cnt = 0;
      // (a key at or below the grain's own: the other grain lists the pair, or it is this grain's slot)
      g.grid.for_ranges(Vec3(xi, yi, zi), [&](std::int32_t b, std::int32_t en) {
        nb.ensure(cnt + (en - b));
        cnt = filter_range_contact(BX, BY, BZ, BR, BK, b, en, xi, yi, zi, ri + skin, kown, nb.idx.data(), cnt);
      });
      // the row in its partners' key order (an insertion sort: a row holds a few entries)
      std::int32_t* __restrict id = nb.idx.data();
      for (int c = 1; c < cnt; ++c) {
        const std::int32_t v = id[c];
        const std::int64_t kv = BK[v];
        int d = c;
        for (; d > 0 && BK[id[d - 1]] > kv; --d) id[d] = id[d - 1];
        id[d] = v;
      }
      for (int c = 0; c < cnt; ++c) nb.out.push_back(ORD[id[c]]);
      cl.start[i + 1] = cnt;
    }
    });
#pragma omp barrier
#pragma omp single
    fail.run([&] {
      for (std::int64_t i = 0; i < n; ++i) cl.start[i + 1] += cl.start[i];
      const std::size_t ne = static_cast<std::size_t>(cl.start[n]);
      cl.slot.resize(ne);
      if (carry) {
        cl.spr.resize(ne);  // (set below, by the thread of each row)
        cl.son.resize(ne);
      }
    });
    if (!fail.failed()) {
    std::copy(nb.out.begin(), nb.out.end(), cl.slot.begin() + cl.start[ib]);
    if (carry) {
      for (std::int32_t c = cl.start[ib]; c < cl.start[ie]; ++c) {
        cl.spr[c] = Vec3::Zero();
        cl.son[c] = 0;
      }
      for (std::int64_t i = ib; i < ie; ++i) {
        if (ostart[i] == ostart[i + 1]) continue;
        for (std::int32_t c = cl.start[i]; c < cl.start[i + 1]; ++c) {
          const Index pid = ContactList::key_id(KEY[cl.slot[c]]);
          for (std::int32_t o = ostart[i]; o < ostart[i + 1]; ++o)
            if (oson[o] && opid[o] == pid) {
              cl.spr[c] = ospr[o];
              cl.son[c] = 1;
              break;
            }
        }
      }
    }
    }
  }
  fail.rethrow();
  build_incoming();
  // (the scratch is kept: a bed in motion rebuilds every few dozen steps, and no build allocates
  // once it has grown; the largest build's scratch is held at its peak at any rate. Freeing it
  // instead cost no measurable time on a 50k bed, but peak memory on one thread 5.9 % less.)
  cl.valid = true;
}

// The other side of the half list: for each grain, the entries (of other grains' lists) whose slot
// is one of its images, sorted by the owner's id and then the image, so that the sum of a grain's
// forces has an order that depends neither on the grains' indices nor on when the list was built.
// Each thread counts and places the entries of its part of the owners (the static split), at
// cursors after those of the threads before it: the same places as a serial fill in the owners'
// order, then sorted per grain.
void Solver::build_incoming() {
  ContactList& cl = cl_;
  const GrainPacked& g = gpc_;
  const std::int64_t n = static_cast<std::int64_t>(gr_.size());
  const int nt = threads_for(n, resolve_threads(mdl_.threads));
  const std::size_t ne = cl.slot.size();
  cl.in_start.resize(static_cast<std::size_t>(n) + 1);
  // per thread, each grain's count in that thread's rows, then its cursor (the list's scratch, kept)
  std::vector<std::int32_t>& cur = cl.where_o;
  cur.resize(static_cast<std::size_t>(nt) * static_cast<std::size_t>(n));
  std::vector<std::pair<std::int64_t, std::int32_t>>& ent = cl.in_sort;
  ent.resize(ne);  // (kept with the list's scratch, as cur)
  cl.in_pos.resize(ne);
#ifdef __AVX512F__
  cl.own.resize(ne);  // (the owner per entry: read by the vector contact pass only)
#endif
  const std::int32_t* __restrict SRC = g.src.data();
  const std::int32_t* __restrict SLOT = cl.slot.data();
  const std::int32_t* __restrict ST = cl.start.data();
  const std::int64_t* __restrict KEY = cl.key.data();
  const Index* __restrict ID = gr_.id.data();
  std::int32_t* __restrict IS = cl.in_start.data();
  std::int32_t* __restrict IP = cl.in_pos.data();
  std::pair<std::int64_t, std::int32_t>* __restrict E = ent.data();
#pragma omp parallel num_threads(nt)
  {
    const int t = omp_thread(), nth = omp_threads();
    long long ib, ie;
    static_part(n, t, nth, ib, ie);
    std::int32_t* __restrict cnt = cur.data() + static_cast<std::size_t>(t) * static_cast<std::size_t>(n);
    std::fill(cnt, cnt + n, 0);
    for (std::int32_t c = ST[ib]; c < ST[ie]; ++c) ++cnt[SRC[SLOT[c]]];
#pragma omp barrier
#pragma omp for schedule(static)
    for (std::int64_t j = 0; j < n; ++j) {
      std::int32_t tot = 0;
      for (int q = 0; q < nth; ++q) {
        std::int32_t& v = cur[static_cast<std::size_t>(q) * static_cast<std::size_t>(n) + j];
        const std::int32_t k = v;
        v = tot;
        tot += k;
      }
      IS[j + 1] = tot;
    }
#pragma omp single
    {
      IS[0] = 0;
      for (std::int64_t j = 0; j < n; ++j) IS[j + 1] += IS[j];
    }
    for (std::int64_t i = ib; i < ie; ++i) {
      const Index idi = ID[i];
      for (std::int32_t c = ST[i]; c < ST[i + 1]; ++c) {
        const std::int32_t s = SLOT[c];
        const std::int32_t j = SRC[s];
        E[IS[j] + cnt[j]++] = {ContactList::make_key(idi, ContactList::key_image(KEY[s])), c};
#ifdef __AVX512F__
        cl.own[c] = static_cast<std::int32_t>(i);
#endif
      }
    }
#pragma omp barrier
    // each grain's range by an insertion sort (a few entries; the keys are distinct: an owner
    // names each image of a grain once)
#pragma omp for schedule(static)
    for (std::int64_t j = 0; j < n; ++j) {
      const std::int32_t b = IS[j], e = IS[j + 1];
      for (std::int32_t q = b + 1; q < e; ++q) {
        const std::pair<std::int64_t, std::int32_t> v = E[q];
        std::int32_t d = q;
        for (; d > b && E[d - 1].first > v.first; --d) E[d] = E[d - 1];
        E[d] = v;
      }
      for (std::int32_t q = b; q < e; ++q) IP[E[q].second] = q;
    }
  }
}

// The grains are being re-sorted (new index i = old index order[i]): the contact list, its
// reference positions and the packing's grain indices follow them, so that a re-sort does not force
// a rebuild (on a settled bed the list would otherwise be rebuilt at every re-sort). Without a
// valid list, the next step rebuilds it.
void Solver::remap_contact_list(const std::vector<std::int32_t>& order) {
  ContactList& cl = cl_;
  const std::size_t n = order.size();
  if (!(cl.valid && cl.gen == grain_gen_ && cl.x_ref.size() == n)) {
    ++grain_gen_;
    return;
  }
  const std::int64_t nn = static_cast<std::int64_t>(n);
  const int tn = threads_for(nn, resolve_threads(mdl_.threads));
  backup_takes_rows();
  ++cl.epoch;
  GrainPacked& g = gpc_;
  // natural slots: the owned grains' slots follow them (slot o becomes inv[o]), the images keep
  // theirs and name their grain's new index
  // (the scratch arrays are the list's own, kept between calls: a re-sort allocates nothing once
  // they have grown; the grains' arrays have swapped roles with them at the end)
  std::vector<std::int32_t>& inv = cl.where_t;
  std::vector<std::int32_t>& start = cl.old_start;
  std::vector<std::int32_t>& slot = cl.r_slot;
  std::vector<Vec3>& xr = cl.r_v3;
  inv.resize(n);
  start.resize(n + 1);
  slot.resize(cl.slot.size());
  xr.resize(n);
  std::vector<std::uint8_t>& npl = cl.r_npl;  // (swapped with near_plane below: no allocation once grown)
  npl.resize(n);
  std::vector<Index>& tmp = cl.old_pid;
  tmp.assign(cl.key.begin(), cl.key.begin() + nn);
  const bool hot = springs_hot_;
  std::vector<Vec3>& spr = cl.old_spr;
  std::vector<std::uint8_t>& son = cl.old_son;
  if (hot) {
    spr.resize(cl.spr.size());
    son.resize(cl.son.size());
  }
  const std::size_t np = mdl_.planes.size();
  std::vector<Vec3>& ps = cl.r_v3b;
  std::vector<std::uint8_t>& po = cl.r_u8;
  if (hot) {
    ps.resize(cl.pspr.size());
    po.resize(cl.pon.size());
  }
  // (from here nothing allocates)
  const std::int32_t* __restrict ORD = order.data();
  std::int32_t* __restrict INV = inv.data();
  const std::int32_t ni = static_cast<std::int32_t>(n);
  start[0] = 0;
  for (std::size_t i = 0; i < n; ++i) start[i + 1] = start[i] + (cl.start[ORD[i] + 1] - cl.start[ORD[i]]);
  const std::int64_t ncand = static_cast<std::int64_t>(g.cand.size()), nsrc = static_cast<std::int64_t>(g.src.size());
#pragma omp parallel num_threads(tn)
  {
#pragma omp for schedule(static)
    for (std::int64_t i = 0; i < nn; ++i) INV[ORD[i]] = static_cast<std::int32_t>(i);
    // (the barrier: inv is complete)
#pragma omp for schedule(static) nowait
    for (std::int64_t c = nn; c < ncand; ++c) g.cand[c].src = INV[g.cand[c].src];
#pragma omp for schedule(static) nowait
    for (std::int64_t q = 0; q < nsrc; ++q) g.src[q] = q < nn ? static_cast<std::int32_t>(q) : INV[g.src[q]];
#pragma omp for schedule(static) nowait
    for (std::int64_t i = 0; i < nn; ++i) {
      const std::int32_t o = ORD[i];
      // the owned slots' constant part from the permuted grains (the rest is filled every step)
      g.cs[i].set_grain(gr_.d[i], gr_.m[i]);
      cl.key[i] = tmp[o];
      xr[i] = cl.x_ref[o];
      npl[i] = cl.near_plane[o];
      const std::int32_t b = cl.start[o], e = cl.start[o + 1];
      for (std::int32_t c = b; c < e; ++c) {
        const std::int32_t sl = cl.slot[c];
        slot[start[i] + (c - b)] = sl < ni ? INV[sl] : sl;
      }
      if (hot) {
        std::copy(cl.spr.begin() + b, cl.spr.begin() + e, spr.begin() + start[i]);
        std::copy(cl.son.begin() + b, cl.son.begin() + e, son.begin() + start[i]);
        for (std::size_t q = 0; q < np; ++q) {
          ps[i * np + q] = cl.pspr[o * np + q];
          po[i * np + q] = cl.pon[o * np + q];
        }
      }
    }
  }
  if (hot) {
    cl.spr.swap(spr);
    cl.son.swap(son);
    cl.pspr.swap(ps);
    cl.pon.swap(po);
    hist_mirrored_ = false;
  }
  cl.x_ref.swap(xr);
  cl.near_plane.swap(npl);
  cl.start.swap(start);
  cl.slot.swap(slot);
  build_incoming();
}

// The tangential springs have two homes: the contact list's entries (and one per grain and wall
// plane) while the list stands, where the contact loop reads and writes them in place
// ('springs_hot_'), and gr_.hist, per grain (partner id, spring), which files, the blow-up backup,
// added or removed grains and the host see. springs_from_hist() moves them into a valid list (at
// the first contact evaluation after the list was built without them: the first build, after a
// file was read, grains added or removed, or the backup restored); a rebuild carries them from
// the old list's entries to the new one's directly; springs_to_hist() writes the per-grain view
// from the list (the evaluating grain's contacts in the list's order, then its planes);
// springs_to_cold() makes gr_.hist the only home again, before the grains' indices change.
void Solver::springs_from_hist() {
  ContactList& cl = cl_;
  const std::int64_t n = static_cast<std::int64_t>(gr_.size());
  const std::size_t np = mdl_.planes.size();
  const int nt = resolve_threads(mdl_.threads);
  cl.spr.assign(cl.slot.size(), Vec3::Zero());
  cl.son.assign(cl.slot.size(), 0);
  cl.pspr.assign(static_cast<std::size_t>(n) * np, Vec3::Zero());
  cl.pon.assign(static_cast<std::size_t>(n) * np, 0);
  if (static_cast<std::int64_t>(gr_.hist.size()) == n) {
#pragma omp parallel for schedule(static) num_threads(threads_for(n, nt))
    for (std::int64_t i = 0; i < n; ++i) {
      std::vector<ContactHistory>& h = gr_.hist[i];
      if (h.empty()) continue;
      for (std::int32_t c = cl.start[i]; c < cl.start[i + 1]; ++c) {
        const Index partner = ContactList::key_id(cl.key[cl.slot[c]]);
        for (const ContactHistory& e : h)
          if (e.partner == partner) {
            cl.spr[c] = e.xi;
            cl.son[c] = 1;
            break;
          }
      }
      for (std::size_t q = 0; q < np; ++q)
        for (const ContactHistory& e : h)
          if (e.partner == -1 - static_cast<Index>(q)) {
            cl.pspr[i * np + q] = e.xi;
            cl.pon[i * np + q] = 1;
            break;
          }
      std::vector<ContactHistory>().swap(h);  // one home at a time: no memory held twice
    }
  }
  springs_hot_ = true;
  hist_mirrored_ = false;
}

// Calls f(ContactHistory) for each spring grain i holds in the list: its contacts in the list's
// order (the partner named by the slot's key, so this holds also while the grains' arrays are
// being permuted), then its planes.
template <class F>
void Solver::each_hot_spring(std::int64_t i, F&& f) const {
  const ContactList& cl = cl_;
  const std::size_t np = mdl_.planes.size();
  for (std::int32_t c = cl.start[i]; c < cl.start[i + 1]; ++c)
    if (cl.son[c]) f(ContactHistory{ContactList::key_id(cl.key[cl.slot[c]]), cl.spr[c]});
  for (std::size_t q = 0; q < np; ++q)
    if (cl.pon[i * np + q]) f(ContactHistory{-1 - static_cast<Index>(q), cl.pspr[i * np + q]});
}

void Solver::springs_to_hist() {
  springs_unpend();
  if (!springs_hot_ || hist_mirrored_) return;
  const std::int64_t n = static_cast<std::int64_t>(gr_.size());
  const int nt = resolve_threads(mdl_.threads);
  gr_.hist.resize(static_cast<std::size_t>(n));
  RegionFailure fail;  // (each grain's view grows; the list keeps the springs if it fails)
#pragma omp parallel for schedule(static) num_threads(threads_for(n, nt))
  for (std::int64_t i = 0; i < n; ++i)
    fail.run([&] {
      std::vector<ContactHistory>& h = gr_.hist[i];
      h.clear();
      each_hot_spring(i, [&h](const ContactHistory& e) { h.push_back(e); });
    });
  fail.rethrow();
  hist_mirrored_ = true;
}

void Solver::springs_to_cold() {
  if (!springs_hot_) return;
  springs_to_hist();
  springs_hot_ = false;
}

// The springs in the backup's flat form (per grain: count, then partner id and spring), from
// whichever home holds them.
void Solver::springs_flat(std::vector<std::int32_t>& st, std::vector<ContactHistory>& flat) const {
  const std::size_t n = springs_hot_ ? cl_.start.size() - 1 : gr_.hist.size();
  st.resize(n + 1);
  st[0] = 0;
  if (!springs_hot_) {
    for (std::size_t j = 0; j < n; ++j) st[j + 1] = st[j] + static_cast<std::int32_t>(gr_.hist[j].size());
    flat.resize(static_cast<std::size_t>(st[n]));
    ContactHistory* out = flat.data();
    for (std::size_t j = 0; j < n; ++j) std::copy(gr_.hist[j].begin(), gr_.hist[j].end(), out + st[j]);
    return;
  }
  const std::int64_t ni = static_cast<std::int64_t>(n);
  const int nt = resolve_threads(mdl_.threads);
#pragma omp parallel for schedule(static) num_threads(threads_for(ni, nt))
  for (std::int64_t i = 0; i < ni; ++i) {
    std::int32_t k = 0;
    each_hot_spring(i, [&k](const ContactHistory&) { ++k; });
    st[i + 1] = k;
  }
  for (std::size_t i = 0; i < n; ++i) st[i + 1] += st[i];
  flat.resize(static_cast<std::size_t>(st[n]));
#pragma omp parallel for schedule(static) num_threads(threads_for(ni, nt))
  for (std::int64_t i = 0; i < ni; ++i) {
    ContactHistory* out = flat.data() + st[i];
    each_hot_spring(i, [&out](const ContactHistory& e) { *out++ = e; });
  }
}

// The step's backup took the list's spring arrays over (save_backup: the contact pass then reads the
// springs there and writes the list's own): before anything else reads or moves the list's springs,
// they are copied back (a rebuild or a re-sort in the step before its contact pass).
void Solver::springs_unpend() {
  if (!backup_.springs_pending) return;
  ContactList& cl = cl_;
  const std::int64_t ne = static_cast<std::int64_t>(backup_.spr.size()), npp = static_cast<std::int64_t>(backup_.pspr.size());
  cl.spr.resize(backup_.spr.size());
  cl.son.resize(backup_.son.size());
  cl.pspr.resize(backup_.pspr.size());
  cl.pon.resize(backup_.pon.size());
  const int nt = resolve_threads(mdl_.threads);
#pragma omp parallel num_threads(threads_for(ne + npp, nt))
  {
#pragma omp for schedule(static) nowait
    for (std::int64_t c = 0; c < ne; ++c) {
      cl.spr[c] = backup_.spr[c];
      cl.son[c] = backup_.son[c];
    }
#pragma omp for schedule(static) nowait
    for (std::int64_t e = 0; e < npp; ++e) {
      cl.pspr[e] = backup_.pspr[e];
      cl.pon[e] = backup_.pon[e];
    }
  }
  backup_.springs_pending = false;
}

// The backup holds a copy of the list's spring arrays: write them in the flat per-grain form while
// the list still has the structure they belong to (its keys name the partners, so this works also
// after the grains' arrays were permuted).
void Solver::backup_springs_to_flat() {
  springs_unpend();
  if (!(backup_.valid && backup_.hot)) return;
  if (backup_.epoch != cl_.epoch) throw Error(Status::SPHDEM_ERR_INTERNAL, "backup: the contact list changed before its springs were saved");
  ContactList& cl = cl_;
  cl.spr.swap(backup_.spr); cl.son.swap(backup_.son); cl.pspr.swap(backup_.pspr); cl.pon.swap(backup_.pon);
  springs_flat(backup_.hist_start, backup_.hist_flat);
  cl.spr.swap(backup_.spr); cl.son.swap(backup_.son); cl.pspr.swap(backup_.pspr); cl.pon.swap(backup_.pon);
  backup_.hot = false;
}

// The list's rows (start) and each entry's partner id (the slot's key names it, so this holds also
// while the grains' arrays are being permuted).
void Solver::list_rows(std::vector<std::int32_t>& st, std::vector<Index>& pid) const {
  const ContactList& cl = cl_;
  st = cl.start;
  const std::int64_t ne = static_cast<std::int64_t>(cl.slot.size());
  pid.resize(static_cast<std::size_t>(ne));
  Index* __restrict PID = pid.data();
#pragma omp parallel for schedule(static) num_threads(threads_for(ne, resolve_threads(mdl_.threads)))
  for (std::int64_t c = 0; c < ne; ++c) PID[c] = ContactList::key_id(cl.key[cl.slot[c]]);
}

// Before the list's entries change meaning (a rebuild, a re-sort's remap): where the step's backup
// holds a copy of the springs in the list's entries, it takes the list's rows and partner ids
// (Backup::rows: written per grain only at a restore), once they are complete and before the list
// changes, so that a failure later restores from them; else its springs go to the flat form.
// Returns whether it took them.
bool Solver::backup_takes_rows() {
  springs_unpend();
  if (!(springs_hot_ && backup_.valid && backup_.hot)) {
    backup_springs_to_flat();
    return false;
  }
  if (backup_.epoch != cl_.epoch) throw Error(Status::SPHDEM_ERR_INTERNAL, "backup: the contact list changed before its springs were saved");
  list_rows(backup_.old_start, backup_.old_pid);
  backup_.hot = false;
  backup_.rows = true;
  return true;
}

// The springs of a backup that took over a list's old rows (Backup::rows), per grain in the flat
// form: each grain's contacts in the old list's order, then its planes, as springs_flat.
void Solver::backup_rows_to_flat() {
  Backup& b = backup_;
  const std::size_t n = b.old_start.size() - 1, np = mdl_.planes.size();
  b.hist_start.resize(n + 1);
  b.hist_start[0] = 0;
  for (std::size_t i = 0; i < n; ++i) {
    std::int32_t k = 0;
    for (std::int32_t c = b.old_start[i]; c < b.old_start[i + 1]; ++c) k += b.son[c] ? 1 : 0;
    for (std::size_t q = 0; q < np; ++q) k += b.pon[i * np + q] ? 1 : 0;
    b.hist_start[i + 1] = b.hist_start[i] + k;
  }
  b.hist_flat.resize(static_cast<std::size_t>(b.hist_start[n]));
  ContactHistory* out = b.hist_flat.data();
  for (std::size_t i = 0; i < n; ++i) {
    for (std::int32_t c = b.old_start[i]; c < b.old_start[i + 1]; ++c)
      if (b.son[c]) *out++ = ContactHistory{b.old_pid[c], b.spr[c]};
    for (std::size_t q = 0; q < np; ++q)
      if (b.pon[i * np + q]) *out++ = ContactHistory{-1 - static_cast<Index>(q), b.pspr[i * np + q]};
  }
  b.rows = false;
}

void Solver::stage_grain_pack() {
  double dmax = 0;
  for (double d : gr_.d) dmax = std::max(dmax, d);
  if (eff_.contacts) update_contact_pack(dmax);
  if (eff_.coupling) {
    double hc = mdl_.hc;
    if (!mdl_.hc_constant) {
      hc = 0;
      for (double h : fl_.h) hc = std::max(hc, h);
    }
    pack_grains(gpk_, std::max(2.0 * hc, dmax), false);
  }
}


namespace {
// Normal laws: force magnitude (positive = repulsive) for overlap delta, closing speed ddot,
// effective radius R and reduced mass mred; kt: the tangential stiffness basis (k_n, or the Hertz
// contact's tangent stiffness).
// beta: the normal dashpot coefficient (the tangential dashpot has the same damping ratio).
struct LinearLaw {
  double k, beta0, e;
  bool use_e;
  double two_zeta = 0;  // 2 zeta for e given (restitution_damping_ratio: once, not per pair)
  inline double normal(double delta, double ddot, double, double mred, double& kt, double& beta) const {
    beta = use_e ? two_zeta * std::sqrt(k * mred) : beta0;  // beta = 2 zeta sqrt(k mred)
    kt = k;
    return k * delta + beta * ddot;
  }
};
struct HertzLaw {
  double E, zeta;  // E*: effective modulus of a pair; zeta from the restitution coefficient
  inline double normal(double delta, double ddot, double R, double mred, double& kt, double& beta) const {
    const double sq = std::sqrt(R * delta);
    const double Sn = 2.0 * E * sq;  // tangent stiffness dF/ddelta
    kt = Sn;
    // Tsuji-type damping: 2 sqrt(5/6) zeta sqrt(S_n m*)
    beta = 1.8257418583505538 * zeta * std::sqrt(Sn * mred);
    return (4.0 / 3.0) * E * sq * delta + beta * ddot;
  }
};

// The tangential spring-dashpot of a contact: carry the spring into the current tangent plane
// (keeping its length), add the tangential slip vt dt, cap spring + dashpot at the Coulomb limit
// mu |fn| (the spring then holds what the cap leaves); returns the force on this grain.
inline Vec3 tangential(Vec3& xi, const Vec3& n, const Vec3& vt, double dt, double kt, double bt, double mu,
                       double fn) {
  // squared lengths where a length is not needed: one square root for the rotation, one only
  // when the Coulomb cap acts (the contact loop's cost is this arithmetic)
  const double len2 = xi.squaredNorm();
  xi -= xi.dot(n) * n;
  const double lp2 = xi.squaredNorm();
  if (lp2 > 0) xi *= std::sqrt(len2 / lp2);
  xi += dt * vt;
  Vec3 ft = -kt * xi - bt * vt;
  const double fmax = mu * std::max(fn, 0.0), fm2 = ft.squaredNorm();
  if (fm2 > fmax * fmax) {
    ft *= fmax / std::sqrt(fm2);
    xi = kt > 0 ? Vec3(-(ft + bt * vt) / kt) : Vec3::Zero().eval();
  }
  return ft;
}

// A chunk's results, per entry (index: entry - first entry of the chunk)
// (the partner's reaction and the springs are written by the vector pass itself, to their places)
struct ContactScratch {
  static constexpr int kCap = 128;  // entries per chunk (the scratch stays in L1)
  alignas(64) double fx[kCap + 8], fy[kCap + 8], fz[kCap + 8];  // force on the owner
  alignas(64) double tix[kCap + 8], tiy[kCap + 8], tiz[kCap + 8];  // torque on the owner
};

#ifdef SPHDEM_GCC105593
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif
#ifdef __AVX512F__
// The contact pass's pairs eight list entries at a time (AVX-512): the same arithmetic as
// contacts_loop's scalar pair (law, tangential spring), lane by lane, without a branch, so that
// neither the contact test nor the Coulomb cap costs a misprediction and the square roots and
// divisions of eight pairs run together. The owners' and partners' slots (two cache lines each)
// are transposed into one register per field; the results go to a chunk's scratch in entry order,
// which the per-grain pass then sums in the scalar loop's order and scatters to the partners.
struct V8 {
  __m512d v;
  V8() = default;
  V8(__m512d a) : v(a) {}
  explicit V8(double a) : v(_mm512_set1_pd(a)) {}
  friend V8 operator+(V8 a, V8 b) { return _mm512_add_pd(a.v, b.v); }
  friend V8 operator-(V8 a, V8 b) { return _mm512_sub_pd(a.v, b.v); }
  friend V8 operator*(V8 a, V8 b) { return _mm512_mul_pd(a.v, b.v); }
  friend V8 operator/(V8 a, V8 b) { return _mm512_div_pd(a.v, b.v); }
  V8 operator-() const { return _mm512_sub_pd(_mm512_setzero_pd(), v); }
};
inline V8 vsqrt(V8 a) { return _mm512_sqrt_pd(a.v); }
inline V8 vmax(V8 a, V8 b) { return _mm512_max_pd(a.v, b.v); }
inline V8 vsel(__mmask8 m, V8 yes, V8 no) { return _mm512_mask_blend_pd(m, no.v, yes.v); }
inline __mmask8 vlt(V8 a, V8 b) { return _mm512_cmp_pd_mask(a.v, b.v, _CMP_LT_OQ); }
inline __mmask8 vgt(V8 a, V8 b) { return _mm512_cmp_pd_mask(a.v, b.v, _CMP_GT_OQ); }
inline __mmask8 vne(V8 a, V8 b) { return _mm512_cmp_pd_mask(a.v, b.v, _CMP_NEQ_UQ); }
struct V3 {
  V8 x, y, z;
  friend V3 operator+(const V3& a, const V3& b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
  friend V3 operator-(const V3& a, const V3& b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
  friend V3 operator*(V8 s, const V3& a) { return {s * a.x, s * a.y, s * a.z}; }
};
inline V8 dot(const V3& a, const V3& b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
inline V3 cross(const V3& a, const V3& b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
inline V3 vsel(__mmask8 m, const V3& yes, const V3& no) { return {vsel(m, yes.x, no.x), vsel(m, yes.y, no.y), vsel(m, yes.z, no.z)}; }

// rows r[0..7] (eight doubles each) -> columns c[0..7]
inline void transpose8(const __m512d r[8], __m512d c[8]) {
  // (two-source permutes throughout: GCC 12 warns of the undefined pass-through operand of the
  // unpack and 128-bit-lane shuffle intrinsics)
  const __m512i lo = _mm512_setr_epi64(0, 8, 2, 10, 4, 12, 6, 14), hi = _mm512_setr_epi64(1, 9, 3, 11, 5, 13, 7, 15);
  const __m512i ev = _mm512_setr_epi64(0, 1, 4, 5, 8, 9, 12, 13), od = _mm512_setr_epi64(2, 3, 6, 7, 10, 11, 14, 15);
  auto P = [](__m512d a, __m512i i, __m512d b) { return _mm512_permutex2var_pd(a, i, b); };
  const __m512d t0 = P(r[0], lo, r[1]), t1 = P(r[0], hi, r[1]);
  const __m512d t2 = P(r[2], lo, r[3]), t3 = P(r[2], hi, r[3]);
  const __m512d t4 = P(r[4], lo, r[5]), t5 = P(r[4], hi, r[5]);
  const __m512d t6 = P(r[6], lo, r[7]), t7 = P(r[6], hi, r[7]);
  const __m512d u0 = P(t0, ev, t2), u1 = P(t0, od, t2), u2 = P(t1, ev, t3), u3 = P(t1, od, t3);
  const __m512d v0 = P(t4, ev, t6), v1 = P(t4, od, t6), v2 = P(t5, ev, t7), v3 = P(t5, od, t7);
  c[0] = P(u0, ev, v0);
  c[4] = P(u0, od, v0);
  c[2] = P(u1, ev, v1);
  c[6] = P(u1, od, v1);
  c[1] = P(u2, ev, v2);
  c[5] = P(u2, od, v2);
  c[3] = P(u3, ev, v3);
  c[7] = P(u3, od, v3);
}

// The fields of eight slots (Solver::GrainPacked::Slot: x y z r vx vy vz m | wx wy wz I ux uy uz -)
struct SlotsV {
  V3 x, v, w, u;
  V8 r, m, I;
};
template <bool Second>
inline SlotsV load_slots(const double* base, const std::int32_t idx[8]) {
  SlotsV o;
  __m512d rows[8], col[8];
  for (int l = 0; l < 8; ++l) rows[l] = _mm512_loadu_pd(base + 16 * static_cast<std::ptrdiff_t>(idx[l]));
  transpose8(rows, col);
  o.x = {col[0], col[1], col[2]};
  o.r = col[3];
  o.v = {col[4], col[5], col[6]};
  o.m = col[7];
  if constexpr (Second) {
    for (int l = 0; l < 8; ++l) rows[l] = _mm512_loadu_pd(base + 16 * static_cast<std::ptrdiff_t>(idx[l]) + 8);
    transpose8(rows, col);
    o.w = {col[0], col[1], col[2]};
    o.I = col[3];
    o.u = {col[4], col[5], col[6]};
  }
  return o;
}

struct LinearLawV {
  V8 k, beta0, two_zeta;
  bool use_e;
  explicit LinearLawV(const LinearLaw& l) : k(l.k), beta0(l.beta0), two_zeta(l.two_zeta), use_e(l.use_e) {}
  inline V8 normal(V8 delta, V8 ddot, V8, V8 mred, V8& kt, V8& beta) const {
    beta = use_e ? two_zeta * vsqrt(k * mred) : beta0;
    kt = k;
    return k * delta + beta * ddot;
  }
};
struct HertzLawV {
  V8 E, zeta;
  explicit HertzLawV(const HertzLaw& l) : E(l.E), zeta(l.zeta) {}
  inline V8 normal(V8 delta, V8 ddot, V8 R, V8 mred, V8& kt, V8& beta) const {
    const V8 sq = vsqrt(R * delta);
    const V8 Sn = V8(2.0) * E * sq;
    kt = Sn;
    beta = V8(1.8257418583505538) * zeta * vsqrt(Sn * mred);
    return V8(4.0 / 3.0) * E * sq * delta + beta * ddot;
  }
};

template <class L> struct VectorLaw;
template <> struct VectorLaw<LinearLaw> { using type = LinearLawV; };
template <> struct VectorLaw<HertzLaw> { using type = HertzLawV; };

// Entries [cb, ce) (whole rows: owner own[c], partner slot lst[c]): the forces and torques on the
// owners into sc (index c - cb), which the per-grain pass sums; the partners' reactions (force and,
// with friction, torque: 48 bytes) to their places in the partners' incoming ranges, react[in_pos[c]]
// (ContactList::in_pos, pf), and the springs after the step to spr_out/son_out (read from spr/son,
// which may be the same arrays: each block is read before it is written). omax: the largest
// overlap / R per lane; ne: the list's length.
template <class LawV, bool Fric, class CrossedRij>
void contact_entries_avx512(const double* slots, const std::int32_t* own, const std::int32_t* lst, const Vec3* spr,
                            const std::uint8_t* son, Vec3* spr_out, std::uint8_t* son_out, std::int32_t cb,
                            std::int32_t ce, const LawV& law, double dt, double kt_ratio, double sqrt_ratio, double mu,
                            ContactScratch& sc, V8& omax, std::int32_t ne, const std::int32_t* in_pos, Vec3* react,
                            const std::int8_t* wr, CrossedRij&& crossed_rij) {
  constexpr std::int32_t kPrefetchAhead = 16, kSpringAhead = 64;
  const V8 zero(0.0), one(1.0), half(0.5), vdt(dt), vkr(kt_ratio), vsr(sqrt_ratio), vmu(mu);
  // the springs back from x, y, z (one register each) into 24 interleaved doubles (x0 y0 z0 x1 ...;
  // deinterleave3 takes them out)
  const __m512i oa1 = _mm512_setr_epi64(0, 8, 0, 1, 9, 0, 2, 10), oa2 = _mm512_setr_epi64(0, 1, 8, 3, 4, 9, 6, 7);
  const __m512i ob1 = _mm512_setr_epi64(0, 3, 11, 0, 4, 12, 0, 5), ob2 = _mm512_setr_epi64(10, 1, 2, 11, 4, 5, 12, 7);
  const __m512i oc1 = _mm512_setr_epi64(13, 0, 6, 14, 0, 7, 15, 0), oc2 = _mm512_setr_epi64(0, 13, 2, 3, 14, 5, 6, 15);
  for (std::int32_t c0 = cb; c0 < ce; c0 += 8) {
    const int cnt = std::min<std::int32_t>(8, ce - c0);
    const __mmask8 valid = static_cast<__mmask8>((1u << cnt) - 1u);
    const bool whole = cnt == 8;  // (a whole block: vector loads and plain stores)
    alignas(32) std::int32_t io[8], ip[8];
    [[maybe_unused]] __mmask8 onm = 0;
    __mmask8 cr = 0;
#if defined(__AVX512BW__) && defined(__AVX512VL__)
    if (whole) {
      // a whole block by vector loads: the owners and partners, the springs' flags (8 bytes), and
      // (wr, padded by a byte) each owner's three crossing codes as one 32-bit word less its 4th byte
      const __m256i vo = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(own + c0));
      _mm256_store_si256(reinterpret_cast<__m256i*>(io), vo);
      _mm256_store_si256(reinterpret_cast<__m256i*>(ip), _mm256_loadu_si256(reinterpret_cast<const __m256i*>(lst + c0)));
      if constexpr (Fric)
        onm = static_cast<__mmask8>(
            _mm_cmpneq_epi8_mask(_mm_loadl_epi64(reinterpret_cast<const __m128i*>(son + c0)), _mm_setzero_si128()));
      if (wr) {
        const __m256i w = _mm256_i32gather_epi32(reinterpret_cast<const int*>(wr), _mm256_mullo_epi32(vo, _mm256_set1_epi32(3)), 1);
        cr = _mm256_test_epi32_mask(w, _mm256_set1_epi32(0x00FFFFFF));
      }
    } else
#endif
    {
      for (int l = 0; l < 8; ++l) {
        const std::int32_t c = c0 + std::min(l, cnt - 1);  // (lanes past the end repeat the last entry)
        io[l] = own[c];
        ip[l] = lst[c];
        if constexpr (Fric) onm |= static_cast<__mmask8>((son[c] != 0 && l < cnt) ? 1u << l : 0u);
      }
      // owners that crossed a periodic face since the build (wr): their pairs' separations as the
      // scalar pass takes them (crossed_rij), the rest of the arithmetic the same for every lane
      if (wr)
        for (int l = 0; l < cnt; ++l) {
          const std::int32_t i = io[l];
          if (wr[3 * i] | wr[3 * i + 1] | wr[3 * i + 2]) cr |= static_cast<__mmask8>(1u << l);
        }
    }
    // the partners' slots are scattered (the pass waits on memory): ask for those of the block
    // after next (the list's array runs on past the chunk)
    for (int l = 0; l < 8; ++l) {
      const std::int32_t c = c0 + kPrefetchAhead + l;
      if (c < ne) {
        const double* a = slots + 16 * static_cast<std::ptrdiff_t>(lst[c]);
        __builtin_prefetch(a);
        if constexpr (Fric) __builtin_prefetch(a + 8);
      }
    }
    if constexpr (Fric) {  // the springs (in sequence, a stream the hardware may not follow here)
      const char* a = reinterpret_cast<const char*>(spr + c0 + kSpringAhead);
      __builtin_prefetch(a);
      __builtin_prefetch(a + 64);
      __builtin_prefetch(a + 128);
    }
    // the places of the reactions of the block after next (scattered over the partners' incoming
    // ranges)
    for (int l = 0; l < 8; ++l) {
      const std::int32_t c = c0 + kPrefetchAhead + l;
      if (c < ne) {
        const Vec3* a = react + (Fric ? 2 : 1) * static_cast<std::size_t>(in_pos[c]);
        __builtin_prefetch(a, 1);
        if constexpr (Fric) __builtin_prefetch(reinterpret_cast<const char*>(a) + 47, 1);
      }
    }
    const SlotsV A = load_slots<Fric>(slots, io), B = load_slots<Fric>(slots, ip);
    V3 rij = A.x - B.x;
    if (cr) {
      alignas(64) double bx[8], by[8], bz[8];
      for (int l = 0; l < 8; ++l)
        if ((cr >> l) & 1u) {
          const Vec3 d = crossed_rij(io[l], c0 + l);
          bx[l] = d[0];
          by[l] = d[1];
          bz[l] = d[2];
        }
      rij = vsel(cr, V3{_mm512_load_pd(bx), _mm512_load_pd(by), _mm512_load_pd(bz)}, rij);
    }
    const V8 sum_r = A.r + B.r, r2 = dot(rij, rij);
    const __mmask8 in = vlt(r2, sum_r * sum_r) & vne(r2, zero) & valid;
    const V8 r = vsqrt(r2);
    const V3 n = (one / r) * rij;  // from j to i
    const V8 delta = sum_r - r;
    const V8 ddot = -dot(A.v - B.v, n);
    const V8 R = A.r * B.r / sum_r, mred = A.m * B.m / (A.m + B.m);
    V8 kt, beta;
    const V8 fn = law.normal(delta, ddot, R, mred, kt, beta);
    V3 fc = fn * n;
    omax = vmax(omax, vsel(in, delta / R, zero));
    const std::size_t k = static_cast<std::size_t>(c0 - cb);
    V3 tjv{zero, zero, zero};  // the torque on the partner (friction)
    if constexpr (Fric) {
      const V8 li = A.r - half * delta, lj = B.r - half * delta;
      const V3 vrel = (A.u - B.u) - cross(li * A.w + lj * B.w, n);
      const V3 vt = vrel - dot(vrel, n) * n;
      const double* sp = reinterpret_cast<const double*>(spr + c0);
      const int nd = 3 * cnt;
      const __mmask8 m0 = static_cast<__mmask8>(nd >= 8 ? 0xFF : (1u << nd) - 1u),
                     m1 = static_cast<__mmask8>(nd >= 16 ? 0xFF : nd <= 8 ? 0 : (1u << (nd - 8)) - 1u),
                     m2 = static_cast<__mmask8>(nd <= 16 ? 0 : (1u << (nd - 16)) - 1u);
      const __m512d s0 = whole ? _mm512_loadu_pd(sp) : _mm512_maskz_loadu_pd(m0, sp);
      const __m512d s1 = whole ? _mm512_loadu_pd(sp + 8) : _mm512_maskz_loadu_pd(m1, sp + 8);
      const __m512d s2 = whole ? _mm512_loadu_pd(sp + 16) : _mm512_maskz_loadu_pd(m2, sp + 16);
      V3 old;
      deinterleave3(s0, s1, s2, old.x.v, old.y.v, old.z.v);
      V3 xs = vsel(onm, old, V3{zero, zero, zero});  // a new contact starts with a relaxed spring
      const V8 ktp = vkr * kt, bt = vsr * beta;
      // tangential(): into the tangent plane keeping the length, the slip, the Coulomb cap
      const V8 len2 = dot(xs, xs);
      xs = xs - dot(xs, n) * n;
      const V8 lp2 = dot(xs, xs);
      xs = vsel(vgt(lp2, zero), vsqrt(len2 / lp2), one) * xs;
      xs = xs + vdt * vt;
      V3 ft = (-ktp) * xs - bt * vt;
      const V8 fmax = vmu * vmax(fn, zero), fm2 = dot(ft, ft);
      const __mmask8 cap = vgt(fm2, fmax * fmax);
      const V3 ftc = (fmax / vsqrt(fm2)) * ft;
      const V3 fb = ftc + bt * vt;
      const V3 xsc = vsel(vgt(ktp, zero), V3{-fb.x / ktp, -fb.y / ktp, -fb.z / ktp}, V3{zero, zero, zero});
      ft = vsel(cap, ftc, ft);
      xs = vsel(cap, xsc, xs);
      fc = fc + ft;
      const V3 ti = cross((-li) * n, ft), tj = cross((-lj) * n, ft);  // the partner: -ft at lever arm +lj n
      const V3 so = vsel(in, xs, old);  // (no contact: the spring is left as it was, and is off)
      _mm512_store_pd(sc.tix + k, vsel(in, ti.x, zero).v);
      _mm512_store_pd(sc.tiy + k, vsel(in, ti.y, zero).v);
      _mm512_store_pd(sc.tiz + k, vsel(in, ti.z, zero).v);
      double* so_out = reinterpret_cast<double*>(spr_out + c0);
      const __m512d sp0 = _mm512_permutex2var_pd(_mm512_permutex2var_pd(so.x.v, oa1, so.y.v), oa2, so.z.v);
      const __m512d sp1 = _mm512_permutex2var_pd(_mm512_permutex2var_pd(so.x.v, ob1, so.y.v), ob2, so.z.v);
      const __m512d sp2 = _mm512_permutex2var_pd(_mm512_permutex2var_pd(so.x.v, oc1, so.y.v), oc2, so.z.v);
      // (stores under a mask are slow on AMD's cores: plain ones for a whole block)
      if (whole) {
        _mm512_storeu_pd(so_out, sp0);
        _mm512_storeu_pd(so_out + 8, sp1);
        _mm512_storeu_pd(so_out + 16, sp2);
      } else {
        _mm512_mask_storeu_pd(so_out, m0, sp0);
        _mm512_mask_storeu_pd(so_out + 8, m1, sp1);
        _mm512_mask_storeu_pd(so_out + 16, m2, sp2);
      }
#if defined(__AVX512BW__) && defined(__AVX512VL__)
      if (whole)
        _mm_storel_epi64(reinterpret_cast<__m128i*>(son_out + c0), _mm_maskz_set1_epi8(in, 1));
      else
#endif
        for (int l = 0; l < cnt; ++l) son_out[c0 + l] = static_cast<std::uint8_t>((in >> l) & 1u);
      tjv = vsel(in, tj, V3{zero, zero, zero});
    }
    fc = vsel(in, fc, V3{zero, zero, zero});
    _mm512_store_pd(sc.fx + k, fc.x.v);
    _mm512_store_pd(sc.fy + k, fc.y.v);
    _mm512_store_pd(sc.fz + k, fc.z.v);
    // the partners' reactions, one entry per row of the transposed block: fx fy fz (tjx tjy tjz)
    const __m512d rows[8] = {fc.x.v, fc.y.v, fc.z.v, tjv.x.v, tjv.y.v, tjv.z.v, zero.v, zero.v};
    __m512d ent[8];
    transpose8(rows, ent);
    // (48 or 24 bytes each by two plain stores: a store under a mask is slow on AMD's cores)
    for (int l = 0; l < cnt; ++l) {
      double* a = reinterpret_cast<double*>(react + (Fric ? 2 : 1) * static_cast<std::size_t>(in_pos[c0 + l]));
      if constexpr (Fric) {
        _mm256_storeu_pd(a, _mm512_castpd512_pd256(ent[l]));
        _mm_storeu_pd(a + 4, _mm512_extractf64x2_pd(ent[l], 2));
      } else {
        _mm_storeu_pd(a, _mm512_castpd512_pd128(ent[l]));
        _mm_store_sd(a + 2, _mm512_extractf64x2_pd(ent[l], 1));
      }
    }
  }
}
#endif

}  // namespace

template <class Law, bool Fric, bool Roll>
void Solver::contacts_loop() {
  constexpr bool Rot = Fric || Roll;
  const int nt = resolve_threads(mdl_.threads);
  const GrainPacked& g = gpc_;
  ContactList& cl = cl_;
  const std::int64_t n = static_cast<std::int64_t>(gr_.size());
  const auto& planes = mdl_.planes;
  Law law;
  if constexpr (std::is_same_v<Law, LinearLaw>) {
    law.k = mdl_.kn;
    law.beta0 = mdl_.damping;
    law.e = mdl_.restitution;
    law.use_e = mdl_.restitution > 0;
    if (law.use_e) law.two_zeta = 2.0 * restitution_damping_ratio(law.e);
  } else {
    law.E = mdl_.E_eff;
    law.zeta = restitution_damping_ratio(mdl_.restitution > 0 ? mdl_.restitution : 1.0);
  }
  const double mu = mdl_.mu_fric, kt_ratio = mdl_.kt_ratio, mur = mdl_.mu_roll;
  const double sqrt_ratio = std::sqrt(kt_ratio);  // the tangential dashpot: the normal damping ratio
  const double dt = contact_dt_;  // slip accumulates over the time the grains moved
  const double dt_roll = dt_pending_;
  double omax = 0.0;
  const std::size_t ne = cl.slot.size();
  // the reactions: with rotation, force and partner torque side by side (one scattered write of 48
  // bytes per pair instead of two of 24 into two arrays)
  constexpr std::size_t RS = Rot ? 2 : 1;
  cl.pf.resize(RS * ne);
  Vec3* __restrict PF = cl.pf.data();
  const std::size_t np = planes.size();
  // the springs live in the list's entries (and per grain and plane) while the list stands: no
  // search, no per-grain allocation (the history's other home, gr_.hist, is filled on demand)
  // (SPRI ... PONI: where the step's starting springs are read: the list's own arrays, or, where
  // the step's backup took those arrays over (backup_.springs_pending), the backup's; either way
  // each entry is read before it is written, so the pointers are not restrict: they may alias)
  Vec3 *SPR = nullptr, *PSPR = nullptr;
  std::uint8_t *SON = nullptr, *PON = nullptr;
  const Vec3 *SPRI = nullptr, *PSPRI = nullptr;
  const std::uint8_t *SONI = nullptr, *PONI = nullptr;
  if constexpr (Fric) {
    if (!springs_hot_) springs_from_hist();
    SPR = cl.spr.data();
    SON = cl.son.data();
    PSPR = cl.pspr.data();
    PON = cl.pon.data();
    const bool bk = backup_.springs_pending;
    if (bk && (backup_.spr.size() != cl.spr.size() || backup_.pspr.size() != cl.pspr.size()))
      throw Error(Status::SPHDEM_ERR_INTERNAL, "contacts: the backup's springs do not match the contact list");
    SPRI = bk ? backup_.spr.data() : SPR;
    SONI = bk ? backup_.son.data() : SON;
    PSPRI = bk ? backup_.pspr.data() : PSPR;
    PONI = bk ? backup_.pon.data() : PON;
    backup_.springs_pending = false;  // (all written below, into the list's arrays)
  }
  const GrainPacked::Slot* __restrict CS = g.cs.data();
  const std::int8_t* __restrict WR = cl.wrapped ? cl.wrap.data() : nullptr;
  const Vec3 L = box_.length();
  constexpr std::int32_t kAhead = 8;  // entries between a prefetch and the use
  const std::int32_t nei = static_cast<std::int32_t>(ne);
  // Pass 1: each grain evaluates the pairs of its half of the list (the force on it, and on the
  // partner the opposite force, stored at the entry's place in the partner's incoming range) and
  // its wall planes, and keeps the springs of those contacts. Pass 2: each grain adds the other
  // side of the pairs that name it, in the canonical order of its incoming range (reading it in
  // sequence: reading the entries scattered was a fifth of the pass on a 50k bed). Each place is
  // written by one entry: no atomics, and the sums do not depend on the number of threads.
  // Pass 1's work is split in contiguous ranges of grains with equal shares of list entries (plus
  // one per grain for its planes and its own data), the same ranges every step while the list
  // stands: each thread keeps working on the grains whose slots, forces and springs its cache
  // holds (dynamic chunks moved them between the cores every step, which cost more than the
  // imbalance they removed).
  const std::int32_t* __restrict CST = cl.start.data();
  const std::int32_t* __restrict IP = cl.in_pos.data();
  // (in the shares of the work the threads' times gave: parallel.hpp, SplitShares)
  SplitShares& shares = balance_.contacts;
  if (cl.near_plane.size() != static_cast<std::size_t>(n))
    throw Error(Status::SPHDEM_ERR_INTERNAL, "contacts: the list's plane flags do not cover the grains");
  int team = 1;
#pragma omp parallel num_threads(nt) reduction(max : omax)
  {
  const int nth = omp_threads(), me = omp_thread();
  if (me == 0) team = nth;
  const double t0 = wall_seconds();
  auto before = [CST](long long i) -> long long { return CST ? CST[i] : 0; };  // (no list without grains)
  const std::int64_t i_begin = balanced_first(before, n, 1, me, nth, &shares),
                     i_end = balanced_first(before, n, 1, me + 1, nth, &shares);
  // the separation of entry c's pair for an owner i that crossed a periodic face since the build:
  // its own position and the partner's image as a new search would find them (both passes)
  auto crossed_rij = [&](std::int64_t i, std::int32_t c) -> Vec3 {
    PackSource src = g.cand[cl.slot[c]];
    for (int ax = 0; ax < 3; ++ax)
      src.shift[ax] = static_cast<std::int8_t>(src.shift[ax] - WR[3 * src.src + ax] + WR[3 * i + ax]);
    return gr_.x[i] - image_position(gr_.x[src.src], src, L);
  };
  // one grain's pairs and planes: its entries evaluated here, or (scr) taken from a chunk of them
  // evaluated eight at a time (scratch index: entry - cb)
  // the force and torque on grain i from its entries of a chunk evaluated eight at a time (scratch
  // index: entry - cb), in the row's order (zero for an entry not in contact)
  auto chunk_sums = [&](std::int64_t i, const ContactScratch& scr, std::int32_t cb, Vec3& f, Vec3& tq) {
    for (std::int32_t c = CST[i], ce = CST[i + 1]; c < ce; ++c) {
      const std::size_t k = static_cast<std::size_t>(c - cb);
      f += Vec3(scr.fx[k], scr.fy[k], scr.fz[k]);
      if constexpr (Rot) tq += Vec3(scr.tix[k], scr.tiy[k], scr.tiz[k]);
    }
  };
  auto grain = [&](std::int64_t i, const ContactScratch* scr, std::int32_t cb) {
    const GrainPacked::Slot& own = CS[i];  // natural slots: grain i is slot i
    // a grain that crossed a periodic face since the list was built: its slot (and its partners'
    // slots) hold the positions continued across the face, for the other grains; the grain itself
    // takes its own position and each partner's image as a new search would, so that the
    // arithmetic (and the result, to the bit) is that of a list built now
    const bool crossed = WR && (WR[3 * i] | WR[3 * i + 1] | WR[3 * i + 2]);
    const Vec3 xi = crossed ? gr_.x[i] : Vec3(own.x, own.y, own.z);
    const Vec3 vi(own.vx, own.vy, own.vz);
    const double ri = own.r, mi = own.m;
    Vec3 f = Vec3::Zero(), tq = Vec3::Zero();
    // rotation: the slip velocity at the contact uses the step's mid-point velocities (those that
    // moved the grains), the same on both sides of a pair.
    Vec3 wi = Vec3::Zero(), vmi = Vec3::Zero();
    if constexpr (Rot) wi = Vec3(own.wx, own.wy, own.wz);
    if constexpr (Fric) vmi = Vec3(own.ux, own.uy, own.uz);
    const double Ii = own.I;
    // li, lj: lever arms from the centres to the contact point (the middle of a pair's overlap, the
    // plane's surface), so that the contact torques and the force couple conserve angular momentum.
    // Returns the force on this grain; tqi, tqj: the torques on this grain and on the partner.
    // spring, on: the contact's tangential spring and whether it held one (friction only)
    auto contact = [&](const Vec3& nij, double delta, double ddot, double R, double mred, const Vec3& vmj,
                       const Vec3& wj, double li, double lj, double Ij, const Vec3* spring_in,
                       const std::uint8_t* on_in, Vec3* spring, std::uint8_t* on, Vec3& tqi,
                       Vec3& tqj) SPHDEM_ALWAYS_INLINE {
      double kt = 0, beta = 0;
      const double fn = law.normal(delta, ddot, R, mred, kt, beta);
      Vec3 fc = fn * nij;
      omax = std::max(omax, delta / R);
      if constexpr (Rot) {
        tqi.setZero();
        tqj.setZero();
      }
      if constexpr (Fric) {
        const Vec3 vrel = (vmi - vmj) - (li * wi + lj * wj).cross(nij);
        const Vec3 vt = vrel - vrel.dot(nij) * nij;
        Vec3 xs = *on_in ? *spring_in : Vec3::Zero();  // a new contact starts with a relaxed spring
        const Vec3 ft = tangential(xs, nij, vt, dt, kt_ratio * kt, sqrt_ratio * beta, mu, fn);
        *spring = xs;
        *on = 1;
        fc += ft;
        tqi = (-li * nij).cross(ft);
        tqj = (-lj * nij).cross(ft);  // the partner feels -ft at lever arm +lj n
      }
      if constexpr (Roll) {
        Vec3 wr = wi - wj;
        wr -= wr.dot(nij) * nij;
        const double wn = wr.norm();
        if (wn > 0) {
          // constant torque mu_r R* |f_n|, capped so that it cannot reverse the rolling in one step
          const double Ired = Ij > 0 ? Ii * Ij / (Ii + Ij) : Ii;
          double m = mur * R * std::max(fn, 0.0);
          if (dt_roll > 0) m = std::min(m, Ired * wn / dt_roll);
          tqi -= (m / wn) * wr;
          tqj += (m / wn) * wr;
        }
      }
      return fc;
    };
    // the partners of this grain's half of the list, then the exact test r < ri + rj
    const std::int32_t* __restrict lst = cl.slot.data();
    if (scr) {
      chunk_sums(i, *scr, cb, f, tq);  // (the reactions and the springs are in place)
    } else
    for (std::int32_t c = cl.start[i], ce = cl.start[i + 1]; c < ce; ++c) {
      // the partners' slots are scattered (the loop waits on memory): ask for those of the entries
      // a few ahead, which run on into the next grains' rows
      if (c + kAhead < nei) {
        const GrainPacked::Slot* ahead = CS + lst[c + kAhead];
        __builtin_prefetch(ahead);
        if constexpr (Rot) __builtin_prefetch(reinterpret_cast<const char*>(ahead) + 64);
      }
      const GrainPacked::Slot& p = CS[lst[c]];
      const Vec3 rij = crossed ? crossed_rij(i, c) : Vec3(xi[0] - p.x, xi[1] - p.y, xi[2] - p.z);
      const double rs = p.r;
      const double sum_r = ri + rs;
      const double r2 = rij.squaredNorm();
      if (r2 >= sum_r * sum_r || r2 == 0.0) {
        PF[RS * IP[c]].setZero();
        if constexpr (Rot) PF[RS * IP[c] + 1].setZero();
        if constexpr (Fric) SON[c] = 0;  // the contact ended (or never began): no spring
        continue;
      }
      const double r = std::sqrt(r2);
      const Vec3 nij = rij * (1.0 / r);  // from j to i
      const double delta = sum_r - r;
      const double ddot = -(vi - Vec3(p.vx, p.vy, p.vz)).dot(nij);  // closing speed
      Vec3 vmj = Vec3::Zero(), wj = Vec3::Zero();
      if constexpr (Fric) vmj = Vec3(p.ux, p.uy, p.uz);
      if constexpr (Rot) wj = Vec3(p.wx, p.wy, p.wz);
      Vec3 ti, tj;
      const Vec3 fc = contact(nij, delta, ddot, ri * rs / sum_r, mi * p.m / (mi + p.m), vmj, wj, ri - 0.5 * delta,
                              rs - 0.5 * delta, p.I, SPRI + c, SONI + c, SPR + c, SON + c, ti, tj);
      PF[RS * IP[c]] = fc;
      f += fc;
      if constexpr (Rot) {
        PF[RS * IP[c] + 1] = tj;
        tq += ti;
      }
    }
    // (the planes and their springs through locals, as above)
    const auto* const pls = planes.data();
    const std::size_t npl = np;
    std::uint8_t* const pon = PON;
    for (std::size_t q = 0; q < npl; ++q) {
      const auto& pl = pls[q];
      const double dist = (xi - pl.p).dot(pl.n);
      const double delta = ri - dist;
      const std::size_t e = static_cast<std::size_t>(i) * npl + q;
      if (delta <= 0) {
        if constexpr (Fric) pon[e] = 0;
        continue;
      }
      Vec3 ti, tj;
      f += contact(pl.n, delta, -vi.dot(pl.n), ri, mi, Vec3::Zero(), Vec3::Zero(), dist, 0.0, 0.0, PSPRI + e, PONI + e,
                   PSPR + e, pon + e, ti, tj);
      if constexpr (Rot) tq += ti;
    }
    gr_.f_contact[i] = f;
    if constexpr (Rot) gr_.torque[i] = tq;
  };
  bool done = false;
#ifdef __AVX512F__
  // eight entries at a time, in chunks of whole rows (a row longer than a chunk: one by one); not
  // with rolling resistance
  if constexpr (!Roll) {
    using LawV = typename VectorLaw<Law>::type;
    const LawV lawv(law);
    ContactScratch scr;
    V8 om(0.0);
    // (locals: the byte stores below may alias anything the lambdas' captures reach)
    const Model::Plane* const pls_l = planes.data();
    std::uint8_t* const pon_l = PON;
    const std::uint8_t* const NPL = cl.near_plane.data();
    Vec3* const FC = gr_.f_contact.data();
    Vec3* const TQ = Rot ? gr_.torque.data() : nullptr;
    const double* slots = reinterpret_cast<const double*>(CS);
    static_assert(sizeof(GrainPacked::Slot) == 16 * sizeof(double), "contact_entries_avx512: the slot's layout");
    std::int64_t i = i_begin;
    while (i < i_end) {
      const std::int32_t cb = CST[i];
      std::int64_t ie = i;
      while (ie < i_end && CST[ie + 1] - cb <= ContactScratch::kCap) ++ie;
      if (ie == i) {
        grain(i++, nullptr, 0);
        continue;
      }
      contact_entries_avx512<LawV, Fric>(slots, cl.own.data(), cl.slot.data(), SPRI, SONI, SPR, SON, cb, CST[ie], lawv,
                                         dt, kt_ratio, sqrt_ratio, mu, scr, om, nei, IP, PF, WR, crossed_rij);
      // the chunk's grains: the sums of their entries here; a grain near a wall plane (a margin
      // of 1e-9 r around the exact test, which grain() makes) is left to grain(); one that lay
      // farther than the skin from every plane at the build (NPL) cannot be near one, unless it
      // crossed a periodic face
      for (; i < ie; ++i) {
        const bool crossed = WR && (WR[3 * i] | WR[3 * i + 1] | WR[3 * i + 2]);
        bool near = false;
        if (crossed || NPL[i]) {
          const GrainPacked::Slot& own = CS[i];
          const Vec3 xi = crossed ? gr_.x[i] : Vec3(own.x, own.y, own.z);
          const double reach = own.r * (1.0 + 1e-9);
          for (std::size_t q = 0; q < np; ++q) near |= (xi - pls_l[q].p).dot(pls_l[q].n) < reach;
        }
        if (near) {
          grain(i, &scr, cb);
          continue;
        }
        Vec3 f = Vec3::Zero(), tq = Vec3::Zero();
        chunk_sums(i, scr, cb, f, tq);
        if constexpr (Fric)
          for (std::size_t q = 0; q < np; ++q) pon_l[static_cast<std::size_t>(i) * np + q] = 0;
        FC[i] = f;
        if constexpr (Rot) TQ[i] = tq;
      }
    }
    alignas(64) double oml[8];
    _mm512_store_pd(oml, om.v);
    for (double o : oml) omax = std::max(omax, o);
    done = true;
  }
#endif
  if (!done)
    for (std::int64_t i = i_begin; i < i_end; ++i) grain(i, nullptr, 0);
  shares.record(me, wall_seconds() - t0);
#pragma omp barrier
#pragma omp for schedule(static)
  for (std::int64_t i = 0; i < n; ++i) {
    const std::int32_t b = cl.in_start[i], e = cl.in_start[i + 1];
    if (b == e) continue;
    // (force and torque in one pass over the 48-byte reactions)
    Vec3 f = gr_.f_contact[i];
    if constexpr (Rot) {
      Vec3 tq = gr_.torque[i];
      for (std::int32_t q = b; q < e; ++q) {
        f -= PF[RS * q];
        tq += PF[RS * q + 1];
      }
      gr_.torque[i] = tq;
    } else {
      for (std::int32_t q = b; q < e; ++q) f -= PF[RS * q];
    }
    gr_.f_contact[i] = f;
  }
  }
  shares.update(team);
  max_overlap_ = omax;
  if constexpr (Fric) hist_mirrored_ = false;
}

#ifdef SPHDEM_GCC105593
#pragma GCC diagnostic pop
#endif

void Solver::stage_contacts() {
  const bool hz = mdl_.contact == ContactModel::Hertz;
  const int key = (eff_.friction ? 1 : 0) + (eff_.rollingResistance ? 2 : 0);
  if (hz) {
    switch (key) {
      case 0: contacts_loop<HertzLaw, false, false>(); break;
      case 1: contacts_loop<HertzLaw, true, false>(); break;
      case 2: contacts_loop<HertzLaw, false, true>(); break;
      default: contacts_loop<HertzLaw, true, true>(); break;
    }
  } else {
    switch (key) {
      case 0: contacts_loop<LinearLaw, false, false>(); break;
      case 1: contacts_loop<LinearLaw, true, false>(); break;
      case 2: contacts_loop<LinearLaw, false, true>(); break;
      default: contacts_loop<LinearLaw, true, true>(); break;
    }
  }
}

void Solver::dem_substeps(double dt) {
  ScopedTimer tm(prof_["contacts.subSteps"]);
  const int S = mdl_.substeps, nt = resolve_threads(mdl_.threads);
  const double ds = dt / S, hs = 0.5 * ds, t0 = t_;
  const std::int64_t n = static_cast<std::int64_t>(gr_.size());
  const bool rot = eff_.rotation();
  // every acceleration but the contacts' is held over the fluid step
  a_hold_.resize(gr_.size());
  for (std::int64_t j = 0; j < n; ++j) a_hold_[j] = gr_.a[j] - gr_.f_contact[j] / gr_.m[j];
  double dmax = 0;
  for (double d : gr_.d) dmax = std::max(dmax, d);
  for (int s = 0; s < S; ++s) {
#pragma omp parallel for schedule(static) num_threads(nt)
    for (std::int64_t j = 0; j < n; ++j) {
      gr_.v[j] += hs * gr_.a[j];
      gr_.x[j] += ds * gr_.v[j];
      if (rot) gr_.w[j] += hs * gr_.alpha[j];
    }
    t_ = t0 + (s + 1) * ds;
    wrap_periodic();
    dt_pending_ = ds;
    contact_dt_ = ds;
    grains_done_ = false;
    update_contact_pack(dmax);
    stage_contacts();
#pragma omp parallel for schedule(static) num_threads(nt)
    for (std::int64_t j = 0; j < n; ++j) {
      gr_.a[j] = a_hold_[j] + gr_.f_contact[j] / gr_.m[j];
      gr_.v[j] += hs * gr_.a[j];
      if (rot) {
        gr_.alpha[j] = gr_.torque[j] / sphere_inertia(gr_.m[j], gr_.d[j]);
        gr_.w[j] += hs * gr_.alpha[j];
      }
    }
  }
  t_ = t0;
}

}  // namespace sphdem
