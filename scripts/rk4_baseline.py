"""Baseline for the benchmark: the seed's ISD quarter car with on-off damping, integrated by
classical RK4 at a fixed step, vectorised with numpy across all grid points at once.

Usage: rk4_baseline.py B_MIN B_MAX NB K2_MIN K2_MAX NK2 DURATION DT [ROAD]
ROAD: "step" (default, 0.02 m), "bump" (0.05 m high, 2 m long, at 10 m/s: z_r = h/2 (1 − cos)),
or "profile" (sweeps/measured-road.csv at 15 m/s, linear between stations, from its first height;
the environment's ROAD_FILE and ROAD_SPEED name another profile and speed).
Prints one JSON line: points, seconds, and the seed point's metrics if it is on the grid.
"""
import json
import sys
import time

import numpy as np


def main():
    b0, b1, nb, k0, k1_, nk, duration, dt = sys.argv[1:9]
    b = np.linspace(float(b0), float(b1), int(nb))
    k2 = np.geomspace(float(k0), float(k1_), int(nk))
    B, K2 = [a.ravel() for a in np.meshgrid(b, k2, indexing="ij")]
    n = B.size
    ms, mu, kt, k1, cmin, cmax = 350.0, 50.0, 200e3, 42e3, 800.0, 1500.0
    dt = float(dt)
    steps = int(round(float(duration) / dt))
    kind = sys.argv[9] if len(sys.argv) > 9 else "step"
    bump = kind == "bump"
    if kind == "profile":
        import os
        import pathlib

        default = pathlib.Path(__file__).resolve().parent.parent / "sweeps" / "measured-road.csv"
        csv = os.environ.get("ROAD_FILE", default)
        road_speed = float(os.environ.get("ROAD_SPEED", "15.0"))
        xs, zs_road = np.loadtxt(csv, delimiter=",", skiprows=1, unpack=True)
        zs_road = zs_road - zs_road[0]

    def road(t):
        if kind == "profile":
            return np.interp(xs[0] + road_speed * t, xs, zs_road)
        if not bump:
            return 0.02
        height, length, speed = 0.05, 2.0, 10.0
        if t > length / speed:
            return 0.0
        return 0.5 * height * (1.0 - np.cos(2.0 * np.pi * speed * t / length))

    def f(x, t):
        h = road(t)
        zs, zu, zb, vs, vu, vb = x
        c = np.where(vs * (vs - vu) > 0.0, cmax, cmin)
        F = K2 * (zs - zb) + c * (vs - vb)
        a_s = (-k1 * (zs - zu) - F) / ms
        a_u = (-kt * (zu - h) + k1 * (zs - zu) + F) / mu
        a_b = a_u + F / B
        return np.stack([vs, vu, vb, a_s, a_u, a_b]), a_s

    x = np.zeros((6, n))
    zs_peak = np.zeros(n)
    acc2 = np.zeros(n)
    t0 = time.perf_counter()
    # Four evaluations a step: the first stage at the new state also gives its acceleration.
    k1v, a_prev = f(x, 0.0)
    for s in range(steps):
        t = s * dt
        k2v, _ = f(x + 0.5 * dt * k1v, t + 0.5 * dt)
        k3v, _ = f(x + 0.5 * dt * k2v, t + 0.5 * dt)
        k4v, _ = f(x + dt * k3v, t + dt)
        x = x + (dt / 6.0) * (k1v + 2 * k2v + 2 * k3v + k4v)
        np.maximum(zs_peak, x[0], out=zs_peak)
        k1v, a = f(x, t + dt)
        acc2 += 0.5 * dt * (a_prev * a_prev + a * a)
        a_prev = a
    secs = time.perf_counter() - t0
    out = {"points": int(n), "seconds": secs}
    hit = np.where((np.abs(B - 220.0) < 1e-9) & (np.abs(K2 - 1e4) < 1e-6))[0]
    if hit.size:
        i = hit[0]
        out["seed"] = {"zs_peak": zs_peak[i], "acc_rms": float(np.sqrt(acc2[i] / float(duration)))}
    print(json.dumps(out))


if __name__ == "__main__":
    main()
