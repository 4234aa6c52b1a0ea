// c216: the grains' contact list (a Verlet list with a skin, reused across steps) gives the same
// contact forces as a search of every pair at every step. Two solvers hold the same dense,
// polydisperse, periodic packing with friction; each step both receive the same positions (a random
// walk of up to 0.03 d per step, which forces list rebuilds, and a re-sort every 5 steps, which
// carries the list over to the new grain order) and velocities; one keeps its list (skin 0.3
// d_max), the other searches every step (skin 0). A layer of grains sits at 0.02 d from the
// periodic faces in x and in y, so that grains cross those faces back and forth between the
// rebuilds (the list is kept across a crossing). Their contact forces and torques must agree to
// the bit at every step, including across the rebuilds and the crossings and with the springs'
// history carried by each solver separately: the list's arithmetic is that of a new search. A
// second case moves one grain alone, which the list's reuse test lets go the whole skin; two more
// hold wall planes (a floor and a tilted roof; one grain falling onto the floor), which the contact
// pass tests only for the grains that lay within their radius and the skin of one at the build.
#include <algorithm>
#include <cmath>
#include <random>

#include "cmocka_cxx.hpp"
#include "sphdem/solver.hpp"

using namespace sphdem;

// H > 0: the box L x L x H, periodic in x and y only, with the wall planes of test_planes (a floor
// and a roof tilted along x); else the cube L, periodic on every axis.
// spread: parallel/grainSortSpread (0: the grains are re-sorted whenever 2 % are out of the cells'
// order, so that the re-sort every 5 steps carries the list over to a new order often).
static void setup(Solver& s, double skin, double L, const std::vector<double>& x, const std::vector<double>& dd,
                  double H = 0.0, double spread = 0.0) {
  auto& p = s.params();
  p.set_vector("constant/domain/min", Vec3(0, 0, 0));
  p.set_vector("constant/domain/max", Vec3(L, L, H > 0 ? H : L));
  if (H > 0) {
    p.set_words("constant/domain/periodic", {"x", "y"});
    p.set_vector("constant/physicsProperties/contacts/planes/floor/point", Vec3(0, 0, 0));
    p.set_vector("constant/physicsProperties/contacts/planes/floor/normal", Vec3(0, 0, 1));
    p.set_vector("constant/physicsProperties/contacts/planes/roof/point", Vec3(0, 0, 0.5 * H));
    p.set_vector("constant/physicsProperties/contacts/planes/roof/normal", Vec3(0.1, 0, -1));
  } else {
    p.set_words("constant/domain/periodic", {"x", "y", "z"});
  }
  p.set_words("constant/physicsProperties/effects", {"grains", "contacts", "friction"});
  p.set_real("constant/physicsProperties/contacts/stiffness", 50.0);
  p.set_real("constant/physicsProperties/contacts/restitution", 0.5);
  p.set_real("constant/physicsProperties/contacts/friction/coefficient", 0.5);
  p.set_real("system/sphSchemes/parallel/contactSkin", skin);
  p.set_integer("system/sphSchemes/parallel/sortInterval", 5);
  p.set_real("system/sphSchemes/parallel/grainSortSpread", spread);
  p.set_bool("system/controlDict/adjustTimeStep", false);
  p.set_real("system/controlDict/deltaT", 1e-5);
  std::vector<double> rr(dd.size(), 2500.0);
  s.add_grains(dd.size(), x.data(), nullptr, dd.data(), rr.data());
  s.initialize();
}

// Both solvers get the same positions and velocities and take one step.
static void step_both(Solver& a, Solver& b, const std::vector<double>& x, const std::vector<double>& v) {
  for (Solver* s : {&a, &b}) {
    s->field_set(Phase::Grain, "position", x.data());
    s->field_set(Phase::Grain, "velocity", v.data());
    s->step_once();
  }
}

// A step of the random walk: positions by up to 0.03 d, velocities anew up to 0.05 m/s.
static void random_walk(std::vector<double>& x, std::vector<double>& v, double d, std::mt19937& rng) {
  std::uniform_real_distribution<double> U(-1, 1);
  for (std::size_t q = 0; q < x.size(); ++q) {
    x[q] += 0.03 * d * U(rng);
    v[q] = 0.05 * U(rng);
  }
}

