// c214: the contact models beyond the linear spring-dashpot, each against a closed form.
//  - Hertz: an elastic normal impact on a plane lasts t_c = 2.9432 delta_max / v0 with the largest
//    overlap delta_max = (15 m v0^2 / (16 E* sqrt(R)))^(2/5), and rebounds with the impact speed.
//  - Tangential friction with history: a sphere launched sliding without spin on a plane slides
//    until t* = 2 v0 / (7 mu g) and then rolls at v* = 5/7 v0 (omega R = v), whatever mu.
//  - Rolling resistance (constant torque mu_r R |f_n|): a rolling sphere decelerates at
//    (5/7) mu_r g.
//  - Friction and rolling resistance between grains conserve linear and angular momentum (the
//    contact point is the middle of the overlap, torques are couples).
//  - DEM sub-stepping: a linear spring-dashpot impact sub-stepped 20 times per step keeps the
//    closed-form restitution e with 20 times fewer outer steps.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <string>

#include "cmocka_cxx.hpp"
#include "sphdem/solver.hpp"

using namespace sphdem;

namespace {
const double kD = 1e-3, kRho = 2500.0;
const double kM = kRho * M_PI * kD * kD * kD / 6.0;

void grain_box(Solver& s, bool gravity) {
  auto& p = s.params();
  p.set_vector("constant/domain/min", Vec3(-0.05, -0.05, 0));
  p.set_vector("constant/domain/max", Vec3(0.05, 0.05, 0.05));
  p.set_vector("constant/g/value", gravity ? Vec3(0, 0, -9.81) : Vec3(0, 0, 0));
  p.set_vector("constant/physicsProperties/contacts/planes/floor/point", Vec3(0, 0, 0));
  p.set_vector("constant/physicsProperties/contacts/planes/floor/normal", Vec3(0, 0, 1));
}

void add_one(Solver& s, const Vec3& x, const Vec3& v) {
  const double d = kD, r = kRho;
  s.add_grains(1, x.data(), v.data(), &d, &r);
}
}  // namespace

static void test_hertz_elastic_impact(void**) {
  Solver s;
  grain_box(s, false);
  auto& p = s.params();
  p.set_words("constant/physicsProperties/effects", {"grains", "contacts"});
  p.set_word("constant/physicsProperties/contacts/model", "hertz");
  const double E = 1e7, nu = 0.3, v0 = 0.5;
  p.set_real("constant/physicsProperties/contacts/youngModulus", E);
  p.set_real("constant/physicsProperties/contacts/poissonRatio", nu);
  p.set_real("constant/physicsProperties/contacts/restitution", 1.0);
  add_one(s, Vec3(0, 0, 0.5 * kD + 1e-6), Vec3(0, 0, -v0));
  s.initialize();
  const double Es = E / (2 * (1 - nu * nu)), R = 0.5 * kD;
  const double dmax_th = std::pow(15 * kM * v0 * v0 / (16 * Es * std::sqrt(R)), 0.4);
  const double tc_th = 2.9432 * dmax_th / v0;
  double t_in = -1, t_out = -1, dmax = 0;
  long long steps = 0;
  while (s.time() < 0.1 && t_out < 0) {
    const double z0 = s.grains().x[0][2], t0 = s.time();
    s.step_once();
    ++steps;
    const double z = s.grains().x[0][2];
    dmax = std::max(dmax, 0.5 * kD - z);
    // contact start and end, interpolated linearly inside the step
    if (t_in < 0 && z < 0.5 * kD) t_in = t0 + (s.time() - t0) * (z0 - 0.5 * kD) / (z0 - z);
    if (t_in >= 0 && z0 < 0.5 * kD && z >= 0.5 * kD) t_out = t0 + (s.time() - t0) * (0.5 * kD - z0) / (z - z0);
  }
  const double tc = t_out - t_in, vout = s.grains().v[0][2];
  std::printf("Hertz impact at %.2f m/s: contact time %.5e s (theory %.5e, %+.3f %%), max overlap %.5e m "
              "(theory %.5e, %+.3f %%), rebound %.5f m/s, %lld steps\n",
              v0, tc, tc_th, 100 * (tc / tc_th - 1), dmax, dmax_th, 100 * (dmax / dmax_th - 1), vout, steps);
  assert_true(t_out > 0);
  assert_true(std::abs(tc / tc_th - 1) < 0.01);
  assert_true(std::abs(dmax / dmax_th - 1) < 0.01);
  assert_true(std::abs(vout / v0 - 1) < 0.005);  // elastic
}

