// bench_coupled: a coupled SPH-DEM step with no peer, for tests/benchmarks/run_suite.py. Loads a
// seeded case directory (the suite seeds a scratch copy of cases/constantPorosityBlock at
// eps = 0.8, h/d = 2 with sphdemSeed) through sphdem_create_from_case, so the physics is the
// case's own (effects fluid viscosity artificialViscosity gravity walls damping grains coupling
// drag twoWay, adaptive dt), and runs `steps` steps after `warmup` steps.
//
// release=0 (default) sets constant/grainProperties/releaseTime to 0, so that the measured steps
// move the block (the case holds the grains until 2 ms while the fluid relaxes, which would
// measure the held phase); release=case keeps the case's value.
//
// Usage: bench_coupled case=DIR steps=40 warmup=3 threads=1 [release=0|case]
// Prints one "RESULT key=value ..." line: particle-steps/s counting fluid + grains (walls
// excluded), fluid neighbour evaluations/s (meanNeighbours x fluid x steps / s), each stage's share
// of the measured wall time, VmHWM.
#include <cmath>
#include <cstdio>

#include "bench_common.hpp"

int main(int argc, char** argv) {
  bench::Args a(argc, argv);
  const std::string dir = a.str("case", "");
  const int steps = static_cast<int>(a.integer("steps", 40));
  const int warmup = static_cast<int>(a.integer("warmup", 3));
  const int threads = static_cast<int>(a.integer("threads", 1));
  const std::string release = a.str("release", "0");
  a.check_unused();
  if (dir.empty()) {
    std::fprintf(stderr, "usage: bench_coupled case=DIR [steps=40 warmup=3 threads=1 release=0|case]\n");
    return 1;
  }
  sphdem_solver* s = nullptr;
  if (sphdem_create_from_case(&s, dir.c_str()) != SPHDEM_OK) {
    std::fprintf(stderr, "bench_coupled: %s\n", sphdem_last_error(nullptr));
    return 1;
  }
  SPHDEM_CHECK(s, sphdem_param_set_int(s, "system/sphSchemes/parallel/threads", threads));
  if (release != "case") SPHDEM_CHECK(s, sphdem_param_set_real(s, "constant/grainProperties/releaseTime", std::atof(release.c_str())));
  int64_t nf = 0, ng = 0, nw = 0;
  SPHDEM_CHECK(s, sphdem_particles_count(s, SPHDEM_PHASE_FLUID, &nf));
  SPHDEM_CHECK(s, sphdem_particles_count(s, SPHDEM_PHASE_GRAIN, &ng));
  SPHDEM_CHECK(s, sphdem_particles_count(s, SPHDEM_PHASE_WALL, &nw));
  std::printf("# bench_coupled: %s: %lld fluid, %lld grains, %lld walls, %d thread(s)\n", dir.c_str(), (long long)nf,
              (long long)ng, (long long)nw, threads);
  std::fflush(stdout);
  SPHDEM_CHECK(s, sphdem_initialize(s));
  const bench::Measured ms = bench::measure_steps(s, warmup, steps);
  const double sec = ms.seconds, t_sim0 = ms.t_sim0, t_sim1 = ms.t_sim1, nb_sum = ms.mean_neighbours * steps;
  const auto& p0 = ms.p0;
  const auto& p1 = ms.p1;
  const std::string lim = bench::info_text(s, "dtLimiter");
  const double builds = scenes::info(s, "neighbourBuilds") - ms.builds0;
  const std::string effects = bench::info_text(s, "effects");
  std::string eff_word;
  for (char c : effects) eff_word += c == ' ' ? '+' : c;
  sphdem_destroy(&s);
  const long long rss = bench::peak_rss_kib();
  const double nb = nb_sum / steps;
  const double psteps = static_cast<double>(nf + ng) * steps / sec;
  bench::Result()
      .add("code", "sphdem")
      .add("fluid", static_cast<long long>(nf))
      .add("grains", static_cast<long long>(ng))
      .add("walls", static_cast<long long>(nw))
      .add("threads", static_cast<long long>(threads))
      .add("steps", static_cast<long long>(steps))
      .add("seconds", sec)
      .add("psteps", psteps)
      .add("neigh", nb)
      .add("pairs", nb * static_cast<double>(nf) * steps / sec)
      .add("dt_mean", (t_sim1 - t_sim0) / steps)
      .add("dt_limiter", lim.empty() ? std::string("-") : lim)
      .add("fluid_builds", static_cast<long long>(builds))
      .add("peak_kib", rss)
      .add("kib_per_particle", static_cast<double>(rss) / static_cast<double>(nf + ng))
      .add("effects", eff_word)
      .add("stages", bench::stage_shares(p0, p1, sec))
      .print();
  return 0;
}
