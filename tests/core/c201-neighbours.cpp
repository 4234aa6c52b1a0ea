// c201: the cell-list neighbour search with periodic ghost images finds exactly the pairs a brute
// force search with minimum-image distances finds.
#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <set>
#include <tuple>

#include "cmocka_cxx.hpp"
#include "sphdem/error.hpp"
#include "sphdem/filter.hpp"
#include "sphdem/grid.hpp"
#include "sphdem/memory.hpp"

using namespace sphdem;

static void run_case(std::array<bool, 3> periodic, double rc, int n, unsigned seed) {
  Box box;
  box.lo = Vec3(0, 0, 0);
  box.hi = Vec3(1.0, 0.7, 0.5);
  box.periodic = periodic;
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  std::vector<Vec3> x(n);
  for (auto& p : x) p = Vec3(U(rng) * 1.0, U(rng) * 0.7, U(rng) * 0.5);
  // packed set: owned + ghosts
  big_vector<PackSource> cand;
  for (int i = 0; i < n; ++i) cand.push_back({i, {0, 0, 0}});
  make_ghosts(x, box, rc, cand, false);
  const Vec3 L = box.length();
  std::vector<Vec3> pos(cand.size());
  for (std::size_t c = 0; c < cand.size(); ++c)
    pos[c] = x[cand[c].src] + Vec3(cand[c].shift[0] * L[0], cand[c].shift[1] * L[1], cand[c].shift[2] * L[2]);
  CellGrid g;
  big_vector<std::int32_t> order;
  g.build(pos, rc, order);
  std::vector<Vec3> sorted(pos.size());
  for (std::size_t s = 0; s < pos.size(); ++s) sorted[s] = pos[order[s]];
  // cell search: pairs (i, j, rounded distance)
  std::set<std::tuple<int, int, long long>> found, brute;
  for (int i = 0; i < n; ++i) {
    g.for_ranges(x[i], [&](std::int32_t b, std::int32_t e) {
      for (std::int32_t s = b; s < e; ++s) {
        const double r = (x[i] - sorted[s]).norm();
        const int j = cand[order[s]].src;
        if (r < rc && !(j == i && r == 0.0)) found.insert({i, j, std::llround(r * 1e12)});
      }
    });
  }
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      // all images within rc (rc <= L/2 here, so at most one per axis)
      for (int sx = -1; sx <= 1; ++sx)
        for (int sy = -1; sy <= 1; ++sy)
          for (int sz = -1; sz <= 1; ++sz) {
            if ((!periodic[0] && sx) || (!periodic[1] && sy) || (!periodic[2] && sz)) continue;
            const Vec3 d = x[i] - (x[j] + Vec3(sx * L[0], sy * L[1], sz * L[2]));
            const double r = d.norm();
            if (r < rc && !(i == j && sx == 0 && sy == 0 && sz == 0)) brute.insert({i, j, std::llround(r * 1e12)});
          }
    }
  assert_int_equal(found.size(), brute.size());
  assert_true(found == brute);
  assert_true(brute.size() > static_cast<std::size_t>(n));  // the test has real neighbours
}

static void test_open_box(void**) { run_case({false, false, false}, 0.11, 800, 1); }
static void test_periodic_xy(void**) { run_case({true, true, false}, 0.13, 800, 2); }
static void test_periodic_all(void**) { run_case({true, true, true}, 0.2, 600, 3); }

// The pair loops' filters (vectorised where the CPU allows: AVX-512, AVX2 with its permutation
// table and masked tails) keep exactly the candidates their definition keeps, in order, for every
// range length (the 8-wide blocks and the 1..7 tails), with candidates on the cut-off, at distance
// 0, and with the per-candidate cut-offs of the wall filter (+inf, -1).
static std::vector<std::int32_t> filter_reference(const std::vector<double>& x, const std::vector<double>& y,
                                                  const std::vector<double>& z, const std::vector<double>& c4, int b,
                                                  int e, const double* q, double qc, bool exclude_zero, int mode) {
  std::vector<std::int32_t> out;
  for (int k = b; k < e; ++k) {
    const double dx = q[0] - x[k], dy = q[1] - y[k], dz = q[2] - z[k];
    const double r2 = dx * dx + dy * dy + dz * dz;
    const double c = mode == 0 ? std::max(qc, c4[k]) : mode == 1 ? std::min(qc, c4[k]) : qc;
    if (r2 < c && (!exclude_zero || r2 > 0.0)) out.push_back(k);
  }
  return out;
}

