#!/usr/bin/python3
"""Tests of the case scripts (sphdemPost, sphdemToVTK, sphdemPlot) on tiny synthetic cases: the
particle files are written here with h5py in the sphdem layout, the dictionaries by hand.
Skipped when the sphdemDictionary binary is not found (SPHDEM_BIN, <repo>/build/bin, PATH)."""

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[2]
UTIL = REPO / "utilities"
sys.path.insert(0, str(UTIL / "python"))
import sphdem_case as sc  # noqa: E402
import sphdem_theory as th  # noqa: E402

try:
    sc.find_tool("sphdemDictionary")
except sc.CaseError as err:
    pytest.skip(f"sphdemDictionary not available: {err}", allow_module_level=True)

RHO_F, NU, RHO_P, D, G = 1000.0, 8.9e-7, 2500.0, 1e-4, 9.81
MU = RHO_F * NU
SPACING = 1e-3
HEADER = "FoamFile { version 2.0; format ascii; class dictionary; object %s; }\n"


# ---- building synthetic cases --------------------------------------------------------------------

def write_dict(case, file, body):
    path = case / file
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(HEADER % path.name + body)


def write_constant(case, release=0.002, length=0.004):
    write_dict(case, "constant/transportProperties",
               f"rho [1 -3 0 0 0 0 0] {RHO_F};\nnu [0 2 -1 0 0 0 0] {NU};\n"
               "soundSpeed [0 1 -1 0 0 0 0] 7.9;\ngamma 7;\n")
    write_dict(case, "constant/g", "dimensions [0 1 -2 0 0 0 0];\nvalue (0 0 -9.81);\n")
    write_dict(case, "constant/grainProperties",
               f"rho {RHO_P};\ndiameter {D};\nreleaseTime {release};\n")
    write_dict(case, "constant/domain",
               f"min (0 0 -0.002);\nmax ({length} {length} 0.008);\nperiodic (x y);\n")


def write_particles(path, time, phases, step=0):
    """A particles.h5 in the sphdem layout; rows are written in reverse id order so that the
    readers must sort them."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with h5py.File(path, "w") as f:
        f.attrs["time"] = time
        f.attrs["step"] = step
        f.attrs["format"] = np.bytes_(b"sphdem-particles")
        for name, arrays in phases.items():
            g = f.create_group(name)
            for key, a in arrays.items():
                g.create_dataset(key, data=np.asarray(a)[::-1])


def fluid_column(velocity=(1e-3, 0.0, 0.0)):
    """A 4 x 4 x 6 lattice filling [0, 4 mm]^2 x [0, 6 mm] with the hydrostatic pressure."""
    c = (np.arange(4) + 0.5) * SPACING
    zc = (np.arange(6) + 0.5) * SPACING
    x, y, z = np.meshgrid(c, c, zc, indexing="ij")
    pos = np.column_stack([x.ravel(), y.ravel(), z.ravel()])
    n = len(pos)
    return {
        "id": np.arange(n, dtype=np.int64),
        "position": pos,
        "velocity": np.tile(velocity, (n, 1)),
        "acceleration": np.zeros((n, 3)),
        "mass": np.full(n, RHO_F * SPACING ** 3),
        "density": np.full(n, RHO_F),
        "densityRate": np.zeros(n),
        "smoothingLength": np.full(n, 1.5 * SPACING),
        "pressure": th.hydrostatic_pressure(pos[:, 2], 6 * SPACING, RHO_F, G),
    }


def grains(ids, positions, velocities):
    n = len(ids)
    return {"id": np.array(ids, dtype=np.int64), "position": np.array(positions, dtype=float),
            "velocity": np.array(velocities, dtype=float), "acceleration": np.zeros((n, 3)),
            "diameter": np.full(n, D), "density": np.full(n, RHO_P),
            "contactForce": np.zeros((n, 3)), "fluidForce": np.zeros((n, 3)),
            "dragForce": np.zeros((n, 3))}


SED_TIMES = [0.0, 0.001, 0.002, 0.003, 0.004, 0.006, 0.008, 0.01]


@pytest.fixture(scope="module")
def sed_case(tmp_path_factory):
    """Grain 2 follows the Stokes solution from releaseTime 0.002; grain 7 rises steadily."""
    case = tmp_path_factory.mktemp("sed")
    write_constant(case)
    write_dict(case, "system/controlDict", """
