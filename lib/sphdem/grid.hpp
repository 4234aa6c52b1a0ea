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
#include <vector>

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

class CellGrid {
 public:
  // Build from positions for interaction range 'range' with cells of range/reach; returns the
  // permutation (packed slot -> input index) in 'order'.
  // nt: threads for the bounding box and the cell assignment (the counting sort is serial).
  void build(const std::vector<Vec3>& pos, double range, std::vector<std::int32_t>& order, int reach = 1, int nt = 1);
  // Cell coordinates of a point, clamped to [-1, n] (outside cells are empty).
  inline void coords(const Vec3& p, int& i, int& j, int& k) const {
    i = clampc(static_cast<int>(std::floor((p[0] - origin[0]) * inv_cell)), nx);
    j = clampc(static_cast<int>(std::floor((p[1] - origin[1]) * inv_cell)), ny);
    k = clampc(static_cast<int>(std::floor((p[2] - origin[2]) * inv_cell)), nz);
  }
  // Call f(begin, end) for each contiguous range of packed slots in the cells within 'reach'
  // cells of p's cell (reach 1: 27 cells, 9 ranges; reach 2 with half-size cells: 125 cells,
  // 25 ranges, 42 % fewer candidates for the same cut-off).
  template <class Fn>
  inline void for_ranges(const Vec3& p, Fn&& f) const {
    if (nx == 0) return;
    int i, j, k;
    coords(p, i, j, k);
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
  int reach = 1;
  Vec3 origin = Vec3::Zero();
  double cell = 1.0, inv_cell = 1.0;
  int nx = 0, ny = 0, nz = 0;
  std::vector<std::int32_t> start;  // size ncells + 1
  std::vector<std::int32_t> cell_of, fill_;  // scratch

 private:
  static inline int clampc(int c, int n) { return c < -1 ? -1 : (c > n ? n : c); }
};

// Periodic images: for each point within 'range' of a periodic face, one image per combination of
// shifted axes. Throws if a periodic length is shorter than 'range' (one image would not suffice).
void make_ghosts(const std::vector<Vec3>& pos, const Box& box, double range,
                 std::vector<PackSource>& out, bool walls);

}  // namespace sphdem
