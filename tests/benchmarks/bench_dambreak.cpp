// bench_dambreak: the 3D dam break of the peer input in.sph_dambreak_liggghts (SPHERIC test-2 tank
// without its obstacle), one configuration per process, for tests/benchmarks/run_suite.py.
//
// The particles are those LIGGGHTS creates: a simple cubic lattice of spacing dx with its sites at
// (i + 1/2) dx (LIGGGHTS 'lattice sc dx origin 0.5 0.5 0.5'); fluid on the sites in
// x [0, 1.228], y [-0.5, 0.5], z [0, 0.55]; wall particles on the sites of the two layers around
// the tank (x [-2dx, 3.22 + 2dx], y [-0.5 - 2dx, 0.5 + 2dx], z [-2dx, 1.0], outside the tank
// x [0, 3.22], y [-0.5, 0.5], z >= 0); mass rho0 dx^3, density rho0 = 1000 everywhere (LIGGGHTS
// 'set meso_rho 1000'), at rest.
//
//   mode=match    the peer's numerics: Wendland C2, one constant h = 1.3 dx (hFactor 1.3,
//                 smoothingLength constant: no grad-h term, as LIGGGHTS), Tait gamma 7,
//                 rho0 1000, c0 = 32.85 m/s, artificial viscosity alpha 0.25 and no physical
//                 viscosity (effects fluid artificialViscosity gravity walls), fixed
//                 dt = 0.25 h / (1.1 c0) (adjustTimeStep false, deltaT); the density integrated
//                 trapezoidally, its rate computed in the force pass (densityIntegration trapezoidal:
//                 one pair pass a step; density=endOfStep: the continuity pass of its own before the
//                 pressure, the order of LIGGGHTS's sph/density/continuity).
//   mode=default  sphdem's own defaults on the same particles and c0: effects auto (fluid
//                 viscosity gravity walls: Morris viscosity, nu = 1e-6), hFactor 1.5, adaptive dt.
//
// Walls: sphdem's wall particles take their pressure by extrapolation from the fluid (Adami);
// LIGGGHTS's evolve their density by continuity ("dynamic boundary"). Same particles, different
// wall model.
//
// Usage: bench_dambreak dx=0.02 steps=50 threads=1 mode=match warmup=3 [density=endOfStep|trapezoidal] [backup=0] [skin=S] [shares=equal] [setup_only=1]
//        [final=F]  (the state after the measured steps to file F, for comparisons of two builds)
// (backup=0: without the blow-up guard's per-step copy of the state, system/sphSchemes/guard/backup)
// Prints one "RESULT key=value ..." line (fluid particle-steps/s over the measured steps, after
// `warmup` steps; neighbour evaluations/s = meanNeighbours x fluid x steps / s; VmHWM).
#include <cmath>
#include <cstdio>

#include "bench_common.hpp"

