// c217: the fluid's neighbour structure reused across steps (system/sphSchemes/parallel/
// neighbourSkin) gives the run that searches every step (neighbourSkin 0), up to the rounding of a
// different summation order: a small dam break (walls on every side, the fluid accelerating) and a
// fluid layer sliding over a floor through periodic faces (wraps, fast drift), each with the
// variable smoothing length and with smoothingLength constant. Both scenes must rebuild for the
// drift (not only at the re-sorts), and reuse the structure in between. A host's positions rebuild
// it, its forces do not. Fluid and grains crossing periodic faces at most steps, coupled: rebuilt
// for the drift only, the same run up to rounding.
// Also: smoothingLength constant holds h = hFactor (m/rho_0)^(1/3) and Omega = 1 while the
// density changes, and refuses coupling and particles of different masses, naming the keyword.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <string>

#include "common/scenes.hpp"
#include "core/cmocka_cxx.hpp"

namespace {

constexpr double kD = 0.01, kRho0 = 1000.0;

struct Scene {
  bool periodic_x = false;  // the sliding layer (else the dam break)
  bool h_const = false;
  bool trapezoidal = false;  // system/sphSchemes/densityIntegration trapezoidal (with h_const)
  bool wavy = false;         // (the sliding layer) its x velocity varies along x: the density changes
  double skin = -1;  // < 0: the default
  int steps = 300;
  int sort_interval = 1000;  // (rebuilds then come from the drift)
};

void add_box(std::vector<double>& x, double x0, double x1, double y0, double y1, double z0, double z1) {
  for (double z = z0 + 0.5 * kD; z < z1; z += kD)
    for (double y = y0 + 0.5 * kD; y < y1; y += kD)
      for (double xx = x0 + 0.5 * kD; xx < x1; xx += kD) x.insert(x.end(), {xx, y, z});
}

sphdem_solver* make(const Scene& sc) {
  sphdem_solver* s = nullptr;
  SPHDEM_CHECK(s, sphdem_create(&s));
  const double W = 0.05, X = sc.periodic_x ? 0.2 : 0.3, Z = 0.3;
  const double lo[3] = {sc.periodic_x ? 0.0 : -4 * kD, 0.0, -4 * kD}, hi[3] = {sc.periodic_x ? X : X + 4 * kD, W, Z};
  SPHDEM_CHECK(s, sphdem_param_set_vector(s, "constant/domain/min", lo));
  SPHDEM_CHECK(s, sphdem_param_set_vector(s, "constant/domain/max", hi));
  SPHDEM_CHECK(s, sphdem_param_set_word(s, "constant/domain/periodic", sc.periodic_x ? "(x y)" : "(y)"));
  SPHDEM_CHECK(s, sphdem_param_set_word(s, "constant/domain/lostParticles", "remove"));
  SPHDEM_CHECK(s, sphdem_param_set_real(s, "constant/transportProperties/rho", kRho0));
  SPHDEM_CHECK(s, sphdem_param_set_real(s, "constant/transportProperties/soundSpeed", 20.0));
  SPHDEM_CHECK(s, sphdem_param_set_word(s, "constant/physicsProperties/effects", "(fluid viscosity artificialViscosity gravity walls)"));
  SPHDEM_CHECK(s, sphdem_param_set_real(s, "constant/physicsProperties/artificialViscosity/alpha", 0.1));
  SPHDEM_CHECK(s, sphdem_param_set_real(s, "system/sphSchemes/hFactor", 1.3));
  SPHDEM_CHECK(s, sphdem_param_set_int(s, "system/sphSchemes/parallel/sortInterval", sc.sort_interval));
  if (sc.h_const) SPHDEM_CHECK(s, sphdem_param_set_word(s, "system/sphSchemes/smoothingLength", "constant"));
  if (sc.trapezoidal) SPHDEM_CHECK(s, sphdem_param_set_word(s, "system/sphSchemes/densityIntegration", "trapezoidal"));
  if (sc.skin >= 0) SPHDEM_CHECK(s, sphdem_param_set_real(s, "system/sphSchemes/parallel/neighbourSkin", sc.skin));
  std::vector<double> fx, wx, v;
  if (sc.periodic_x) {
    add_box(fx, 0.0, X, 0.0, W, 0.0, 0.06);
    add_box(wx, 0.0, X, 0.0, W, -3 * kD, 0.0);
    for (std::size_t i = 0; i < fx.size() / 3; ++i)  // crosses both periodic faces
      v.insert(v.end(), {1.5 + (sc.wavy ? 0.3 * std::sin(2 * M_PI * fx[3 * i] / X) : 0.0), 0.4, 0.0});
  } else {
    add_box(fx, 0.0, 0.1, 0.0, W, 0.0, 0.2);
    add_box(wx, -3 * kD, X + 3 * kD, 0.0, W, -3 * kD, 0.0);  // floor
    add_box(wx, -3 * kD, 0.0, 0.0, W, 0.0, Z - kD);           // left
    add_box(wx, X, X + 3 * kD, 0.0, W, 0.0, Z - kD);          // right
  }
  const std::size_t nf = fx.size() / 3, nw = wx.size() / 3;
  std::vector<double> fm(nf, kRho0 * kD * kD * kD), wm(nw, kRho0 * kD * kD * kD);
  SPHDEM_CHECK(s, sphdem_fluid_add(s, (int64_t)nf, fx.data(), v.empty() ? nullptr : v.data(), fm.data(), nullptr, nullptr));
  SPHDEM_CHECK(s, sphdem_walls_add(s, (int64_t)nw, wx.data(), wm.data(), nullptr, nullptr));
  SPHDEM_CHECK(s, sphdem_initialize(s));
  return s;
}

struct Outcome {
  std::vector<double> x;
  double builds = 0;
  double vmax = 0;
};

Outcome run(const Scene& sc) {
  sphdem_solver* s = make(sc);
  const double b0 = scenes::info(s, "neighbourBuilds");
  for (int i = 0; i < sc.steps; ++i) SPHDEM_CHECK(s, sphdem_step_once(s, 0, nullptr));
  Outcome o;
  o.builds = scenes::info(s, "neighbourBuilds") - b0;
  o.x = scenes::field(s, SPHDEM_PHASE_FLUID, "position");  // (in id order)
  const auto v = scenes::field(s, SPHDEM_PHASE_FLUID, "velocity");
  for (std::size_t i = 0; i < v.size() / 3; ++i)
    o.vmax = std::max(o.vmax, std::sqrt(v[3 * i] * v[3 * i] + v[3 * i + 1] * v[3 * i + 1] + v[3 * i + 2] * v[3 * i + 2]));
  sphdem_destroy(&s);
  return o;
}

// largest position difference between two runs, in lattice spacings (a periodic wrap of one run
// and not the other would show as a box length)
double max_diff(const Outcome& a, const Outcome& b) {
  assert_int_equal(a.x.size(), b.x.size());
  double d = 0;
  for (std::size_t i = 0; i < a.x.size(); ++i) d = std::max(d, std::abs(a.x[i] - b.x[i]));
  return d / kD;
}

void compare(bool periodic_x, bool h_const, bool trapezoidal = false) {
  Scene sc;
  sc.periodic_x = periodic_x;
  sc.h_const = h_const;
  sc.trapezoidal = trapezoidal;
  sc.skin = 0;
  const Outcome every = run(sc);
  sc.skin = -1;
  const Outcome dflt = run(sc);
  sc.skin = 0.2;
  const Outcome wide = run(sc);
  const double d1 = max_diff(every, dflt), d2 = max_diff(every, wide);
  std::printf("%s, h %s%s: %d steps, max |v| %.3f m/s; builds: %.0f searching every step, %.0f with the default skin, "
              "%.0f with skin 0.2; max position difference %.2e and %.2e lattice spacings\n",
              periodic_x ? "sliding periodic layer" : "dam break", h_const ? "constant" : "variable",
              trapezoidal ? ", densityIntegration trapezoidal" : "", sc.steps,
              every.vmax, every.builds, dflt.builds, wide.builds, d1, d2);
  assert_true(every.builds == sc.steps);
  // reused, and rebuilt for the drift (no re-sort in these runs)
  assert_true(dflt.builds > 1 && dflt.builds < 0.5 * sc.steps);
  assert_true(wide.builds >= 1 && wide.builds < dflt.builds);
  // the same motion: rounding only (a pair missed for one step moves particles by far more)
  assert_true(d1 < 1e-9);
  assert_true(d2 < 1e-9);
}

void test_dambreak_variable_h(void**) { compare(false, false); }
void test_dambreak_constant_h(void**) { compare(false, true); }
void test_sliding_layer_variable_h(void**) { compare(true, false); }
void test_sliding_layer_constant_h(void**) { compare(true, true); }
// the fused continuity and momentum pass records the candidates' masks itself at a build
void test_dambreak_trapezoidal(void**) { compare(false, true, true); }
void test_sliding_layer_trapezoidal(void**) { compare(true, true, true); }

// Fluid and grains crossing the periodic faces at most steps (a jittered lattice moving across
// the column of physics.md §4, grains among it, coupled both ways): the reused structure keeps a
// crossed particle's slots (its position continued across the face), so that it is rebuilt for
// the drift only, and the run is the one that searches every step up to rounding.
struct CrossingRun {
  std::vector<double> x, xg;
  double builds = 0;
  int crossing_steps = 0;
};
CrossingRun crossing_run(double skin, int steps) {
  scenes::Column c;
  sphdem_solver* s = scenes::column_box(c, "(fluid viscosity gravity walls grains coupling drag twoWay)");
  const double D = c.L / c.NX;
  SPHDEM_CHECK(s, sphdem_param_set_real(s, "constant/grainProperties/rho", 2500.0));
  SPHDEM_CHECK(s, sphdem_param_set_int(s, "system/sphSchemes/parallel/sortInterval", 1000));
  SPHDEM_CHECK(s, sphdem_param_set_real(s, "system/sphSchemes/parallel/neighbourSkin", skin));
  const double flo[3] = {0, 0, 0}, fhi[3] = {c.L, c.L, c.H};
  scenes::Lattice f = scenes::fluid_box(flo, fhi, D, c.rho0, c.cs, true);
  scenes::Lattice w = scenes::wall_layers(flo, fhi, D, 0.0, 4, true, c.rho0);
  const std::size_t nf = f.m.size();
  std::vector<double> v(3 * nf);
  unsigned r = 12345u;
  auto jitter = [&r] {  // in [-0.15, 0.15): the particles reach a face at different steps
    r = r * 1664525u + 1013904223u;
    return 0.3 * ((r >> 8) / 16777216.0 - 0.5);
  };
  for (std::size_t i = 0; i < nf; ++i) {
    f.x[3 * i] += jitter() * D;
    f.x[3 * i + 1] += jitter() * D;
    v[3 * i] = 0.2;
    v[3 * i + 1] = 0.07;
  }
  std::vector<double> xg, vg, dg;
  for (int j = 0; j < 4; ++j)
    for (int i = 0; i < 4; ++i) {
      xg.insert(xg.end(), {(i + 0.3) * c.L / 4 + 0.1 * j * D, (j + 0.6) * c.L / 4, 0.003 + 0.0005 * ((i + j) % 3)});
      vg.insert(vg.end(), {0.2, 0.07, 0.0});
      dg.push_back(1e-4);
    }
  SPHDEM_CHECK(s, sphdem_fluid_add(s, (int64_t)nf, f.x.data(), v.data(), f.m.data(), f.rho.data(), nullptr));
  SPHDEM_CHECK(s, sphdem_walls_add(s, (int64_t)w.m.size(), w.x.data(), w.m.data(), nullptr, nullptr));
  SPHDEM_CHECK(s, sphdem_grains_add(s, (int64_t)dg.size(), xg.data(), vg.data(), dg.data(), nullptr, nullptr));
  SPHDEM_CHECK(s, sphdem_initialize(s));
  CrossingRun o;
  const double b0 = scenes::info(s, "neighbourBuilds");
  std::vector<double> x0 = scenes::field(s, SPHDEM_PHASE_FLUID, "position");
  for (int i = 0; i < steps; ++i) {
    SPHDEM_CHECK(s, sphdem_step_once(s, 0, nullptr));
    const std::vector<double> x1 = scenes::field(s, SPHDEM_PHASE_FLUID, "position");
    bool crossed = false;
    for (std::size_t k = 0; k < x1.size(); ++k) crossed = crossed || std::abs(x1[k] - x0[k]) > 0.5 * c.L;
    o.crossing_steps += crossed ? 1 : 0;
    x0 = x1;
  }
  o.builds = scenes::info(s, "neighbourBuilds") - b0;
  o.x = x0;
  o.xg = scenes::field(s, SPHDEM_PHASE_GRAIN, "position");
  sphdem_destroy(&s);
  return o;
}

void test_periodic_crossings_coupled(void**) {
  const int steps = 200;
  const CrossingRun every = crossing_run(0.0, steps), dflt = crossing_run(0.05, steps);
  auto diff = [](const std::vector<double>& a, const std::vector<double>& b) {
    assert_int_equal(a.size(), b.size());
    double d = 0;
    for (std::size_t i = 0; i < a.size(); ++i) d = std::max(d, std::abs(a[i] - b[i]));
    return d / (0.004 / 10);
  };
  const double df = diff(every.x, dflt.x), dg = diff(every.xg, dflt.xg);
  std::printf("periodic crossings, coupled: %d steps, %d with a fluid particle crossing a face; builds %.0f searching every "
              "step, %.0f with the default skin; max position difference %.2e (fluid), %.2e (grains) lattice spacings\n",
              steps, dflt.crossing_steps, every.builds, dflt.builds, df, dg);
  assert_true(every.crossing_steps == dflt.crossing_steps);
  assert_true(dflt.crossing_steps > steps / 4);
  assert_true(every.builds == steps);
  // rebuilt for the drift, not for the crossings (each of which would rebuild it)
  assert_true(dflt.builds >= 2 && dflt.builds < 0.5 * dflt.crossing_steps);
  assert_true(df < 1e-9);
  assert_true(dg < 1e-9);
}

// smoothingLength constant: h = hFactor D everywhere and Omega = 1 while the density departs from rho_0
void test_constant_h_fields(void**) {
  Scene sc;
  sc.h_const = true;
  sphdem_solver* s = make(sc);
  for (int i = 0; i < 100; ++i) SPHDEM_CHECK(s, sphdem_step_once(s, 0, nullptr));
  const auto h = scenes::field(s, SPHDEM_PHASE_FLUID, "smoothingLength");
  const auto om = scenes::field(s, SPHDEM_PHASE_FLUID, "omega");
  const auto rho = scenes::field(s, SPHDEM_PHASE_FLUID, "density");
  const double h0 = 1.3 * std::cbrt(kD * kD * kD);
  double dh = 0, dom = 0, drho = 0;
  for (std::size_t i = 0; i < h.size(); ++i) {
    dh = std::max(dh, std::abs(h[i] - h0));
    dom = std::max(dom, std::abs(om[i] - 1.0));
    drho = std::max(drho, std::abs(rho[i] / kRho0 - 1.0));
  }
  std::printf("constant h: max |h - 1.3 D| = %.1e m, max |Omega - 1| = %.1e, max |rho/rho0 - 1| = %.2e\n", dh, dom, drho);
  assert_true(dh == 0.0);
  assert_true(dom == 0.0);
  assert_true(drho > 1e-3);  // (the density did change: variable h would have followed it)
  sphdem_destroy(&s);
}

sphdem_solver* constant_h_box(const char* effects);

void expect_init_error(sphdem_solver* s, const char* needle, const char* key = "smoothingLength") {
  const int rc = sphdem_initialize(s);
  const std::string msg = sphdem_last_error(s);
  std::printf("initialize: %d, %s\n", rc, msg.c_str());
  assert_int_not_equal(rc, SPHDEM_OK);
  assert_non_null(std::strstr(msg.c_str(), key));
  assert_non_null(std::strstr(msg.c_str(), needle));
  sphdem_destroy(&s);
}

// densityIntegration trapezoidal. Its rate is the continuity pass's (the same pairs, at the
// initial evaluation the same velocities); a step takes the pressure from rho^n + dt Drho^n and
// leaves rho^{n+1} = rho^n + dt/2 (Drho^n + Drho^{n+1}); over 200 steps of the dam break the motion
// stays that of the end-of-step drift to second order in dt.
void test_trapezoidal_update(void**) {
  Scene sc;
  sc.h_const = true;
  // the initial rates: the sliding layer with a velocity that varies along the flow
  sc.periodic_x = true;
  sc.wavy = true;
  sphdem_solver* e = make(sc);
  sc.trapezoidal = true;
  sphdem_solver* s = make(sc);
  const auto r0e = scenes::field(e, SPHDEM_PHASE_FLUID, "densityRate"), r0 = scenes::field(s, SPHDEM_PHASE_FLUID, "densityRate");
  assert_int_equal(r0e.size(), r0.size());
  double scale = 0, d0 = 0;
  for (std::size_t i = 0; i < r0.size(); ++i) {
    scale = std::max(scale, std::abs(r0e[i]));
    d0 = std::max(d0, std::abs(r0[i] - r0e[i]));
  }
  sphdem_destroy(&e);
  sphdem_destroy(&s);
  // the steps: the dam break
  sc.periodic_x = false;
  sc.wavy = false;
  sc.trapezoidal = false;
  e = make(sc);
  sc.trapezoidal = true;
  s = make(sc);
  for (int i = 0; i < 20; ++i) {
    SPHDEM_CHECK(e, sphdem_step_once(e, 0, nullptr));
    SPHDEM_CHECK(s, sphdem_step_once(s, 0, nullptr));
  }
  const auto rho_n = scenes::field(s, SPHDEM_PHASE_FLUID, "density"), rate_n = scenes::field(s, SPHDEM_PHASE_FLUID, "densityRate");
  SPHDEM_CHECK(s, sphdem_step_once(s, 0, nullptr));
  const double dt = scenes::info(s, "dt");
  const auto rho_1 = scenes::field(s, SPHDEM_PHASE_FLUID, "density"), rate_1 = scenes::field(s, SPHDEM_PHASE_FLUID, "densityRate");
  double upd = 0, moved = 0;
  for (std::size_t i = 0; i < rho_n.size(); ++i) {
    upd = std::max(upd, std::abs(rho_1[i] - (rho_n[i] + 0.5 * dt * (rate_n[i] + rate_1[i]))) / kRho0);
    moved = std::max(moved, std::abs(rate_1[i] - rate_n[i]) * dt / kRho0);
  }
  for (int i = 0; i < 179; ++i) {
    SPHDEM_CHECK(e, sphdem_step_once(e, 0, nullptr));
    SPHDEM_CHECK(s, sphdem_step_once(s, 0, nullptr));
  }
  SPHDEM_CHECK(e, sphdem_step_once(e, 0, nullptr));
  const auto xe = scenes::field(e, SPHDEM_PHASE_FLUID, "position"), xt = scenes::field(s, SPHDEM_PHASE_FLUID, "position");
  const auto ve = scenes::field(e, SPHDEM_PHASE_FLUID, "velocity");
  double dx = 0, vmax = 0;
  for (std::size_t i = 0; i < xe.size(); ++i) dx = std::max(dx, std::abs(xe[i] - xt[i]));
  for (double c : ve) vmax = std::max(vmax, std::abs(c));
  std::printf("trapezoidal: initial rate against the continuity pass's %.2e (of %.2e kg/m^3/s); one step: "
              "|rho^{n+1} - (rho^n + dt/2 (Drho^n + Drho^{n+1}))| / rho_0 = %.1e (the rate changed by %.1e rho_0 over dt); "
              "after 200 steps (max |v| %.3f m/s) the positions differ from the end-of-step drift's by %.2e spacings\n",
              d0, scale, upd, moved, vmax, dx / kD);
  assert_true(scale > 0 && d0 <= 1e-12 * scale);
  assert_true(moved > 1e-9);  // (the rate did change over the step: the test can tell the two updates apart)
  assert_true(upd < 1e-13);
  assert_true(vmax > 0.3);    // (the column is falling)
  assert_true(dx < 1e-3 * kD);
  sphdem_destroy(&e);
  sphdem_destroy(&s);
}

// trapezoidal: variable h, and no or too little artificial viscosity, are input errors
void test_trapezoidal_refusals(void**) {
  const double x[6] = {0.5, 0.5, 0.5, 0.51, 0.5, 0.5}, m[2] = {1e-3, 1e-3};
  sphdem_solver* s = constant_h_box("(fluid artificialViscosity)");
  SPHDEM_CHECK(s, sphdem_param_set_word(s, "system/sphSchemes/smoothingLength", "variable"));
  SPHDEM_CHECK(s, sphdem_param_set_word(s, "system/sphSchemes/densityIntegration", "trapezoidal"));
  SPHDEM_CHECK(s, sphdem_fluid_add(s, 2, x, nullptr, m, nullptr, nullptr));
  expect_init_error(s, "needs smoothingLength constant", "densityIntegration");
  s = constant_h_box("(fluid)");
  SPHDEM_CHECK(s, sphdem_param_set_word(s, "system/sphSchemes/densityIntegration", "trapezoidal"));
  SPHDEM_CHECK(s, sphdem_fluid_add(s, 2, x, nullptr, m, nullptr, nullptr));
  expect_init_error(s, "do not include artificialViscosity", "densityIntegration");
  s = constant_h_box("(fluid artificialViscosity)");
  SPHDEM_CHECK(s, sphdem_param_set_word(s, "system/sphSchemes/densityIntegration", "trapezoidal"));
  SPHDEM_CHECK(s, sphdem_param_set_real(s, "constant/physicsProperties/artificialViscosity/alpha", 0.05));
  SPHDEM_CHECK(s, sphdem_fluid_add(s, 2, x, nullptr, m, nullptr, nullptr));
  expect_init_error(s, "alpha is 0.05", "densityIntegration");
  s = constant_h_box("(fluid artificialViscosity)");
  SPHDEM_CHECK(s, sphdem_param_set_word(s, "system/sphSchemes/densityIntegration", "trapezoidal"));
  SPHDEM_CHECK(s, sphdem_param_set_real(s, "constant/physicsProperties/artificialViscosity/alpha", 0.1));
  SPHDEM_CHECK(s, sphdem_fluid_add(s, 2, x, nullptr, m, nullptr, nullptr));
  assert_int_equal(sphdem_initialize(s), SPHDEM_OK);
  sphdem_destroy(&s);
}

// A host's field_set: positions rebuild the structure at the next step, external forces do not
// (they change no field the structure holds).
void test_host_fields(void**) {
  Scene sc;
  sphdem_solver* s = make(sc);
  for (int i = 0; i < 3; ++i) SPHDEM_CHECK(s, sphdem_step_once(s, 0, nullptr));
  auto builds_of_step = [&] {
    const double b0 = scenes::info(s, "neighbourBuilds");
    SPHDEM_CHECK(s, sphdem_step_once(s, 0, nullptr));
    return scenes::info(s, "neighbourBuilds") - b0;
  };
  assert_true(builds_of_step() == 0);  // (at rest: reused)
  std::vector<double> f(scenes::field(s, SPHDEM_PHASE_FLUID, "position").size(), 0.0);
  f[2] = 1e-3;
  SPHDEM_CHECK(s, sphdem_field_set(s, SPHDEM_PHASE_FLUID, "externalForce", f.data(), (int64_t)f.size()));
  assert_true(builds_of_step() == 0);
  std::vector<double> x = scenes::field(s, SPHDEM_PHASE_FLUID, "position");
  x[0] += 0.5 * kD;  // one particle moved by half a spacing, far beyond half the skin
  SPHDEM_CHECK(s, sphdem_field_set(s, SPHDEM_PHASE_FLUID, "position", x.data(), (int64_t)x.size()));
  assert_true(builds_of_step() == 1);
  assert_true(builds_of_step() == 0);
  sphdem_destroy(&s);
}

// a unit box with smoothingLength constant and the effects given, its particles not yet added
sphdem_solver* constant_h_box(const char* effects) {
  sphdem_solver* s = nullptr;
  SPHDEM_CHECK(s, sphdem_create(&s));
  const double lo[3] = {0, 0, 0}, hi[3] = {1, 1, 1};
  SPHDEM_CHECK(s, sphdem_param_set_vector(s, "constant/domain/min", lo));
  SPHDEM_CHECK(s, sphdem_param_set_vector(s, "constant/domain/max", hi));
  SPHDEM_CHECK(s, sphdem_param_set_word(s, "constant/physicsProperties/effects", effects));
  SPHDEM_CHECK(s, sphdem_param_set_real(s, "constant/transportProperties/soundSpeed", 10.0));
  SPHDEM_CHECK(s, sphdem_param_set_word(s, "system/sphSchemes/smoothingLength", "constant"));
  return s;
}

void test_constant_h_refuses_two_masses(void**) {
  sphdem_solver* s = constant_h_box("(fluid)");
  const double x[6] = {0.5, 0.5, 0.5, 0.51, 0.5, 0.5}, m[2] = {1e-3, 2e-3};
  SPHDEM_CHECK(s, sphdem_fluid_add(s, 2, x, nullptr, m, nullptr, nullptr));
  expect_init_error(s, "one mass");
}

void test_constant_h_refuses_coupling(void**) {
  sphdem_solver* s = constant_h_box("(fluid grains coupling drag)");
  const double x[3] = {0.5, 0.5, 0.5}, m[1] = {1e-3}, xg[3] = {0.5, 0.5, 0.6}, d[1] = {1e-3};
  SPHDEM_CHECK(s, sphdem_fluid_add(s, 1, x, nullptr, m, nullptr, nullptr));
  SPHDEM_CHECK(s, sphdem_grains_add(s, 1, xg, nullptr, d, nullptr, nullptr));
  expect_init_error(s, "coupling");
}

}  // namespace

int main() {
  const CMUnitTest tests[] = {cmocka_unit_test(test_dambreak_variable_h), cmocka_unit_test(test_dambreak_constant_h),
                              cmocka_unit_test(test_sliding_layer_variable_h), cmocka_unit_test(test_sliding_layer_constant_h),
                              cmocka_unit_test(test_periodic_crossings_coupled),
                              cmocka_unit_test(test_host_fields), cmocka_unit_test(test_constant_h_fields), cmocka_unit_test(test_constant_h_refuses_two_masses),
                              cmocka_unit_test(test_constant_h_refuses_coupling), cmocka_unit_test(test_dambreak_trapezoidal),
                              cmocka_unit_test(test_sliding_layer_trapezoidal), cmocka_unit_test(test_trapezoidal_update),
                              cmocka_unit_test(test_trapezoidal_refusals)};
  return cmocka_run_group_tests(tests, nullptr, nullptr);
}
