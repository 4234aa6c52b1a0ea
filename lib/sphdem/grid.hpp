// sphdem — cell grid over a set of points packed in cell order, with periodic ghost images.
//
// The neighbour structure is shared by every pair loop of a step. Owned particles, their periodic
// ghost images and (for the fluid) the wall particles are copied into "packed" arrays sorted by
// cell; each cell's particles are contiguous, and so are the three cells of a row along x, so a
// neighbour query visits 9 contiguous ranges. Each packed entry remembers its source (owned index
// or wall index) and the periodic shift, which is exactly what a distributed halo will need.
#pragma once
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include "error.hpp"
#include "memory.hpp"
#include "parallel.hpp"
#include "vec.hpp"

namespace sphdem {

struct Box {
  Vec3 lo = Vec3::Zero(), hi = Vec3::Zero();
  std::array<bool, 3> periodic{false, false, false};
  Vec3 length() const { return hi - lo; }
};

// Candidate entries before sorting: source kind/index and periodic shift.
struct PackSource {
  std::int32_t src;   // owned index >= 0, or -1 - wallIndex
  std::int8_t shift[3];
};

// The position of a candidate whose source is at x0, shifted by its periodic image in a box of
// lengths L. The shifts are -1, 0 or 1, so the products are exact: every evaluation of a candidate
// gives the same bits (the packs compute it where needed instead of holding it).
inline Vec3 image_position(const Vec3& x0, const PackSource& s, const Vec3& L) {
  return x0 + Vec3(s.shift[0] * L[0], s.shift[1] * L[1], s.shift[2] * L[2]);
}

class CellGrid {
 public:
  // Build from positions for interaction range 'range' with cells of range/reach; returns the
  // permutation (packed slot -> input index) in 'order'.
  // nt: threads (the bounding box, the cell assignment and the counting sort; the same order for
  // any count).
  void build(const std::vector<Vec3>& pos, double range, big_vector<std::int32_t>& order, int reach = 1, int nt = 1) {
    build_with(pos.size(), [&pos](std::size_t q) -> const Vec3& { return pos[q]; }, range, order, reach, nt);
  }
  // The same for n points given by pos_at(q) (a Vec3, or a reference to one), called twice per
  // point: the packs compute their candidates' positions (a source position plus a periodic
  // shift) instead of holding them in a scratch array.
  template <class PosAt>
  void build_with(std::size_t n, PosAt&& pos_at, double range, big_vector<std::int32_t>& order, int reach = 1, int nt = 1);
  // Cell coordinates of a point, clamped to [-1, n] (outside cells are empty).
  inline void coords(const Vec3& p, int& i, int& j, int& k) const {
    i = clampc(std::floor((p[0] - origin[0]) * inv_cell), nx);
    j = clampc(std::floor((p[1] - origin[1]) * inv_cell), ny);
    k = clampc(std::floor((p[2] - origin[2]) * inv_cell), nz);
  }
  // Call f(begin, end) for each contiguous range of packed slots in the cells within 'reach'
  // cells of p's cell (reach 1: 27 cells, 9 ranges; reach 2 with half-size cells: 125 cells,
  // 25 ranges, 42 % fewer candidates for the same cut-off).
  template <class Fn>
  inline void for_ranges(const Vec3& p, Fn&& f) const {
    if (nx == 0) return;
    int i, j, k;
    coords(p, i, j, k);
    for_ranges_ijk(i, j, k, f);
  }
  // The same ranges around cell c (an entry of cell_of: the cell of a point when the grid was built,
  // whichever way it has moved since).
  template <class Fn>
  inline void for_ranges_cell(std::int32_t c, Fn&& f) const {
    if (nx == 0) return;
    const int i = c % nx, j = (c / nx) % ny, k = c / (nx * ny);
    for_ranges_ijk(i, j, k, f);
  }
  template <class Fn>
  inline void for_ranges_ijk(int i, int j, int k, Fn&& f) const {
    const int i0 = std::max(i - reach, 0), i1 = std::min(i + reach, nx - 1);
    if (i0 > i1) return;
    const int k0 = std::max(k - reach, 0), k1 = std::min(k + reach, nz - 1);
    const int j0 = std::max(j - reach, 0), j1 = std::min(j + reach, ny - 1);
    for (int kk = k0; kk <= k1; ++kk) {
      for (int jj = j0; jj <= j1; ++jj) {
        const std::int64_t row = (static_cast<std::int64_t>(kk) * ny + jj) * nx;
        const std::int32_t b = start[row + i0], e = start[row + i1 + 1];
        if (b < e) f(b, e);
      }
    }
  }
  // A bound on the candidates one query visits (the fullest cell's slots times the cells within
  // reach), so that the queries' scratch is sized before the parallel loops that use it (an
  // allocation failing inside one could not be reported). (The exact maximum over the cells cost 3 %
  // of a 300k dam break's step at its rebuilds.)
  std::int64_t max_candidates() const {
    std::int32_t m = 0;
    const std::int64_t nc = static_cast<std::int64_t>(nx) * ny * nz;
    for (std::int64_t c = 0; c < nc; ++c) m = std::max(m, start[c + 1] - start[c]);
    const std::int64_t w = 2 * reach + 1;
    return static_cast<std::int64_t>(m) * w * w * w;
  }
  int reach = 1;
  // The grid spans the points' bounding box within [clip_lo, clip_hi] (the owner sets it: the
  // domain with a margin); points outside it fall into the boundary cells, where they still find
  // each other (the clamp keeps cells within reach within reach) and the rest find them by the
  // exact distance. A particle thrown far out by a blow-up then costs no grid of its extent: the
  // guard names it at the end of the step.
  Vec3 clip_lo = Vec3::Constant(-std::numeric_limits<double>::infinity());
  Vec3 clip_hi = Vec3::Constant(std::numeric_limits<double>::infinity());
  Vec3 origin = Vec3::Zero();
  double cell = 1.0, inv_cell = 1.0;
  int nx = 0, ny = 0, nz = 0;
  big_vector<std::int32_t> start;  // size ncells + 1
  // cell_of: per input point, its cell (kept until the next build); fill_: scratch of the threaded
  // sort, a row of cell offsets per thread
  big_vector<std::int32_t> cell_of, fill_;

