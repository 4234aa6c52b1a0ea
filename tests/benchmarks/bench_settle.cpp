// bench_settle: grain settling of the peer input in.dem_lammps (LAMMPS GRANULAR, also
// in.dem_liggghts), one configuration per process, for tests/benchmarks/run_suite.py.
//
// nx x ny x nz grains, d = 0.01 m, rho = 2500 kg/m^3, on a simple cubic lattice of spacing
// a = 1.1 d with sites at (i + 1/2) a, each moved by a uniform random displacement in
// [-0.05 d, 0.05 d] per axis (as 'displace_atoms random 0.0005 0.0005 0.0005'; our own generator,
// so not the same numbers); box x [0, nx a], y [0, ny a] periodic, z up to (nz + 4) a; a floor
// plane at z = 0 with the same contact law and friction; gravity -9.81 z; fixed dt = 1e-4 s.
// Effects (grains contacts friction gravity): linear spring-dashpot kn = 2000 N/m, Coulomb friction
// 0.5 with a tangential spring kt = 2/7 kn (stiffnessRatio). Damping: LAMMPS gran/hooke/history
// applies m_eff gamma_n v_n with m_eff = m/2 for two equal grains, gamma_n = 754 1/s; sphdem's
// dashpot is a constant beta [kg/s]: beta = (m/2) 754 reproduces the grain-grain normal damping
// exactly. Differences that remain: against the floor LAMMPS uses m_eff = m (twice the damping
// coefficient), sphdem the same beta; sphdem's tangential dashpot is sqrt(2/7) beta = 0.53 beta,
// LAMMPS's m_eff gamma_t = 0.5 beta.
//
// Phases: settle `nsettle` steps, then measure `nrun` steps on the settled bed. save=FILE writes
// the settled state (sphdem_write) and stops; load=FILE starts from such a state (bit for bit,
// contact history included) and runs only the measured phase, so that the settle phase is paid
// once for the 1- and 2-thread measurements.
//
// The measured phase starts after `warmup` further steps (default 20, the same after a settle and
// after a load).
// Usage: bench_settle nx=25 ny=25 nz=16 nsettle=3000 nrun=2000 warmup=20 threads=1 [skin=S] [sortspread=F] [restitution=E] [shares=equal] [backup=0] [save=F | load=F] [final=F]
// (backup=0: without the blow-up guard's per-step copy of the state, system/sphSchemes/guard/backup)
// (skin: the contact list's skin as a fraction of d; LAMMPS's input has 0.2, the solver's default is 0.1;
// restitution: the dashpot of each pair from a restitution coefficient, as a DEM input usually gives
// it, instead of the constant that matches LAMMPS: not the peer's workload)
// Prints one "RESULT key=value ..." line: grain-steps/s of each phase; the contacts at the end of
// the measured phase counted from the positions (grain pairs with r < d, counted from both
// grains, plus floor contacts; sphdem's half list evaluates each pair once); VmHWM.
#include <cmath>
#include <cstdio>
#include <random>

#include "bench_common.hpp"

namespace {
constexpr double kD = 0.01, kRho = 2500.0;

// Contacts from the positions: directed grain-grain contacts (both sides) and floor contacts.
void count_contacts(const std::vector<double>& x, double Lx, double Ly, long long* pair_dir, long long* floor) {
  const std::size_t n = x.size() / 3;
  const int cx = std::max(1, static_cast<int>(Lx / kD)), cy = std::max(1, static_cast<int>(Ly / kD));
  double zmax = 0;
  for (std::size_t i = 0; i < n; ++i) zmax = std::max(zmax, x[3 * i + 2]);
  const int cz = std::max(1, static_cast<int>(zmax / kD) + 2);
  const double sx = Lx / cx, sy = Ly / cy;
  std::vector<std::vector<std::int32_t>> cell(static_cast<std::size_t>(cx) * cy * cz);
  auto cid = [&](int i, int j, int k) { return (static_cast<std::size_t>(k) * cy + j) * cx + i; };
  auto ci = [&](double v, double s, int c) { return std::min(c - 1, std::max(0, static_cast<int>(std::floor(v / s)))); };
  for (std::size_t p = 0; p < n; ++p)
    cell[cid(ci(x[3 * p], sx, cx), ci(x[3 * p + 1], sy, cy), ci(x[3 * p + 2], kD, cz))].push_back(static_cast<std::int32_t>(p));
  long long c = 0, f = 0;
  for (std::size_t p = 0; p < n; ++p) {
    if (x[3 * p + 2] < 0.5 * kD) ++f;
    const int i = ci(x[3 * p], sx, cx), j = ci(x[3 * p + 1], sy, cy), k = ci(x[3 * p + 2], kD, cz);
    for (int dk = -1; dk <= 1; ++dk) {
      const int kk = k + dk;
      if (kk < 0 || kk >= cz) continue;
      for (int dj = -1; dj <= 1; ++dj)
        for (int di = -1; di <= 1; ++di) {
          const int ii = (i + di + cx) % cx, jj = (j + dj + cy) % cy;
          for (std::int32_t q : cell[cid(ii, jj, kk)]) {
            if (q == static_cast<std::int32_t>(p)) continue;
            double ddx = x[3 * p] - x[3 * q], ddy = x[3 * p + 1] - x[3 * q + 1], ddz = x[3 * p + 2] - x[3 * q + 2];
            ddx -= Lx * std::round(ddx / Lx);
            ddy -= Ly * std::round(ddy / Ly);
            if (ddx * ddx + ddy * ddy + ddz * ddz < kD * kD) ++c;
          }
        }
    }
  }
  *pair_dir = c;
  *floor = f;
}
}  // namespace