static void test_sliding_to_rolling(void**) {
  for (double mu : {0.2, 0.5}) {
    Solver s;
    grain_box(s, true);
    auto& p = s.params();
    p.set_words("constant/physicsProperties/effects", {"grains", "contacts", "friction", "gravity"});
    const double k = 10.0, g = 9.81, v0 = 0.1;
    p.set_real("constant/physicsProperties/contacts/stiffness", k);
    p.set_real("constant/physicsProperties/contacts/restitution", 0.3);
    p.set_real("constant/physicsProperties/contacts/friction/coefficient", mu);
    // resting on the floor at the static overlap m g / k
    add_one(s, Vec3(0, 0, 0.5 * kD - kM * g / k), Vec3(v0, 0, 0));
    s.initialize();
    const double t_star = 2 * v0 / (7 * mu * g), v_star = 5.0 / 7.0 * v0;
    double t_roll = -1, st = 0, sv = 0, stt = 0, stv = 0;
    int n = 0;
    while (s.time() < 3 * t_star) {
      s.step_once();
      const auto& gr = s.grains();
      if (s.time() > 0.1 * t_star && s.time() < 0.8 * t_star) {  // sliding: dv/dt = -mu g
        const double t = s.time(), vv = gr.v[0][0];
        st += t; sv += vv; stt += t * t; stv += t * vv;
        ++n;
      }
      const double slip = gr.v[0][0] - gr.w[0][1] * gr.x[0][2];  // contact-point speed
      if (t_roll < 0 && std::abs(slip) < 1e-3 * v0) t_roll = s.time();
    }
    const auto& gr = s.grains();
    const double v = gr.v[0][0], wR = gr.w[0][1] * 0.5 * kD;
    const double decel = -(n * stv - st * sv) / (n * stt - st * st);
    std::printf("mu = %.1f: sliding deceleration %.5f m/s^2 (theory mu g = %.5f, %+.3f %%), rolling from t = %.5f s "
                "(theory %.5f s, %+.2f %%), v = %.6f m/s (theory 5/7 v0 = %.6f, %+.3f %%), omega R = %.6f m/s\n",
                mu, decel, mu * g, 100 * (decel / (mu * g) - 1), t_roll, t_star, 100 * (t_roll / t_star - 1), v, v_star,
                100 * (v / v_star - 1), wR);
    assert_true(std::abs(decel / (mu * g) - 1) < 0.01);
    assert_true(t_roll > 0);
    assert_true(std::abs(t_roll / t_star - 1) < 0.05);
    assert_true(std::abs(v / v_star - 1) < 0.005);
    assert_true(std::abs(wR / v - 1) < 0.005);
  }
}

static void test_rolling_resistance(void**) {
  Solver s;
  grain_box(s, true);
  auto& p = s.params();
  p.set_words("constant/physicsProperties/effects", {"grains", "contacts", "friction", "rollingResistance", "gravity"});
  const double k = 10.0, g = 9.81, v0 = 0.1, mu_r = 0.05;
  p.set_real("constant/physicsProperties/contacts/stiffness", k);
  p.set_real("constant/physicsProperties/contacts/restitution", 0.3);
  p.set_real("constant/physicsProperties/contacts/friction/coefficient", 0.5);
  p.set_real("constant/physicsProperties/contacts/rollingResistance/coefficient", mu_r);
  add_one(s, Vec3(0, 0, 0.5 * kD - kM * g / k), Vec3(v0, 0, 0));
  s.initialize();
  s.grains_mut().w[0] = Vec3(0, v0 / (0.5 * kD), 0);  // rolling from the start
  const double a_th = 5.0 / 7.0 * mu_r * g;
  // the speed over the middle of the deceleration, by a least-squares line
  double st = 0, sv = 0, stt = 0, stv = 0;
  int n = 0;
  while (s.time() < 0.2) {
    s.step_once();
    if (s.time() > 0.02 && s.time() < 0.18) {
      const double t = s.time(), v = s.grains().v[0][0];
      st += t; sv += v; stt += t * t; stv += t * v;
      ++n;
    }
  }
  const double slope = (n * stv - st * sv) / (n * stt - st * st);
  std::printf("rolling resistance mu_r = %.2f: deceleration %.5f m/s^2 (theory 5/7 mu_r g = %.5f, %+.3f %%), "
              "v(0.2 s) = %.5f m/s\n",
              mu_r, -slope, a_th, 100 * (-slope / a_th - 1), s.grains().v[0][0]);
  assert_true(std::abs(-slope / a_th - 1) < 0.01);
}