static void test_list_matches_search(void**) {
  const double d = 1e-3, L = 8 * d;
  std::mt19937 rng(4);
  std::uniform_real_distribution<double> D(0.9, 1.1);
  std::vector<double> x, dd;
  for (int k = 0; k < 8; ++k)
    for (int j = 0; j < 8; ++j)
      for (int i = 0; i < 8; ++i) {
        x.insert(x.end(), {(i + 0.02) * d, (j + 0.02) * d, (k + 0.5) * d});
        dd.push_back(D(rng) * d);
      }
  const std::size_t n = dd.size();
  Solver a, b;
  setup(a, 0.3, L, x, dd);
  setup(b, 0.0, L, x, dd);
  std::vector<double> v(3 * n);
  double fscale = 0, worst = 0;
  long long contacts = 0;
  for (int it = 0; it < 60; ++it) {
    random_walk(x, v, d, rng);
    step_both(a, b, x, v);
    std::vector<double> fa(3 * n), fb(3 * n), ta(3 * n), tb(3 * n);
    a.field_copy(Phase::Grain, "contactForce", fa.data());
    b.field_copy(Phase::Grain, "contactForce", fb.data());
    // the torques (no field for them): by grain id, as the fields are
    for (auto [s, t] : {std::pair<Solver*, std::vector<double>*>{&a, &ta}, {&b, &tb}}) {
      const auto& g = s->grains();
      Index id0 = g.id[0];
      for (std::size_t i = 0; i < g.size(); ++i) id0 = std::min(id0, g.id[i]);
      for (std::size_t i = 0; i < g.size(); ++i)
        for (int c = 0; c < 3; ++c) (*t)[3 * static_cast<std::size_t>(g.id[i] - id0) + c] = g.torque[i][c];
    }
    for (std::size_t q = 0; q < 3 * n; ++q) fscale = std::max(fscale, std::abs(fb[q]));
    for (std::size_t q = 0; q < 3 * n; ++q) {
      worst = std::max(worst, std::abs(fa[q] - fb[q]) / fscale);
      worst = std::max(worst, std::abs(ta[q] - tb[q]) / (fscale * d));
      contacts += fb[q] != 0.0 ? 1 : 0;
    }
  }
  std::printf("%zu grains, 60 steps: largest difference %.2e of the largest contact force (%.3e N); "
              "%lld non-zero force components; contact list built %lld times (skin 0.3), %lld (skin 0); "
              "kept across a periodic crossing in %lld steps\n",
              n, worst, fscale, contacts, a.contact_list_builds(), b.contact_list_builds(),
              a.contact_list_crossed_reuses());
  std::printf("  the grains re-sorted %lld times (the list carried over to the new order)\n", a.grain_resorts());
  assert_true(a.grain_resorts() >= 3);
  assert_true(contacts > 60 * static_cast<long long>(n));  // dense: most grains touch something every step
  // the list was reused between rebuilds, and rebuilt (random walk)
  assert_true(a.contact_list_builds() > 5 && a.contact_list_builds() < 30);
  assert_true(b.contact_list_builds() >= 60);
  assert_true(a.contact_list_crossed_reuses() > 10);  // the crossings did not force rebuilds
  assert_true(worst == 0.0);
}

// One grain moves, the others rest: the list is kept until that grain has moved by the whole skin
// (the two largest displacements less their common part, half its own each, together below the
// skin), not half of it, and
// still gives the forces of a search at every step as the grain closes on a neighbour that was out
// of the list's reach at the build and presses into it. A row of grains 1.5 d apart (gaps of 0.5 d,
// beyond r_i + r_j + skin = 1.3 d), the second grain moving 0.05 d per step towards the third for
// 14 steps (0.7 d: overlapping it by 0.2 d), then held there for 6 steps.
static void test_one_grain_moving(void**) {
  const double d = 1e-3, L = 12 * d, dx = 0.05 * d;
  std::vector<double> x, dd;
  for (int i = 0; i < 6; ++i) {
    x.insert(x.end(), {(1.0 + 1.5 * i) * d, 0.5 * L, 0.5 * L});
    dd.push_back(d);
  }
  const std::size_t n = dd.size();
  Solver a, b;
  setup(a, 0.3, L, x, dd);
  setup(b, 0.0, L, x, dd);
  const std::vector<double> v(3 * n, 0.0);
  double worst = 0, fmax = 0;
  for (int it = 0; it < 20; ++it) {
    if (it < 14) x[3] += dx;  // grain 1 (x along the row), towards grain 2
    step_both(a, b, x, v);
    std::vector<double> fa(3 * n), fb(3 * n);
    a.field_copy(Phase::Grain, "contactForce", fa.data());
    b.field_copy(Phase::Grain, "contactForce", fb.data());
    for (std::size_t q = 0; q < 3 * n; ++q) {
      worst = std::max(worst, std::abs(fa[q] - fb[q]));
      fmax = std::max(fmax, std::abs(fb[q]));
    }
  }
  std::printf("one grain moving 0.7 d in 14 steps (skin 0.3 d): the list built %lld times (a search every "
              "step: %lld); largest contact force %.3e N, largest difference %.2e N\n",
              a.contact_list_builds(), b.contact_list_builds(), fmax, worst);
  assert_true(fmax > 0.0);  // the grains came into contact
  assert_true(worst == 0.0);
  // 0.7 d in steps of 0.05 d: a rebuild once the grain has moved more than the skin (0.3 d) since
  // the last, i.e. every 7th step: the first build and 2 more (rebuilding once it had moved half
  // the skin took 5 builds)
  assert_true(a.contact_list_builds() <= 3);
}

