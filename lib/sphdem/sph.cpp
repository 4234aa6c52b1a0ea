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
// The filters' cut-off r^2 < (2h + skin)^2: the support and the neighbour structure's skin (with
// no skin, 4h^2 bit for bit: 2h is exact)
inline double filter_cut2(double h, double skin) {
  const double c = 2.0 * h + skin;
  return c * c;
}
}  // namespace

// h from the density estimated for the end of the step, rho^n + dt Drho^n.
void Solver::stage_fluid_h() {
  const int nt = resolve_threads(mdl_.threads);
  const std::int64_t n = static_cast<std::int64_t>(fl_.size());
  const double dt = dt_pending_;
  const double hfac = mdl_.hfac;
  double grow = 0;  // the largest increase of an h (the neighbour structure's reuse bound)
#pragma omp parallel for schedule(static) num_threads(nt) reduction(max : grow)
  for (std::int64_t i = 0; i < n; ++i) {
    const double h = hfac * std::cbrt(fl_.m[i] / (fl_.rho[i] + dt * fl_.drho[i]));
    grow = std::max(grow, h - fl_.h[i]);
    fl_.h[i] = h;
  }
  fluid_dh_ += grow;
}

void Solver::stage_fluid_porosity() { fluid_porosity(*this); }

// Tait equation of state with the porosity factor, from rho^{n+1}, into the packed fields the
// momentum loop reads (P itself only where the coupling reads it), and the predicted velocity
// v^{n+1/2} + dt/2 a^n that the velocity-dependent terms use.
void Solver::stage_fluid_eos() {
  const int nt = resolve_threads(mdl_.threads);
  const bool has_eps = !fl_.eps.empty();
  const bool uh = mdl_.h_const;
  const double B = mdl_.B, rho0 = mdl_.rho0, gam = mdl_.gamma;
  FluidPacked& p = fp_;
  const double half = 0.5 * dt_pending_;
  const std::int64_t nc = static_cast<std::int64_t>(p.src.size());
#pragma omp parallel for schedule(static) num_threads(nt)
  for (std::int64_t s = 0; s < nc; ++s) {
    const std::int32_t i = p.src[s];
    if (i < 0) continue;  // walls: set by the wall pressure stage
    const double rho = fl_.rho[i], om = fl_.omega[i];
    if (p.has_rho) p.rho[s] = rho;
    if (p.has_irho) p.irho[s] = 1.0 / rho;
    const double eps = has_eps ? fl_.eps[i] : 1.0;
    const double P = tait_pressure(rho, eps, rho0, B, gam);
    if (p.has_P) p.P[s] = P;
    if (!uh) p.iomega[s] = 1.0 / om;
    // eps P/(Omega rho^2): with the P grad(eps)/rho force (body-force stage) the fluid feels
    // -eps grad P (model A), the form an energy argument asks for when the EOS sees rho/eps
    p.pterm[s] = eps * P / (om * rho * rho);
    const Vec3 v = fl_.v[i] + half * fl_.a[i];
    p.vx[s] = v[0];
    p.vy[s] = v[1];
    p.vz[s] = v[2];
  }
}

void Solver::stage_fluid_pack() {
  FluidPacked& p = fp_;
  // The structure built at an earlier step still holds every pair within reach while no particle can
  // have moved, and no h grown, by half the skin since (neighbourSkin): refresh the slots' fields.
  const bool reuse = p.skin > 0 && p.built_gen == fluid_gen_ && 2.0 * (fluid_drift_ + fluid_dh_) < p.skin &&
                     p.owned_slot.size() == fl_.size();
  p.reused = reuse;
  if (!reuse) {
    ScopedTimer tb(prof_["fluid.pack/rebuild"]);
    build_fluid_pack();
  }
  const int nt = resolve_threads(mdl_.threads);
  const std::int64_t nci = static_cast<std::int64_t>(p.src.size());
  const bool uh = mdl_.h_const, has_eps = !fl_.eps.empty();
  const Vec3 L = box_.length();
  // (the fluid's positions continued across the periodic faces crossed since the build)
  const std::uint8_t* __restrict U = reuse && p.wrapped ? p.unwrap.data() : nullptr;
#pragma omp parallel for schedule(static) num_threads(nt)
  for (std::int64_t s = 0; s < nci; ++s) {
    PackSource src = p.source(static_cast<std::int32_t>(s));
    if (U && src.src >= 0 && U[src.src] != 13)
      for (int ax = 0; ax < 3; ++ax)
        src.shift[ax] = static_cast<std::int8_t>(src.shift[ax] + FluidPacked::shift_axis(U[src.src], ax));
    const Vec3 x = image_position(src.src >= 0 ? fl_.x[src.src] : wl_.x[-1 - src.src], src, L);
    p.x[s] = x[0];
    p.y[s] = x[1];
    p.z[s] = x[2];
    if (src.src < 0) continue;  // (a wall's other fields are set by the build and the wall stages)
    const std::int32_t i = src.src;
    if (!uh) {
      const double hs = fl_.h[i];
      p.h[s] = hs;
      p.ih[s] = 1.0 / hs;
    }
    const Vec3& v = fl_.v[i];  // v^{n+1/2}: the continuity pass drifts rho with it
    p.vx[s] = v[0];
    p.vy[s] = v[1];
    p.vz[s] = v[2];
    if (has_eps) p.eps[s] = fl_.eps[i];
  }
}

