// sphdem tests — scenes built through the C ABI (shared by the validation tests and benchmarks).
#pragma once
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <string>
#include <vector>

#include "sphdem.h"

namespace scenes {

// Abort the test with the solver's message when a call fails.
#define SPHDEM_CHECK(s, call)                                                                      \
  do {                                                                                             \
    int rc_ = (call);                                                                              \
    if (rc_ != SPHDEM_OK) {                                                                        \
      std::fprintf(stderr, "%s:%d: %s -> %d: %s\n", __FILE__, __LINE__, #call, rc_,              \
                   sphdem_last_error(s));                                                          \
      std::abort();                                                                                \
    }                                                                                              \
  } while (0)

struct Lattice {
  std::vector<double> x, m, rho;
};

inline double tait_density(double P, double rho0, double cs, double gamma = 7.0) {
  const double B = rho0 * cs * cs / gamma;
  return rho0 * std::pow(P / B + 1.0, 1.0 / gamma);
}

// Fluid on a simple cubic lattice filling [lo, hi) with spacing D. With hydrostatic = true the
// density follows rho_0 g (H - z) through the equation of state (H = the top of the filled box)
// and the mass is rho D^3, so that m/rho = D^3 holds exactly.
inline Lattice fluid_box(const double lo[3], const double hi[3], double D, double rho0, double cs,
                         bool hydrostatic, double g = 9.81) {
  Lattice L;
  const int n[3] = {(int)std::lround((hi[0] - lo[0]) / D), (int)std::lround((hi[1] - lo[1]) / D),
                    (int)std::lround((hi[2] - lo[2]) / D)};
  const double H = lo[2] + n[2] * D;
  for (int k = 0; k < n[2]; ++k)
    for (int j = 0; j < n[1]; ++j)
      for (int i = 0; i < n[0]; ++i) {
        const double z = lo[2] + (k + 0.5) * D;
        const double rho = hydrostatic ? tait_density(rho0 * g * (H - z), rho0, cs) : rho0;
        L.x.insert(L.x.end(), {lo[0] + (i + 0.5) * D, lo[1] + (j + 0.5) * D, z});
        L.m.push_back(rho * D * D * D);
        L.rho.push_back(rho);
      }
  return L;
}

// Wall particle layers below z = zwall (below = true) or above it, spanning [lo, hi) in x, y.
inline Lattice wall_layers(const double lo[3], const double hi[3], double D, double zwall, int layers,
                           bool below, double rho0) {
  Lattice L;
  const int nx = (int)std::lround((hi[0] - lo[0]) / D), ny = (int)std::lround((hi[1] - lo[1]) / D);
  for (int k = 0; k < layers; ++k)
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i) {
        const double z = below ? zwall - (k + 0.5) * D : zwall + (k + 0.5) * D;
        L.x.insert(L.x.end(), {lo[0] + (i + 0.5) * D, lo[1] + (j + 0.5) * D, z});
        L.m.push_back(rho0 * D * D * D);
      }
  return L;
}

inline std::vector<double> field(sphdem_solver* s, int phase, const char* name) {
  int64_t n = 0;
  SPHDEM_CHECK(s, sphdem_field_copy(s, phase, name, nullptr, 0, &n));
  std::vector<double> v(n);
  SPHDEM_CHECK(s, sphdem_field_copy(s, phase, name, v.data(), n, &n));
  return v;
}