static void test_momentum_with_friction(void**) {
  Solver s;
  auto& p = s.params();
  p.set_vector("constant/domain/min", Vec3(-0.05, -0.05, -0.05));
  p.set_vector("constant/domain/max", Vec3(0.05, 0.05, 0.05));
  p.set_words("constant/physicsProperties/effects", {"grains", "contacts", "friction", "rollingResistance"});
  p.set_real("constant/physicsProperties/contacts/stiffness", 50.0);
  p.set_real("constant/physicsProperties/contacts/restitution", 0.5);
  p.set_real("constant/physicsProperties/contacts/friction/coefficient", 0.4);
  p.set_real("constant/physicsProperties/contacts/rollingResistance/coefficient", 0.1);
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  std::vector<double> x, v, d, r;
  for (int j = 0; j < 40; ++j) {
    // a jittered lattice of 1.3 mm spacing (no overlap at the start), converging
    const Vec3 xj(1.3e-3 * (j % 4 - 1.5) + 5e-5 * U(rng), 1.3e-3 * ((j / 4) % 4 - 1.5) + 5e-5 * U(rng),
                  1.3e-3 * (j / 16 - 1.0) + 5e-5 * U(rng));
    x.insert(x.end(), {xj[0], xj[1], xj[2]});
    const Vec3 vj = -40.0 * xj + Vec3(0.01 * U(rng), 0.01 * U(rng), 0.01 * U(rng));
    v.insert(v.end(), {vj[0], vj[1], vj[2]});
    d.push_back(kD * (0.8 + 0.4 * (0.5 + 0.5 * U(rng))));
    r.push_back(kRho);
  }
  s.add_grains(40, x.data(), v.data(), d.data(), r.data());
  s.initialize();
  for (std::size_t j = 0; j < 40; ++j) s.grains_mut().w[j] = Vec3(300 * U(rng), 300 * U(rng), 300 * U(rng));
  auto totals = [&](Vec3& P, Vec3& L, double& scaleP, double& scaleL) {
    const auto& g = s.grains();
    P.setZero();
    L.setZero();
    scaleP = scaleL = 0;
    for (std::size_t j = 0; j < g.size(); ++j) {
      const Vec3 lj = g.x[j].cross(g.m[j] * g.v[j]), sj = 0.1 * g.m[j] * g.d[j] * g.d[j] * g.w[j];
      P += g.m[j] * g.v[j];
      L += lj + sj;
      scaleP += g.m[j] * g.v[j].norm();
      scaleL += lj.norm() + sj.norm();
    }
  };
  Vec3 P0, L0, P1, L1;
  double sp, sl, sp1, sl1;
  totals(P0, L0, sp, sl);
  const double e0 = s.kinetic_energy(Phase::Grain);
  long long contacts_seen = 0;
  for (int k = 0; k < 4000; ++k) {
    s.step_once();
    for (const auto& h : s.grains().hist) contacts_seen += static_cast<long long>(h.size());
  }
  totals(P1, L1, sp1, sl1);
  const double e1 = s.kinetic_energy(Phase::Grain);
  std::printf("40 grains, friction + rolling resistance, %lld contact-steps: |dP|/sum m|v| = %.2e, "
              "|dL|/sum |l| = %.2e, translational KE %.3e -> %.3e J\n",
              contacts_seen, (P1 - P0).norm() / sp, (L1 - L0).norm() / sl, e0, e1);
  assert_true(e1 < e0);  // contacts dissipate
  assert_true(contacts_seen > 1000);
  assert_true((P1 - P0).norm() < 1e-12 * sp);
  assert_true((L1 - L0).norm() < 1e-11 * sl);
}

