#!/usr/bin/python3
"""Checks of the closed-form references in utilities/python/sphdem_theory.py against the values
of the physics reference (shared/physics.md §4-5) and against independent derivations."""

import math
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "utilities" / "python"))
import sphdem_analysis as an  # noqa: E402
import sphdem_theory as th  # noqa: E402

# the paper's water / glass case
RHO_F, MU, RHO_P, D, G = 1000.0, 8.9e-4, 2500.0, 1e-4, 9.81
L = 0.004


# ---- Stokes --------------------------------------------------------------------------------------

def test_stokes_water_values():
    assert th.stokes_terminal_velocity(RHO_P, RHO_F, MU, D) == pytest.approx(9.185e-3, rel=1e-4)
    assert th.stokes_relaxation_time(RHO_P, MU, D) == pytest.approx(1.561e-3, rel=1e-3)


def test_stokes_velocity_solves_its_ode():
    """v(0) = 0, v -> -u_t, and m dv/dt = -(m - rho_f V) g - 3 pi mu d v."""
    u_t = th.stokes_terminal_velocity(RHO_P, RHO_F, MU, D)
    t_d = th.stokes_relaxation_time(RHO_P, MU, D)
    assert th.stokes_velocity(0.0, RHO_P, RHO_F, MU, D) == 0.0
    assert th.stokes_velocity(-1.0, RHO_P, RHO_F, MU, D) == 0.0
    assert th.stokes_velocity(50 * t_d, RHO_P, RHO_F, MU, D) == pytest.approx(-u_t, rel=1e-12)
    assert th.stokes_velocity(t_d, RHO_P, RHO_F, MU, D) == pytest.approx(-u_t * (1 - math.e ** -1))
    t = np.linspace(0.1, 5, 50) * t_d
    h = 1e-9
    dvdt = (th.stokes_velocity(t + h, RHO_P, RHO_F, MU, D)
            - th.stokes_velocity(t - h, RHO_P, RHO_F, MU, D)) / (2 * h)
    vol = math.pi * D ** 3 / 6
    rhs = (-(RHO_P - RHO_F) * vol * G
           - 3 * math.pi * MU * D * th.stokes_velocity(t, RHO_P, RHO_F, MU, D)) / (RHO_P * vol)
    np.testing.assert_allclose(dvdt, rhs, rtol=1e-5)


# ---- Di Felice -----------------------------------------------------------------------------------

def test_di_felice_closure():
    assert th.di_felice_cd(1.0) == pytest.approx((0.63 + 4.8) ** 2)
    assert th.di_felice_chi(10 ** 1.5) == pytest.approx(3.05)          # the minimum of chi
    assert th.di_felice_chi(0.0) == pytest.approx(3.7)
    # the force is 1/2 rho C_d A |u| u eps^-chi, also in the regular form used at u = 0
    u, eps = np.array([0.0, 0.0, -3e-3]), 0.8
    re = RHO_F * D * 3e-3 / MU
    expect = (0.5 * RHO_F * th.di_felice_cd(re) * math.pi * D * D / 4 * 3e-3 * u
              * eps ** -th.di_felice_chi(re))
    np.testing.assert_allclose(th.di_felice_drag(u, eps, RHO_F, MU, D), expect, rtol=1e-12)
    assert th.di_felice_drag(0.0, 1.0, RHO_F, MU, D) == 0.0


def test_di_felice_terminal_velocity_water():
    u_t = th.di_felice_terminal_velocity(RHO_P, RHO_F, MU, D)
    assert u_t == pytest.approx(7.609e-3, rel=1e-4)
    # force balance at u_t: buoyant weight = drag
    vol = math.pi * D ** 3 / 6
    assert float(th.di_felice_drag(u_t, 1.0, RHO_F, MU, D)) == pytest.approx(
        (RHO_P - RHO_F) * vol * G, rel=1e-9)


def test_di_felice_history_tends_to_terminal_and_matches_stokes_early():
    u_t = th.di_felice_terminal_velocity(RHO_P, RHO_F, MU, D)
    t_d = th.stokes_relaxation_time(RHO_P, MU, D)
    t = np.array([0.0, 0.01 * t_d, t_d, 20 * t_d])
    v = th.di_felice_velocity(t, RHO_P, RHO_F, MU, D)
    assert v[0] == 0.0
    # very early the drag is negligible: v = -(1 - rho_f/rho_p) g t
    assert v[1] == pytest.approx(-(1 - RHO_F / RHO_P) * G * t[1], rel=0.02)
    assert -u_t < v[2] < 0
    assert v[3] == pytest.approx(-u_t, rel=1e-6)
    # the step does not matter (RK4 converged)
    coarse = th.di_felice_velocity(t[2], RHO_P, RHO_F, MU, D, max_step=t_d / 20)
    assert coarse == pytest.approx(v[2], rel=1e-6)


# ---- constant-porosity block ---------------------------------------------------------------------

