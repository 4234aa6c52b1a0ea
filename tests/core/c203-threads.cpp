// c203: results do not depend on the thread count. Every particle gathers from its neighbours in
// a fixed order, so one and two threads agree bit for bit; so do 1, 2 and 3 threads for a dense bed
// of grains with friction and a floor (each pair evaluated once, its force returned to the partner
// in a second pass). The split of the pair loops between threads (balanced_first) covers every
// particle once, in contiguous ranges of near-equal work, or of the shares learned from the
// threads' times (SplitShares); results do not depend on the shares either.
#include <cstring>
#include <random>

#include "cmocka_cxx.hpp"
#include "core/scene_core.hpp"
#include "sphdem/parallel.hpp"

using namespace sphdem;

// Shares of 1 : 9 for the two parts of a split (what a second core nine times faster would teach),
// down to the floor of a quarter of an equal share: the runs below start from them.
static void skew(SplitShares& sh) {
  sh.update(2);
  for (int k = 0; k < 12; ++k) {
    sh.record(0, 9.0 * sh.share(0));
    sh.record(1, 1.0 * sh.share(1));
    sh.update(2);
  }
}
static void skew_all(Solver& s) {
  for (SplitShares* sh : {&s.balance_.continuity, &s.balance_.momentum, &s.balance_.wall_velocity,
                          &s.balance_.wall_pressure, &s.balance_.contacts})
    skew(*sh);
}

static std::vector<double> run(int threads, bool skewed = false, const char* shares = "measured") {
  Solver s;
  testscene::periodic_fluid(s, 12, 0.3, 11);
  s.params().set_integer("system/sphSchemes/parallel/threads", threads);
  s.params().set_word("system/sphSchemes/parallel/threadShares", shares);
  s.params().set_integer("system/sphSchemes/parallel/sortInterval", 7);
  s.initialize();
  if (skewed) skew_all(s);
  for (int n = 0; n < 60; ++n) s.step_once();
  std::vector<double> out;
  const std::size_t N = s.count(Phase::Fluid);
  for (const char* f : {"position", "velocity", "density"}) {
    std::vector<double> buf(N * s.field_components(Phase::Fluid, f));
    s.field_copy(Phase::Fluid, f, buf.data());
    out.insert(out.end(), buf.begin(), buf.end());
  }
  out.push_back(s.time());
  return out;
}

static void test_one_vs_two_threads(void**) {
  const auto a = run(1), b = run(2), c = run(2, true), e = run(2, false, "equal");
  assert_int_equal(a.size(), b.size());
  assert_memory_equal(a.data(), b.data(), a.size() * sizeof(double));
  assert_int_equal(a.size(), c.size());  // (the splits of 1 : 9 at first, then learned)
  assert_memory_equal(a.data(), c.data(), a.size() * sizeof(double));
  assert_int_equal(a.size(), e.size());  // (equal shares, never learned)
  assert_memory_equal(a.data(), e.data(), a.size() * sizeof(double));
}

