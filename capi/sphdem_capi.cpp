// sphdem — the C ABI over the C++ core. Every entry point runs inside guard(): no C++ exception
// ever crosses the ABI, and every failure leaves a message on the handle.
#include <hdf5.h>

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <new>
#include <sstream>
#include <string>

#include "sphdem.h"
#include "sphdem/case.hpp"
#include "sphdem/error.hpp"
#include "sphdem/solver.hpp"

struct sphdem_solver {
  sphdem::Solver core;
  std::string err;
};

namespace {

thread_local std::string g_thread_error;  // failures with no handle (per thread, not global state)

bool abort_on_error() {
  const char* e = std::getenv("SPHDEM_ABORT_ON_ERROR");
  return e && e[0] == '1';
}

int fail(sphdem_solver* s, int code, const std::string& msg) {
  if (s) s->err = msg;
  else g_thread_error = msg;
  if (abort_on_error()) std::abort();
  return code;
}
int fail(const sphdem_solver* s, int code, const std::string& msg) {
  return fail(const_cast<sphdem_solver*>(s), code, msg);
}

template <class S, class F>
int guard(S* s, F&& f) {
  try {
    f();
    if (s) const_cast<sphdem_solver*>(s)->err.clear();
    return SPHDEM_OK;
  } catch (const sphdem::Error& e) {
    return fail(s, static_cast<int>(e.status()), e.what());
  } catch (const std::bad_alloc&) {
    return fail(s, SPHDEM_ERR_MEMORY, "out of memory");
  } catch (const std::exception& e) {
    return fail(s, SPHDEM_ERR_INTERNAL, std::string("internal error: ") + e.what());
  } catch (...) {
    return fail(s, SPHDEM_ERR_INTERNAL, "internal error: unknown exception");
  }
}

using sphdem::Error;
using sphdem::Status;

sphdem::Phase phase_of(int32_t p) {
  if (p == SPHDEM_PHASE_FLUID) return sphdem::Phase::Fluid;
  if (p == SPHDEM_PHASE_GRAIN) return sphdem::Phase::Grain;
  if (p == SPHDEM_PHASE_WALL) return sphdem::Phase::Wall;
  throw Error(Status::SPHDEM_ERR_UNKNOWN_KEY, "unknown phase " + std::to_string(p) + " (expected SPHDEM_PHASE_FLUID, _GRAIN or _WALL)");
}

void need(const void* p, const char* what) {
  if (!p) throw Error(Status::SPHDEM_ERR_NULL, std::string(what) + " is NULL");
}

void only_before_init(const sphdem_solver* s, const char* what) {
  if (s->core.state() == sphdem::Solver::State::Failed)
    throw Error(Status::SPHDEM_ERR_FAILED, std::string(what) + ": the solver failed earlier");
  if (s->core.state() != sphdem::Solver::State::Created)
    throw Error(Status::SPHDEM_ERR_STATE, std::string(what) + ": parameters can only be set before sphdem_initialize");
}

void copy_text(const std::string& text, char* buf, int64_t len, int64_t* needed) {
  const int64_t n = static_cast<int64_t>(text.size()) + 1;
  if (needed) *needed = n;
  if (!buf) {
    if (!needed) throw Error(Status::SPHDEM_ERR_NULL, "buffer and needed are both NULL");
    return;
  }
  if (len < n) throw Error(Status::SPHDEM_ERR_SIZE, "buffer of " + std::to_string(len) + " chars, " + std::to_string(n) + " needed");
  std::memcpy(buf, text.c_str(), static_cast<std::size_t>(n));
}

std::string words_text(const std::vector<std::string>& w) {
  std::string o = "(";
  for (std::size_t i = 0; i < w.size(); ++i) o += (i ? " " : "") + w[i];
  return o + ")";
}

void check_n(int64_t n) {
  if (n < 0) throw Error(Status::SPHDEM_ERR_SIZE, "negative particle count " + std::to_string(n));
}

#define SPHDEM_STR2(x) #x
#define SPHDEM_STR(x) SPHDEM_STR2(x)

const char* kBuildInfo =
    "sphdem " SPHDEM_VERSION_STRING "; compiler " __VERSION__
#ifdef _OPENMP
    "; OpenMP " SPHDEM_STR(_OPENMP)
#else
    "; OpenMP off"
#endif
    "; HDF5 " H5_VERSION "; Eigen " SPHDEM_STR(EIGEN_WORLD_VERSION) "." SPHDEM_STR(EIGEN_MAJOR_VERSION) "." SPHDEM_STR(EIGEN_MINOR_VERSION)
    "; build " SPHDEM_BUILD_TYPE;

}  // namespace

