// c215: coupling effects beyond the paper.
//  - Saffman-Mei lift: a grain moving through a linear shear flow u = (G (z - z_c), 0, 0) feels
//    f = 1.615 d^2 sqrt(rho mu / G) (u_r x w) C_Mei with w = (0, G, 0) the vorticity the SPH curl
//    estimate must recover; the force points towards the slower fluid for a leading grain.
//  - Momentum: with lift and added mass the exchange stays exactly pairwise, so in a closed periodic
//    box the total momentum changes only by the gravity impulse, to round-off.
#include <cmath>
#include <random>

#include "cmocka_cxx.hpp"
#include "core/scene_core.hpp"

using namespace sphdem;

namespace {
double mei(double Rep, double Res) {  // Mei (1992) correction of the Saffman lift, as published
  const double b = 0.5 * Res / Rep;
  if (Rep <= 40) return (1 - 0.3314 * std::sqrt(b)) * std::exp(-Rep / 10) + 0.3314 * std::sqrt(b);
  return 0.0524 * std::sqrt(b * Rep);
}
}  // namespace

static void test_lift_linear_shear(void**) {
  for (bool with_mei : {false, true}) {
    Solver s;
    auto& p = s.params();
    const double L = 4e-3, D = L / 24, zc = 0.5 * L, G = 200.0, vg = 0.02, d = 1e-4;
    p.set_vector("constant/domain/min", Vec3(0, 0, 0));
    p.set_vector("constant/domain/max", Vec3(L, L, L));
    p.set_words("constant/domain/periodic", {"x", "y"});
    p.set_real("constant/transportProperties/soundSpeed", 10.0);
    p.set_real("constant/transportProperties/nu", 1e-6);
    p.set_words("constant/physicsProperties/effects", {"fluid", "viscosity", "grains", "coupling", "drag", "lift"});
    p.set_bool("constant/physicsProperties/lift/meiCorrection", with_mei);
    std::vector<double> x, v, m;
    for (int k = 0; k < 24; ++k)
      for (int j = 0; j < 24; ++j)
        for (int i = 0; i < 24; ++i) {
          const double z = (k + 0.5) * D;
          x.insert(x.end(), {(i + 0.5) * D, (j + 0.5) * D, z});
          v.insert(v.end(), {G * (z - zc), 0.0, 0.0});
          m.push_back(1000.0 * D * D * D);
        }
    s.add_fluid(m.size(), x.data(), v.data(), m.data(), nullptr);
    // the grain off the lattice points, at the height where the fluid is at rest
    const double xg[3] = {0.5 * L + 0.3 * D, 0.5 * L + 0.2 * D, zc}, vgr[3] = {vg, 0, 0}, rp = 2500;
    s.add_grains(1, xg, vgr, &d, &rp);
    s.initialize();  // evaluates the forces once
    const auto& g = s.grains();
    const double rho = 1000, mu = 1e-3;
    const Vec3 ur = g.uf[0] - g.v[0];
    const Vec3 w(0, G, 0);
    Vec3 f_th = 1.615 * d * d * std::sqrt(rho * mu / G) * ur.cross(w);
    if (with_mei) f_th *= mei(rho * d * ur.norm() / mu, rho * d * d * G / mu);
    const Vec3 f = g.f_lift[0];
    std::printf("lift%s: f = (%.4e %.4e %.4e) N, closed form (%.4e %.4e %.4e) N, relative error %.3f %%; "
                "u_f = %.2e m/s\n",
                with_mei ? " (Mei)" : " (Saffman)", f[0], f[1], f[2], f_th[0], f_th[1], f_th[2],
                100 * (f - f_th).norm() / f_th.norm(), g.uf[0][0]);
    assert_true(f[2] < 0);  // a grain leading the flow moves towards the slower fluid
    assert_true((f - f_th).norm() < 0.01 * f_th.norm());
  }
}

static void test_momentum_lift_added_mass(void**) {
  Solver s;
  testscene::periodic_fluid(s, 10, 0.02, 5, 5.0);
  auto& p = s.params();
  p.set_words("constant/physicsProperties/effects",
              {"fluid", "viscosity", "gravity", "grains", "contacts", "friction", "coupling", "drag", "lift",
               "addedMass", "twoWay"});
  const Vec3 g(0.3, -0.2, -9.81);
  p.set_vector("constant/g/value", g);
  p.set_word("constant/physicsProperties/drag/model", "beetstra");
  p.set_real("constant/physicsProperties/contacts/stiffness", 1e-2);
  p.set_real("constant/physicsProperties/contacts/restitution", 0.6);
  p.set_real("constant/physicsProperties/contacts/friction/coefficient", 0.3);
  testscene::random_grains(s, 60, 3);
  s.initialize();
  double M = 0, scale = 0;
  for (std::size_t i = 0; i < s.fluid().size(); ++i) M += s.fluid().m[i];
  for (std::size_t j = 0; j < s.grains().size(); ++j) M += s.grains().m[j];
  const Vec3 P0 = s.momentum(Phase::Fluid) + s.momentum(Phase::Grain);
  double lift = 0, am = 0;
  for (int k = 0; k < 200; ++k) {
    s.step_once();
    for (std::size_t j = 0; j < s.grains().size(); ++j) {
      lift = std::max(lift, s.grains().f_lift[j].norm());
      am = std::max(am, s.grains().f_am[j].norm());
      scale = std::max(scale, s.grains().m[j] * 9.81);
    }
  }
  const Vec3 P1 = s.momentum(Phase::Fluid) + s.momentum(Phase::Grain);
  const Vec3 dP = P1 - P0 - M * g * s.time();
  const double ref = M * g.norm() * s.time();
  std::printf("periodic box with lift, added mass, friction, Beetstra drag: |dP - M g t| / (M g t) = %.2e "
              "(largest lift %.2e N, added-mass force %.2e N, grain weight %.2e N)\n",
              dP.norm() / ref, lift, am, scale);
  assert_true(lift > 0 && am > 0);
  assert_true(dP.norm() < 1e-10 * ref);
}

int main() {
  const CMUnitTest tests[] = {cmocka_unit_test(test_lift_linear_shear), cmocka_unit_test(test_momentum_lift_added_mass)};
  return cmocka_run_group_tests(tests, nullptr, nullptr);
}