// 16 x 16 x 12 grains (3072: above the size from which the light loops run on every thread),
// polydisperse, dropped on a floor plane in a box periodic in x and y, with contacts, friction and
// rolling resistance; re-sorted every 7 steps, so the contact list is rebuilt and carried over; a
// layer at 0.01 ... 0.11 d from the x faces, moving along x at up to 5 cm/s, crosses them while the list
// stands (the list is kept across a crossing: its slots, and which thread fills them, change)
static std::vector<double> run_grains(int threads, bool skewed = false) {
  Solver s;
  auto& p = s.params();
  const double d = 1e-3, L = 16 * d;
  testscene::grain_column(s, L, 20 * d, {"grains", "contacts", "friction", "rollingResistance", "gravity"}, 0.5);
  p.set_real("constant/physicsProperties/contacts/friction/coefficient", 0.5);
  p.set_real("constant/physicsProperties/contacts/rollingResistance/coefficient", 0.1);
  p.set_integer("system/sphSchemes/parallel/threads", threads);
  p.set_integer("system/sphSchemes/parallel/sortInterval", 7);
  // (re-sorted whenever 2 % are out of the cells' order: a lattice added row by row keeps its
  // neighbours near in memory, which by default leaves it unsorted)
  p.set_real("system/sphSchemes/parallel/grainSortSpread", 0.0);
  p.set_bool("system/controlDict/adjustTimeStep", false);
  p.set_real("system/controlDict/deltaT", 2e-5);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> U(-1, 1), D(0.95, 1.1);  // overlapping at the start
  std::vector<double> x, v, dd;
  for (int k = 0; k < 12; ++k)
    for (int j = 0; j < 16; ++j)
      for (int i = 0; i < 16; ++i) {
        x.insert(x.end(), {(i + 0.06 + 0.05 * U(rng)) * d, (j + 0.5 + 0.05 * U(rng)) * d, (k + 0.6) * 0.95 * d});
        v.insert(v.end(), {0.05 * U(rng), 0.01 * U(rng), 0.01 * U(rng)});
        dd.push_back(D(rng) * d);
      }
  std::vector<double> rr(dd.size(), 2500.0);
  s.add_grains(dd.size(), x.data(), v.data(), dd.data(), rr.data());
  s.initialize();
  if (skewed) skew_all(s);
  for (int n = 0; n < 150; ++n) s.step_once();
  assert_true(s.grain_resorts() >= 3);  // (the list carried over to new grain orders)
  std::vector<double> out;
  const std::size_t N = s.count(Phase::Grain);
  for (const char* f : {"position", "velocity", "contactForce"}) {
    const int c = s.field_components(Phase::Grain, f);
    assert_true(c > 0);
    std::vector<double> buf(N * c);
    s.field_copy(Phase::Grain, f, buf.data());
    out.insert(out.end(), buf.begin(), buf.end());
  }
  std::size_t touching = 0;  // grains with a contact force: the bed is dense
  for (std::size_t j = 0; j < N; ++j) touching += out[6 * N + 3 * j] != 0.0 || out[6 * N + 3 * j + 2] != 0.0;
  assert_true(touching > N / 2);
  const GrainSet& g = s.grains();  // angular velocities, in memory order (the same in every run)
  for (std::size_t j = 0; j < N; ++j) out.insert(out.end(), {double(g.id[j]), g.w[j][0], g.w[j][1], g.w[j][2]});
  out.push_back(static_cast<double>(s.contact_list_crossed_reuses()));
  out.push_back(static_cast<double>(s.contact_list_builds()));
  return out;
}

static void test_grains_one_two_three_threads(void**) {
  const auto a = run_grains(1), b = run_grains(2), c = run_grains(3), d = run_grains(2, true);
  assert_true(a.back() >= 2);  // the list was rebuilt during the run
  assert_true(a[a.size() - 2] > 0);  // and kept across periodic crossings
  std::printf("grains: contact list built %.0f times, kept across a periodic crossing in %.0f steps\n", a.back(),
              a[a.size() - 2]);
  assert_int_equal(a.size(), b.size());
  assert_int_equal(a.size(), c.size());
  assert_memory_equal(a.data(), b.data(), a.size() * sizeof(double));
  assert_memory_equal(a.data(), c.data(), a.size() * sizeof(double));
  assert_int_equal(a.size(), d.size());
  assert_memory_equal(a.data(), d.data(), a.size() * sizeof(double));
}

