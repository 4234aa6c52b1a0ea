/* t104: a numerical blow-up through the ABI. A step far beyond the stability limit (fixed deltaT)
 * makes the fluid explode; the guard stops it with SPHDEM_ERR_NUMERIC and a diagnosis naming the
 * particle, its position and the diverging term; the handle keeps the last good state, which can
 * still be copied out and written (bit for bit the state before the failed step, with either
 * smoothing length); any further step returns SPHDEM_ERR_FAILED. */
#include "cmocka_prelude.h"
#include <math.h>
#include <stdio.h>
#include <string.h>
#include <unistd.h>

#include "sphdem.h"

/* a unit box, periodic along the axes named, c_s = 10 m/s, no gravity */
static sphdem_solver *unit_box(const char *periodic) {
  sphdem_solver *s = NULL;
  assert_int_equal(sphdem_create(&s), SPHDEM_OK);
  const double lo[3] = {0, 0, 0}, hi[3] = {1, 1, 1}, g[3] = {0, 0, 0};
  sphdem_param_set_vector(s, "constant/domain/min", lo);
  sphdem_param_set_vector(s, "constant/domain/max", hi);
  assert_int_equal(sphdem_param_set_word(s, "constant/domain/periodic", periodic), SPHDEM_OK);
  sphdem_param_set_real(s, "constant/transportProperties/soundSpeed", 10.0);
  sphdem_param_set_vector(s, "constant/g/value", g);
  return s;
}

/* spread: masses varied by up to this fraction (particle by particle), so that a restored order
 * shows; sort_every > 0: the re-sort interval */
static sphdem_solver *colliding_blobs(double dt, double speed, const char *smoothing_length, double spread,
                                      int sort_every) {
  sphdem_solver *s = unit_box("(x y z)");
  if (sort_every > 0)
    assert_int_equal(sphdem_param_set_int(s, "system/sphSchemes/parallel/sortInterval", sort_every), SPHDEM_OK);
  assert_int_equal(sphdem_param_set_word(s, "system/sphSchemes/smoothingLength", smoothing_length), SPHDEM_OK);
  assert_int_equal(sphdem_param_set_bool(s, "system/controlDict/adjustTimeStep", 0), SPHDEM_OK);
  assert_int_equal(sphdem_param_set_real(s, "system/controlDict/deltaT", dt), SPHDEM_OK);
  enum { N = 8, NP = N * N * N };
  static double x[3 * NP], v[3 * NP], m[NP];
  for (int q = 0; q < NP; ++q) {
    int i = q % N, j = (q / N) % N, k = q / (N * N);
    x[3 * q] = (i + 0.5) / N;
    x[3 * q + 1] = (j + 0.5) / N;
    x[3 * q + 2] = (k + 0.5) / N;
    v[3 * q] = i < N / 2 ? speed : -speed; /* two halves rushing into each other */
    v[3 * q + 1] = v[3 * q + 2] = 0;
    m[q] = 1000.0 / NP * (1.0 + spread * (double)(q % 7) / 6.0);
  }
  assert_int_equal(sphdem_fluid_add(s, NP, x, v, m, NULL, NULL), SPHDEM_OK);
  assert_int_equal(sphdem_initialize(s), SPHDEM_OK);
  return s;
}

/* the fluid's integrated and derived fields, as the state before a step (compared bit for bit) */
static const char *const kFields[] = {"position", "velocity", "acceleration", "density", "densityRate",
                                      "pressure", "smoothingLength", "omega", "mass"};
enum { NFIELDS = sizeof kFields / sizeof kFields[0], MAXV = 3 * 512 };
static void snapshot(sphdem_solver *s, double out[NFIELDS][MAXV]) {
  for (int f = 0; f < NFIELDS; ++f) {
    int64_t n = 0;
    assert_int_equal(sphdem_field_copy(s, SPHDEM_PHASE_FLUID, kFields[f], NULL, 0, &n), SPHDEM_OK);
    assert_true(n <= MAXV);
    memset(out[f], 0, sizeof out[f]);
    assert_int_equal(sphdem_field_copy(s, SPHDEM_PHASE_FLUID, kFields[f], out[f], n, &n), SPHDEM_OK);
  }
}
static void snapshot_ids(sphdem_solver *s, int64_t out[MAXV]) {
  int64_t n = 0;
  memset(out, 0, sizeof(int64_t) * MAXV);
  assert_int_equal(sphdem_ids_copy(s, SPHDEM_PHASE_FLUID, out, MAXV, &n), SPHDEM_OK);
}

