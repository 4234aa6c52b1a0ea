// sphdem — the SPH fluid (physics.md §1): smoothing length, equation of state, neighbour packing,
// wall extrapolation, the grad-h term and the fused momentum/continuity pair loop.
//
// The pair loop is a template over the kernel, the physical viscosity operator and the artificial
// viscosity switch; the instantiation is chosen once at initialize, so an effect that is off costs
// nothing per pair. Every owned particle gathers from its neighbours (each pair is evaluated from
// both sides), which makes the result independent of the thread count, bit for bit. The second
// pass over the same candidates (momentum after continuity, wall pressure after wall velocity)
// rebuilds its neighbour lists from the masks the first pass's filter recorded (filter.hpp).
#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "coupling.hpp"
#include "error.hpp"
#include "parallel.hpp"
#include "filter.hpp"
#include "solver.hpp"

namespace sphdem {

namespace {
// The work of one neighbour query besides its candidates and neighbours (the cell ranges it visits,
// its own particle's data), added to each particle's cost in the pair loops' splits between threads.
constexpr long long kQueryCost = 8;
inline double powi7(double x) {
  const double x2 = x * x, x4 = x2 * x2;
  return x4 * x2 * x;
}
}  // namespace

// h from the density estimated for the end of the step, rho^n + dt Drho^n.
void Solver::stage_fluid_h() {
  const int nt = resolve_threads(mdl_.threads);
  const std::int64_t n = static_cast<std::int64_t>(fl_.size());
  const double dt = dt_pending_;
  const double hfac = mdl_.hfac;
#pragma omp parallel for schedule(static) num_threads(nt)
  for (std::int64_t i = 0; i < n; ++i) fl_.h[i] = hfac * std::cbrt(fl_.m[i] / (fl_.rho[i] + dt * fl_.drho[i]));
}

void Solver::stage_fluid_porosity() { fluid_porosity(*this); }

// Tait equation of state with the porosity factor, from rho^{n+1}; then the packed copies of the
// fields the momentum loop reads, and the predicted velocity v^{n+1/2} + dt/2 a^n that the
// velocity-dependent terms use.
void Solver::stage_fluid_eos() {
  const int nt = resolve_threads(mdl_.threads);
  const std::int64_t n = static_cast<std::int64_t>(fl_.size());
  const double B = mdl_.B, rho0 = mdl_.rho0, gam = mdl_.gamma;
  const bool g7 = gam == 7.0;
  const bool has_eps = !fl_.eps.empty();
#pragma omp parallel for schedule(static) num_threads(nt)
  for (std::int64_t i = 0; i < n; ++i) {
    const double ratio = fl_.rho[i] / ((has_eps ? fl_.eps[i] : 1.0) * rho0);
    fl_.P[i] = B * ((g7 ? powi7(ratio) : std::pow(ratio, gam)) - 1.0);
  }
  FluidPacked& p = fp_;
  const double half = 0.5 * dt_pending_;
  const std::int64_t nc = static_cast<std::int64_t>(p.src.size());
#pragma omp parallel for schedule(static) num_threads(nt)
  for (std::int64_t s = 0; s < nc; ++s) {
    const std::int32_t i = p.src[s];
    if (i < 0) continue;  // walls: set by the wall pressure stage
    const double rho = fl_.rho[i], om = fl_.omega[i];
    p.rho[s] = rho;
    p.irho[s] = 1.0 / rho;
    p.P[s] = fl_.P[i];
    p.iomega[s] = 1.0 / om;
    // eps P/(Omega rho^2): with the P grad(eps)/rho force (body-force stage) the fluid feels
    // -eps grad P (model A), the form an energy argument asks for when the EOS sees rho/eps
    p.pterm[s] = (has_eps ? fl_.eps[i] : 1.0) * fl_.P[i] / (om * rho * rho);
    const Vec3 v = fl_.v[i] + half * fl_.a[i];
    p.vx[s] = v[0];
    p.vy[s] = v[1];
    p.vz[s] = v[2];
  }
}

void Solver::stage_fluid_pack() {
  const int nt = resolve_threads(mdl_.threads);
  FluidPacked& p = fp_;
  const std::size_t nf = fl_.size(), nw = wl_.size();
  double hmax = 0;
  const std::int64_t nfi = static_cast<std::int64_t>(nf), nwi = static_cast<std::int64_t>(nw);
  // the owned particles and the walls as candidates (no shift), then their periodic images
  if (p.cand.capacity() < nf + nw) p.cand.reserve(nf + nw + nf / 4);
  p.cand.resize(nf + nw);
#pragma omp parallel num_threads(threads_for(nfi + nwi, nt)) reduction(max : hmax)
  {
#pragma omp for schedule(static) nowait
    for (std::int64_t i = 0; i < nfi; ++i) {
      hmax = std::max(hmax, fl_.h[i]);
      p.cand[i] = {static_cast<std::int32_t>(i), {0, 0, 0}};
    }
#pragma omp for schedule(static) nowait
    for (std::int64_t w = 0; w < nwi; ++w) {
      hmax = std::max(hmax, wl_.h[w]);
      p.cand[nfi + w] = {-1 - static_cast<std::int32_t>(w), {0, 0, 0}};
    }
  }
  p.hmax = hmax;
  double range = 2.0 * hmax;
  if (eff_.coupling && mdl_.hc_constant) range = std::max(range, 2.0 * mdl_.hc);
  make_ghosts(fl_.x, box_, range, p.cand, false, nt);
  make_ghosts(wl_.x, box_, range, p.cand, true, nt);
  const std::size_t nc = p.cand.size();
  const Vec3 L = box_.length();
  auto pos_of = [&](std::size_t c) -> Vec3 {
    const PackSource& s = p.cand[c];
    return image_position(s.src >= 0 ? fl_.x[s.src] : wl_.x[-1 - s.src], s, L);
  };
  p.grid.build_with(nc, pos_of, range, p.order, 2, nt);
  auto rs = [nc](std::vector<double>& v) { v.resize(nc); };
  rs(p.x); rs(p.y); rs(p.z); rs(p.vx); rs(p.vy); rs(p.vz); rs(p.m); rs(p.rho); rs(p.h); rs(p.P);
  rs(p.ih); rs(p.hh4); rs(p.irho);
  rs(p.pterm); rs(p.iomega); rs(p.fcut);
  const bool has_eps = !fl_.eps.empty();
  if (has_eps) rs(p.eps);
  p.src.resize(nc);
  p.owned_slot.resize(nf);
  const std::int64_t nci = static_cast<std::int64_t>(nc);
#pragma omp parallel for schedule(static) num_threads(nt)
  for (std::int64_t s = 0; s < nci; ++s) {
    const std::int32_t c = p.order[s];
    const PackSource& src = p.cand[c];
    const Vec3 x = pos_of(static_cast<std::size_t>(c));
    p.x[s] = x[0];
    p.y[s] = x[1];
    p.z[s] = x[2];
    p.src[s] = src.src;
    const double hs = src.src >= 0 ? fl_.h[src.src] : wl_.h[-1 - src.src];
    p.ih[s] = 1.0 / hs;
    p.hh4[s] = 4.0 * hs * hs;
    if (src.src >= 0) {
      const std::int32_t i = src.src;
      const Vec3& v = fl_.v[i];  // v^{n+1/2}: the continuity pass drifts rho with it
      p.vx[s] = v[0];
      p.vy[s] = v[1];
      p.vz[s] = v[2];
      p.m[s] = fl_.m[i];
      p.rho[s] = fl_.rho[i] + dt_pending_ * fl_.drho[i];  // estimate, for Omega
      p.h[s] = fl_.h[i];
      p.P[s] = 0.0;
      p.fcut[s] = std::numeric_limits<double>::infinity();
      if (has_eps) p.eps[s] = fl_.eps[i];
      if (static_cast<std::size_t>(c) < nf) p.owned_slot[i] = static_cast<std::int32_t>(s);
    } else {
      const std::int32_t w = -1 - src.src;
      p.vx[s] = p.vy[s] = p.vz[s] = 0.0;  // set by the wall stage
      p.m[s] = wl_.m[w];
      p.rho[s] = mdl_.rho0;
      p.h[s] = wl_.h[w];
      p.P[s] = 0.0;
      p.iomega[s] = 1.0;
      p.fcut[s] = -1.0;
      if (has_eps) p.eps[s] = 1.0;
    }
  }
  // Walls with no fluid slot in the cells within reach have nothing to extrapolate from: the wall
  // stages would give them vg = u and P = 0 (rho = rho0). They are set so here, once per step, and
  // only the walls near the fluid are passed to the wall stages (in a dam break most of the tank is
  // dry). A running count of fluid slots tells whether a candidate range holds fluid: exact, since
  // the ranges are those the wall stages search.
  p.fcount.resize(nc + 1);
  p.fcount[0] = 0;
  for (std::size_t s = 0; s < nc; ++s) p.fcount[s + 1] = p.fcount[s] + (p.src[s] >= 0 ? 1 : 0);
  p.wall_active.assign(nc, 0);
  const std::size_t nprimary = nf + nw;
#pragma omp parallel for schedule(dynamic, 256) num_threads(nt)
  for (std::int64_t s = 0; s < nci; ++s) {
    if (p.src[s] >= 0) continue;
    bool near = false;
    p.grid.for_ranges(Vec3(p.x[s], p.y[s], p.z[s]), [&](std::int32_t b, std::int32_t e) {
      near = near || p.fcount[e] > p.fcount[b];
    });
    if (near) {
      p.wall_active[s] = 1;
      continue;
    }
    const std::int32_t w = -1 - p.src[s];
    const Vec3& u = wl_.u[w];
    p.vx[s] = u[0];
    p.vy[s] = u[1];
    p.vz[s] = u[2];
    p.P[s] = 0.0;
    p.rho[s] = mdl_.rho0;
    p.irho[s] = 1.0 / mdl_.rho0;
    p.pterm[s] = 0.0;
    if (static_cast<std::size_t>(p.order[s]) < nprimary) {
      wl_.P[w] = 0.0;
      wl_.rho[w] = mdl_.rho0;
    }
  }
  p.wall_slots.clear();
  for (std::size_t s = 0; s < nc; ++s)
    if (p.wall_active[s]) p.wall_slots.push_back(static_cast<std::int32_t>(s));
  // room for the filters' masks of each query of the two recorded passes: the blocks of the cell
  // ranges it visits, then offsets (exact sizes: the buffers are a part of the peak memory)
  ++p.epoch;  // the masks recorded before this pack do not describe its slots
  auto mask_offsets = [&](std::int64_t count, auto slot_of, std::vector<std::int64_t>& at, std::vector<std::uint8_t>& buf) {
    at.resize(static_cast<std::size_t>(count) + 1);
#pragma omp parallel for schedule(static) num_threads(threads_for(count, nt))
    for (std::int64_t q = 0; q < count; ++q) {
      const std::int32_t s = slot_of(q);
      std::int64_t blocks = 0;
      p.grid.for_ranges(Vec3(p.x[s], p.y[s], p.z[s]), [&](std::int32_t b, std::int32_t e) { blocks += mask_blocks(b, e); });
      at[q + 1] = blocks;
    }
    at[0] = 0;
    for (std::int64_t q = 0; q < count; ++q) at[q + 1] += at[q];
    const std::size_t total = static_cast<std::size_t>(at[count]);
    if (buf.capacity() < total) buf.reserve(total + total / 16);  // not doubled
    buf.resize(total);
  };
  mask_offsets(static_cast<std::int64_t>(nf), [&](std::int64_t a) { return p.owned_slot[a]; }, p.cmask_at, p.cmask);
  mask_offsets(static_cast<std::int64_t>(p.wall_slots.size()), [&](std::int64_t q) { return p.wall_slots[q]; }, p.wmask_at, p.wmask);
}

// Adami, Hu & Adams (2012) generalized wall boundary: wall pressure from the surrounding fluid
// plus the hydrostatic correction, and a no-slip partner velocity 2u_w - <u_f>. The wall pressure
// is clamped at zero so that free-surface flows do not stick to walls (choice). Called twice per
// step: before the continuity pass (velocity only, from the half-step fluid velocity) and before
// the momentum pass (pressure, and velocity from the predicted fluid velocity).
namespace {
// The candidates of query point (x, y, z) kept by filter (a filter_range call with a MaskWriter
// appended), written to nb.idx, returning their count; the masks go to dst (sized by the pack).
template <class Filter>
inline int gather_recorded(const CellGrid& grid, double x, double y, double z, NeighbourScratch& nb,
                           std::uint8_t* dst, Filter&& filter) {
  int cnt = 0;
  MaskWriter wr{dst};
  grid.for_ranges(Vec3(x, y, z), [&](std::int32_t b, std::int32_t e) {
    nb.ensure(cnt + (e - b));
    cnt = filter(b, e, nb.idx.data(), cnt, wr);
  });
  return cnt;
}
// The same list again, from the masks recorded at src.
inline int gather_replayed(const CellGrid& grid, double x, double y, double z, NeighbourScratch& nb,
                           const std::uint8_t* src) {
  int cnt = 0;
  grid.for_ranges(Vec3(x, y, z), [&](std::int32_t b, std::int32_t e) {
    nb.ensure(cnt + (e - b));
    cnt = replay_range(src, b, e, nb.idx.data(), cnt);
  });
  return cnt;
}

template <class K>
void wall_loop(Solver& S, const Model& mdl, WallSet& wl, std::size_t nprimary, bool with_pressure, int nt) {
  auto& p = S.fp_;
  const std::int64_t nws = static_cast<std::int64_t>(p.wall_slots.size());
  const double B = mdl.B, rho0 = mdl.rho0, igam = 1.0 / mdl.gamma;
  const Vec3 g = mdl.g;
  // the pressure pass replays the candidates the velocity pass of this step kept (same positions
  // and h): the stages run in that order after each pack
  const bool replay = with_pressure;
  if (replay && p.wmask_epoch != p.epoch)
    throw Error(Status::SPHDEM_ERR_INTERNAL, "wall pressure stage without the wall velocity stage's neighbour masks");
#pragma omp parallel num_threads(nt)
  {
    NeighbourScratch& nb = S.scratch(omp_thread());
    // contiguous ranges of equal candidate counts (the masks' sizes), the same in both wall passes
    const std::int64_t* __restrict at = p.wmask_at.data();
    auto before = [at](long long q) { return at[q]; };
    const std::int64_t q0 = balanced_first(before, nws, kQueryCost, omp_thread(), omp_threads());
    const std::int64_t q1 = balanced_first(before, nws, kQueryCost, omp_thread() + 1, omp_threads());
    for (std::int64_t q = q0; q < q1; ++q) {
      const std::int32_t s = p.wall_slots[q];
      const std::int32_t w = -1 - p.src[s];
      const double xw = p.x[s], yw = p.y[s], zw = p.z[s], ihw = p.ih[s], hw4 = p.hh4[s];
      int cnt;
      if (replay) {
        cnt = gather_replayed(p.grid, xw, yw, zw, nb, p.wmask.data() + p.wmask_at[q]);
      } else {
        // fluid candidates within the wall particle's own support 2 h_w (its kernel is the one used)
        cnt = gather_recorded(p.grid, xw, yw, zw, nb, p.wmask.data() + p.wmask_at[q],
                              [&](std::int32_t b, std::int32_t e, std::int32_t* out, int n, MaskWriter& wr) {
                                return filter_range<false, true>(p.x.data(), p.y.data(), p.z.data(), p.fcut.data(), b, e,
                                                                 xw, yw, zw, hw4, out, n, wr);
                              });
      }
      const std::int32_t* __restrict idx = nb.idx.data();
      const double *__restrict X = p.x.data(), *__restrict Y = p.y.data(), *__restrict Z = p.z.data();
      const double *__restrict VX = p.vx.data(), *__restrict VY = p.vy.data(), *__restrict VZ = p.vz.data();
      const double *__restrict PP = p.P.data(), *__restrict RHO = p.rho.data();
      double sw = 0, sp = 0, srx = 0, sry = 0, srz = 0, svx = 0, svy = 0, svz = 0;
      if (with_pressure) {
#pragma omp simd reduction(+ : sw, sp, srx, sry, srz, svx, svy, svz)
        for (int t = 0; t < cnt; ++t) {
          const std::int32_t k = idx[t];
          const double dx = xw - X[k], dy = yw - Y[k], dz = zw - Z[k];
          const double W = K::W_ih(std::sqrt(dx * dx + dy * dy + dz * dz), ihw);
          sw += W;
          svx += VX[k] * W;
          svy += VY[k] * W;
          svz += VZ[k] * W;
          sp += PP[k] * W;
          const double rw = RHO[k] * W;
          srx += rw * dx;
          sry += rw * dy;
          srz += rw * dz;
        }
      } else {
#pragma omp simd reduction(+ : sw, svx, svy, svz)
        for (int t = 0; t < cnt; ++t) {
          const std::int32_t k = idx[t];
          const double dx = xw - X[k], dy = yw - Y[k], dz = zw - Z[k];
          const double W = K::W_ih(std::sqrt(dx * dx + dy * dy + dz * dz), ihw);
          sw += W;
          svx += VX[k] * W;
          svy += VY[k] * W;
          svz += VZ[k] * W;
        }
      }
      const Vec3 u = wl.u[w];
      const Vec3 vg = sw > 0 ? Vec3(2.0 * u - Vec3(svx, svy, svz) / sw) : u;
      p.vx[s] = vg[0];
      p.vy[s] = vg[1];
      p.vz[s] = vg[2];
      if (!with_pressure) continue;
      const bool primary = static_cast<std::size_t>(p.order[s]) < nprimary;  // not an image
      double Pw = sw > 0 ? (sp + g[0] * srx + g[1] * sry + g[2] * srz) / sw : 0.0;  // fixed wall: a_w = 0
      if (Pw < 0) Pw = 0;
      const double rw = rho0 * std::pow(Pw / B + 1.0, igam);
      p.P[s] = Pw;
      p.rho[s] = rw;
      p.irho[s] = 1.0 / rw;
      p.pterm[s] = Pw / (rw * rw);
      if (primary) {
        wl.P[w] = Pw;
        wl.rho[w] = rw;
      }
    }
  }
  if (!replay) p.wmask_epoch = p.epoch;  // (this pack's masks recorded)
}
}  // namespace

void Solver::wall_extrapolate(bool with_pressure) {
  const int nt = resolve_threads(mdl_.threads);
  const std::size_t nprimary = fl_.size() + wl_.size();
  if (mdl_.kernel == KernelType::WendlandC2) wall_loop<WendlandC2>(*this, mdl_, wl_, nprimary, with_pressure, nt);
  else wall_loop<CubicSpline>(*this, mdl_, wl_, nprimary, with_pressure, nt);
}

void Solver::stage_walls_velocity() { wall_extrapolate(false); }
void Solver::stage_walls_pressure() { wall_extrapolate(true); }

// First neighbour pass: the grad-h term Omega_a and the continuity equation, evaluated with the
// half-step velocities at the new positions; the density is then drifted,
// rho^{n+1} = rho^n + dt Drho. Treating the density like a position (Stormer-Verlet for the
// acoustic rho-v pair) keeps the scheme free of the slow acoustic instability that a kick of the
// density with forward-predicted values shows.
namespace {
template <class K>
void continuity_loop(Solver& S, const int nt, const double dt) {
  auto& p = S.fp_;
  FluidSet& fl = S.fluid_mut();
  const std::int64_t n = static_cast<std::int64_t>(fl.size());
  // Contiguous ranges of particles of near-equal work, so that each thread keeps working on the
  // same particles (and their masks) in both passes and in the next steps. The work of a particle:
  // its candidates (the filter, 8 per mask byte) and, about 3.5 times as costly each, its
  // neighbours (the pair terms), counted in this pass for the momentum pass and the next step's
  // split (candidates alone gave one thread 60 % of a dam break's pair work: the particles first
  // in cell order, at the bottom, have more neighbours per candidate than those at the surface).
  if (p.ncnt.size() != static_cast<std::size_t>(n)) p.ncnt.assign(static_cast<std::size_t>(n), 0);
  std::uint16_t* __restrict NC = p.ncnt.data();
  const std::int64_t* __restrict at = p.cmask_at.data();
  long long bounds[kMaxTeam + 1];
#pragma omp parallel num_threads(team_for_split(nt))
  {
    NeighbourScratch& nb = S.scratch(omp_thread());
#pragma omp single
    split_by_cost(n, omp_threads(), [&](long long a) { return 16 * (at[a + 1] - at[a]) + 7 * NC[a] + kQueryCost; }, bounds);
    const std::int64_t a0 = bounds[omp_thread()], a1 = bounds[omp_thread() + 1];
    for (std::int64_t a = a0; a < a1; ++a) {
      const std::int32_t ka = p.owned_slot[a];
      const double xa = p.x[ka], ya = p.y[ka], za = p.z[ka], iha = p.ih[ka], ha4 = p.hh4[ka];
      const double vxa = p.vx[ka], vya = p.vy[ka], vza = p.vz[ka];
      const int cnt = gather_recorded(p.grid, xa, ya, za, nb, p.cmask.data() + p.cmask_at[a],
                                      [&](std::int32_t b, std::int32_t e, std::int32_t* out, int n, MaskWriter& wr) {
                                        return filter_range(p.x.data(), p.y.data(), p.z.data(), p.hh4.data(), b, e, xa,
                                                            ya, za, ha4, out, n, wr);
                                      });
      NC[a] = static_cast<std::uint16_t>(std::min(cnt, 65535));
      const std::int32_t* __restrict idx = nb.idx.data();
      const double *__restrict X = p.x.data(), *__restrict Y = p.y.data(), *__restrict Z = p.z.data();
      const double *__restrict VX = p.vx.data(), *__restrict VY = p.vy.data(), *__restrict VZ = p.vz.data();
      const double* __restrict M = p.m.data();
      // self term of the grad-h sum: m_a dW/dh(0, h_a)
      double sum = 0, dr = 0;
#pragma omp simd reduction(+ : sum, dr)
      for (int q = 0; q < cnt; ++q) {
        const std::int32_t k = idx[q];
        const double dx = xa - X[k], dy = ya - Y[k], dz = za - Z[k];
        const double r = std::sqrt(dx * dx + dy * dy + dz * dz);
        const double mb = M[k];
        sum += mb * K::dWdh_ih(r, iha);
        dr += mb * ((vxa - VX[k]) * dx + (vya - VY[k]) * dy + (vza - VZ[k]) * dz) * K::F_ih(r, iha);
      }
      sum += M[ka] * K::dWdh_ih(0.0, iha);
      const double om = 1.0 + 1.0 / (3.0 * iha * p.rho[ka]) * sum;
      fl.omega[a] = om;
      fl.drho[a] = dr / om;
      fl.rho[a] += dt * fl.drho[a];
    }
  }
  p.cmask_epoch = p.epoch;
}
}  // namespace

void Solver::stage_fluid_continuity() {
  const int nt = resolve_threads(mdl_.threads);
  if (mdl_.kernel == KernelType::WendlandC2) continuity_loop<WendlandC2>(*this, nt, dt_pending_);
  else continuity_loop<CubicSpline>(*this, nt, dt_pending_);
}

namespace {
enum class VK { None, Morris, Monaghan };

struct PairParams {
  double nu2rho0;   // 2 nu rho_f (Morris)
  double eta;       // eta^2 = eta hbar^2
  double alpha;     // artificial viscosity
  double cs;
  double mu10;      // 10 mu / c_s (Monaghan physical: alpha = mu10/(rho h))
};

template <class K, VK V, bool AV>
void force_loop(Solver& S, const PairParams& pp, const int nt, double& nsum) {
  auto& p = S.fp_;
  FluidSet& fl = S.fluid_mut();
  const std::int64_t n = static_cast<std::int64_t>(fl.size());
  const bool keep_pv = !fl.a_pv.empty(), geps = !fl.grad_eps.empty();
  // the continuity pass of this step tested the same candidates (same positions and h): its
  // masks give the neighbour lists (the stages run in that order after each pack)
  if (p.cmask_epoch != p.epoch)
    throw Error(Status::SPHDEM_ERR_INTERNAL, "momentum stage without the continuity stage's neighbour masks");
  long long neigh = 0;
  // split by the neighbour counts the continuity pass just took (see there)
  const std::uint16_t* __restrict NC = p.ncnt.data();
  long long bounds[kMaxTeam + 1];
#pragma omp parallel num_threads(team_for_split(nt)) reduction(+ : neigh)
  {
    NeighbourScratch& nb = S.scratch(omp_thread());
#pragma omp single
    split_by_cost(n, omp_threads(), [&](long long a) { return NC[a] + kQueryCost; }, bounds);
    const std::int64_t a0 = bounds[omp_thread()], a1 = bounds[omp_thread() + 1];
    for (std::int64_t a = a0; a < a1; ++a) {
      const std::int32_t ka = p.owned_slot[a];
      const double xa = p.x[ka], ya = p.y[ka], za = p.z[ka], ha = p.h[ka], iha = p.ih[ka], ha4 = p.hh4[ka];
      const double vxa = p.vx[ka], vya = p.vy[ka], vza = p.vz[ka];
      const double rhoa = p.rho[ka], irhoa = p.irho[ka], pa = p.pterm[ka], ioa = p.iomega[ka];
      const int cnt = gather_replayed(p.grid, xa, ya, za, nb, p.cmask.data() + p.cmask_at[a]);
      const std::int32_t* __restrict idx = nb.idx.data();
      const double *__restrict X = p.x.data(), *__restrict Y = p.y.data(), *__restrict Z = p.z.data();
      const double *__restrict VX = p.vx.data(), *__restrict VY = p.vy.data(), *__restrict VZ = p.vz.data();
      const double *__restrict M = p.m.data(), *__restrict IH = p.ih.data(), *__restrict H = p.h.data();
      const double *__restrict PT = p.pterm.data(), *__restrict IOM = p.iomega.data();
      const double *__restrict RHO = p.rho.data(), *__restrict IRHO = p.irho.data();
      double ax = 0, ay = 0, az = 0, vx = 0, vy = 0, vz = 0;
      long long nn = 0;
#pragma omp simd reduction(+ : ax, ay, az, vx, vy, vz, nn)
      for (int q = 0; q < cnt; ++q) {
        const std::int32_t k = idx[q];
        const double dx = xa - X[k], dy = ya - Y[k], dz = za - Z[k];
        const double r2 = dx * dx + dy * dy + dz * dz;
        const double r = std::sqrt(r2);
        const double Fa = K::F_ih(r, iha), Fb = K::F_ih(r, IH[k]);
        nn += (r2 < ha4) ? 1 : 0;
        const double mb = M[k];
        const double dvx = vxa - VX[k], dvy = vya - VY[k], dvz = vza - VZ[k];
        const double vdotr = dvx * dx + dvy * dy + dvz * dz;
        // pressure: -m_b [P_a/(Om_a rho_a^2) F_a + P_b/(Om_b rho_b^2) F_b] r_ab
        double s = -mb * (pa * Fa + PT[k] * Fb);
        if constexpr (V == VK::Morris) {
          const double hbar = 0.5 * (ha + H[k]);
          const double rdw = 0.5 * r2 * (Fa * ioa + Fb * IOM[k]);  // r . gradbar W
          const double c = mb * pp.nu2rho0 * irhoa * IRHO[k] * rdw / (r2 + pp.eta * hbar * hbar);
          vx += c * dvx;
          vy += c * dvy;
          vz += c * dvz;
        }
        if constexpr (V == VK::Monaghan) {
          const double hbar = 0.5 * (ha + H[k]), rbar = 0.5 * (rhoa + RHO[k]);
          const double alpha = pp.mu10 / (rbar * hbar);
          const double usig = pp.cs + vdotr / r;
          const double Pi = -alpha * usig * vdotr / (2.0 * rbar * r);
          const double sv = -mb * Pi * (Fa + Fb);
          vx += sv * dx;
          vy += sv * dy;
          vz += sv * dz;
        }
        if constexpr (AV) {
          const double w = vdotr / r;
          const double av = mb * pp.alpha * (2.0 * pp.cs - 4.0 * w) * w / (rhoa + RHO[k]) * 0.5 * (Fa * ioa + Fb * IOM[k]);
          const double sa = vdotr < 0.0 ? av : 0.0;
          vx += sa * dx;
          vy += sa * dy;
          vz += sa * dz;
        }
        ax += s * dx;
        ay += s * dy;
        az += s * dz;
      }
      fl.a[a] = Vec3(ax + vx, ay + vy, az + vz);
      // the resolved acceleration the grains interpolate: pressure (with the model-A P grad(eps)/rho
      // term the body-force stage adds) and viscosity
      if (keep_pv) fl.a_pv[a] = fl.a[a] + (geps ? ((fl.P[a] / fl.rho[a]) * fl.grad_eps[a]).eval() : Vec3::Zero().eval());
      neigh += nn;
    }
  }
  nsum = static_cast<double>(neigh);
}

template <class K>
void dispatch_visc(Solver& S, const Model& m, const Effects& e, const PairParams& pp, int nt, double& ns) {
  const bool av = e.artificialViscosity && m.alpha_art > 0;
  if (!e.viscosity) {
    if (av) force_loop<K, VK::None, true>(S, pp, nt, ns);
    else force_loop<K, VK::None, false>(S, pp, nt, ns);
  } else if (m.visc == ViscModel::Morris) {
    if (av) force_loop<K, VK::Morris, true>(S, pp, nt, ns);
    else force_loop<K, VK::Morris, false>(S, pp, nt, ns);
  } else {
    if (av) force_loop<K, VK::Monaghan, true>(S, pp, nt, ns);
    else force_loop<K, VK::Monaghan, false>(S, pp, nt, ns);
  }
}
}  // namespace

void Solver::stage_fluid_forces() {
  const int nt = resolve_threads(mdl_.threads);
  PairParams pp;
  pp.nu2rho0 = 2.0 * mdl_.nu * mdl_.rho0;
  pp.eta = mdl_.eta;
  pp.alpha = mdl_.alpha_art;
  pp.cs = mdl_.cs;
  pp.mu10 = 10.0 * mdl_.mu / mdl_.cs;
  if (mdl_.kernel == KernelType::WendlandC2) dispatch_visc<WendlandC2>(*this, mdl_, eff_, pp, nt, neighbour_sum_);
  else dispatch_visc<CubicSpline>(*this, mdl_, eff_, pp, nt, neighbour_sum_);
}

// Slow path used only to explain a blow-up: the separate contributions at one fluid particle.
std::string Solver::diagnose_fluid(std::size_t a) const {
  std::ostringstream o;
  if (!eff_.fluid || fp_.owned_slot.size() != fl_.size() || a >= fl_.size()) return "no fluid diagnosis available";
  const auto& p = fp_;
  const std::int32_t ka = p.owned_slot[a];
  const double xa = p.x[ka], ya = p.y[ka], za = p.z[ka], ha = p.h[ka];
  const double rhoa = p.rho[ka];
  Vec3 apr = Vec3::Zero(), avi = Vec3::Zero(), aav = Vec3::Zero();
  int nn = 0, nwall = 0;
  bool nonfinite = false;
  p.grid.for_ranges(Vec3(xa, ya, za), [&](std::int32_t b, std::int32_t e) {
    for (std::int32_t k = b; k < e; ++k) {
      if (k == ka) continue;
      const Vec3 d(xa - p.x[k], ya - p.y[k], za - p.z[k]);
      const double r2 = d.squaredNorm(), hb = p.h[k];
      if (r2 >= std::max(4 * ha * ha, 4 * hb * hb) || r2 == 0) continue;
      const double r = std::sqrt(r2);
      const double Fa = kernel_F(mdl_.kernel, r, ha), Fb = kernel_F(mdl_.kernel, r, hb);
      ++nn;
      if (p.src[k] < 0) ++nwall;
      const Vec3 dv(p.vx[ka] - p.vx[k], p.vy[ka] - p.vy[k], p.vz[ka] - p.vz[k]);
      apr += -p.m[k] * (p.pterm[ka] * Fa + p.pterm[k] * Fb) * d;
      if (eff_.viscosity) {
        const double hbar = 0.5 * (ha + hb);
        const double rdw = 0.5 * r2 * (Fa * p.iomega[ka] + Fb * p.iomega[k]);
        avi += p.m[k] * 2 * mdl_.nu * mdl_.rho0 / (rhoa * p.rho[k]) * rdw / (r2 + mdl_.eta * hbar * hbar) * dv;
      }
      const double vdotr = dv.dot(d);
      if (eff_.artificialViscosity && vdotr < 0) {
        const double w = vdotr / r;
        aav += p.m[k] * mdl_.alpha_art * (2 * mdl_.cs - 4 * w) * w / (rhoa + p.rho[k]) * 0.5 * (Fa * p.iomega[ka] + Fb * p.iomega[k]) * d;
      }
      if (!std::isfinite(p.pterm[k]) || !std::isfinite(p.rho[k]) || !std::isfinite(p.vx[k])) nonfinite = true;
    }
  });
  struct T { const char* name; double mag; };
  std::vector<T> terms = {{"pressure gradient", apr.norm()}, {"physical viscosity", avi.norm()}, {"artificial viscosity", aav.norm()}};
  if (!fl_.f_cpl.empty()) terms.push_back({"two-way coupling reaction", fl_.f_cpl[a].norm() / fl_.m[a]});
  if (!fl_.grad_eps.empty()) terms.push_back({"porosity gradient (P grad eps / rho)", std::abs(fl_.P[a] / fl_.rho[a]) * fl_.grad_eps[a].norm()});
  if (!fl_.f_ext.empty()) terms.push_back({"external force", fl_.f_ext[a].norm() / fl_.m[a]});
  terms.push_back({"gravity", mdl_.g.norm()});
  const T* worst = &terms[0];
  for (const auto& t : terms)
    if (!std::isfinite(t.mag) || t.mag > worst->mag) { worst = &t; if (!std::isfinite(t.mag)) break; }
  o << "diverging term: " << worst->name << " (|a| = " << worst->mag << " m/s^2); terms:";
  for (const auto& t : terms) o << " " << t.name << " " << t.mag;
  o << "; rho = " << rhoa << " kg/m^3, P = " << p.P[ka] << " Pa, h = " << ha << " m, Omega = "
    << fl_.omega[a] << ", neighbours " << nn << " (" << nwall << " wall)";
  if (!fl_.eps.empty()) o << ", porosity " << fl_.eps[a];
  if (nonfinite) o << ", a neighbour has a non-finite state";
  return o.str();
}

}  // namespace sphdem