extern "C" {

int sphdem_version(int32_t* major, int32_t* minor, int32_t* patch) {
  if (!major || !minor || !patch) return fail(static_cast<sphdem_solver*>(nullptr), SPHDEM_ERR_NULL, "sphdem_version: NULL argument");
  *major = SPHDEM_VERSION_MAJOR;
  *minor = SPHDEM_VERSION_MINOR;
  *patch = SPHDEM_VERSION_PATCH;
  return SPHDEM_OK;
}

const char* sphdem_version_string(void) { return SPHDEM_VERSION_STRING; }
const char* sphdem_build_info(void) { return kBuildInfo; }

int sphdem_version_check(int32_t hmaj, int32_t hmin, int32_t hpatch) {
  (void)hpatch;
  if (hmaj != SPHDEM_VERSION_MAJOR || hmin > SPHDEM_VERSION_MINOR) {
    std::ostringstream o;
    o << "program compiled against sphdem " << hmaj << "." << hmin << "." << hpatch << " but the library is " << SPHDEM_VERSION_STRING;
    return fail(static_cast<sphdem_solver*>(nullptr), SPHDEM_ERR_VERSION, o.str());
  }
  return SPHDEM_OK;
}

const char* sphdem_status_string(int status) {
  switch (status) {
#define SPHDEM_X_CASE(name, value, text) \
  case value: return text;
    SPHDEM_STATUS_LIST(SPHDEM_X_CASE)
#undef SPHDEM_X_CASE
    default: return "unknown status";
  }
}

int sphdem_create(sphdem_solver** s) {
  if (!s) return fail(static_cast<sphdem_solver*>(nullptr), SPHDEM_ERR_NULL, "sphdem_create: s is NULL");
  *s = nullptr;
  return guard(static_cast<sphdem_solver*>(nullptr), [&] { *s = new sphdem_solver(); });
}

int sphdem_create_from_case(sphdem_solver** s, const char* case_dir) {
  if (!s) return fail(static_cast<sphdem_solver*>(nullptr), SPHDEM_ERR_NULL, "sphdem_create_from_case: s is NULL");
  *s = nullptr;
  if (!case_dir) return fail(static_cast<sphdem_solver*>(nullptr), SPHDEM_ERR_NULL, "sphdem_create_from_case: case_dir is NULL");
  sphdem_solver* h = nullptr;
  const int rc = guard(static_cast<sphdem_solver*>(nullptr), [&] {
    h = new sphdem_solver();
    try {
      sphdem::load_case(h->core, case_dir);
    } catch (...) {
      delete h;
      h = nullptr;
      throw;
    }
  });
  if (rc == SPHDEM_OK) *s = h;
  return rc;
}

int sphdem_destroy(sphdem_solver** s) {
  if (!s) return SPHDEM_OK;
  delete *s;
  *s = nullptr;
  return SPHDEM_OK;
}

const char* sphdem_last_error(const sphdem_solver* s) { return s ? s->err.c_str() : g_thread_error.c_str(); }

int sphdem_initialize(sphdem_solver* s) {
  if (!s) return fail(s, SPHDEM_ERR_NULL, "sphdem_initialize: s is NULL");
  return guard(s, [&] { s->core.initialize(); });
}

// ---- parameters ----------------------------------------------------------------------------
#define SPHDEM_NEED_HANDLE(fn)                               \
  if (!s) return fail(s, SPHDEM_ERR_NULL, fn ": s is NULL"); \
  if (!key) return fail(s, SPHDEM_ERR_NULL, fn ": key is NULL");

int sphdem_param_set_real(sphdem_solver* s, const char* key, double value) {
  SPHDEM_NEED_HANDLE("sphdem_param_set_real");
  return guard(s, [&] { only_before_init(s, "sphdem_param_set_real"); s->core.params().set_real(key, value); });
}
int sphdem_param_set_int(sphdem_solver* s, const char* key, int64_t value) {
  SPHDEM_NEED_HANDLE("sphdem_param_set_int");
  return guard(s, [&] { only_before_init(s, "sphdem_param_set_int"); s->core.params().set_integer(key, value); });
}
int sphdem_param_set_bool(sphdem_solver* s, const char* key, int32_t value) {
  SPHDEM_NEED_HANDLE("sphdem_param_set_bool");
  return guard(s, [&] { only_before_init(s, "sphdem_param_set_bool"); s->core.params().set_bool(key, value != 0); });
}
int sphdem_param_set_word(sphdem_solver* s, const char* key, const char* value) {
  SPHDEM_NEED_HANDLE("sphdem_param_set_word");
  if (!value) return fail(s, SPHDEM_ERR_NULL, "sphdem_param_set_word: value is NULL");
  return guard(s, [&] {
    only_before_init(s, "sphdem_param_set_word");
    const sphdem::ParamSpec* spec = sphdem::find_param_spec(key);
    std::string v = value;
    if (spec && spec->type == sphdem::ParamType::WordList) {
      for (char& c : v) if (c == '(' || c == ')') c = ' ';
      std::istringstream in(v);
      std::vector<std::string> w;
      std::string t;
      while (in >> t) w.push_back(t);
      s->core.params().set_words(key, w);
    } else if (spec && spec->type == sphdem::ParamType::String) {
      s->core.params().set_string(key, v);
    } else {
      s->core.params().set_word(key, v);
    }
  });
}
int sphdem_param_set_vector(sphdem_solver* s, const char* key, const double value[3]) {
  SPHDEM_NEED_HANDLE("sphdem_param_set_vector");
  if (!value) return fail(s, SPHDEM_ERR_NULL, "sphdem_param_set_vector: value is NULL");
  return guard(s, [&] { only_before_init(s, "sphdem_param_set_vector"); s->core.params().set_vector(key, sphdem::Vec3(value[0], value[1], value[2])); });
}

namespace {
const sphdem::ParamValue& get_typed(const sphdem_solver* s, const char* key, sphdem::ParamType t) {
  const sphdem::ParamSpec* spec = sphdem::find_param_spec(key);
  if (!spec) {
    const std::string sug = sphdem::suggest_param(key);
    throw Error(Status::SPHDEM_ERR_UNKNOWN_KEY, std::string("unknown parameter '") + key + "'" + (sug.empty() ? "" : " (did you mean '" + sug + "'?)"));
  }
  if (spec->type != t && !(t == sphdem::ParamType::Word && (spec->type == sphdem::ParamType::String || spec->type == sphdem::ParamType::WordList)))
    throw Error(Status::SPHDEM_ERR_TYPE, std::string("parameter '") + key + "' is a " + sphdem::param_type_name(spec->type) + ", not a " + sphdem::param_type_name(t));
  return s->core.params().get(key);
}
}  // namespace

int sphdem_param_get_real(const sphdem_solver* s, const char* key, double* value) {
  SPHDEM_NEED_HANDLE("sphdem_param_get_real");
  if (!value) return fail(s, SPHDEM_ERR_NULL, "sphdem_param_get_real: value is NULL");
  return guard(s, [&] { *value = get_typed(s, key, sphdem::ParamType::Real).real; });
}
int sphdem_param_get_int(const sphdem_solver* s, const char* key, int64_t* value) {
  SPHDEM_NEED_HANDLE("sphdem_param_get_int");
  if (!value) return fail(s, SPHDEM_ERR_NULL, "sphdem_param_get_int: value is NULL");
  return guard(s, [&] { *value = get_typed(s, key, sphdem::ParamType::Integer).integer; });
}
int sphdem_param_get_bool(const sphdem_solver* s, const char* key, int32_t* value) {
  SPHDEM_NEED_HANDLE("sphdem_param_get_bool");
  if (!value) return fail(s, SPHDEM_ERR_NULL, "sphdem_param_get_bool: value is NULL");
  return guard(s, [&] { *value = get_typed(s, key, sphdem::ParamType::Bool).boolean ? 1 : 0; });
}
int sphdem_param_get_vector(const sphdem_solver* s, const char* key, double value[3]) {
  SPHDEM_NEED_HANDLE("sphdem_param_get_vector");
  if (!value) return fail(s, SPHDEM_ERR_NULL, "sphdem_param_get_vector: value is NULL");
  return guard(s, [&] {
    const auto& v = get_typed(s, key, sphdem::ParamType::Vector).vec;
    value[0] = v[0]; value[1] = v[1]; value[2] = v[2];
  });
}
int sphdem_param_get_word(const sphdem_solver* s, const char* key, char* buffer, int64_t buffer_len, int64_t* needed) {
  SPHDEM_NEED_HANDLE("sphdem_param_get_word");
  return guard(s, [&] {
    const auto& v = get_typed(s, key, sphdem::ParamType::Word);
    copy_text(v.type == sphdem::ParamType::WordList ? words_text(v.words) : v.word, buffer, buffer_len, needed);
  });
}

// ---- particles ------------------------------------------------------------------------------
int sphdem_fluid_add(sphdem_solver* s, int64_t n, const double* position, const double* velocity,
                     const double* mass, const double* density, int64_t* first_id) {
  if (!s) return fail(s, SPHDEM_ERR_NULL, "sphdem_fluid_add: s is NULL");
  return guard(s, [&] {
    check_n(n);
    if (n > 0) { need(position, "sphdem_fluid_add: position"); need(mass, "sphdem_fluid_add: mass"); }
    const auto id = s->core.add_fluid(static_cast<std::size_t>(n), position, velocity, mass, density);
    if (first_id) *first_id = id;
  });
}
int sphdem_walls_add(sphdem_solver* s, int64_t n, const double* position, const double* mass,
                     const double* velocity, int64_t* first_id) {
  if (!s) return fail(s, SPHDEM_ERR_NULL, "sphdem_walls_add: s is NULL");
  return guard(s, [&] {
    check_n(n);
    if (n > 0) { need(position, "sphdem_walls_add: position"); need(mass, "sphdem_walls_add: mass"); }
    const auto id = s->core.add_walls(static_cast<std::size_t>(n), position, mass, velocity);
    if (first_id) *first_id = id;
  });
}
int sphdem_grains_add(sphdem_solver* s, int64_t n, const double* position, const double* velocity,
                      const double* diameter, const double* density, int64_t* first_id) {
  if (!s) return fail(s, SPHDEM_ERR_NULL, "sphdem_grains_add: s is NULL");
  return guard(s, [&] {
    check_n(n);
    if (n > 0) need(position, "sphdem_grains_add: position");
    const auto id = s->core.add_grains(static_cast<std::size_t>(n), position, velocity, diameter, density);
    if (first_id) *first_id = id;
  });
}
int sphdem_particles_remove(sphdem_solver* s, int32_t phase, int64_t n, const int64_t* ids, int64_t* removed) {
  if (!s) return fail(s, SPHDEM_ERR_NULL, "sphdem_particles_remove: s is NULL");
  return guard(s, [&] {
    check_n(n);
    const auto ph = phase_of(phase);
    if (n > 0) need(ids, "sphdem_particles_remove: ids");
    const auto r = s->core.remove(ph, static_cast<std::size_t>(n), ids);
    if (removed) *removed = static_cast<int64_t>(r);
  });
}
int sphdem_particles_count(const sphdem_solver* s, int32_t phase, int64_t* n) {
  if (!s) return fail(s, SPHDEM_ERR_NULL, "sphdem_particles_count: s is NULL");
  if (!n) return fail(s, SPHDEM_ERR_NULL, "sphdem_particles_count: n is NULL");
  return guard(s, [&] { *n = static_cast<int64_t>(s->core.count(phase_of(phase))); });
}
int sphdem_particles_read(sphdem_solver* s, const char* path) {
  if (!s) return fail(s, SPHDEM_ERR_NULL, "sphdem_particles_read: s is NULL");
  if (!path) return fail(s, SPHDEM_ERR_NULL, "sphdem_particles_read: path is NULL");
  return guard(s, [&] {
    if (s->core.state() == sphdem::Solver::State::Failed) throw Error(Status::SPHDEM_ERR_FAILED, "the solver failed earlier");
    s->core.read(path);
  });
}

// ---- stepping -------------------------------------------------------------------------------
int sphdem_step(sphdem_solver* s, double dt_host, double* t_reached) {
  if (!s) return fail(s, SPHDEM_ERR_NULL, "sphdem_step: s is NULL");
  return guard(s, [&] {
    s->core.advance(dt_host);
    if (t_reached) *t_reached = s->core.time();
  });
}
int sphdem_step_once(sphdem_solver* s, double dt, double* dt_taken) {
  if (!s) return fail(s, SPHDEM_ERR_NULL, "sphdem_step_once: s is NULL");
  return guard(s, [&] {
    if (!std::isfinite(dt)) throw Error(Status::SPHDEM_ERR_RANGE, "sphdem_step_once: dt is not finite");
    const double d = s->core.step_once(dt);
    if (dt_taken) *dt_taken = d;
  });
}
int sphdem_stable_dt(const sphdem_solver* s, double* dt, char* limiter, int64_t limiter_len) {
  if (!s) return fail(s, SPHDEM_ERR_NULL, "sphdem_stable_dt: s is NULL");
  if (!dt) return fail(s, SPHDEM_ERR_NULL, "sphdem_stable_dt: dt is NULL");
  return guard(s, [&] {
    if (s->core.state() == sphdem::Solver::State::Created) throw Error(Status::SPHDEM_ERR_STATE, "sphdem_stable_dt: initialize first");
    std::string lim;
    *dt = s->core.stable_dt(&lim);
    if (limiter) copy_text(lim, limiter, limiter_len, nullptr);
  });
}
int sphdem_time(const sphdem_solver* s, double* t) {
  if (!s) return fail(s, SPHDEM_ERR_NULL, "sphdem_time: s is NULL");
  if (!t) return fail(s, SPHDEM_ERR_NULL, "sphdem_time: t is NULL");
  *t = s->core.time();
  const_cast<sphdem_solver*>(s)->err.clear();
  return SPHDEM_OK;
}

// ---- fields ---------------------------------------------------------------------------------
int sphdem_field_copy(const sphdem_solver* s, int32_t phase, const char* name, double* buffer, int64_t buffer_len, int64_t* needed) {
  if (!s) return fail(s, SPHDEM_ERR_NULL, "sphdem_field_copy: s is NULL");
  if (!name) return fail(s, SPHDEM_ERR_NULL, "sphdem_field_copy: name is NULL");
  return guard(s, [&] {
    const auto ph = phase_of(phase);
    const int nc = s->core.field_components(ph, name);
    if (nc == 0) {
      std::string list;
      for (const auto& f : sphdem::Solver::field_names(ph)) list += (list.empty() ? "" : " ") + f;
      throw Error(Status::SPHDEM_ERR_UNKNOWN_KEY, std::string("sphdem_field_copy: unknown field '") + name + "' (fields: " + list + ")");
    }
    const int64_t n = static_cast<int64_t>(s->core.count(ph)) * nc;
    if (needed) *needed = n;
    if (!buffer) {
      if (!needed) throw Error(Status::SPHDEM_ERR_NULL, "sphdem_field_copy: buffer and needed are both NULL");
      return;
    }
    if (buffer_len < n) throw Error(Status::SPHDEM_ERR_SIZE, "sphdem_field_copy: buffer of " + std::to_string(buffer_len) + " doubles, " + std::to_string(n) + " needed");
    s->core.field_copy(ph, name, buffer);
  });
}
int sphdem_field_set(sphdem_solver* s, int32_t phase, const char* name, const double* buffer, int64_t buffer_len) {
  if (!s) return fail(s, SPHDEM_ERR_NULL, "sphdem_field_set: s is NULL");
  if (!name) return fail(s, SPHDEM_ERR_NULL, "sphdem_field_set: name is NULL");
  return guard(s, [&] {
    const auto ph = phase_of(phase);
    const int nc = s->core.field_components(ph, name);
    if (nc == 0) throw Error(Status::SPHDEM_ERR_UNKNOWN_KEY, std::string("sphdem_field_set: unknown field '") + name + "'");
    const int64_t n = static_cast<int64_t>(s->core.count(ph)) * nc;
    if (n > 0) need(buffer, "sphdem_field_set: buffer");
    if (buffer_len != n) throw Error(Status::SPHDEM_ERR_SIZE, "sphdem_field_set: buffer of " + std::to_string(buffer_len) + " doubles, the field has " + std::to_string(n));
    s->core.field_set(ph, name, buffer);
  });
}
int sphdem_ids_copy(const sphdem_solver* s, int32_t phase, int64_t* buffer, int64_t buffer_len, int64_t* needed) {
  if (!s) return fail(s, SPHDEM_ERR_NULL, "sphdem_ids_copy: s is NULL");
  return guard(s, [&] {
    const auto ph = phase_of(phase);
    const int64_t n = static_cast<int64_t>(s->core.count(ph));
    if (needed) *needed = n;
    if (!buffer) {
      if (!needed) throw Error(Status::SPHDEM_ERR_NULL, "sphdem_ids_copy: buffer and needed are both NULL");
      return;
    }
    if (buffer_len < n) throw Error(Status::SPHDEM_ERR_SIZE, "sphdem_ids_copy: buffer of " + std::to_string(buffer_len) + ", " + std::to_string(n) + " needed");
    s->core.ids_copy(ph, buffer);
  });
}

// ---- diagnostics ----------------------------------------------------------------------------
int sphdem_info_get(const sphdem_solver* s, const char* key, double* values, int64_t len, int64_t* needed) {
  if (!s) return fail(s, SPHDEM_ERR_NULL, "sphdem_info_get: s is NULL");
  if (!key) return fail(s, SPHDEM_ERR_NULL, "sphdem_info_get: key is NULL");
  return guard(s, [&] {
    const auto& c = s->core;
    std::vector<double> v;
    const std::string k = key;
    if (k == "time") v = {c.time()};
    else if (k == "step") v = {static_cast<double>(c.step_count())};
    else if (k == "dt") v = {c.last_step().dt};
    else if (k == "meanNeighbours") v = {c.last_step().mean_neighbours};
    else if (k == "kineticEnergy/fluid") v = {c.kinetic_energy(sphdem::Phase::Fluid)};
    else if (k == "kineticEnergy/grains") v = {c.kinetic_energy(sphdem::Phase::Grain)};
    else if (k == "momentum/fluid") { auto p = c.momentum(sphdem::Phase::Fluid); v = {p[0], p[1], p[2]}; }
    else if (k == "momentum/grains") { auto p = c.momentum(sphdem::Phase::Grain); v = {p[0], p[1], p[2]}; }
    else if (k == "lost/fluid") v = {static_cast<double>(c.lost(sphdem::Phase::Fluid))};
    else if (k == "lost/grains") v = {static_cast<double>(c.lost(sphdem::Phase::Grain))};
    else if (k == "contactListBuilds") v = {static_cast<double>(c.contact_list_builds())};
    else if (k == "neighbourBuilds") v = {static_cast<double>(c.fluid_pack_builds())};
    else throw Error(Status::SPHDEM_ERR_UNKNOWN_KEY, "sphdem_info_get: unknown key '" + k + "' (time step dt meanNeighbours kineticEnergy/fluid kineticEnergy/grains momentum/fluid momentum/grains lost/fluid lost/grains contactListBuilds neighbourBuilds)");
    const int64_t n = static_cast<int64_t>(v.size());
    if (needed) *needed = n;
    if (!values) { if (!needed) throw Error(Status::SPHDEM_ERR_NULL, "sphdem_info_get: values and needed are both NULL"); return; }
    if (len < n) throw Error(Status::SPHDEM_ERR_SIZE, "sphdem_info_get: '" + k + "' has " + std::to_string(n) + " values");
    for (int64_t i = 0; i < n; ++i) values[i] = v[i];
  });
}

int sphdem_info_string(const sphdem_solver* s, const char* key, char* buffer, int64_t buffer_len, int64_t* needed) {
  if (!s) return fail(s, SPHDEM_ERR_NULL, "sphdem_info_string: s is NULL");
  if (!key) return fail(s, SPHDEM_ERR_NULL, "sphdem_info_string: key is NULL");
  return guard(s, [&] {
    auto& c = const_cast<sphdem_solver*>(s)->core;
    const std::string k = key;
    std::string text;
    if (k == "dtLimiter") text = c.last_step().limiter;
    else if (k == "effects") {
      for (const auto& e : c.effects().names()) text += (text.empty() ? "" : " ") + e;
    } else if (k == "failure") text = c.failure();
    else if (k == "profile") {
      std::ostringstream o;
      double total = 0;
      // a name with a '/' times a part of another entry: not added twice
      for (const auto& e : c.profile().entries())
        if (e.first.find('/') == std::string::npos) total += e.second.seconds;
      o.setf(std::ios::fixed);
      o.precision(4);
      for (const auto& e : c.profile().entries())
        o << e.first << " " << e.second.calls << " " << e.second.seconds << " " << (total > 0 ? 100.0 * e.second.seconds / total : 0.0) << "\n";
      text = o.str();
    } else throw Error(Status::SPHDEM_ERR_UNKNOWN_KEY, "sphdem_info_string: unknown key '" + k + "' (dtLimiter effects failure profile)");
    copy_text(text, buffer, buffer_len, needed);
  });
}

int sphdem_write(const sphdem_solver* s, const char* path) {
  if (!s) return fail(s, SPHDEM_ERR_NULL, "sphdem_write: s is NULL");
  if (!path) return fail(s, SPHDEM_ERR_NULL, "sphdem_write: path is NULL");
  return guard(s, [&] { s->core.write(path); });
}

}  // extern "C"
