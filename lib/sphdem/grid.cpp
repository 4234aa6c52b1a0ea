#include "grid.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "error.hpp"
#include "parallel.hpp"

namespace sphdem {

void CellGrid::build(const std::vector<Vec3>& pos, double range,
                     std::vector<std::int32_t>& order, int reach_cells, int nt) {
  reach = reach_cells;
  const double cell_size = range / reach_cells;
  const std::size_t n = pos.size();
  order.resize(n);
  if (n == 0) {
    nx = ny = nz = 0;
    start.assign(1, 0);
    return;
  }
  const std::int64_t ni = static_cast<std::int64_t>(n);
  nt = threads_for(ni, nt);
  double l0 = pos[0][0], l1 = pos[0][1], l2 = pos[0][2], h0 = l0, h1 = l1, h2 = l2;
  int nonfinite = 0;
#pragma omp parallel for schedule(static) num_threads(nt) reduction(min : l0, l1, l2) reduction(max : h0, h1, h2) reduction(| : nonfinite)
  for (std::int64_t q = 0; q < ni; ++q) {
    const Vec3& p = pos[q];
    nonfinite |= std::isfinite(p[0] + p[1] + p[2]) ? 0 : 1;
    l0 = std::min(l0, p[0]); l1 = std::min(l1, p[1]); l2 = std::min(l2, p[2]);
    h0 = std::max(h0, p[0]); h1 = std::max(h1, p[1]); h2 = std::max(h2, p[2]);
  }
  Vec3 lo(l0, l1, l2), hi(h0, h1, h2);
  if (!(cell_size > 0.0) || !std::isfinite(cell_size))
    throw Error(Status::SPHDEM_ERR_INTERNAL, "cell grid: invalid cell size");
  if (nonfinite || !lo.allFinite() || !hi.allFinite())
    throw NumericError("a particle position is not finite (NaN or inf) while building the cell grid");
  cell = cell_size;
  inv_cell = 1.0 / cell;
  origin = lo;
  auto dim = [&](int ax) {
    const double cells = std::floor((hi[ax] - lo[ax]) * inv_cell) + 1.0;
    return static_cast<int>(std::max(1.0, cells));
  };
  nx = dim(0);
  ny = dim(1);
  nz = dim(2);
  const double total = static_cast<double>(nx) * ny * nz;
  if (total > 4.0 * static_cast<double>(n) + 1e6) {
    // Sparse scenes (a few far-apart particles): coarsen so the grid stays small.
    const double f = std::cbrt(total / (4.0 * static_cast<double>(n) + 1e6)) * 1.01;
    cell *= f;
    inv_cell = 1.0 / cell;
    nx = dim(0);
    ny = dim(1);
    nz = dim(2);
  }
  const std::int64_t nc = static_cast<std::int64_t>(nx) * ny * nz;
  start.assign(nc + 1, 0);
  cell_of.resize(n);
#pragma omp parallel for schedule(static) num_threads(nt)
  for (std::int64_t q = 0; q < ni; ++q) {
    int i, j, k;
    coords(pos[q], i, j, k);
    i = std::min(std::max(i, 0), nx - 1);
    j = std::min(std::max(j, 0), ny - 1);
    k = std::min(std::max(k, 0), nz - 1);
    cell_of[q] = static_cast<std::int32_t>((static_cast<std::int64_t>(k) * ny + j) * nx + i);
  }
  for (std::size_t q = 0; q < n; ++q) ++start[cell_of[q] + 1];
  for (std::int64_t c = 0; c < nc; ++c) start[c + 1] += start[c];
  // stable counting sort
  fill_.assign(start.begin(), start.end() - 1);
  for (std::size_t q = 0; q < n; ++q) order[fill_[cell_of[q]]++] = static_cast<std::int32_t>(q);
}

void make_ghosts(const std::vector<Vec3>& pos, const Box& box, double range,
                 std::vector<PackSource>& out, bool walls) {
  const Vec3 L = box.length();
  for (int ax = 0; ax < 3; ++ax)
    if (box.periodic[ax] && L[ax] < range)
      throw Error(Status::SPHDEM_ERR_INPUT,
                  "periodic length along " + std::string(1, "xyz"[ax]) +
                      " is shorter than the interaction range 2h (or the coupling/contact range); "
                      "enlarge the domain or refine the fluid");
  for (std::size_t q = 0; q < pos.size(); ++q) {
    int lo[3], hi[3];
    for (int ax = 0; ax < 3; ++ax) {
      lo[ax] = hi[ax] = 0;
      if (!box.periodic[ax]) continue;
      if (pos[q][ax] < box.lo[ax] + range) hi[ax] = 1;   // image at +L
      if (pos[q][ax] >= box.hi[ax] - range) lo[ax] = -1;  // image at -L
    }
    for (int sx = lo[0]; sx <= hi[0]; ++sx)
      for (int sy = lo[1]; sy <= hi[1]; ++sy)
        for (int sz = lo[2]; sz <= hi[2]; ++sz) {
          if (sx == 0 && sy == 0 && sz == 0) continue;
          PackSource s;
          s.src = walls ? -1 - static_cast<std::int32_t>(q) : static_cast<std::int32_t>(q);
          s.shift[0] = static_cast<std::int8_t>(sx);
          s.shift[1] = static_cast<std::int8_t>(sy);
          s.shift[2] = static_cast<std::int8_t>(sz);
          out.push_back(s);
        }
  }
}

}  // namespace sphdem
