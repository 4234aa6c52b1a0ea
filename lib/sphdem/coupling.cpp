// sphdem — SPH-DEM coupling (physics.md §3).
#include "coupling.hpp"

#include <algorithm>
#include <cmath>
#include <type_traits>

#include "filter.hpp"
#include "parallel.hpp"
#include "solver.hpp"

namespace sphdem {

namespace {
template <class K>
void porosity_loop(Solver& S, int nt) {
  FluidSet& fl = S.fluid_mut();
  const auto& g = S.gpk_;
  const Model& m = S.model();
  const std::int64_t n = static_cast<std::int64_t>(fl.size());
  const bool hc_const = m.hc_constant;
  const double hc0 = m.hc, emin = m.eps_min;
  const double *__restrict X = g.x.data(), *__restrict Y = g.y.data(), *__restrict Z = g.z.data(), *__restrict VV = g.V.data();
#pragma omp parallel num_threads(nt)
  {
    NeighbourScratch& nb = S.scratch(omp_thread());
#pragma omp for schedule(dynamic, 64)
    for (std::int64_t a = 0; a < n; ++a) {
      const Vec3 xa = fl.x[a];
      const double hc = hc_const ? hc0 : fl.h[a], ihc = 1.0 / hc;
      const double cut2 = 4.0 * hc * hc;
      int cnt = 0;
      g.grid.for_ranges(xa, [&](std::int32_t b, std::int32_t e) {
        nb.ensure(cnt + (e - b));
        cnt = filter_range_const(X, Y, Z, b, e, xa[0], xa[1], xa[2], cut2, nb.idx.data(), cnt);
      });
      const std::int32_t* __restrict idx = nb.idx.data();
      double sum = 0, gx = 0, gy = 0, gz = 0;
#pragma omp simd reduction(+ : sum, gx, gy, gz)
      for (int q = 0; q < cnt; ++q) {
        const std::int32_t s = idx[q];
        const double dx = xa[0] - X[s], dy = xa[1] - Y[s], dz = xa[2] - Z[s];
        const double r = std::sqrt(dx * dx + dy * dy + dz * dz);
        sum += VV[s] * K::W_ih(r, ihc);
        const double f = VV[s] * K::F_ih(r, ihc);  // grad eps = -sum_j V_j F (x_a - x_j)
        gx -= f * dx;
        gy -= f * dy;
        gz -= f * dz;
      }
      // at the clamp the porosity no longer follows the grains: no gradient force either
      fl.grad_eps[a] = 1.0 - sum > emin ? Vec3(gx, gy, gz) : Vec3::Zero().eval();
      fl.eps[a] = std::max(emin, 1.0 - sum);
    }
  }
}
}  // namespace

void fluid_porosity(Solver& s) {
  const int nt = resolve_threads(s.model().threads);
  if (s.model().kernel == KernelType::WendlandC2) porosity_loop<WendlandC2>(s, nt);
  else porosity_loop<CubicSpline>(s, nt);
}

namespace {
// Drag closures. Return the force for superficial slip us = eps (u_f - v), and the drag
// coefficient K = |f|/|us| (its u_s -> 0 limit when us = 0) for the relaxation time m/(eps K).
inline double cd_schiller_naumann_times_u(double u, double d, double rho_f, double mu) {
  // C_d |u| with C_d = 24/Re (1 + 0.15 Re^0.687) below Re = 1000, 0.44 above (finite as u -> 0)
  const double Re = rho_f * d * u / mu;
  return Re < 1000.0 ? 24.0 * mu / (rho_f * d) * (1.0 + 0.15 * std::pow(Re, 0.687)) : 0.44 * u;
}
inline Vec3 drag_force(DragModel dm, const Vec3& us, double eps, double d, double rho_f, double mu, double& K) {
  const double u = us.norm();
  switch (dm) {
    case DragModel::Stokes:
      K = 3.0 * kPi * mu * d;
      break;
    case DragModel::DiFelice: {
      // Di Felice (1994): Cd = (0.63 + 4.8/sqrt(Re))^2, chi = 3.7 - 0.65 exp(-(1.5 - log10 Re)^2/2),
      // f = 1/2 rho_f Cd (pi d^2/4) |us| us eps^-chi. Written so that Re -> 0 stays finite:
      // Cd |us| = (0.63 sqrt|us| + 4.8 sqrt(mu/(rho_f d)))^2.
      const double Re = rho_f * d * u / mu;
      const double lg = std::log10(std::max(Re, 1e-300));
      const double chi = 3.7 - 0.65 * std::exp(-0.5 * (1.5 - lg) * (1.5 - lg));
      const double t = 0.63 * std::sqrt(u) + 4.8 * std::sqrt(mu / (rho_f * d));
      K = 0.5 * rho_f * t * t * (kPi * d * d / 4.0) * std::pow(eps, -chi);
      break;
    }
    case DragModel::SchillerNaumann:
      // a single sphere: f = 1/2 rho_f C_d (pi d^2/4) |us| us
      K = 0.5 * rho_f * cd_schiller_naumann_times_u(u, d, rho_f, mu) * (kPi * d * d / 4.0);
      break;
    case DragModel::ErgunWenYu: {
      // Gidaspow (1994): the momentum exchange coefficient beta (force per unit volume per unit
      // interstitial slip) from Ergun (1952) below eps = 0.8 and Wen & Yu (1966) above; the force on
      // one grain is beta V/(1 - eps) (u_f - v) = beta V/((1 - eps) eps) us.
      const double phi = 1.0 - eps, V = kPi * d * d * d / 6.0;
      if (eps < 0.8) {
        const double beta = 150.0 * phi * phi * mu / (eps * d * d) + 1.75 * phi * rho_f * (u / eps) / d;
        K = beta * V / (phi * eps);
      } else {
        // beta/phi = 3/4 C_d eps rho_f |u_f - v| eps^-2.65 / d, Re = rho_f d |us| / mu
        K = 0.75 * cd_schiller_naumann_times_u(u, d, rho_f, mu) / eps * rho_f * V * std::pow(eps, -2.65) / d;
      }
      break;
    }
    case DragModel::Beetstra: {
      // Beetstra, van der Hoef & Kuipers (2007): f = 3 pi mu d us F(phi, Re), Re = rho_f d |us| / mu,
      // F = 10 phi/eps^2 + eps^2 (1 + 1.5 sqrt(phi))
      //     + 0.413 Re/(24 eps^2) (1/eps + 3 eps phi + 8.4 Re^-0.343) / (1 + 10^(3 phi) Re^(-(1 + 4 phi)/2))
      const double phi = 1.0 - eps;
      const double Re = std::max(rho_f * d * u / mu, 1e-30);
      const double F = 10.0 * phi / (eps * eps) + eps * eps * (1.0 + 1.5 * std::sqrt(phi)) +
                       0.413 * Re / (24.0 * eps * eps) * (1.0 / eps + 3.0 * eps * phi + 8.4 * std::pow(Re, -0.343)) /
                           (1.0 + std::pow(10.0, 3.0 * phi) * std::pow(Re, -0.5 * (1.0 + 4.0 * phi)));
      K = 3.0 * kPi * mu * d * F;
      break;
    }
  }
  return K * us;
}

// Saffman (1965) shear lift with the correction of Mei (1992): for the interstitial slip
// ur = u_f - v and the fluid vorticity w, f = 1.615 d^2 sqrt(rho_f mu / |w|) (ur x w) C(Re_p, b),
// Re_p = rho_f d |ur|/mu, Re_s = rho_f d^2 |w|/mu, b = Re_s/(2 Re_p);
// C = (1 - 0.3314 sqrt b) exp(-Re_p/10) + 0.3314 sqrt b (Re_p <= 40), 0.0524 sqrt(b Re_p) above.
inline Vec3 lift_force(const Vec3& ur, const Vec3& w, double d, double rho_f, double mu, bool mei) {
  const double wn = w.norm();
  if (!(wn > 0)) return Vec3::Zero();
  Vec3 f = 1.615 * d * d * std::sqrt(rho_f * mu / wn) * ur.cross(w);
  if (mei) {
    const double Rep = std::max(rho_f * d * ur.norm() / mu, 1e-300), Res = rho_f * d * d * wn / mu;
    const double sb = std::sqrt(0.5 * Res / Rep);
    const double C = Rep <= 40.0 ? std::exp(-0.1 * Rep) - 0.3314 * sb * std::expm1(-0.1 * Rep)
                                 : 0.0524 * std::sqrt(0.5 * Res);
    f *= C;
  }
  return f;
}

template <class K, bool Lift>
void interp_loop(Solver& S, int nt) {
  GrainSet& gr = S.grains_mut();
  const auto& p = S.fp_;
  const Model& m = S.model();
  const Effects& eff = S.effects();
  const std::int64_t n = static_cast<std::int64_t>(gr.size());
  const bool hc_const = m.hc_constant;
  const double hc0 = m.hc, ihc0 = hc_const ? 1.0 / m.hc : 0.0;
  const double half = S.grain_half();
  const bool moving = S.time() >= m.release_time;
  const double *__restrict X = p.x.data(), *__restrict Y = p.y.data(), *__restrict Z = p.z.data();
  const double *__restrict VX = p.vx.data(), *__restrict VY = p.vy.data(), *__restrict VZ = p.vz.data();
  const double *__restrict M = p.m.data(), *__restrict IRHO = p.irho.data(), *__restrict IH = p.ih.data();
  const double *__restrict EPS = p.eps.data(), *__restrict FC = p.fcut.data(), *__restrict PP = p.P.data();
  const double *__restrict AX = p.apx.data(), *__restrict AY = p.apy.data(), *__restrict AZ = p.apz.data();
#pragma omp parallel num_threads(nt)
  {
    NeighbourScratch& nb = S.scratch(omp_thread());
#pragma omp for schedule(dynamic, 16)
    for (std::int64_t j = 0; j < n; ++j) {
      const Vec3 xj = gr.x[j];
      const double xj0 = xj[0], xj1 = xj[1], xj2 = xj[2];
      int cnt = 0;
      // candidates within 2 max(h_b, h_c) (plus the pack's skin): from each h_b, the constant part is 4 h_c^2
      const double c4 = hc_const ? 4.0 * hc0 * hc0 : 0.0;
      p.grid.for_ranges(xj, [&](std::int32_t b, std::int32_t e) {
        nb.ensure(cnt + (e - b));
        cnt = filter_range<false, false, false, NoRecord, true>(X, Y, Z, p.h.data(), b, e, xj[0], xj[1], xj[2], c4,
                                                                 nb.idx.data(), cnt, NoRecord{}, p.skin);
      });
      const std::int32_t* __restrict idx = nb.idx.data();
      double sV = 0, sS = 0, se = 0, sux = 0, suy = 0, suz = 0, sfx = 0, sfy = 0, sfz = 0;
      double spx = 0, spy = 0, spz = 0;
      // lift: curl u = sum_b V_b F (x_j - x_b) x (u_b - u_f), from sum V_b F r x u_b and sum V_b F r
      double cx = 0, cy = 0, cz = 0, gx = 0, gy = 0, gz = 0;
      // three loops, each with few enough sums for the compiler to vectorise it (one loop with all
      // eighteen sums stayed scalar: 4.4 us per grain in the Rayleigh-Taylor case)
#pragma omp simd reduction(+ : sV, se, sux, suy, suz, sfx, sfy, sfz)
      for (int q = 0; q < cnt; ++q) {
        const std::int32_t k = idx[q];
        const double dx = xj0 - X[k], dy = xj1 - Y[k], dz = xj2 - Z[k];
        const double r = std::sqrt(dx * dx + dy * dy + dz * dz);
        const double W = FC[k] > 0.0 ? K::W_ih(r, IH[k]) : 0.0;  // walls are not fluid
        const double VW = M[k] * IRHO[k] * W;
        sV += VW;
        sux += VW * VX[k];
        suy += VW * VY[k];
        suz += VW * VZ[k];
        se += VW * EPS[k];
        const double mW = M[k] / EPS[k] * W;  // (m_b/rho_b) (rho_f a_b) W, rho_b = eps_b rho_f
        sfx += mW * AX[k];
        sfy += mW * AY[k];
        sfz += mW * AZ[k];
      }
      // the coupling length constant or each particle's own: two loops (a per-pair choice between
      // them kept the loop scalar)
      auto pressure_sums = [&](auto constant_hc) {
        constexpr bool HC = decltype(constant_hc)::value;
#pragma omp simd reduction(+ : sS, spx, spy, spz)
        for (int q = 0; q < cnt; ++q) {
          const std::int32_t k = idx[q];
          const double dx = xj0 - X[k], dy = xj1 - Y[k], dz = xj2 - Z[k];
          const double r = std::sqrt(dx * dx + dy * dy + dz * dz);
          const double Vb = M[k] * IRHO[k];
          const double ihc = HC ? ihc0 : IH[k];
          sS += FC[k] > 0.0 ? Vb * K::W_ih(r, ihc) : 0.0;
          // the exact reaction of the fluid's P grad(eps)/rho term: V_j sum_b m_b P_b/rho_b F_bj (x_b - x_j)
          // walls included: their (Adami) pressure continues the field, so a grain near a wall feels
          // no truncated kernel; the wall takes its share of the reaction
          const double fp = Vb * PP[k] * K::F_ih(r, ihc);
          spx -= fp * dx;
          spy -= fp * dy;
          spz -= fp * dz;
        }
      };
      if (hc_const) pressure_sums(std::true_type{});
      else pressure_sums(std::false_type{});
      if constexpr (Lift) {
#pragma omp simd reduction(+ : cx, cy, cz, gx, gy, gz)
        for (int q = 0; q < cnt; ++q) {
          const std::int32_t k = idx[q];
          const double dx = xj0 - X[k], dy = xj1 - Y[k], dz = xj2 - Z[k];
          const double r = std::sqrt(dx * dx + dy * dy + dz * dz);
          const double fv = FC[k] > 0.0 ? M[k] * IRHO[k] * K::F_ih(r, IH[k]) : 0.0;
          cx += fv * (dy * VZ[k] - dz * VY[k]);
          cy += fv * (dz * VX[k] - dx * VZ[k]);
          cz += fv * (dx * VY[k] - dy * VX[k]);
          gx += fv * dx;
          gy += fv * dy;
          gz += fv * dz;
        }
      }
      const double Vj = kPi * gr.d[j] * gr.d[j] * gr.d[j] / 6.0;
      gr.f_press[j] = Vj * Vec3(spx, spy, spz);  // -V grad P, pairwise with the fluid
      gr.shepard[j] = sV;
      if (sV < m.shepard_min || sS <= 0.0) {
        // out of the fluid: no drag or viscous force, nothing for the reaction to distribute; the
        // pressure force stays (pairwise with the fluid, it vanishes with the fluid around)
        gr.f_fluid[j] = gr.f_press[j];
        gr.f_drag[j].setZero();
        gr.S[j] = 0.0;
        gr.eps[j] = 1.0;
        gr.uf[j].setZero();
        if (!gr.t_drag.empty()) gr.t_drag[j] = 1e300;
        if (!gr.f_am.empty()) gr.f_am[j].setZero();
        if (!gr.f_lift.empty()) gr.f_lift[j].setZero();
        continue;
      }
      const double eps = se / sV;
      const Vec3 uf = Vec3(sux, suy, suz) / sV;
      // resolved V (div tau - grad P) from the fluid's own acceleration (exact buoyancy in a fluid at
      // rest); the reaction returns f_press pairwise and the rest through the kernel weights
      Vec3 f = Vj * Vec3(sfx, sfy, sfz) / sV;
      gr.eps[j] = eps;
      gr.uf[j] = uf;
      gr.S[j] = sS;
      if (eff.drag) {
        const Vec3 vj = moving ? Vec3(gr.v[j] + half * gr.a[j]) : Vec3::Zero();
        const Vec3 us = eps * (uf - vj);
        double Kd = 0;
        Vec3 fd = drag_force(m.drag, us, eps, gr.d[j], m.rho0, m.mu, Kd);
        if (m.drag_implicit && moving && half > 0) {
          // The second half-kick v' = v + dt/2 [A + (eps K/m)(u_f - v')] solved for v' (A: every other
          // acceleration); the first half-kick of the next step is explicit with that drag, which makes
          // the drag term Crank-Nicolson over a step, stable for any dt. The drag applied here, and
          // returned to the fluid by the reaction, is exactly the one the grain receives.
          const double mj = gr.m[j], c = half * eps * Kd / mj;
          Vec3 A = (f + (eff.contacts ? gr.f_contact[j] : Vec3::Zero().eval())) / mj + m.g;
          if (!gr.f_ext.empty()) A += gr.f_ext[j] / mj;
          const Vec3 vnew = (gr.v[j] + half * (A + (eps * Kd / mj) * uf)) / (1.0 + c);
          fd = eps * Kd * (uf - vnew);
        }
        gr.f_drag[j] = fd;
        f += fd;
        const double meff = gr.m[j] + (eff.addedMass ? m.c_added * m.rho0 * Vj : 0.0);
        gr.t_drag[j] = Kd > 0 ? meff / (eps * Kd) : 1e300;
      }
      if constexpr (Lift) {
        const Vec3 vj = moving ? Vec3(gr.v[j] + half * gr.a[j]) : Vec3::Zero();
        const Vec3 w = Vec3(cx, cy, cz) - Vec3(gx, gy, gz).cross(uf);
        const Vec3 fl = lift_force(uf - vj, w, gr.d[j], m.rho0, m.mu, m.lift_mei);
        gr.f_lift[j] = fl;
        f += fl;
      }
      if (eff.addedMass) {
        // (m + m_a) dv/dt = F + m g + m_a a_f, a_f = <a_pv> + g the fluid's acceleration at the grain:
        // the added-mass force m_a (a_f - dv/dt) is solved with the other forces of this evaluation
        const double ma = m.c_added * m.rho0 * Vj;
        const Vec3 af = Vec3(sfx, sfy, sfz) / (sV * m.rho0) + m.g;
        Vec3 aj = Vec3::Zero();
        if (moving) {
          Vec3 F = f + gr.f_contact[j];
          if (!gr.f_ext.empty()) F += gr.f_ext[j];
          aj = (F + gr.m[j] * m.g + ma * af) / (gr.m[j] + ma);
        }
        gr.af[j] = af;
        gr.f_am[j] = ma * (af - aj);
        f += gr.f_am[j];
      }
      gr.f_fluid[j] = f;
    }
  }
}

template <class K>
void reaction_loop(Solver& S, int nt) {
  FluidSet& fl = S.fluid_mut();
  const auto& g = S.gpk_;
  const Model& m = S.model();
  const std::int64_t n = static_cast<std::int64_t>(fl.size());
  const bool hc_const = m.hc_constant;
  const double hc0 = m.hc;
  const auto& p = S.fp_;
  const double *__restrict X = g.x.data(), *__restrict Y = g.y.data(), *__restrict Z = g.z.data();
  const double *__restrict FX = g.fsx.data(), *__restrict FY = g.fsy.data(), *__restrict FZ = g.fsz.data();
#pragma omp parallel num_threads(nt)
  {
    NeighbourScratch& nb = S.scratch(omp_thread());
#pragma omp for schedule(dynamic, 64)
    for (std::int64_t a = 0; a < n; ++a) {
      const Vec3 xa = fl.x[a];
      const double hc = hc_const ? hc0 : fl.h[a], ihc = 1.0 / hc;
      const double cut2 = 4.0 * hc * hc;
      int cnt = 0;
      g.grid.for_ranges(xa, [&](std::int32_t b, std::int32_t e) {
        nb.ensure(cnt + (e - b));
        cnt = filter_range_const(X, Y, Z, b, e, xa[0], xa[1], xa[2], cut2, nb.idx.data(), cnt);
      });
      const std::int32_t* __restrict idx = nb.idx.data();
      double fx = 0, fy = 0, fz = 0;
#pragma omp simd reduction(+ : fx, fy, fz)
      for (int q = 0; q < cnt; ++q) {
        const std::int32_t s = idx[q];
        const double dx = xa[0] - X[s], dy = xa[1] - Y[s], dz = xa[2] - Z[s];
        const double W = K::W_ih(std::sqrt(dx * dx + dy * dy + dz * dz), ihc);
        fx += W * FX[s];
        fy += W * FY[s];
        fz += W * FZ[s];
      }
      const std::int32_t ka = p.owned_slot[a];
      fl.f_cpl[a] = -(p.m[ka] * p.irho[ka]) * Vec3(fx, fy, fz);
    }
  }
}
}  // namespace

void Solver::stage_coupling() {
  const int nt = resolve_threads(mdl_.threads);
  {
    FluidPacked& p = fp_;
    const std::int64_t nc = static_cast<std::int64_t>(p.src.size());
    p.apx.resize(nc);
    p.apy.resize(nc);
    p.apz.resize(nc);
#pragma omp parallel for schedule(static) num_threads(nt)
    for (std::int64_t s = 0; s < nc; ++s) {
      const std::int32_t i = p.src[s];
      const Vec3 a = i >= 0 ? fl_.a_pv[i] : Vec3::Zero().eval();
      p.apx[s] = a[0];
      p.apy[s] = a[1];
      p.apz[s] = a[2];
    }
  }
  const bool wl = mdl_.kernel == KernelType::WendlandC2;
  if (eff_.lift) {
    if (wl) interp_loop<WendlandC2, true>(*this, nt);
    else interp_loop<CubicSpline, true>(*this, nt);
  } else {
    if (wl) interp_loop<WendlandC2, false>(*this, nt);
    else interp_loop<CubicSpline, false>(*this, nt);
  }
}

void Solver::stage_reaction() {
  const int nt = resolve_threads(mdl_.threads);
  GrainPacked& g = gpk_;
  const std::size_t nc = g.src.size();
  g.fsx.resize(nc);
  g.fsy.resize(nc);
  g.fsz.resize(nc);
  for (std::size_t s = 0; s < nc; ++s) {
    const std::int32_t j = g.src[s];
    // the pressure part is returned pairwise by the fluid's P grad(eps)/rho term; the rest here
    const double iS = gr_.S[j] > 0 ? 1.0 / gr_.S[j] : 0.0;
    const Vec3 fr = gr_.f_fluid[j] - gr_.f_press[j];
    g.fsx[s] = fr[0] * iS;
    g.fsy[s] = fr[1] * iS;
    g.fsz[s] = fr[2] * iS;
  }
  if (mdl_.kernel == KernelType::WendlandC2) reaction_loop<WendlandC2>(*this, nt);
  else reaction_loop<CubicSpline>(*this, nt);
}

void Solver::stage_body_forces() {
  const int nt = resolve_threads(mdl_.threads);
  const Vec3 g = mdl_.g;
  if (eff_.fluid) {
    const std::int64_t n = static_cast<std::int64_t>(fl_.size());
    const bool cpl = !fl_.f_cpl.empty(), ext = !fl_.f_ext.empty(), geps = !fl_.grad_eps.empty();
    const bool damp = eff_.damping && t_ < mdl_.damp_end;
    const double idamp = damp ? 1.0 / mdl_.damp_tau : 0.0;
#pragma omp parallel for schedule(static) num_threads(nt)
    for (std::int64_t i = 0; i < n; ++i) {
      Vec3 a = fl_.a[i] + g;
      if (cpl) a += fl_.f_cpl[i] / fl_.m[i];
      if (geps) a += (fluid_pressure(i) / fl_.rho[i]) * fl_.grad_eps[i];  // model A: with the eps P term, -eps grad P
      if (ext) a += fl_.f_ext[i] / fl_.m[i];
      if (damp) {
        const std::int32_t k = fp_.owned_slot[i];
        a -= idamp * Vec3(fp_.vx[k], fp_.vy[k], fp_.vz[k]);
      }
      fl_.a[i] = a;
    }
  }
  if (eff_.grains) {
    const std::int64_t n = static_cast<std::int64_t>(gr_.size());
    const bool ext = !gr_.f_ext.empty(), fluid = eff_.coupling, contacts = eff_.contacts, rot = eff_.rotation();
    if (fused_.half > 0 && !mdl_.rigid) {
      // with the step's second half-kick of the grains and the guard's test of their state (x, v,
      // a finite; inside the domain on the axes that are not periodic): one pass over them
      const double h = fused_.half;
      const bool per[3] = {box_.periodic[0], box_.periodic[1], box_.periodic[2]};
      const Vec3 blo = box_.lo, bhi = box_.hi;
      std::int64_t bad = n, out = n;
#pragma omp parallel for schedule(static) num_threads(threads_for(n, nt)) reduction(min : bad, out)
      for (std::int64_t j = 0; j < n; ++j) {
        Vec3 f = fluid ? gr_.f_fluid[j] : Vec3::Zero().eval();
        if (contacts) f += gr_.f_contact[j];
        if (ext) f += gr_.f_ext[j];
        const Vec3 a = f / gr_.m[j] + g;
        gr_.a[j] = a;
        Vec3 v = gr_.v[j];
        for (int c = 0; c < 3; ++c) v[c] += h * a[c];
        gr_.v[j] = v;
        if (rot) {
          const Vec3 al = gr_.torque[j] / sphere_inertia(gr_.m[j], gr_.d[j]);
          gr_.alpha[j] = al;
          Vec3 w = gr_.w[j];
          for (int c = 0; c < 3; ++c) w[c] += h * al[c];
          gr_.w[j] = w;
        }
        const Vec3& x = gr_.x[j];
        if (!(x.allFinite() && v.allFinite() && a.allFinite())) bad = std::min(bad, j);
        for (int ax = 0; ax < 3; ++ax)
          if (!per[ax] && (x[ax] < blo[ax] || x[ax] > bhi[ax])) out = std::min(out, j);
      }
      fused_.checked = true;
      fused_.bad = bad;
      fused_.out = out;
      return;
    }
#pragma omp parallel for schedule(static) num_threads(threads_for(n, nt))
    for (std::int64_t j = 0; j < n; ++j) {
      Vec3 f = fluid ? gr_.f_fluid[j] : Vec3::Zero().eval();  // (no fluid force without coupling)
      if (contacts) f += gr_.f_contact[j];
      if (ext) f += gr_.f_ext[j];
      gr_.a[j] = f / gr_.m[j] + g;
      if (rot) gr_.alpha[j] = gr_.torque[j] / sphere_inertia(gr_.m[j], gr_.d[j]);
    }
    if (mdl_.rigid && n > 0) {
      // rigid block: every grain moves with the mean acceleration (total force / total mass)
      Vec3 F = Vec3::Zero();
      double M = 0;
      for (std::int64_t j = 0; j < n; ++j) {
        F += gr_.m[j] * gr_.a[j];
        M += gr_.m[j];
      }
      const Vec3 am = F / M;
      for (std::int64_t j = 0; j < n; ++j) gr_.a[j] = am;
    }
  }
}

}  // namespace sphdem
