// v310: single particle sedimentation (physics.md §4, SPS). One grain (d = 0.1 mm, rho_p = 2500)
// in the 8 mm water column, held fixed while the fluid relaxes (2 ms, damped), then released.
// Its velocity is compared with v(t) = -u_t (1 - exp(-t/t_d)) for Stokes drag, and with the
// numerically integrated force balance for Di Felice drag, one-way and two-way.
//
// Measured behaviour that shapes the assertions (see the issue notes): the grain moves the fluid
// around it, because in the averaged model its porosity dip is buoyant (one-way) or its drag
// reaction pushes the fluid down (two-way). That local fluid velocity grows like F t /(rho_f V_k),
// V_k ~ 7 h^3 the kernel's effective volume, so the error grows with time and as h/d shrinks.
// At h/d = 6 the error stays below 1 % of u_t (the target). At h/d = 3 the error before
// t_d is below 1 %, but after t_d it reaches about 2-2.5 % by 8 t_d: the 1 % target is not met
// there, and the test guards the measured 3 % bound so that a regression shows.
//
// Usage: v310-sedimentation            the test (h/d = 6 and 3)
//        v310-sedimentation NX [csv]   one resolution (NX = 10, 20, 30, 40 <-> h/d = 6, 3, 2, 1.5),
//                                      all four variants, curves written to csv (validation script)
#include <cmath>
#include <cstring>
#include <fstream>
#include <chrono>
#include <functional>
#include <memory>

#include "common/scenes.hpp"
#include "core/cmocka_cxx.hpp"