// Drops from the pack's order the walls none of whose copies has a fluid slot in the cells within
// reach, and renumbers the grid's cell starts; returns the number of slots left.
std::size_t Solver::compact_fluid_pack(std::size_t nc0, int nt) {
  FluidPacked& p = fp_;
  const std::size_t nw = wl_.size();
  if (nw == 0) return nc0;
  const std::int64_t n0 = static_cast<std::int64_t>(nc0);
  // Scratch in the slots' source array, which the fill after this writes anew (a buffer of its
  // own was, with the masks of the pack before, a part of the peak memory at a rebuild): fluid slots
  // before each slot, then kept slots before each slot.
  big_vector<std::int32_t>& run = p.src;
  run.resize(nc0 + 1);
  run[0] = 0;
  for (std::size_t s = 0; s < nc0; ++s) run[s + 1] = run[s] + (p.cand[p.order[s]].src >= 0 ? 1 : 0);
  std::vector<std::uint8_t> keep_wall(nw, 0);
  std::uint8_t* kw = keep_wall.data();
#pragma omp parallel for schedule(dynamic, 256) num_threads(nt)
  for (std::int64_t s = 0; s < n0; ++s) {
    const std::int32_t src = p.cand[p.order[s]].src;
    if (src >= 0) continue;
    bool any = false;
    p.grid.for_ranges_cell(p.grid.cell_of[p.order[s]], [&](std::int32_t b, std::int32_t e) {
      any = any || run[e] > run[b];
    });
    if (any) {
#pragma omp atomic write
      kw[-1 - src] = 1;  // (a wall and its images: any of them)
    }
  }
  // kept slots in order; run[s] becomes the number kept before slot s
  std::size_t k = 0;
  for (std::size_t s = 0; s < nc0; ++s) {
    run[s] = static_cast<std::int32_t>(k);
    const std::int32_t src = p.cand[p.order[s]].src;
    if (src >= 0 || kw[-1 - src]) p.order[k++] = p.order[s];
  }
  run[nc0] = static_cast<std::int32_t>(k);
  if (k != nc0) {
    p.order.resize(k);
    for (auto& st : p.grid.start) st = run[st];
  }
  return k;
}