static void test_filters_against_definition(void**) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  const int n = 600;
  std::vector<double> x(n), y(n), z(n), c4(n), cut(n);
  const double q[3] = {0.1, -0.2, 0.05};
  for (int k = 0; k < n; ++k) {
    x[k] = q[0] + U(rng);
    y[k] = q[1] + U(rng);
    z[k] = q[2] + U(rng);
    c4[k] = 0.5 + 0.5 * U(rng);
    cut[k] = U(rng) < 0 ? std::numeric_limits<double>::infinity() : -1.0;
    if (k % 17 == 0) { x[k] = q[0]; y[k] = q[1]; z[k] = q[2]; }  // distance 0
    if (k % 13 == 0) { x[k] = q[0] + 0.75; y[k] = q[1]; z[k] = q[2]; c4[k] = 0.5625; }  // on the cut-off
  }
  // the cut-offs from smoothing lengths (FromH): h with (2 h + skin)^2 = c4 to round-off, and the
  // squares of those h as the reference's array (the filters must agree on every candidate,
  // including those on a cut-off)
  // the kind of each candidate for FluidOnly (>= 0 where cut holds +inf: the same candidates kept)
  std::vector<std::int32_t> kind(n);
  for (int k = 0; k < n; ++k) kind[k] = cut[k] > 0 ? k : -1 - k;
  const double skin = 0.0625;
  std::vector<double> hk(n), c4h(n);
  for (int k = 0; k < n; ++k) {
    hk[k] = 0.5 * (std::sqrt(c4[k]) - skin);
    const double t = 2.0 * hk[k] + skin;
    c4h[k] = t * t;
  }
  const double qc = 0.6;
  int kept = 0, checked = 0;
  std::vector<std::int32_t> out(n + 64);
  for (int len = 0; len <= 40; ++len)
    for (int b = 0; b + len <= n; b += 37) {
      const int e = b + len;
      auto same = [&](int cnt, const std::vector<std::int32_t>& ref) {
        assert_int_equal(cnt, static_cast<int>(ref.size()));
        for (int t = 0; t < cnt; ++t) assert_int_equal(out[t], ref[t]);
        kept += cnt;
        ++checked;
      };
      same(filter_range<true>(x.data(), y.data(), z.data(), c4.data(), b, e, q[0], q[1], q[2], qc, out.data(), 0),
           filter_reference(x, y, z, c4, b, e, q, qc, true, 0));
      same(filter_range<false>(x.data(), y.data(), z.data(), c4.data(), b, e, q[0], q[1], q[2], qc, out.data(), 0),
           filter_reference(x, y, z, c4, b, e, q, qc, false, 0));
      same(filter_range<false, true>(x.data(), y.data(), z.data(), cut.data(), b, e, q[0], q[1], q[2], qc, out.data(), 0),
           filter_reference(x, y, z, cut, b, e, q, qc, false, 1));
      same(filter_range_const(x.data(), y.data(), z.data(), b, e, q[0], q[1], q[2], qc, out.data(), 0),
           filter_reference(x, y, z, c4, b, e, q, qc, false, 2));
      same(filter_range<true, false, false, NoRecord, true>(x.data(), y.data(), z.data(), hk.data(), b, e, q[0], q[1],
                                                             q[2], qc, out.data(), 0, NoRecord{}, skin),
           filter_reference(x, y, z, c4h, b, e, q, qc, true, 0));
      same(filter_range<false, false, false, NoRecord, false, true>(x.data(), y.data(), z.data(), nullptr, b, e, q[0],
                                                                     q[1], q[2], qc, out.data(), 0, NoRecord{}, 0.0,
                                                                     kind.data()),
           filter_reference(x, y, z, cut, b, e, q, qc, false, 1));
    }
  // the masks a filter records over a sequence of ranges rebuild its list exactly (the momentum
  // pass replays what the continuity pass recorded)
  for (int start = 0; start < 200; start += 23) {
    std::vector<std::uint8_t> masks(n);
    std::vector<std::int32_t> direct(n + 64), replayed(n + 64);
    MaskWriter wr{masks.data()};
    int nd = 0, blocks = 0;
    const int bounds[] = {start, start + 3, start + 11, start + 11, start + 27, start + 35, start + 36, start + 60};
    for (int r = 0; r + 1 < 8; ++r) {
      nd = filter_range(x.data(), y.data(), z.data(), c4.data(), bounds[r], bounds[r + 1], q[0], q[1], q[2], qc,
                        direct.data(), nd, wr);
      blocks += mask_blocks(bounds[r], bounds[r + 1]);
    }
    assert_int_equal(wr.p - masks.data(), blocks);
    const std::uint8_t* rd = masks.data();
    int nr = 0;
    for (int r = 0; r + 1 < 8; ++r) nr = replay_range(rd, bounds[r], bounds[r + 1], replayed.data(), nr);
    assert_int_equal(rd - masks.data(), blocks);
    assert_int_equal(nr, nd);
    for (int t = 0; t < nd; ++t) assert_int_equal(replayed[t], direct[t]);
    assert_true(nd > 0);
  }
  // appending after earlier entries
  const int first = filter_range_const(x.data(), y.data(), z.data(), 0, 11, q[0], q[1], q[2], qc, out.data(), 0);
  const int both = filter_range_const(x.data(), y.data(), z.data(), 11, 30, q[0], q[1], q[2], qc, out.data(), first);
  const auto ref = filter_reference(x, y, z, c4, 0, 30, q, qc, false, 2);
  assert_int_equal(both, static_cast<int>(ref.size()));
  for (int t = 0; t < both; ++t) assert_int_equal(out[t], ref[t]);
  assert_true(checked > 1000 && kept > 1000);  // the cases hold kept and dropped candidates
}