// SplitShares: equal shares at first; from parts timed as on cores of speeds 1 and 3 the shares
// go to 1/4 and 3/4, where both parts take the same time; they stay put on equal times, ignore a
// loop too short to time, stop at a quarter of an equal share, and start equal again when the
// thread count changes. balanced_first with them: contiguous parts covering [0, n) once, each
// with its share of the cost to within one row.
static void test_learned_shares(void**) {
  SplitShares sh;
  assert_true(sh.before(1, 2) == 0.5);  // (no timing yet)
  sh.update(2);
  assert_true(sh.share(0) == 0.5 && sh.share(1) == 0.5);
  const double work = 1.0, speed[2] = {1.0, 3.0};
  for (int k = 0; k < 40; ++k) {
    for (int t = 0; t < 2; ++t) sh.record(t, sh.share(t) * work / speed[t]);
    sh.update(2);
  }
  std::printf("shares learned for speeds 1 : 3: %.6f %.6f\n", sh.share(0), sh.share(1));
  assert_true(std::abs(sh.share(0) - 0.25) < 1e-6 && std::abs(sh.share(1) - 0.75) < 1e-6);
  assert_true(std::abs(sh.before(1, 2) - 0.25) < 1e-6);
  const double s0 = sh.share(0);
  sh.record(0, 1e-6);  // too short a loop: no change
  sh.record(1, 1e-5);
  sh.update(2);
  assert_true(sh.share(0) == s0);
  for (int k = 0; k < 40; ++k) {  // a core 100 times slower: a quarter of an equal share, no less
    sh.record(0, sh.share(0) * 100.0);
    sh.record(1, sh.share(1));
    sh.update(2);
  }
  assert_true(std::abs(sh.share(0) - 0.125) < 1e-9);
  sh.update(3);  // another thread count: equal again
  assert_true(std::abs(sh.share(0) - 1.0 / 3) < 1e-12 && std::abs(sh.before(2, 3) - 2.0 / 3) < 1e-12);
  // the split with shares 1/4, 3/4 over uneven rows
  SplitShares q;
  q.update(2);
  for (int k = 0; k < 40; ++k) {
    for (int t = 0; t < 2; ++t) q.record(t, q.share(t) / speed[t]);
    q.update(2);
  }
  std::mt19937 rng(5);
  std::uniform_int_distribution<int> R(0, 40);
  const long long n = 5000, per_item = 3;
  std::vector<long long> start(n + 1, 0);
  for (long long i = 0; i < n; ++i) start[i + 1] = start[i] + R(rng);
  auto before = [&](long long i) { return start[static_cast<std::size_t>(i)]; };
  const double total = static_cast<double>(start[n] + per_item * n);
  const long long m = balanced_first(before, n, per_item, 1, 2, &q);
  assert_int_equal(balanced_first(before, n, per_item, 0, 2, &q), 0);
  assert_int_equal(balanced_first(before, n, per_item, 2, 2, &q), n);
  assert_true(std::abs(static_cast<double>(start[m] + per_item * m) - q.share(0) * total) <= 40 + per_item);
  long long b2[3];
  split_by_cost(n, 2, [&](long long i) { return start[i + 1] - start[i] + per_item; }, b2, &q);
  assert_true(b2[0] == 0 && b2[2] == n && std::abs(b2[1] - m) <= 1);
}

// balanced_first: for costs that are uneven (a CSR start array with rows of 0 ... 40 entries), the
// parts are contiguous, cover [0, n) exactly once, and each holds its share of the total cost to
// within one row (the largest row plus the per-item cost).
static void test_balanced_split(void**) {
  std::mt19937 rng(11);
  std::uniform_int_distribution<int> R(0, 40);
  for (long long n : {0LL, 1LL, 7LL, 1000LL, 12345LL}) {
    std::vector<long long> start(static_cast<std::size_t>(n) + 1, 0);
    for (long long i = 0; i < n; ++i) start[i + 1] = start[i] + (i % 97 == 0 ? 0 : R(rng));
    auto before = [&](long long i) { return start[static_cast<std::size_t>(i)]; };
    const long long per_item = 3;
    for (int parts : {1, 2, 3, 8}) {
      long long prev = 0;
      const double share = static_cast<double>(start[n] + per_item * n) / parts;
      for (int t = 0; t < parts; ++t) {
        const long long b = balanced_first(before, n, per_item, t, parts);
        const long long e = balanced_first(before, n, per_item, t + 1, parts);
        assert_int_equal(b, prev);  // contiguous, from 0
        assert_true(e >= b);
        const double cost = static_cast<double>(start[e] - start[b] + per_item * (e - b));
        assert_true(std::abs(cost - share) <= 40 + per_item);
        prev = e;
      }
      assert_int_equal(prev, n);  // up to n
    }
  }
}

int main() {
  const CMUnitTest tests[] = {cmocka_unit_test(test_one_vs_two_threads), cmocka_unit_test(test_grains_one_two_three_threads),
                              cmocka_unit_test(test_balanced_split), cmocka_unit_test(test_learned_shares)};
  return cmocka_run_group_tests(tests, nullptr, nullptr);
}
