// sphdemSeed — the setFields-like seeder: reads system/seedDict and writes the particles of the
// start time directory (<startTime>/particles.h5): fluid on lattices filling boxes, cylinders and
// spheres (spacing Delta eps^(-1/3) in porous regions, hydrostatic density; optionally jittered off
// their lattice points), wall particles behind wall planes or in boxes, and grains on a lattice at a
// porosity, at random positions without overlap, or at single points; then an optional perturbation
// expression of the grain positions.
// Everything is validated before anything is written; on any error the case is left untouched.
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include "foam_cli.hpp"
#include "fsutil.hpp"
#include "sphdem/case.hpp"
#include "sphdem/dict.hpp"
#include "sphdem/expr.hpp"
#include "sphdem/grid.hpp"
#include "sphdem/solver.hpp"

using namespace sphdem;

namespace {

struct Phase3 {
  std::vector<double> x, v, m, rho, d, rp;
  std::size_t n() const { return x.size() / 3; }
};

const std::string SD = "system/seedDict";

// Region names in dictionary order (the store sorts them; the order sets the ids).
std::vector<std::string> region_names(const dict::Dict& root, const std::string& group) {
  std::vector<std::string> out;
  const dict::Entry* g = root.find(group);
  if (!g || !g->is_dict()) return out;
  const dict::Entry* r = g->dict->find("regions");
  if (!r) return out;
  if (!r->is_dict()) dict::fail_at(r->loc, "regions", "expected a sub-dictionary of named regions { name { type ...; } }");
  for (const auto& e : r->dict->entries) {
    if (!e.is_dict()) dict::fail_at(e.loc, e.keyword, "expected a region sub-dictionary { type ...; ... }");
    out.push_back(e.keyword);
  }
  return out;
}

std::string where(const dict::Dict& root, const std::string& group, const std::string& region) {
  const dict::Entry* g = root.find(group);
  const dict::Entry* r = g && g->is_dict() ? g->dict->find("regions") : nullptr;
  const dict::Entry* e = r && r->is_dict() ? r->dict->find(region) : nullptr;
  return e ? e->loc.str() + ": region '" + region + "'" : SD + ": region '" + region + "'";
}

struct Shape {
  std::string type;
  Vec3 lo, hi, c, p1, p2;
  double r = 0;
  bool inside(const Vec3& x) const {
    if (type == "box" || type == "point") return (x.array() >= lo.array()).all() && (x.array() < hi.array()).all();
    if (type == "sphere") return (x - c).norm() < r;
    const Vec3 a = p2 - p1;
    const double s = (x - p1).dot(a) / a.squaredNorm();
    if (s < 0 || s >= 1) return false;
    return (x - p1 - s * a).norm() < r;
  }
};

Shape shape_of(const ParamStore& p, const std::string& base, const std::string& loc) {
  Shape s;
  s.type = p.word(base + "/type");
  auto need = [&](const char* k) {
    if (!p.has(base + "/" + k)) throw Error(Status::SPHDEM_ERR_INPUT, loc + ": a " + s.type + " needs '" + k + "'");
  };
  if (s.type == "box") {
    need("min");
    need("max");
    s.lo = p.vector(base + "/min");
    s.hi = p.vector(base + "/max");
    if (!((s.hi - s.lo).array() > 0).all()) throw Error(Status::SPHDEM_ERR_INPUT, loc + ": max must exceed min along every axis");
  } else if (s.type == "sphere") {
    need("centre");
    need("radius");
    s.c = p.vector(base + "/centre");
    s.r = p.real(base + "/radius");
    s.lo = s.c - Vec3::Constant(s.r);
    s.hi = s.c + Vec3::Constant(s.r);
  } else if (s.type == "cylinder") {
    need("point1");
    need("point2");
    need("radius");
    s.p1 = p.vector(base + "/point1");
    s.p2 = p.vector(base + "/point2");
    s.r = p.real(base + "/radius");
    if (!((s.p2 - s.p1).norm() > 0)) throw Error(Status::SPHDEM_ERR_INPUT, loc + ": point1 and point2 must differ");
    s.lo = s.p1.cwiseMin(s.p2) - Vec3::Constant(s.r);
    s.hi = s.p1.cwiseMax(s.p2) + Vec3::Constant(s.r);
  }
  return s;
}

// lattice points of spacing ~sp in the bounding box of 'sh', fitted to the box extent. With
// cell_volume > 0 the cell keeps that volume exactly (a grain lattice keeps the porosity asked
// for): x and y are fitted to the box (periodic cross-sections need that), z takes the spacing
// the volume leaves, and the layers are centred in the box (the lattice may be up to half a
// spacing shorter or taller than the box).
// fcc: a face-centred cubic lattice instead, four points per cell (the cell's edge sp 4^(1/3), so
// that each point keeps the volume sp^3: cell holds the cell, a quarter of its volume per point).
void lattice(const Shape& sh, double sp, std::vector<Vec3>& out, Vec3& cell, double cell_volume = 0,
             bool fcc = false) {
  if (fcc) sp *= std::cbrt(4.0);
  int n[3];
  for (int a = 0; a < 3; ++a) {
    const double L = sh.hi[a] - sh.lo[a];
    n[a] = std::max(1, static_cast<int>(std::lround(L / sp)));
    cell[a] = L / n[a];
  }
  double z0 = 0;
  if (cell_volume > 0) {
    const double L = sh.hi[2] - sh.lo[2];
    cell[2] = cell_volume / (cell[0] * cell[1]);
    n[2] = std::max(1, static_cast<int>(std::lround(L / cell[2])));
    z0 = 0.5 * (L - n[2] * cell[2]);
  }
  // (fcc: the four sites at the cell's corner and face centres, shifted by a quarter cell so that
  // the lattice sits symmetrically in the box, as the cubic one does by half a cell)
  static const double kFcc[4][3] = {{0.25, 0.25, 0.25}, {0.75, 0.75, 0.25}, {0.75, 0.25, 0.75}, {0.25, 0.75, 0.75}};
  static const double kCubic[1][3] = {{0.5, 0.5, 0.5}};
  const double(*basis)[3] = fcc ? kFcc : kCubic;
  const int nb = fcc ? 4 : 1;
  for (int k = 0; k < n[2]; ++k)
    for (int j = 0; j < n[1]; ++j)
      for (int i = 0; i < n[0]; ++i)
        for (int b = 0; b < nb; ++b) {
          const Vec3 x = sh.lo + Vec3((i + basis[b][0]) * cell[0], (j + basis[b][1]) * cell[1],
                                      z0 + (k + basis[b][2]) * cell[2]);
          if (sh.inside(x)) out.push_back(x);
        }
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"sphdemSeed: write the initial particles of a case from system/seedDict"};
  std::string case_dir = ".";
  app.add_option("--case", case_dir, "case directory")->capture_default_str();
  app.footer("Options take a single dash, OpenFOAM style: sphdemSeed -case cases/damBreak");
  if (int rc = foamcli::parse(app, argc, argv); rc >= 0) return rc;
  try {
    ParamStore p;
    load_case_parameters(case_dir, p);
    const std::string sdfile = case_dir + "/system/seedDict";
    const dict::File f = dict::parse_file(sdfile, "system/seedDict");
    load_dictionary(p, *f.root, SD);
    const dict::Dict& root = *f.root;

    const double rho0 = p.real("constant/transportProperties/rho");
    const Vec3 g = p.vector("constant/g/value");
    const Vec3 dlo = p.vector("constant/domain/min"), dhi = p.vector("constant/domain/max");
    Phase3 fl, wl, gr;
    std::vector<double> fl_eps;  // nominal porosity of each fluid particle's region

    // ---- fluid ----------------------------------------------------------------------------
    const auto fregions = region_names(root, "fluid");
    double spacing = 0;
    if (!fregions.empty() || p.has(SD + "/fluid/spacing")) spacing = p.real(SD + "/fluid/spacing");
    if (!fregions.empty()) {
      const bool hydro = p.word(SD + "/fluid/density") == "hydrostatic";
      double cs = 0, gam = 7;
      if (hydro) {
        cs = p.real("constant/transportProperties/soundSpeed");
        gam = p.real("constant/transportProperties/gamma");
        if (std::abs(g[0]) > 1e-12 * g.norm() || std::abs(g[1]) > 1e-12 * g.norm())
          throw Error(Status::SPHDEM_ERR_INPUT, "system/seedDict: fluid/density hydrostatic needs gravity along z (constant/g/value)");
      }
      double H = -1e300;
      const bool fcc = p.word(SD + "/fluid/lattice") == "fcc";
      std::vector<std::pair<std::vector<Vec3>, std::pair<Vec3, double>>> per;  // points, (cell, eps)
      std::vector<Vec3> vel;
      for (const auto& name : fregions) {
        const std::string base = SD + "/fluid/regions/" + name, loc = where(root, "fluid", name);
        const Shape sh = shape_of(p, base, loc);
        const double eps = p.real(base + "/porosity");
        if (!(eps > 0)) throw Error(Status::SPHDEM_ERR_INPUT, loc + ": porosity must be positive");
        std::vector<Vec3> pts;
        Vec3 cell;
        lattice(sh, spacing * std::pow(eps, -1.0 / 3.0), pts, cell, 0, fcc);
        if (pts.empty()) throw Error(Status::SPHDEM_ERR_INPUT, loc + ": the region holds no lattice point (smaller than the spacing?)");
        H = std::max(H, sh.hi[2]);
        per.push_back({pts, {cell, eps}});
        vel.push_back(p.vector(base + "/velocity"));
      }
      if (p.has(SD + "/fluid/freeSurface")) H = p.real(SD + "/fluid/freeSurface");
      const double B = hydro ? rho0 * cs * cs / gam : 1;
      // jitter: each coordinate moved by a uniform amount within +-jitter x the region's
      // spacing along it (one random stream for all regions, in their order). The lattice points
      // lie at least half a spacing inside their region's box and jitter <= 0.45, so a point
      // stays in its box (and the domain: no periodic wrap is needed); m/rho stays the lattice
      // cell's volume, with the hydrostatic density of the moved point
      const double jitter = p.real(SD + "/fluid/jitter");
      std::mt19937_64 jrng(static_cast<std::uint64_t>(p.integer(SD + "/fluid/seed")));
      std::uniform_real_distribution<double> J(-1.0, 1.0);
      for (std::size_t r = 0; r < per.size(); ++r) {
        const Vec3 cell = per[r].second.first;
        const double eps = per[r].second.second, vol = cell[0] * cell[1] * cell[2] / (fcc ? 4.0 : 1.0);
        // the spacing of the points along each axis (an fcc cell holds two layers per edge)
        const Vec3 step = fcc ? Vec3(cell * 0.5) : cell;
        for (Vec3 x : per[r].first) {
          if (jitter > 0)
            for (int a = 0; a < 3; ++a) x[a] += jitter * step[a] * J(jrng);
          double rf = rho0;
          if (hydro) rf = rho0 * std::pow(std::max(0.0, rho0 * std::abs(g[2]) * (H - x[2])) / B + 1.0, 1.0 / gam);
          fl.x.insert(fl.x.end(), {x[0], x[1], x[2]});
          fl.v.insert(fl.v.end(), {vel[r][0], vel[r][1], vel[r][2]});
          fl.rho.push_back(eps * rf);
          fl.m.push_back(eps * rf * vol);  // m/rho = the lattice cell's volume per point exactly
          fl_eps.push_back(eps);
        }
      }
    }

    // ---- walls ----------------------------------------------------------------------------
    const auto wregions = region_names(root, "walls");
    if (!wregions.empty()) {
      const double ws = p.has(SD + "/walls/spacing") ? p.real(SD + "/walls/spacing") : spacing;
      if (!(ws > 0)) throw Error(Status::SPHDEM_ERR_INPUT, "system/seedDict: walls/spacing (or fluid/spacing) is needed for wall particles");
      const int layers = static_cast<int>(p.integer(SD + "/walls/layers"));
      std::vector<Vec3> pts;
      std::vector<Vec3> vels;
      for (const auto& name : wregions) {
        const std::string base = SD + "/walls/regions/" + name, loc = where(root, "walls", name);
        const Vec3 u = p.vector(base + "/velocity");
        const std::size_t before = pts.size();
        if (p.word(base + "/type") == "plane") {
          const std::string face = p.word(base + "/face");
          if (!p.has(base + "/position")) throw Error(Status::SPHDEM_ERR_INPUT, loc + ": a plane needs 'position'");
          const double pos = p.real(base + "/position");
          const int ax = face[0] - 'x';
          const bool lo = face.substr(1) == "Min";
          Shape sh;
          sh.type = "box";
          sh.lo = dlo;
          sh.hi = dhi;
          sh.lo[ax] = lo ? pos - layers * ws : pos;
          sh.hi[ax] = lo ? pos : pos + layers * ws;
          Vec3 cell;
          std::vector<Vec3> q;
          // along the plane: the domain extent at the wall spacing; across: exactly 'layers'
          int n[3];
          for (int a = 0; a < 3; ++a) n[a] = std::max(1, static_cast<int>(std::lround((sh.hi[a] - sh.lo[a]) / ws)));
          n[ax] = layers;
          for (int a = 0; a < 3; ++a) cell[a] = (sh.hi[a] - sh.lo[a]) / n[a];
          for (int k = 0; k < n[2]; ++k)
            for (int j = 0; j < n[1]; ++j)
              for (int i = 0; i < n[0]; ++i) pts.push_back(sh.lo + Vec3((i + 0.5) * cell[0], (j + 0.5) * cell[1], (k + 0.5) * cell[2]));
        } else {
          const Shape sh = shape_of(p, base, loc);
          Vec3 cell;
          lattice(sh, ws, pts, cell);
        }
        if (pts.size() == before) throw Error(Status::SPHDEM_ERR_INPUT, loc + ": the wall region holds no particle");
        vels.resize(pts.size(), u);
      }
      // corners where planes meet are filled once
      std::vector<char> dup(pts.size(), 0);
      {
        CellGrid grid;
        big_vector<std::int32_t> order;
        grid.build(pts, 0.5 * ws, order);
        for (std::size_t s = 0; s < order.size(); ++s) {
          const std::int32_t i = order[s];
          if (dup[i]) continue;
          grid.for_ranges(pts[i], [&](std::int32_t b, std::int32_t e) {
            for (std::int32_t t = b; t < e; ++t) {
              const std::int32_t j = order[t];
              if (j > i && !dup[j] && (pts[j] - pts[i]).norm() < 0.5 * ws) dup[j] = 1;
            }
          });
        }
      }
      for (std::size_t i = 0; i < pts.size(); ++i) {
        if (dup[i]) continue;
        wl.x.insert(wl.x.end(), {pts[i][0], pts[i][1], pts[i][2]});
        wl.v.insert(wl.v.end(), {vels[i][0], vels[i][1], vels[i][2]});
        wl.m.push_back(rho0 * ws * ws * ws);
      }
    }

    // ---- grains ---------------------------------------------------------------------------
    const auto gregions = region_names(root, "grains");
    if (!gregions.empty()) {
      const double d = p.has(SD + "/grains/diameter") ? p.real(SD + "/grains/diameter") : p.real("constant/grainProperties/diameter");
      const double rp = p.has(SD + "/grains/density") ? p.real(SD + "/grains/density") : p.real("constant/grainProperties/rho");
      const double V = kPi * d * d * d / 6;
      std::vector<Vec3> pts, vels;
      for (const auto& name : gregions) {
        const std::string base = SD + "/grains/regions/" + name, loc = where(root, "grains", name);
        const std::string type = p.word(base + "/type");
        const Vec3 u = p.vector(base + "/velocity");
        const std::size_t before = pts.size();
        if (type == "point") {
          if (!p.has(base + "/position")) throw Error(Status::SPHDEM_ERR_INPUT, loc + ": a point needs 'position'");
          pts.push_back(p.vector(base + "/position"));
        } else {
          const Shape sh = shape_of(p, base, loc);
          const std::string fill = p.word(base + "/fill");
          const bool has_eps = p.has(base + "/porosity");
          const std::int64_t number = p.integer(base + "/number");
          if (fill == "lattice") {
            if (!has_eps) throw Error(Status::SPHDEM_ERR_INPUT, loc + ": fill lattice needs 'porosity'");
            const double eps = p.real(base + "/porosity");
            if (!(eps < 1)) throw Error(Status::SPHDEM_ERR_INPUT, loc + ": a lattice needs porosity < 1");
            const double s = std::cbrt(V / (1 - eps));
            if (s < d) throw Error(Status::SPHDEM_ERR_INPUT, loc + ": porosity " + std::to_string(eps) + " is below a touching simple cubic lattice (0.476)");
            Vec3 cell;
            lattice(sh, s, pts, cell, V / (1 - eps));
            const double actual = 1 - V / (cell[0] * cell[1] * cell[2]);
            std::printf("grains '%s': lattice %.4g x %.4g x %.4g m, porosity %.4f (asked %.4f)\n", name.c_str(), cell[0], cell[1], cell[2], actual, eps);
          } else {
            double vol = 1;
            for (int a = 0; a < 3; ++a) vol *= sh.hi[a] - sh.lo[a];
            if (sh.type == "sphere") vol = 4.0 / 3.0 * kPi * sh.r * sh.r * sh.r;
            if (sh.type == "cylinder") vol = kPi * sh.r * sh.r * (sh.p2 - sh.p1).norm();
            std::int64_t N = number;
            if (N == 0) {
              if (!has_eps) throw Error(Status::SPHDEM_ERR_INPUT, loc + ": fill random needs 'porosity' or 'number'");
              N = static_cast<std::int64_t>(std::llround((1 - p.real(base + "/porosity")) * vol / V));
            }
            std::mt19937_64 rng(static_cast<std::uint64_t>(p.integer(base + "/seed")));
            std::uniform_real_distribution<double> U(0.0, 1.0);
            // rejection sampling against all grains placed so far (cell grid of size d)
            std::vector<Vec3> all = pts;
            const Vec3 span = sh.hi - sh.lo;
            const int nc[3] = {std::max(1, (int)(span[0] / d)), std::max(1, (int)(span[1] / d)), std::max(1, (int)(span[2] / d))};
            std::vector<std::vector<int>> cells(static_cast<std::size_t>(nc[0]) * nc[1] * nc[2]);
            auto cell_of = [&](const Vec3& x, int c[3]) {
              for (int a = 0; a < 3; ++a) c[a] = std::min(nc[a] - 1, std::max(0, (int)((x[a] - sh.lo[a]) / span[a] * nc[a])));
            };
            std::vector<Vec3> mine;
            long long tries = 0;
            const long long max_tries = 2000 * std::max<std::int64_t>(N, 1) + 100000;
            while (static_cast<std::int64_t>(mine.size()) < N) {
              if (++tries > max_tries)
                throw Error(Status::SPHDEM_ERR_INPUT, loc + ": could place only " + std::to_string(mine.size()) + " of " + std::to_string(N) +
                                                          " grains without overlap (porosity too low for random placement?)");
              Vec3 x = sh.lo + Vec3(U(rng) * span[0], U(rng) * span[1], U(rng) * span[2]);
              if (!sh.inside(x)) continue;
              bool ok = true;
              int c[3];
              cell_of(x, c);
              for (int k = c[2] - 1; k <= c[2] + 1 && ok; ++k)
                for (int j = c[1] - 1; j <= c[1] + 1 && ok; ++j)
                  for (int i = c[0] - 1; i <= c[0] + 1 && ok; ++i) {
                    if (i < 0 || j < 0 || k < 0 || i >= nc[0] || j >= nc[1] || k >= nc[2]) continue;
                    for (int q : cells[(static_cast<std::size_t>(k) * nc[1] + j) * nc[0] + i])
                      if ((mine[q] - x).norm() < d) { ok = false; break; }
                  }
              if (!ok) continue;
              for (const Vec3& y : pts)
                if ((y - x).norm() < d) { ok = false; break; }
              if (!ok) continue;
              cells[(static_cast<std::size_t>(c[2]) * nc[1] + c[1]) * nc[0] + c[0]].push_back(static_cast<int>(mine.size()));
              mine.push_back(x);
            }
            pts.insert(pts.end(), mine.begin(), mine.end());
          }
        }
        if (pts.size() == before) throw Error(Status::SPHDEM_ERR_INPUT, loc + ": the region holds no grain");
        vels.resize(pts.size(), u);
      }
      // perturbation expressions
      std::vector<std::string> vars = {"x", "y", "z", "d", "r"};
      std::vector<double> vals = {0, 0, 0, d, 0.5 * d};
      for (const auto& n : p.names_under(SD + "/grains/variables")) {
        vars.push_back(n);
        vals.push_back(p.real(SD + "/grains/variables/" + n));
      }
      std::vector<Expression> ex;
      std::vector<int> axis;
      for (int a = 0; a < 3; ++a) {
        const std::string key = SD + "/grains/perturbation/" + std::string(1, "xyz"[a]);
        if (!p.has(key)) continue;
        ex.emplace_back(p.word(key), vars, p.get(key).origin);
        axis.push_back(a);
      }
      for (Vec3& x : pts) {
        vals[0] = x[0];
        vals[1] = x[1];
        vals[2] = x[2];
        Vec3 y = x;
        for (std::size_t k = 0; k < ex.size(); ++k) {
          y[axis[k]] = ex[k].eval(vals.data());
          if (!std::isfinite(y[axis[k]]))
            throw Error(Status::SPHDEM_ERR_INPUT, p.get(SD + "/grains/perturbation/" + std::string(1, "xyz"[axis[k]])).origin +
                                                      ": the perturbation is not finite at a grain");
        }
        x = y;
      }
      for (std::size_t i = 0; i < pts.size(); ++i) {
        gr.x.insert(gr.x.end(), {pts[i][0], pts[i][1], pts[i][2]});
        gr.v.insert(gr.v.end(), {vels[i][0], vels[i][1], vels[i][2]});
        gr.d.push_back(d);
        gr.rp.push_back(rp);
      }
      // a grain larger than the fluid resolution allows (the coupling is unresolved)
      if (spacing > 0) {
        const double h = p.real("system/sphSchemes/hFactor") * spacing;
        const double minres = p.real("constant/physicsProperties/coupling/minResolution");
        if (h / d < minres) {
          const std::string key = p.has(SD + "/grains/diameter") ? SD + "/grains/diameter" : "constant/grainProperties/diameter";
          throw Error(Status::SPHDEM_ERR_INPUT, p.get(key).origin + ": keyword 'diameter': grains of " + std::to_string(d) +
                                                    " m are larger than the fluid resolution allows: h/d = " + std::to_string(h / d) +
                                                    " < minResolution " + std::to_string(minres) + " (h = hFactor x fluid spacing)");
        }
      }
    }
    if (fl.n() + wl.n() + gr.n() == 0) throw Error(Status::SPHDEM_ERR_INPUT, "system/seedDict: no particles (no fluid, walls or grains regions)");
    // inside the domain
    auto check_in = [&](const std::vector<double>& x, const char* what) {
      for (std::size_t i = 0; i < x.size() / 3; ++i)
        for (int a = 0; a < 3; ++a)
          if (x[3 * i + a] < dlo[a] || x[3 * i + a] > dhi[a])
            throw Error(Status::SPHDEM_ERR_INPUT, std::string("system/seedDict: a ") + what + " at (" + std::to_string(x[3 * i]) + " " +
                                                      std::to_string(x[3 * i + 1]) + " " + std::to_string(x[3 * i + 2]) +
                                                      ") lies outside the domain box of constant/domain");
    };
    check_in(fl.x, "fluid particle");
    check_in(wl.x, "wall particle");
    check_in(gr.x, "grain");

    // ---- fluid density consistent with the porosity the solver will compute ----------------
    // rho = eps_a rho_f(z) with eps_a = 1 - sum_j V_j W(r_aj, h_c), the solver's own field: a
    // density taken from the regions' nominal porosity would disagree with the kernel-smoothed
    // porosity near every block edge and start the run with large pressure waves.
    if (fl.n() && gr.n()) {
      Solver probe;
      probe.params() = p;
      probe.add_fluid(fl.n(), fl.x.data(), fl.v.data(), fl.m.data(), fl.rho.data());
      if (wl.n()) probe.add_walls(wl.n(), wl.x.data(), wl.m.data(), wl.v.data());
      probe.add_grains(gr.n(), gr.x.data(), gr.v.data(), gr.d.data(), gr.rp.data());
      probe.set_time(p.real("system/controlDict/startTime"));
      probe.initialize();
      if (probe.effects().coupling) {
        std::vector<double> eps(fl.n());
        probe.field_copy(Phase::Fluid, "porosity", eps.data());
        for (std::size_t i = 0; i < fl.n(); ++i) {
          const double scale = eps[i] / fl_eps[i];  // from the region's nominal porosity to the field's
          fl.rho[i] *= scale;
          fl.m[i] *= scale;
        }
        std::printf("fluid density set from the porosity field (eps from %.4f to %.4f)\n",
                    *std::min_element(eps.begin(), eps.end()), *std::max_element(eps.begin(), eps.end()));
      }
    }

    // ---- write <startTime>/particles.h5 atomically ----------------------------------------
    Solver s;
    s.params() = p;
    if (fl.n()) s.add_fluid(fl.n(), fl.x.data(), fl.v.data(), fl.m.data(), fl.rho.data());
    if (wl.n()) s.add_walls(wl.n(), wl.x.data(), wl.m.data(), wl.v.data());
    if (gr.n()) s.add_grains(gr.n(), gr.x.data(), gr.v.data(), gr.d.data(), gr.rp.data());
    const double t0 = p.real("system/controlDict/startTime");
    s.set_time(t0);
    const std::string name = time_name(t0, static_cast<int>(p.integer("system/controlDict/timePrecision")), p.word("system/controlDict/timeFormat"));
    const std::string tmp = case_dir + "/.tmp." + name, dst = case_dir + "/" + name;
    fsutil::remove_tree(tmp);
    if (::mkdir(tmp.c_str(), 0755) != 0) throw Error(Status::SPHDEM_ERR_IO, tmp + ": cannot create the directory");
    try {
      s.write(tmp + "/particles.h5");
    } catch (...) {
      fsutil::remove_tree(tmp);
      throw;
    }
    std::string err;
    if (!fsutil::replace_dir(tmp, dst, case_dir + "/.old." + name, err)) {
      fsutil::remove_tree(tmp);
      throw Error(Status::SPHDEM_ERR_IO, err);
    }
    std::printf("sphdemSeed: wrote %s/particles.h5: %zu fluid, %zu wall particles, %zu grains\n", name.c_str(), fl.n(), wl.n(), gr.n());
    if (fl.n()) {
      double hmin = 1e300;
      for (std::size_t i = 0; i < fl.n(); ++i) hmin = std::min(hmin, p.real("system/sphSchemes/hFactor") * std::cbrt(fl.m[i] / fl.rho[i]));
      std::printf("            fluid spacing %g m, h = %g m", spacing, hmin);
      if (gr.n()) std::printf(", h/d = %.3g", hmin / gr.d[0]);
      std::printf("\n");
    }
  } catch (const Error& e) {
    std::fprintf(stderr, "\n--> sphdemSeed: %s\n", e.what());
    return 1;
  }
  return 0;
}
