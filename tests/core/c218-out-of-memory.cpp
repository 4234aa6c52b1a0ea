// c218: an allocation that fails in the middle of a step (std::bad_alloc anywhere in the library,
// also inside its parallel regions) reaches the host as SPHDEM_ERR_MEMORY, with the state of before
// the step restored bit for bit (positions, velocities, densities, time), the solver marked failed
// (a further step is refused, naming the failure) and the state still readable and writable to a
// file. The test replaces the global operator new: armed, it fails exactly the K-th allocation
// from then on, for every K up to the first that the step does not reach. Scene: the column of
// physics.md §4 with walls, grains in contact with friction, coupled both ways. A write that runs
// out of memory leaves the file written before it as it was.
#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <new>
#include <string>
#include <vector>

#include "common/scenes.hpp"
#include "core/cmocka_cxx.hpp"

namespace {
std::atomic<long> g_countdown{-1};  // < 0: no failure armed
std::atomic<long> g_failed{0};
std::atomic<bool> g_counting{false};  // counts every allocation into g_allocs while set
std::atomic<long> g_allocs{0};
void* counted(std::size_t n, std::size_t align) {
  if (g_counting.load(std::memory_order_relaxed)) g_allocs.fetch_add(1);
  if (g_countdown.load(std::memory_order_relaxed) >= 0 && g_countdown.fetch_sub(1) == 0) {
    g_failed.fetch_add(1);
    throw std::bad_alloc();
  }
  if (n == 0) n = 1;
  void* p = nullptr;
  if (align <= alignof(std::max_align_t)) p = std::malloc(n);
  else if (posix_memalign(&p, align, n) != 0) p = nullptr;
  if (!p) throw std::bad_alloc();
  return p;
}
}  // namespace

void* operator new(std::size_t n) { return counted(n, 0); }
void* operator new[](std::size_t n) { return counted(n, 0); }
void* operator new(std::size_t n, std::align_val_t a) { return counted(n, static_cast<std::size_t>(a)); }
void* operator new[](std::size_t n, std::align_val_t a) { return counted(n, static_cast<std::size_t>(a)); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }

namespace {

sphdem_solver* make_scene(int threads) {
  scenes::Column c;
  sphdem_solver* s =
      scenes::column_box(c, "(fluid viscosity gravity walls grains contacts friction coupling drag twoWay)");
  const double D = c.L / c.NX;
  SPHDEM_CHECK(s, sphdem_param_set_real(s, "constant/grainProperties/rho", 2500.0));
  SPHDEM_CHECK(s, sphdem_param_set_real(s, "constant/physicsProperties/contacts/stiffness", 1e-3));
  SPHDEM_CHECK(s, sphdem_param_set_real(s, "constant/physicsProperties/contacts/friction/coefficient", 0.5));
  SPHDEM_CHECK(s, sphdem_param_set_int(s, "system/sphSchemes/parallel/threads", threads));
  const double flo[3] = {0, 0, 0}, fhi[3] = {c.L, c.L, c.H};
  scenes::Lattice f = scenes::fluid_box(flo, fhi, D, c.rho0, c.cs, true);
  scenes::Lattice w = scenes::wall_layers(flo, fhi, D, 0.0, 4, true, c.rho0);
  std::vector<double> xg, vg, dg;
  for (int j = 0; j < 4; ++j)
    for (int i = 0; i < 8; ++i) {  // pairs overlapping along x, some across the periodic face
      xg.insert(xg.end(), {std::fmod(i * 0.95e-4 + j * 1e-3 + 3.9e-3, c.L), (j + 0.5) * c.L / 4, 0.003});
      vg.insert(vg.end(), {0.01 * (i % 3), 0.0, -0.005});
      dg.push_back(1e-4);
    }
  SPHDEM_CHECK(s, sphdem_fluid_add(s, (int64_t)f.m.size(), f.x.data(), nullptr, f.m.data(), f.rho.data(), nullptr));
  SPHDEM_CHECK(s, sphdem_walls_add(s, (int64_t)w.m.size(), w.x.data(), w.m.data(), nullptr, nullptr));
  SPHDEM_CHECK(s, sphdem_grains_add(s, (int64_t)dg.size(), xg.data(), vg.data(), dg.data(), nullptr, nullptr));
  SPHDEM_CHECK(s, sphdem_initialize(s));
  return s;
}

struct Snapshot {
  std::vector<double> fx, fv, frho, gx, gv, gw;
  double t = 0;
};
Snapshot snap(sphdem_solver* s) {
  Snapshot o;
  o.fx = scenes::field(s, SPHDEM_PHASE_FLUID, "position");
  o.fv = scenes::field(s, SPHDEM_PHASE_FLUID, "velocity");
  o.frho = scenes::field(s, SPHDEM_PHASE_FLUID, "density");
  o.gx = scenes::field(s, SPHDEM_PHASE_GRAIN, "position");
  o.gv = scenes::field(s, SPHDEM_PHASE_GRAIN, "velocity");
  o.gw = scenes::field(s, SPHDEM_PHASE_GRAIN, "contactForce");
  SPHDEM_CHECK(s, sphdem_time(s, &o.t));
  return o;
}
bool same(const std::vector<double>& a, const std::vector<double>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) == 0;
}