// The contact list's search filter (filter_range_contact) keeps exactly the candidates its
// definition keeps: key above the grain's own and r^2 < (r_i + r_q + skin)^2, for every range
// length (the vector blocks and their tails), in the order tested, appended after earlier entries.
static void test_contact_filter_against_definition(void**) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> U(-1.2, 1.2), R(0.2, 0.5);
  const int n = 300;
  std::vector<double> x(n), y(n), z(n), r(n);
  std::vector<std::int64_t> key(n);
  for (int k = 0; k < n; ++k) {
    x[k] = U(rng);
    y[k] = U(rng);
    z[k] = U(rng);
    r[k] = R(rng);
    key[k] = static_cast<std::int64_t>(rng() % 1000) * 27 + static_cast<std::int64_t>(rng() % 27);
  }
  const double xi = 0.1, yi = -0.05, zi = 0.2, ri = 0.35, skin = 0.05;
  const std::int64_t kown = 500 * 27 + 13;
  key[5] = kown;  // (a key equal to the grain's own is not kept)
  std::vector<std::int32_t> out(n + 64);
  int kept = 0, dropped_by_key = 0, checked = 0;
  for (int len = 0; len <= 40; ++len)
    for (int b = 0; b + len <= n; b += 29) {
      const int e = b + len;
      std::vector<std::int32_t> ref;
      for (int q = b; q < e; ++q) {
        const double dx = xi - x[q], dy = yi - y[q], dz = zi - z[q];
        const double reach = ri + skin + r[q];
        const bool near = dx * dx + dy * dy + dz * dz < reach * reach;
        if (near && key[q] > kown) ref.push_back(q);
        if (near && key[q] <= kown) ++dropped_by_key;
      }
      out[0] = -7;  // an earlier entry, left as it is
      const int cnt = filter_range_contact(x.data(), y.data(), z.data(), r.data(), key.data(), b, e, xi, yi, zi, ri + skin,
                                           kown, out.data(), 1);
      assert_int_equal(cnt - 1, static_cast<int>(ref.size()));
      assert_int_equal(out[0], -7);
      for (std::size_t t = 0; t < ref.size(); ++t) assert_int_equal(out[t + 1], ref[t]);
      kept += cnt - 1;
      ++checked;
    }
  assert_true(checked > 300 && kept > 300 && dropped_by_key > 300);  // both tests drop candidates
}

static void test_short_periodic_length_rejected(void**) {
  Box box;
  box.hi = Vec3(1, 0.1, 1);
  box.periodic = {false, true, false};
  std::vector<Vec3> x = {Vec3(0.5, 0.05, 0.5)};
  big_vector<PackSource> cand;
  bool threw = false;
  try {
    make_ghosts(x, box, 0.2, cand, false);
  } catch (const Error& e) {
    threw = e.status() == Status::SPHDEM_ERR_INPUT;
  }
  assert_true(threw);
}