/* sort_every: the re-sort interval (1: the failed step re-sorts, and the guard undoes the
 * permutation of the ids and masses it keeps instead of copying them) */
static void blow_up(const char *smoothing_length, double spread, int sort_every) {
  sphdem_solver *s = colliding_blobs(0.02, 5.0, smoothing_length, spread, sort_every); /* ~4x the Courant limit 0.3 h/c_s, Mach 0.5 */
  int rc = SPHDEM_OK;
  double t_good = 0;
  static double before[NFIELDS][MAXV], after[NFIELDS][MAXV];
  static int64_t ids_before[MAXV], ids_after[MAXV];
  for (int n = 0; n < 200 && rc == SPHDEM_OK; ++n) {
    sphdem_time(s, &t_good);
    snapshot(s, before);
    snapshot_ids(s, ids_before);
    rc = sphdem_step_once(s, 0.0, NULL);
  }
  assert_int_equal(rc, SPHDEM_ERR_NUMERIC);
  const char *msg = sphdem_last_error(s);
  printf("%s: %s\n", smoothing_length, msg);
  assert_non_null(strstr(msg, "fluid particle id"));
  assert_non_null(strstr(msg, " at ("));
  assert_non_null(strstr(msg, "diverging term"));
  /* the handle holds exactly the state before the failed step */
  snapshot(s, after);
  for (int f = 0; f < NFIELDS; ++f) {
    if (memcmp(before[f], after[f], sizeof before[f]) != 0) printf("restored %s differs\n", kFields[f]);
    assert_memory_equal(before[f], after[f], sizeof before[f]);
  }
  snapshot_ids(s, ids_after);
  assert_memory_equal(ids_before, ids_after, sizeof ids_before);
  char failure[2048];
  int64_t need = 0;
  assert_int_equal(sphdem_info_string(s, "failure", failure, sizeof failure, &need), SPHDEM_OK);
  assert_non_null(strstr(failure, "diverging term"));
  /* the last good state: the time before the bad step, finite positions */
  double t = -1;
  assert_int_equal(sphdem_time(s, &t), SPHDEM_OK);
  assert_true(t == t_good);
  int64_t n = 0;
  assert_int_equal(sphdem_field_copy(s, SPHDEM_PHASE_FLUID, "position", NULL, 0, &n), SPHDEM_OK);
  double *x = test_malloc(sizeof(double) * (size_t)n);
  assert_int_equal(sphdem_field_copy(s, SPHDEM_PHASE_FLUID, "position", x, n, &n), SPHDEM_OK);
  for (int64_t i = 0; i < n; ++i) assert_true(isfinite(x[i]));
  test_free(x);
  /* it can be written, but not stepped any more */
  char path[64];
  snprintf(path, sizeof path, "t104-%d.h5", (int)getpid());
  assert_int_equal(sphdem_write(s, path), SPHDEM_OK);
  remove(path);
  snprintf(path, sizeof path, "t104-%d.xdmf", (int)getpid());
  remove(path);
  assert_int_equal(sphdem_step(s, 1e-3, NULL), SPHDEM_ERR_FAILED);
  assert_int_equal(sphdem_step_once(s, 0, NULL), SPHDEM_ERR_FAILED);
  assert_int_equal(sphdem_fluid_add(s, 0, NULL, NULL, NULL, NULL, NULL), SPHDEM_ERR_FAILED);
  assert_int_equal(sphdem_param_set_real(s, "constant/transportProperties/nu", 1), SPHDEM_ERR_FAILED);
  assert_non_null(strstr(sphdem_last_error(s), "failed earlier"));
  sphdem_destroy(&s);
}

static void test_blow_up_is_diagnosed(void **state) {
  (void)state;
  blow_up("variable", 0.0, 0);
}

/* the failed step re-sorts (every step does), masses differ: ids and masses come back in order */
static void test_blow_up_in_a_resort(void **state) {
  (void)state;
  blow_up("variable", 0.3, 1);
}

/* (the guard's backup holds no h where it is constant, and no pressure: both come back exact) */
static void test_blow_up_constant_h(void **state) {
  (void)state;
  blow_up("constant", 0.0, 0);
}

static void test_stable_run_survives(void **state) {
  (void)state;
  /* a gentle collision with a stable fixed step does not trip the guard */
  sphdem_solver *s = colliding_blobs(1e-3, 0.3, "variable", 0.0, 0);
  for (int n = 0; n < 40; ++n) assert_int_equal(sphdem_step_once(s, 0.0, NULL), SPHDEM_OK);
  sphdem_destroy(&s);
}

