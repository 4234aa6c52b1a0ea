// c211: two-way momentum exchange. In a closed, fully periodic box the total momentum of fluid and
// grains changes only by the gravity impulse (M_total g t), to round-off: the resolved and drag
// forces on the grains are returned to the fluid exactly (Eq. 9 with S_j), contacts are pairwise
// antisymmetric and the SPH pair forces conserve momentum. Without gravity it is constant.
#include <cmath>
#include <random>

#include "cmocka_cxx.hpp"
#include "core/scene_core.hpp"

using namespace sphdem;

static void run(bool gravity, const char* drag, const char* hc_model) {
  Solver s;
  testscene::periodic_fluid(s, 10, 0.02, 5, 5.0);
  auto& p = s.params();
  p.set_words("constant/physicsProperties/effects",
              {"fluid", "viscosity", "gravity", "grains", "contacts", "coupling", "drag", "twoWay"});
  p.set_vector("constant/g/value", gravity ? Vec3(0.3, -0.2, -9.81) : Vec3(0, 0, 0));
  p.set_word("constant/physicsProperties/drag/model", drag);
  p.set_word("constant/physicsProperties/coupling/lengthModel", hc_model);
  p.set_real("constant/physicsProperties/contacts/stiffness", 1e-2);
  p.set_real("constant/physicsProperties/contacts/restitution", 0.6);
  // 60 grains with random positions (some overlapping, some straddling the periodic faces)
  testscene::random_grains(s, 60, 3);
  s.initialize();
  double M = 0, scale = 0;
  for (std::size_t i = 0; i < s.fluid().size(); ++i) M += s.fluid().m[i];
  for (std::size_t j = 0; j < s.grains().size(); ++j) {
    M += s.grains().m[j];
    scale += s.grains().m[j] * s.grains().v[j].norm();
  }
  const Vec3 P0 = s.momentum(Phase::Fluid) + s.momentum(Phase::Grain);
  double fmax = 0;
  for (int n = 0; n < 200; ++n) {
    s.step_once();
    for (std::size_t j = 0; j < s.grains().size(); ++j) fmax = std::max(fmax, s.grains().f_fluid[j].norm());
  }
  const Vec3 P1 = s.momentum(Phase::Fluid) + s.momentum(Phase::Grain);
  const Vec3 expect = P0 + M * s.model().g * s.time();
  const Vec3 Pg = s.momentum(Phase::Grain);
  std::printf("%s %s %s: |P - P0 - M g t| = %.3e, grain momentum %.3e, momentum scale %.3e, largest fluid force %.3e N\n",
              gravity ? "gravity" : "no gravity", drag, hc_model, (P1 - expect).norm(), Pg.norm(), scale, fmax);
  assert_true(fmax > 0);  // the coupling acted
  const double ref = scale + M * s.model().g.norm() * s.time();
  assert_true((P1 - expect).norm() < 1e-12 * ref);
}

static void test_no_gravity_stokes(void**) { run(false, "stokes", "constant"); }
static void test_gravity_difelice(void**) { run(true, "diFelice", "constant"); }
static void test_gravity_fluid_h(void**) { run(true, "diFelice", "fluid"); }

int main() {
  const CMUnitTest tests[] = {cmocka_unit_test(test_no_gravity_stokes), cmocka_unit_test(test_gravity_difelice),
                              cmocka_unit_test(test_gravity_fluid_h)};
  return cmocka_run_group_tests(tests, nullptr, nullptr);
}