@pytest.mark.parametrize("eps, ratio", [(0.6, 0.1068), (0.7, 0.2149), (0.8, 0.3887),
                                        (0.9, 0.6456), (0.95, 0.8099), (1.0, 1.0)])
def test_porous_block_water(eps, ratio):
    u_t = 7.609e-3
    v = th.porous_block_velocity(eps, RHO_P, RHO_F, MU, D)
    assert v / u_t == pytest.approx(ratio, abs=6e-5 + 1e-4 * ratio)


def test_porous_block_force_balance():
    """At the block speed the drag per grain equals eps (rho_p - rho_f) V g."""
    eps = 0.7
    v = th.porous_block_velocity(eps, RHO_P, RHO_F, MU, D)
    vol = math.pi * D ** 3 / 6
    assert float(th.di_felice_drag(v, eps, RHO_F, MU, D)) == pytest.approx(
        eps * (RHO_P - RHO_F) * vol * G, rel=1e-9)


# ---- Rayleigh-Taylor -----------------------------------------------------------------------------

def two_fluids(eps):
    rho2 = th.suspension_density(eps, RHO_F, RHO_P)
    mu2 = th.krieger_dougherty_viscosity(MU, eps)
    return rho2, mu2


def test_suspension_properties():
    assert th.suspension_density(0.8, RHO_F, RHO_P) == pytest.approx(1300.0)
    assert th.krieger_dougherty_viscosity(MU, 1.0) == MU
    assert th.krieger_dougherty_viscosity(MU, 0.8) == pytest.approx(
        MU * (1 - 0.2 / 0.63) ** -1.575)
    assert th.seeded_wavenumber(L) == pytest.approx(2 * math.pi * math.sqrt(2) / L)


def test_rayleigh_taylor_inviscid_limit():
    """With vanishing viscosity the growth rate tends to n^2 = A g k."""
    k = th.seeded_wavenumber(L)
    rho2 = th.suspension_density(0.8, RHO_F, RHO_P)
    atwood = th.atwood_number(RHO_F, rho2)
    n = th.rayleigh_taylor_growth_rate(k, G, RHO_F, 1e-12, rho2, 1e-12)
    assert n ** 2 == pytest.approx(atwood * G * k, rel=1e-4)
    # and viscosity slows it down
    assert th.rayleigh_taylor_growth_rate(k, G, RHO_F, MU, rho2, MU) < n


def test_rayleigh_taylor_closed_form_equals_determinant():
    """Chandrasekhar's explicit relation and the 4x4 interface determinant have the same root."""
    k = th.seeded_wavenumber(L)
    for eps in (0.8, 0.93):
        rho2, mu2 = two_fluids(eps)
        n1 = th.rayleigh_taylor_growth_rate(k, G, RHO_F, MU, rho2, mu2)
        n2 = th.rayleigh_taylor_growth_rate(k, G, RHO_F, MU, rho2, mu2,
                                            relation=th.rayleigh_taylor_determinant)
        assert n1 == pytest.approx(n2, rel=1e-9)


@pytest.mark.parametrize("eps, n_ref", [(0.8, 43.7), (0.93, 25.8)])
def test_rayleigh_taylor_water_band(eps, n_ref):
    n = th.suspension_growth_rate(eps, RHO_F, MU, RHO_P, L)
    assert n == pytest.approx(n_ref, rel=0.01)


@pytest.mark.parametrize("k", [th.seeded_wavenumber(L), 1e5])
def test_layered_deep_limit_is_two_fluid(k):
    """Two deep layers, heavy over light: n^2 = A g k, as the semi-infinite inviscid model; at
    k = 1e5 1/m the layers are thousands of wavelengths deep (no overflow)."""
    rho2 = th.suspension_density(0.8, RHO_F, RHO_P)
    n = th.layered_growth_rate(k, [0.05, 0.1], [RHO_F, rho2])
    assert n == pytest.approx(th.inviscid_growth_rate(k, G, RHO_F, rho2), rel=1e-9)


def test_layered_single_layer_gravity_wave():
    """One layer of depth d under a free surface: a wave, omega^2 = g k tanh(k d)."""
    k = 2000.0
    for d in (0.2 / k, 1.0 / k, 3.0 / k):
        (n2,) = th.layered_modes(k, [d], [RHO_F])
        assert n2 == pytest.approx(-G * k * math.tanh(k * d), rel=1e-9)


@pytest.mark.parametrize("lower, upper, kh1, kh2", [(1000.0, 1300.0, 0.8, 1.3), (1300.0, 1000.0, 0.5, 2.0),
                                                    (1000.0, 2500.0, 3.0, 0.4)])