static void test_substeps_restitution(void**) {
  const double e = 0.5, k = 10.0, v0 = 0.2;
  double e_meas[2];
  long long steps[2];
  for (int run = 0; run < 2; ++run) {
    Solver s;
    grain_box(s, false);
    auto& p = s.params();
    p.set_words("constant/physicsProperties/effects", {"grains", "contacts"});
    p.set_real("constant/physicsProperties/contacts/stiffness", k);
    p.set_real("constant/physicsProperties/contacts/restitution", e);
    if (run == 1) p.set_integer("system/sphSchemes/timeStep/demSubSteps", 20);
    add_one(s, Vec3(0, 0, 0.5 * kD + 1e-4), Vec3(0, 0, -v0));
    s.initialize();
    steps[run] = 0;
    while (s.time() < 0.01) {
      s.step_once();
      ++steps[run];
    }
    e_meas[run] = s.grains().v[0][2] / v0;
  }
  std::printf("normal impact, e = %.2f: measured %.5f (%lld steps), with 20 DEM sub-steps %.5f (%lld steps)\n", e,
              e_meas[0], steps[0], e_meas[1], steps[1]);
  assert_true(std::abs(e_meas[0] / e - 1) < 0.01);
  assert_true(std::abs(e_meas[1] / e - 1) < 0.01);
  assert_true(steps[1] * 10 < steps[0]);
}

// A pile of grains with friction and rolling resistance in a box periodic in x and y: the
// dictionary settings, and the grains (5 x 5 per layer, jittered by up to 0.05 d) added to s.
static void friction_pile_setup(Solver& s) {
  grain_box(s, true);
  auto& p = s.params();
  p.set_words("constant/domain/periodic", {"x", "y"});
  p.set_vector("constant/domain/min", Vec3(0, 0, 0));
  p.set_vector("constant/domain/max", Vec3(6e-3, 6e-3, 0.05));
  p.set_words("constant/physicsProperties/effects", {"grains", "contacts", "friction", "rollingResistance", "gravity"});
  p.set_real("constant/physicsProperties/contacts/stiffness", 20.0);
  p.set_real("constant/physicsProperties/contacts/restitution", 0.4);
  p.set_real("constant/physicsProperties/contacts/friction/coefficient", 0.5);
  p.set_real("constant/physicsProperties/contacts/rollingResistance/coefficient", 0.02);
  // re-sorted whenever 2 % of the grains are out of the cells' order (a pile this small keeps its
  // neighbours near in memory, which by default leaves it unsorted): the guard's cases include a
  // failing step that re-sorts
  p.set_real("system/sphSchemes/parallel/grainSortSpread", 0.0);
}
static std::size_t add_friction_pile(Solver& s, unsigned seed, int layers) {
  std::vector<double> x, dd, rr;
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> U(-0.05, 0.05);
  for (int k = 0; k < layers; ++k)
    for (int j = 0; j < 5; ++j)
      for (int i = 0; i < 5; ++i) {
        x.insert(x.end(), {(i + 0.5 + U(rng)) * 1.2e-3, (j + 0.5 + U(rng)) * 1.2e-3, (k + 0.6) * 1.1e-3});
        dd.push_back(kD);
        rr.push_back(kRho);
      }
  s.add_grains(dd.size(), x.data(), nullptr, dd.data(), rr.data());
  return dd.size();
}

