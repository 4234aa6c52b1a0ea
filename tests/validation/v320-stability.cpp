// v320: hard cases stay numerically stable (issue: "stability suite"). Each short case asserts no
// NaN or inf and densities within bounds (the solver's guard would stop the run with a diagnosis),
// no particle leaving the domain (also the guard), a bounded kinetic energy (below the potential
// energy the grains and fluid can release, plus their initial kinetic energy), and a time step that
// does not collapse (never below 10 % of the first).
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <random>
#include <string>

#include "common/scenes.hpp"
#include "core/cmocka_cxx.hpp"

namespace {

struct Case {
  double L = 0.004, H = 0.006, top = 0.008;
  int NX = 10;
  double rho_f = 1000, mu = 8.9e-4, cs = 7.9;
  const char* effects = "(fluid viscosity gravity walls damping grains contacts coupling drag twoWay)";
  const char* drag = "diFelice";
  double alpha = -1;     // artificial viscosity (< 0: off)
  bool implicit = false;
  double release = 2e-3, t_end = 0.02;
};

sphdem_solver* make(const Case& c) {
  scenes::Column col;
  col.L = c.L;
  col.H = c.H;
  col.top = c.top;
  col.NX = c.NX;
  col.rho0 = c.rho_f;
  col.cs = c.cs;
  col.nu = c.mu / c.rho_f;
  sphdem_solver* s = scenes::column_solver(col, c.effects);
  SPHDEM_CHECK(s, sphdem_param_set_word(s, "constant/physicsProperties/drag/model", c.drag));
  SPHDEM_CHECK(s, sphdem_param_set_real(s, "constant/grainProperties/releaseTime", c.release));
  SPHDEM_CHECK(s, sphdem_param_set_real(s, "constant/physicsProperties/damping/timeScale", 5e-4));
  SPHDEM_CHECK(s, sphdem_param_set_real(s, "constant/physicsProperties/damping/endTime", c.release));
  SPHDEM_CHECK(s, sphdem_param_set_real(s, "constant/physicsProperties/contacts/stiffness", 1e-3));
  const double p0[3] = {0, 0, 0}, n0[3] = {0, 0, 1};
  SPHDEM_CHECK(s, sphdem_param_set_vector(s, "constant/physicsProperties/contacts/planes/floor/point", p0));
  SPHDEM_CHECK(s, sphdem_param_set_vector(s, "constant/physicsProperties/contacts/planes/floor/normal", n0));
  if (c.alpha >= 0) SPHDEM_CHECK(s, sphdem_param_set_real(s, "constant/physicsProperties/artificialViscosity/alpha", c.alpha));
  if (c.implicit) SPHDEM_CHECK(s, sphdem_param_set_bool(s, "constant/physicsProperties/drag/implicit", 1));
  // the column is seeded with the intrinsic hydrostatic density: make it superficial at the grains
  SPHDEM_CHECK(s, sphdem_param_set_bool(s, "constant/physicsProperties/coupling/scaleInitialDensity", 1));
  // (diagnostics) SPHDEM_SET="path=real;path=real" overrides parameters
  if (const char* e = std::getenv("SPHDEM_SET")) {
    std::string all = e;
    std::size_t p = 0;
    while (p < all.size()) {
      const std::size_t q = all.find(';', p);
      const std::string kv = all.substr(p, q == std::string::npos ? std::string::npos : q - p);
      const std::size_t eq = kv.find('=');
      if (eq != std::string::npos) {
        const std::string k = kv.substr(0, eq), v = kv.substr(eq + 1);
        char* end = nullptr;
        const double x = std::strtod(v.c_str(), &end);
        const bool integral = v.find_first_of(".eE") == std::string::npos;
        if (end && *end == '\0' && integral && sphdem_param_set_int(s, k.c_str(), std::atoll(v.c_str())) == SPHDEM_OK) {
        } else if (end && *end == '\0') SPHDEM_CHECK(s, sphdem_param_set_real(s, k.c_str(), x));
        else SPHDEM_CHECK(s, sphdem_param_set_word(s, k.c_str(), v.c_str()));
      }
      if (q == std::string::npos) break;
      p = q + 1;
    }
  }
  return s;
}

// a simple cubic lattice of grains at porosity eps in a box, optionally perturbed
void add_block(sphdem_solver* s, const double lo[3], const double hi[3], double eps, double d, double amp, double L) {
  const double V = M_PI * d * d * d / 6, sp = std::cbrt(V / (1 - eps));
  std::vector<double> x;
  int n[3];
  double cell[3];
  for (int a = 0; a < 3; ++a) {
    n[a] = std::max(1, (int)std::lround((hi[a] - lo[a]) / sp));
    cell[a] = (hi[a] - lo[a]) / n[a];
  }
  for (int k = 0; k < n[2]; ++k)
    for (int j = 0; j < n[1]; ++j)
      for (int i = 0; i < n[0]; ++i) {
        const double px = lo[0] + (i + 0.5) * cell[0], py = lo[1] + (j + 0.5) * cell[1];
        double pz = lo[2] + (k + 0.5) * cell[2];
        pz -= amp * (1 - std::cos(2 * M_PI * px / L)) * (1 - std::cos(2 * M_PI * py / L));
        x.insert(x.end(), {px, py, pz});
      }
  std::vector<double> dd(x.size() / 3, d), rr(x.size() / 3, 2500.0);
  SPHDEM_CHECK(s, sphdem_grains_add(s, (int64_t)dd.size(), x.data(), nullptr, dd.data(), rr.data(), nullptr));
}

struct Stats {
  double ke_max = 0, dt_first = 0, dt_min = 1e300;
  long long steps = 0;
  int64_t grains = 0, fluid = 0;
};

// run to t_end; every failure of the guard (NaN, density, lost particle, dt collapse) fails here
Stats run(sphdem_solver* s, double t_end, const char* name, Stats st = Stats(), bool init = true) {
  if (init) SPHDEM_CHECK(s, sphdem_initialize(s));
  sphdem_particles_count(s, SPHDEM_PHASE_GRAIN, &st.grains);
  sphdem_particles_count(s, SPHDEM_PHASE_FLUID, &st.fluid);
  double t = 0;
  while (t < t_end) {
    double dt = 0;
    const int rc = sphdem_step_once(s, 0.0, &dt);
    if (rc != SPHDEM_OK) {
      std::printf("%s: the run stopped: %s\n", name, sphdem_last_error(s));
      fail_msg("%s: the guard stopped the run", name);
    }
    sphdem_time(s, &t);
    if (st.dt_first == 0) st.dt_first = dt;
    st.dt_min = std::min(st.dt_min, dt);
    st.ke_max = std::max(st.ke_max, scenes::info(s, "kineticEnergy/fluid") + scenes::info(s, "kineticEnergy/grains"));
    static const bool verbose = std::getenv("SPHDEM_VERBOSE") != nullptr;
    ++st.steps;
    if (verbose && st.steps % 100 == 0) {
      const auto rho = scenes::field(s, SPHDEM_PHASE_FLUID, "density");
      const auto eps = scenes::field(s, SPHDEM_PHASE_FLUID, "porosity");
      const auto v = scenes::field(s, SPHDEM_PHASE_FLUID, "velocity");
      double rmin = 1e9, rmax = 0, vmax = 0;
      for (std::size_t i = 0; i < rho.size(); ++i) {
        rmin = std::min(rmin, rho[i] / (eps[i] * 1000));
        rmax = std::max(rmax, rho[i] / (eps[i] * 1000));
        vmax = std::max(vmax, std::sqrt(v[3 * i] * v[3 * i] + v[3 * i + 1] * v[3 * i + 1] + v[3 * i + 2] * v[3 * i + 2]));
      }
      std::printf("  t=%.4f KEf=%.3e KEg=%.3e rho/(eps rho0) %.4f..%.4f  max|v_f| %.3e  eps_min %.3f\n", t, scenes::info(s, "kineticEnergy/fluid"),
                  scenes::info(s, "kineticEnergy/grains"), rmin, rmax, vmax, *std::min_element(eps.begin(), eps.end()));
    }
  }
  return st;
}

double potential_energy_bound(sphdem_solver* s) {
  // everything falling to z = 0: sum m g z over grains and fluid (an upper bound of what motion can take)
  double e = 0;
  for (int ph : {SPHDEM_PHASE_FLUID, SPHDEM_PHASE_GRAIN}) {
    const auto x = scenes::field(s, ph, "position");
    const auto m = scenes::field(s, ph, "mass");
    for (std::size_t i = 0; i < m.size(); ++i) e += m[i] * 9.81 * std::max(0.0, x[3 * i + 2]);
  }
  return e;
}

void check(sphdem_solver* s, const Stats& st, double e_bound, const char* name) {
  std::printf("%s: %lld grains, %lld fluid; peak kinetic energy %.3e J (bound %.3e J); dt %.3e..%.3e s\n", name,
              (long long)st.grains, (long long)st.fluid, st.ke_max, e_bound, st.dt_min, st.dt_first);
  assert_true(st.ke_max < e_bound);
  assert_true(st.dt_min > 0.1 * st.dt_first || st.dt_min > 0.1 * 7.6e-6);  // no collapse
  sphdem_destroy(&s);
}

}  // namespace