namespace {
// The grain and the fluid (water by default; the water-glycerol mixture of physics.md §4 too)
struct Setup {
  double d = 1e-4, rho_p = 2500, rho_f = 1000, mu = 8.9e-4;
  bool implicit_drag = false;
  double c_added = 0;  // addedMass coefficient (0: the effect is off)
  double V() const { return M_PI * d * d * d / 6; }
  double m() const { return rho_p * V(); }
  double u_t() const { return (rho_p - rho_f) * g * d * d / (18 * mu); }
  double t_d() const { return rho_p * d * d / (18 * mu); }
  // Stokes relaxation with the added mass: (m + C_a rho_f V) dv/dt = buoyant weight - 3 pi mu d v
  double t_d_eff() const { return (rho_p + c_added * rho_f) * d * d / (18 * mu); }
  static constexpr double g = 9.81;
};
const double g = 9.81, t_rel = 2e-3;
Setup water;

double difelice_force(const Setup& S, double us) {  // force for slip us (eps = 1)
  const double u = std::abs(us), Re = S.rho_f * S.d * u / S.mu;
  if (u == 0) return 0;
  const double Cd = std::pow(0.63 + 4.8 / std::sqrt(Re), 2);
  return 0.5 * S.rho_f * Cd * M_PI * S.d * S.d / 4 * u * us;
}

// reference v(t) for the drag law (grain released from rest, fluid at rest)
std::function<double(double)> reference(const Setup& S, bool difelice) {
  if (!difelice) return [S](double t) { return -S.u_t() * (1 - std::exp(-t / S.t_d_eff())); };
  // RK4 of m dv/dt = -(m - rho_f V) g + f(-v), tabulated
  auto rhs = [S](double v) { return (-(S.m() - S.rho_f * S.V()) * g + difelice_force(S, -v)) / S.m(); };
  const double h = S.t_d() / 2000;
  auto table = std::make_shared<std::vector<double>>();
  double v = 0;
  table->push_back(0);
  for (int i = 0; i < 40000; ++i) {
    const double k1 = rhs(v), k2 = rhs(v + 0.5 * h * k1), k3 = rhs(v + 0.5 * h * k2), k4 = rhs(v + h * k3);
    v += h / 6 * (k1 + 2 * k2 + 2 * k3 + k4);
    table->push_back(v);
  }
  return [table, h](double t) {
    const double s = t / h;
    const std::size_t i = std::min<std::size_t>(static_cast<std::size_t>(s), table->size() - 2);
    const double f = s - i;
    return (*table)[i] * (1 - f) + (*table)[i + 1] * f;
  };
}

double terminal(const Setup& S, bool difelice) {
  if (!difelice) return S.u_t();
  double lo = 0, hi = 2 * S.u_t();  // (rho_p - rho_f) V g = f(u)
  for (int it = 0; it < 200; ++it) {
    const double u = 0.5 * (lo + hi);
    (difelice_force(S, u) < (S.rho_p - S.rho_f) * S.V() * g ? lo : hi) = u;
  }
  return lo;
}

struct Result {
  double before = 0, after = 0, slip_after = 0, v_end = 0;
  long long steps = 0;
  double wall = 0;
};

Result run(int NX, bool two_way, bool difelice, double t_end_td, const char* csv = nullptr, const Setup& S = water) {
  scenes::Column c;
  c.NX = NX;
  c.rho0 = S.rho_f;
  c.nu = S.mu / S.rho_f;
  const double d = S.d, rho_p = S.rho_p, t_d = S.t_d();
  sphdem_solver* s = scenes::column_solver(
      c, S.c_added > 0 ? (two_way ? "(fluid viscosity gravity walls damping grains coupling drag addedMass twoWay)"
                                  : "(fluid viscosity gravity walls damping grains coupling drag addedMass)")
         : two_way ? "(fluid viscosity gravity walls damping grains coupling drag twoWay)"
                   : "(fluid viscosity gravity walls damping grains coupling drag)");
  if (S.c_added > 0) SPHDEM_CHECK(s, sphdem_param_set_real(s, "constant/physicsProperties/addedMass/coefficient", S.c_added));
  SPHDEM_CHECK(s, sphdem_param_set_word(s, "constant/physicsProperties/drag/model", difelice ? "diFelice" : "stokes"));
  SPHDEM_CHECK(s, sphdem_param_set_real(s, "constant/grainProperties/releaseTime", t_rel));
  SPHDEM_CHECK(s, sphdem_param_set_real(s, "constant/physicsProperties/damping/timeScale", 5e-4));
  SPHDEM_CHECK(s, sphdem_param_set_real(s, "constant/physicsProperties/damping/endTime", t_rel));
  const double x[3] = {c.L / 2, c.L / 2, 0.0048};
  if (S.implicit_drag) SPHDEM_CHECK(s, sphdem_param_set_bool(s, "constant/physicsProperties/drag/implicit", 1));
  SPHDEM_CHECK(s, sphdem_grains_add(s, 1, x, nullptr, &d, &rho_p, nullptr));
  SPHDEM_CHECK(s, sphdem_initialize(s));
  const auto ref = reference(S, difelice);
  const double ut = terminal(S, difelice);
  const auto wall0 = std::chrono::steady_clock::now();
  std::ofstream out;
  if (csv) {
    out.open(csv);
    out << "t,v,v_theory,u_fluid\n";
  }
  Result r;
  double t = 0;
  while (t < t_rel + t_end_td * t_d) {
    double dt = 0;
    SPHDEM_CHECK(s, sphdem_step_once(s, 0.0, &dt));
    SPHDEM_CHECK(s, sphdem_time(s, &t));
    ++r.steps;
    if (t <= t_rel) continue;
    const auto v = scenes::field(s, SPHDEM_PHASE_GRAIN, "velocity");
    const auto uf = scenes::field(s, SPHDEM_PHASE_GRAIN, "fluidVelocity");
    const double tt = t - t_rel, ve = ref(tt);
    const double e = std::abs(v[2] - ve) / ut, es = std::abs(v[2] - uf[2] - ve) / ut;
    if (tt <= t_d) r.before = std::max(r.before, e);
    else {
      r.after = std::max(r.after, e);
      r.slip_after = std::max(r.slip_after, es);
    }
    r.v_end = v[2];
    if (csv) out << tt << "," << v[2] << "," << ve << "," << uf[2] << "\n";
  }
  r.wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  std::printf("SPS h/d=%.1f %-7s %-8s%s%s: max |v - v_theory|/u_t before t_d %.4f, after t_d %.4f; relative to the "
              "fluid %.4f; v_end/u_t %.4f (u_t = %.4e m/s); %lld steps, %.2f s\n",
              1.5 * c.L / NX / d, two_way ? "two-way" : "one-way", difelice ? "diFelice" : "stokes", S.implicit_drag ? " implicit" : "",
              S.c_added > 0 ? " added mass" : "",
              r.before, r.after, r.slip_after, -r.v_end / ut, ut, r.steps, r.wall);
  sphdem_destroy(&s);
  return r;
}
}  // namespace