// Wall planes: the contact pass tests a grain against the planes only if it lay within its radius
// and the skin of one at the list's build, or has crossed a periodic face since (a plane whose
// normal has a component along a periodic axis is nearer one image of the grain than the other).
// Two solvers as above (the list with skin 0.3 d_max, a search every step), periodic in x and y,
// a floor z = 0 and a roof tilted along x (normal (0.1, 0, -1)): across the x faces a grain's
// distance to the roof jumps by 0.8 d. A layer of grains on the floor, one under the roof, the
// columns at 0.02 d from the x faces walking across them; a random walk of 0.03 d per step in
// every direction; the forces and torques must agree to the bit at every step.
// the contact forces and torques of the two solvers, by grain id: the largest difference
static double force_difference(Solver& a, Solver& b, std::size_t n, double& fmax) {
  std::vector<double> f[2], t[2];
  int k = 0;
  for (Solver* s : {&a, &b}) {
    f[k].assign(3 * n, 0.0);
    t[k].assign(3 * n, 0.0);
    s->field_copy(Phase::Grain, "contactForce", f[k].data());
    const auto& g = s->grains();
    Index id0 = g.id[0];
    for (std::size_t i = 0; i < g.size(); ++i) id0 = std::min(id0, g.id[i]);
    for (std::size_t i = 0; i < g.size(); ++i)
      for (int c = 0; c < 3; ++c) t[k][3 * static_cast<std::size_t>(g.id[i] - id0) + c] = g.torque[i][c];
    ++k;
  }
  double worst = 0;
  for (std::size_t q = 0; q < 3 * n; ++q) {
    fmax = std::max(fmax, std::abs(f[1][q]));
    worst = std::max({worst, std::abs(f[0][q] - f[1][q]), std::abs(t[0][q] - t[1][q])});
  }
  return worst;
}

static void test_planes(void**) {
  const double d = 1e-3, L = 8 * d, H = 8 * d;
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> D(0.9, 1.1);
  const Vec3 nr = Vec3(0.1, 0, -1).normalized();
  std::vector<double> x, dd;
  for (int j = 0; j < 8; ++j)
    for (int i = 0; i < 8; ++i) {
      const double xi = (i + 0.02) * d, yj = (j + 0.5) * d;
      x.insert(x.end(), {xi, yj, 0.52 * d});  // on the floor
      // under the roof, 0.48 d from it
      x.insert(x.end(), {xi, yj, 0.5 * H + 0.1 * xi - 0.48 * d / -nr[2]});
      dd.push_back(D(rng) * d);
      dd.push_back(D(rng) * d);
    }
  const std::size_t n = dd.size();
  Solver a, b;
  setup(a, 0.3, L, x, dd, H);
  setup(b, 0.0, L, x, dd, H);
  std::vector<double> v(3 * n);
  double fmax = 0, worst = 0;
  long long plane_contacts = 0;
  for (int it = 0; it < 60; ++it) {
    random_walk(x, v, d, rng);
    step_both(a, b, x, v);
    worst = std::max(worst, force_difference(a, b, n, fmax));
    // the grains touching a plane (the solver's own positions, wrapped into the box)
    const auto& g = b.grains();
    for (std::size_t i = 0; i < g.size(); ++i) {
      const double r = 0.5 * g.d[i];
      plane_contacts += g.x[i][2] < r ? 1 : 0;
      plane_contacts += (g.x[i] - Vec3(0, 0, 0.5 * H)).dot(nr) < r ? 1 : 0;
    }
  }
  std::printf("%zu grains between a floor and a tilted roof, 60 steps: %lld grain-plane contacts; the list "
              "built %lld times (a search every step: %lld), kept across a periodic crossing in %lld steps; "
              "largest contact force %.3e N, largest difference %.2e\n",
              n, plane_contacts, a.contact_list_builds(), b.contact_list_builds(), a.contact_list_crossed_reuses(),
              fmax, worst);
  assert_true(plane_contacts > 20 * static_cast<long long>(n));
  assert_true(a.contact_list_builds() > 5 && a.contact_list_builds() < 30);
  assert_true(a.contact_list_crossed_reuses() > 10);
  assert_true(worst == 0.0);
}