// A pile with friction and rolling resistance continued from a checkpoint (springs and spins in
// the file) matches the uninterrupted run bitwise.
static void test_restart_with_friction(void**) {
  Solver a;
  friction_pile_setup(a);
  const std::size_t n = add_friction_pile(a, 5, 4);
  a.initialize();
  for (int k = 0; k < 3000; ++k) a.step_once();
  const std::string file = "c214_restart.h5";
  a.write(file);
  const auto a_hist_at_write = a.grains().hist;
  for (int k = 0; k < 2000; ++k) a.step_once();
  Solver b;
  friction_pile_setup(b);
  b.read(file);
  {
    // the file keeps every grain-grain spring from both sides (the format of every version): the
    // grain that evaluates the pair has it, its partner the negative copy
    std::size_t held = 0, pairs = 0, read = 0;
    for (const auto& h : a_hist_at_write) {
      held += h.size();
      for (const auto& c : h) pairs += c.partner >= 0;
    }
    for (const auto& h : b.grains().hist) read += h.size();
    assert_true(pairs > 0);
    assert_int_equal(read, held + pairs);
  }
  b.initialize();
  for (int k = 0; k < 2000; ++k) b.step_once();
  std::remove(file.c_str());
  std::remove("c214_restart.xdmf");  // written beside the checkpoint
  std::size_t springs = 0;
  for (const auto& h : a.grains().hist) springs += h.size();
  const auto& ga = a.grains();
  const auto& gb = b.grains();
  assert_int_equal(ga.size(), gb.size());
  for (std::size_t j = 0; j < ga.size(); ++j) {
    assert_true(ga.id[j] == gb.id[j]);
    assert_true(ga.x[j] == gb.x[j]);
    assert_true(ga.w[j] == gb.w[j]);
  }
  std::printf("pile of %zu grains with %zu tangential springs: restart bitwise equal after 2000 more steps\n", n, springs);
  assert_true(springs > n);  // a pile: several contacts per grain
}