// Fails the K-th allocation of the step after 'presteps' good steps, for K = 1, 2, ... until the
// step completes; returns the number of failing K tried.
void to_cluster(sphdem_solver* s) {
  std::vector<double> x;
  for (int k = 0; k < 2; ++k)
    for (int j = 0; j < 4; ++j)
      for (int i = 0; i < 4; ++i) x.insert(x.end(), {1e-3 + i * 0.95e-4, 1e-3 + j * 0.95e-4, 3e-3 + k * 0.95e-4});
  SPHDEM_CHECK(s, sphdem_field_set(s, SPHDEM_PHASE_GRAIN, "position", x.data(), (int64_t)x.size()));
}

// cluster: after the good steps the host moves the grains into a dense block (each touching up to
// six others), so that the step's contact list is rebuilt several times as long as the last one.
// squeeze: the host moves the fluid particles to 0.4 of their heights, so that each has about 2.5
// times as many neighbours (the neighbour scratch and the packs grow in the step).
int sweep(int threads, int presteps, bool cluster = false, bool squeeze = false) {
  int tried = 0, untouched = 0, restored = 0, coped = 0;
  for (long K = 1;; ++K) {
    sphdem_solver* s = make_scene(threads);
    for (int k = 0; k < presteps; ++k) SPHDEM_CHECK(s, sphdem_step_once(s, 0, nullptr));
    if (cluster) to_cluster(s);
    if (squeeze) {
      std::vector<double> x = scenes::field(s, SPHDEM_PHASE_FLUID, "position");
      for (std::size_t k = 2; k < x.size(); k += 3) x[k] *= 0.4;
      SPHDEM_CHECK(s, sphdem_field_set(s, SPHDEM_PHASE_FLUID, "position", x.data(), (int64_t)x.size()));
    }
    const Snapshot before = snap(s);
    g_failed = 0;
    g_countdown = K - 1;
    const int rc = sphdem_step_once(s, 0, nullptr);
    g_countdown = -1;
    const std::string msg = sphdem_last_error(s);  // (a later call that succeeds clears it)
    if (g_failed == 0) {  // the step made fewer than K allocations
      assert_int_equal(rc, SPHDEM_OK);
      std::printf("  %d thread(s), step %d: %ld allocation(s) in the step, each made to fail in turn: %d before the "
                  "state changed, %d after it (restored), %d without a failure (a fallback)\n",
                  threads, presteps + 1, K - 1, untouched, restored, coped);
      sphdem_destroy(&s);
      assert_true(restored > 0);
      return tried;
    }
    ++tried;
    if (rc == SPHDEM_OK) {  // (a nothrow allocation with a fallback, as std::stable_sort's buffer)
      ++coped;
      sphdem_destroy(&s);
      continue;
    }
    if (rc != SPHDEM_ERR_MEMORY || K == 1) std::printf("  K = %ld: rc %d: %s\n", K, rc, msg.c_str());
    assert_int_equal(rc, SPHDEM_ERR_MEMORY);
    const Snapshot after = snap(s);
    if (!(same(before.fx, after.fx) && same(before.fv, after.fv) && same(before.frho, after.frho) &&
          same(before.gx, after.gx) && same(before.gv, after.gv) && same(before.gw, after.gw) && before.t == after.t))
      std::printf("K = %ld: the state before the step was not restored (%s)\n", K, msg.c_str());
    assert_true(same(before.fx, after.fx));
    assert_true(same(before.fv, after.fv));
    assert_true(same(before.frho, after.frho));
    assert_true(same(before.gx, after.gx));
    assert_true(same(before.gv, after.gv));
    assert_true(same(before.gw, after.gw));
    assert_true(before.t == after.t);
    assert_true(msg.find("out of memory in step " + std::to_string(presteps + 1)) != std::string::npos);
    if (msg.find("before it changed the state: the step can be tried again") != std::string::npos) {
      // (failed before the step had begun: the solver goes on)
      ++untouched;
      SPHDEM_CHECK(s, sphdem_step_once(s, 0, nullptr));
    } else {
      // failed: a further step is refused, and the failure says why
      if (restored == 0 || msg.find("the state before the step was restored") == std::string::npos)
        std::printf("  K = %ld: %s\n", K, msg.c_str());
      assert_true(msg.find("the state before the step was restored") != std::string::npos);
      ++restored;
      const int rc2 = sphdem_step_once(s, 0, nullptr);
      assert_int_equal(rc2, SPHDEM_ERR_FAILED);
      char why[512];
      int64_t needed = 0;
      SPHDEM_CHECK(s, sphdem_info_string(s, "failure", why, sizeof why, &needed));
      assert_true(msg == why);
    }
    // the last good state can still be written
    const std::string file = "c218_state.h5";
    assert_int_equal(sphdem_write(s, file.c_str()), SPHDEM_OK);
    std::remove(file.c_str());
    std::remove("c218_state.xdmf");
    sphdem_destroy(&s);
  }
}

