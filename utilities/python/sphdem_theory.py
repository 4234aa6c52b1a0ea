#!/usr/bin/python3
"""Closed-form and published references the sphdem validation compares with.

Every function takes SI values and returns SI values. The equations are those of the project's
physics reference (shared/physics.md, sections 3 to 5), from Robinson, Luding & Ramaioli,
"Fluid-particle flow simulations using two-way-coupled mesoscale SPH-DEM and validation",
Int. J. Multiphase Flow 59 (2014) 121-134.

Contents
    Stokes sedimentation            stokes_terminal_velocity, stokes_relaxation_time,
                                    stokes_velocity
    Di Felice drag                  di_felice_cd, di_felice_chi, di_felice_drag,
                                    di_felice_terminal_velocity, di_felice_velocity
    Constant-porosity block         archimedes_number, porous_block_reynolds, porous_block_velocity
    Rayleigh-Taylor (viscous)       rayleigh_taylor_dispersion, rayleigh_taylor_growth_rate,
                                    rayleigh_taylor_determinant, suspension_growth_rate, ...
    Hydrostatics                    hydrostatic_pressure
    Dam break                       martin_moyce_front (Martin & Moyce 1952, n^2 = 2)
    Packed and fluidised beds       ergun_pressure_gradient, richardson_zaki_exponent,
                                    richardson_zaki_velocity
"""

import math

import numpy as np

#: Standard gravity used by the validation cases (m/s^2).
G = 9.81


# ---- Stokes sedimentation (physics.md §4, SPS) --------------------------------------------------

def stokes_terminal_velocity(rho_p, rho_f, mu, d, g=G):
    """u_t = (rho_p - rho_f) g d^2 / (18 mu): Stokes terminal speed with buoyancy."""
    return (rho_p - rho_f) * g * d * d / (18.0 * mu)


def stokes_relaxation_time(rho_p, mu, d):
    """t_d = rho_p d^2 / (18 mu): the Stokes drag relaxation time (no added mass)."""
    return rho_p * d * d / (18.0 * mu)


def stokes_velocity(t, rho_p, rho_f, mu, d, g=G):
    """Vertical velocity (z up) of a grain released from rest at t = 0 under Stokes drag:
    v(t) = -u_t (1 - exp(-t/t_d)); zero for t < 0."""
    t = np.asarray(t, dtype=float)
    u_t = stokes_terminal_velocity(rho_p, rho_f, mu, d, g)
    t_d = stokes_relaxation_time(rho_p, mu, d)
    return np.where(t > 0, -u_t * -np.expm1(-np.maximum(t, 0.0) / t_d), 0.0)


# ---- Di Felice drag (physics.md §3) ------------------------------------------------------------

def di_felice_cd(re):
    """Drag coefficient C_d = (0.63 + 4.8/sqrt(Re))^2 (Dallavalle's form used by Di Felice)."""
    re = np.asarray(re, dtype=float)
    return (0.63 + 4.8 / np.sqrt(re)) ** 2


def di_felice_chi(re):
    """Di Felice's porosity exponent chi = 3.7 - 0.65 exp(-(1.5 - log10 Re)^2 / 2);
    chi -> 3.7 as Re -> 0."""
    re = np.asarray(re, dtype=float)
    with np.errstate(divide="ignore"):
        lg = np.log10(np.where(re > 0, re, 1e-300))
    return 3.7 - 0.65 * np.exp(-0.5 * (1.5 - lg) ** 2)


def di_felice_drag(u_s, eps, rho_f, mu, d):
    """Di Felice drag force on one grain for the superficial slip velocity u_s:
    f_d = 1/2 rho_f C_d (pi d^2/4) |u_s| u_s eps^-chi, Re = rho_f d |u_s| / mu.

    ``u_s`` is a scalar (one-dimensional motion) or an array of vectors (last axis = 3).
    Written as C_d |u| = (0.63 sqrt|u| + 4.8 sqrt(nu/d))^2 so that it is regular at u_s = 0.
    """
    u = np.asarray(u_s, dtype=float)
    speed = np.abs(u) if u.ndim == 0 else np.linalg.norm(u, axis=-1, keepdims=True)
    nu = mu / rho_f
    re = speed * d / nu
    cd_speed = (0.63 * np.sqrt(speed) + 4.8 * math.sqrt(nu / d)) ** 2
    area = math.pi * d * d / 4.0
    return 0.5 * rho_f * area * cd_speed * u * np.asarray(eps, dtype=float) ** -di_felice_chi(re)