int main(int argc, char** argv) {
  bench::Args a(argc, argv);
  const double dx = a.real("dx", 0.02);
  const int steps = static_cast<int>(a.integer("steps", 50));
  const int threads = static_cast<int>(a.integer("threads", 1));
  const int warmup = static_cast<int>(a.integer("warmup", 3));
  const std::string mode = a.str("mode", "match");
  const bool setup_only = a.integer("setup_only", 0) != 0;
  const bool backup = a.integer("backup", 1) != 0;  // the guard's per-step copy of the state
  const std::string final_file = a.str("final", "");
  const double skin = a.real("skin", -1.0);  // system/sphSchemes/parallel/neighbourSkin (< 0: the default)
  const std::string shares = a.str("shares", "measured");  // system/sphSchemes/parallel/threadShares
  // system/sphSchemes/densityIntegration in match mode (mode=default: sphdem's default, endOfStep)
  const std::string density = a.str("density", "trapezoidal");
  a.check_unused();
  if (mode != "match" && mode != "default") {
    std::fprintf(stderr, "mode must be match or default\n");
    return 1;
  }
  const double rho0 = 1000.0, c0 = 32.85;
  const double hfac = mode == "match" ? 1.3 : 1.5;
  const double h = hfac * dx;

  // the peer's lattice and regions (bounds inclusive, as LIGGGHTS region block)
  const double xlo = -3.0 * dx, xhi = 3.22 + 3.0 * dx, ylo = -0.5 - 3.0 * dx, yhi = 0.5 + 3.0 * dx;
  const double zlo = -3.0 * dx, zhi = 1.3;
  const double w2 = 2.0 * dx;
  auto in_box = [](double x, double y, double z, double x0, double x1, double y0, double y1, double z0, double z1) {
    return x >= x0 && x <= x1 && y >= y0 && y <= y1 && z >= z0 && z <= z1;
  };
  std::vector<double> fx, wx;
  const long long i0 = static_cast<long long>(std::floor(xlo / dx)) - 1, i1 = static_cast<long long>(std::ceil(xhi / dx)) + 1;
  const long long j0 = static_cast<long long>(std::floor(ylo / dx)) - 1, j1 = static_cast<long long>(std::ceil(yhi / dx)) + 1;
  const long long k0 = static_cast<long long>(std::floor(zlo / dx)) - 1, k1 = static_cast<long long>(std::ceil(zhi / dx)) + 1;
  for (long long k = k0; k <= k1; ++k)
    for (long long j = j0; j <= j1; ++j)
      for (long long i = i0; i <= i1; ++i) {
        const double x = (i + 0.5) * dx, y = (j + 0.5) * dx, z = (k + 0.5) * dx;
        if (x < xlo || x >= xhi || y < ylo || y >= yhi || z < zlo || z >= zhi) continue;
        if (in_box(x, y, z, 0.0, 1.228, -0.5, 0.5, 0.0, 0.55)) fx.insert(fx.end(), {x, y, z});
        if (in_box(x, y, z, -w2, 3.22 + w2, -0.5 - w2, 0.5 + w2, -w2, 1.0) &&
            !in_box(x, y, z, 0.0, 3.22, -0.5, 0.5, 0.0, 1.2))
          wx.insert(wx.end(), {x, y, z});
      }
  const long long nf = static_cast<long long>(fx.size() / 3), nw = static_cast<long long>(wx.size() / 3);
  const double mass = rho0 * dx * dx * dx;
  std::vector<double> fm(nf, mass), frho(nf, rho0), wm(nw, mass);
  std::printf("# bench_dambreak: dx = %g m, %lld fluid, %lld wall particles, mode %s, %d thread(s)\n", dx, nf, nw,
              mode.c_str(), threads);
  if (setup_only) {
    bench::Result().add("code", "sphdem").add("dx", dx).add("fluid", nf).add("walls", nw).print();
    return 0;
  }

  sphdem_solver* s = nullptr;
  SPHDEM_CHECK(s, sphdem_create(&s));
  const double lo[3] = {xlo, ylo, zlo}, hi[3] = {xhi, yhi, zhi};
  SPHDEM_CHECK(s, sphdem_param_set_vector(s, "constant/domain/min", lo));
  SPHDEM_CHECK(s, sphdem_param_set_vector(s, "constant/domain/max", hi));
  SPHDEM_CHECK(s, sphdem_param_set_word(s, "constant/domain/lostParticles", "remove"));
  SPHDEM_CHECK(s, sphdem_param_set_real(s, "constant/transportProperties/rho", rho0));
  SPHDEM_CHECK(s, sphdem_param_set_real(s, "constant/transportProperties/soundSpeed", c0));
  SPHDEM_CHECK(s, sphdem_param_set_real(s, "constant/transportProperties/gamma", 7.0));
  SPHDEM_CHECK(s, sphdem_param_set_word(s, "system/sphSchemes/kernel", "wendlandC2"));
  SPHDEM_CHECK(s, sphdem_param_set_real(s, "system/sphSchemes/hFactor", hfac));
  SPHDEM_CHECK(s, sphdem_param_set_int(s, "system/sphSchemes/parallel/threads", threads));
  SPHDEM_CHECK(s, sphdem_param_set_bool(s, "system/sphSchemes/guard/backup", backup ? 1 : 0));
  if (skin >= 0) SPHDEM_CHECK(s, sphdem_param_set_real(s, "system/sphSchemes/parallel/neighbourSkin", skin));
  SPHDEM_CHECK(s, sphdem_param_set_word(s, "system/sphSchemes/parallel/threadShares", shares.c_str()));
  double dt_fixed = 0;
  if (mode == "match") {
    SPHDEM_CHECK(s, sphdem_param_set_word(s, "constant/physicsProperties/effects", "(fluid artificialViscosity gravity walls)"));
    SPHDEM_CHECK(s, sphdem_param_set_real(s, "constant/physicsProperties/artificialViscosity/alpha", 0.25));
    SPHDEM_CHECK(s, sphdem_param_set_word(s, "system/sphSchemes/smoothingLength", "constant"));
    SPHDEM_CHECK(s, sphdem_param_set_word(s, "system/sphSchemes/densityIntegration", density.c_str()));
    dt_fixed = 0.25 * h / (1.1 * c0);
    SPHDEM_CHECK(s, sphdem_param_set_bool(s, "system/controlDict/adjustTimeStep", 0));
    SPHDEM_CHECK(s, sphdem_param_set_real(s, "system/controlDict/deltaT", dt_fixed));
  }
  SPHDEM_CHECK(s, sphdem_fluid_add(s, nf, fx.data(), nullptr, fm.data(), frho.data(), nullptr));
  SPHDEM_CHECK(s, sphdem_walls_add(s, nw, wx.data(), wm.data(), nullptr, nullptr));
  // the solver holds its own copies: release the host's, so that the peak memory is the solver's
  for (auto* v : {&fx, &wx, &fm, &frho, &wm}) std::vector<double>().swap(*v);
  const auto t_init = std::chrono::steady_clock::now();
  SPHDEM_CHECK(s, sphdem_initialize(s));
  const double init_s = bench::seconds_since(t_init);
  const bench::Measured ms = bench::measure_steps(s, warmup, steps);
  const double sec = ms.seconds, t_sim0 = ms.t_sim0, t_sim1 = ms.t_sim1, nb_sum = ms.mean_neighbours * steps;
  const auto& p0 = ms.p0;
  const auto& p1 = ms.p1;
  const double nb = nb_sum / steps;
  const double lost = scenes::info(s, "lost/fluid");
  const double builds = scenes::info(s, "neighbourBuilds") - ms.builds0;
  const std::string effects = bench::info_text(s, "effects");
  std::string eff_word;
  for (char c : effects) eff_word += c == ' ' ? '+' : c;
  if (!final_file.empty()) SPHDEM_CHECK(s, sphdem_write(s, final_file.c_str()));
  sphdem_destroy(&s);
  const long long rss = bench::peak_rss_kib();
  const double psteps = static_cast<double>(nf) * steps / sec;
  bench::Result()
      .add("code", "sphdem")
      .add("mode", mode)
      .add("dx", dx)
      .add("fluid", nf)
      .add("walls", nw)
      .add("threads", static_cast<long long>(threads))
      .add("steps", static_cast<long long>(steps))
      .add("seconds", sec)
      .add("init_seconds", init_s)
      .add("psteps", psteps)
      .add("neigh", nb)
      .add("pairs", nb * psteps)
      .add("dt_mean", (t_sim1 - t_sim0) / steps)
      .add("peak_kib", rss)
      .add("kib_per_particle", static_cast<double>(rss) / static_cast<double>(nf))
      .add("lost", lost)
      .add("neighbour_builds", builds)
      .add("effects", eff_word)
      .add("stages", bench::stage_shares(p0, p1, sec))
      .print();
  return 0;
}