def test_layered_two_finite_layers_closed_form(lower, upper, kh1, kh2):
    """A layer (depth h1) under another (depth h2, free surface): Lamb's two-layer relation
    (r1 coth kh1 coth kh2 + r2) w^4 - r1 g k (coth kh1 + coth kh2) w^2 + (r1 - r2) g^2 k^2 = 0."""
    k = 2221.0
    c1, c2 = 1 / math.tanh(kh1), 1 / math.tanh(kh2)
    w2 = np.roots([lower * c1 * c2 + upper, -lower * G * k * (c1 + c2), (lower - upper) * G ** 2 * k ** 2])
    n2 = th.layered_modes(k, [kh1 / k, (kh1 + kh2) / k], [lower, upper])
    assert n2 == pytest.approx(np.sort(-w2.real), rel=1e-9)
    assert (th.layered_growth_rate(k, [kh1 / k, (kh1 + kh2) / k], [lower, upper]) > 0) == (upper > lower)


def test_layered_rejects_bad_stacks():
    with pytest.raises(ValueError):
        th.layered_modes(1000.0, [0.002, 0.001], [RHO_F, RHO_F])
    with pytest.raises(ValueError):
        th.layered_modes(1000.0, [0.002], [RHO_F, RHO_F])


def test_rayleigh_taylor_stable_is_zero():
    assert th.rayleigh_taylor_growth_rate(1000.0, G, 1300.0, MU, 1000.0, MU) == 0.0


# ---- hydrostatics, dam break ---------------------------------------------------------------------

def test_hydrostatic_pressure():
    assert th.hydrostatic_pressure(0.0, 0.006, RHO_F) == pytest.approx(1000 * 9.81 * 0.006)
    np.testing.assert_allclose(th.hydrostatic_pressure([0.006, 0.003], 0.006, RHO_F),
                               [0.0, 29.43])


def test_martin_moyce_table():
    T, Z = th.martin_moyce_front()
    assert len(T) == len(Z) == 15
    assert np.all(np.diff(T) > 0) and np.all(np.diff(Z) > 0)
    # the stations are quarter inches over a = 2.25 in (Z is given to 2 decimals: 9 x 0.005)
    np.testing.assert_allclose(Z * 2.25 * 4, np.round(Z * 2.25 * 4), atol=0.046)
    assert (T[0], Z[0]) == (0.41, 1.11) and (T[-1], Z[-1]) == (3.33, 4.11)
    assert th.dam_break_time(1.0, 2 * 9.81) == pytest.approx(1.0)


# ---- beds ----------------------------------------------------------------------------------------

def test_ergun():
    u, eps = 1e-3, 0.4
    viscous = 150 * MU * 0.6 ** 2 * u / (0.4 ** 3 * D * D)
    inertial = 1.75 * RHO_F * 0.6 * u * u / (0.4 ** 3 * D)
    assert th.ergun_pressure_gradient(u, eps, D, MU, RHO_F) == pytest.approx(viscous + inertial)
    # odd in u, linear at small u
    assert th.ergun_pressure_gradient(-u, eps, D, MU, RHO_F) == pytest.approx(
        -(viscous + inertial))
    small = th.ergun_pressure_gradient(1e-9, eps, D, MU, RHO_F)
    assert small == pytest.approx(150 * MU * 0.36 * 1e-9 / (0.064 * D * D), rel=1e-6)


def test_richardson_zaki():
    assert th.richardson_zaki_exponent(1e-3, "richardsonZaki") == pytest.approx(4.65)
    assert th.richardson_zaki_exponent(1e4, "richardsonZaki") == pytest.approx(2.39)
    assert th.richardson_zaki_exponent(1e-8, "rowe") == pytest.approx(4.7, abs=1e-4)
    assert th.richardson_zaki_exponent(1e12, "rowe") == pytest.approx(0.41 / 0.175, rel=1e-3)
    assert th.richardson_zaki_exponent(1e-8, "garsideAlDibouni") == pytest.approx(5.1, abs=1e-6)
    n = th.richardson_zaki_exponent(50.0, "garsideAlDibouni")
    assert (5.1 - n) / (n - 2.7) == pytest.approx(0.1 * 50 ** 0.9)
    assert th.richardson_zaki_velocity(0.5, 2.0, 4.65) == pytest.approx(2.0 * 0.5 ** 4.65)
    with pytest.raises(ValueError):
        th.richardson_zaki_exponent(1.0, "nonsense")


# ---- analysis numerics ---------------------------------------------------------------------------

def test_wendland_normalised():
    h = 1.0
    r = np.linspace(0, 2, 20001)
    trapezoid = getattr(np, "trapezoid", None) or np.trapz     # numpy 2 renamed it
    integral = trapezoid(4 * math.pi * r * r * an.wendland_c2(r, h), r)
    assert integral == pytest.approx(1.0, rel=1e-6)
    assert an.wendland_c2(2.5, h) == 0.0


def test_exponential_fit_recovers_growth_rate():
    t = np.linspace(0.0, 0.08, 40)
    z = 3e-3 - 2e-6 * np.exp(35.0 * t) - 1e-3 * t
    fit = an.fit_exponential_growth(t, z)
    assert fit["n"] == pytest.approx(35.0, rel=1e-6)
    assert fit["U"] == pytest.approx(1e-3, rel=1e-5)
    assert not fit["at_bound"]