def archimedes_number(rho_p, rho_f, nu, d, g=G):
    """Ar = d^3 (rho_p/rho_f - 1) g / nu^2."""
    return d ** 3 * (rho_p / rho_f - 1.0) * g / nu ** 2


def _bisect(f, lo, hi, iterations=200):
    """Root of f in [lo, hi] by bisection; f(lo) and f(hi) must differ in sign."""
    flo = f(lo)
    fhi = f(hi)
    if flo == 0:
        return lo
    if fhi == 0:
        return hi
    if (flo > 0) == (fhi > 0):
        raise ValueError("root not bracketed")
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        fm = f(mid)
        if fm == 0:
            return mid
        if (fm > 0) == (flo > 0):
            lo, flo = mid, fm
        else:
            hi = mid
        if hi - lo <= 1e-15 * abs(hi):
            break
    return 0.5 * (lo + hi)


def porous_block_reynolds(eps, ar):
    """Reynolds number Re of the constant-porosity block (physics.md §4, CPB), the root of
    C_d(Re) Re^2 = (4/3) Ar eps^(1 + chi(Re)); with eps = 1 the single-grain terminal Re."""
    def residual(log_re):
        re = math.exp(log_re)
        cd_re2 = (0.63 * re + 4.8 * math.sqrt(re)) ** 2  # C_d Re^2
        return cd_re2 - 4.0 / 3.0 * ar * eps ** (1.0 + float(di_felice_chi(re)))
    return math.exp(_bisect(residual, math.log(1e-14), math.log(1e9)))


def porous_block_velocity(eps, rho_p, rho_f, mu, d, g=G):
    """Terminal speed (positive) of a rigid block of grains at porosity eps falling through the
    fluid it displaces (physics.md §4, CPB): v = Re nu / d."""
    nu = mu / rho_f
    return porous_block_reynolds(eps, archimedes_number(rho_p, rho_f, nu, d, g)) * nu / d


def di_felice_terminal_velocity(rho_p, rho_f, mu, d, g=G):
    """Terminal speed (positive) of a single grain with Di Felice drag in clear fluid."""
    return porous_block_velocity(1.0, rho_p, rho_f, mu, d, g)


def di_felice_velocity(t, rho_p, rho_f, mu, d, g=G, eps=1.0, max_step=None):
    """Vertical velocity (z up) of a single grain released from rest at t = 0 in still fluid
    with Di Felice drag: RK4 integration of m dv/dt = -(m - rho_f V) g + f_d(-v)
    (u_s = eps (0 - v), no added mass). ``t`` may be an array; values for t <= 0 are 0.

    The step is at most ``max_step`` (default t_d/200); each output time is hit exactly.
    """
    times = np.atleast_1d(np.asarray(t, dtype=float))
    volume = math.pi * d ** 3 / 6.0
    mass = rho_p * volume
    weight = (mass - rho_f * volume) * g
    h_max = max_step or stokes_relaxation_time(rho_p, mu, d) / 200.0

    def accel(v):
        return (-weight + float(di_felice_drag(-eps * v, eps, rho_f, mu, d))) / mass

    order = np.argsort(times)
    out = np.zeros_like(times)
    t_now, v = 0.0, 0.0
    for i in order:
        target = times[i]
        if target > t_now:
            n = max(1, math.ceil((target - t_now) / h_max))
            h = (target - t_now) / n
            for _ in range(n):
                k1 = accel(v)
                k2 = accel(v + 0.5 * h * k1)
                k3 = accel(v + 0.5 * h * k2)
                k4 = accel(v + h * k3)
                v += h * (k1 + 2 * k2 + 2 * k3 + k4) / 6.0
            t_now = target
        out[i] = v if target > 0 else 0.0
    return out if np.ndim(t) else float(out[0])


# ---- Rayleigh-Taylor instability of two viscous fluids (physics.md §4, RTI) ------------------

def suspension_density(eps, rho_f, rho_p):
    """Density of a suspension at porosity eps: eps rho_f + (1 - eps) rho_p."""
    return eps * rho_f + (1.0 - eps) * rho_p


def krieger_dougherty_viscosity(mu_f, eps, phi_max=0.63, exponent=1.575):
    """Effective viscosity of a suspension (Krieger-Dougherty):
    mu = mu_f (1 - (1 - eps)/phi_max)^(-exponent); the paper's choice phi_max = 0.63,
    exponent = 1.575 (= 2.5 phi_max)."""
    phi = 1.0 - eps
    if phi >= phi_max:
        raise ValueError(f"solid fraction {phi} at or above the maximum packing {phi_max}")
    return mu_f * (1.0 - phi / phi_max) ** (-exponent)


