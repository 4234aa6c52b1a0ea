#!/usr/bin/python3
"""Inviscid growth rates of the seeded modes for the block heights of the README's study
"The block's height, at its own depth and at equal depth" (sphdem_theory.layered_growth_rate:
clear water, the suspension at eps = 0.8, clear water, a free surface, on a rigid floor).
Usage: layered_inviscid.py   (run from anywhere in the source tree)
"""
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[3] / "utilities" / "python"))
import sphdem_theory as th  # noqa: E402

L, RHO_F, RHO_P = 0.004, 1000.0, 2500.0
RUNS = [("H1", 2.7e-3, 1e-3, 4.1e-3), ("H3", 2.7e-3, 3e-3, 6.1e-3), ("H6", 2.7e-3, 6e-3, 9.1e-3),
        ("H1 deep", 2.7e-3, 1e-3, 6.7e-3), ("the case", 2.7333e-3, 3e-3, 6e-3)]

rho2 = th.suspension_density(0.8, RHO_F, RHO_P)
k1, k2 = th.seeded_wavenumber(L), th.seeded_wavenumber(L) / 2 ** 0.5
print(f"two semi-infinite fluids: {th.inviscid_growth_rate(k1, th.G, RHO_F, rho2):.2f} / "
      f"{th.inviscid_growth_rate(k2, th.G, RHO_F, rho2):.2f} 1/s (k = {k1:.0f} / {k2:.0f} 1/m)")
for name, bottom, height, surface in RUNS:
    rates = [th.layered_growth_rate(k, [bottom, bottom + height, surface], [RHO_F, rho2, RHO_F])
             for k in (k1, k2)]
    print(f"{name}: block {bottom*1e3:.2f} ... {(bottom+height)*1e3:.2f} mm, free surface "
          f"{surface*1e3:.1f} mm: {rates[0]:.2f} / {rates[1]:.2f} 1/s")
