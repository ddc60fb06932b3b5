"""Baseline for the periodic benchmark: the seed's ISD quarter car with the on-off law
(c_max = 1500 when z_s' (z_s' - z_u') > 0, else c_min = 800 on the branch damper), under
z_r = A sin(2 pi f t), integrated with classical RK4 by numpy over every (point, frequency)
lane at once: a fixed step DT from rest for SETTLE seconds (the transient decays by about
e^-30), then the first harmonic of z_s over each lane's last period (rectangle rule on the
grid, masked per lane). The way a scipy/numpy user runs a semi-active map to steady state.

Usage: periodic_baseline.py B_MIN B_MAX NB K2_MIN K2_MAX NK2 F_MIN F_MAX NF
(NB x NK2 points of the b x k2 grid, evenly subsampled from the benchmark map's ranges).
Prints one JSON line: point_freqs, seconds, and the z_s gains' median (a sanity value).
"""
import json
import sys
import time

import numpy as np

DT = 1e-4
SETTLE = 15.0
A = 0.01


def main():
    b0, b1, nb, k0, k1_, nk, f0, f1, nf = sys.argv[1:10]
    b = np.linspace(float(b0), float(b1), int(nb))
    k2 = np.geomspace(float(k0), float(k1_), int(nk))
    B, K2 = [a.ravel() for a in np.meshgrid(b, k2, indexing="ij")]
    hz = np.geomspace(float(f0), float(f1), int(nf))
    # Lanes: every point at every frequency.
    bb = np.repeat(B, hz.size)
    kk = np.repeat(K2, hz.size)
    w = np.tile(2 * np.pi * hz, B.size)
    period = 2 * np.pi / w
    ms, mu, kt, k1, cmin, cmax = 350.0, 50.0, 200e3, 42e3, 800.0, 1500.0
    t0 = time.perf_counter()

    def rhs(x, t):
        zs, zu, zb, vs, vu, vb = x
        zr = A * np.sin(w * t)
        c = np.where(vs * (vs - vu) > 0, cmax, cmin)
        f = kk * (zs - zb) + c * (vs - vb)
        a_s = (-k1 * (zs - zu) - f) / ms
        a_u = (-kt * (zu - zr) + k1 * (zs - zu) + f) / mu
        return np.stack([vs, vu, vb, a_s, a_u, a_u + f / bb])

    x = np.zeros((6, bb.size))
    steps = int(round((SETTLE + period.max()) / DT))
    end = steps * DT
    re = np.zeros(bb.size)
    im = np.zeros(bb.size)
    for k in range(steps):
        t = k * DT
        window = t >= end - period
        if window.any():
            re += np.where(window, x[0] * np.cos(w * t), 0.0)
            im += np.where(window, x[0] * np.sin(w * t), 0.0)
        k1s = rhs(x, t)
        k2s = rhs(x + 0.5 * DT * k1s, t + 0.5 * DT)
        k3s = rhs(x + 0.5 * DT * k2s, t + 0.5 * DT)
        k4s = rhs(x + DT * k3s, t + DT)
        x = x + DT / 6.0 * (k1s + 2 * k2s + 2 * k3s + k4s)
    gain = 2 * DT / period * np.hypot(re, im) / A
    secs = time.perf_counter() - t0
    print(json.dumps({"point_freqs": int(bb.size), "seconds": secs, "zs_gain_median": float(np.median(gain))}))


if __name__ == "__main__":
    main()
