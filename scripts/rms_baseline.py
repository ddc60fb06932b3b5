"""Baseline for the random-road benchmark: the seed's ISD quarter car (passive) on white road
velocity of intensity W, state x = [z_s - z_r, z_u - z_r, z_b - z_r, v_s, v_u, v_b], solved as
the Lyapunov equation A P + P A^T + W B B^T = 0 through numpy's batched linalg.solve of the
Kronecker form (I (x) A + A (x) I) vec P = -W vec(B B^T), one 36 x 36 system per grid point.
It gives acc_rms, travel_rms and tyre_force_rms (no Wk weighting: less work than respmap does).

Usage: rms_baseline.py B_MIN B_MAX NB C_MIN C_MAX NC W
Prints one JSON line: points, seconds, and the three RMS values of the first point.
"""
import json
import sys
import time

import numpy as np


def main():
    b0, b1, nb, c0, c1, nc, w = sys.argv[1:8]
    b = np.linspace(float(b0), float(b1), int(nb))
    c = np.geomspace(float(c0), float(c1), int(nc))
    B, C = [a.ravel() for a in np.meshgrid(b, c, indexing="ij")]
    W = float(w)
    ms, mu, kt, k1, k2 = 350.0, 50.0, 200e3, 42e3, 10e3
    t0 = time.perf_counter()
    n = B.size
    A = np.zeros((n, 6, 6))
    A[:, 0, 3] = A[:, 1, 4] = A[:, 2, 5] = 1.0
    # F = k2 (y1 - y3) + c (v_s - v_b); a_s = (-k1 (y1 - y2) - F) / m_s
    # a_u = (-kt y2 + k1 (y1 - y2) + F) / m_u; a_b = a_u + F / b
    F = np.zeros((n, 6))
    F[:, 0], F[:, 2], F[:, 3], F[:, 5] = k2, -k2, C, -C
    K1 = np.zeros((n, 6))
    K1[:, 0], K1[:, 1] = k1, -k1
    As = (-K1 - F) / ms
    Au = (K1 + F) / mu
    Au[:, 1] -= kt / mu
    Ab = Au + F / B[:, None]
    A[:, 3, :], A[:, 4, :], A[:, 5, :] = As, Au, Ab
    Bv = np.array([-1.0, -1.0, -1.0, 0.0, 0.0, 0.0])
    Q = W * np.outer(Bv, Bv)
    I = np.eye(6)
    L = np.einsum("ij,nkl->nikjl", I, A).reshape(n, 36, 36) + np.einsum(
        "nij,kl->nikjl", A, I
    ).reshape(n, 36, 36)
    P = np.linalg.solve(L, np.broadcast_to(-Q.reshape(36), (n, 36))[..., None])[..., 0]
    P = P.reshape(n, 6, 6)
    travel = np.array([1.0, -1.0, 0, 0, 0, 0])
    tyre = np.array([0, kt, 0, 0, 0, 0])
    acc = np.sqrt(np.einsum("ni,nij,nj->n", As, P, As))
    tr = np.sqrt(np.einsum("i,nij,j->n", travel, P, travel))
    ty = np.sqrt(np.einsum("i,nij,j->n", tyre, P, tyre))
    secs = time.perf_counter() - t0
    print(json.dumps({"points": int(n), "seconds": secs,
                      "first": {"acc_rms": acc[0], "travel_rms": tr[0], "tyre_force_rms": ty[0]}}))


if __name__ == "__main__":
    main()