// A write that fails part-way (each of its allocations in turn, the grains' springs mirrored from
// the contact list in a parallel loop among them, after the grains were moved into more
// contacts) returns SPHDEM_ERR_MEMORY, leaves the file written before it as it was (the HDF5 and
// XDMF files go to temporary names and are renamed once both are written), and the next write
// succeeds.
void test_write(void**) {
  const std::string file = "c218_write.h5";
  int failed = 0;
  for (long K = 1;; ++K) {
    sphdem_solver* s = make_scene(2);
    for (int k = 0; k < 5; ++k) SPHDEM_CHECK(s, sphdem_step_once(s, 0, nullptr));
    SPHDEM_CHECK(s, sphdem_write(s, file.c_str()));
    const Snapshot at_write = snap(s);
    to_cluster(s);  // (more springs per grain than the grains' views held at the first write)
    SPHDEM_CHECK(s, sphdem_step_once(s, 0, nullptr));  // (the springs are then the list's again)
    const Snapshot now = snap(s);  // (what a refused write must not have put on disk)
    g_failed = 0;
    g_countdown = K - 1;
    const int rc = sphdem_write(s, file.c_str());
    g_countdown = -1;
    if (g_failed == 0) {
      assert_int_equal(rc, SPHDEM_OK);
      std::printf("  write: %ld allocation(s), each made to fail in turn: %d write(s) refused, each leaving the "
                  "earlier file as it was\n",
                  K - 1, failed);
      sphdem_destroy(&s);
      break;
    }
    if (rc != SPHDEM_OK) {
      ++failed;
      assert_int_equal(rc, SPHDEM_ERR_MEMORY);
      // the earlier file is as it was: a new solver reads it back as it was written (both files
      // go to temporary names first and are renamed only once both are written)
      sphdem_solver* r = scenes::column_box(scenes::Column{}, "(fluid viscosity gravity walls grains contacts friction coupling drag twoWay)");
      SPHDEM_CHECK(r, sphdem_param_set_real(r, "constant/grainProperties/rho", 2500.0));
      SPHDEM_CHECK(r, sphdem_particles_read(r, file.c_str()));
      const std::vector<double> fx = scenes::field(r, SPHDEM_PHASE_FLUID, "position");
      const std::vector<double> gx = scenes::field(r, SPHDEM_PHASE_GRAIN, "position");
      const bool earlier = same(fx, at_write.fx) && same(gx, at_write.gx);
      if (!earlier && same(fx, now.fx) && same(gx, now.gx))
        std::printf("  K = %ld: the write was refused, but the file on disk is the new one\n", K);
      assert_true(earlier);
      sphdem_destroy(&r);
      SPHDEM_CHECK(s, sphdem_write(s, file.c_str()));  // (and the solver writes again)
    }
    sphdem_destroy(&s);
  }
  assert_true(failed > 0);
  std::remove(file.c_str());
  std::remove("c218_write.xdmf");
}

