// v330: a fixed packed bed (physics.md §5): fluid driven through a bed of held grains by a body
// force G along x, in a fully periodic box. With no mean pressure gradient possible, the steady
// superficial velocity U balances the driving with the bed's drag,
//   rho_f eps G = N f_d / V_box,
// and for the Ergun law (Gidaspow's Ergun branch, eps < 0.8) that balance is exactly the Ergun
// (1952) pressure drop with dP/L = rho_f G:
//   rho_f G = 150 mu (1 - eps)^2 U / (eps^3 d^2) + 1.75 rho_f (1 - eps) U^2 / (eps^3 d).
// U is measured (the fluid's momentum over rho_f V_box) after the flow has settled and compared
// with the closed forms, written here from the publications, independently of the solver:
// Ergun at eps = 0.6 in the viscous regime (Re = 1) and where the inertial term is a third of the
// drop (Re = 20); Wen & Yu (1966) at eps = 0.9; Beetstra et al. (2007) at eps = 0.6.
// The porosity is the bed's nominal one (grains on a cubic lattice filling the box exactly). On the
// lattice the flow is uniform and the check is of the closure and the coupling; a random bed at
// eps = 0.7 (random sequential addition) adds the packing's porosity fluctuations.
//
// Usage: v330-packed-bed             the test
#include <cmath>
#include <functional>

#include "common/scenes.hpp"
#include "core/cmocka_cxx.hpp"

