"""Baseline for the frequency benchmark: the seed's ISD quarter car (passive, c = 944 Ns/m),
node-level dynamic stiffness (K - w^2 M + i w C) X = r solved with numpy's batched
linalg.solve over stacked 3 x 3 systems, for every (grid point, frequency) pair, in chunks of
grid points. Gains |Z_s|, w^2|Z_s|, |Z_s - Z_u|, k_t|Z_u - 1| are formed as respmap does.

Usage: frf_baseline.py B_MIN B_MAX NB K2_MIN K2_MAX NK2 F_MIN F_MAX NF
Prints one JSON line: point_freqs, seconds.
"""
import json
import sys
import time

import numpy as np


def main():
    b0, b1, nb, k0, k1_, nk, f0, f1, nf = sys.argv[1:10]
    b = np.linspace(float(b0), float(b1), int(nb))
    k2 = np.geomspace(float(k0), float(k1_), int(nk))
    B, K2 = [a.ravel() for a in np.meshgrid(b, k2, indexing="ij")]
    hz = np.geomspace(float(f0), float(f1), int(nf))
    w = 2 * np.pi * hz
    ms, mu, kt, k1, c = 350.0, 50.0, 200e3, 42e3, 944.0
    t0 = time.perf_counter()
    chunk = 128
    peaks = []
    for s in range(0, B.size, chunk):
        bb, kk = B[s : s + chunk, None], K2[s : s + chunk, None]
        n = bb.shape[0]
        W = w[None, :]
        D = np.zeros((n, w.size, 3, 3), dtype=complex)
        # nodes s, u, b: k1 s-u, k2 and c s-b, inerter b-u, tyre u-road
        D[..., 0, 0] = k1 + kk + 1j * W * c - W**2 * ms
        D[..., 0, 1] = -k1
        D[..., 0, 2] = -kk - 1j * W * c
        D[..., 1, 0] = -k1
        D[..., 1, 1] = k1 + kt - W**2 * (mu + bb)
        D[..., 1, 2] = W**2 * bb
        D[..., 2, 0] = -kk - 1j * W * c
        D[..., 2, 1] = W**2 * bb
        D[..., 2, 2] = kk + 1j * W * c - W**2 * bb
        r = np.zeros((n, w.size, 3, 1), dtype=complex)
        r[..., 1, 0] = kt
        X = np.linalg.solve(D, r)[..., 0]
        zs, zu = X[..., 0], X[..., 1]
        gains = np.stack([np.abs(zs), W**2 * np.abs(zs), np.abs(zs - zu), kt * np.abs(zu - 1)])
        peaks.append(gains.max(axis=2))
    secs = time.perf_counter() - t0
    print(json.dumps({"point_freqs": int(B.size * w.size), "seconds": secs}))


if __name__ == "__main__":
    main()