def atwood_number(rho1, rho2):
    """A = (rho2 - rho1)/(rho2 + rho1), fluid 2 on top of fluid 1."""
    return (rho2 - rho1) / (rho2 + rho1)


def inviscid_growth_rate(k, g, rho1, rho2):
    """Inviscid Rayleigh-Taylor growth rate n = sqrt(A g k) (0 when stable)."""
    a = atwood_number(rho1, rho2)
    return math.sqrt(a * g * k) if a > 0 else 0.0


def rayleigh_taylor_dispersion(n, k, g, rho1, mu1, rho2, mu2):
    """Residual of Chandrasekhar's dispersion relation for two semi-infinite viscous fluids,
    fluid 1 below (z < 0) and fluid 2 above (Hydrodynamic and Hydromagnetic Stability,
    ch. X §94, no surface tension), with alpha_j = rho_j/(rho_1 + rho_2), nu_j = mu_j/rho_j,
    q_j = sqrt(k^2 + n/nu_j):

      -[(g k/n^2)(alpha_1 - alpha_2) + 1][(alpha_2 q_1 + alpha_1 q_2) - k] - 4 k alpha_1 alpha_2
      + (4 k^2/n)(alpha_1 nu_1 - alpha_2 nu_2)[(alpha_2 q_1 - alpha_1 q_2) + k(alpha_1 - alpha_2)]
      + (4 k^3/n^2)(alpha_1 nu_1 - alpha_2 nu_2)^2 (q_1 - k)(q_2 - k) = 0.

    The growth rate is the positive real root n (rayleigh_taylor_growth_rate).
    """
    a1 = rho1 / (rho1 + rho2)
    a2 = rho2 / (rho1 + rho2)
    nu1 = mu1 / rho1
    nu2 = mu2 / rho2
    q1 = math.sqrt(k * k + n / nu1)
    q2 = math.sqrt(k * k + n / nu2)
    dnu = a1 * nu1 - a2 * nu2
    return (-((g * k / n ** 2) * (a1 - a2) + 1.0) * ((a2 * q1 + a1 * q2) - k)
            - 4.0 * k * a1 * a2
            + (4.0 * k * k / n) * dnu * ((a2 * q1 - a1 * q2) + k * (a1 - a2))
            + (4.0 * k ** 3 / n ** 2) * dnu ** 2 * (q1 - k) * (q2 - k))


def rayleigh_taylor_determinant(n, k, g, rho1, mu1, rho2, mu2):
    """Independent form of the same eigenvalue problem, used to check the closed form:
    the determinant of the interface conditions for the normal modes
    w_1 = A_1 e^{kz} + B_1 e^{q_1 z} (z < 0), w_2 = A_2 e^{-kz} + B_2 e^{-q_2 z} (z > 0):
    continuity of w, Dw, mu (D^2 + k^2) w (tangential stress) and of
    rho n Dw - mu (D^2 - 3k^2) Dw + rho g k^2 w / n (normal stress at the displaced interface).
    Rows are scaled to unit maximum so that the sign is meaningful."""
    q1 = math.sqrt(k * k + n * rho1 / mu1)
    q2 = math.sqrt(k * k + n * rho2 / mu2)
    k2, k3 = k * k, k ** 3
    m = np.array([
        [1.0, 1.0, -1.0, -1.0],
        [k, q1, k, q2],
        [2 * mu1 * k2, mu1 * (q1 * q1 + k2), -2 * mu2 * k2, -mu2 * (q2 * q2 + k2)],
        [rho1 * g * k2 / n + rho1 * n * k + 2 * mu1 * k3,
         rho1 * g * k2 / n + rho1 * n * q1 - mu1 * q1 * (q1 * q1 - 3 * k2),
         -(rho2 * g * k2 / n - rho2 * n * k - 2 * mu2 * k3),
         -(rho2 * g * k2 / n - rho2 * n * q2 + mu2 * q2 * (q2 * q2 - 3 * k2))],
    ])
    m /= np.abs(m).max(axis=1)[:, None]
    return float(np.linalg.det(m))