void test_first_step(void**) {
  const int n1 = sweep(1, 0), n2 = sweep(2, 0);
  assert_true(n1 > 10);  // (the first step allocates the guard's backup and the lists' scratch)
  assert_true(n2 > 10);
}
void test_more_fluid_neighbours(void**) {
  const int n1 = sweep(1, 5, false, true), n2 = sweep(2, 5, false, true);
  assert_true(n1 > 0);
  assert_true(n2 > 0);
}
void test_longer_contact_list(void**) {
  const int n1 = sweep(1, 5, true), n2 = sweep(2, 5, true);
  assert_true(n1 > 0);
  assert_true(n2 > 0);
}

// A step that rebuilds nothing allocates nothing (issue 7: no allocation in the step): 60 steps of
// the scene on 1 and 2 threads, then 100 more, each step's allocations counted. The steps that
// rebuild the fluid's neighbour structure (after each re-sort, every 20 steps) allocate that
// build's scratch and free it again (it would otherwise stay part of the peak memory); a rebuild
// of the grains' contact list may grow its arrays. Every other step must allocate nothing.
void test_steady_steps(void**) {
  for (int threads : {1, 2}) {
    sphdem_solver* s = make_scene(threads);
    for (int k = 0; k < 60; ++k) SPHDEM_CHECK(s, sphdem_step_once(s, 0, nullptr));
    long quiet = 0, quiet_allocs = 0, builds = 0, build_allocs = 0;
    for (int k = 0; k < 100; ++k) {
      const double c0 = scenes::info(s, "contactListBuilds"), f0 = scenes::info(s, "neighbourBuilds");
      g_allocs = 0;
      g_counting = true;
      const int rc = sphdem_step_once(s, 0, nullptr);
      g_counting = false;
      SPHDEM_CHECK(s, rc);
      const bool built = scenes::info(s, "contactListBuilds") != c0 || scenes::info(s, "neighbourBuilds") != f0;
      (built ? builds : quiet) += 1;
      (built ? build_allocs : quiet_allocs) += g_allocs;
      if (!built && g_allocs > 0) std::printf("  step %d rebuilt nothing and made %ld allocation(s)\n", 61 + k, g_allocs.load());
    }
    std::printf("%d thread(s), steps 61 ... 160: %ld steps that rebuilt nothing, %ld allocation(s) in them; %ld "
                "steps with a rebuild, %ld allocation(s) in them\n",
                threads, quiet, quiet_allocs, builds, build_allocs);
    sphdem_destroy(&s);
    assert_true(quiet > 50);
    assert_true(builds >= 5);  // (the re-sorts' rebuilds at least)
    assert_true(quiet_allocs == 0);
  }
}

}  // namespace

int main() {
  const CMUnitTest tests[] = {cmocka_unit_test(test_first_step), cmocka_unit_test(test_longer_contact_list),
                              cmocka_unit_test(test_more_fluid_neighbours), cmocka_unit_test(test_write),
                              cmocka_unit_test(test_steady_steps)};
  return cmocka_run_group_tests(tests, nullptr, nullptr);
}