int main(int argc, char** argv) {
  bench::Args a(argc, argv);
  const int nx = static_cast<int>(a.integer("nx", 25)), ny = static_cast<int>(a.integer("ny", 25)),
            nz = static_cast<int>(a.integer("nz", 16));
  const int nsettle = static_cast<int>(a.integer("nsettle", 3000)), nrun = static_cast<int>(a.integer("nrun", 2000));
  const int threads = static_cast<int>(a.integer("threads", 1));
  const std::string save = a.str("save", ""), load = a.str("load", "");
  const std::string final_file = a.str("final", "");  // the state after the measured steps (comparisons)
  const int warmup = static_cast<int>(a.integer("warmup", 20));
  const double skin = a.real("skin", -1.0);  // contactSkin (fraction of d); default: the solver's
  const double spread = a.real("sortspread", -1.0);  // grainSortSpread; default: the solver's
  const double restitution = a.real("restitution", 0.0);  // > 0: the dashpot from e per pair instead
  const bool backup = a.integer("backup", 1) != 0;  // the guard's per-step copy of the state
  const std::string shares = a.str("shares", "measured");  // system/sphSchemes/parallel/threadShares
  a.check_unused();
  const double sp = 1.1 * kD, Lx = nx * sp, Ly = ny * sp, Lz = (nz + 4) * sp;
  const double m = kRho * M_PI / 6.0 * kD * kD * kD;
  const double beta = 0.5 * m * 754.0;  // LAMMPS m_eff gamma_n, m_eff = m/2

  sphdem_solver* s = nullptr;
  SPHDEM_CHECK(s, sphdem_create(&s));
  const double lo[3] = {0, 0, -kD}, hi[3] = {Lx, Ly, Lz};
  SPHDEM_CHECK(s, sphdem_param_set_vector(s, "constant/domain/min", lo));
  SPHDEM_CHECK(s, sphdem_param_set_vector(s, "constant/domain/max", hi));
  SPHDEM_CHECK(s, sphdem_param_set_word(s, "constant/domain/periodic", "(x y)"));
  SPHDEM_CHECK(s, sphdem_param_set_word(s, "constant/physicsProperties/effects", "(grains contacts friction gravity)"));
  SPHDEM_CHECK(s, sphdem_param_set_bool(s, "system/sphSchemes/guard/backup", backup ? 1 : 0));
  SPHDEM_CHECK(s, sphdem_param_set_word(s, "constant/physicsProperties/contacts/model", "linear"));
  SPHDEM_CHECK(s, sphdem_param_set_real(s, "constant/physicsProperties/contacts/stiffness", 2000.0));
  if (restitution > 0)
    SPHDEM_CHECK(s, sphdem_param_set_real(s, "constant/physicsProperties/contacts/restitution", restitution));
  else
    SPHDEM_CHECK(s, sphdem_param_set_real(s, "constant/physicsProperties/contacts/damping", beta));
  SPHDEM_CHECK(s, sphdem_param_set_real(s, "constant/physicsProperties/contacts/friction/coefficient", 0.5));
  SPHDEM_CHECK(s, sphdem_param_set_real(s, "constant/physicsProperties/contacts/friction/stiffnessRatio", 2.0 / 7.0));
  const double pp[3] = {0, 0, 0}, pn[3] = {0, 0, 1};
  SPHDEM_CHECK(s, sphdem_param_set_vector(s, "constant/physicsProperties/contacts/planes/floor/point", pp));
  SPHDEM_CHECK(s, sphdem_param_set_vector(s, "constant/physicsProperties/contacts/planes/floor/normal", pn));
  SPHDEM_CHECK(s, sphdem_param_set_real(s, "constant/grainProperties/rho", kRho));
  SPHDEM_CHECK(s, sphdem_param_set_real(s, "constant/grainProperties/diameter", kD));
  SPHDEM_CHECK(s, sphdem_param_set_bool(s, "system/controlDict/adjustTimeStep", 0));
  SPHDEM_CHECK(s, sphdem_param_set_real(s, "system/controlDict/deltaT", 1e-4));
  SPHDEM_CHECK(s, sphdem_param_set_int(s, "system/sphSchemes/parallel/threads", threads));
  SPHDEM_CHECK(s, sphdem_param_set_word(s, "system/sphSchemes/parallel/threadShares", shares.c_str()));
  if (skin >= 0) SPHDEM_CHECK(s, sphdem_param_set_real(s, "system/sphSchemes/parallel/contactSkin", skin));
  if (spread >= 0) SPHDEM_CHECK(s, sphdem_param_set_real(s, "system/sphSchemes/parallel/grainSortSpread", spread));
  if (!load.empty()) {
    SPHDEM_CHECK(s, sphdem_particles_read(s, load.c_str()));
  } else {
    std::mt19937_64 rng(15485863);
    std::uniform_real_distribution<double> jit(-0.05 * kD, 0.05 * kD);
    std::vector<double> x;
    x.reserve(3 * static_cast<std::size_t>(nx) * ny * nz);
    for (int k = 0; k < nz; ++k)
      for (int j = 0; j < ny; ++j)
        for (int i = 0; i < nx; ++i) {
          const double px = (i + 0.5) * sp + jit(rng), py = (j + 0.5) * sp + jit(rng), pz = (k + 0.5) * sp + jit(rng);
          x.insert(x.end(), {px, py, pz});
        }
    SPHDEM_CHECK(s, sphdem_grains_add(s, static_cast<int64_t>(x.size() / 3), x.data(), nullptr, nullptr, nullptr, nullptr));
  }
  int64_t ng = 0;
  SPHDEM_CHECK(s, sphdem_particles_count(s, SPHDEM_PHASE_GRAIN, &ng));
  std::printf("# bench_settle: %lld grains, %d thread(s), settle %d steps%s, measure %d steps\n", (long long)ng, threads,
              load.empty() ? nsettle : 0, load.empty() ? "" : " (loaded)", save.empty() ? nrun : 0);
  std::fflush(stdout);
  SPHDEM_CHECK(s, sphdem_initialize(s));
  double settle_s = 0;
  if (load.empty()) {
    const auto t0 = std::chrono::steady_clock::now();
    for (int i = 0; i < nsettle; ++i) SPHDEM_CHECK(s, sphdem_step_once(s, 0, nullptr));
    settle_s = bench::seconds_since(t0);
  }
  const double ke_settled = scenes::info(s, "kineticEnergy/grains");
  if (!save.empty()) {
    SPHDEM_CHECK(s, sphdem_write(s, save.c_str()));
    bench::Result()
        .add("code", "sphdem")
        .add("grains", static_cast<long long>(ng))
        .add("threads", static_cast<long long>(threads))
        .add("settle_steps", static_cast<long long>(nsettle))
        .add("settle_seconds", settle_s)
        .add("settle_psteps", settle_s > 0 ? ng * static_cast<double>(nsettle) / settle_s : 0.0)
        .add("ke_settled", ke_settled)
        .add("saved", save)
        .print();
    sphdem_destroy(&s);
    return 0;
  }
  for (int i = 0; i < warmup; ++i) SPHDEM_CHECK(s, sphdem_step_once(s, 0, nullptr));
  const double ke_start = scenes::info(s, "kineticEnergy/grains");
  const double builds0 = scenes::info(s, "contactListBuilds");
  const auto p0 = bench::profile_seconds(s);
  const auto t0 = std::chrono::steady_clock::now();
  for (int i = 0; i < nrun; ++i) SPHDEM_CHECK(s, sphdem_step_once(s, 0, nullptr));
  const double sec = bench::seconds_since(t0);
  const auto p1 = bench::profile_seconds(s);
  const double ke = scenes::info(s, "kineticEnergy/grains");
  const double lost = scenes::info(s, "lost/grains");
  const double builds = scenes::info(s, "contactListBuilds");
  const std::vector<double> x = scenes::field(s, SPHDEM_PHASE_GRAIN, "position");
  if (!final_file.empty()) SPHDEM_CHECK(s, sphdem_write(s, final_file.c_str()));
  sphdem_destroy(&s);
  const long long rss = bench::peak_rss_kib();
  long long cdir = 0, cfloor = 0;
  count_contacts(x, Lx, Ly, &cdir, &cfloor);
  const double psteps = static_cast<double>(ng) * nrun / sec;
  const double neigh = static_cast<double>(cdir + cfloor) / static_cast<double>(ng);
  bench::Result()
      .add("code", "sphdem")
      .add("grains", static_cast<long long>(ng))
      .add("threads", static_cast<long long>(threads))
      .add("settle_steps", static_cast<long long>(load.empty() ? nsettle : 0))
      .add("settle_seconds", settle_s)
      .add("steps", static_cast<long long>(nrun))
      .add("seconds", sec)
      .add("psteps", psteps)
      .add("neigh", neigh)
      .add("pairs", neigh * psteps)
      .add("ke_settled", ke_settled)
      .add("ke_start", ke_start)
      .add("ke_end", ke)
      .add("peak_kib", rss)
      .add("kib_per_particle", static_cast<double>(rss) / static_cast<double>(ng))
      .add("lost", lost)
      .add("list_builds", static_cast<long long>(builds - builds0))
      .add("stages", bench::stage_shares(p0, p1, sec))
      .print();
  return 0;
}