def rayleigh_taylor_growth_rate(k, g, rho1, mu1, rho2, mu2, relation=None):
    """Positive real growth rate n (1/s) of the viscous Rayleigh-Taylor mode of wavenumber k,
    heavy fluid 2 above light fluid 1; 0 when stable. Viscosity only slows the growth, so the
    root is searched in (0, sqrt(A g k)] (a scan for the first sign change, then bisection).
    ``relation`` defaults to rayleigh_taylor_dispersion."""
    relation = relation or rayleigh_taylor_dispersion
    n_max = inviscid_growth_rate(k, g, rho1, rho2)
    if n_max == 0:
        return 0.0

    def f(n):
        return relation(n, k, g, rho1, mu1, rho2, mu2)

    grid = n_max * np.logspace(-8, 0, 801)
    values = [f(n) for n in grid]
    for i in range(len(grid) - 1, 0, -1):  # the largest root: the fastest-growing branch
        if (values[i] > 0) != (values[i - 1] > 0):
            return _bisect(f, grid[i - 1], grid[i])
    raise ValueError("no positive growth rate found")


def seeded_wavenumber(length):
    """Wavenumber of the seeded mode (1 - cos 2pi x/L)(1 - cos 2pi y/L): k = 2 pi sqrt(2) / L."""
    return 2.0 * math.pi * math.sqrt(2.0) / length


def suspension_growth_rate(eps, rho_f, mu_f, rho_p, length, g=G, relation=None, k=None):
    """Two-fluid model of the grain Rayleigh-Taylor case: clear fluid (rho_f, mu_f) below a
    suspension at porosity eps (suspension_density, krieger_dougherty_viscosity) above, for the
    seeded mode of the periodic box of side ``length`` (or the wavenumber k if given). Returns
    n (1/s)."""
    rho2 = suspension_density(eps, rho_f, rho_p)
    mu2 = krieger_dougherty_viscosity(mu_f, eps)
    k = seeded_wavenumber(length) if k is None else k
    return rayleigh_taylor_growth_rate(k, g, rho_f, mu_f, rho2, mu2, relation)


def layered_modes(k, tops, rhos, g=G):
    """Inviscid modes of wavenumber k in a stack of uniform horizontal layers on a rigid floor at
    z = 0, the last one under a free surface: potential flow in each layer, the linearised
    kinematic and pressure conditions at each interface (zero pressure above the free surface).
    tops: the layers' top heights, ascending (the last the free surface); rhos: their densities.
    Returns every mode's n^2 (1/s^2), ascending: n^2 > 0 grows, n^2 = -omega^2 < 0 is a wave.
    Unlike the two semi-infinite fluids above, it sees a block's height and the layers around it."""
    m = len(tops)
    if m == 0 or len(rhos) != m:
        raise ValueError("layered_modes: one density per layer, at least one layer")
    bottoms = [0.0] + list(tops[:-1])
    # the potential just below (lb) and just above (la) each interface per unit of the interfaces'
    # vertical velocities: in a layer phi = A cosh(k s) + B sinh(k s), phi' = w at both ends
    lb = np.zeros((m, m))
    la = np.zeros((m, m))
    for j in range(m):
        d = tops[j] - bottoms[j]
        if not d > 0:
            raise ValueError("layered_modes: the tops must ascend from z = 0")
        # coth and csch of k d, finite for any depth (cosh and sinh overflow past k d = 710)
        coth = 1.0 / math.tanh(k * d)
        csch = -2.0 * math.exp(-k * d) / math.expm1(-2.0 * k * d)
        lb[j, j] += coth / k
        if j > 0:
            lb[j, j - 1] -= csch / k
            la[j - 1, j] += csch / k
            la[j - 1, j - 1] -= coth / k
    r = np.zeros((m, m))
    q = np.zeros((m, m))
    for i in range(m):
        above = rhos[i + 1] if i + 1 < m else 0.0
        r[i] = rhos[i] * lb[i] - above * la[i]
        q[i, i] = g * (above - rhos[i])
    return np.sort(np.linalg.eigvals(np.linalg.solve(r, q)).real)


def layered_growth_rate(k, tops, rhos, g=G):
    """The fastest inviscid growth rate (1/s) of layered_modes, 0 where every mode is stable."""
    n2 = layered_modes(k, tops, rhos, g)[-1]
    return math.sqrt(n2) if n2 > 0 else 0.0


# ---- hydrostatics --------------------------------------------------------------------------------

def hydrostatic_pressure(z, height, rho_f, g=G):
    """P(z) = rho_f g (H - z) below a free surface at height H (gauge pressure)."""
    return rho_f * g * (height - np.asarray(z, dtype=float))


