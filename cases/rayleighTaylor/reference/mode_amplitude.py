#!/usr/bin/python3
"""Amplitude of the seeded Rayleigh-Taylor mode on the block's lower interface, every 10 ms.

The lowest grain of each of 16 x 16 columns gives the interface height h(x, y); its projection on
the seeded shape (1 - cos(2 pi x/L))(1 - cos(2 pi y/L)) (mean removed) is the mode's amplitude,
and the logarithmic slope between samples its growth rate. Unlike the lowest grain's height, the
amplitude does not include the block's settling.
Usage: mode_amplitude.py CASE [L=0.004] [COLUMNS=16]  (columns per side; keep them wider than the grain spacing)
"""
import os
import sys

import h5py
import numpy as np


def amplitude(path, L, nb=16):
    with h5py.File(path, "r") as f:
        x = f["grains/position"][:]
    ix = np.minimum((x[:, 0] / L * nb).astype(int), nb - 1)
    iy = np.minimum((x[:, 1] / L * nb).astype(int), nb - 1)
    low = np.full((nb, nb), np.inf)
    np.minimum.at(low, (ix, iy), x[:, 2])
    c = (np.arange(nb) + 0.5) / nb * L
    X, Y = np.meshgrid(c, c, indexing="ij")
    m = (1 - np.cos(2 * np.pi * X / L)) * (1 - np.cos(2 * np.pi * Y / L))
    m -= m.mean()
    return -np.sum((low - low.mean()) * m) / np.sum(m * m)


def main():
    case = sys.argv[1]
    L = float(sys.argv[2]) if len(sys.argv) > 2 else 0.004
    nb = int(sys.argv[3]) if len(sys.argv) > 3 else 16
    times = sorted((d for d in os.listdir(case) if d[0].isdigit()), key=float)
    prev = None
    print("t_s amplitude_m rate_1/s")
    for t in times:
        if float(t) < 0.01 or round(float(t) * 1000) % 10:
            continue
        a = amplitude(os.path.join(case, t, "particles.h5"), L, nb)
        rate = "" if prev is None else f"{np.log(a / prev[1]) / (float(t) - prev[0]):.1f}"
        print(f"{t} {a:.4e} {rate}")
        prev = (float(t), a)


if __name__ == "__main__":
    main()
