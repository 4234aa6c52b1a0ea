// c213: a scene pays only for the effects it lists. By instrumentation (the stage profile counts
// every call; field capacities show what was allocated):
//  - a fluid-only scene never calls grain, contact or coupling code and allocates no grain field;
//  - a one-way coupled scene never computes the reaction force and allocates no reaction field;
//  - effects beyond the paper (friction, rolling resistance, lift, added mass) allocate nothing and
//    add nothing to the stage names unless listed; listed, they appear in the profile.
// (c212 shows the grain-only scene never touching fluid code.)
#include <string>

#include "cmocka_cxx.hpp"
#include "core/scene_core.hpp"

using namespace sphdem;

namespace {
bool starts(const std::string& s, const char* p) { return s.rfind(p, 0) == 0; }

void add_grains(Solver& s, int n) {
  std::mt19937 rng(4);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  std::vector<double> x, d, r;
  for (int j = 0; j < n; ++j) {
    x.insert(x.end(), {1e-2 * U(rng), 1e-2 * U(rng), 1e-2 * U(rng)});
    d.push_back(3e-4);
    r.push_back(2500);
  }
  s.add_grains(n, x.data(), nullptr, d.data(), r.data());
}

std::size_t extra_grain_capacity(const GrainSet& g) {
  return g.f_am.capacity() + g.af.capacity() + g.f_lift.capacity() + g.w.capacity() + g.alpha.capacity() +
         g.torque.capacity() + g.hist.capacity();
}
}  // namespace

static void test_fluid_only(void**) {
  Solver s;
  testscene::periodic_fluid(s, 8, 0.01, 2);
  s.params().set_words("constant/physicsProperties/effects", {"fluid", "viscosity"});
  s.initialize();
  for (int k = 0; k < 10; ++k) s.step_once();
  for (const auto& e : s.profile().entries()) {
    std::printf("  fluid-only stage %-40s %lld calls\n", e.first.c_str(), e.second.calls);
    assert_false(starts(e.first, "grains"));
    assert_false(starts(e.first, "contacts"));
    assert_false(starts(e.first, "coupling"));
    assert_false(starts(e.first, "twoWay"));
  }
  assert_true(s.profile().calls("fluid.momentum+viscosity") == 11);  // initialize + 10 steps
  const GrainSet& g = s.grains();
  assert_int_equal(g.x.capacity() + g.v.capacity() + g.f_contact.capacity() + g.f_fluid.capacity() + g.eps.capacity() +
                       g.uf.capacity() + g.S.capacity() + g.t_drag.capacity() + extra_grain_capacity(g), 0);
  assert_int_equal(s.gpc_.x.capacity() + s.gpk_.x.capacity() + s.gpk_.fsx.capacity(), 0);
  // no porosity, coupling or reaction field on the fluid side either
  const FluidSet& f = s.fluid();
  assert_int_equal(f.eps.capacity() + f.grad_eps.capacity() + f.a_pv.capacity() + f.f_cpl.capacity(), 0);
}

static void test_one_way(void**) {
  Solver s;
  testscene::periodic_fluid(s, 8, 0.01, 2);
  s.params().set_words("constant/physicsProperties/effects",
                       {"fluid", "viscosity", "grains", "contacts", "coupling", "drag"});
  s.params().set_real("constant/physicsProperties/contacts/stiffness", 1e-2);
  add_grains(s, 20);
  s.initialize();
  for (int k = 0; k < 10; ++k) s.step_once();
  for (const auto& e : s.profile().entries()) {
    std::printf("  one-way stage %-40s %lld calls\n", e.first.c_str(), e.second.calls);
    assert_false(starts(e.first, "twoWay"));
  }
  assert_true(s.profile().calls("coupling.interpolate+drag") == 11);
  assert_true(s.profile().calls("contacts") == 11);
  assert_int_equal(s.fluid().f_cpl.capacity() + s.gpk_.fsx.capacity() + s.gpk_.fsy.capacity(), 0);
  assert_int_equal(extra_grain_capacity(s.grains()), 0);
}

static void test_optional_effects_listed(void**) {
  Solver s;
  testscene::periodic_fluid(s, 8, 0.01, 2);
  s.params().set_words("constant/physicsProperties/effects",
                       {"fluid", "viscosity", "grains", "contacts", "friction", "rollingResistance", "coupling",
                        "drag", "lift", "addedMass", "twoWay"});
  s.params().set_real("constant/physicsProperties/contacts/stiffness", 1e-2);
  s.params().set_real("constant/physicsProperties/contacts/friction/coefficient", 0.3);
  s.params().set_real("constant/physicsProperties/contacts/rollingResistance/coefficient", 0.05);
  add_grains(s, 20);
  s.initialize();
  for (int k = 0; k < 5; ++k) s.step_once();
  assert_true(s.profile().calls("contacts+friction+rollingResistance") == 6);
  assert_true(s.profile().calls("coupling.interpolate+drag+lift+addedMass") == 6);
  assert_true(s.profile().calls("twoWay.reaction") == 6);
  assert_true(s.profile().calls("contacts") == 0);
  const GrainSet& g = s.grains();
  assert_int_equal(g.f_am.size(), 20);
  assert_int_equal(g.f_lift.size(), 20);
  assert_int_equal(g.w.size(), 20);
  assert_int_equal(g.hist.size(), 20);
  // the solver reports them as active (the run log prints this list)
  const auto names = s.effects().names();
  for (const char* n : {"friction", "rollingResistance", "lift", "addedMass"})
    assert_true(std::find(names.begin(), names.end(), std::string(n)) != names.end());
}

int main() {
  const CMUnitTest tests[] = {cmocka_unit_test(test_fluid_only), cmocka_unit_test(test_one_way),
                              cmocka_unit_test(test_optional_effects_listed)};
  return cmocka_run_group_tests(tests, nullptr, nullptr);
}