// The candidates (owned particles, walls, periodic images) in cell order, their constant fields,
// the walls near the fluid and the room for the filters' masks.
void Solver::build_fluid_pack() {
  const int nt = resolve_threads(mdl_.threads);
  FluidPacked& p = fp_;
  const std::size_t nf = fl_.size(), nw = wl_.size();
  double hmax = 0;
  const std::int64_t nfi = static_cast<std::int64_t>(nf), nwi = static_cast<std::int64_t>(nw);
  // the candidates, their order and cells are a build's scratch: allocated where the masks were
  // (freed first; the build sizes them anew), freed at the end
  p.free_masks();
  // the owned particles and the walls as candidates (no shift), then their periodic images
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
  // reused until a particle may have moved by half the skin (without skin: searched every step)
  p.skin = mdl_.fluid_skin * 2.0 * hmax;
  p.built_gen = fluid_gen_;
  ++p.builds;
  // (the crossings of periodic faces are counted from this build on, where it may be reused)
  if (p.skin > 0 && (box_.periodic[0] || box_.periodic[1] || box_.periodic[2])) p.unwrap.assign(nf, 13);
  else release(p.unwrap);
  p.wrapped = false;
  fluid_drift_ = 0;
  fluid_dh_ = 0;
  double range = 2.0 * hmax;
  if (eff_.coupling && mdl_.hc_constant) range = std::max(range, 2.0 * mdl_.hc);
  range += p.skin;
  make_ghosts(fl_.x, box_, range, p.cand, false, nt);
  make_ghosts(wl_.x, box_, range, p.cand, true, nt);
  const std::size_t nc0 = p.cand.size();
  const Vec3 L = box_.length();
  auto pos_of = [&](std::size_t c) -> Vec3 {
    const PackSource& s = p.cand[c];
    return image_position(s.src >= 0 ? fl_.x[s.src] : wl_.x[-1 - s.src], s, L);
  };
  clip_grid(p.grid);
  p.grid.build_with(nc0, pos_of, range, p.order, 2, nt);
  reserve_scratch(p.grid);  // (an upper bound: the dry walls leave the grid below)
  // Walls with no fluid slot in the cells within reach have nothing to extrapolate from and are
  // within no fluid particle's reach (the same cells, seen from the fluid): they leave the pack
  // before its fields are allocated (in a dam break most of the tank is dry: at dx = 0.013 m
  // 100,844 of 141,344 walls). Dropping them keeps the order of the other slots, so every list, and
  // every sum, is the one the whole pack gave. A wall stays with all its periodic images when any of
  // them is near the fluid (an image takes its wall's values). A running count of fluid slots tells
  // whether a candidate range holds fluid: exact, since the ranges are those the wall stages search.
  const std::size_t nc = compact_fluid_pack(nc0, nt);
  // a per-slot array sized where something reads it, freed where nothing does
  auto hold = [nc](std::vector<double>& v, bool read) {
    if (read) v.resize(nc);
    else release(v);
  };
  for (auto* v : {&p.x, &p.y, &p.z, &p.vx, &p.vy, &p.vz, &p.m, &p.pterm}) hold(*v, true);
  // fcut (+inf for fluid, -1 for walls): the coupling's kind test (the wall stage filters on src)
  p.has_fcut = eff_.coupling;
  hold(p.fcut, p.has_fcut);
  // P per slot: read by the coupling's pressure sums only (the wall stage takes the fluid's own)
  p.has_P = eff_.coupling;
  hold(p.P, p.has_P);
  // rho per slot: read by the neighbours' side of the artificial and Monaghan viscosities only (the
  // continuity pass and the wall stage take the owned particles' own arrays)
  p.has_rho = (eff_.artificialViscosity && mdl_.alpha_art > 0) || (eff_.viscosity && mdl_.visc == ViscModel::Monaghan);
  hold(p.rho, p.has_rho);
  // 1/rho per slot: read by the Morris viscosity and the coupling only
  p.has_irho = (eff_.viscosity && mdl_.visc == ViscModel::Morris) || eff_.coupling;
  hold(p.irho, p.has_irho);
  // one smoothing length (smoothingLength constant): the loops take h, 1/h, 4h^2 and Omega = 1 as
  // scalars, and the pack holds no per-slot copies of them (nor, with any h, of the filters'
  // cut-offs (2 h + skin)^2: the filters compute them from h)
  const bool uh = mdl_.h_const;
  for (auto* v : {&p.h, &p.ih, &p.iomega}) hold(*v, !uh);
  const bool has_eps = !fl_.eps.empty();
  if (has_eps) p.eps.resize(nc);
  p.src.resize(nc);
  p.src.shrink_to_fit();  // (it was the compaction's scratch, one more than the candidates)
  // (no periodic images: every shift is zero, and none is held)
  const bool images = nc0 > nf + nw;
  if (images) p.shift.resize(nc);
  else release(p.shift);
  p.slot_cell.resize(nc);
  p.owned_slot.resize(nf);
  const std::int64_t nci = static_cast<std::int64_t>(nc);
#pragma omp parallel for schedule(static) num_threads(nt)
  for (std::int64_t s = 0; s < nci; ++s) {
    const std::int32_t c = p.order[s];
    const PackSource& src = p.cand[c];
    const Vec3 x = pos_of(static_cast<std::size_t>(c));
    p.x[s] = x[0];  // (positions for the wall test below; the fields follow in stage_fluid_pack)
    p.y[s] = x[1];
    p.z[s] = x[2];
    p.src[s] = src.src;
    if (images) p.shift[s] = FluidPacked::shift_code(src);
    p.slot_cell[s] = p.grid.cell_of[c];
    if (src.src >= 0) {
      const std::int32_t i = src.src;
      p.m[s] = fl_.m[i];
      if (p.has_fcut) p.fcut[s] = std::numeric_limits<double>::infinity();
      if (static_cast<std::size_t>(c) < nf) p.owned_slot[i] = static_cast<std::int32_t>(s);
    } else {
      const std::int32_t w = -1 - src.src;
      p.vx[s] = p.vy[s] = p.vz[s] = 0.0;  // set by the wall stage
      p.m[s] = wl_.m[w];
      if (p.has_rho) p.rho[s] = mdl_.rho0;
      if (!uh) {
        const double hs = wl_.h[w];
        p.h[s] = hs;
        p.ih[s] = 1.0 / hs;
        p.iomega[s] = 1.0;
      }
      if (p.has_P) p.P[s] = 0.0;
      if (p.has_fcut) p.fcut[s] = -1.0;
      if (has_eps) p.eps[s] = 1.0;
    }
  }
  // The wall stages evaluate the walls themselves; a periodic image of a wall takes its wall's values
  // (its own neighbourhood outside the box holds only the fluid images within reach of the face,
  // not all the fluid its wall sees)
  // (the walls left out: no fluid to extrapolate from, P = 0 and rho = rho_0 in the wall set)
  p.wall_slots.clear();
  p.wall_images.clear();
  p.wall_primary.assign(nw, -1);
  for (std::size_t s = 0; s < nc; ++s) {
    if (p.src[s] >= 0) continue;
    if (!images || p.shift[s] == 13) {  // (no shift: the wall itself)
      p.wall_primary[-1 - p.src[s]] = static_cast<std::int32_t>(s);
      p.wall_slots.push_back(static_cast<std::int32_t>(s));
    } else {
      p.wall_images.push_back(static_cast<std::int32_t>(s));
    }
  }
  for (std::size_t w = 0; w < nw; ++w)
    if (p.wall_primary[w] < 0) {
      wl_.P[w] = 0.0;
      wl_.rho[w] = mdl_.rho0;
    }
  if (p.wall_images.empty()) release(p.wall_primary);  // (only the images look their walls up)
  // the build's scratch freed: the slots hold their sources, images and cells
  release(p.cand);
  release(p.order);
  release(p.grid.cell_of);
  // one mass for every slot, bit for bit (smoothingLength constant): taken out of the pair sums
  p.m_uniform = 0;
  if (uh && nc > 0) {
    const double m0 = p.m[0];
    const double* __restrict PM = p.m.data();
    int differ = 0;
#pragma omp parallel for schedule(static) num_threads(threads_for(nci, nt)) reduction(| : differ)
    for (std::int64_t s = 1; s < nci; ++s) differ |= PM[s] != m0;
    if (!differ) p.m_uniform = m0;
  }
  ++p.epoch;  // the masks recorded before this pack do not describe its slots
  // room for the filters' masks of each query of the two recorded passes: the blocks of the cell
  // ranges it visits, then offsets (exact sizes: the buffers are a part of the peak memory)
  auto mask_offsets = [&](std::int64_t count, auto slot_of, std::vector<std::int64_t>& at, big_vector<std::uint8_t>& buf) {
    at.resize(static_cast<std::size_t>(count) + 1);
#pragma omp parallel for schedule(static) num_threads(threads_for(count, nt))
    for (std::int64_t q = 0; q < count; ++q) {
      const std::int32_t s = slot_of(q);
      std::int64_t blocks = 0;
      p.grid.for_ranges_cell(p.cell_of_slot(s), [&](std::int32_t b, std::int32_t e) { blocks += mask_blocks(b, e); });
      at[q + 1] = blocks;
    }
    at[0] = 0;
    for (std::int64_t q = 0; q < count; ++q) at[q + 1] += at[q];
    const std::size_t total = static_cast<std::size_t>(at[count]);
    // not doubled; and the old buffer freed first: a reserve would copy it, holding both for a moment
    // (the masks are written anew anyway)
    if (buf.capacity() < total) {
      release(buf);
      buf.reserve(total);
    }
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
// The candidates of the query of cell 'cell' (the query slot's cell at the pack's build) kept by
// filter (a filter_range call with a MaskWriter appended), written to nb.idx, returning their count;
// the masks go to dst (sized by the pack).
template <class Filter>
inline int gather_recorded(const CellGrid& grid, std::int32_t cell, NeighbourScratch& nb, std::uint8_t* dst,
                           Filter&& filter) {
  int cnt = 0;
  MaskWriter wr{dst};
  grid.for_ranges_cell(cell, [&](std::int32_t b, std::int32_t e) {
    nb.ensure(cnt + (e - b));
    cnt = filter(b, e, nb.idx.data(), cnt, wr);
  });
  return cnt;
}
// The same list again, from the masks recorded at src (the same cell: the same ranges, however far
// the query has moved since the build).
// The cell's ranges are cached in the thread's scratch (nb.fresh_ranges() at the start of a pass);
// taken from it anew after it has been sized, which may move it.
inline int gather_replayed(const CellGrid& grid, std::int32_t cell, NeighbourScratch& nb, const std::uint8_t* src) {
  CellRanges* cp = &nb.idx.ranges();
  if (cell != cp->cell) {
    CellRanges& cr = *cp;
    cr.n = 0;
    cr.total = 0;
    grid.for_ranges_cell(cell, [&](std::int32_t b, std::int32_t e) {
      if (cr.n < CellRanges::kMax) {
        cr.b[cr.n] = b;
        cr.e[cr.n] = e;
      }
      ++cr.n;
      cr.total += e - b;
    });
    cr.cell = cr.n <= CellRanges::kMax ? cell : -1;
  }
  int cnt = 0;
  if (cp->cell < 0) {  // (more ranges than the cache holds)
    grid.for_ranges_cell(cell, [&](std::int32_t b, std::int32_t e) {
      nb.ensure(cnt + (e - b));
      cnt = replay_range(src, b, e, nb.idx.data(), cnt);
    });
    return cnt;
  }
  nb.ensure(static_cast<std::size_t>(cp->total));
  const CellRanges& cr = nb.idx.ranges();
  std::int32_t* __restrict out = nb.idx.data();
  for (int r = 0; r < cr.n; ++r) cnt = replay_range(src, cr.b[r], cr.e[r], out, cnt);
  return cnt;
}

// sole (with_pressure only): no velocity pass ran before this one (densityIntegration
// trapezoidal, where the fluid's pressure is known before any pair pass): this pass records the
// candidates' masks at a build itself, and sets the velocities as the velocity pass does.
template <class K>
void wall_loop(Solver& S, const Model& mdl, WallSet& wl, bool with_pressure, int nt, bool sole = false) {
  auto& p = S.fp_;
  const std::int64_t nws = static_cast<std::int64_t>(p.wall_slots.size());
  const double B = mdl.B, rho0 = mdl.rho0, gam = mdl.gamma, igam = 1.0 / mdl.gamma;
  const Vec3 g = mdl.g;
  // the pressure pass replays the candidates the velocity pass of this step kept (same positions
  // and h): the stages run in that order after each pack
  // the velocity pass of a step that reuses the pack's structure replays its masks as well
  const bool replay = (with_pressure && !sole) || p.reused;
  const bool uh = mdl.h_const;  // one smoothing length: no per-slot 1/h, 4h^2 in the pack
  const double ih_u = uh ? 1.0 / mdl.h_uniform : 0.0;
  const double h4_u = filter_cut2(mdl.h_uniform, p.skin);
  if (replay && p.wmask_epoch != p.epoch)
    throw Error(Status::SPHDEM_ERR_INTERNAL, "wall pressure stage without the wall velocity stage's neighbour masks");
  SplitShares& shares = with_pressure ? S.balance_.wall_pressure : S.balance_.wall_velocity;
  int team = 1;
#pragma omp parallel num_threads(nt)
  {
    NeighbourScratch& nb = S.scratch(omp_thread());
    // contiguous ranges of equal candidate counts (the masks' sizes), in the shares the threads'
    // times gave
    const double t0 = wall_seconds();
    const std::int64_t* __restrict at = p.wmask_at.data();
    auto before = [at](long long q) { return at[q]; };
    const std::int64_t q0 = balanced_first(before, nws, kQueryCost, omp_thread(), omp_threads(), &shares);
    const std::int64_t q1 = balanced_first(before, nws, kQueryCost, omp_thread() + 1, omp_threads(), &shares);
    nb.fresh_ranges();
    for (std::int64_t q = q0; q < q1; ++q) {
      const std::int32_t s = p.wall_slots[q];
      const std::int32_t w = -1 - p.src[s];
      const double xw = p.x[s], yw = p.y[s], zw = p.z[s];
      const double ihw = uh ? ih_u : p.ih[s], hw4 = uh ? h4_u : filter_cut2(p.h[s], p.skin);
      int cnt;
      if (replay) {
        cnt = gather_replayed(p.grid, p.cell_of_slot(s), nb, p.wmask.data() + p.wmask_at[q]);
      } else {
        // fluid candidates within the wall particle's own support 2 h_w (its kernel is the one used)
        cnt = gather_recorded(p.grid, p.cell_of_slot(s), nb, p.wmask.data() + p.wmask_at[q],
                              [&](std::int32_t b, std::int32_t e, std::int32_t* out, int n, MaskWriter& wr) {
                                return filter_range<false, false, false, MaskWriter&, false, true>(
                                    p.x.data(), p.y.data(), p.z.data(), nullptr, b, e, xw, yw, zw, hw4, out, n, wr, 0.0,
                                    p.src.data());
                              });
      }
      const std::int32_t* __restrict idx = nb.idx.data();
      const double *__restrict X = p.x.data(), *__restrict Y = p.y.data(), *__restrict Z = p.z.data();
      const double *__restrict VX = p.vx.data(), *__restrict VY = p.vy.data(), *__restrict VZ = p.vz.data();
      const double* __restrict FR = S.fluid().rho.data();
      const std::int32_t* __restrict SRC = p.src.data();  // (the candidates are fluid: src >= 0)
      double sw = 0, sp = 0, srx = 0, sry = 0, srz = 0, svx = 0, svy = 0, svz = 0;
      // the fluid's pressure: the pack's where it holds it (coupling), else from rho (no porosity)
      auto pressure_pass = [&](auto held) {
        constexpr bool HeldP = decltype(held)::value;
        const double* __restrict PP = p.P.data();
#pragma omp simd reduction(+ : sw, sp, srx, sry, srz, svx, svy, svz)
        for (int t = 0; t < cnt; ++t) {
          const std::int32_t k = idx[t];
          const double dx = xw - X[k], dy = yw - Y[k], dz = zw - Z[k];
          const double W = K::W_ih(std::sqrt(dx * dx + dy * dy + dz * dz), ihw);
          const double rk = FR[SRC[k]];
          sw += W;
          svx += VX[k] * W;
          svy += VY[k] * W;
          svz += VZ[k] * W;
          sp += (HeldP ? PP[k] : Solver::tait_pressure(rk, 1.0, rho0, B, gam)) * W;
          const double rw = rk * W;
          srx += rw * dx;
          sry += rw * dy;
          srz += rw * dz;
        }
      };
      if (with_pressure) {
        if (p.has_P) pressure_pass(std::true_type{});
        else pressure_pass(std::false_type{});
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
      const Vec3 u = wl.u.empty() ? Vec3::Zero().eval() : wl.u[w];  // (empty: every wall at rest)
      const Vec3 vg = sw > 0 ? Vec3(2.0 * u - Vec3(svx, svy, svz) / sw) : u;
      p.vx[s] = vg[0];
      p.vy[s] = vg[1];
      p.vz[s] = vg[2];
      if (!with_pressure) continue;
      double Pw = sw > 0 ? (sp + g[0] * srx + g[1] * sry + g[2] * srz) / sw : 0.0;  // fixed wall: a_w = 0
      if (Pw < 0) Pw = 0;
      const double rw = rho0 * std::pow(Pw / B + 1.0, igam);
      if (p.has_P) p.P[s] = Pw;
      if (p.has_rho) p.rho[s] = rw;
      if (p.has_irho) p.irho[s] = 1.0 / rw;
      p.pterm[s] = Pw / (rw * rw);
      wl.P[w] = Pw;
      wl.rho[w] = rw;
    }
    shares.record(omp_thread(), wall_seconds() - t0);
    if (omp_thread() == 0) team = omp_threads();
  }
  shares.update(team);
  // the periodic images of the walls: their walls' values
  const std::int64_t nim = static_cast<std::int64_t>(p.wall_images.size());
#pragma omp parallel for schedule(static) num_threads(threads_for(nim, nt))
  for (std::int64_t q = 0; q < nim; ++q) {
    const std::int32_t s = p.wall_images[q], o = p.wall_primary[-1 - p.src[s]];
    p.vx[s] = p.vx[o];
    p.vy[s] = p.vy[o];
    p.vz[s] = p.vz[o];
    if (!with_pressure) continue;
    if (p.has_P) p.P[s] = p.P[o];
    if (p.has_rho) p.rho[s] = p.rho[o];
    if (p.has_irho) p.irho[s] = p.irho[o];
    p.pterm[s] = p.pterm[o];
  }
  if (!with_pressure || sole) p.wmask_epoch = p.epoch;  // (this pack's masks recorded, or replayed)
}
}  // namespace

void Solver::wall_extrapolate(bool with_pressure, bool sole) {
  const int nt = resolve_threads(mdl_.threads);
  if (mdl_.kernel == KernelType::WendlandC2) wall_loop<WendlandC2>(*this, mdl_, wl_, with_pressure, nt, sole);
  else wall_loop<CubicSpline>(*this, mdl_, wl_, with_pressure, nt, sole);
}

void Solver::stage_walls_velocity() { wall_extrapolate(false); }
void Solver::stage_walls_pressure() { wall_extrapolate(true); }
void Solver::stage_walls_both() { wall_extrapolate(true, true); }

// First neighbour pass: the grad-h term Omega_a and the continuity equation, evaluated with the
// half-step velocities at the new positions; the density is then drifted,
// rho^{n+1} = rho^n + dt Drho. Treating the density like a position (Stormer-Verlet for the
// acoustic rho-v pair) keeps the scheme free of the slow acoustic instability that a kick of the
// density with forward-predicted values shows.
namespace {
// The fluid candidates of owned particle a (slot ka, in cell): the masks its build recorded,
// replayed where the pack's structure is reused, else filtered within the squared cut-off cut2
// and recorded (the first pair pass of a step: the continuity pass, or the fused one).
template <bool UH>
inline int fluid_candidates(Solver::FluidPacked& p, NeighbourScratch& nb, std::int64_t a, std::int32_t cell, double xa, double ya,
                            double za, double cut2, bool reuse) {
  std::uint8_t* masks = p.cmask.data() + p.cmask_at[a];
  if (reuse) return gather_replayed(p.grid, cell, nb, masks);
  return gather_recorded(p.grid, cell, nb, masks, [&](std::int32_t b, std::int32_t e, std::int32_t* out, int n, MaskWriter& wr) {
    return filter_range<true, false, UH, MaskWriter&, !UH>(p.x.data(), p.y.data(), p.z.data(), UH ? nullptr : p.h.data(), b, e,
                                                           xa, ya, za, cut2, out, n, wr, p.skin);
  });
}

// The work of particle a in the first pair pass (see continuity_loop): its candidates (the masks'
// bytes) and the neighbours the pass counted at the step before.
inline long long first_pass_cost(const std::int64_t* at, const std::uint16_t* nc, long long a) {
  return 16 * (at[a + 1] - at[a]) + 7 * nc[a] + kQueryCost;
}

// UH: one smoothing length h_u for every particle (smoothingLength constant): Omega = 1, no grad-h
// sum, one cut-off.
// UM (with UH only): every slot's mass is p.m_uniform, taken out of the sum.
template <class K, bool UH, bool UM = false>
void continuity_loop(Solver& S, const int nt, const double dt, const double h_u) {
  auto& p = S.fp_;
  const double ih_u = 1.0 / h_u, h4_u = filter_cut2(h_u, p.skin);
  FluidSet& fl = S.fluid_mut();
  const std::int64_t n = static_cast<std::int64_t>(fl.size());
  // Contiguous ranges of particles of near-equal work, so that each thread keeps working on the
  // same particles (and their masks) in both passes and in the next steps. The work of a particle:
  // its candidates (the filter, 8 per mask byte) and, about 3.5 times as costly each, its
  // neighbours (the pair terms), counted in this pass for the momentum pass and the next step's
  // split (candidates alone gave one thread 60 % of a dam break's pair work: the particles first
  // in cell order, at the bottom, have more neighbours per candidate than those at the surface).
  if (p.ncnt.size() != static_cast<std::size_t>(n)) p.ncnt.assign(static_cast<std::size_t>(n), 0);
  const bool reuse = p.reused;
  if (reuse && p.cmask_epoch != p.epoch)
    throw Error(Status::SPHDEM_ERR_INTERNAL, "continuity stage: the reused neighbour structure has no recorded masks");
  std::uint16_t* __restrict NC = p.ncnt.data();
  const std::int64_t* __restrict at = p.cmask_at.data();
  long long bounds[kMaxTeam + 1];
  SplitShares& shares = S.balance_.continuity;
  int team = 1;
#pragma omp parallel num_threads(team_for_split(nt))
  {
    NeighbourScratch& nb = S.scratch(omp_thread());
#pragma omp single
    {
      split_by_cost(n, omp_threads(), [&](long long a) { return first_pass_cost(at, NC, a); }, bounds, &shares);
      team = omp_threads();
    }
    const double t0 = wall_seconds();
    nb.fresh_ranges();
    const std::int64_t a0 = bounds[omp_thread()], a1 = bounds[omp_thread() + 1];
    for (std::int64_t a = a0; a < a1; ++a) {
      const std::int32_t ka = p.owned_slot[a];
      const double xa = p.x[ka], ya = p.y[ka], za = p.z[ka];
      const double iha = UH ? ih_u : p.ih[ka], ha4 = UH ? h4_u : filter_cut2(p.h[ka], p.skin);
      const double vxa = p.vx[ka], vya = p.vy[ka], vza = p.vz[ka];
      // a step that reuses the pack's structure replays the masks its build recorded
      const int cnt = fluid_candidates<UH>(p, nb, a, p.cell_of_slot(ka), xa, ya, za, ha4, reuse);
      NC[a] = static_cast<std::uint16_t>(std::min(cnt, 65535));
      const std::int32_t* __restrict idx = nb.idx.data();
      const double *__restrict X = p.x.data(), *__restrict Y = p.y.data(), *__restrict Z = p.z.data();
      const double *__restrict VX = p.vx.data(), *__restrict VY = p.vy.data(), *__restrict VZ = p.vz.data();
      const double* __restrict M = p.m.data();
      // self term of the grad-h sum: m_a dW/dh(0, h_a)
      double dr = 0;
      if constexpr (UH) {
#pragma omp simd reduction(+ : dr)
        for (int q = 0; q < cnt; ++q) {
          const std::int32_t k = idx[q];
          const double dx = xa - X[k], dy = ya - Y[k], dz = za - Z[k];
          const double r = std::sqrt(dx * dx + dy * dy + dz * dz);
          const double vr = (vxa - VX[k]) * dx + (vya - VY[k]) * dy + (vza - VZ[k]) * dz;
          dr += UM ? vr * K::F_ih(r, iha) : M[k] * vr * K::F_ih(r, iha);
        }
        fl.drho[a] = UM ? p.m_uniform * dr : dr;  // (Omega stays 1)
      } else {
        double sum = 0;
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
        // (the density estimated for the end of the step, with which h was set)
        const double om = 1.0 + 1.0 / (3.0 * iha * (fl.rho[a] + dt * fl.drho[a])) * sum;
        fl.omega[a] = om;
        fl.drho[a] = dr / om;
      }
      fl.rho[a] += dt * fl.drho[a];
    }
    shares.record(omp_thread(), wall_seconds() - t0);
  }
  shares.update(team);
  p.cmask_epoch = p.epoch;
}
}  // namespace

void Solver::stage_fluid_continuity() {
  const int nt = resolve_threads(mdl_.threads);
  const bool wc2 = mdl_.kernel == KernelType::WendlandC2;
  const double hu = mdl_.h_uniform;
  if (mdl_.h_const) {
    const bool um = fp_.m_uniform > 0;
    if (wc2 && um) continuity_loop<WendlandC2, true, true>(*this, nt, dt_pending_, hu);
    else if (wc2) continuity_loop<WendlandC2, true>(*this, nt, dt_pending_, hu);
    else if (um) continuity_loop<CubicSpline, true, true>(*this, nt, dt_pending_, hu);
    else continuity_loop<CubicSpline, true>(*this, nt, dt_pending_, hu);
  } else {
    if (wc2) continuity_loop<WendlandC2, false>(*this, nt, dt_pending_, 1.0);
    else continuity_loop<CubicSpline, false>(*this, nt, dt_pending_, 1.0);
  }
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

// UH: one smoothing length h_u (smoothingLength constant): the two kernel gradients of a pair are
// one, Omega = 1.
// UM (with UH only): every slot's mass is p.m_uniform.
// FU (densityIntegration trapezoidal, with UH only): the continuity equation's rate in the same
// pass, from the same pairs: the pass records the candidates' masks itself at a build (there is no
// continuity pass), and corrects each density from the end-of-step prediction the step made with
// the old rate, rho^n + dt Drho^n, to rho^n + dt/2 (Drho^n + Drho^{n+1}).
template <class K, VK V, bool AV, bool UH, bool UM = false, bool FU = false>
void force_loop(Solver& S, const PairParams& pp, const int nt, double& nsum, const double h_u) {
  static_assert(!FU || UH, "the fused continuity pass needs one smoothing length");
  auto& p = S.fp_;
  const double ih_u = 1.0 / h_u, h4_u = 4.0 * h_u * h_u, m_u = p.m_uniform;
  const double hcut_u = filter_cut2(h_u, p.skin);  // (FU: the continuity pass's candidate test)
  const double half = 0.5 * S.dt_pending_public();
  FluidSet& fl = S.fluid_mut();
  const std::int64_t n = static_cast<std::int64_t>(fl.size());
  const bool keep_pv = !fl.a_pv.empty(), geps = !fl.grad_eps.empty();
  const bool reuse = !FU || p.reused;
  // the continuity pass of this step tested the same candidates (same positions and h): its
  // masks give the neighbour lists (the stages run in that order after each pack); fused, this
  // pass records them at a build and replays them otherwise
  if (reuse && p.cmask_epoch != p.epoch)
    throw Error(Status::SPHDEM_ERR_INTERNAL, FU ? "fused continuity and momentum stage: the reused neighbour structure has no recorded masks"
                                                : "momentum stage without the continuity stage's neighbour masks");
  if (FU && p.ncnt.size() != static_cast<std::size_t>(n)) p.ncnt.assign(static_cast<std::size_t>(n), 0);
  long long neigh = 0;
  // split by the neighbour counts the continuity pass just took (see there); fused, by the
  // continuity pass's estimate (candidates and the neighbours this pass counted at the step before)
  std::uint16_t* __restrict NC = p.ncnt.data();
  const std::int64_t* __restrict at = p.cmask_at.data();
  long long bounds[kMaxTeam + 1];
  SplitShares& shares = S.balance_.momentum;
  int team = 1;
#pragma omp parallel num_threads(team_for_split(nt)) reduction(+ : neigh)
  {
    NeighbourScratch& nb = S.scratch(omp_thread());
#pragma omp single
    {
      if constexpr (FU)
        split_by_cost(n, omp_threads(), [&](long long a) { return first_pass_cost(at, NC, a); }, bounds, &shares);
      else
        split_by_cost(n, omp_threads(), [&](long long a) { return NC[a] + kQueryCost; }, bounds, &shares);
      team = omp_threads();
    }
    const double t0 = wall_seconds();
    nb.fresh_ranges();
    const std::int64_t a0 = bounds[omp_thread()], a1 = bounds[omp_thread() + 1];
    for (std::int64_t a = a0; a < a1; ++a) {
      const std::int32_t ka = p.owned_slot[a];
      const double xa = p.x[ka], ya = p.y[ka], za = p.z[ka];
      // (ha4: the support 4 h^2, for the neighbour count; the lists hold the skin's pairs too)
      const double ha = UH ? h_u : p.h[ka], iha = UH ? ih_u : p.ih[ka], ha4 = UH ? h4_u : 4.0 * ha * ha;
      const double vxa = p.vx[ka], vya = p.vy[ka], vza = p.vz[ka];
      const double rhoa = (AV || V == VK::Monaghan) ? p.rho[ka] : 0.0, irhoa = V == VK::Morris ? p.irho[ka] : 0.0;
      const double pa = p.pterm[ka];
      const double ioa = UH ? 1.0 : p.iomega[ka];
      int cnt;
      if constexpr (FU) {
        cnt = fluid_candidates<true>(p, nb, a, p.cell_of_slot(ka), xa, ya, za, hcut_u, reuse);
        NC[a] = static_cast<std::uint16_t>(std::min(cnt, 65535));
      } else {
        cnt = gather_replayed(p.grid, p.cell_of_slot(ka), nb, p.cmask.data() + p.cmask_at[a]);
      }
      const std::int32_t* __restrict idx = nb.idx.data();
      const double *__restrict X = p.x.data(), *__restrict Y = p.y.data(), *__restrict Z = p.z.data();
      const double *__restrict VX = p.vx.data(), *__restrict VY = p.vy.data(), *__restrict VZ = p.vz.data();
      const double *__restrict M = p.m.data(), *__restrict IH = p.ih.data(), *__restrict H = p.h.data();
      const double *__restrict PT = p.pterm.data(), *__restrict IOM = p.iomega.data();
      const double *__restrict RHO = p.rho.data(), *__restrict IRHO = p.irho.data();
      double ax = 0, ay = 0, az = 0, vx = 0, vy = 0, vz = 0, dr = 0;
      long long nn = 0;
#pragma omp simd reduction(+ : ax, ay, az, vx, vy, vz, nn, dr)
      for (int q = 0; q < cnt; ++q) {
        const std::int32_t k = idx[q];
        const double dx = xa - X[k], dy = ya - Y[k], dz = za - Z[k];
        const double r2 = dx * dx + dy * dy + dz * dz;
        const double r = std::sqrt(r2);
        // (one smoothing length: F_b = F_a, Omega_b = 1)
        const double Fa = K::F_ih(r, iha), Fb = UH ? Fa : K::F_ih(r, IH[k]);
        const double iob = UH ? 1.0 : IOM[k], hb = UH ? h_u : H[k];
        nn += (r2 < ha4) ? 1 : 0;
        const double mb = UM ? m_u : M[k];
        const double dvx = vxa - VX[k], dvy = vya - VY[k], dvz = vza - VZ[k];
        const double vdotr = dvx * dx + dvy * dy + dvz * dz;
        // (FU) the continuity equation: Drho_a/Dt = sum_b m_b (v_a - v_b) . r_ab F_ab
        if constexpr (FU) dr += UM ? vdotr * Fa : mb * vdotr * Fa;
        // pressure: -m_b [P_a/(Om_a rho_a^2) F_a + P_b/(Om_b rho_b^2) F_b] r_ab
        double s = UH ? -mb * (pa + PT[k]) * Fa : -mb * (pa * Fa + PT[k] * Fb);
        // the mean gradient factor (F_a/Omega_a + F_b/Omega_b)/2
        const double fbar = UH ? Fa : 0.5 * (Fa * ioa + Fb * iob);
        if constexpr (V == VK::Morris) {
          const double hbar = UH ? h_u : 0.5 * (ha + hb);
          const double rdw = r2 * fbar;  // r . gradbar W
          const double c = mb * pp.nu2rho0 * irhoa * IRHO[k] * rdw / (r2 + pp.eta * hbar * hbar);
          vx += c * dvx;
          vy += c * dvy;
          vz += c * dvz;
        }
        // (the terms along r_ab in one factor: fewer sums for the loop to carry)
        if constexpr (V == VK::Monaghan) {
          const double hbar = UH ? h_u : 0.5 * (ha + hb), rbar = 0.5 * (rhoa + RHO[k]);
          const double alpha = pp.mu10 / (rbar * hbar);
          const double usig = pp.cs + vdotr / r;
          const double Pi = -alpha * usig * vdotr / (2.0 * rbar * r);
          s += -mb * Pi * (Fa + Fb);
        }
        if constexpr (AV) {
          // one division: q = 1/(r (rho_a + rho_b)) gives w = u_ab.r_ab/r and w/(rho_a + rho_b)
          const double rs = rhoa + RHO[k], q = 1.0 / (r * rs);
          const double w = vdotr * (q * rs);
          const double av = mb * pp.alpha * (2.0 * pp.cs - 4.0 * w) * (vdotr * q) * fbar;
          s += vdotr < 0.0 ? av : 0.0;
        }
        ax += s * dx;
        ay += s * dy;
        az += s * dz;
      }
      fl.a[a] = Vec3(ax + vx, ay + vy, az + vz);
      if constexpr (FU) {
        const double rate = UM ? m_u * dr : dr;
        fl.rho[a] += half * (rate - fl.drho[a]);  // (the pressure above was taken from the prediction)
        fl.drho[a] = rate;
      }
      // the resolved acceleration the grains interpolate: pressure (with the model-A P grad(eps)/rho
      // term the body-force stage adds) and viscosity
      if (keep_pv) fl.a_pv[a] = fl.a[a] + (geps ? ((p.P[ka] / fl.rho[a]) * fl.grad_eps[a]).eval() : Vec3::Zero().eval());
      neigh += nn;
    }
    shares.record(omp_thread(), wall_seconds() - t0);
  }
  shares.update(team);
  nsum = static_cast<double>(neigh);
  if constexpr (FU) p.cmask_epoch = p.epoch;
}

template <class K, bool UH, bool UM = false, bool FU = false>
void dispatch_visc(Solver& S, const Model& m, const Effects& e, const PairParams& pp, int nt, double& ns) {
  const bool av = e.artificialViscosity && m.alpha_art > 0;
  const double hu = UH ? m.h_uniform : 1.0;
  if (!e.viscosity) {
    if (av) force_loop<K, VK::None, true, UH, UM, FU>(S, pp, nt, ns, hu);
    else force_loop<K, VK::None, false, UH, UM, FU>(S, pp, nt, ns, hu);
  } else if (m.visc == ViscModel::Morris) {
    if (av) force_loop<K, VK::Morris, true, UH, UM, FU>(S, pp, nt, ns, hu);
    else force_loop<K, VK::Morris, false, UH, UM, FU>(S, pp, nt, ns, hu);
  } else {
    if (av) force_loop<K, VK::Monaghan, true, UH, UM, FU>(S, pp, nt, ns, hu);
    else force_loop<K, VK::Monaghan, false, UH, UM, FU>(S, pp, nt, ns, hu);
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
  const bool wc2 = mdl_.kernel == KernelType::WendlandC2;
  if (mdl_.h_const) {
    // (the uniform-mass loops for the Wendland kernel only, the one the matching configurations use)
    if (mdl_.rho_trap) {  // (densityIntegration trapezoidal: the continuity equation in this pass)
      if (wc2 && fp_.m_uniform > 0) dispatch_visc<WendlandC2, true, true, true>(*this, mdl_, eff_, pp, nt, neighbour_sum_);
      else if (wc2) dispatch_visc<WendlandC2, true, false, true>(*this, mdl_, eff_, pp, nt, neighbour_sum_);
      else dispatch_visc<CubicSpline, true, false, true>(*this, mdl_, eff_, pp, nt, neighbour_sum_);
    } else if (wc2 && fp_.m_uniform > 0) dispatch_visc<WendlandC2, true, true>(*this, mdl_, eff_, pp, nt, neighbour_sum_);
    else if (wc2) dispatch_visc<WendlandC2, true>(*this, mdl_, eff_, pp, nt, neighbour_sum_);
    else dispatch_visc<CubicSpline, true>(*this, mdl_, eff_, pp, nt, neighbour_sum_);
  } else {
    if (wc2) dispatch_visc<WendlandC2, false>(*this, mdl_, eff_, pp, nt, neighbour_sum_);
    else dispatch_visc<CubicSpline, false>(*this, mdl_, eff_, pp, nt, neighbour_sum_);
  }
}

// Slow path used only to explain a blow-up: the separate contributions at one fluid particle.
std::string Solver::diagnose_fluid(std::size_t a) const {
  std::ostringstream o;
  if (!eff_.fluid || fp_.owned_slot.size() != fl_.size() || a >= fl_.size()) return "no fluid diagnosis available";
  const auto& p = fp_;
  const std::int32_t ka = p.owned_slot[a];
  // (smoothingLength constant: the pack holds no per-slot h and 1/Omega)
  auto h_of = [&](std::int32_t k) { return mdl_.h_const ? mdl_.h_uniform : p.h[k]; };
  auto iom_of = [&](std::int32_t k) { return mdl_.h_const ? 1.0 : p.iomega[k]; };
  const double xa = p.x[ka], ya = p.y[ka], za = p.z[ka], ha = h_of(ka);
  // (the pack holds rho only for the artificial and Monaghan viscosities)
  auto rho_of = [&](std::int32_t k) { return p.src[k] >= 0 ? fl_.rho[p.src[k]] : wl_.rho[-1 - p.src[k]]; };
  const double rhoa = rho_of(ka);
  Vec3 apr = Vec3::Zero(), avi = Vec3::Zero(), aav = Vec3::Zero();
  int nn = 0, nwall = 0;
  bool nonfinite = false;
  p.grid.for_ranges_cell(p.cell_of_slot(ka), [&](std::int32_t b, std::int32_t e) {
    for (std::int32_t k = b; k < e; ++k) {
      if (k == ka) continue;
      const Vec3 d(xa - p.x[k], ya - p.y[k], za - p.z[k]);
      const double r2 = d.squaredNorm(), hb = h_of(k);
      if (r2 >= std::max(4 * ha * ha, 4 * hb * hb) || r2 == 0) continue;
      const double r = std::sqrt(r2);
      const double Fa = kernel_F(mdl_.kernel, r, ha), Fb = kernel_F(mdl_.kernel, r, hb);
      ++nn;
      if (p.src[k] < 0) ++nwall;
      const Vec3 dv(p.vx[ka] - p.vx[k], p.vy[ka] - p.vy[k], p.vz[ka] - p.vz[k]);
      apr += -p.m[k] * (p.pterm[ka] * Fa + p.pterm[k] * Fb) * d;
      if (eff_.viscosity) {
        const double hbar = 0.5 * (ha + hb);
        const double rdw = 0.5 * r2 * (Fa * iom_of(ka) + Fb * iom_of(k));
        avi += p.m[k] * 2 * mdl_.nu * mdl_.rho0 / (rhoa * rho_of(k)) * rdw / (r2 + mdl_.eta * hbar * hbar) * dv;
      }
      const double vdotr = dv.dot(d);
      if (eff_.artificialViscosity && vdotr < 0) {
        const double w = vdotr / r;
        aav += p.m[k] * mdl_.alpha_art * (2 * mdl_.cs - 4 * w) * w / (rhoa + rho_of(k)) * 0.5 * (Fa * iom_of(ka) + Fb * iom_of(k)) * d;
      }
      if (!std::isfinite(p.pterm[k]) || !std::isfinite(rho_of(k)) || !std::isfinite(p.vx[k])) nonfinite = true;
    }
  });
  struct T { const char* name; double mag; };
  std::vector<T> terms = {{"pressure gradient", apr.norm()}, {"physical viscosity", avi.norm()}, {"artificial viscosity", aav.norm()}};
  if (!fl_.f_cpl.empty()) terms.push_back({"two-way coupling reaction", fl_.f_cpl[a].norm() / fl_.m[a]});
  if (!fl_.grad_eps.empty()) terms.push_back({"porosity gradient (P grad eps / rho)", std::abs(fluid_pressure(a) / fl_.rho[a]) * fl_.grad_eps[a].norm()});
  if (!fl_.f_ext.empty()) terms.push_back({"external force", fl_.f_ext[a].norm() / fl_.m[a]});
  terms.push_back({"gravity", mdl_.g.norm()});
  const T* worst = &terms[0];
  for (const auto& t : terms)
    if (!std::isfinite(t.mag) || t.mag > worst->mag) { worst = &t; if (!std::isfinite(t.mag)) break; }
  o << "diverging term: " << worst->name << " (|a| = " << worst->mag << " m/s^2); terms:";
  for (const auto& t : terms) o << " " << t.name << " " << t.mag;
  o << "; rho = " << rhoa << " kg/m^3, P = " << fluid_pressure(a) << " Pa, h = " << ha << " m, Omega = "
    << fl_.omega[a] << ", neighbours " << nn << " (" << nwall << " wall)";
  if (!fl_.eps.empty()) o << ", porosity " << fl_.eps[a];
  if (nonfinite) o << ", a neighbour has a non-finite state";
  return o.str();
}

}  // namespace sphdem
