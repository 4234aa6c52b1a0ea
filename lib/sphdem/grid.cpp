#include "grid.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "error.hpp"
#include "parallel.hpp"

namespace sphdem {

void make_ghosts(const std::vector<Vec3>& pos, const Box& box, double range,
                 big_vector<PackSource>& out, bool walls, int nt) {
  const Vec3 L = box.length();
  for (int ax = 0; ax < 3; ++ax)
    if (box.periodic[ax] && L[ax] < range)
      throw Error(Status::SPHDEM_ERR_INPUT,
                  "periodic length along " + std::string(1, "xyz"[ax]) +
                      " is shorter than the interaction range 2h (or the coupling/contact range); "
                      "enlarge the domain or refine the fluid");
  if (!(box.periodic[0] || box.periodic[1] || box.periodic[2])) return;
  // the image shifts of point q along each axis: lo..hi in {-1, 0, 1}
  auto span = [&](std::size_t q, int lo[3], int hi[3]) {
    int count = 1;
    for (int ax = 0; ax < 3; ++ax) {
      lo[ax] = hi[ax] = 0;
      if (!box.periodic[ax]) continue;
      if (pos[q][ax] < box.lo[ax] + range) hi[ax] = 1;   // image at +L
      if (pos[q][ax] >= box.hi[ax] - range) lo[ax] = -1;  // image at -L
      count *= hi[ax] - lo[ax] + 1;
    }
    return count - 1;
  };
  // Two passes over the same contiguous chunks of points, one per thread: the images' count, then
  // the images written from each chunk's offset, in the order one thread writes them.
  const std::int64_t n = static_cast<std::int64_t>(pos.size());
  const int T = team_for_split(threads_for(n, nt));
  std::int64_t counts[kMaxTeam + 1] = {0};
  const std::size_t first = out.size();
  RegionFailure fail;  // (the images' array grows)
#pragma omp parallel num_threads(T)
  {
    const int t = omp_thread(), nth = omp_threads();
    const std::int64_t q0 = n * t / nth, q1 = n * (t + 1) / nth;
    std::int64_t c = 0;
    int lo[3], hi[3];
    for (std::int64_t q = q0; q < q1; ++q) c += span(static_cast<std::size_t>(q), lo, hi);
    counts[t + 1] = c;
#pragma omp barrier
#pragma omp single
    fail.run([&] {
      for (int k = 0; k < nth; ++k) counts[k + 1] += counts[k];
      out.resize(first + static_cast<std::size_t>(counts[nth]));
    });
    std::size_t o = first + static_cast<std::size_t>(counts[t]);
    for (std::int64_t q = q0; q < (fail.failed() ? q0 : q1); ++q) {
      if (span(static_cast<std::size_t>(q), lo, hi) == 0) continue;
      for (int sx = lo[0]; sx <= hi[0]; ++sx)
        for (int sy = lo[1]; sy <= hi[1]; ++sy)
          for (int sz = lo[2]; sz <= hi[2]; ++sz) {
            if (sx == 0 && sy == 0 && sz == 0) continue;
            PackSource& s = out[o++];
            s.src = walls ? -1 - static_cast<std::int32_t>(q) : static_cast<std::int32_t>(q);
            s.shift[0] = static_cast<std::int8_t>(sx);
            s.shift[1] = static_cast<std::int8_t>(sy);
            s.shift[2] = static_cast<std::int8_t>(sz);
          }
    }
  }
  fail.rethrow();
}

}  // namespace sphdem