# ---- dam break: Martin & Moyce (1952) ------------------------------------------------------------
#
# J. C. Martin and W. J. Moyce, "Part IV. An experimental study of the collapse of liquid columns
# on a rigid horizontal plane", Phil. Trans. R. Soc. Lond. A 244 (1952) 312-324,
# doi:10.1098/rsta.1952.0006. Surge front of the column of width a = 2.25 in and height 2a
# (their n^2 = 2; this is the set commonly reproduced, not the square column n^2 = 1), in the
# dimensionless form Z = x/a against T = t sqrt(2 g / a), x measured from the back wall.
# The points are those of their Table 2 as transcribed in the Ocellaris project's dam-break
# plotting script (github.com/TormodLandet/Ocellaris, "Data from Martin and Moyce (1952),
# Table 2 and 6"); the Lethe project's example (chaos-polymtl/lethe,
# examples/multiphysics/dam-break/dam-break-2d.py) lists the first 13 of them with times that
# differ by at most 0.02 in T. The Z values are the measuring stations, multiples of 0.25 in
# divided by a (Z = 1.11 = 2.5 in / 2.25 in, ...), so they are exact; T is the measurement.
_MM_T = (0.41, 0.84, 1.19, 1.43, 1.63, 1.83, 1.98, 2.20, 2.32, 2.51, 2.65, 2.83, 2.98, 3.11, 3.33)
_MM_Z = (1.11, 1.22, 1.44, 1.67, 1.89, 2.11, 2.33, 2.56, 2.78, 3.00, 3.22, 3.44, 3.67, 3.89, 4.11)


def martin_moyce_front():
    """Martin & Moyce (1952) surge front, n^2 = 2: arrays (T, Z), T = t sqrt(2g/a), Z = x/a."""
    return np.array(_MM_T), np.array(_MM_Z)


def dam_break_time(t, a, g=G):
    """Dimensionless time T = t sqrt(2 g / a) for a column of width a."""
    return np.asarray(t, dtype=float) * math.sqrt(2.0 * g / a)


# ---- packed and fluidised beds -------------------------------------------------------------------

def ergun_pressure_gradient(u, eps, d, mu, rho_f):
    """Ergun (1952) pressure drop per unit length of a packed bed for superficial velocity u:
    dP/L = 150 mu (1-eps)^2 u / (eps^3 d^2) + 1.75 rho_f (1-eps) u |u| / (eps^3 d)."""
    u = np.asarray(u, dtype=float)
    return (150.0 * mu * (1.0 - eps) ** 2 * u / (eps ** 3 * d * d)
            + 1.75 * rho_f * (1.0 - eps) * u * np.abs(u) / (eps ** 3 * d))


def richardson_zaki_exponent(re_t, correlation="rowe", d_over_D=0.0):
    """Exponent n of the hindered settling law u/u_t = eps^n, for the single-grain terminal
    Reynolds number Re_t:

    - "richardsonZaki": Richardson & Zaki (1954), piecewise in Re_t with the wall ratio d/D:
      n = 4.65 + 19.5 d/D (Re_t < 0.2), (4.35 + 17.5 d/D) Re_t^-0.03 (< 1),
      (4.45 + 18 d/D) Re_t^-0.1 (< 200), 4.45 Re_t^-0.1 (< 500), 2.39 above;
    - "rowe": Rowe (1987), n = (4.7 + 0.41 Re_t^0.75)/(1 + 0.175 Re_t^0.75) (4.7 -> 2.35);
    - "garsideAlDibouni": Garside & Al-Dibouni (1977), (5.1 - n)/(n - 2.7) = 0.1 Re_t^0.9
      (5.1 -> 2.7).
    """
    re_t = float(re_t)
    if correlation == "rowe":
        x = re_t ** 0.75
        return (4.7 + 0.41 * x) / (1.0 + 0.175 * x)
    if correlation == "garsideAlDibouni":
        x = 0.1 * re_t ** 0.9
        return (5.1 + 2.7 * x) / (1.0 + x)
    if correlation == "richardsonZaki":
        if re_t < 0.2:
            return 4.65 + 19.5 * d_over_D
        if re_t < 1.0:
            return (4.35 + 17.5 * d_over_D) * re_t ** -0.03
        if re_t < 200.0:
            return (4.45 + 18.0 * d_over_D) * re_t ** -0.1
        if re_t < 500.0:
            return 4.45 * re_t ** -0.1
        return 2.39
    raise ValueError(f"unknown correlation '{correlation}' "
                     "(expected rowe, garsideAlDibouni or richardsonZaki)")


def richardson_zaki_velocity(eps, u_t, n):
    """Hindered settling speed of a homogeneous suspension: u = u_t eps^n."""
    return u_t * np.asarray(eps, dtype=float) ** n