// The replay's per-thread block: the ids start kHead bytes into a page, the cell ranges at its
// head; growing it keeps both, and a move hands the block over.
static void test_scratch_block(void** state) {
  (void)state;
  NeighbourScratch nb;
  auto offset = [](const void* p) { return reinterpret_cast<std::uintptr_t>(p) % NeighbourIds::kPage; };
  assert_true(nb.idx.size() >= 64);
  assert_int_equal(offset(nb.idx.data()), NeighbourIds::kHead);
  assert_int_equal(offset(&nb.idx.ranges()), 0);
  CellRanges& cr = nb.fresh_ranges();
  assert_int_equal(cr.cell, -1);
  cr.cell = 7;
  cr.n = 3;
  cr.total = 42;
  for (int r = 0; r < 3; ++r) { cr.b[r] = 10 * r; cr.e[r] = 10 * r + 5; }
  const std::size_t n0 = nb.idx.size();
  for (std::size_t q = 0; q < n0; ++q) nb.idx.data()[q] = static_cast<std::int32_t>(3 * q + 1);
  nb.ensure(100000);  // (grows the block)
  assert_true(nb.idx.size() >= 100008);
  assert_int_equal(offset(nb.idx.data()), NeighbourIds::kHead);
  for (std::size_t q = 0; q < n0; ++q) assert_int_equal(nb.idx.data()[q], static_cast<std::int32_t>(3 * q + 1));
  const CellRanges& c2 = nb.idx.ranges();
  assert_int_equal(c2.cell, 7);
  assert_int_equal(c2.n, 3);
  assert_int_equal(c2.total, 42);
  for (int r = 0; r < 3; ++r) { assert_int_equal(c2.b[r], 10 * r); assert_int_equal(c2.e[r], 10 * r + 5); }
  nb.idx.data()[99999] = -5;
  std::int32_t* before = nb.idx.data();
  NeighbourScratch moved(std::move(nb));
  assert_ptr_equal(moved.idx.data(), before);
  assert_int_equal(moved.idx.data()[99999], -5);
  assert_null(nb.idx.data());
  assert_int_equal(moved.fresh_ranges().cell, -1);
  std::vector<NeighbourScratch> team(3);  // (the solver's per-thread scratch: each with its own block)
  for (auto& t : team) assert_int_equal(offset(t.idx.data()), NeighbourIds::kHead);
  assert_true(team[0].idx.data() != team[1].idx.data());
}

// LargeAllocator: buffers from 2 MiB begin on a 2 MiB boundary (their huge pages), mapped ones from
// 1 MiB on a page; every element is there to write and read back.
static void test_large_allocator(void** state) {
  (void)state;
  for (std::size_t bytes : {std::size_t{4096}, std::size_t{1} << 20, (std::size_t{3} << 20) / 2, std::size_t{3} << 20,
                            (std::size_t{5} << 20) + 24}) {
    big_vector<double> v(bytes / sizeof(double));
    const std::uintptr_t a = reinterpret_cast<std::uintptr_t>(v.data());
#ifdef SPHDEM_HAVE_MMAP
    if (bytes >= LargeAllocator<double>::kHuge) assert_int_equal(a % LargeAllocator<double>::kHuge, 0);
    else if (bytes >= LargeAllocator<double>::kMapped) assert_int_equal(a % 4096, 0);
#endif
    assert_int_equal(a % alignof(double), 0);
    for (std::size_t i = 0; i < v.size(); ++i) v[i] = static_cast<double>(i) * 0.5;
    double sum = 0;
    for (std::size_t i = 0; i < v.size(); ++i) sum += v[i] - static_cast<double>(i) * 0.5;
    assert_true(sum == 0.0);
    v.resize(v.size() * 2);  // (a second mapping, the first unmapped: its elements moved)
    for (std::size_t i = 0; i < bytes / sizeof(double); ++i) assert_true(v[i] == static_cast<double>(i) * 0.5);
  }
}

int main() {
  const CMUnitTest tests[] = {
      cmocka_unit_test(test_open_box),
      cmocka_unit_test(test_periodic_xy),
      cmocka_unit_test(test_periodic_all),
      cmocka_unit_test(test_filters_against_definition),
      cmocka_unit_test(test_contact_filter_against_definition),
      cmocka_unit_test(test_short_periodic_length_rejected),
      cmocka_unit_test(test_scratch_block),
      cmocka_unit_test(test_large_allocator),
  };
  return cmocka_run_group_tests(tests, nullptr, nullptr);
}