// One grain falls onto the floor, 0.05 d per step from 0.5 d above it to 0.2 d into it: the list
// (skin 0.3 d) stands for 6 steps at a time, in which the grain closes on the floor by up to the
// skin: the plane's test must be made for it from the build on. The others rest away from it.
static void test_grain_onto_plane(void**) {
  const double d = 1e-3, L = 8 * d, H = 8 * d, dz = 0.05 * d;
  std::vector<double> x, dd;
  for (int i = 0; i < 4; ++i) {
    x.insert(x.end(), {(1.0 + 2.0 * i) * d, 0.5 * L, (i == 1 ? 1.0 : 2.0) * d});
    dd.push_back(d);
  }
  const std::size_t n = dd.size();
  Solver a, b;
  setup(a, 0.3, L, x, dd, H);
  setup(b, 0.0, L, x, dd, H);
  const std::vector<double> v(3 * n, 0.0);
  double worst = 0, fmax = 0;
  for (int it = 0; it < 20; ++it) {
    if (it < 14) x[5] -= dz;  // grain 1, towards the floor
    step_both(a, b, x, v);
    worst = std::max(worst, force_difference(a, b, n, fmax));
  }
  std::printf("one grain onto the floor, 0.7 d in 14 steps (skin 0.3 d): the list built %lld times; largest "
              "contact force %.3e N, largest difference %.2e N\n",
              a.contact_list_builds(), fmax, worst);
  assert_true(fmax > 0.0);
  assert_true(a.contact_list_builds() <= 3);
  assert_true(worst == 0.0);
}

// A packing that moves as a whole keeps its list: the reuse test takes the displacements less
// their common part (the centre of their box at the step before), since only two grains' relative
// displacement closes the gap between them. (1) A periodic lattice of 6 x 6 x 6 grains 0.98 d apart
// (each pressing on its six neighbours, with friction) carried by (0.04, 0.03, 0.02) d a step, with
// a jitter of up to 0.002 d per component and new velocities each step, for 70 steps (3.8 d, across
// the faces, beyond half the box): the list is rebuilt only when the displacement reaches a quarter
// of the box (the nearest image must stay the grain's own displacement), where the test of the two
// largest displacements rebuilt it every third step (0.054 d a step, skin 0.3 d). (2) A layer of 4 x 4
// grains 0.5 d above the floor (beyond the skin: left out of the planes' test at the build) sinking
// together 0.05 d a step into it: each grain's own displacement must stay below that clearance, or
// the floor's contacts would be missed. Both: the forces and torques of a search at every step.
static void lattice_moving(bool floor_case) {
  const double d = 1e-3, a0 = 0.98 * d;
  const int nx = floor_case ? 4 : 6, nz = floor_case ? 1 : 6;
  const double L = nx * a0, H = floor_case ? 8 * d : 0.0;
  std::vector<double> x, dd;
  for (int k = 0; k < nz; ++k)
    for (int j = 0; j < nx; ++j)
      for (int i = 0; i < nx; ++i) {
        x.insert(x.end(), {(i + 0.5) * a0, (j + 0.5) * a0, floor_case ? 1.0 * d : (k + 0.5) * a0});
        dd.push_back(d);
      }
  const std::size_t n = dd.size();
  Solver a, b;
  setup(a, 0.3, L, x, dd, H);
  setup(b, 0.0, L, x, dd, H);
  std::mt19937 rng(13);
  std::uniform_real_distribution<double> U(-1, 1);
  const Vec3 step = floor_case ? Vec3(0, 0, -0.05 * d) : Vec3(0.04 * d, 0.03 * d, 0.02 * d);
  const int steps = floor_case ? 20 : 70;
  std::vector<double> v(3 * n);
  double fmax = 0, worst = 0;
  for (int it = 0; it < steps; ++it) {
    for (std::size_t q = 0; q < n; ++q)
      for (int c = 0; c < 3; ++c) {
        if (!floor_case || it < 14) x[3 * q + c] += step[c];
        x[3 * q + c] += 0.002 * d * U(rng);
        v[3 * q + c] = 0.05 * U(rng);
      }
    step_both(a, b, x, v);
    worst = std::max(worst, force_difference(a, b, n, fmax));
  }
  std::printf("%s: the list built %lld times in %d steps (a search every step: %lld), kept across a periodic "
              "crossing in %lld steps; largest contact force %.3e N, largest difference %.2e N\n",
              floor_case ? "a layer sinking into the floor together" : "a lattice moving as a whole",
              a.contact_list_builds(), steps, b.contact_list_builds(), a.contact_list_crossed_reuses(), fmax, worst);
  assert_true(fmax > 0.0);
  assert_true(worst == 0.0);
  if (floor_case) {
    // rebuilt once the layer had sunk by its 0.5 d clearance (the floor's contacts from then on)
    assert_true(a.contact_list_builds() == 2);
  } else {
    assert_true(a.contact_list_builds() <= 4);
    assert_true(a.contact_list_crossed_reuses() > 10);
  }
}

