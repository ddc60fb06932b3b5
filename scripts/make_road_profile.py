#!/usr/bin/env python3
"""Writes sweeps/measured-road.csv: a measured-style 120 m road section, stations every 5 cm
(a profilometer's spacing), heights in metres to the micrometre.

The surface is an ISO 8608 class B realisation (Gd(n0) = 64e-6 m^3 at n0 = 0.1 cycles/m,
waviness 2), a sum of 400 cosines log-spaced over 0.02-10 cycles/m with phases from a fixed
linear congruential stream (the same file on every machine), plus three features a test
drive meets: a 3.5 cm pothole 0.6 m long with broken edges at 40 m, a 1.5 cm expansion joint
step at 80 m, and a 2 cm depression 4 m long at 100 m. Standard library only.

    python3 scripts/make_road_profile.py   # rewrites sweeps/measured-road.csv
    python3 scripts/make_road_profile.py --class C --length 1200 --no-features --out road.csv
        # a plain class C realisation of 1.2 km (60 s at 20 m/s), as scripts/bench_iso8608 uses
"""
import argparse
import math
import pathlib

LENGTH, SPACING = 120.0, 0.05
N0 = 0.1
COSINES, N_LO, N_HI = 400, 0.02, 10.0
# Gd(n0) of each ISO 8608 class, m^3: the class's geometric mean (respmap's class_gd).
CLASSES = {c: 16e-6 * 4**k for k, c in enumerate("ABCDEFGH")}


def phases(count, seed=20261215):
    state = seed
    for _ in range(count):
        state = (6364136223846793005 * state + 1442695040888963407) % 2**64
        yield 2.0 * math.pi * (state >> 11) / 2**53


def surface(xs, gd_n0):
    ratio = (N_HI / N_LO) ** (1.0 / COSINES)
    z = [0.0] * len(xs)
    for k, phi in enumerate(phases(COSINES)):
        lo, hi = N_LO * ratio**k, N_LO * ratio ** (k + 1)
        n = math.sqrt(lo * hi)
        a = math.sqrt(2.0 * gd_n0 * (n / N0) ** -2 * (hi - lo))
        w = 2.0 * math.pi * n
        for i, x in enumerate(xs):
            z[i] += a * math.cos(w * x + phi)
    return z


def features(x):
    d = 0.0
    if 40.0 <= x <= 40.6:  # pothole: steep broken edges, a flat-ish floor
        u = (x - 40.0) / 0.6
        d -= 0.035 * min(1.0, 8.0 * min(u, 1.0 - u))
    if x >= 80.0:  # expansion joint: the next slab sits 1.5 cm higher
        d += 0.015
    if 100.0 <= x <= 104.0:  # a settled trench: a smooth 2 cm dip
        d -= 0.01 * (1.0 - math.cos(2.0 * math.pi * (x - 100.0) / 4.0))
    return d


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--class", dest="cls", default="B", choices=sorted(CLASSES))
    ap.add_argument("--length", type=float, default=LENGTH, help="m")
    ap.add_argument("--spacing", type=float, default=SPACING, help="m between stations")
    ap.add_argument("--no-features", action="store_true", help="the roughness alone")
    ap.add_argument("--out", default=None, help="default: sweeps/measured-road.csv")
    args = ap.parse_args()
    count = int(round(args.length / args.spacing)) + 1
    xs = [round(i * args.spacing, 6) for i in range(count)]
    zs = surface(xs, CLASSES[args.cls])
    root = pathlib.Path(__file__).resolve().parent.parent
    out = pathlib.Path(args.out) if args.out else root / "sweeps" / "measured-road.csv"
    with out.open("w") as f:
        f.write("x,z\n")
        for x, z in zip(xs, zs):
            d = 0.0 if args.no_features else features(x)
            f.write(f"{x:.2f},{z + d:.6f}\n")
    print(f"{out}: {count} stations over {args.length} m")


if __name__ == "__main__":
    main()
