// sphdem — solver lifecycle, time integration, stage list, blow-up guard, field access.
#include "solver.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <type_traits>
#include <limits>
#include <memory>
#include <optional>
#include <numeric>
#include <new>
#include <sstream>

#include "parallel.hpp"

#if defined(__x86_64__) || defined(_M_X64)
#include <emmintrin.h>
#endif

namespace sphdem {

std::vector<std::string> Effects::names() const {
  std::vector<std::string> n;
  if (fluid) n.push_back("fluid");
  if (viscosity) n.push_back("viscosity");
  if (artificialViscosity) n.push_back("artificialViscosity");
  if (gravity) n.push_back("gravity");
  if (walls) n.push_back("walls");
  if (grains) n.push_back("grains");
  if (contacts) n.push_back("contacts");
  if (coupling) n.push_back("coupling");
  if (drag) n.push_back("drag");
  if (twoWay) n.push_back("twoWay");
  if (damping) n.push_back("damping");
  if (addedMass) n.push_back("addedMass");
  if (lift) n.push_back("lift");
  if (friction) n.push_back("friction");
  if (rollingResistance) n.push_back("rollingResistance");
  return n;
}

Solver::Solver() = default;
Solver::~Solver() = default;

namespace {
void require_state_not_failed(Solver::State s) {
  if (s == Solver::State::Failed)
    throw Error(Status::SPHDEM_ERR_FAILED, "the solver failed earlier; only queries are allowed");
}
bool finite3(const double* p) { return std::isfinite(p[0]) && std::isfinite(p[1]) && std::isfinite(p[2]); }
// Room for n more elements in each (non-empty, or required) array before a bulk add: exactly what a
// first add needs, at least half the capacity more after that. Growing element by element doubled
// the capacity, so that a large set added at once kept up to twice its size reserved.
template <class T>
void grow(std::vector<T>& v, std::size_t n, bool required = false) {
  if (!required && v.empty()) return;
  const std::size_t need = v.size() + n;
  if (v.capacity() < need) v.reserve(std::max(need, v.capacity() + v.capacity() / 2));
}
}  // namespace

Index Solver::add_fluid(std::size_t n, const double* x, const double* v, const double* m,
                        const double* rho) {
  require_state_not_failed(state_);
  if (n > 0 && (!x || !m)) throw Error(Status::SPHDEM_ERR_NULL, "fluid: position and mass are required");
  double rho0 = 1000.0;
  if (!rho) rho0 = params_.real("constant/transportProperties/rho");
  for (std::size_t i = 0; i < n; ++i) {
    if (!finite3(x + 3 * i)) throw Error(Status::SPHDEM_ERR_RANGE, "fluid particle " + std::to_string(i) + ": position is not finite");
    if (v && !finite3(v + 3 * i)) throw Error(Status::SPHDEM_ERR_RANGE, "fluid particle " + std::to_string(i) + ": velocity is not finite");
    if (!(m[i] > 0) || !std::isfinite(m[i])) throw Error(Status::SPHDEM_ERR_RANGE, "fluid particle " + std::to_string(i) + ": mass must be positive");
    if (rho && (!(rho[i] > 0) || !std::isfinite(rho[i]))) throw Error(Status::SPHDEM_ERR_RANGE, "fluid particle " + std::to_string(i) + ": density must be positive");
  }
  if (state_ == State::Initialized && eff_.fluid && mdl_.h_const)
    for (std::size_t i = 0; i < n; ++i) check_constant_h(hfac_of(m[i]), "fluid particle " + std::to_string(i));
  const Index first = next_id_[0];
  ++fluid_gen_;
  grow(fl_.id, n, true);
  for (auto* w : {&fl_.x, &fl_.v, &fl_.a}) grow(*w, n, true);
  for (auto* w : {&fl_.m, &fl_.rho, &fl_.drho, &fl_.h, &fl_.omega}) grow(*w, n, true);
  grow(fl_.eps, n);
  for (auto* w : {&fl_.grad_eps, &fl_.a_pv, &fl_.f_ext, &fl_.f_cpl}) grow(*w, n);
  for (std::size_t i = 0; i < n; ++i) {
    fl_.id.push_back(next_id_[0]++);
    fl_.x.emplace_back(x[3 * i], x[3 * i + 1], x[3 * i + 2]);
    fl_.v.push_back(v ? Vec3(v[3 * i], v[3 * i + 1], v[3 * i + 2]) : Vec3::Zero());
    fl_.a.push_back(Vec3::Zero());
    fl_.m.push_back(m[i]);
    fl_.rho.push_back(rho ? rho[i] : rho0);
    fl_.drho.push_back(0.0);
    fl_.h.push_back(state_ == State::Initialized && mdl_.h_const ? mdl_.h_uniform : 0.0);
    fl_.omega.push_back(1.0);
    if (!fl_.eps.empty()) fl_.eps.push_back(1.0);
    if (!fl_.grad_eps.empty()) fl_.grad_eps.push_back(Vec3::Zero());
    if (!fl_.a_pv.empty()) fl_.a_pv.push_back(Vec3::Zero());
    if (!fl_.f_ext.empty()) fl_.f_ext.push_back(Vec3::Zero());
    if (!fl_.f_cpl.empty()) fl_.f_cpl.push_back(Vec3::Zero());
  }
  return first;
}

Index Solver::add_walls(std::size_t n, const double* x, const double* m, const double* u) {
  require_state_not_failed(state_);
  if (n > 0 && (!x || !m)) throw Error(Status::SPHDEM_ERR_NULL, "walls: position and mass are required");
  for (std::size_t i = 0; i < n; ++i) {
    if (!finite3(x + 3 * i)) throw Error(Status::SPHDEM_ERR_RANGE, "wall particle " + std::to_string(i) + ": position is not finite");
    if (!(m[i] > 0) || !std::isfinite(m[i])) throw Error(Status::SPHDEM_ERR_RANGE, "wall particle " + std::to_string(i) + ": mass must be positive");
  }
  const bool after_init = state_ == State::Initialized && eff_.fluid;
  if (after_init && mdl_.h_const)
    for (std::size_t i = 0; i < n; ++i) check_constant_h(hfac_of(m[i]), "wall particle " + std::to_string(i));
  const Index first = next_id_[2];
  ++fluid_gen_;
  grow(wl_.id, n, true);
  grow(wl_.x, n, true);
  // the walls' velocities are held only once one of them moves (an empty u: all at rest)
  bool moving = !wl_.u.empty();
  for (std::size_t i = 0; u && !moving && i < 3 * n; ++i) moving = u[i] != 0.0;
  if (moving && wl_.u.empty()) wl_.u.assign(wl_.x.size(), Vec3::Zero());
  if (moving) grow(wl_.u, n, true);
  for (auto* w : {&wl_.m, &wl_.h, &wl_.P, &wl_.rho}) grow(*w, n, true);
  for (std::size_t i = 0; i < n; ++i) {
    wl_.id.push_back(next_id_[2]++);
    wl_.x.emplace_back(x[3 * i], x[3 * i + 1], x[3 * i + 2]);
    if (moving) wl_.u.push_back(u ? Vec3(u[3 * i], u[3 * i + 1], u[3 * i + 2]) : Vec3::Zero());
    wl_.m.push_back(m[i]);
    wl_.h.push_back(after_init ? (mdl_.h_const ? mdl_.h_uniform : hfac_of(m[i])) : 0.0);  // (initialize sets those added before it)
    wl_.P.push_back(0.0);
    wl_.rho.push_back(0.0);
  }
  return first;
}

Index Solver::add_grains(std::size_t n, const double* x, const double* v, const double* d,
                         const double* rho_p) {
  require_state_not_failed(state_);
  if (n > 0 && !x) throw Error(Status::SPHDEM_ERR_NULL, "grains: position is required");
  double d0 = 0, r0 = 0;
  if (n > 0 && !d) d0 = params_.real("constant/grainProperties/diameter");
  if (n > 0 && !rho_p) r0 = params_.real("constant/grainProperties/rho");
  for (std::size_t i = 0; i < n; ++i) {
    if (!finite3(x + 3 * i)) throw Error(Status::SPHDEM_ERR_RANGE, "grain " + std::to_string(i) + ": position is not finite");
    if (v && !finite3(v + 3 * i)) throw Error(Status::SPHDEM_ERR_RANGE, "grain " + std::to_string(i) + ": velocity is not finite");
    const double di = d ? d[i] : d0, ri = rho_p ? rho_p[i] : r0;
    if (!(di > 0) || !std::isfinite(di)) throw Error(Status::SPHDEM_ERR_RANGE, "grain " + std::to_string(i) + ": diameter must be positive");
    if (!(ri > 0) || !std::isfinite(ri)) throw Error(Status::SPHDEM_ERR_RANGE, "grain " + std::to_string(i) + ": density must be positive");
  }
  const Index first = next_id_[1];
  springs_to_cold();
  ++grain_gen_;  // the contact list no longer covers every grain
  grow(gr_.id, n, true);
  for (auto* w : {&gr_.x, &gr_.v, &gr_.a, &gr_.f_contact, &gr_.f_fluid, &gr_.f_drag}) grow(*w, n, true);
  for (auto* w : {&gr_.d, &gr_.rho_p, &gr_.m}) grow(*w, n, true);
  for (auto* w : {&gr_.eps, &gr_.shepard, &gr_.S, &gr_.t_drag}) grow(*w, n);
  for (auto* w : {&gr_.f_press, &gr_.uf, &gr_.f_ext, &gr_.f_am, &gr_.af, &gr_.f_lift, &gr_.w, &gr_.alpha, &gr_.torque}) grow(*w, n);
  grow(gr_.hist, n);
  for (std::size_t i = 0; i < n; ++i) {
    const double di = d ? d[i] : d0, ri = rho_p ? rho_p[i] : r0;
    gr_.id.push_back(next_id_[1]++);
    gr_.x.emplace_back(x[3 * i], x[3 * i + 1], x[3 * i + 2]);
    gr_.v.push_back(v ? Vec3(v[3 * i], v[3 * i + 1], v[3 * i + 2]) : Vec3::Zero());
    gr_.a.push_back(Vec3::Zero());
    gr_.d.push_back(di);
    gr_.rho_p.push_back(ri);
    gr_.m.push_back(ri * kPi * di * di * di / 6.0);
    gr_.f_contact.push_back(Vec3::Zero());
    gr_.f_fluid.push_back(Vec3::Zero());
    gr_.f_drag.push_back(Vec3::Zero());
    if (!gr_.eps.empty()) gr_.eps.push_back(1.0);
    if (!gr_.f_press.empty()) gr_.f_press.push_back(Vec3::Zero());
    if (!gr_.shepard.empty()) gr_.shepard.push_back(0.0);
    if (!gr_.uf.empty()) gr_.uf.push_back(Vec3::Zero());
    if (!gr_.S.empty()) gr_.S.push_back(0.0);
    if (!gr_.t_drag.empty()) gr_.t_drag.push_back(1e300);
    if (!gr_.f_ext.empty()) gr_.f_ext.push_back(Vec3::Zero());
    if (!gr_.f_am.empty()) gr_.f_am.push_back(Vec3::Zero());
    if (!gr_.af.empty()) gr_.af.push_back(Vec3::Zero());
    if (!gr_.f_lift.empty()) gr_.f_lift.push_back(Vec3::Zero());
    if (!gr_.w.empty()) gr_.w.push_back(Vec3::Zero());
    if (!gr_.alpha.empty()) gr_.alpha.push_back(Vec3::Zero());
    if (!gr_.torque.empty()) gr_.torque.push_back(Vec3::Zero());
    if (!gr_.hist.empty()) gr_.hist.emplace_back();
  }
  return first;
}

namespace {
template <class T>
void erase_marked(std::vector<T>& v, const std::vector<char>& kill) {
  if (v.empty()) return;
  std::size_t w = 0;
  for (std::size_t i = 0; i < v.size(); ++i)
    if (!kill[i]) v[w++] = v[i];
  v.resize(w);
}
}  // namespace

std::size_t Solver::remove(Phase ph, std::size_t n, const Index* ids) {
  require_state_not_failed(state_);
  if (n > 0 && !ids) throw Error(Status::SPHDEM_ERR_NULL, "remove: ids is NULL");
  std::vector<Index> want(ids, ids + n);
  std::sort(want.begin(), want.end());
  auto mark = [&](const std::vector<Index>& id) {
    std::vector<char> kill(id.size(), 0);
    for (std::size_t i = 0; i < id.size(); ++i)
      kill[i] = std::binary_search(want.begin(), want.end(), id[i]) ? 1 : 0;
    return kill;
  };
  std::size_t removed = 0;
  complete_backup(true);  // (lost particles are removed during a step)
  if (ph != Phase::Grain) ++fluid_gen_;
  if (ph == Phase::Fluid) {
    auto k = mark(fl_.id);
    removed = std::count(k.begin(), k.end(), 1);
    erase_marked(fl_.id, k); erase_marked(fl_.x, k); erase_marked(fl_.v, k); erase_marked(fl_.a, k);
    erase_marked(fl_.m, k); erase_marked(fl_.rho, k); erase_marked(fl_.drho, k); erase_marked(fl_.h, k);
    erase_marked(fl_.omega, k); erase_marked(fl_.eps, k); erase_marked(fl_.grad_eps, k); erase_marked(fl_.a_pv, k);
    erase_marked(fl_.f_ext, k); erase_marked(fl_.f_cpl, k);
  } else if (ph == Phase::Grain) {
    auto k = mark(gr_.id);
    removed = std::count(k.begin(), k.end(), 1);
    springs_to_cold();
    ++grain_gen_;
    erase_marked(gr_.id, k); erase_marked(gr_.x, k); erase_marked(gr_.v, k); erase_marked(gr_.a, k);
    erase_marked(gr_.d, k); erase_marked(gr_.m, k); erase_marked(gr_.rho_p, k);
    erase_marked(gr_.f_contact, k); erase_marked(gr_.f_fluid, k); erase_marked(gr_.f_drag, k);
    erase_marked(gr_.eps, k); erase_marked(gr_.f_press, k); erase_marked(gr_.shepard, k); erase_marked(gr_.uf, k);
    erase_marked(gr_.S, k); erase_marked(gr_.t_drag, k); erase_marked(gr_.f_ext, k);
    erase_marked(gr_.f_am, k); erase_marked(gr_.af, k); erase_marked(gr_.f_lift, k);
    erase_marked(gr_.w, k); erase_marked(gr_.alpha, k); erase_marked(gr_.torque, k); erase_marked(gr_.hist, k);
  } else {
    auto k = mark(wl_.id);
    removed = std::count(k.begin(), k.end(), 1);
    erase_marked(wl_.id, k); erase_marked(wl_.x, k); erase_marked(wl_.u, k); erase_marked(wl_.m, k);
    erase_marked(wl_.h, k); erase_marked(wl_.P, k); erase_marked(wl_.rho, k);
  }
  return removed;
}

// ---------------------------------------------------------------------------------------------
void Solver::resolve_effects() {
  const auto& list = params_.words("constant/physicsProperties/effects");
  eff_ = Effects();
  const bool autof = list.empty() || (list.size() == 1 && list[0] == "auto");
  if (autof) {
    if (!fl_.id.empty()) { eff_.fluid = eff_.viscosity = eff_.gravity = true; eff_.walls = !wl_.id.empty(); }
    if (!gr_.id.empty()) { eff_.grains = eff_.contacts = eff_.gravity = true; }
    if (!fl_.id.empty() && !gr_.id.empty()) eff_.coupling = eff_.drag = eff_.twoWay = true;
    if (params_.has("constant/physicsProperties/artificialViscosity/alpha")) eff_.artificialViscosity = true;
  } else {
    for (const auto& w : list) {
      if (w == "auto") throw Error(Status::SPHDEM_ERR_INPUT, "constant/physicsProperties/effects: 'auto' cannot be combined with other effects");
      if (w == "fluid") eff_.fluid = true;
      else if (w == "viscosity") eff_.viscosity = true;
      else if (w == "artificialViscosity") eff_.artificialViscosity = true;
      else if (w == "gravity") eff_.gravity = true;
      else if (w == "walls") eff_.walls = true;
      else if (w == "grains") eff_.grains = true;
      else if (w == "contacts") eff_.contacts = true;
      else if (w == "coupling") eff_.coupling = true;
      else if (w == "drag") eff_.drag = true;
      else if (w == "twoWay") eff_.twoWay = true;
      else if (w == "damping") eff_.damping = true;
      else if (w == "addedMass") eff_.addedMass = true;
      else if (w == "lift") eff_.lift = true;
      else if (w == "friction") eff_.friction = true;
      else if (w == "rollingResistance") eff_.rollingResistance = true;
    }
  }
  const std::string eff_at = params_.has("constant/physicsProperties/effects")
                                 ? params_.get("constant/physicsProperties/effects").origin
                                 : std::string("constant/physicsProperties");
  auto need = [&](bool cond, const char* what, const char* req) {
    if (cond) throw Error(Status::SPHDEM_ERR_INPUT, eff_at + ": keyword 'effects': effect '" + what + "' needs " + req);
  };
  need((eff_.viscosity || eff_.artificialViscosity || eff_.walls) && !eff_.fluid, "viscosity/artificialViscosity/walls", "'fluid'");
  need(eff_.damping && !eff_.fluid, "damping", "'fluid'");
  need(eff_.contacts && !eff_.grains, "contacts", "'grains'");
  need(eff_.coupling && !(eff_.fluid && eff_.grains), "coupling", "'fluid' and 'grains'");
  need(eff_.drag && !eff_.coupling, "drag", "'coupling'");
  need(eff_.twoWay && !eff_.coupling, "twoWay", "'coupling'");
  need((eff_.addedMass || eff_.lift) && !eff_.coupling, "addedMass/lift", "'coupling'");
  need((eff_.friction || eff_.rollingResistance) && !eff_.contacts, "friction/rollingResistance", "'contacts'");
  if (!fl_.id.empty() && !eff_.fluid)
    throw Error(Status::SPHDEM_ERR_INPUT, eff_at + ": keyword 'effects': fluid particles are present but the effect 'fluid' is not active");
  if (!gr_.id.empty() && !eff_.grains)
    throw Error(Status::SPHDEM_ERR_INPUT, eff_at + ": keyword 'effects': grains are present but the effect 'grains' is not active");
  if (!wl_.id.empty() && !eff_.walls)
    throw Error(Status::SPHDEM_ERR_INPUT, eff_at + ": keyword 'effects': wall particles are present but the effect 'walls' is not active");
}

void Solver::resolve_model() {
  const ParamStore& p = params_;
  Model m;
  // domain
  box_.lo = p.vector("constant/domain/min");
  box_.hi = p.vector("constant/domain/max");
  for (int ax = 0; ax < 3; ++ax)
    if (!(box_.hi[ax] > box_.lo[ax]))
      throw Error(Status::SPHDEM_ERR_INPUT, (params_.has("constant/domain/max") ? params_.get("constant/domain/max").origin : std::string("constant/domain")) +
                                                ": keyword 'max': max must exceed min along every axis");
  box_.periodic = {false, false, false};
  for (const auto& w : p.words("constant/domain/periodic")) box_.periodic[w[0] - 'x'] = true;
  m.remove_lost = p.word("constant/domain/lostParticles") == "remove";
  // numerics
  m.safety = p.real("system/sphSchemes/timeStep/safety");
  m.max_dt = p.real("system/controlDict/maxDeltaT");
  m.adjust_dt = p.boolean("system/controlDict/adjustTimeStep");
  m.fixed_dt = p.real("system/controlDict/deltaT");
  if (!m.adjust_dt && !(m.fixed_dt > 0))
    throw Error(Status::SPHDEM_ERR_INPUT, (p.has("system/controlDict/adjustTimeStep") ? p.get("system/controlDict/adjustTimeStep").origin : std::string("system/controlDict")) +
                                              ": keyword 'deltaT': adjustTimeStep is off, so deltaT must be positive");
  m.rho_ratio_min = p.real("system/sphSchemes/guard/densityRatioMin");
  m.rho_ratio_max = p.real("system/sphSchemes/guard/densityRatioMax");
  m.dt_collapse = p.real("system/sphSchemes/guard/dtCollapse");
  m.backup = p.boolean("system/sphSchemes/guard/backup");
  m.threads = static_cast<int>(p.integer("system/sphSchemes/parallel/threads"));
  m.learned_shares = p.word("system/sphSchemes/parallel/threadShares") == "measured";
  m.sort_interval = static_cast<int>(p.integer("system/sphSchemes/parallel/sortInterval"));
  m.grain_sort_spread = p.real("system/sphSchemes/parallel/grainSortSpread");
  m.contact_skin = p.real("system/sphSchemes/parallel/contactSkin");
  // (with coupling too: the grains' queries of the fluid's grid visit larger cells with the skin,
  // but in a periodic box the structure was rebuilt at every step anyway while a particle crossing
  // a face forced it, which it no longer does: FluidPacked::unwrap)
  m.fluid_skin = p.real("system/sphSchemes/parallel/neighbourSkin");
  if (eff_.gravity) m.g = p.vector("constant/g/value"); else m.g = Vec3::Zero();
  if (eff_.fluid) {
    m.kernel = p.word("system/sphSchemes/kernel") == "cubicSpline" ? KernelType::CubicSpline : KernelType::WendlandC2;
    m.rho0 = p.real("constant/transportProperties/rho");
    m.cs = p.real("constant/transportProperties/soundSpeed");
    m.gamma = p.real("constant/transportProperties/gamma");
    m.B = m.rho0 * m.cs * m.cs / m.gamma;
    m.hfac = p.real("system/sphSchemes/hFactor");
    m.h_const = p.word("system/sphSchemes/smoothingLength") == "constant";
    if (m.h_const && eff_.coupling)
      throw Error(Status::SPHDEM_ERR_INPUT, p.get("system/sphSchemes/smoothingLength").origin +
                                                ": keyword 'smoothingLength': constant is not available with coupling (the "
                                                "coupled fluid's h grows where the porosity is below 1): use variable");
    m.rho_trap = p.word("system/sphSchemes/densityIntegration") == "trapezoidal";
    if (m.rho_trap && !m.h_const)
      throw Error(Status::SPHDEM_ERR_INPUT, p.get("system/sphSchemes/densityIntegration").origin +
                                                ": keyword 'densityIntegration': trapezoidal needs smoothingLength "
                                                "constant (a variable h, and its grad-h term, are set from the density "
                                                "before the force pass): use endOfStep, or smoothingLength constant");
    m.maxCo = p.real("system/controlDict/maxCo");
    m.k_force = p.real("system/sphSchemes/timeStep/force");
    m.nu = p.real("constant/transportProperties/nu");
    m.mu = m.nu * m.rho0;
    if (eff_.viscosity) {
      m.visc = p.word("constant/physicsProperties/viscosity/model") == "monaghan" ? ViscModel::Monaghan : ViscModel::Morris;
      m.eta = p.real("system/sphSchemes/viscosityEta");
      m.k_visc = p.real("system/sphSchemes/timeStep/viscous");
    }
    if (eff_.damping) {
      m.damp_tau = p.real("constant/physicsProperties/damping/timeScale");
      m.damp_end = p.real("constant/physicsProperties/damping/endTime");
    }
    if (eff_.artificialViscosity) m.alpha_art = p.real("constant/physicsProperties/artificialViscosity/alpha");
    // The trapezoidal density predictor is not neutral for the acoustic rho-v pair as the
    // end-of-step drift is (its amplification per step is 1 + O((omega dt)^4)): without
    // dissipation an undamped column at rest blows up in about 3000 steps (v300's scene, NX = 10:
    // at t = 65 ms), with alpha = 0.05 its pressure error grows to 6 % in 80 ms; alpha = 0.1 and
    // 0.25 hold it at rest (v300 tests 0.1).
    if (m.rho_trap && !(m.alpha_art >= Model::kTrapezoidalMinAlpha)) {
      std::ostringstream o;
      o << p.get("system/sphSchemes/densityIntegration").origin
        << ": keyword 'densityIntegration': trapezoidal needs the artificialViscosity effect with alpha >= "
        << Model::kTrapezoidalMinAlpha << " (its density predictor lets acoustic modes grow unless they are damped; ";
      if (eff_.artificialViscosity) o << "constant/physicsProperties/artificialViscosity/alpha is " << m.alpha_art;
      else o << "the effects do not include artificialViscosity";
      o << "): use endOfStep";
      throw Error(Status::SPHDEM_ERR_INPUT, o.str());
    }
  }
  if (eff_.grains) {
    m.rigid = p.word("constant/grainProperties/motion") == "rigid";
    m.release_time = p.real("constant/grainProperties/releaseTime");
  }
  if (eff_.contacts) {
    m.contact = p.word("constant/physicsProperties/contacts/model") == "hertz" ? ContactModel::Hertz : ContactModel::Linear;
    if (m.contact == ContactModel::Hertz) {
      const double E = p.real("constant/physicsProperties/contacts/youngModulus");
      const double nu = p.real("constant/physicsProperties/contacts/poissonRatio");
      m.E_eff = E / (2.0 * (1.0 - nu * nu));
    } else {
      m.kn = p.real("constant/physicsProperties/contacts/stiffness");
    }
    if (eff_.friction) {
      m.mu_fric = p.real("constant/physicsProperties/contacts/friction/coefficient");
      m.kt_ratio = p.real("constant/physicsProperties/contacts/friction/stiffnessRatio");
    }
    if (eff_.rollingResistance) m.mu_roll = p.real("constant/physicsProperties/contacts/rollingResistance/coefficient");
    m.substeps = static_cast<int>(p.integer("system/sphSchemes/timeStep/demSubSteps"));
    if (m.substeps > 1 && m.rigid)
      throw Error(Status::SPHDEM_ERR_INPUT, p.get("system/sphSchemes/timeStep/demSubSteps").origin +
                                                ": keyword 'demSubSteps': sub-steps are not available for a rigid block (motion rigid)");
    const bool has_e = p.has("constant/physicsProperties/contacts/restitution");
    const bool has_b = p.has("constant/physicsProperties/contacts/damping");
    if (has_e && has_b)
      throw Error(Status::SPHDEM_ERR_INPUT, p.get("constant/physicsProperties/contacts/restitution").origin +
                                                ": keyword 'restitution': give either 'damping' or 'restitution', not both");
    m.restitution = has_e ? p.real("constant/physicsProperties/contacts/restitution") : -1.0;
    m.damping = p.real("constant/physicsProperties/contacts/damping");
    m.k_contact = p.real("system/sphSchemes/timeStep/contact");
    if (m.contact == ContactModel::Hertz && m.restitution < 0 && m.damping > 0)
      throw Error(Status::SPHDEM_ERR_INPUT, p.get("constant/physicsProperties/contacts/damping").origin +
                                                ": keyword 'damping': the Hertz model takes its damping from 'restitution'");
    for (const auto& name : p.names_under("constant/physicsProperties/contacts/planes")) {
      const std::string base = "constant/physicsProperties/contacts/planes/" + name;
      Model::Plane pl;
      pl.name = name;
      pl.p = p.vector(base + "/point");
      pl.n = p.vector(base + "/normal");
      if (!(pl.n.norm() > 0))
        throw Error(Status::SPHDEM_ERR_INPUT, base + "/normal: the normal must be non-zero");
      pl.n.normalize();
      m.planes.push_back(pl);
    }
  }
  if (eff_.coupling) {
    m.hc_constant = p.word("constant/physicsProperties/coupling/lengthModel") == "constant";
    m.eps_min = p.real("constant/physicsProperties/coupling/porosityMin");
    m.shepard_min = p.real("constant/physicsProperties/coupling/shepardMin");
    m.min_resolution = p.real("constant/physicsProperties/coupling/minResolution");
    if (m.hc_constant) {
      if (p.has("constant/physicsProperties/coupling/length")) {
        m.hc = p.real("constant/physicsProperties/coupling/length");
      } else {
        // the fluid h at eps = 1 (from the largest fluid particle mass), scaled for the packing
        double mmax = 0;
        for (double mm : fl_.m) mmax = std::max(mmax, mm);
        const double en = p.real("constant/physicsProperties/coupling/nominalPorosity");
        m.hc = m.hfac * std::cbrt(mmax / m.rho0) * std::pow(en, -1.0 / 3.0);
      }
    }
  }
  if (eff_.drag) {
    const std::string dm = p.word("constant/physicsProperties/drag/model");
    m.drag = dm == "diFelice" ? DragModel::DiFelice
             : dm == "schillerNaumann" ? DragModel::SchillerNaumann
             : dm == "ergunWenYu" ? DragModel::ErgunWenYu
             : dm == "beetstra" ? DragModel::Beetstra : DragModel::Stokes;
    m.drag_implicit = p.boolean("constant/physicsProperties/drag/implicit");
    if (m.drag_implicit && m.rigid)
      throw Error(Status::SPHDEM_ERR_INPUT, p.get("constant/physicsProperties/drag/implicit").origin +
                                                ": keyword 'drag/implicit': semi-implicit drag is not available for a rigid block (motion rigid)");
    m.k_drag = p.real("system/sphSchemes/timeStep/drag");
  }
  if (eff_.addedMass) {
    m.c_added = p.real("constant/physicsProperties/addedMass/coefficient");
    if (m.drag_implicit)
      throw Error(Status::SPHDEM_ERR_INPUT, p.get("constant/physicsProperties/drag/implicit").origin +
                                                ": keyword 'drag/implicit': semi-implicit drag is not available together with the effect 'addedMass'");
  }
  if (eff_.lift) m.lift_mei = p.boolean("constant/physicsProperties/lift/meiCorrection");
  mdl_ = m;
}

// smoothingLength constant: h = hFactor (m/rho_0)^(1/3) of every fluid and wall particle, which must
// be one value (particles of one mass); held for the run, with Omega = 1.
void Solver::set_constant_h() {
  mdl_.h_uniform = 0;
  const std::size_t nf = fl_.size();
  for (std::size_t i = 0; i < nf + wl_.size(); ++i) {
    const double h = hfac_of(i < nf ? fl_.m[i] : wl_.m[i - nf]);
    if (i == 0) mdl_.h_uniform = h;
    check_constant_h(h, i < nf ? "fluid particle id " + std::to_string(fl_.id[i]) : "wall particle id " + std::to_string(wl_.id[i - nf]));
  }
  std::fill(fl_.h.begin(), fl_.h.end(), mdl_.h_uniform);
  std::fill(wl_.h.begin(), wl_.h.end(), mdl_.h_uniform);
  std::fill(fl_.omega.begin(), fl_.omega.end(), 1.0);
}

double Solver::hfac_of(double mass) const { return mdl_.hfac * std::cbrt(mass / mdl_.rho0); }

void Solver::check_constant_h(double h, const std::string& who) const {
  if (std::abs(h - mdl_.h_uniform) <= 1e-12 * mdl_.h_uniform) return;
  std::ostringstream o;
  o << (params_.has("system/sphSchemes/smoothingLength") ? params_.get("system/sphSchemes/smoothingLength").origin
                                                          : std::string("system/sphSchemes"))
    << ": keyword 'smoothingLength': constant needs one smoothing length for every fluid and wall particle "
       "(particles of one mass), but "
    << who << " has h = hFactor (m/rho_0)^(1/3) = " << h << " m against " << mdl_.h_uniform
    << " m of the first particle: use variable";
  throw Error(Status::SPHDEM_ERR_INPUT, o.str());
}

void Solver::build_stages() {
  stages_.clear();
  for (SplitShares* sh : {&balance_.continuity, &balance_.momentum, &balance_.wall_velocity, &balance_.wall_pressure,
                          &balance_.contacts})
    sh->set_fixed(!mdl_.learned_shares);
  if (eff_.fluid && !mdl_.h_const) stages_.push_back({"fluid.smoothingLength", &Solver::stage_fluid_h});
  if (eff_.grains) stages_.push_back({"grains.pack", &Solver::stage_grain_pack});
  if (eff_.coupling) stages_.push_back({"coupling.porosity", &Solver::stage_fluid_porosity});
  if (eff_.fluid) {
    stages_.push_back({"fluid.pack", &Solver::stage_fluid_pack});
    if (mdl_.rho_trap) {
      // (the density predicted by the step: the pressure first, then the walls' velocities and
      // pressures in one pass, from the fluid's end-of-step estimates, which the force pass's
      // continuity term uses too)
      stages_.push_back({"fluid.eos", &Solver::stage_fluid_eos});
      if (eff_.walls) stages_.push_back({"walls.velocity+pressure", &Solver::stage_walls_both});
    } else {
      if (eff_.walls) stages_.push_back({"walls.velocity", &Solver::stage_walls_velocity});
      stages_.push_back({mdl_.h_const ? "fluid.continuity" : "fluid.continuity+gradh", &Solver::stage_fluid_continuity});
      stages_.push_back({"fluid.eos", &Solver::stage_fluid_eos});
      if (eff_.walls) stages_.push_back({"walls.pressure", &Solver::stage_walls_pressure});
    }
    std::string n = mdl_.rho_trap ? "fluid.continuity+momentum" : "fluid.momentum";
    if (eff_.viscosity) n += "+viscosity";
    if (eff_.artificialViscosity) n += "+artificialViscosity";
    stages_.push_back({n, &Solver::stage_fluid_forces});
  }
  if (eff_.contacts) {
    std::string n = "contacts";
    if (eff_.friction) n += "+friction";
    if (eff_.rollingResistance) n += "+rollingResistance";
    stages_.push_back({n, &Solver::stage_contacts});
  }
  if (eff_.coupling) {
    std::string n = "coupling.interpolate";
    if (eff_.drag) n += "+drag";
    if (eff_.lift) n += "+lift";
    if (eff_.addedMass) n += "+addedMass";
    stages_.push_back({n, &Solver::stage_coupling});
  }
  if (eff_.twoWay) stages_.push_back({"twoWay.reaction", &Solver::stage_reaction});
  stages_.push_back({"bodyForces", &Solver::stage_body_forces});
}

void Solver::initialize() {
  if (state_ == State::Failed) require_state_not_failed(state_);
  if (state_ != State::Created)
    throw Error(Status::SPHDEM_ERR_STATE, "initialize: the solver is already initialized");
  if (fl_.id.empty() && gr_.id.empty())
    throw Error(Status::SPHDEM_ERR_STATE, "initialize: no particles were added");
  resolve_effects();
  resolve_model();
  // optional fields the active effects need
  auto ensure = [](auto& v, std::size_t n, auto value) { if (v.size() != n) v.assign(n, value); };
  if (eff_.coupling) {
    ensure(fl_.eps, fl_.size(), 1.0);
    ensure(fl_.grad_eps, fl_.size(), Vec3::Zero().eval());
    ensure(fl_.a_pv, fl_.size(), Vec3::Zero().eval());
    ensure(gr_.f_press, gr_.size(), Vec3::Zero().eval());
    ensure(gr_.eps, gr_.size(), 1.0);
    ensure(gr_.shepard, gr_.size(), 0.0);
    ensure(gr_.uf, gr_.size(), Vec3::Zero().eval());
    ensure(gr_.S, gr_.size(), 0.0);
  }
  if (eff_.twoWay) ensure(fl_.f_cpl, fl_.size(), Vec3::Zero().eval());
  if (eff_.drag) ensure(gr_.t_drag, gr_.size(), 1e300);
  if (eff_.addedMass) {
    ensure(gr_.f_am, gr_.size(), Vec3::Zero().eval());
    ensure(gr_.af, gr_.size(), Vec3::Zero().eval());
  }
  if (eff_.lift) ensure(gr_.f_lift, gr_.size(), Vec3::Zero().eval());
  if (eff_.rotation()) {
    ensure(gr_.w, gr_.size(), Vec3::Zero().eval());
    ensure(gr_.alpha, gr_.size(), Vec3::Zero().eval());
    ensure(gr_.torque, gr_.size(), Vec3::Zero().eval());
  }
  if (eff_.friction) ensure(gr_.hist, gr_.size(), std::vector<ContactHistory>());
  // wall smoothing length: from the wall particle spacing implied by its mass
  for (std::size_t w = 0; w < wl_.size(); ++w) wl_.h[w] = hfac_of(wl_.m[w]);
  if (eff_.fluid && mdl_.h_const) set_constant_h();
  // particles must start inside the domain
  for (std::size_t i = 0; i < fl_.size(); ++i)
    for (int ax = 0; ax < 3; ++ax)
      if (fl_.x[i][ax] < box_.lo[ax] - 1e-12 * box_.length()[ax] || fl_.x[i][ax] > box_.hi[ax] + 1e-12 * box_.length()[ax]) {
        if (box_.periodic[ax]) continue;  // wrapped below
        std::ostringstream o;
        o << "fluid particle id " << fl_.id[i] << " at (" << fl_.x[i].transpose() << ") lies outside the domain box";
        throw Error(Status::SPHDEM_ERR_INPUT, o.str());
      }
  for (std::size_t i = 0; i < gr_.size(); ++i)
    for (int ax = 0; ax < 3; ++ax)
      if (!box_.periodic[ax] && (gr_.x[i][ax] < box_.lo[ax] || gr_.x[i][ax] > box_.hi[ax])) {
        std::ostringstream o;
        o << "grain id " << gr_.id[i] << " at (" << gr_.x[i].transpose() << ") lies outside the domain box";
        throw Error(Status::SPHDEM_ERR_INPUT, o.str());
      }
  wrap_periodic();
  build_stages();
  if (!restart_loaded_) {
    dt_pending_ = 0.0;
    if (eff_.coupling && params_.boolean("constant/physicsProperties/coupling/scaleInitialDensity")) {
      // the given densities are intrinsic: make them superficial with the porosity field itself
      if (static_cast<int>(scratch_.size()) < resolve_threads(mdl_.threads)) scratch_.resize(resolve_threads(mdl_.threads));
      stage_fluid_h();
      stage_grain_pack();
      stage_fluid_porosity();
      for (std::size_t i = 0; i < fl_.size(); ++i) {
        fl_.rho[i] *= fl_.eps[i];
        fl_.m[i] *= fl_.eps[i];
      }
      ++fluid_gen_;  // (the masses changed)
    }
    compute_forces();
    if (eff_.coupling) {
      // a grain larger than the fluid resolution allows is an input error of the unresolved model
      double hmin = 1e300;
      for (double h : fl_.h) hmin = std::min(hmin, h);
      for (std::size_t j = 0; j < gr_.size(); ++j)
        if (hmin / gr_.d[j] < mdl_.min_resolution) {
          std::ostringstream o;
          o << "grain id " << gr_.id[j] << ": diameter " << gr_.d[j] << " m exceeds what the fluid resolution allows (h = "
            << hmin << " m, h/d = " << hmin / gr_.d[j] << " < minResolution " << mdl_.min_resolution
            << "); the coupling model is unresolved: refine the grains or coarsen the fluid";
          throw Error(Status::SPHDEM_ERR_INPUT, o.str());
        }
    }
    check_state();
  } else {
    // state (including the accelerations of the last force evaluation) came from a checkpoint;
    // re-evaluating forces here would break the bitwise continuation. Only rebuild derived fields.
    dt_pending_ = 0.0;
  }
  state_ = State::Initialized;
}

// ---------------------------------------------------------------------------------------------
double Solver::stable_dt(std::string* limiter) const {
  double dt = std::numeric_limits<double>::infinity();
  std::string lim = "maxDeltaT";
  auto consider = [&](double v, const char* name) {
    if (v < dt) {
      dt = v;
      lim = name;
    }
  };
  if (eff_.fluid && !fl_.h.empty()) {
    double hmin = 1e300, amax_ratio = 0;  // max |a|/h
    const std::int64_t nf = static_cast<std::int64_t>(fl_.size());
    const int nt = threads_for(nf, resolve_threads(mdl_.threads));
#pragma omp parallel for schedule(static) num_threads(nt) reduction(min : hmin) reduction(max : amax_ratio)
    for (std::int64_t i = 0; i < nf; ++i) {
      hmin = std::min(hmin, fl_.h[i]);
      amax_ratio = std::max(amax_ratio, fl_.a[i].norm() / fl_.h[i]);
    }
    consider(mdl_.maxCo * hmin / mdl_.cs, "courant");
    if (eff_.viscosity && mdl_.nu > 0) {
      // The paper's Monaghan form is stiffer than Morris: measured on plane Poiseuille flow it is
      // unstable at the Morris limit and stable at half of it.
      const double kv = mdl_.visc == ViscModel::Monaghan ? 0.5 * mdl_.k_visc : mdl_.k_visc;
      consider(kv * hmin * hmin / mdl_.nu, "viscous");
    }
    if (amax_ratio > 0) consider(mdl_.k_force / std::sqrt(amax_ratio), "force");
    if (eff_.damping && t_ < mdl_.damp_end) consider(0.5 * mdl_.damp_tau, "damping");
  }
  if (eff_.contacts && !gr_.m.empty() && mdl_.contact == ContactModel::Hertz) {
    // Hertz: the stiffness grows with the overlap; take the larger of the overlap found in the last
    // evaluation and the one an impact at twice the largest grain speed reaches,
    // delta = (15 m* v^2 / (16 E* sqrt(R*)))^(2/5), for the smallest grain
    double mmin = 1e300, dmin = 1e300, vmax = 0;
    for (std::size_t j = 0; j < gr_.size(); ++j) {
      mmin = std::min(mmin, gr_.m[j]);
      dmin = std::min(dmin, gr_.d[j]);
      vmax = std::max(vmax, gr_.v[j].norm());
    }
    const double mred = 0.5 * mmin, R = 0.25 * dmin, v = 2.0 * vmax;
    const double d_imp = std::pow(15.0 * mred * v * v / (16.0 * mdl_.E_eff * std::sqrt(R)), 0.4);
    const double delta = std::max({d_imp, max_overlap_ * R, 1e-9 * R});
    const double k = 2.0 * mdl_.E_eff * std::sqrt(R * delta);
    consider(mdl_.k_contact * kPi * std::sqrt(mred / k) * mdl_.substeps, "contact");
  } else if (eff_.contacts && !gr_.m.empty()) {
    double mmin = 1e300;
    for (double m : gr_.m) mmin = std::min(mmin, m);
    const double mred = 0.5 * mmin;
    double beta = mdl_.damping;
    if (mdl_.restitution > 0) beta = 2.0 * restitution_damping_ratio(mdl_.restitution) * std::sqrt(mdl_.kn * mred);
    double w2 = mdl_.kn / mred - (beta / (2 * mred)) * (beta / (2 * mred));
    if (!(w2 > 0)) w2 = mdl_.kn / mred;
    if (mdl_.kn > 0) consider(mdl_.k_contact * kPi / std::sqrt(w2) * mdl_.substeps, "contact");
  }
  if (eff_.drag && !mdl_.drag_implicit && !gr_.t_drag.empty()) {
    double tmin = 1e300;
    for (double t : gr_.t_drag) tmin = std::min(tmin, t);
    consider(mdl_.k_drag * tmin, "drag");
  }
  dt *= mdl_.safety;
  // land a step exactly on the release of the grains, so that their motion starts at releaseTime
  if (eff_.grains && t_ < mdl_.release_time && mdl_.release_time - t_ < dt) {
    dt = mdl_.release_time - t_;
    lim = "releaseTime";
  }
  if (mdl_.max_dt < dt) {
    dt = mdl_.max_dt;
    lim = "maxDeltaT";
  }
  if (!std::isfinite(dt)) {
    dt = mdl_.max_dt < 1e299 ? mdl_.max_dt : 1e-3;
    lim = "maxDeltaT";
  }
  if (limiter) *limiter = lim;
  return dt;
}

double Solver::step_once(double dt) {
  require_state_not_failed(state_);
  if (state_ != State::Initialized) throw Error(Status::SPHDEM_ERR_STATE, "step: initialize the solver first");
  // (the last step's backup is not this one's: a failure before save_backup has made the new one
  // must not restore it)
  backup_.valid = false;
  const long long step_no = nstep_ + 1;
  const double t_start = t_;
  // what a std::exception other than the solver's own leaves: "out of memory" (or "internal error
  // (...)") in this step, and its status
  auto foreign = [&](const std::exception& e, std::ostringstream& m) {
    const bool oom = dynamic_cast<const std::bad_alloc*>(&e) != nullptr;
    m << (oom ? "out of memory" : "internal error (" + std::string(e.what()) + ")") << " in step " << step_no
      << " (t = " << t_start << ")";
    return oom ? Status::SPHDEM_ERR_MEMORY : Status::SPHDEM_ERR_INTERNAL;
  };
  const char* const untouched = ", before it changed the state: the step can be tried again";
  std::string lim;
  double dt_stable;
  try {
    ScopedTimer tdt(prof_["timeStep"]);
    dt_stable = stable_dt(&lim);
  } catch (std::bad_alloc& e) {
    std::ostringstream m;
    const Status st = foreign(e, m);
    throw Error(st, m.str() + untouched);
  }
  if (!(dt > 0)) {
    if (mdl_.adjust_dt) {
      dt = dt_stable;
    } else {
      dt = mdl_.fixed_dt;
      lim = "fixed";
    }
  } else {
    lim = dt < dt_stable ? "host" : lim;
  }
  if (dt_first_ == 0) dt_first_ = dt;
  const int nt = resolve_threads(mdl_.threads);
  bool touched = false;  // (whether the step has begun to change the state)
  try {
    const bool grains_move = eff_.grains && t_ >= mdl_.release_time;
    const bool sub = grains_move && eff_.contacts && mdl_.substeps > 1;
    const bool kick_grains = grains_move && !sub;
    // (the kick into the backup's arrays: where the force evaluation rewrites every grain's
    // contact force and, with rotation, angular acceleration and torque, so that the arrays
    // swapped out after the kick need no copy)
    const bool grain_kick = mdl_.backup && kick_grains && eff_.contacts && gr_.size() > 0;
    if (mdl_.backup) {
      ScopedTimer tb(prof_["backup"]);
      save_backup(grain_kick);
    }
    const double half = 0.5 * dt;
    std::optional<ScopedTimer> tm;  // (not a unique_ptr: the step allocates nothing)
    tm.emplace(prof_["integrate"]);
    // (nothing from here to the grains' swap below allocates: with grain_kick the backup holds the
    // fluid's state, and the grains' own arrays are the state until the swap makes them the backup)
    touched = true;
    const std::int64_t nf = static_cast<std::int64_t>(fl_.size());
    const std::int64_t ng = static_cast<std::int64_t>(gr_.size());
    const bool rot = eff_.rotation();
    // (one parallel region for both sets: each region's fork and join is a cost of its own). The
    // loops run over raw component arrays: through the vectors, every element reloaded the
    // vectors' data pointers from the solver (the stores might alias them) and the loops stayed
    // scalar (a 10k-grain bed on one thread: this stage 5.5 % of the step, 3.9 % vectorised).
    double vmax2 = 0;  // the fluid's largest drift speed (the neighbour structure's reuse bound)
    double* __restrict fv = vec_data(fl_.v);
    double* __restrict fx = vec_data(fl_.x);
    const double* __restrict fa = vec_data(fl_.a);
    const bool rho_trap = eff_.fluid && mdl_.rho_trap;
    double* __restrict frho = fl_.rho.data();
    const double* __restrict fdrho = fl_.drho.data();
    double* __restrict gv = vec_data(gr_.v);
    double* __restrict gx = vec_data(gr_.x);
    const double* __restrict ga = vec_data(gr_.a);
    double* __restrict gw = rot ? vec_data(gr_.w) : nullptr;
    const double* __restrict gal = rot ? vec_data(gr_.alpha) : nullptr;
    // where the kick writes the grains' new x, v, w: in place, or into the backup's arrays (then
    // swapped in, the old ones left as the backup); not restrict: in place they are gv, gx, gw
    // (based on them, so the writes through them are allowed)
    double* gvo = grain_kick ? vec_data(backup_.gr.v) : gv;
    double* gxo = grain_kick ? vec_data(backup_.gr.x) : gx;
    double* gwo = grain_kick && rot ? vec_data(backup_.gr.w) : gw;
    // the grains' periodic wrap in the same loop (one pass over their positions less): the first
    // step of wrap_periodic's loops; a grain that needs more is left to it (gredo)
    const bool gper = kick_grains && (box_.periodic[0] || box_.periodic[1] || box_.periodic[2]);
    const bool per[3] = {box_.periodic[0], box_.periodic[1], box_.periodic[2]};
    const double blo[3] = {box_.lo[0], box_.lo[1], box_.lo[2]}, bhi[3] = {box_.hi[0], box_.hi[1], box_.hi[2]};
    const double blen[3] = {bhi[0] - blo[0], bhi[1] - blo[1], bhi[2] - blo[2]};
    int gredo = 0;
#pragma omp parallel num_threads(threads_for(nf + (kick_grains ? ng : 0), nt)) reduction(max : vmax2) reduction(| : gredo)
    {
#pragma omp for schedule(static) nowait
      for (std::int64_t i = 0; i < nf; ++i) {
        double s2 = 0;
        for (int c = 0; c < 3; ++c) {
          const std::int64_t k = 3 * i + c;
          const double v = fv[k] + half * fa[k];
          fv[k] = v;
          fx[k] += dt * v;
          s2 += v * v;
        }
        vmax2 = std::max(vmax2, s2);
        if (rho_trap) frho[i] += dt * fdrho[i];  // (the prediction the force pass corrects)
      }
      if (gper) {
#pragma omp for schedule(static) nowait
        for (std::int64_t i = 0; i < ng; ++i) {
          for (int c = 0; c < 3; ++c) {
            const std::int64_t k = 3 * i + c;
            const double v = gv[k] + half * ga[k];
            gvo[k] = v;
            double x = gx[k] + dt * v;
            if (per[c]) {
              // while (x < lo) x += L; while (x >= hi) x -= L; (wrap_periodic) to one step each
              if (x < blo[c]) x += blen[c];
              if (x < blo[c]) gredo = 1;
              else {
                if (x >= bhi[c]) x -= blen[c];
                if (x >= bhi[c]) gredo = 1;
              }
            }
            gxo[k] = x;
          }
        }
      } else if (kick_grains) {
#pragma omp for simd schedule(static) nowait
        for (std::int64_t k = 0; k < 3 * ng; ++k) {
          const double v = gv[k] + half * ga[k];
          gvo[k] = v;
          gxo[k] = gx[k] + dt * v;
        }
      }
      if (kick_grains) {
        if (rot) {
#pragma omp for simd schedule(static) nowait
          for (std::int64_t k = 0; k < 3 * ng; ++k) gwo[k] = gw[k] + half * gal[k];
        }
      }
    }
    if (grain_kick) {
      GrainSet& b = backup_.gr;
      gr_.x.swap(b.x); gr_.v.swap(b.v); gr_.f_contact.swap(b.f_contact);
      if (rot) {
        gr_.w.swap(b.w); gr_.alpha.swap(b.alpha); gr_.torque.swap(b.torque);
      }
      backup_.valid = true;  // (from here: the springs' arrays below are sized, which may fail)
      if (backup_.springs_pending) {
        // the list's springs as they are become the backup's: the step's contact pass reads them
        // there and writes the list's arrays (sized here, their contents left)
        ContactList& cl = cl_;
        cl.spr.swap(backup_.spr); cl.pspr.swap(backup_.pspr); cl.son.swap(backup_.son); cl.pon.swap(backup_.pon);
        cl.spr.resize(backup_.spr.size()); cl.pspr.resize(backup_.pspr.size());
        cl.son.resize(backup_.son.size()); cl.pon.resize(backup_.pon.size());
      }
      backup_.valid = true;
    }
    if (!grains_move) {
      for (std::int64_t i = 0; i < ng; ++i) gr_.v[i].setZero();
      if (rot) for (std::int64_t i = 0; i < ng; ++i) gr_.w[i].setZero();
    }
    for (std::size_t w = 0; w < wl_.u.size(); ++w) {  // (no velocities held: all walls at rest)
      wl_.x[w] += dt * wl_.u[w];
      vmax2 = std::max(vmax2, wl_.u[w].squaredNorm());
    }
    fluid_drift_ += dt * std::sqrt(vmax2);
    tm.reset();
    if (sub) dem_substeps(dt);  // the grains' whole step, in sub-steps under their contacts
    t_ += dt;
    ++nstep_;
    {
      ScopedTimer tw(prof_["integrate"]);
      wrap_periodic(!gper || gredo != 0);
    }
    if (nstep_ % mdl_.sort_interval == 0) sort_particles();
    dt_pending_ = dt;
    contact_dt_ = sub ? 0.0 : (grains_move ? dt : 0.0);
    grains_done_ = sub;
    const bool grains_move_now = eff_.grains && t_ >= mdl_.release_time;
    const bool kick_grains_now = grains_move_now && kick_grains;
    // the grains' second half-kick and the guard's test of their state in the body forces' pass
    // (where every grain's acceleration is its own: not a rigid block)
    fused_.half = kick_grains_now && !mdl_.rigid ? half : 0.0;
    fused_.checked = false;
    struct FusedOff {  // (off again however the step ends: no later evaluation may kick)
      FusedKick& f;
      ~FusedOff() { f.half = 0; f.checked = false; }
    } fused_off{fused_};
    compute_forces();
    grains_done_ = false;
    tm.emplace(prof_["integrate"]);
    const bool kick2_grains = kick_grains_now && !(fused_.half > 0);
    // (the re-sort may have moved the arrays: their data pointers again)
    fv = vec_data(fl_.v);
    fa = vec_data(fl_.a);
    gv = vec_data(gr_.v);
    ga = vec_data(gr_.a);
    gw = rot ? vec_data(gr_.w) : nullptr;
    gal = rot ? vec_data(gr_.alpha) : nullptr;
#pragma omp parallel num_threads(threads_for(nf + (kick2_grains ? ng : 0), nt))
    {
#pragma omp for simd schedule(static) nowait
      for (std::int64_t k = 0; k < 3 * nf; ++k) fv[k] += half * fa[k];
      if (kick2_grains) {
#pragma omp for simd schedule(static) nowait
        for (std::int64_t k = 0; k < 3 * ng; ++k) gv[k] += half * ga[k];
        if (rot) {
#pragma omp for simd schedule(static) nowait
          for (std::int64_t k = 0; k < 3 * ng; ++k) gw[k] += half * gal[k];
        }
      }
    }
    tm.reset();
    info_.dt = dt;
    info_.limiter = lim;
    info_.mean_neighbours = fl_.size() == 0 ? 0.0 : neighbour_sum_ / static_cast<double>(fl_.size());
    check_state();
  } catch (NumericError& e) {
    failure_ = e.what();
    if (mdl_.backup && backup_.valid) restore_backup();
    state_ = State::Failed;
    throw;
  } catch (Error& e) {
    failure_ = e.what();
    if (mdl_.backup && backup_.valid) restore_backup();
    state_ = State::Failed;
    throw;
  } catch (std::exception& e) {
    // an allocation that failed (or another library's error) part-way through the step: the
    // state before it back where the guard keeps one (restoring allocates little, and may fail too)
    std::ostringstream m;
    const Status st = foreign(e, m);
    if (!touched) {  // (in the guard's backup: the state is as it was)
      backup_.springs_pending = false;  // (the list's springs were not taken over: that is the kick's)
      throw Error(st, m.str() + untouched);
    }
    bool restored = false;
    if (mdl_.backup && backup_.valid) {
      try {
        restore_backup();
        restored = true;
      } catch (std::exception&) {
      }
    }
    m << (restored ? ": the state before the step was restored" : ": the state is the step's, part-way");
    failure_ = m.str();
    state_ = State::Failed;
    throw Error(st, failure_);
  }
  return dt;
}

long long Solver::advance(double dt_host) {
  require_state_not_failed(state_);
  if (state_ != State::Initialized) throw Error(Status::SPHDEM_ERR_STATE, "step: initialize the solver first");
  if (!(dt_host > 0) || !std::isfinite(dt_host)) throw Error(Status::SPHDEM_ERR_RANGE, "step: dt_host must be positive and finite");
  const double t_end = t_ + dt_host;
  long long n = 0;
  while (t_ < t_end) {
    double dt = mdl_.adjust_dt ? stable_dt() : mdl_.fixed_dt;
    const double remaining = t_end - t_;
    if (dt >= remaining) dt = remaining;
    else if (dt > 0.5 * remaining) dt = 0.5 * remaining;  // avoid a tiny last step
    step_once(dt);
    ++n;
    if (t_end - t_ <= 1e-12 * std::abs(t_end)) { t_ = t_end; break; }
  }
  return n;
}

void Solver::reserve_scratch(const CellGrid& grid) {
  const int nt = resolve_threads(mdl_.threads);
  if (static_cast<int>(scratch_.size()) < nt) scratch_.resize(nt);
  const std::size_t m = static_cast<std::size_t>(grid.max_candidates());
  for (NeighbourScratch& nb : scratch_) nb.ensure(m);
}

// ---------------------------------------------------------------------------------------------
void Solver::compute_forces() {
  const int nt = resolve_threads(mdl_.threads);
  if (static_cast<int>(scratch_.size()) < nt) scratch_.resize(nt);
  for (const Stage& s : stages_) {
    ScopedTimer tm(prof_[s.name]);
    (this->*s.fn)();
  }
}

void Solver::wrap_periodic(bool grains) {
  if (!box_.periodic[0] && !box_.periodic[1] && !box_.periodic[2]) return;
  const Vec3 L = box_.length();
  const int nt = resolve_threads(mdl_.threads);
  // (the box in locals and the positions as a raw array: through the vector and the box members
  // every element reloaded them)
  const bool per[3] = {box_.periodic[0], box_.periodic[1], box_.periodic[2]};
  const double lo[3] = {box_.lo[0], box_.lo[1], box_.lo[2]}, hi[3] = {box_.hi[0], box_.hi[1], box_.hi[2]};
  const double len[3] = {L[0], L[1], L[2]};
  // Wraps xs into the box. U (or null): per particle, the shift code (FluidPacked::shift_code) of
  // the box lengths it has been wrapped by since the fluid's build, updated. Returns 1 if any
  // particle moved, | 2 if a code would leave -1 ... 1 on an axis (crossed twice the same way).
  // A particle more than a few box lengths out is moved back by the whole number of lengths at
  // once (a host's position far out; the old loop, a length at a time, never ended for one thrown
  // out by a blow-up, where x - L == x); one more than 2^31 lengths out, or that the shift does not
  // place in the box, is the step's failure: 'far', the lowest such index.
  std::int64_t far = std::numeric_limits<std::int64_t>::max();
  auto wrap = [&](std::vector<Vec3>& xs, std::uint8_t* __restrict U) {
    const std::int64_t n = static_cast<std::int64_t>(xs.size());
    double* __restrict X = vec_data(xs);
    int flags = 0;
    std::int64_t bad = std::numeric_limits<std::int64_t>::max();
#pragma omp parallel for schedule(static) num_threads(threads_for(n, nt)) reduction(| : flags) reduction(min : bad)
    for (std::int64_t i = 0; i < n; ++i) {
      int u[3] = {0, 0, 0};
      bool mv = false, jump = false;
      for (int ax = 0; ax < 3; ++ax) {
        if (!per[ax]) continue;
        double& x = X[3 * i + ax];
        if (x < lo[ax] - 4.0 * len[ax] || x >= hi[ax] + 4.0 * len[ax]) {
          // (more than 2^31 box lengths out, the position no longer resolves the box: whether the
          // shift lands in it depends on the rounding, FMA or not; such a jump fails the step)
          const double lengths = std::floor((x - lo[ax]) / len[ax]);
          if (!(std::abs(lengths) < 2147483648.0)) {
            bad = std::min(bad, i);
            continue;
          }
          x -= lengths * len[ax];
          jump = mv = true;
          int k = 0;
          while (x < lo[ax] && k++ < 2) x += len[ax];
          while (x >= hi[ax] && k++ < 4) x -= len[ax];
          if (!(x >= lo[ax] && x < hi[ax])) bad = std::min(bad, i);
          continue;
        }
        while (x < lo[ax]) { x += len[ax]; --u[ax]; mv = true; }
        while (x >= hi[ax]) { x -= len[ax]; ++u[ax]; mv = true; }
      }
      if (!mv) continue;
      flags |= 1;
      if (jump) {
        flags |= 2;  // (no shift code for it: the fluid's structure is rebuilt)
        continue;
      }
      if (!U) continue;
      bool in = true;
      for (int ax = 0; ax < 3; ++ax) {
        u[ax] += FluidPacked::shift_axis(U[i], ax);
        in = in && u[ax] >= -1 && u[ax] <= 1;
      }
      if (in) U[i] = FluidPacked::shift_code(u[0], u[1], u[2]);
      else flags |= 2;
    }
    far = bad;
    return flags;
  };
  // The fluid's neighbour structure, if it may be reused, keeps each particle's slots where they
  // were (their positions continue across the face: FluidPacked::unwrap); any other state of it
  // (stale, no skin, a particle that crossed twice the same way) is rebuilt at the next step.
  FluidPacked& p = fp_;
  const bool track = p.skin > 0 && p.built_gen == fluid_gen_ && p.owned_slot.size() == fl_.size() &&
                     p.unwrap.size() == fl_.size();
  const int f = wrap(fl_.x, track ? p.unwrap.data() : nullptr);
  if (f & (track ? 2 : 1)) ++fluid_gen_;  // (untracked: the fluid pack's images follow their sources)
  if (track && (f & 1)) p.wrapped = true;
  auto thrown = [&](const char* what, Index id, const Vec3& x, const Vec3& v) {
    std::ostringstream o;
    o << "t = " << t_ << ", step " << nstep_ << ": " << what << " id " << id << " was moved to (" << x.transpose()
      << "), too far beyond the periodic box to be wrapped into it, with velocity (" << v.transpose() << ") m/s";
    throw NumericError(o.str());
  };
  if (far < static_cast<std::int64_t>(fl_.size())) thrown("fluid particle", fl_.id[far], fl_.x[far], fl_.v[far]);
  if (!grains) return;
  wrap(gr_.x, nullptr);
  if (far < static_cast<std::int64_t>(gr_.size())) thrown("grain", gr_.id[far], gr_.x[far], gr_.v[far]);
}

namespace {
// v[i] = v[order[i]] through a scratch vector (which may be longer than v and keeps its length);
// the result is copied back, so v keeps its buffer.
template <class T, class Order>
void permute_via(std::vector<T>& v, const Order& order, std::vector<T>& scratch, int nt) {
  if (v.empty()) return;
  if (scratch.size() < v.size()) scratch.resize(v.size());
  const std::int64_t n = static_cast<std::int64_t>(order.size());
  T* __restrict s = scratch.data();
  T* __restrict w = v.data();
#pragma omp parallel num_threads(threads_for(n, nt))
  {
#pragma omp for schedule(static)
    for (std::int64_t i = 0; i < n; ++i) s[i] = w[order[i]];
#pragma omp for schedule(static)
    for (std::int64_t i = 0; i < n; ++i) w[i] = s[i];
  }
}
// The same for vectors, one component at a time through a scalar scratch (the fluid's re-sort
// borrows the pack's arrays, which hold no vectors).
template <class Order>
void permute_via_components(std::vector<Vec3>& v, const Order& order, std::vector<double>& scratch, int nt) {
  if (v.empty()) return;
  if (scratch.size() < v.size()) scratch.resize(v.size());
  const std::int64_t n = static_cast<std::int64_t>(order.size());
  double* __restrict s = scratch.data();
  double* __restrict w = vec_data(v);
#pragma omp parallel num_threads(threads_for(n, nt))
  for (int d = 0; d < 3; ++d) {
#pragma omp for schedule(static)
    for (std::int64_t i = 0; i < n; ++i) s[i] = w[3 * static_cast<std::int64_t>(order[i]) + d];
#pragma omp for schedule(static)
    for (std::int64_t i = 0; i < n; ++i) w[3 * i + d] = s[i];
  }
}
// The same into a new buffer (the elements are moved: the grains' spring lists are not copied).
template <class T>
void permute(std::vector<T>& v, const std::vector<std::int32_t>& order, int nt) {
  if (v.empty()) return;
  std::vector<T> tmp(order.size());
  const std::int64_t n = static_cast<std::int64_t>(order.size());
#pragma omp parallel for schedule(static) num_threads(threads_for(n, nt))
  for (std::int64_t i = 0; i < n; ++i) tmp[i] = std::move(v[order[i]]);
  v.swap(tmp);
}
}  // namespace

namespace {
// Spreads the low 21 bits of v so that two zero bits separate each (for a 3-D Morton key).
inline std::uint64_t spread3(std::uint64_t v) {
  v &= 0x1fffff;
  v = (v | v << 32) & 0x1f00000000ffffULL;
  v = (v | v << 16) & 0x1f0000ff0000ffULL;
  v = (v | v << 8) & 0x100f00f00f00f00fULL;
  v = (v | v << 4) & 0x10c30c30c30c30c3ULL;
  v = (v | v << 2) & 0x1249249249249249ULL;
  return v;
}
// The points in the Z-order (Morton) of cells of size 'cell', ties kept in their current order:
// neighbours in all three directions stay close in memory, where a row-by-row order puts the
// cells above and below a whole layer away (for the grains' contact loop, a layer of a wide bed is
// larger than the core's cache).
// Returns false, and leaves order empty, where fewer than a fraction 'tolerance' of the points are
// out of that order already (a key below the one before it), or where fewer than a fraction
// 'scattered' of them lie farther than three cells from the point before them in memory: the
// order then still keeps neighbours close in memory, which is what it is for. (A bed falling or
// settling leaves the curve's order, its grains crossing cells, but keeps its neighbours: 2000
// steps of a 50k bed falling from a lattice brought 19 % of its grains out of order and 2.4 % more
// than three cells from the one before them, against 5.1 % on a bed just sorted and 99.7 % in a
// random order, which made the step 26 % slower.)
// nt: threads for the keys and the test (the order does not depend on it).
bool morton_order(const std::vector<Vec3>& x, double cell, std::vector<std::int32_t>& order, double tolerance,
                  double scattered, int nt) {
  const std::int64_t n = static_cast<std::int64_t>(x.size());
  const double* __restrict X = vec_data(x);
  double l0 = X[0], l1 = X[1], l2 = X[2];
  std::int64_t bad = n, descents = 0, far = 0;
  const int t = threads_for(n, nt);
#pragma omp parallel for schedule(static) num_threads(t) reduction(min : l0, l1, l2, bad)
  for (std::int64_t i = 0; i < n; ++i) {
    const double a = X[3 * i], b = X[3 * i + 1], c = X[3 * i + 2];
    if (!(std::isfinite(a) && std::isfinite(b) && std::isfinite(c))) bad = std::min(bad, i);
    l0 = std::min(l0, a);
    l1 = std::min(l1, b);
    l2 = std::min(l2, c);
  }
  if (bad < n) throw NumericError("grain " + std::to_string(bad) + ": position not finite (NaN or inf) while re-sorting the grains");
  const double lo[3] = {l0, l1, l2};
  const double inv = 1.0 / cell;
  std::vector<std::pair<std::uint64_t, std::int32_t>> key(static_cast<std::size_t>(n));
  auto key_of = [&](std::int64_t i) {
    std::uint64_t k = 0;
    for (int ax = 0; ax < 3; ++ax) {
      const double c = std::floor((X[3 * i + ax] - lo[ax]) * inv);
      const std::uint64_t ci = c < 0 ? 0 : (c > 2097151.0 ? 2097151u : static_cast<std::uint64_t>(c));
      k |= spread3(ci) << ax;
    }
    return k;
  };
#pragma omp parallel num_threads(t)
  {
#pragma omp for schedule(static)
    for (std::int64_t i = 0; i < n; ++i) key[i] = {key_of(i), static_cast<std::int32_t>(i)};
    const double far2 = 9.0 * cell * cell;
#pragma omp for schedule(static) reduction(+ : descents, far)
    for (std::int64_t i = 1; i < n; ++i) {
      descents += key[i].first < key[i - 1].first;
      const double a = X[3 * i] - X[3 * i - 3], b = X[3 * i + 1] - X[3 * i - 2], c = X[3 * i + 2] - X[3 * i - 1];
      far += a * a + b * b + c * c > far2;
    }
  }
  if (static_cast<double>(descents) < tolerance * static_cast<double>(n) ||
      static_cast<double>(far) < scattered * static_cast<double>(n)) {
    order.clear();
    return false;
  }
  std::sort(key.begin(), key.end());
  order.resize(static_cast<std::size_t>(n));
  for (std::int64_t i = 0; i < n; ++i) order[i] = key[i].second;
  return true;
}
}  // namespace

void Solver::sort_particles() {
  ScopedTimer tm(prof_["sort"]);
  const int nt = resolve_threads(mdl_.threads);
  complete_backup(false);  // (the fluid's permutation is kept below instead of its ids and masses)
  // Cell key from the current state only (so a restart sorts identically).
  if (!fl_.x.empty()) {
    ++fluid_gen_;  // (new indices; and the pack's grid and order serve as scratch below)
    double hmax = 0;
    if (mdl_.h_const) hmax = mdl_.h_uniform;
    else for (std::size_t i = 0; i < fl_.size(); ++i) hmax = std::max(hmax, mdl_.hfac * std::cbrt(fl_.m[i] / fl_.rho[i]));
    // The fluid's neighbour packing is rebuilt from scratch after a re-sort, so its grid, its
    // arrays and the room of its masks serve as the sort's scratch (the peak memory of a large run
    // was set by the re-sort's copies): the masks are freed first, the order and the cells
    // allocated in their room and freed after the permutation.
    FluidPacked& p = fp_;
    p.free_masks();  // (the next pack builds them anew; the grid's scratch takes their room)
    clip_grid(p.grid);
    p.grid.build(fl_.x, 2 * hmax, p.order, 1, resolve_threads(mdl_.threads));
    const big_vector<std::int32_t>& order = p.order;
    // (the mask offsets are rebuilt by the next pack, which invalidates the masks: 64-bit scratch)
    if (mdl_.backup && backup_.valid && !backup_.fl_sorted) {
      backup_.fl_order.assign(order.begin(), order.begin() + static_cast<std::ptrdiff_t>(fl_.size()));
      backup_.fl_sorted = true;
    }
    permute_via(fl_.id, order, p.cmask_at, nt);
    std::vector<double>& sd = p.pterm;  // (not p.h, p.ih: smoothingLength constant leaves them empty)
    permute_via_components(fl_.x, order, sd, nt); permute_via_components(fl_.v, order, sd, nt); permute_via_components(fl_.a, order, sd, nt);
    permute_via(fl_.m, order, sd, nt); permute_via(fl_.rho, order, sd, nt); permute_via(fl_.drho, order, sd, nt);
    permute_via(fl_.h, order, sd, nt); permute_via(fl_.omega, order, sd, nt);
    permute_via(fl_.eps, order, sd, nt); permute_via_components(fl_.grad_eps, order, sd, nt); permute_via_components(fl_.a_pv, order, sd, nt);
    permute_via_components(fl_.f_ext, order, sd, nt); permute_via_components(fl_.f_cpl, order, sd, nt);
    release(p.order);  // (scratch: the next pack builds its own)
    release(p.grid.cell_of);
  }
  if (!gr_.x.empty()) {
    double dmax = 0;
    for (double d : gr_.d) dmax = std::max(dmax, d);
    std::vector<std::int32_t> order;
    // a bed at rest keeps its order: while fewer than 2 % of the grains are out of the curve's
    // order (a key below the one before it), or fewer than a fraction grainSortSpread (10 %) lie
    // more than three cells from the grain before them, the permutation of two dozen arrays and of
    // the contact list is not worth its cost (on a 50k bed, two threads, about 8 ms, five steps'
    // contact passes; the decision depends on the state only: a restart makes the same)
    if (!morton_order(gr_.x, dmax, order, 0.02, mdl_.grain_sort_spread, resolve_threads(mdl_.threads))) return;
    ++grain_resorts_;
    // through one scratch array per type (a new buffer per array and re-sort fragmented the heap of
    // a long run: its peak memory grew with the number of re-sorts)
    std::vector<Vec3>& sv = cl_.r_v3;
    std::vector<double>& sd = gpc_.bx;
    std::vector<Index>& si = cl_.old_pid;
    permute_via(gr_.id, order, si, nt); permute_via(gr_.x, order, sv, nt); permute_via(gr_.v, order, sv, nt); permute_via(gr_.a, order, sv, nt);
    permute_via(gr_.d, order, sd, nt); permute_via(gr_.m, order, sd, nt); permute_via(gr_.rho_p, order, sd, nt);
    permute_via(gr_.f_contact, order, sv, nt); permute_via(gr_.f_fluid, order, sv, nt); permute_via(gr_.f_drag, order, sv, nt);
    permute_via(gr_.eps, order, sd, nt); permute_via(gr_.f_press, order, sv, nt); permute_via(gr_.shepard, order, sd, nt); permute_via(gr_.uf, order, sv, nt);
    permute_via(gr_.S, order, sd, nt); permute_via(gr_.t_drag, order, sd, nt); permute_via(gr_.f_ext, order, sv, nt);
    permute_via(gr_.f_am, order, sv, nt); permute_via(gr_.af, order, sv, nt); permute_via(gr_.f_lift, order, sv, nt);
    permute_via(gr_.w, order, sv, nt); permute_via(gr_.alpha, order, sv, nt); permute_via(gr_.torque, order, sv, nt);
    permute(gr_.hist, order, nt);
    std::vector<Vec3>().swap(sv);  // (scratch: freed, see remap_contact_list)
    std::vector<Index>().swap(si);
    remap_contact_list(order);  // after the permutation: the list's other side is keyed by the new ids
  }
}

namespace {
// bytes [0, n) of src to dst with stores that bypass the caches (x86-64: SSE2 non-temporal
// stores, which every x86-64 has), elsewhere memcpy
void stream_bytes(unsigned char* __restrict dst, const unsigned char* __restrict src, std::size_t n) {
#if defined(__x86_64__) || defined(_M_X64)
  const std::size_t head = std::min(n, (16 - reinterpret_cast<std::uintptr_t>(dst) % 16) % 16);
  std::memcpy(dst, src, head);
  std::size_t k = head;
  for (; k + 64 <= n; k += 64) {
    const __m128i a = _mm_loadu_si128(reinterpret_cast<const __m128i*>(src + k));
    const __m128i b = _mm_loadu_si128(reinterpret_cast<const __m128i*>(src + k + 16));
    const __m128i c = _mm_loadu_si128(reinterpret_cast<const __m128i*>(src + k + 32));
    const __m128i e = _mm_loadu_si128(reinterpret_cast<const __m128i*>(src + k + 48));
    _mm_stream_si128(reinterpret_cast<__m128i*>(dst + k), a);
    _mm_stream_si128(reinterpret_cast<__m128i*>(dst + k + 16), b);
    _mm_stream_si128(reinterpret_cast<__m128i*>(dst + k + 32), c);
    _mm_stream_si128(reinterpret_cast<__m128i*>(dst + k + 48), e);
  }
  std::memcpy(dst + k, src + k, n - k);
  _mm_sfence();
#else
  std::memcpy(dst, src, n);
#endif
}

}  // namespace

// A batch of copies dst = src run in one parallel region (the per-step backup is a memory copy of
// the whole state, some twenty arrays: one region for each cost a bed of 10k grains a tenth of its
// step at 2 threads in fork-joins and waits). The threads split the concatenated bytes in whole
// cache lines. The backup is written every step and read only after a failure: the arrays of
// 256 KiB and more are written past the caches, so that they cost no read of their old lines and
// do not evict what the step works on (a bed of 50k grains copies seven vectors per grain, 8.4 MB,
// and its springs every step). Fixed capacity: no allocation in the step.
struct CopyBatch {
  struct Job {
    unsigned char* d;
    const unsigned char* s;
    std::size_t n;
  };
  std::array<Job, 64> jobs;
  std::size_t count = 0, bytes = 0;
  int nt = 1;
  explicit CopyBatch(int threads) : nt(threads) {}
  CopyBatch(const CopyBatch&) = delete;
  CopyBatch& operator=(const CopyBatch&) = delete;
  template <class T>
  void add(std::vector<T>& dst, const std::vector<T>& src) {
    // (Eigen's fixed-size vectors are three doubles, copied by memcpy as safely as a double, though
    // their copy constructor makes them formally not trivially copyable)
    static_assert(std::is_trivially_copyable_v<T> || std::is_same_v<T, Vec3>, "CopyBatch: a memory copy");
    dst.resize(src.size());
    const std::size_t n = src.size() * sizeof(T);
    if (n == 0) return;
    if (count == jobs.size()) run();
    jobs[count++] = {reinterpret_cast<unsigned char*>(dst.data()), reinterpret_cast<const unsigned char*>(src.data()), n};
    bytes += n;
  }
  void run() {
    if (count == 0) return;
    constexpr std::size_t kStream = std::size_t{1} << 18;
    auto copy_part = [this](std::size_t b, std::size_t e) {  // bytes [b, e) of the concatenation
      std::size_t o = 0;
      for (std::size_t j = 0; j < count && o < e; o += jobs[j].n, ++j) {
        const std::size_t lo = std::max(b, o), hi = std::min(e, o + jobs[j].n);
        if (lo >= hi) continue;
        if (jobs[j].n >= kStream) stream_bytes(jobs[j].d + (lo - o), jobs[j].s + (lo - o), hi - lo);
        else std::memcpy(jobs[j].d + (lo - o), jobs[j].s + (lo - o), hi - lo);
      }
    };
    const int t = bytes >= 16384 ? nt : 1;
    if (t < 2) {
      copy_part(0, bytes);
    } else {
#pragma omp parallel num_threads(t)
      {
        const std::size_t nth = static_cast<std::size_t>(omp_threads()), me = static_cast<std::size_t>(omp_thread());
        // each thread copies the same fraction of every array (whole lines), the part that the
        // particle loops' static split gives it: a split of the concatenated bytes had one core
        // read all of some arrays, and the other core's next writes to its half of them waited on
        // those lines (a 10k-grain bed on two threads: the kick after the backup took 63 us
        // instead of 30)
        std::size_t o = 0;
        for (std::size_t j = 0; j < count; o += jobs[j].n, ++j) {
          const std::size_t n = jobs[j].n;
          const std::size_t b = std::min(n, (n / nth * me + 63) / 64 * 64);
          const std::size_t e = me + 1 == nth ? n : std::min(n, (n / nth * (me + 1) + 63) / 64 * 64);
          if (b < e) copy_part(o + b, o + e);
        }
      }
    }
    count = 0;
    bytes = 0;
  }
};


void Solver::backup_constant_fields(CopyBatch& c) {
  GrainSet& g = backup_.gr;
  c.add(g.id, gr_.id); c.add(g.d, gr_.d); c.add(g.m, gr_.m); c.add(g.rho_p, gr_.rho_p);
  c.add(g.f_ext, gr_.f_ext);
}

void Solver::backup_coupling_fields(CopyBatch& c) {
  GrainSet& g = backup_.gr;
  c.add(g.f_fluid, gr_.f_fluid); c.add(g.f_drag, gr_.f_drag);
  c.add(g.f_press, gr_.f_press); c.add(g.eps, gr_.eps); c.add(g.shepard, gr_.shepard);
  c.add(g.uf, gr_.uf); c.add(g.S, gr_.S); c.add(g.t_drag, gr_.t_drag);
  c.add(g.f_am, gr_.f_am); c.add(g.f_lift, gr_.f_lift); c.add(g.af, gr_.af);
}

// A partial backup becomes a full one (before a re-sort or a removal changes what it left out).
// fluid_ids: the fluid's ids and masses as well (a removal; a re-sort keeps its permutation).
void Solver::complete_backup(bool fluid_ids) {
  if (!(mdl_.backup && backup_.valid)) return;
  CopyBatch c(resolve_threads(mdl_.threads));
  if (backup_.partial) {
    if (!backup_.coupling) backup_coupling_fields(c);
    backup_constant_fields(c);
    backup_.partial = false;
    backup_.coupling = true;
  }
  if (fluid_ids && !backup_.fl_ids) {
    c.add(backup_.fl.id, fl_.id);
    c.add(backup_.fl.m, fl_.m);
    backup_.fl_ids = true;
    backup_.fl_ids_sorted = backup_.fl_sorted;
  }
  c.run();
}

void Solver::save_backup(bool grain_kick) {
  const int nt = resolve_threads(mdl_.threads);
  backup_.t = t_;
  backup_.nstep = nstep_;
  backup_.lost[0] = lost_[0];
  backup_.lost[1] = lost_[1];
  // A step changes the particles' ids, masses, sizes, densities and host forces only where it
  // re-sorts them or removes lost ones, and the grains' fluid fields only with coupling: a step
  // that is not due to re-sort copies only the rest ('partial'); should it re-sort or remove
  // anyway, complete_backup() first copies what was left out (still the step's starting values).
  backup_.partial = (nstep_ + 1) % mdl_.sort_interval != 0;
  backup_.coupling = !backup_.partial || eff_.coupling;
  backup_.fl_ids = backup_.fl_ids_sorted = backup_.fl_sorted = false;
  CopyBatch c(nt);
  FluidSet& b = backup_.fl;
  c.add(b.x, fl_.x); c.add(b.v, fl_.v); c.add(b.a, fl_.a);
  c.add(b.rho, fl_.rho); c.add(b.drho, fl_.drho);
  // (not P: restore_backup recomputes it from rho and eps, as the step's equation of state did; not
  // h and Omega where h is constant)
  if (!mdl_.h_const) {
    c.add(b.h, fl_.h);
    c.add(b.omega, fl_.omega);
  }
  c.add(b.eps, fl_.eps);
  GrainSet& g = backup_.gr;
  const bool rot = eff_.rotation();
  backup_.grain_kick = grain_kick;
  if (grain_kick) {
    // (written by the kick or the force evaluation; their sizes only, which change only where the
    // grains do; not a: the slot fill reads the old one for the mid-step velocity)
    c.add(g.a, gr_.a);
    for (auto* w : {&g.x, &g.v, &g.f_contact}) w->resize(gr_.size());
    if (rot) for (auto* w : {&g.w, &g.alpha, &g.torque}) w->resize(gr_.size());
    else {
      c.add(g.w, gr_.w); c.add(g.alpha, gr_.alpha); c.add(g.torque, gr_.torque);
    }
  } else {
    c.add(g.x, gr_.x); c.add(g.v, gr_.v); c.add(g.a, gr_.a);
    c.add(g.f_contact, gr_.f_contact);
    c.add(g.w, gr_.w); c.add(g.alpha, gr_.alpha); c.add(g.torque, gr_.torque);
  }
  if (backup_.coupling) backup_coupling_fields(c);
  if (!backup_.partial) backup_constant_fields(c);
  // the springs, flat: copying one vector per grain was a tenth of a settled bed's step
  g.hist.clear();
  backup_.hot = false;
  backup_.rows = false;
  if (gr_.hist.empty()) {
    backup_.hist_start.clear();
    backup_.hist_flat.clear();
  } else if (springs_hot_) {
    // the springs where they are: a copy of the list's arrays (turned into the flat form only if
    // the list changes before the step ends)
    if (grain_kick && eff_.friction) {
      backup_.springs_pending = true;  // (taken over with the grains' arrays, after the kick)
    } else {
      c.add(backup_.spr, cl_.spr); c.add(backup_.pspr, cl_.pspr);
      c.add(backup_.son, cl_.son); c.add(backup_.pon, cl_.pon);
    }
    backup_.hot = true;
    backup_.epoch = cl_.epoch;
  } else {
    springs_flat(backup_.hist_start, backup_.hist_flat);
  }
  c.run();
  static_assert(sizeof(GrainSet) == 24 * sizeof(std::vector<double>), "save_backup: copy every GrainSet field");
  backup_.valid = !grain_kick;  // (else once the kick has swapped the grains' arrays)
}

void Solver::restore_backup() {
  t_ = backup_.t;
  nstep_ = backup_.nstep;
  lost_[0] = backup_.lost[0];  // (the failed step may have removed lost particles)
  lost_[1] = backup_.lost[1];
  fl_.x.swap(backup_.fl.x); fl_.v.swap(backup_.fl.v); fl_.a.swap(backup_.fl.a);
  fl_.rho.swap(backup_.fl.rho); fl_.drho.swap(backup_.fl.drho);
  if (!mdl_.h_const) {
    fl_.h.swap(backup_.fl.h);
    fl_.omega.swap(backup_.fl.omega);
  } else {
    fl_.h.assign(fl_.rho.size(), mdl_.h_uniform);  // (the failed step may have removed particles)
    fl_.omega.assign(fl_.rho.size(), 1.0);
  }
  fl_.eps.swap(backup_.fl.eps);
  if (backup_.fl_ids) {
    fl_.id.swap(backup_.fl.id);
    fl_.m.swap(backup_.fl.m);
  }
  if (backup_.fl_sorted && (!backup_.fl_ids || backup_.fl_ids_sorted)) {
    // undo the step's re-sort: it made v[i] = v_before[order[i]]
    const std::vector<std::int32_t>& order = backup_.fl_order;
    std::vector<Index> id(fl_.id.size());
    std::vector<double> m(fl_.m.size());
    for (std::size_t i = 0; i < order.size(); ++i) {
      id[order[i]] = fl_.id[i];
      m[order[i]] = fl_.m[i];
    }
    fl_.id.swap(id);
    fl_.m.swap(m);
  }
  backup_.fl_sorted = false;
  if (backup_.hot) {
    // the list still has the structure of the backup's springs: put them back and write them
    // out per grain (gr_ is still the failed step's, in the same order); where the step's contact
    // pass had not run yet (springs_pending), the list's arrays held nothing and the backup's are
    // the springs as they were: the same
    backup_.springs_pending = false;
    cl_.spr.swap(backup_.spr); cl_.son.swap(backup_.son); cl_.pspr.swap(backup_.pspr); cl_.pon.swap(backup_.pon);
    springs_hot_ = true;
    springs_flat(backup_.hist_start, backup_.hist_flat);
    backup_.hot = false;
  }
  if (backup_.rows) backup_rows_to_flat();  // (the list was rebuilt in the step: its old rows)
  {
    GrainSet& g = backup_.gr;
    gr_.x.swap(g.x); gr_.v.swap(g.v); gr_.a.swap(g.a); gr_.f_contact.swap(g.f_contact);
    gr_.w.swap(g.w); gr_.alpha.swap(g.alpha); gr_.torque.swap(g.torque);
    if (backup_.coupling) {
      gr_.f_fluid.swap(g.f_fluid); gr_.f_drag.swap(g.f_drag); gr_.f_press.swap(g.f_press); gr_.eps.swap(g.eps);
      gr_.shepard.swap(g.shepard); gr_.uf.swap(g.uf); gr_.S.swap(g.S); gr_.t_drag.swap(g.t_drag);
      gr_.f_am.swap(g.f_am); gr_.f_lift.swap(g.f_lift); gr_.af.swap(g.af);
    }
    if (!backup_.partial) {
      gr_.id.swap(g.id); gr_.d.swap(g.d); gr_.m.swap(g.m); gr_.rho_p.swap(g.rho_p); gr_.f_ext.swap(g.f_ext);
    }
  }
  ++fluid_gen_;
  springs_hot_ = false;  // the backup's springs are the only ones (the list is rebuilt)
  hist_mirrored_ = false;
  if (!backup_.hist_start.empty()) {
    const std::size_t n = backup_.hist_start.size() - 1;
    gr_.hist.assign(n, {});
    for (std::size_t j = 0; j < n; ++j)
      gr_.hist[j].assign(backup_.hist_flat.begin() + backup_.hist_start[j], backup_.hist_flat.begin() + backup_.hist_start[j + 1]);
  }
  ++grain_gen_;
  backup_.valid = false;
}

// ---------------------------------------------------------------------------------------------
// Blow-up guard: NaN/inf, density out of range, particles leaving the domain, dt collapse.

void Solver::check_state() {
  ScopedTimer tm(prof_["guard"]);
  const std::size_t nf = fl_.size();
  std::int64_t bad = -1;
  int why = 0;
  const bool has_eps = !fl_.eps.empty();
  auto finite = [&](std::int64_t i) {
    return fl_.x[i].allFinite() && fl_.v[i].allFinite() && fl_.a[i].allFinite() && std::isfinite(fl_.rho[i]) &&
           std::isfinite(fl_.drho[i]);
  };
  auto fluid_bad = [&](std::int64_t i) {
    const double e = has_eps ? fl_.eps[i] : 1.0;
    const double r = fl_.rho[i] / (e * mdl_.rho0);
    return !(finite(i) && r >= mdl_.rho_ratio_min && r <= mdl_.rho_ratio_max);
  };
  auto grain_bad = [&](std::int64_t k) { return !(gr_.x[k].allFinite() && gr_.v[k].allFinite() && gr_.a[k].allFinite()); };
  auto outside = [&](const Vec3& x) {
    for (int ax = 0; ax < 3; ++ax)
      if (!box_.periodic[ax] && (x[ax] < box_.lo[ax] || x[ax] > box_.hi[ax])) return true;
    return false;
  };
  // The first (lowest index) fluid particle and grain that fail each test, found by all threads in
  // one parallel region; then the failures in the order of the tests: fluid state, grain state,
  // domain (the rare rest of the particles outside is collected on one thread).
  const std::int64_t nfi = static_cast<std::int64_t>(nf), ngi = static_cast<std::int64_t>(gr_.size());
  std::int64_t f_bad = nfi, f_out = nfi, g_bad = ngi, g_out = ngi;
#pragma omp parallel num_threads(threads_for(nfi + ngi, resolve_threads(mdl_.threads)))
  {
#pragma omp for schedule(static) nowait reduction(min : f_bad, f_out)
    for (std::int64_t i = 0; i < nfi; ++i) {
      if (i < f_bad && fluid_bad(i)) f_bad = i;
      if (i < f_out && outside(fl_.x[i])) f_out = i;
    }
    if (!fused_.checked) {
#pragma omp for schedule(static) nowait reduction(min : g_bad, g_out)
      for (std::int64_t k = 0; k < ngi; ++k) {
        if (k < g_bad && grain_bad(k)) g_bad = k;
        if (k < g_out && outside(gr_.x[k])) g_out = k;
      }
    }
  }
  if (fused_.checked) {  // (tested in the body forces' pass, after the step's last change of them)
    g_bad = std::min(fused_.bad, ngi);
    g_out = std::min(fused_.out, ngi);
    fused_.checked = false;
  }
  if (f_bad < nfi) {
    bad = f_bad;
    why = finite(f_bad) ? 2 : 1;
  }
  if (bad >= 0) {
    const std::size_t i = static_cast<std::size_t>(bad);
    std::ostringstream o;
    o << "t = " << t_ << ", step " << nstep_ << ": fluid particle id " << fl_.id[i] << " at ("
      << fl_.x[i].transpose() << ") ";
    if (why == 1) o << "has a non-finite state";
    else {
      const double e = fl_.eps.empty() ? 1.0 : fl_.eps[i];
      o << "has density ratio rho/(eps rho0) = " << fl_.rho[i] / (e * mdl_.rho0) << " outside ["
        << mdl_.rho_ratio_min << ", " << mdl_.rho_ratio_max << "]";
    }
    o << "; " << diagnose_fluid(i);
    throw NumericError(o.str());
  }
  // the grains: the first (lowest index) with a non-finite state
  if (g_bad < ngi) {
    const std::int64_t j = g_bad;
    std::ostringstream o;
    o << "t = " << t_ << ", step " << nstep_ << ": grain id " << gr_.id[j] << " at (" << gr_.x[j].transpose()
      << ") has a non-finite state; last forces: contact (" << gr_.f_contact[j].transpose() << ") N, fluid ("
      << gr_.f_fluid[j].transpose() << ") N, of which drag (" << gr_.f_drag[j].transpose() << ") N";
    throw NumericError(o.str());
  }
  // domain
  std::vector<Index> lost_f, lost_g;
  for (std::size_t i = static_cast<std::size_t>(f_out); i < nf; ++i)
    if (outside(fl_.x[i])) {
      if (!mdl_.remove_lost) {
        std::ostringstream o;
        o << "t = " << t_ << ", step " << nstep_ << ": fluid particle id " << fl_.id[i] << " left the domain at ("
          << fl_.x[i].transpose() << ") with velocity (" << fl_.v[i].transpose() << ") m/s; " << diagnose_fluid(i);
        throw NumericError(o.str());
      }
      lost_f.push_back(fl_.id[i]);
    }
  for (std::size_t j = static_cast<std::size_t>(g_out); j < gr_.size(); ++j)
    if (outside(gr_.x[j])) {
      if (!mdl_.remove_lost) {
        std::ostringstream o;
        o << "t = " << t_ << ", step " << nstep_ << ": grain id " << gr_.id[j] << " left the domain at ("
          << gr_.x[j].transpose() << ") with velocity (" << gr_.v[j].transpose() << ") m/s";
        throw NumericError(o.str());
      }
      lost_g.push_back(gr_.id[j]);
    }
  if (!lost_f.empty()) { remove(Phase::Fluid, lost_f.size(), lost_f.data()); lost_[0] += lost_f.size(); }
  if (!lost_g.empty()) { remove(Phase::Grain, lost_g.size(), lost_g.data()); lost_[1] += lost_g.size(); }
  // time step collapse
  if (mdl_.adjust_dt && nstep_ > 0 && dt_first_ > 0) {  // (a fixed step cannot collapse)
    std::string lim;
    const double dt = stable_dt(&lim);
    if (dt < mdl_.dt_collapse * dt_first_) {
      std::ostringstream o;
      o << "t = " << t_ << ", step " << nstep_ << ": the time step collapsed to " << dt << " s (limited by '" << lim
        << "'), below " << mdl_.dt_collapse << " x the first step's " << dt_first_ << " s";
      // name the particle behind the limit
      if (lim == "force" && nf > 0) {
        std::size_t worst = 0;
        double wr = 0;
        for (std::size_t i = 0; i < nf; ++i) {
          const double r = fl_.a[i].norm() / fl_.h[i];
          if (r > wr) { wr = r; worst = i; }
        }
        o << "; largest |a|/h at fluid particle id " << fl_.id[worst] << " at (" << fl_.x[worst].transpose() << "): "
          << diagnose_fluid(worst);
      }
      throw NumericError(o.str());
    }
  }
}

// ---------------------------------------------------------------------------------------------
std::size_t Solver::count(Phase ph) const {
  return ph == Phase::Fluid ? fl_.size() : ph == Phase::Grain ? gr_.size() : wl_.size();
}

std::vector<std::string> Solver::field_names(Phase ph) {
  if (ph == Phase::Fluid)
    return {"position", "velocity", "acceleration", "mass", "density", "densityRate", "pressure",
            "smoothingLength", "omega", "porosity", "externalForce", "couplingForce"};
  if (ph == Phase::Grain)
    return {"position", "velocity", "acceleration", "diameter", "mass", "density", "contactForce",
            "fluidForce", "dragForce", "porosity", "fluidVelocity", "shepard", "externalForce"};
  return {"position", "mass", "velocity", "pressure", "density", "smoothingLength"};
}

int Solver::field_components(Phase ph, const std::string& n) const {
  static const char* vec_f[] = {"position", "velocity", "acceleration", "externalForce", "couplingForce"};
  static const char* vec_g[] = {"position", "velocity", "acceleration", "contactForce", "fluidForce", "dragForce", "fluidVelocity", "externalForce"};
  static const char* vec_w[] = {"position", "velocity"};
  const auto names = field_names(ph);
  if (std::find(names.begin(), names.end(), n) == names.end()) return 0;
  const char** v = ph == Phase::Fluid ? vec_f : ph == Phase::Grain ? vec_g : vec_w;
  const int nv = ph == Phase::Fluid ? 5 : ph == Phase::Grain ? 8 : 2;
  for (int i = 0; i < nv; ++i)
    if (n == v[i]) return 3;
  return 1;
}

namespace {
std::vector<std::int32_t> id_order(const std::vector<Index>& id) {
  std::vector<std::int32_t> o(id.size());
  std::iota(o.begin(), o.end(), 0);
  bool sorted = std::is_sorted(id.begin(), id.end());
  if (!sorted) std::sort(o.begin(), o.end(), [&](std::int32_t a, std::int32_t b) { return id[a] < id[b]; });
  return o;
}
}  // namespace

void Solver::ids_copy(Phase ph, Index* out) const {
  const auto& id = ph == Phase::Fluid ? fl_.id : ph == Phase::Grain ? gr_.id : wl_.id;
  const auto o = id_order(id);
  for (std::size_t i = 0; i < o.size(); ++i) out[i] = id[o[i]];
}

void Solver::field_copy(Phase ph, const std::string& n, double* out) const {
  const int nc = field_components(ph, n);
  if (nc == 0) throw Error(Status::SPHDEM_ERR_UNKNOWN_KEY, "unknown field '" + n + "'");
  const auto& id = ph == Phase::Fluid ? fl_.id : ph == Phase::Grain ? gr_.id : wl_.id;
  const auto o = id_order(id);
  const std::size_t N = o.size();
  auto put_v = [&](const std::vector<Vec3>& f) {
    for (std::size_t i = 0; i < N; ++i)
      for (int c = 0; c < 3; ++c) out[3 * i + c] = f.empty() ? 0.0 : f[o[i]][c];
  };
  auto put_s = [&](const std::vector<double>& f, double dflt) {
    for (std::size_t i = 0; i < N; ++i) out[i] = f.empty() ? dflt : f[o[i]];
  };
  if (ph == Phase::Fluid) {
    if (n == "position") put_v(fl_.x);
    else if (n == "velocity") put_v(fl_.v);
    else if (n == "acceleration") put_v(fl_.a);
    else if (n == "externalForce") put_v(fl_.f_ext);
    else if (n == "couplingForce") put_v(fl_.f_cpl);
    else if (n == "mass") put_s(fl_.m, 0);
    else if (n == "density") put_s(fl_.rho, 0);
    else if (n == "densityRate") put_s(fl_.drho, 0);
    else if (n == "pressure") {
      for (std::size_t i = 0; i < N; ++i) out[i] = fluid_pressure(o[i]);
    }
    else if (n == "smoothingLength") put_s(fl_.h, 0);
    else if (n == "omega") put_s(fl_.omega, 1);
    else if (n == "porosity") put_s(fl_.eps, 1);
  } else if (ph == Phase::Grain) {
    if (n == "position") put_v(gr_.x);
    else if (n == "velocity") put_v(gr_.v);
    else if (n == "acceleration") put_v(gr_.a);
    else if (n == "contactForce") put_v(gr_.f_contact);
    else if (n == "fluidForce") put_v(gr_.f_fluid);
    else if (n == "dragForce") put_v(gr_.f_drag);
    else if (n == "fluidVelocity") put_v(gr_.uf);
    else if (n == "externalForce") put_v(gr_.f_ext);
    else if (n == "diameter") put_s(gr_.d, 0);
    else if (n == "mass") put_s(gr_.m, 0);
    else if (n == "density") put_s(gr_.rho_p, 0);
    else if (n == "porosity") put_s(gr_.eps, 1);
    else if (n == "shepard") put_s(gr_.shepard, 0);
  } else {
    if (n == "position") put_v(wl_.x);
    else if (n == "velocity") put_v(wl_.u);
    else if (n == "mass") put_s(wl_.m, 0);
    else if (n == "pressure") put_s(wl_.P, 0);
    else if (n == "density") put_s(wl_.rho, 0);
    else if (n == "smoothingLength") put_s(wl_.h, 0);
  }
}

void Solver::field_set(Phase ph, const std::string& n, const double* in) {
  require_state_not_failed(state_);
  const int nc = field_components(ph, n);
  if (nc == 0) throw Error(Status::SPHDEM_ERR_UNKNOWN_KEY, "unknown field '" + n + "'");
  const auto& id = ph == Phase::Fluid ? fl_.id : ph == Phase::Grain ? gr_.id : wl_.id;
  const auto o = id_order(id);
  const std::size_t N = o.size();
  static const char* settable_f[] = {"position", "velocity", "externalForce", "mass", "density"};
  static const char* settable_g[] = {"position", "velocity", "externalForce", "diameter", "density"};
  bool ok = false;
  if (ph == Phase::Fluid) for (const char* f : settable_f) ok = ok || n == f;
  else if (ph == Phase::Grain) for (const char* f : settable_g) ok = ok || n == f;
  else ok = n == "velocity";
  if (!ok) throw Error(Status::SPHDEM_ERR_ARG, "field '" + n + "' is derived and cannot be set");
  for (std::size_t i = 0; i < N * nc; ++i)
    if (!std::isfinite(in[i])) throw Error(Status::SPHDEM_ERR_RANGE, "field '" + n + "': value " + std::to_string(i) + " is not finite");
  auto get_v = [&](std::vector<Vec3>& f) {
    f.resize(N);
    for (std::size_t i = 0; i < N; ++i) f[o[i]] = Vec3(in[3 * i], in[3 * i + 1], in[3 * i + 2]);
  };
  auto get_s = [&](std::vector<double>& f, bool positive) {
    for (std::size_t i = 0; i < N; ++i)
      if (positive && !(in[i] > 0)) throw Error(Status::SPHDEM_ERR_RANGE, "field '" + n + "' must be positive");
    f.resize(N);
    for (std::size_t i = 0; i < N; ++i) f[o[i]] = in[i];
  };
  // (the fluid's neighbour structure holds the positions, masses and wall velocities of its build;
  // a velocity, a density or a force set here enters the next step's bounds or fields)
  if ((ph == Phase::Fluid && (n == "position" || n == "mass")) || ph == Phase::Wall) ++fluid_gen_;
  if (ph == Phase::Fluid) {
    if (n == "position") get_v(fl_.x);
    else if (n == "velocity") get_v(fl_.v);
    else if (n == "externalForce") get_v(fl_.f_ext);
    else if (n == "mass") {
      if (state_ == State::Initialized && eff_.fluid && mdl_.h_const)
        for (std::size_t i = 0; i < N; ++i) check_constant_h(hfac_of(in[i]), "fluid particle id " + std::to_string(id[o[i]]));
      get_s(fl_.m, true);
    }
    else if (n == "density") get_s(fl_.rho, true);
    else throw Error(Status::SPHDEM_ERR_ARG, "fluid field '" + n + "' is derived and cannot be set");
  } else if (ph == Phase::Grain) {
    if (n == "diameter" || n == "density") {
      springs_to_cold();
      ++grain_gen_;
    }  // the contact packing holds d and m
    if (n == "position") get_v(gr_.x);
    else if (n == "velocity") get_v(gr_.v);
    else if (n == "externalForce") get_v(gr_.f_ext);
    else if (n == "diameter") { get_s(gr_.d, true); for (std::size_t j = 0; j < N; ++j) gr_.m[j] = gr_.rho_p[j] * kPi * std::pow(gr_.d[j], 3) / 6; }
    else if (n == "density") { get_s(gr_.rho_p, true); for (std::size_t j = 0; j < N; ++j) gr_.m[j] = gr_.rho_p[j] * kPi * std::pow(gr_.d[j], 3) / 6; }
    else throw Error(Status::SPHDEM_ERR_ARG, "grain field '" + n + "' is derived and cannot be set");
  } else {
    if (n == "velocity") get_v(wl_.u);
    else throw Error(Status::SPHDEM_ERR_ARG, "wall field '" + n + "' cannot be set");
  }
}

double Solver::kinetic_energy(Phase ph) const {
  double e = 0;
  if (ph == Phase::Fluid)
    for (std::size_t i = 0; i < fl_.size(); ++i) e += 0.5 * fl_.m[i] * fl_.v[i].squaredNorm();
  else if (ph == Phase::Grain)
    for (std::size_t i = 0; i < gr_.size(); ++i) e += 0.5 * gr_.m[i] * gr_.v[i].squaredNorm();
  return e;
}

Vec3 Solver::momentum(Phase ph) const {
  Vec3 p = Vec3::Zero();
  if (ph == Phase::Fluid)
    for (std::size_t i = 0; i < fl_.size(); ++i) p += fl_.m[i] * fl_.v[i];
  else if (ph == Phase::Grain)
    for (std::size_t i = 0; i < gr_.size(); ++i) p += gr_.m[i] * gr_.v[i];
  return p;
}

}  // namespace sphdem
