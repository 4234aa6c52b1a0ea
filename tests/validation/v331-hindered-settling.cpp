// v331: hindered settling of a free homogeneous suspension (physics.md §5) against Richardson &
// Zaki (1954): the grains' settling speed relative to the zero-volume-flux frame is u_t eps^n,
// u_t the single grain's terminal speed, n from the correlation of Rowe (1987),
//   n = (4.7 + 0.41 Re_t^0.75) / (1 + 0.175 Re_t^0.75).
// The suspension fills a fully periodic box (grains free, contacts on, Di Felice drag, two-way).
// A periodic box cannot hold a mean pressure gradient, so the mixture's hydrostatic gradient
// grad P0 = rho_mix g is applied as the external force it exerts on each phase (-eps V grad P0 on
// a fluid particle, -V_p grad P0 on a grain): together they cancel the weight of the whole box and
// the suspension settles through its own fluid, as in a column far from its ends.
//
// Usage: v331-hindered-settling            the test (eps = 0.8 and 0.9)
#include <cmath>
#include <random>

#include "common/scenes.hpp"
#include "core/cmocka_cxx.hpp"

namespace {
const double rho_f = 1000, mu = 1e-3, d = 1e-4, rho_p = 2500, g = 9.81;
const double Vp = M_PI * d * d * d / 6;

double difelice_terminal() {  // (rho_p - rho_f) V g = 1/2 rho_f Cd (pi d^2/4) u^2, Cd = (0.63 + 4.8/sqrt(Re))^2
  double lo = 0, hi = 1;
  for (int i = 0; i < 200; ++i) {
    const double u = 0.5 * (lo + hi), Re = rho_f * d * u / mu;
    const double f = 0.5 * rho_f * std::pow(0.63 + 4.8 / std::sqrt(Re), 2) * M_PI * d * d / 4 * u * u;
    (f < (rho_p - rho_f) * Vp * g ? lo : hi) = u;
  }
  return lo;
}

struct Result {
  double vs = 0, u_rz = 0, n = 0;
};

Result run(double eps) {
  const double L = 2e-3;
  const int nf = 10;  // h/d = 3
  const double D = L / nf;
  const int N = static_cast<int>(std::lround((1 - eps) * L * L * L / Vp));
  sphdem_solver* s = nullptr;
  SPHDEM_CHECK(s, sphdem_create(&s));
  const double lo[3] = {0, 0, 0}, hi[3] = {L, L, L}, gv[3] = {0, 0, -g};
  SPHDEM_CHECK(s, sphdem_param_set_vector(s, "constant/domain/min", lo));
  SPHDEM_CHECK(s, sphdem_param_set_vector(s, "constant/domain/max", hi));
  SPHDEM_CHECK(s, sphdem_param_set_word(s, "constant/domain/periodic", "(x y z)"));
  SPHDEM_CHECK(s, sphdem_param_set_vector(s, "constant/g/value", gv));
  SPHDEM_CHECK(s, sphdem_param_set_real(s, "constant/transportProperties/rho", rho_f));
  SPHDEM_CHECK(s, sphdem_param_set_real(s, "constant/transportProperties/nu", mu / rho_f));
  SPHDEM_CHECK(s, sphdem_param_set_real(s, "constant/transportProperties/soundSpeed", 1.0));
  SPHDEM_CHECK(s, sphdem_param_set_word(s, "constant/physicsProperties/effects",
                                        "(fluid viscosity gravity grains contacts coupling drag twoWay)"));
  SPHDEM_CHECK(s, sphdem_param_set_word(s, "constant/physicsProperties/drag/model", "diFelice"));
  SPHDEM_CHECK(s, sphdem_param_set_real(s, "constant/physicsProperties/contacts/stiffness", 1e-3));
  SPHDEM_CHECK(s, sphdem_param_set_real(s, "constant/physicsProperties/contacts/restitution", 0.5));
  SPHDEM_CHECK(s, sphdem_param_set_real(s, "constant/physicsProperties/coupling/nominalPorosity", eps));
  SPHDEM_CHECK(s, sphdem_param_set_bool(s, "constant/physicsProperties/coupling/scaleInitialDensity", 1));
  const double flo[3] = {0, 0, 0}, fhi[3] = {L, L, L};
  const scenes::Lattice fl = scenes::fluid_box(flo, fhi, D, rho_f, 1.0, false);  // intrinsic density
  SPHDEM_CHECK(s, sphdem_fluid_add(s, (int64_t)fl.m.size(), fl.x.data(), nullptr, fl.m.data(), nullptr, nullptr));
  // grains at random positions without overlap
  const std::vector<double> xg = scenes::random_spheres(N, d, L, 17);
  std::vector<double> dg(N, d), rg(N, rho_p);
  SPHDEM_CHECK(s, sphdem_grains_add(s, N, xg.data(), nullptr, dg.data(), rg.data(), nullptr));
  SPHDEM_CHECK(s, sphdem_initialize(s));
  // the mixture's hydrostatic gradient as external forces (after initialize: superficial masses)
  const auto mf = scenes::field(s, SPHDEM_PHASE_FLUID, "mass");
  double Vf = 0, M = N * rho_p * Vp;
  for (double ma : mf) {
    Vf += ma / rho_f;
    M += ma;
  }
  const double Vbox = Vf + N * Vp, rho_mix = M / Vbox;  // exactly cancels the box's weight
  std::vector<double> ff(3 * mf.size(), 0.0), fg(3 * N, 0.0);
  for (std::size_t a = 0; a < mf.size(); ++a) ff[3 * a + 2] = mf[a] / rho_f * rho_mix * g;
  for (int j = 0; j < N; ++j) fg[3 * j + 2] = Vp * rho_mix * g;
  SPHDEM_CHECK(s, sphdem_field_set(s, SPHDEM_PHASE_FLUID, "externalForce", ff.data(), (int64_t)ff.size()));
  SPHDEM_CHECK(s, sphdem_field_set(s, SPHDEM_PHASE_GRAIN, "externalForce", fg.data(), 3 * N));
  const double ut = difelice_terminal(), td = rho_p * d * d / (18 * mu);
  const double Re_t = rho_f * d * ut / mu;
  Result r;
  r.n = (4.7 + 0.41 * std::pow(Re_t, 0.75)) / (1 + 0.175 * std::pow(Re_t, 0.75));
  r.u_rz = ut * std::pow(eps, r.n);
  const double t_end = 12 * td;
  double t = 0, acc = 0;
  long long steps = 0, samples = 0;
  while (t < t_end) {
    double dt = 0;
    SPHDEM_CHECK(s, sphdem_step_once(s, 0.0, &dt));
    SPHDEM_CHECK(s, sphdem_time(s, &t));
    ++steps;
    if (t < 6 * td) continue;
    const auto vg = scenes::field(s, SPHDEM_PHASE_GRAIN, "velocity");
    double vp = 0;
    for (int j = 0; j < N; ++j) vp += vg[3 * j + 2] / N;
    const double P = scenes::fluid_momentum(s, 2);
    const double j_flux = P / (rho_f * Vbox) + N * Vp / Vbox * vp;  // volume flux of the mixture
    acc += vp - j_flux;
    ++samples;
  }
  sphdem_destroy(&s);
  r.vs = -acc / samples;
  std::printf("hindered settling eps = %.2f (%d grains, h/d = 3): settling speed in the zero-flux frame %.5e m/s, "
              "Richardson-Zaki u_t eps^n = %.5e m/s (u_t = %.4e m/s, Re_t = %.3f, n = %.3f): %+.2f %%; %lld steps\n",
              eps, N, r.vs, r.u_rz, ut, Re_t, r.n, 100 * (r.vs / r.u_rz - 1), steps);
  return r;
}
}  // namespace

static void test_eps_080(void**) {
  const Result r = run(0.8);
  assert_true(std::abs(r.vs / r.u_rz - 1) < 0.1);
}
static void test_eps_090(void**) {
  const Result r = run(0.9);
  assert_true(std::abs(r.vs / r.u_rz - 1) < 0.1);
}

int main() {
  const CMUnitTest tests[] = {cmocka_unit_test(test_eps_080), cmocka_unit_test(test_eps_090)};
  return cmocka_run_group_tests(tests, nullptr, nullptr);
}