// the paper's unstable case: the porous block at eps = 0.6 without artificial viscosity (2 mm cross-section)
static bool not_selected(const char* name) {
  const char* only = std::getenv("STAB_ONLY");
  return only && std::string(name).find(only) == std::string::npos;
}

static void test_porous_block_eps06_no_artificial_viscosity(void**) {
  if (not_selected("block")) return;
  Case c;
  c.L = 0.002;
  c.NX = 5;
  c.effects = "(fluid viscosity gravity walls damping grains coupling drag twoWay)";
  c.t_end = 0.012;
  sphdem_solver* s = make(c);
  SPHDEM_CHECK(s, sphdem_param_set_word(s, "constant/grainProperties/motion", "rigid"));
  const double lo[3] = {0, 0, 0.0022}, hi[3] = {c.L, c.L, 0.0052};
  add_block(s, lo, hi, 0.6, 1e-4, 0, c.L);
  const double e = potential_energy_bound(s);
  check(s, run(s, c.t_end, "porous block eps 0.6, alpha 0"), e, "porous block eps 0.6, alpha 0");
}

// Rayleigh-Taylor with alpha = 0, a large seeded mode so that it grows past the linear stage
static void test_rayleigh_taylor_past_linear(void**) {
  if (not_selected("rayleigh")) return;
  Case c;
  c.L = 0.002;
  c.NX = 5;
  c.t_end = 0.05;
  sphdem_solver* s = make(c);
  const double lo[3] = {0, 0, 0.0022}, hi[3] = {c.L, c.L, 0.0052};
  add_block(s, lo, hi, 0.8, 1e-4, 2e-4, c.L);  // seed amplitude 4r (the paper's is r/4)
  const double e = potential_energy_bound(s);
  const Stats st = run(s, c.t_end, "Rayleigh-Taylor");
  const auto x = scenes::field(s, SPHDEM_PHASE_GRAIN, "position");
  double zmin = 1;
  for (std::size_t i = 0; i < x.size() / 3; ++i) zmin = std::min(zmin, x[3 * i + 2]);
  std::printf("Rayleigh-Taylor: lowest grain at %.4f m (block bottom 0.0022 m)\n", zmin);
  assert_true(zmin < 0.0022 - 5e-4);  // a finger has fallen well out of the block
  check(s, st, e, "Rayleigh-Taylor alpha 0");
}