startTime 0; endTime 0.01; writeInterval 0.001;
functions
{
    sed    { type sedimentation; ids (2); drag stokes; tolerance 0.01; }
    bad    { type sedimentation; ids (2); drag diFelice; tolerance 0.01; }
    vel    { type grainVelocity; }
    low    { type lowestGrain; }
    mean   { type grainSetMean; ids (2 7); }
    probe  { type probes; probeLocation (0.002 0.002 0.003);
             fields (pressure velocity density porosity); }
    energy { type fluidKineticEnergy; }
    hydro  { type hydrostatic; tolerance 1e-6; }
}
""")
    for t in SED_TIMES:
        vz = float(th.stokes_velocity(t - 0.002, RHO_P, RHO_F, MU, D, G))
        g = grains([7, 2], [[0.001, 0.001, 0.005 + t], [0.002, 0.002, 0.004]],
                   [[0.0, 0.0, 1e-3], [0.0, 0.0, vz]])
        write_particles(case / f"{t:g}" / "particles.h5", t,
                        {"fluid": fluid_column(), "grains": g})
    (case / "postProcessing.txt").write_text("not a directory of results")
    (case / "constant" / "ignored").mkdir()
    return case


def run(tool, *args, env=None):
    e = dict(os.environ, **(env or {}))
    return subprocess.run([str(UTIL / tool), *map(str, args)], capture_output=True, text=True,
                          env=e, timeout=120)


def table(path):
    header, data = sc.read_csv(path)
    return header, data


# ---- sphdemPost ----------------------------------------------------------------------------------

def test_post_writes_the_right_numbers(sed_case):
    r = run("sphdemPost", "-case", sed_case, "-func", "sed", "-func", "vel", "-func", "low",
            "-func", "mean", "-func", "probe", "-func", "energy", "-func", "hydro")
    assert r.returncode == 0, r.stderr
    assert "sed (sedimentation, stokes)" in r.stdout and "PASS" in r.stdout
    pp = sed_case / "postProcessing"

    # sedimentation: from releaseTime on, the theory reproduced exactly
    header, data = table(pp / "sed" / "0" / "sed.csv")
    assert header == ["t", "v", "v_theory", "error_over_u_t"]
    np.testing.assert_allclose(data[:, 0], [t for t in SED_TIMES if t >= 0.002])
    np.testing.assert_allclose(data[:, 1], data[:, 2], rtol=1e-9, atol=1e-15)
    assert np.abs(data[:, 3]).max() < 1e-8
    summary = (pp / "sed" / "0" / "summary.txt").read_text()
    assert "PASS" in summary and "u_t = 0.009185 m/s" in summary
    info = json.loads((pp / "sed" / "0" / "summary.json").read_text())
    assert info["verdict"] == "PASS" and info["t_d"] == pytest.approx(1.5605e-3, rel=1e-4)

    # grainVelocity: both grains per time, sorted by id
    header, data = table(pp / "vel" / "0" / "vel.csv")
    assert header == ["t", "id", "vx", "vy", "vz"]
    assert len(data) == 2 * len(SED_TIMES)
    np.testing.assert_array_equal(data[:2, 1], [2, 7])
    assert data[1, 4] == pytest.approx(1e-3)

    # lowestGrain: grain 2 at z = 4 mm
    header, data = table(pp / "low" / "0" / "low.csv")
    assert header == ["t", "zmin", "id"]
    np.testing.assert_allclose(data[:, 1], 0.004)
    np.testing.assert_array_equal(data[:, 2], 2)

    # grainSetMean of grains 2 and 7
    header, data = table(pp / "mean" / "0" / "mean.csv")
    last = data[-1]
    vz2 = float(th.stokes_velocity(0.008, RHO_P, RHO_F, MU, D, G))
    assert last[3] == pytest.approx(0.5 * (vz2 + 1e-3))
    assert last[4] == pytest.approx(0.5 * (0.004 + 0.015))

    # probes: the symmetric lattice reproduces the linear pressure exactly at the midpoint
    header, data = table(pp / "probe" / "0" / "probe.csv")
    assert header == ["t", "pressure", "velocity_x", "velocity_y", "velocity_z", "density",
                      "porosity", "shepard"]
    row = data[0]
    assert row[1] == pytest.approx(RHO_F * G * 0.003, rel=1e-9)
    np.testing.assert_allclose(row[2:5], [1e-3, 0, 0], atol=1e-15)
    assert row[5] == pytest.approx(RHO_F)
    assert row[6] == pytest.approx(1.0)       # no porosity dataset: clear fluid
    assert 0.9 < row[7] < 1.1                 # Shepard sum inside the fluid

    # fluidKineticEnergy: 96 particles of mass rho D^3 at 1 mm/s
    header, data = table(pp / "energy" / "0" / "energy.csv")
    assert data[0, 1] == pytest.approx(0.5 * 96 * RHO_F * SPACING ** 3 * 1e-6)

    # hydrostatic: exact pressure, no error; the profile has every particle
    header, data = table(pp / "hydro" / "0" / "hydro.csv")
    assert header == ["t", "pressureError", "maxSpeedOverSoundSpeed"]
    assert data[:, 1].max() < 1e-12
    assert data[0, 2] == pytest.approx(1e-3 / 7.9)
    header, profile = table(pp / "hydro" / "0" / "profile.csv")
    assert len(profile) == 96 and profile[:, 3].sum() == 64   # top two layers not evaluated


def test_post_time_selection(sed_case):
    r = run("sphdemPost", "-case", sed_case, "-func", "vel", "-time", "0.004:0.008")
    assert r.returncode == 0, r.stderr
    header, data = table(sed_case / "postProcessing" / "vel" / "0.004" / "vel.csv")
    np.testing.assert_allclose(np.unique(data[:, 0]), [0.004, 0.006, 0.008])
    r = run("sphdemPost", "-case", sed_case, "-func", "energy", "-latestTime")
    assert r.returncode == 0, r.stderr
    header, data = table(sed_case / "postProcessing" / "energy" / "0.01" / "energy.csv")
    assert len(data) == 1 and data[0, 0] == pytest.approx(0.01)


def test_post_failing_comparison_exits_2(sed_case):
    # the grain follows Stokes, about 20 % faster than Di Felice: FAIL
    r = run("sphdemPost", "-case", sed_case, "-func", "bad")
    assert r.returncode == 2, r.stdout + r.stderr
    assert "FAIL" in r.stdout
    assert "FAIL" in (sed_case / "postProcessing" / "bad" / "0" / "summary.txt").read_text()
    r = run("sphdemPost", "-case", sed_case, "-func", "bad", "-noCheck")
    assert r.returncode == 0


def test_post_bad_case_directory(tmp_path):
    r = run("sphdemPost", "-case", tmp_path / "nonexistent")
    assert r.returncode == 1
    assert "does not exist" in r.stderr and "Traceback" not in r.stderr
    (tmp_path / "empty" / "system").mkdir(parents=True)
    r = run("sphdemPost", "-case", tmp_path / "empty")
    assert r.returncode == 1 and "controlDict" in r.stderr


def test_post_bad_function_objects(tmp_path):
    case = tmp_path / "c"
    write_constant(case)
    write_particles(case / "0" / "particles.h5", 0.0, {"fluid": fluid_column()})
    write_dict(case, "system/controlDict", "functions { x { type nonsense; } }\n")
    r = run("sphdemPost", "-case", case)
    assert r.returncode == 1 and "functions/x/type" in r.stderr and "sedimentation" in r.stderr
    write_dict(case, "system/controlDict", "functions { b { type porousBlock; } }\n")
    r = run("sphdemPost", "-case", case)
    assert r.returncode == 1 and "'porosity' missing" in r.stderr
    write_dict(case, "system/controlDict", "functions { d { type damBreakFront; } }\n")
    r = run("sphdemPost", "-case", case)
    assert r.returncode == 1 and "'columnWidth' missing" in r.stderr
    write_dict(case, "system/controlDict", "functions { e { type fluidKineticEnergy; } }\n")
    r = run("sphdemPost", "-case", case, "-func", "other")
    assert r.returncode == 1 and "no function object 'other'" in r.stderr
    r = run("sphdemPost", "-help")
    assert r.returncode == 0 and "-latestTime" in r.stdout and "-case" in r.stdout


# ---- the other comparisons, and the figures ------------------------------------------------------

A_COLUMN = 0.05715
N_RT = 35.0


@pytest.fixture(scope="module")
def compare_case(tmp_path_factory):
    """A porous block falling at its theoretical speed, a lowest grain descending as
    c - a e^{nt} - U t with n inside the two-fluid band, a fluid front following Martin &
    Moyce."""
    case = tmp_path_factory.mktemp("cmp")
    write_constant(case, release=0.0)
    write_dict(case, "system/controlDict", f"""
