// c212: a grain-only scene (a settling pile). It runs without touching any fluid or coupling code
// or memory (the stage profile and the field capacities show it), and the pile comes to rest on
// the floor: kinetic energy decays and overlaps stay small against the diameter.
#include <cmath>
#include <random>

#include "cmocka_cxx.hpp"
#include "core/scene_core.hpp"
#include "sphdem/solver.hpp"

using namespace sphdem;

static void test_settling_pile(void**) {
  Solver s;
  const double d = 1e-3, L = 10 * d;
  testscene::grain_column(s, L, 20 * d, {"grains", "contacts", "gravity"}, 0.3);
  std::mt19937 rng(9);
  std::uniform_real_distribution<double> U(-0.04, 0.04);
  std::vector<double> x;
  for (int k = 0; k < 8; ++k)
    for (int j = 0; j < 9; ++j)
      for (int i = 0; i < 9; ++i)
        x.insert(x.end(), {(i + 0.5 + U(rng)) * 1.1 * d, (j + 0.5 + U(rng)) * 1.1 * d, (k + 0.6) * 1.15 * d});
  std::vector<double> dd(x.size() / 3, d), rr(x.size() / 3, 2500.0);
  s.add_grains(dd.size(), x.data(), nullptr, dd.data(), rr.data());
  s.initialize();
  double emax = 0;
  // The pile's last rearrangements are chaotic: at 0.4 s the kinetic energy was anywhere between
  // 1e-10 and 3e-9 J depending only on the order in which contact forces are summed (sort interval
  // 7, 20 or 33, contact list skin 0 or 0.1), so 0.4 s was a coin toss against the 1e-4 threshold;
  // by 0.7 s every one of those variants was below 7.2e-11 J (1.6e-5 of the peak).
  while (s.time() < 0.7) {
    s.step_once();
    emax = std::max(emax, s.kinetic_energy(Phase::Grain));
  }
  const double e_end = s.kinetic_energy(Phase::Grain);
  double zmin = 1e9, omax = 0;
  const auto& g = s.grains();
  for (std::size_t i = 0; i < g.size(); ++i) {
    zmin = std::min(zmin, g.x[i][2]);
    for (std::size_t j = i + 1; j < g.size(); ++j) {
      Vec3 r = g.x[i] - g.x[j];
      for (int ax = 0; ax < 2; ++ax) r[ax] -= L * std::round(r[ax] / L);
      omax = std::max(omax, d - r.norm());
    }
  }
  std::printf("pile of %zu grains after %.2f s: KE %.3e J (peak %.3e), lowest centre %.3f d, largest overlap %.4f d\n",
              g.size(), s.time(), e_end, emax, zmin / d, omax / d);
  assert_true(e_end < 1e-4 * emax);        // at rest
  assert_true(zmin > 0.45 * d);            // supported by the floor
  assert_true(omax < 0.02 * d);            // mg/k-scale overlaps only
  // no fluid or coupling stage ever ran, and no fluid field was allocated
  for (const auto& e : s.profile().entries()) {
    assert_true(e.first.rfind("fluid", 0) != 0);
    assert_true(e.first.rfind("coupling", 0) != 0);
    assert_true(e.first.rfind("walls", 0) != 0);
    assert_true(e.first.rfind("twoWay", 0) != 0);
  }
  assert_true(s.profile().calls("contacts") > 0);
  const FluidSet& f = s.fluid();
  assert_int_equal(f.x.capacity() + f.rho.capacity() + f.h.capacity() + f.eps.capacity() + f.a_pv.capacity(), 0);
  assert_int_equal(s.fp_.x.capacity() + s.fp_.src.capacity(), 0);
  assert_int_equal(s.grains().eps.capacity() + s.grains().uf.capacity() + s.grains().S.capacity(), 0);
}

int main() {
  const CMUnitTest tests[] = {cmocka_unit_test(test_settling_pile)};
  return cmocka_run_group_tests(tests, nullptr, nullptr);
}