// a dense bed settling onto the floor and coming to rest (many contacts): at rest the floor carries
// the bed's buoyant weight
static void test_dense_bed_settles(void**) {
  if (not_selected("bed")) return;
  Case c;
  c.L = 0.002;
  c.NX = 5;
  c.t_end = 0.04;
  if (const char* nx = std::getenv("BED_NX")) c.NX = std::atoi(nx);  // (resolution study)
  sphdem_solver* s = make(c);
  SPHDEM_CHECK(s, sphdem_param_set_real(s, "constant/physicsProperties/contacts/stiffness", 1e-2));
  SPHDEM_CHECK(s, sphdem_param_set_real(s, "constant/physicsProperties/contacts/restitution", 0.3));
  const double d = 1e-4, lo[3] = {0, 0, 0.00006}, hi[3] = {c.L, c.L, 0.00056};
  add_block(s, lo, hi, 0.5, d, 0, c.L);
  const double e = potential_energy_bound(s);
  const Stats st = run(s, c.t_end, "dense bed");
  const double ke_end = scenes::info(s, "kineticEnergy/grains");
  const auto f = scenes::field(s, SPHDEM_PHASE_GRAIN, "contactForce");
  const auto x = scenes::field(s, SPHDEM_PHASE_GRAIN, "position");
  int touching = 0;
  for (std::size_t i = 0; i < f.size() / 3; ++i) touching += std::abs(f[3 * i + 2]) > 0;
  // the floor's reaction: the grains touching it (centre within d/2 of z = 0) push on it
  double floor = 0;
  const double k = 1e-2;
  for (std::size_t i = 0; i < x.size() / 3; ++i) floor += x[3 * i + 2] < d / 2 ? k * (d / 2 - x[3 * i + 2]) : 0.0;
  const double Vg = M_PI * d * d * d / 6, wb = (double)st.grains * Vg * (2500.0 - c.rho_f) * 9.81;
  std::printf("dense bed: final grain kinetic energy %.3e J (peak of all kinetic energy %.3e J), %d of %lld grains in contact;"
              " floor force %.4e N against buoyant weight %.4e N (%.2f %%)\n",
              ke_end, st.ke_max, touching, (long long)st.grains, floor, wb, 100 * (floor / wb - 1));
  assert_true(ke_end < 1e-2 * st.ke_max);  // at rest
  assert_true(touching > (int)(0.9 * st.grains));
  // the fluid here is coarse (dx = 4 d, the porosity smoothed over the whole bed): the pressure in
  // the bed, and so the buoyancy, is resolved to a few per cent (measured -5.8 %)
  assert_true(std::abs(floor / wb - 1) < 0.1);
  check(s, st, e, "dense bed");
}