// The blow-up guard restores the last good state, the grains' tangential springs included: a host
// force of 1e308 N, whose acceleration overflows, makes a step of a pile with friction and rolling
// resistance fail. The springs live in the contact list's entries and the backup copies those
// arrays; three failing steps: one that keeps the list as it is, one that re-sorts the grains
// (the list's entries follow them) and one that rebuilds the list (a grain moved by the host by
// more than the skin), so that each way the backup's springs come back is checked. Two more throw
// a grain out with a host velocity of 1e308 m/s: along the periodic x, where the step fails before
// its contact pass (its position, 1e303 m, cannot be wrapped into the box: the backup then holds
// the grains' arrays and springs that the step took over, and the list's own arrays nothing yet),
// and along z, out of the domain, where the packing copes (its grid stops a box length beyond the
// domain) and the guard names the grain at the end of the step (the library before these checks
// hung in the first case and threw std::length_error from the grid in the second). The forces of
// the last good state (the acceleration, contact force, torque and angular acceleration, which the
// step's kick and force evaluation swap out of the grains' arrays) come back with it.
static void guard_case(int presteps, bool move_grain, int overflow_axis = -1) {
  const bool overflow_velocity = overflow_axis >= 0;
  Solver a;
  friction_pile_setup(a);
  const std::size_t n = add_friction_pile(a, 7, 3);
  a.initialize();
  for (int k = 0; k < presteps; ++k) a.step_once();
  if (move_grain) {
    std::vector<double> x(3 * n);
    for (std::size_t j = 0; j < n; ++j)
      for (int c = 0; c < 3; ++c) x[3 * j + c] = a.grains().x[j][c];
    std::size_t top = 0;  // the highest grain: moved up by a diameter, it leaves its contacts
    for (std::size_t j = 0; j < n; ++j)
      if (x[3 * j + 2] > x[3 * top + 2]) top = j;
    x[3 * top + 2] += 0.01;
    a.field_set(Phase::Grain, "position", x.data());
  }
  const GrainSet before = a.grains();
  const double t_good = a.time();
  std::size_t springs = 0;
  for (const auto& h : before.hist) springs += h.size();
  assert_true(springs > n);
  if (overflow_velocity) {
    std::vector<double> v(3 * n);
    for (std::size_t j = 0; j < n; ++j)
      for (int c = 0; c < 3; ++c) v[3 * j + c] = before.v[j][c];
    v[3 * (n / 2) + overflow_axis] = 1e308;
    a.field_set(Phase::Grain, "velocity", v.data());
  } else {
    std::vector<double> fext(3 * n, 0.0);
    fext[3 * (n / 2) + 2] = 1e308;  // finite (the host may not set a non-finite force); f/m overflows
    a.field_set(Phase::Grain, "externalForce", fext.data());
  }
  const GrainSet set = a.grains();  // (what the host set: the velocity restored is this one)
  bool failed = false;
  std::string why;
  const long long resorts = a.grain_resorts();
  try {
    a.step_once();
  } catch (const NumericError& e) {
    failed = true;
    why = e.what();
  }
  assert_true(failed);
  // (the re-sort's case: the failing step did permute the grains and their list)
  const bool resorted = a.grain_resorts() > resorts;
  if (presteps % 20 == 19 && !overflow_velocity) assert_true(resorted);
  if (overflow_velocity) {
    std::printf("  the guard: %s\n", why.c_str());
    // (field_set takes the grains in the order of their ids: the grain thrown is the one with the
    // (n/2)-th smallest id, whatever its place in the solver's arrays after the re-sorts)
    std::vector<Index> ids(set.id.begin(), set.id.end());
    std::nth_element(ids.begin(), ids.begin() + static_cast<std::ptrdiff_t>(n / 2), ids.end());
    const std::string id = "grain id " + std::to_string(ids[n / 2]) + " ";
    assert_true(why.find(id) != std::string::npos);
    assert_true(why.find(overflow_axis == 0 ? "too far beyond the periodic box" : "left the domain") != std::string::npos);
  }
  const GrainSet& g = a.grains();
  assert_true(a.time() == t_good);
  assert_int_equal(g.size(), n);
  for (std::size_t j = 0; j < n; ++j) {
    assert_true(g.id[j] == before.id[j]);
    assert_true(g.x[j] == before.x[j]);
    assert_true(g.v[j] == set.v[j]);
    assert_true(g.w[j] == before.w[j]);
    assert_true(g.a[j] == before.a[j]);
    assert_true(g.f_contact[j] == before.f_contact[j]);
    assert_true(g.torque[j] == before.torque[j]);
    assert_true(g.alpha[j] == before.alpha[j]);
    assert_int_equal(g.hist[j].size(), before.hist[j].size());
    for (std::size_t q = 0; q < g.hist[j].size(); ++q) {
      assert_true(g.hist[j][q].partner == before.hist[j][q].partner);
      assert_true(g.hist[j][q].xi == before.hist[j][q].xi);
    }
  }
  std::printf("guard (%s): pile of %zu grains with %zu springs restored bitwise after a host %s that overflows\n",
              move_grain ? "the failing step rebuilds the list" : (resorted ? "the failing step re-sorts" : "the list kept"),
              n, springs,
              overflow_axis == 0 ? "velocity along the periodic x (the step fails before its contact pass)"
                                 : (overflow_axis == 2 ? "velocity out of the domain" : "force"));
}

static void test_guard_restores_springs(void**) {
  guard_case(2000, false);  // the failing step keeps the list
  guard_case(2019, false);  // the failing step is step 2020: a re-sort (every 20 steps) moves the entries
  guard_case(2000, true);   // the failing step rebuilds the list
  guard_case(2019, false, 0);  // the grain thrown along x cannot be wrapped (a re-sort step)
  guard_case(2000, false, 2);  // the grain thrown out of the domain along z
}

int main() {
  const CMUnitTest tests[] = {
      cmocka_unit_test(test_hertz_elastic_impact), cmocka_unit_test(test_sliding_to_rolling),
      cmocka_unit_test(test_rolling_resistance),   cmocka_unit_test(test_momentum_with_friction),
      cmocka_unit_test(test_substeps_restitution), cmocka_unit_test(test_restart_with_friction),
      cmocka_unit_test(test_guard_restores_springs),
  };
  return cmocka_run_group_tests(tests, nullptr, nullptr);
}