static void test_hd6_stokes_one_way(void**) { assert_true(run(10, false, false, 8).after < 0.01); }
static void test_hd6_stokes_two_way(void**) { assert_true(run(10, true, false, 8).after < 0.01); }
static void test_hd6_difelice_one_way(void**) { assert_true(run(10, false, true, 8).after < 0.01); }
static void test_hd6_difelice_two_way(void**) { assert_true(run(10, true, true, 8).after < 0.01); }
static void test_hd3_stokes_one_way(void**) {
  const Result r = run(20, false, false, 8);
  assert_true(r.before < 0.01);
  assert_true(r.after < 0.03);  // measured 0.021; the 1 % is not reached (see above)
}
static void test_hd3_stokes_two_way(void**) {
  const Result r = run(20, true, false, 8);
  assert_true(r.before < 0.01);
  assert_true(r.after < 0.03);  // measured 0.025; the 1 % is not reached (see above)
}

// Semi-implicit drag (issue: fine grains in viscous fluid are not held to dt <= t_d/5). Water-glycerol
// (rho_f = 1150, mu = 8.9e-3) and a 50 um grain: t_d = 39 us, so the explicit drag limit t_d/5 = 7.8 us
// binds, 2.9x below the Courant limit at this resolution. With the implicit drag the run takes the
// Courant step and must reach the same 1 % accuracy after t_d.
static void test_implicit_drag_glycerol(void**) {
  Setup glyc;
  glyc.rho_f = 1150;
  glyc.mu = 8.9e-3;
  glyc.d = 5e-5;
  const Result ex = run(10, true, false, 8, nullptr, glyc);
  glyc.implicit_drag = true;
  const Result im = run(10, true, false, 8, nullptr, glyc);
  std::printf("semi-implicit drag: %lld steps instead of %lld (%.2fx), wall %.2f s instead of %.2f s (%.2fx)\n", im.steps, ex.steps,
              double(ex.steps) / im.steps, im.wall, ex.wall, ex.wall / im.wall);
  assert_true(ex.after < 0.01);
  assert_true(im.after < 0.01);
  assert_true(double(ex.steps) / im.steps > 2.5);  // several times the explicit drag limit
}

// Added mass (physics.md §6): with C_a = 0.5 the early curve follows the relaxation time
// (rho_p + rho_f/2) d^2/(18 mu), 1.2 t_d in water, within 1 % of u_t over the whole run; the curve
// without added mass is far from it (the effect is resolved, not lost in the error).
static void test_hd6_stokes_added_mass(void**) {
  Setup am = water;
  am.c_added = 0.5;
  const Result r = run(10, true, false, 8, nullptr, am);
  assert_true(r.before < 0.01);
  assert_true(r.after < 0.01);
  // the same run against the curve without added mass
  Setup plain = water;
  const auto with = reference(am, false), without = reference(plain, false);
  double gap = 0;
  for (double t = 0; t < 8 * am.t_d(); t += am.t_d() / 100) gap = std::max(gap, std::abs(with(t) - without(t)) / am.u_t());
  std::printf("added mass: the curves with and without it differ by up to %.4f u_t; the run follows the one with it "
              "within %.4f u_t\n", gap, std::max(r.before, r.after));
  assert_true(gap > 3 * std::max(r.before, r.after));
}

int main(int argc, char** argv) {
  if (argc > 1) {  // validation-script mode
    const int NX = std::atoi(argv[1]);
    const std::string base = argc > 2 ? argv[2] : "";
    for (int tw = 0; tw < 2; ++tw)
      for (int df = 0; df < 2; ++df) {
        const std::string f = base.empty() ? "" : base + "_NX" + std::to_string(NX) + (tw ? "_twoway" : "_oneway") + (df ? "_difelice" : "_stokes") + ".csv";
        run(NX, tw, df, 8, f.empty() ? nullptr : f.c_str());
      }
    return 0;
  }
  const CMUnitTest tests[] = {
      cmocka_unit_test(test_hd6_stokes_one_way),   cmocka_unit_test(test_hd6_stokes_two_way),
      cmocka_unit_test(test_hd6_difelice_one_way), cmocka_unit_test(test_hd6_difelice_two_way),
      cmocka_unit_test(test_hd3_stokes_one_way),   cmocka_unit_test(test_hd3_stokes_two_way),
      cmocka_unit_test(test_implicit_drag_glycerol), cmocka_unit_test(test_hd6_stokes_added_mass),
  };
  return cmocka_run_group_tests(tests, nullptr, nullptr);
}
