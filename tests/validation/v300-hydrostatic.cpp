// v300: hydrostatic column (physics.md §5). The 8 mm column of the sedimentation cases starts from
// the hydrostatic density, relaxes (velocities damped with tau = 2 ms until t = 30 ms, which
// removes the acoustic ringing that the free-surface layers start), runs 10 ms undamped, and must
// then hold P = rho_f g (H - z) within 2 % below the top two particle layers, with every speed
// below 1 % of c_s. Checked at two resolutions and with both kernels. A second check runs the
// column undamped for 80 ms (~26 acoustic periods 4H/c_s): it must stay at rest, which guards the
// time integrator against the slow acoustic instability of density kicks (see solver.hpp). The
// relaxed column is checked again with smoothingLength constant.
#include <algorithm>
#include <cmath>

#include "common/scenes.hpp"
#include "core/cmocka_cxx.hpp"

// alpha > 0: with artificial viscosity; trapezoidal: densityIntegration trapezoidal (needs h_const)
static void run(int NX, const char* kernel, double* max_err, double* max_speed_ratio, bool damped = true,
                double tend = 0.04, bool h_const = false, double alpha = 0, bool trapezoidal = false) {
  scenes::Column c;
  c.NX = NX;
  const char* effects = damped ? "(fluid viscosity gravity walls damping)"
                               : alpha > 0 ? "(fluid viscosity artificialViscosity gravity walls)" : "(fluid viscosity gravity walls)";
  sphdem_solver* s = scenes::column_solver(c, effects);
  SPHDEM_CHECK(s, sphdem_param_set_word(s, "system/sphSchemes/kernel", kernel));
  if (alpha > 0) SPHDEM_CHECK(s, sphdem_param_set_real(s, "constant/physicsProperties/artificialViscosity/alpha", alpha));
  if (trapezoidal) SPHDEM_CHECK(s, sphdem_param_set_word(s, "system/sphSchemes/densityIntegration", "trapezoidal"));
  if (h_const) {
    // one smoothing length h = 1.5 D: particles of one mass rho_0 D^3 (the hydrostatic densities kept)
    SPHDEM_CHECK(s, sphdem_param_set_word(s, "system/sphSchemes/smoothingLength", "constant"));
    const double D = c.L / NX;
    std::vector<double> m(scenes::field(s, SPHDEM_PHASE_FLUID, "mass").size(), c.rho0 * D * D * D);
    SPHDEM_CHECK(s, sphdem_field_set(s, SPHDEM_PHASE_FLUID, "mass", m.data(), (int64_t)m.size()));
  }
  if (damped) {
    SPHDEM_CHECK(s, sphdem_param_set_real(s, "constant/physicsProperties/damping/timeScale", 2e-3));
    SPHDEM_CHECK(s, sphdem_param_set_real(s, "constant/physicsProperties/damping/endTime", 0.03));
  }
  SPHDEM_CHECK(s, sphdem_initialize(s));
  double t = 0;
  SPHDEM_CHECK(s, sphdem_step(s, tend, &t));
  const auto x = scenes::field(s, SPHDEM_PHASE_FLUID, "position");
  const auto P = scenes::field(s, SPHDEM_PHASE_FLUID, "pressure");
  const auto v = scenes::field(s, SPHDEM_PHASE_FLUID, "velocity");
  const double D = c.L / NX, g = 9.81;
  double e = 0, vmax = 0;
  int counted = 0;
  for (std::size_t i = 0; i < P.size(); ++i) {
    vmax = std::max(vmax, std::sqrt(v[3 * i] * v[3 * i] + v[3 * i + 1] * v[3 * i + 1] + v[3 * i + 2] * v[3 * i + 2]));
    const double z = x[3 * i + 2];
    if (z > c.H - 2 * D) continue;  // the top two layers
    const double Pex = c.rho0 * g * (c.H - z);
    e = std::max(e, std::abs(P[i] - Pex) / Pex);
    ++counted;
  }
  std::printf("hydrostatic NX=%d %s %s%s%s t=%.3f s: max |P - rho g (H - z)| / (rho g (H - z)) = %.4f over %d particles, max|v|/c_s = %.2e\n",
              NX, kernel, damped ? "relaxed" : "undamped", h_const ? " constant h" : "",
              trapezoidal ? " densityIntegration trapezoidal" : "", t, e, counted, vmax / c.cs);
  assert_true(counted > 0);
  *max_err = e;
  *max_speed_ratio = vmax / c.cs;
  sphdem_destroy(&s);
}

static void test_wendland_nx10(void**) {
  double e, v;
  run(10, "wendlandC2", &e, &v);
  assert_true(e < 0.02);
  assert_true(v < 0.01);
}
static void test_cubic_nx10(void**) {
  double e, v;
  run(10, "cubicSpline", &e, &v);
  assert_true(e < 0.02);
  assert_true(v < 0.01);
}
static void test_wendland_nx14(void**) {
  double e, v;
  run(14, "wendlandC2", &e, &v);
  assert_true(e < 0.02);
  assert_true(v < 0.01);
}

// smoothingLength constant (no grad-h term, the configuration of LIGGGHTS's SPH)
static void test_wendland_nx10_constant_h(void**) {
  double e, v;
  run(10, "wendlandC2", &e, &v, true, 0.04, true);
  assert_true(e < 0.02);
  assert_true(v < 0.01);
}

static void test_undamped_stays_at_rest(void**) {
  double e, v;
  run(10, "wendlandC2", &e, &v, false, 0.08);
  assert_true(v < 1e-4);   // at rest: no growing mode (before the fix: blow-up near t = 45 ms at NX = 14)
  assert_true(e < 0.05);   // acoustic ringing only
}

// densityIntegration trapezoidal with the least artificial viscosity it accepts (alpha 0.1): at rest,
// undamped, for 80 ms (without artificial viscosity this column blows up at t = 65 ms; alpha 0.05
// lets its pressure error grow to 6 % in 80 ms)
static void test_trapezoidal_stays_at_rest(void**) {
  double e, v;
  run(10, "wendlandC2", &e, &v, false, 0.08, true, 0.1, true);
  assert_true(v < 1e-4);
  assert_true(e < 0.05);
}

int main() {
  const CMUnitTest tests[] = {cmocka_unit_test(test_wendland_nx10), cmocka_unit_test(test_cubic_nx10),
                              cmocka_unit_test(test_wendland_nx14), cmocka_unit_test(test_wendland_nx10_constant_h),
                              cmocka_unit_test(test_undamped_stays_at_rest), cmocka_unit_test(test_trapezoidal_stays_at_rest)};
  return cmocka_run_group_tests(tests, nullptr, nullptr);
}