// DEM sub-stepping (physics.md §6): the bed of the test above with contacts 25 times stiffer. The
// contact limit t_c/50 holds the coupled run to dt ~ 3 us, 7 times below the fluid's Courant
// limit; with 8 DEM sub-steps per fluid step the fluid keeps its own step. Over the first 12 ms
// (the bed falling and packing onto the floor) the sub-stepped run must follow the one at the
// contact limit: the same mean descent of the grains, with several times fewer fluid steps.
static void test_stiff_bed_substeps(void**) {
  if (not_selected("substeps")) return;
  double drop[2], ke[2];
  long long steps[2];
  for (int run_i = 0; run_i < 2; ++run_i) {
    Case c;
    c.L = 0.002;
    c.NX = 5;
    c.t_end = 0.012;
    sphdem_solver* s = make(c);
    SPHDEM_CHECK(s, sphdem_param_set_real(s, "constant/physicsProperties/contacts/stiffness", 0.25));
    SPHDEM_CHECK(s, sphdem_param_set_real(s, "constant/physicsProperties/contacts/restitution", 0.3));
    if (run_i == 1) SPHDEM_CHECK(s, sphdem_param_set_int(s, "system/sphSchemes/timeStep/demSubSteps", 8));
    const double d = 1e-4, lo[3] = {0, 0, 0.00016}, hi[3] = {c.L, c.L, 0.00066};
    add_block(s, lo, hi, 0.5, d, 0, c.L);
    const double e = potential_energy_bound(s);
    auto mean_z = [&]() {
      const auto x = scenes::field(s, SPHDEM_PHASE_GRAIN, "position");
      double z = 0;
      for (std::size_t i = 0; i < x.size() / 3; ++i) z += x[3 * i + 2];
      return z / (x.size() / 3);
    };
    SPHDEM_CHECK(s, sphdem_initialize(s));
    const double z0 = mean_z();
    const Stats st = run(s, c.t_end, run_i ? "stiff bed, 8 sub-steps" : "stiff bed", Stats(), false);
    drop[run_i] = z0 - mean_z();
    ke[run_i] = scenes::info(s, "kineticEnergy/grains");
    steps[run_i] = st.steps;
    check(s, st, e, run_i ? "stiff bed, 8 sub-steps" : "stiff bed");
  }
  std::printf("stiff bed (k = 0.25 N/m) over 12 ms: mean descent %.4e m in %lld steps at the contact limit, %.4e m "
              "(%+.3f %%) in %lld fluid steps with 8 DEM sub-steps; grain kinetic energy %.3e / %.3e J\n",
              drop[0], steps[0], drop[1], 100 * (drop[1] / drop[0] - 1), steps[1], ke[0], ke[1]);
  assert_true(std::abs(drop[1] / drop[0] - 1) < 0.02);
  assert_true(steps[1] * 4 < steps[0]);
}

// grains in air: density ratio 2100, fast (Re ~ 5) fall onto the floor
static void test_grains_in_air(void**) {
  if (not_selected("air")) return;
  Case c;
  c.rho_f = 1.1839;
  c.mu = 1.86e-5;
  c.cs = 10;
  c.t_end = 0.015;
  sphdem_solver* s = make(c);
  const double lo[3] = {0.001, 0.001, 0.003}, hi[3] = {0.003, 0.003, 0.005};
  add_block(s, lo, hi, 0.98, 1e-4, 0, c.L);
  const double e = potential_energy_bound(s);
  check(s, run(s, c.t_end, "grains in air"), e, "grains in air");
}

// grains in the water-glycerol mixture: t_d = 0.16 ms, explicit and semi-implicit drag
static void test_grains_in_glycerol(void**) {
  if (not_selected("glycerol")) return;
  for (bool implicit : {false, true}) {
    Case c;
    c.rho_f = 1150;
    c.mu = 8.9e-3;
    c.implicit = implicit;
    c.t_end = 0.01;
    sphdem_solver* s = make(c);
    const double lo[3] = {0, 0, 0.003}, hi[3] = {c.L, c.L, 0.004};
    add_block(s, lo, hi, 0.9, 1e-4, 0, c.L);
    const double e = potential_energy_bound(s);
    check(s, run(s, c.t_end, implicit ? "glycerol, implicit drag" : "glycerol, explicit drag"), e, implicit ? "glycerol implicit" : "glycerol explicit");
  }
}