// N sphere centres of diameter d at random in the periodic cube [0, L)^3, none closer than 1.05 d
// (random sequential addition on a cell list; seeded, so reproducible)
inline std::vector<double> random_spheres(int N, double d, double L, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> U(0.0, L);
  std::vector<double> xg;
  const int nc = std::max(1, static_cast<int>(L / (1.05 * d)));
  std::vector<std::vector<int>> cell(static_cast<std::size_t>(nc) * nc * nc);
  auto cidx = [&](double a) { return std::min(nc - 1, static_cast<int>(a / L * nc)); };
  auto wrap = [nc](int i) { return (i + nc) % nc; };
  while (static_cast<int>(xg.size() / 3) < N) {
    const double p[3] = {U(rng), U(rng), U(rng)};
    bool ok = true;
    const int ci = cidx(p[0]), cj = cidx(p[1]), ck = cidx(p[2]);
    for (int a = -1; a <= 1 && ok; ++a)
      for (int b = -1; b <= 1 && ok; ++b)
        for (int c = -1; c <= 1 && ok; ++c)
          for (int q : cell[wrap(ci + a) + nc * (wrap(cj + b) + nc * wrap(ck + c))]) {
            double r2 = 0;
            for (int ax = 0; ax < 3; ++ax) {
              double dx = p[ax] - xg[3 * q + ax];
              dx -= L * std::round(dx / L);
              r2 += dx * dx;
            }
            if (r2 < 1.05 * 1.05 * d * d) {
              ok = false;
              break;
            }
          }
    if (!ok) continue;
    cell[ci + nc * (cj + nc * ck)].push_back(static_cast<int>(xg.size() / 3));
    xg.insert(xg.end(), p, p + 3);
  }
  return xg;
}

// Total fluid momentum along an axis, sum m_a v_a (kg m/s)
inline double fluid_momentum(sphdem_solver* s, int axis) {
  const auto v = field(s, SPHDEM_PHASE_FLUID, "velocity");
  const auto m = field(s, SPHDEM_PHASE_FLUID, "mass");
  double P = 0;
  for (std::size_t a = 0; a < m.size(); ++a) P += m[a] * v[3 * a + axis];
  return P;
}

inline double info(sphdem_solver* s, const char* key) {
  double v = 0;
  int64_t n = 0;
  SPHDEM_CHECK(s, sphdem_info_get(s, key, &v, 1, &n));
  return v;
}

// The 8 mm column of physics.md §4: x, y in [0, 0.004] periodic, water to H = 0.006 m over a
// no-slip floor at z = 0 (4 layers of wall particles), lattice NX across.
struct Column {
  double L = 0.004, H = 0.006, top = 0.008, D = 0, rho0 = 1000, cs = 7.9, nu = 8.9e-7;
  int NX = 10;
};

// The column's box and fluid properties, no particles yet.
inline sphdem_solver* column_box(const Column& c, const char* effects) {
  sphdem_solver* s = nullptr;
  SPHDEM_CHECK(s, sphdem_create(&s));
  const double D = c.L / c.NX;
  const double lo[3] = {0, 0, -5 * D}, hi[3] = {c.L, c.L, c.top};
  SPHDEM_CHECK(s, sphdem_param_set_vector(s, "constant/domain/min", lo));
  SPHDEM_CHECK(s, sphdem_param_set_vector(s, "constant/domain/max", hi));
  SPHDEM_CHECK(s, sphdem_param_set_word(s, "constant/domain/periodic", "(x y)"));
  SPHDEM_CHECK(s, sphdem_param_set_real(s, "constant/transportProperties/soundSpeed", c.cs));
  SPHDEM_CHECK(s, sphdem_param_set_real(s, "constant/transportProperties/rho", c.rho0));
  SPHDEM_CHECK(s, sphdem_param_set_real(s, "constant/transportProperties/nu", c.nu));
  if (effects) SPHDEM_CHECK(s, sphdem_param_set_word(s, "constant/physicsProperties/effects", effects));
  return s;
}

inline sphdem_solver* column_solver(const Column& c, const char* effects) {
  sphdem_solver* s = column_box(c, effects);
  const double D = c.L / c.NX;
  const double flo[3] = {0, 0, 0}, fhi[3] = {c.L, c.L, c.H};
  Lattice f = fluid_box(flo, fhi, D, c.rho0, c.cs, true);
  Lattice w = wall_layers(flo, fhi, D, 0.0, 4, true, c.rho0);
  SPHDEM_CHECK(s, sphdem_fluid_add(s, (int64_t)f.m.size(), f.x.data(), nullptr, f.m.data(), f.rho.data(), nullptr));
  SPHDEM_CHECK(s, sphdem_walls_add(s, (int64_t)w.m.size(), w.x.data(), w.m.data(), nullptr, nullptr));
  return s;
}

}  // namespace scenes