/* The guard restores the state before a step in which a lost grain was removed and which then
 * failed: a grain leaves through the top (lostParticles remove) in the step in which a host force
 * of 1e9 N on a fluid particle makes the next time step collapse. The backup of an ordinary step
 * leaves out what such a step does not change (ids, sizes, masses); the removal must first
 * complete it, or the restored grains would have 3 positions and 2 ids; and the count of lost
 * grains goes back with them. */
static void test_restore_after_removal(void **state) {
  (void)state;
  sphdem_solver *s = unit_box("(x y)");
  assert_int_equal(sphdem_param_set_word(s, "constant/domain/lostParticles", "remove"), SPHDEM_OK);
  assert_int_equal(sphdem_param_set_word(s, "constant/physicsProperties/effects", "(fluid grains)"), SPHDEM_OK);
  assert_int_equal(sphdem_param_set_real(s, "system/sphSchemes/guard/dtCollapse", 0.5), SPHDEM_OK);
  enum { N = 8, NP = N * N * N / 2 };
  static double x[3 * NP], m[NP];
  for (int q = 0; q < NP; ++q) {
    int i = q % N, j = (q / N) % N, k = q / (N * N);
    x[3 * q] = (i + 0.5) / N;
    x[3 * q + 1] = (j + 0.5) / N;
    x[3 * q + 2] = (k + 0.5) / N;
    m[q] = 1000.0 / (N * N * N);
  }
  assert_int_equal(sphdem_fluid_add(s, NP, x, NULL, m, NULL, NULL), SPHDEM_OK);
  const double gx[9] = {0.2, 0.2, 0.8, 0.5, 0.5, 0.8, 0.7, 0.7, 0.99}, gd[3] = {0.01, 0.01, 0.01}, gr[3] = {2500, 2500, 2500};
  assert_int_equal(sphdem_grains_add(s, 3, gx, NULL, gd, gr, NULL), SPHDEM_OK);
  assert_int_equal(sphdem_initialize(s), SPHDEM_OK);
  assert_int_equal(sphdem_step_once(s, 0.0, NULL), SPHDEM_OK);
  /* the third grain will leave through the top in the next step; a fluid particle is pushed hard */
  double gv[9] = {0, 0, 0, 0, 0, 0, 0, 0, 1000.0};
  assert_int_equal(sphdem_field_set(s, SPHDEM_PHASE_GRAIN, "velocity", gv, 9), SPHDEM_OK);
  static double fext[3 * NP];
  fext[3 * (NP / 2)] = 1e9;
  assert_int_equal(sphdem_field_set(s, SPHDEM_PHASE_FLUID, "externalForce", fext, 3 * NP), SPHDEM_OK);
  double before[9], t_good = 0, t = -1;
  int64_t ids_before[3], ng = 0, need = 0;
  assert_int_equal(sphdem_field_copy(s, SPHDEM_PHASE_GRAIN, "position", before, 9, &need), SPHDEM_OK);
  assert_int_equal(sphdem_ids_copy(s, SPHDEM_PHASE_GRAIN, ids_before, 3, &need), SPHDEM_OK);
  sphdem_time(s, &t_good);
  assert_int_equal(sphdem_step_once(s, 0.0, NULL), SPHDEM_ERR_NUMERIC);
  assert_non_null(strstr(sphdem_last_error(s), "collapsed"));
  /* restored: the time, the three grains with their ids and positions */
  assert_int_equal(sphdem_time(s, &t), SPHDEM_OK);
  assert_true(t == t_good);
  assert_int_equal(sphdem_particles_count(s, SPHDEM_PHASE_GRAIN, &ng), SPHDEM_OK);
  assert_int_equal(ng, 3);
  double after[9];
  int64_t ids_after[3];
  assert_int_equal(sphdem_field_copy(s, SPHDEM_PHASE_GRAIN, "position", after, 9, &need), SPHDEM_OK);
  assert_int_equal(sphdem_ids_copy(s, SPHDEM_PHASE_GRAIN, ids_after, 3, &need), SPHDEM_OK);
  for (int q = 0; q < 9; ++q) assert_true(after[q] == before[q]);
  for (int q = 0; q < 3; ++q) assert_true(ids_after[q] == ids_before[q]);
  double lost = -1;
  assert_int_equal(sphdem_info_get(s, "lost/grains", &lost, 1, &need), SPHDEM_OK);
  assert_true(lost == 0); /* the count of lost grains is part of the state before the step */
  printf("removal then collapse: %lld grains restored (lost/grains %g), t = %g\n", (long long)ng, lost, t);
  sphdem_destroy(&s);
}