static void test_lattice_moving(void**) {
  lattice_moving(false);
  lattice_moving(true);
}

// The grains' re-sort (every sortInterval steps) permutes them only where their order has lost its
// locality: a lattice of 20 x 20 x 5 grains (1.05 d apart, not touching) added in a random order is
// re-sorted at the first re-sort step, after which each grain in memory lies near the one before it;
// the same lattice added row by row (out of the cells' Morton order, but each grain next to the one
// before it but at the rows' ends) is left as it is, and re-sorted with grainSortSpread 0.
static double far_fraction(const Solver& s, double reach) {
  const auto& g = s.grains();
  std::size_t far = 0;
  for (std::size_t i = 1; i < g.size(); ++i) far += (g.x[i] - g.x[i - 1]).norm() > reach ? 1 : 0;
  return static_cast<double>(far) / static_cast<double>(g.size());
}

static void test_resort_rule(void**) {
  const double d = 1e-3, a0 = 1.05 * d, L = 21 * a0;
  std::vector<double> rows, dd;
  for (int k = 0; k < 5; ++k)
    for (int j = 0; j < 20; ++j)
      for (int i = 0; i < 20; ++i) {
        rows.insert(rows.end(), {(i + 0.5) * a0, (j + 0.5) * a0, (k + 0.5) * a0});
        dd.push_back(d);
      }
  const std::size_t n = dd.size();
  std::vector<std::size_t> perm(n);
  for (std::size_t i = 0; i < n; ++i) perm[i] = i;
  std::mt19937 rng(11);
  std::shuffle(perm.begin(), perm.end(), rng);
  std::vector<double> shuffled(3 * n);
  for (std::size_t i = 0; i < n; ++i)
    for (int c = 0; c < 3; ++c) shuffled[3 * i + c] = rows[3 * perm[i] + c];
  Solver a, b, c;
  setup(a, 0.3, L, shuffled, dd, 0.0, 0.1);
  setup(b, 0.3, L, rows, dd, 0.0, 0.1);
  setup(c, 0.3, L, rows, dd, 0.0, 0.0);
  const double far_a0 = far_fraction(a, 3 * d), far_b0 = far_fraction(b, 3 * d);
  for (int k = 0; k < 5; ++k)
    for (Solver* s : {&a, &b, &c}) s->step_once();
  std::printf("re-sort: random order (%.3f of the grains more than 3 d from the one before them) re-sorted %lld "
              "time(s), then %.3f; rows (%.3f) re-sorted %lld time(s), %lld with grainSortSpread 0\n",
              far_a0, a.grain_resorts(), far_fraction(a, 3 * d), far_b0, b.grain_resorts(), c.grain_resorts());
  assert_true(far_a0 > 0.9);
  assert_true(a.grain_resorts() == 1);
  assert_true(far_fraction(a, 3 * d) < 0.1);
  assert_true(far_b0 < 0.1);
  assert_true(b.grain_resorts() == 0);
  for (std::size_t i = 0; i < n; ++i) assert_true(b.grains().id[i] == b.grains().id[0] + static_cast<Index>(i));
  assert_true(c.grain_resorts() == 1);
}

int main() {
  const struct CMUnitTest tests[] = {cmocka_unit_test(test_list_matches_search), cmocka_unit_test(test_one_grain_moving),
                                     cmocka_unit_test(test_planes), cmocka_unit_test(test_grain_onto_plane),
                                     cmocka_unit_test(test_resort_rule), cmocka_unit_test(test_lattice_moving)};
  return cmocka_run_group_tests(tests, nullptr, nullptr);
}