functions
{{
    block {{ type porousBlock; porosity 0.8; tolerance 0.01; ids (1 2); }}
    rt    {{ type rayleighTaylor; porosity 0.8; bandPorosity 0.93; windowStart 0; windowEnd 0.1; }}
    dam   {{ type damBreakFront; columnWidth {A_COLUMN}; origin (0 0 0); tolerance 0.02; }}
    seeded {{ type damBreakFront; tolerance 0.02; }}
}}
""")
    # without columnWidth the column is the single fluid box of the seedDict
    write_dict(case, "system/seedDict", f"fluid {{ spacing 1e-3; regions {{ column {{ type box; "
               f"min (0 0 0); max ({A_COLUMN} 0.004 {2 * A_COLUMN}); }} }} }}\n")
    v_block = -th.porous_block_velocity(0.8, RHO_P, RHO_F, MU, D, G)
    T_mm, Z_mm = th.martin_moyce_front()
    for t in np.arange(0.0, 0.1801, 0.005):
        z_low = 3e-3 - 2e-6 * math.exp(N_RT * t) - 1e-3 * t
        # grains 1 and 2: the block, its positions the integral of its velocity
        g = grains([0, 1, 2], [[0.001, 0.001, z_low], [0.002, 0.002, 0.004 + v_block * t],
                               [0.003, 0.003, 0.0045 + v_block * t]],
                   [[0, 0, v_block], [0, 0, v_block], [0, 0, v_block]])
        Z = np.interp(float(th.dam_break_time(t, A_COLUMN)), [0, *T_mm], [1, *Z_mm])
        fluid = fluid_column()
        # the front is the fluid's edge: the leading particle's centre plus half its spacing
        lead = int(np.argmax(fluid["position"][:, 0]))
        half = 0.5 * float(np.cbrt(fluid["mass"][lead] / fluid["density"][lead]))
        fluid["position"][:, 0] *= (Z * A_COLUMN - half) / fluid["position"][lead, 0]
        write_particles(case / f"{t:g}" / "particles.h5", t, {"fluid": fluid, "grains": g})
    return case


def test_post_comparisons_pass(compare_case):
    r = run("sphdemPost", "-case", compare_case)
    assert r.returncode == 0, r.stdout + r.stderr
    pp = compare_case / "postProcessing"
    block = json.loads((pp / "block" / "0" / "summary.json").read_text())
    assert block["verdict"] == "PASS" and block["error"] < 1e-9
    assert abs(block["v"]) / block["u_t"] == pytest.approx(0.3887, abs=1e-4)
    rt = json.loads((pp / "rt" / "0" / "summary.json").read_text())
    assert rt["n"] == pytest.approx(N_RT, rel=1e-5)
    assert rt["nBandLow"] == pytest.approx(25.77, abs=0.01)
    assert rt["nBandHigh"] == pytest.approx(43.67, abs=0.01)
    dam = json.loads((pp / "dam" / "0" / "summary.json").read_text())
    assert dam["verdict"] == "PASS" and dam["points"] == 15
    header, data = table(pp / "dam" / "0" / "dam.csv")
    assert header == ["t", "xFront", "T", "Z"]
    assert data[0, 3] == pytest.approx(1.0)
    seeded = json.loads((pp / "seeded" / "0" / "summary.json").read_text())
    assert seeded["columnWidth"] == pytest.approx(A_COLUMN)
    assert seeded["error"] == pytest.approx(dam["error"])


def test_plot_writes_figures(sed_case, compare_case):
    for case in (sed_case, compare_case):
        r = run("sphdemPost", "-case", case, "-noCheck")
        assert r.returncode == 0, r.stderr
    r = run("sphdemPlot", "-case", sed_case, "-func", "sed", "-func", "hydro")
    assert r.returncode == 0, r.stderr
    r2 = run("sphdemPlot", "-case", compare_case)
    assert r2.returncode == 0, r2.stderr
    printed = (r.stdout + r2.stdout).split()
    names = sorted(Path(p).name for p in printed)
    assert names == ["block.png", "dam.png", "hydro.png", "rt.png", "sed.png", "seeded.png"]
    for p in printed:
        assert Path(p).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def rt_point(case, n, alpha, z_of_t=None):
    """A Rayleigh-Taylor sweep point: the lowest grain descends as c - a e^{nt} - U t (or as
    z_of_t); alpha_art in the effects list when alpha > 0."""
    write_constant(case, release=0.0)
    effects = "(fluid viscosity artificialViscosity gravity grains)" if alpha else "(fluid viscosity gravity grains)"
    extra = f"artificialViscosity {{ alpha {alpha}; }}\n" if alpha else ""
    write_dict(case, "constant/physicsProperties", f"effects {effects};\n{extra}")
    write_dict(case, "system/controlDict", "functions { rt { type rayleighTaylor; windowStart 0; } }\n")
    for t in np.arange(0.0, 0.1501, 0.005):
        z_low = z_of_t(t) if z_of_t else 3e-3 - 2e-6 * math.exp(n * t) - 1e-3 * t
        g = grains([0, 1], [[0.001, 0.001, z_low], [0.002, 0.002, 0.004]], [[0, 0, 0], [0, 0, 0]])
        write_particles(case / f"{t:g}" / "particles.h5", t, {"grains": g})


@pytest.mark.parametrize("n_slow, verdict", [(20.0, 0), (40.0, 2)])
def test_rayleigh_taylor_sweep_figure(tmp_path, n_slow, verdict):
    """Figure 3: one curve per alpha_art; PASS when alpha = 0 grows inside the band and the
    alpha = 0.1 run grows slower, exit 2 when the alpha = 0.1 run grows faster."""
    case = tmp_path / "rt"
    write_constant(case)
    write_dict(case, "system/controlDict", "functions {}\n")
    rt_point(case / "sweep" / "alpha0", N_RT, 0)
    rt_point(case / "sweep" / "alpha0.1", n_slow, 0.1)
    for sub in ("alpha0", "alpha0.1"):
        r = run("sphdemPost", "-case", case / "sweep" / sub, "-noCheck")
        assert r.returncode == 0, r.stderr
    r = run("sphdemPlot", "-case", case, "-sweep", "sweep")
    assert r.returncode == verdict, r.stdout + r.stderr
    assert "alpha = 0: n = 35 1/s" in r.stdout and "PASS (inside the band)" in r.stdout
    assert ("PASS (slower than" if verdict == 0 else "FAIL (not slower than") in r.stdout
    rows = (case / "rayleighTaylorSweep.csv").read_text().split()
    assert rows[0].split(",")[:2] == ["alpha", "n"] and rows[0].split(",")[-1] == "case"
    alpha, n = zip(*[(float(r.split(",")[0]), float(r.split(",")[1])) for r in rows[1:]])
    assert alpha == (0.0, 0.1)
    assert n[0] == pytest.approx(N_RT, rel=1e-5) and n[1] == pytest.approx(n_slow, rel=1e-5)
    assert (case / "rayleighTaylorSweep.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_rayleigh_taylor_sweep_no_exponential(tmp_path):
    """A run whose lowest grain only settles (no exponential in the window: the fit's n lands on
    the search bound) is not counted as growing slower, and alpha = 0 outside the band says on
    which side."""
    case = tmp_path / "rt"
    write_constant(case)
    write_dict(case, "system/controlDict", "functions {}\n")
    rt_point(case / "sweep" / "alpha0", 8.0, 0)
    # a descent that speeds up without an exponential (as the case's alpha = 0.1 run to 0.15 s:
    # its fit put n on the lower bound, a = 4.5 m)
    rt_point(case / "sweep" / "alpha0.1", 0.0, 0.1, lambda t: 3e-3 - 1e-3 * t - 0.01 * t * t)
    for sub in ("alpha0", "alpha0.1"):
        r = run("sphdemPost", "-case", case / "sweep" / sub, "-noCheck")
        assert r.returncode == 0, r.stderr
    r = run("sphdemPlot", "-case", case, "-sweep", "sweep")
    assert r.returncode == 2, r.stdout + r.stderr
    assert "alpha = 0: n = 8 1/s" in r.stdout and "FAIL (below the band)" in r.stdout
    assert "FAIL (no exponential identified in the window (n at the search bound))" in r.stdout


def interface_case(case, n2, n1, sign=1.0, forcing=0.0, alpha=None):
    """Three lattice layers of a grain block (eps = 0.8) from releaseTime 0.002: the bottom layer
    carries the modes cos kx cos ky (amplitude -sign b e^{n2 t}) and cos kx + cos ky
    (sign b e^{n1 t}) plus, in both, a part that does not change sign with the seed (forcing x b
    e^{60 t}, as a lattice's own pattern would), and settles at 3 mm/s; the two layers above carry
    another growth that must not enter. alpha (a sweep point): the case has the lowest grain's
    rayleighTaylor function too, and with alpha > 0 artificialViscosity among its effects."""
    write_constant(case, release=0.002)
    if alpha:
        write_dict(case, "constant/physicsProperties",
                   f"effects (fluid viscosity artificialViscosity gravity grains);\n"
                   f"artificialViscosity {{ alpha {alpha}; }}\n")
    growth = " rt { type rayleighTaylor; windowStart 0.01; }" if alpha is not None else ""
    write_dict(case, "system/controlDict",
               f"functions {{ mode {{ type interfaceMode; windowStart 0.01; }}{growth} }}\n")
    L, m = 0.004, 29
    spacing = (math.pi * D ** 3 / (6 * 0.2)) ** (1 / 3)
    c = (np.arange(m) + 0.5) * L / m
    X, Y = (a.ravel() for a in np.meshgrid(c, c, indexing="ij"))
    s1 = np.cos(2 * math.pi * X / L) + np.cos(2 * math.pi * Y / L)
    s2 = np.cos(2 * math.pi * X / L) * np.cos(2 * math.pi * Y / L)
    b = 1.25e-5
    for t in np.arange(0.0, 0.0301, 0.001):
        tau = max(t - 0.002, 0.0)
        F = forcing * b * math.exp(60.0 * tau)
        B2, B1 = -sign * b * math.exp(n2 * tau) + F, sign * b * math.exp(n1 * tau) + F
        zb = 0.0027 - 3e-3 * tau + B2 * s2 + B1 * s1
        wb = -3e-3 + n2 * (B2 - F) * s2 + n1 * (B1 - F) * s1 + 60.0 * F * (s1 + s2)
        pos, vel = [], []
        for layer in range(3):
            extra = 0.0 if layer == 0 else 2e-5 * math.exp(80.0 * tau) * s2
            z = zb if layer == 0 else 0.0027 + layer * spacing - 3e-3 * tau + extra
            w = wb if layer == 0 else -3e-3 + 80.0 * extra
            pos.append(np.column_stack([X, Y, z]))
            vel.append(np.column_stack([np.zeros_like(X), np.zeros_like(X), w]))
        pos, vel = np.concatenate(pos), np.concatenate(vel)
        write_particles(case / f"{t:g}" / "particles.h5", t,
                        {"grains": grains(np.arange(len(pos)), pos, vel)})


@pytest.mark.parametrize("n_slow, verdict", [(25.0, 0), (40.0, 2)])
def test_rayleigh_taylor_mirrored_pairs(tmp_path, n_slow, verdict):
    """A sweep with a mirrored pair per alpha: the verdict rests on the pairs' seeded response
    (B - B_mirrored)/2, whose rate is the seeded one exactly although a part that does not change
    sign with the seed (growing at 60 1/s) biases each run's own fit; the lowest grain's fits are
    printed beside it, the table marks the mirrored runs, a figure is written."""
    case = tmp_path / "rt"
    write_constant(case)
    write_dict(case, "system/controlDict", "functions {}\n")
    seeded_rate = {}
    for alpha, n2 in ((0.0, 30.0), (0.1, n_slow)):
        for name, sign in (("", 1.0), ("-mirrored", -1.0)):
            sub = case / "sweep" / f"alpha{alpha:g}{name}"
            interface_case(sub, n2, 20.0, sign=sign, forcing=0.3, alpha=alpha)
            seeded_rate[sub] = n2
    for sub, n2 in seeded_rate.items():
        r = run("sphdemPost", "-case", sub, "-noCheck")
        assert r.returncode == 0, r.stdout + r.stderr
        single = json.loads((sub / "postProcessing" / "mode" / "0" / "summary.json").read_text())
        assert abs(single["n"] - n2) > 0.5  # each run's own fit is off: the forcing is in it
    r = run("sphdemPlot", "-case", case, "-sweep", "sweep")
    assert r.returncode == verdict, r.stdout + r.stderr
    assert "seeded mode, mirrored pairs: alpha = 0: n = 30 1/s" in r.stdout
    assert "PASS (inside the band)" in r.stdout
    assert f"alpha = 0.1: n = {n_slow:g} 1/s" in r.stdout
    assert ("PASS (slower than" if verdict == 0 else "FAIL (not slower than") in r.stdout
    assert "k = 1571 1/m: n = 20 1/s" in r.stdout
    assert "lowest grain: alpha = 0" in r.stdout
    header, *rows = [line.split(",") for line in (case / "rayleighTaylorSweep.csv").read_text().split()]
    assert header[:2] == ["alpha", "n"] and header[-4:] == ["mirrored", "nPair", "nPairLowMode", "case"]
    assert [(float(x[0]), int(x[-4]), x[-1]) for x in rows] == [
        (0.0, 0, "sweep/alpha0"), (0.0, 1, "sweep/alpha0-mirrored"),
        (0.1, 0, "sweep/alpha0.1"), (0.1, 1, "sweep/alpha0.1-mirrored")]
    assert float(rows[0][-3]) == pytest.approx(30.0, rel=1e-6)
    assert float(rows[2][-3]) == pytest.approx(n_slow, rel=1e-6)
    assert float(rows[3][-2]) == pytest.approx(20.0, rel=1e-6)
    assert (case / "rayleighTaylorSweep.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_rayleigh_taylor_pair_needs_opposite_seeds(tmp_path):
    """Two runs of one alpha seeded the same way are not a pair: the verdict stays the lowest
    grain's."""
    case = tmp_path / "rt"
    write_constant(case)
    write_dict(case, "system/controlDict", "functions {}\n")
    for name in ("alpha0", "alpha0-again"):
        interface_case(case / "sweep" / name, 30.0, 20.0, alpha=0.0)
        r = run("sphdemPost", "-case", case / "sweep" / name, "-noCheck")
        assert r.returncode == 0, r.stdout + r.stderr
    r = run("sphdemPlot", "-case", case, "-sweep", "sweep")
    assert "mirrored pairs" not in r.stdout
    assert r.stdout.startswith("alpha = 0: n = "), r.stdout


@pytest.mark.parametrize("n2, verdict", [(35.0, 0), (20.0, 2)])
def test_interface_mode(tmp_path, n2, verdict):
    """The modes' growth rates of the bottom layer alone, the k = 2 pi sqrt 2 / L one against the
    two-fluid band; the rate column is W/B."""
    case = tmp_path / "mode"
    interface_case(case, n2, 30.0)
    r = run("sphdemPost", "-case", case)
    assert r.returncode == verdict, r.stdout + r.stderr
    assert f"841 grains of the bottom layer" in r.stdout
    assert ("PASS" if verdict == 0 else "FAIL") in r.stdout
    info = json.loads((case / "postProcessing" / "mode" / "0" / "summary.json").read_text())
    assert info["n"] == pytest.approx(n2, rel=1e-9) and info["nLowMode"] == pytest.approx(30.0, rel=1e-9)
    assert info["k"] == pytest.approx(th.seeded_wavenumber(0.004), rel=1e-12)
    assert info["nBandLow"] == pytest.approx(th.suspension_growth_rate(0.93, RHO_F, MU, RHO_P, 0.004), rel=1e-9)
    rows = np.loadtxt(case / "postProcessing" / "mode" / "0" / "mode.csv", delimiter=",", skiprows=1)
    assert rows[0, 0] == pytest.approx(0.002)  # from the release on
    assert np.allclose(rows[:, 3], n2, rtol=1e-9) and np.allclose(rows[:, 4], 30.0, rtol=1e-9)


# ---- sphdemToVTK ---------------------------------------------------------------------------------

def test_vtk_files_are_readable(sed_case):
    import meshio
    from meshio.xdmf import TimeSeriesReader

    r = run("sphdemToVTK", "-case", sed_case)
    assert r.returncode == 0, r.stderr
    vtk = sed_case / "VTK"
    mesh = meshio.read(vtk / "fluid_0.004.vtu")
    column = fluid_column()
    np.testing.assert_allclose(mesh.points, column["position"])
    np.testing.assert_allclose(mesh.point_data["pressure"], column["pressure"])
    assert mesh.cells[0].type == "vertex" and len(mesh.cells[0].data) == 96
    g = meshio.read(vtk / "grains_0.01.vtu")
    np.testing.assert_array_equal(g.point_data["id"], [2, 7])
    assert g.point_data["velocity"].shape == (2, 3)
    pvd = (vtk / "grains.pvd").read_text()
    assert pvd.count("<DataSet") == len(SED_TIMES) and "grains_0.006.vtu" in pvd
    assert not (vtk / "walls.pvd").exists()           # no wall particles in this case

    r = run("sphdemToVTK", "-case", sed_case, "-format", "xdmf", "-time", "0.006:")
    assert r.returncode == 0, r.stderr
    with TimeSeriesReader(vtk / "grains.xdmf") as reader:
        points, _ = reader.read_points_cells()
        assert reader.num_steps == 3
        t, point_data, _ = reader.read_data(2)
        assert t == pytest.approx(0.01)
        np.testing.assert_array_equal(point_data["id"], [2, 7])
    np.testing.assert_allclose(points[1], [0.001, 0.001, 0.005 + 0.006])


def test_vtk_bad_case(tmp_path):
    r = run("sphdemToVTK", "-case", tmp_path / "missing")
    assert r.returncode == 1 and "does not exist" in r.stderr


@pytest.mark.parametrize("kind", ["cubic", "fcc"])
def test_seed_fluid_lattice(tmp_path, kind):
    """sphdemSeed's fluid lattices: simple cubic and face-centred cubic fill a periodic box with
    the volume Delta^3 per particle (m/rho exact), the fcc one with its twelve nearest neighbours
    at a / sqrt 2 (a = Delta 4^(1/3), fitted to the box)."""
    case = tmp_path / kind
    write_constant(case, release=0.0)
    write_dict(case, "system/controlDict", "endTime 0.01;\nwriteInterval 0.01;\n")
    spacing, box = 2e-4, (0.004, 0.004, 0.002)
    write_dict(case, "system/seedDict", f"fluid {{ spacing {spacing}; lattice {kind}; density uniform; "
               f"regions {{ water {{ type box; min (0 0 0); max ({box[0]} {box[1]} {box[2]}); }} }} }}\n")
    r = subprocess.run([sc.find_tool("sphdemSeed"), "-case", str(case)], capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr
    with h5py.File(case / "0" / "particles.h5", "r") as f:
        x = f["fluid/position"][:]
        m = f["fluid/mass"][:]
        rho = f["fluid/density"][:]
    if kind == "cubic":
        n = [round(b / spacing) for b in box]
        cell = np.array(box) / n
        assert len(x) == n[0] * n[1] * n[2]
        vol = cell.prod()
    else:
        n = [round(b / (spacing * 4 ** (1 / 3))) for b in box]
        cell = np.array(box) / n
        assert len(x) == 4 * n[0] * n[1] * n[2]
        vol = cell.prod() / 4
    assert np.allclose(m / rho, vol, rtol=1e-12)
    assert abs(m.sum() / rho[0] - np.prod(box)) < 1e-9 * np.prod(box)
    assert x[:, 2].min() > 0 and x[:, 2].max() < box[2]
    # nearest neighbours, periodic in x and y
    L = np.array([box[0], box[1], 1e9])
    sample = x[:: max(1, len(x) // 200)]
    d = sample[:, None, :] - x[None, :, :]
    d -= L * np.round(d / L)
    r2 = np.sort((d ** 2).sum(axis=2), axis=1)[:, 1:]
    if kind == "cubic":
        assert np.allclose(np.sqrt(r2[:, 0]), cell.min(), rtol=1e-9)
    else:
        face = np.sqrt(np.array([cell[0] ** 2 + cell[1] ** 2, cell[0] ** 2 + cell[2] ** 2,
                                 cell[1] ** 2 + cell[2] ** 2])) / 2
        interior = (sample[:, 2] > cell[2]) & (sample[:, 2] < box[2] - cell[2])
        # twelve neighbours at the face diagonals' halves (four on each of the three faces)
        near = np.sqrt(r2[interior, :12])
        assert np.allclose(np.sort(near, axis=1), np.repeat(np.sort(face), 4)[None, :], rtol=1e-9)
        assert np.sqrt(r2[interior, 12]).min() > 1.2 * face.max()


def seed_jittered(case, jitter, seed, density="uniform"):
    write_constant(case, release=0.0)
    write_dict(case, "system/controlDict", "endTime 0.01;\nwriteInterval 0.01;\n")
    extra = "" if jitter is None else f"jitter {jitter}; seed {seed}; "
    write_dict(case, "system/seedDict", f"fluid {{ spacing 2e-4; {extra}density {density}; freeSurface 0.002; "
               "regions { water { type box; min (0 0 0); max (0.004 0.004 0.002); } } }\n")
    r = subprocess.run([sc.find_tool("sphdemSeed"), "-case", str(case)], capture_output=True, text=True,
                       timeout=120)
    if r.returncode != 0:
        return r, None
    with h5py.File(case / "0" / "particles.h5", "r") as f:
        return r, {k: f["fluid/" + k][:] for k in ("position", "mass", "density")}


def test_seed_fluid_jitter(tmp_path):
    """fluid/jitter moves each coordinate by a uniform amount within +-jitter x the spacing,
    keeps the points in the domain and each particle's volume m/rho, and gives the moved point its
    hydrostatic density; the same seed gives the same particles, another seed others; out of
    range is an error."""
    spacing, L = 2e-4, 0.004
    r, lat = seed_jittered(tmp_path / "lattice", None, 1, "hydrostatic")
    assert r.returncode == 0, r.stdout + r.stderr
    r, jit = seed_jittered(tmp_path / "jitter", 0.3, 7, "hydrostatic")
    assert r.returncode == 0, r.stdout + r.stderr
    d = jit["position"] - lat["position"]
    d[:, :2] -= L * np.round(d[:, :2] / L)          # across the periodic faces
    a = np.abs(d) / spacing
    assert a.max() <= 0.3 * (1 + 1e-9) and a.max() > 0.29
    assert abs(a.mean() / 0.15 - 1) < 0.05         # a uniform displacement's mean |d| is jitter / 2
    assert abs(d.mean(axis=0)).max() < 0.01 * spacing
    x = jit["position"]
    assert (x[:, :2] >= 0).all() and (x[:, :2] < L).all()
    # each particle keeps the lattice cell's volume m/rho, with the hydrostatic density of its
    # moved point (lower where it moved up)
    np.testing.assert_allclose(jit["mass"] / jit["density"], lat["mass"] / lat["density"], rtol=1e-12)
    up, down = d[:, 2] > 0.1 * spacing, d[:, 2] < -0.1 * spacing
    assert (jit["density"][up] < lat["density"][up]).all() and (jit["density"][down] > lat["density"][down]).all()
    # reproducible, and another seed moves them otherwise
    _, again = seed_jittered(tmp_path / "again", 0.3, 7)
    _, other = seed_jittered(tmp_path / "other", 0.3, 8)
    np.testing.assert_array_equal(again["position"], jit["position"])
    assert np.abs(other["position"] - jit["position"]).max() > 0.1 * spacing
    # a jitter that lets neighbours swap places is refused, naming the key
    r, _ = seed_jittered(tmp_path / "bad", 0.6, 1)
    assert r.returncode != 0 and "jitter" in r.stderr