 private:
  // (clamped as a double: a point far outside, beyond an int's range of cells, is then on its own
  // side of the grid instead of the integer conversion's undefined result)
  static inline int clampc(double c, int n) { return static_cast<int>(c < -1.0 ? -1.0 : (c > n ? static_cast<double>(n) : c)); }
};

template <class PosAt>
void CellGrid::build_with(std::size_t n, PosAt&& pos_at, double range, big_vector<std::int32_t>& order,
                          int reach_cells, int nt) {
  reach = reach_cells;
  const double cell_size = range / reach_cells;
  order.resize(n);
  if (n == 0) {
    nx = ny = nz = 0;
    start.assign(1, 0);
    return;
  }
  const std::int64_t ni = static_cast<std::int64_t>(n);
  nt = threads_for(ni, nt);
  const Vec3 p0 = pos_at(std::size_t{0});
  double l0 = p0[0], l1 = p0[1], l2 = p0[2], h0 = l0, h1 = l1, h2 = l2;
  int nonfinite = 0;
#pragma omp parallel for schedule(static) num_threads(nt) reduction(min : l0, l1, l2) reduction(max : h0, h1, h2) reduction(| : nonfinite)
  for (std::int64_t q = 0; q < ni; ++q) {
    const Vec3 p = pos_at(static_cast<std::size_t>(q));
    nonfinite |= std::isfinite(p[0] + p[1] + p[2]) ? 0 : 1;
    l0 = std::min(l0, p[0]); l1 = std::min(l1, p[1]); l2 = std::min(l2, p[2]);
    h0 = std::max(h0, p[0]); h1 = std::max(h1, p[1]); h2 = std::max(h2, p[2]);
  }
  Vec3 lo(l0, l1, l2), hi(h0, h1, h2);
  if (!(cell_size > 0.0) || !std::isfinite(cell_size))
    throw Error(Status::SPHDEM_ERR_INTERNAL, "cell grid: invalid cell size");
  if (nonfinite || !lo.allFinite() || !hi.allFinite())
    throw NumericError("a particle position is not finite (NaN or inf) while building the cell grid");
  lo = lo.cwiseMax(clip_lo).cwiseMin(clip_hi);
  hi = hi.cwiseMin(clip_hi).cwiseMax(lo);
  cell = cell_size;
  inv_cell = 1.0 / cell;
  origin = lo;
  auto dim = [&](int ax) {  // (as a double: an extent of any size)
    return std::max(1.0, std::floor((hi[ax] - lo[ax]) * inv_cell) + 1.0);
  };
  double cx = dim(0), cy = dim(1), cz = dim(2);
  const double cap = 4.0 * static_cast<double>(n) + 1e6;
  if (cx * cy * cz > cap) {
    // Sparse scenes (a few far-apart particles): coarsen so the grid stays small (an extent whose
    // product of cells overflows: by the logarithms)
    const double total = cx * cy * cz;
    const double f = std::isfinite(total) ? std::cbrt(total / cap) * 1.01
                                          : std::exp((std::log(cx) + std::log(cy) + std::log(cz) - std::log(cap)) / 3.0) * 1.01;
    cell *= f;
    inv_cell = 1.0 / cell;
    cx = dim(0), cy = dim(1), cz = dim(2);
    while (cx * cy * cz > cap) {  // (rounding at the extremes)
      cell *= 1.25;
      inv_cell = 1.0 / cell;
      cx = dim(0), cy = dim(1), cz = dim(2);
    }
  }
  nx = static_cast<int>(cx);
  ny = static_cast<int>(cy);
  nz = static_cast<int>(cz);
  const std::int64_t nc = static_cast<std::int64_t>(nx) * ny * nz;
  start.assign(nc + 1, 0);
  cell_of.resize(n);
#pragma omp parallel for schedule(static) num_threads(nt)
  for (std::int64_t q = 0; q < ni; ++q) {
    int i, j, k;
    coords(pos_at(static_cast<std::size_t>(q)), i, j, k);
    i = std::min(std::max(i, 0), nx - 1);
    j = std::min(std::max(j, 0), ny - 1);
    k = std::min(std::max(k, 0), nz - 1);
    cell_of[q] = static_cast<std::int32_t>((static_cast<std::int64_t>(k) * ny + j) * nx + i);
  }
  // stable counting sort. One thread, or more cells than half the points (the threads' rows of
  // cell offsets would outweigh the points: with the half-size cells of the fluid pack, 4.95 MB for
  // two threads in a 300k dam break, a part of the peak): in place, start[c] as the cell's cursor
  // and shifted back afterwards, no scratch.
  if (nt < 2 || 2 * nc > ni) {
    if (fill_.capacity() > 0) release(fill_);
    for (std::size_t q = 0; q < n; ++q) ++start[cell_of[q] + 1];
    for (std::int64_t c = 0; c < nc; ++c) start[c + 1] += start[c];
    for (std::size_t q = 0; q < n; ++q) order[start[cell_of[q]]++] = static_cast<std::int32_t>(q);
    // start[c] is now the end of cell c, the start of cell c + 1
    for (std::int64_t c = nc - 1; c > 0; --c) start[c] = start[c - 1];
    start[0] = 0;
    return;
  }
  // The same order from nt threads: thread t counts the cells of its contiguous chunk of points
  // (row t of fill_); a cell's slots then hold chunk 0's points, then chunk 1's, ..., each in input
  // order, as one thread would place them. The prefix runs over cell ranges, one per thread.
  nt = team_for_split(nt);
  fill_.resize(static_cast<std::size_t>(nt) * static_cast<std::size_t>(nc));
  std::int64_t part[kMaxTeam + 1] = {0};
#pragma omp parallel num_threads(nt)
  {
    const int t = omp_thread(), T = omp_threads();
    const std::int64_t q0 = ni * t / T, q1 = ni * (t + 1) / T;
    std::int32_t* row = fill_.data() + static_cast<std::size_t>(t) * static_cast<std::size_t>(nc);
    std::fill(row, row + nc, 0);
    for (std::int64_t q = q0; q < q1; ++q) ++row[cell_of[q]];
#pragma omp barrier
    const std::int64_t c0 = nc * t / T, c1 = nc * (t + 1) / T;
    std::int64_t sum = 0;
    for (std::int64_t c = c0; c < c1; ++c)
      for (int k = 0; k < T; ++k) sum += fill_[static_cast<std::size_t>(k) * nc + c];
    part[t + 1] = sum;
#pragma omp barrier
#pragma omp single
    for (int k = 0; k < T; ++k) part[k + 1] += part[k];
    std::int64_t run = part[t];
    for (std::int64_t c = c0; c < c1; ++c) {
      start[c] = static_cast<std::int32_t>(run);
      for (int k = 0; k < T; ++k) {
        std::int32_t& f = fill_[static_cast<std::size_t>(k) * nc + c];
        const std::int32_t cnt = f;
        f = static_cast<std::int32_t>(run);
        run += cnt;
      }
    }
#pragma omp barrier
    for (std::int64_t q = q0; q < q1; ++q) order[row[cell_of[q]]++] = static_cast<std::int32_t>(q);
  }
  start[nc] = static_cast<std::int32_t>(n);
}

// Periodic images: for each point within 'range' of a periodic face, one image per combination of
// shifted axes. Throws if a periodic length is shorter than 'range' (one image would not suffice).
// nt: threads (the images come out in the same order for any count).
void make_ghosts(const std::vector<Vec3>& pos, const Box& box, double range,
                 big_vector<PackSource>& out, bool walls, int nt = 1);

}  // namespace sphdem