namespace {
const double rho_f = 1000, mu = 1e-3, d = 1e-4, rho_p = 2500;
const double Vp = M_PI * d * d * d / 6;

double cd_sn(double Re) { return Re < 1000 ? 24 / Re * (1 + 0.15 * std::pow(Re, 0.687)) : 0.44; }

// The bed's steady-state driving rho_f G as a function of the superficial velocity U, per law
double ergun_drive(double eps, double U) {
  return 150 * mu * std::pow(1 - eps, 2) * U / (std::pow(eps, 3) * d * d) +
         1.75 * rho_f * (1 - eps) * U * U / (std::pow(eps, 3) * d);
}
double wen_yu_drive(double eps, double U) {
  // Wen & Yu: beta = 3/4 C_d eps (1 - eps) rho_f |u - v| eps^-2.65 / d, Re = rho_f d U / mu;
  // rho_f eps G = beta (U / eps)
  const double Re = rho_f * d * U / mu, ur = U / eps;
  const double beta = 0.75 * cd_sn(Re) * eps * (1 - eps) * rho_f * ur * std::pow(eps, -2.65) / d;
  return beta * ur / eps;
}
double beetstra_drive(double eps, double U) {
  // f_d = 3 pi mu d U F(phi, Re), N = phi V_box / V_p: rho_f eps G = 18 mu phi U F / d^2
  const double phi = 1 - eps, Re = rho_f * d * U / mu;
  const double F = 10 * phi / (eps * eps) + eps * eps * (1 + 1.5 * std::sqrt(phi)) +
                   0.413 * Re / (24 * eps * eps) * (1 / eps + 3 * eps * phi + 8.4 * std::pow(Re, -0.343)) /
                       (1 + std::pow(10, 3 * phi) * std::pow(Re, -(1 + 4 * phi) / 2));
  return 18 * mu * phi * U * F / (d * d) / eps;
}

// U solving drive(eps, U) = rho_f G (the drives increase with U)
double solve_U(const std::function<double(double)>& drive, double rhoG) {
  double lo = 0, hi = 1;
  while (drive(hi) < rhoG) hi *= 2;
  for (int i = 0; i < 200; ++i) {
    const double m = 0.5 * (lo + hi);
    (drive(m) < rhoG ? lo : hi) = m;
  }
  return 0.5 * (lo + hi);
}

struct Point {
  const char* law;
  double eps, U_target;
  std::function<double(double, double)> drive;
  bool random = false;  // a random bed instead of the cubic lattice
};

double run(const Point& pt) {
  // grains on a cubic lattice of spacing (V_p/phi)^(1/3), n cells a side: the bed porosity is exact
  const int n = 12;
  const double s = std::cbrt(Vp / (1 - pt.eps)), L = n * s;
  // fluid at h/d = 2 (h = 1.5 spacing), a whole number of spacings across
  const int nf = static_cast<int>(std::lround(L / (2 * d / 1.5)));
  const double D = L / nf;
  const double rhoG = pt.drive(pt.eps, pt.U_target), G = rhoG / rho_f;
  const double U_th = solve_U([&](double U) { return pt.drive(pt.eps, U); }, rhoG);
  const double cs = std::max(1.0, 15 * pt.U_target / pt.eps);
  sphdem_solver* sv = nullptr;
  SPHDEM_CHECK(sv, sphdem_create(&sv));
  const double lo[3] = {0, 0, 0}, hi[3] = {L, L, L}, g[3] = {G, 0, 0};
  SPHDEM_CHECK(sv, sphdem_param_set_vector(sv, "constant/domain/min", lo));
  SPHDEM_CHECK(sv, sphdem_param_set_vector(sv, "constant/domain/max", hi));
  SPHDEM_CHECK(sv, sphdem_param_set_word(sv, "constant/domain/periodic", "(x y z)"));
  SPHDEM_CHECK(sv, sphdem_param_set_vector(sv, "constant/g/value", g));
  SPHDEM_CHECK(sv, sphdem_param_set_real(sv, "constant/transportProperties/rho", rho_f));
  SPHDEM_CHECK(sv, sphdem_param_set_real(sv, "constant/transportProperties/nu", mu / rho_f));
  SPHDEM_CHECK(sv, sphdem_param_set_real(sv, "constant/transportProperties/soundSpeed", cs));
  SPHDEM_CHECK(sv, sphdem_param_set_word(sv, "constant/physicsProperties/effects",
                                         "(fluid viscosity gravity grains coupling drag twoWay)"));
  SPHDEM_CHECK(sv, sphdem_param_set_word(sv, "constant/physicsProperties/drag/model", pt.law));
  SPHDEM_CHECK(sv, sphdem_param_set_real(sv, "constant/physicsProperties/coupling/nominalPorosity", pt.eps));
  SPHDEM_CHECK(sv, sphdem_param_set_bool(sv, "constant/physicsProperties/coupling/scaleInitialDensity", 1));
  SPHDEM_CHECK(sv, sphdem_param_set_real(sv, "constant/grainProperties/releaseTime", 1e30));  // a fixed bed
  const double flo[3] = {0, 0, 0}, fhi[3] = {L, L, L};
  const scenes::Lattice fl = scenes::fluid_box(flo, fhi, D, rho_f, 1.0, false);  // intrinsic density
  SPHDEM_CHECK(sv, sphdem_fluid_add(sv, (int64_t)fl.m.size(), fl.x.data(), nullptr, fl.m.data(), nullptr, nullptr));
  std::vector<double> xg;
  if (pt.random) {
    xg = scenes::random_spheres(n * n * n, d, L, 23);
  } else {
    for (int k = 0; k < n; ++k)
      for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i) xg.insert(xg.end(), {(i + 0.25) * s, (j + 0.25) * s, (k + 0.25) * s});
  }
  const std::vector<double> dg(n * n * n, d), rg(n * n * n, rho_p);
  SPHDEM_CHECK(sv, sphdem_grains_add(sv, (int64_t)dg.size(), xg.data(), nullptr, dg.data(), rg.data(), nullptr));
  SPHDEM_CHECK(sv, sphdem_initialize(sv));
  // the flow settles in a few rho_f eps / beta; run 40 of them, measure over the last quarter
  const double beta = rhoG * pt.eps / (U_th / pt.eps), tau = rho_f * pt.eps / beta, t_end = 40 * tau;
  double t = 0, Usum = 0, Umin = 1e300, Umax = -1e300;
  long long steps = 0, samples = 0;
  while (t < t_end) {
    double dt = 0;
    SPHDEM_CHECK(sv, sphdem_step_once(sv, 0.0, &dt));
    SPHDEM_CHECK(sv, sphdem_time(sv, &t));
    ++steps;
    if (t < 0.75 * t_end) continue;
    const double U = scenes::fluid_momentum(sv, 0) / (rho_f * L * L * L);
    Usum += U;
    Umin = std::min(Umin, U);
    Umax = std::max(Umax, U);
    ++samples;
  }
  const auto eps_g = scenes::field(sv, SPHDEM_PHASE_GRAIN, "porosity");
  double eps_mean = 0;
  for (double e : eps_g) eps_mean += e / eps_g.size();
  sphdem_destroy(&sv);
  const double U = Usum / samples, err = U / U_th - 1;
  std::printf("packed bed, %-10s %s eps = %.2f (grains see %.4f), Re = %.3g: U = %.5e m/s, closed form %.5e m/s, "
              "error %+.3f %% (U over the last quarter %.5e .. %.5e); %d^3 grains, %d^3 fluid, %lld steps\n",
              pt.law, pt.random ? "random " : "lattice", pt.eps, eps_mean, rho_f * d * U_th / mu, U, U_th, 100 * err, Umin, Umax, n, nf, steps);
  return err;
}
}  // namespace

static void test_ergun_viscous(void**) { assert_true(std::abs(run({"ergunWenYu", 0.6, 0.01, ergun_drive})) < 0.02); }
static void test_ergun_inertial(void**) { assert_true(std::abs(run({"ergunWenYu", 0.6, 0.2, ergun_drive})) < 0.02); }
static void test_wen_yu(void**) { assert_true(std::abs(run({"ergunWenYu", 0.9, 0.05, wen_yu_drive})) < 0.02); }
// A random bed (random sequential addition): the porosity field now fluctuates from place to
// place, so the flow finds the looser paths; the bed's mean still has to give Ergun's drop.
static void test_ergun_random_bed(void**) {
  assert_true(std::abs(run({"ergunWenYu", 0.7, 0.01, ergun_drive, true})) < 0.05);
}
static void test_beetstra(void**) { assert_true(std::abs(run({"beetstra", 0.6, 0.05, beetstra_drive})) < 0.02); }

int main() {
  const CMUnitTest tests[] = {cmocka_unit_test(test_ergun_viscous), cmocka_unit_test(test_ergun_inertial),
                              cmocka_unit_test(test_wen_yu), cmocka_unit_test(test_beetstra),
                              cmocka_unit_test(test_ergun_random_bed)};
  return cmocka_run_group_tests(tests, nullptr, nullptr);
}