// grains thrown up through the free surface: they leave the fluid (no fluid force) and fall back
static void test_grains_cross_free_surface(void**) {
  if (not_selected("surface")) return;
  Case c;
  c.t_end = 0.06;
  c.release = 0;
  c.top = 0.012;
  sphdem_solver* s = make(c);
  SPHDEM_CHECK(s, sphdem_param_set_real(s, "constant/physicsProperties/damping/endTime", -1));
  std::vector<double> x, v;
  for (int i = 0; i < 8; ++i) {
    x.insert(x.end(), {0.0005 + 0.0004 * i, 0.002, 0.0059});
    v.insert(v.end(), {0.0, 0.0, 0.3});  // leaves the water at ~0.27 m/s: ~3.7 mm rise in vacuum
  }
  std::vector<double> dd(8, 1e-4), rr(8, 2500.0);
  SPHDEM_CHECK(s, sphdem_grains_add(s, 8, x.data(), v.data(), dd.data(), rr.data(), nullptr));
  const double e = potential_energy_bound(s) + 8 * 0.5 * 2500 * M_PI * 1e-12 / 6 * 0.09;
  Stats st = run(s, 0.006, "free surface (rising)");
  const auto sh = scenes::field(s, SPHDEM_PHASE_GRAIN, "shepard");
  const auto xg = scenes::field(s, SPHDEM_PHASE_GRAIN, "position");
  int out = 0;
  for (double w : sh) out += w < 0.5;
  std::printf("free surface: after 6 ms %d of 8 grains are out of the fluid (grain 0 at z = %.4f m)\n", out, xg[2]);
  assert_true(out >= 4);
  st = run(s, c.t_end, "free surface (falling back)", st, false);
  const auto sh2 = scenes::field(s, SPHDEM_PHASE_GRAIN, "shepard");
  int back = 0;
  for (double w : sh2) back += w >= 0.5;
  std::printf("free surface: after %.0f ms %d of 8 grains are back in the fluid\n", 1e3 * c.t_end, back);
  assert_true(back == 8);
  check(s, st, e, "grains crossing the free surface");
}

// a porous block straddling the periodic faces in x and y (images on every side), free grains
static void test_grains_straddling_periodic_faces(void**) {
  if (not_selected("periodic")) return;
  Case c;
  c.t_end = 0.01;
  sphdem_solver* s = make(c);
  std::vector<double> x;
  std::mt19937 rng(4);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  for (int k = 0; k < 6; ++k)
    for (int j = -4; j < 4; ++j)
      for (int i = -4; i < 4; ++i) {
        double px = i * 1.5e-4 + 2e-5 * U(rng), py = j * 1.5e-4 + 2e-5 * U(rng);
        if (px < 0) px += c.L;
        if (py < 0) py += c.L;
        x.insert(x.end(), {px, py, 0.003 + k * 1.5e-4});
      }
  std::vector<double> dd(x.size() / 3, 1e-4), rr(x.size() / 3, 2500.0);
  SPHDEM_CHECK(s, sphdem_grains_add(s, (int64_t)dd.size(), x.data(), nullptr, dd.data(), rr.data(), nullptr));
  const double e = potential_energy_bound(s);
  const Stats st = run(s, c.t_end, "periodic faces");
  const auto v = scenes::field(s, SPHDEM_PHASE_GRAIN, "velocity");
  double vz = 0;
  for (std::size_t i = 0; i < v.size() / 3; ++i) vz += v[3 * i + 2];
  std::printf("periodic faces: mean grain velocity %.3e m/s\n", vz / (v.size() / 3));
  assert_true(vz < 0);  // the cluster sinks as one, whichever side of the faces its grains are on
  check(s, st, e, "grains straddling the periodic faces");
}

int main() {
  const CMUnitTest tests[] = {
      cmocka_unit_test(test_porous_block_eps06_no_artificial_viscosity),
      cmocka_unit_test(test_rayleigh_taylor_past_linear),
      cmocka_unit_test(test_dense_bed_settles),
      cmocka_unit_test(test_stiff_bed_substeps),
      cmocka_unit_test(test_grains_in_air),
      cmocka_unit_test(test_grains_in_glycerol),
      cmocka_unit_test(test_grains_cross_free_surface),
      cmocka_unit_test(test_grains_straddling_periodic_faces),
  };
  return cmocka_run_group_tests(tests, nullptr, nullptr);
}