/* A host velocity of 1e308 m/s throws one fluid particle far out: along the periodic x the step
 * fails in the periodic wrap (before, the wrap's loop never ended: x - L == x at 1e305 m), along z,
 * out of a box periodic in x and y only, the fluid's grid copes (it stops a box length beyond the
 * domain; before, a grid sized by the particles' extent) and the guard names the particle as having
 * left the domain. Either way the step returns SPHDEM_ERR_NUMERIC naming that particle, and the
 * handle holds the state before it (the velocity as the host set it). */
static void thrown_out(int axis) {
  sphdem_solver *s = colliding_blobs(1e-3, 0.3, "variable", 0.0, 0);
  if (axis == 2) { /* the same blobs in a box closed along z */
    sphdem_destroy(&s);
    s = unit_box("(x y)");
    assert_int_equal(sphdem_param_set_bool(s, "system/controlDict/adjustTimeStep", 0), SPHDEM_OK);
    assert_int_equal(sphdem_param_set_real(s, "system/controlDict/deltaT", 1e-3), SPHDEM_OK);
    enum { N = 8, NP = N * N * N };
    static double x[3 * NP], m[NP];
    for (int q = 0; q < NP; ++q) {
      int i = q % N, j = (q / N) % N, k = q / (N * N);
      x[3 * q] = (i + 0.5) / N;
      x[3 * q + 1] = (j + 0.5) / N;
      x[3 * q + 2] = (k + 0.5) / N * 0.9; /* (below the lid) */
      m[q] = 1000.0 / NP;
    }
    assert_int_equal(sphdem_fluid_add(s, NP, x, NULL, m, NULL, NULL), SPHDEM_OK);
    assert_int_equal(sphdem_initialize(s), SPHDEM_OK);
  }
  for (int n = 0; n < 3; ++n) assert_int_equal(sphdem_step_once(s, 0.0, NULL), SPHDEM_OK);
  int64_t n = 0;
  assert_int_equal(sphdem_field_copy(s, SPHDEM_PHASE_FLUID, "velocity", NULL, 0, &n), SPHDEM_OK);
  double *v = test_malloc(sizeof(double) * (size_t)n);
  assert_int_equal(sphdem_field_copy(s, SPHDEM_PHASE_FLUID, "velocity", v, n, &n), SPHDEM_OK);
  const int64_t q = n / 3 / 2;
  v[3 * q + axis] = 1e308;
  assert_int_equal(sphdem_field_set(s, SPHDEM_PHASE_FLUID, "velocity", v, n), SPHDEM_OK);
  int64_t ids[MAXV];
  snapshot_ids(s, ids);
  static double before[NFIELDS][MAXV], after[NFIELDS][MAXV];
  snapshot(s, before);
  double t_good = 0, t = -1;
  sphdem_time(s, &t_good);
  assert_int_equal(sphdem_step_once(s, 0.0, NULL), SPHDEM_ERR_NUMERIC);
  const char *msg = sphdem_last_error(s);
  printf("thrown out along %c: %s\n", "xyz"[axis], msg);
  char id[64];
  snprintf(id, sizeof id, "fluid particle id %lld ", (long long)ids[q]);
  assert_non_null(strstr(msg, id));
  assert_non_null(strstr(msg, axis == 0 ? "too far beyond the periodic box" : "left the domain"));
  assert_int_equal(sphdem_time(s, &t), SPHDEM_OK);
  assert_true(t == t_good);
  snapshot(s, after);
  for (int f = 0; f < NFIELDS; ++f) assert_memory_equal(before[f], after[f], sizeof before[f]);
  test_free(v);
  sphdem_destroy(&s);
}

static void test_thrown_out_periodic(void **state) {
  (void)state;
  thrown_out(0);
}

static void test_thrown_out_of_the_domain(void **state) {
  (void)state;
  thrown_out(2);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_blow_up_is_diagnosed),
      cmocka_unit_test(test_blow_up_constant_h),
      cmocka_unit_test(test_blow_up_in_a_resort),
      cmocka_unit_test(test_stable_run_survives),
      cmocka_unit_test(test_restore_after_removal),
      cmocka_unit_test(test_thrown_out_periodic),
      cmocka_unit_test(test_thrown_out_of_the_domain),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
