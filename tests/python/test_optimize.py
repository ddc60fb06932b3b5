"""`respmap optimize` on the H2 job against an independent answer: the stationary Lyapunov
solution of each layout's state space, written here from the element list, minimised by
scipy's SLSQP (a general NLP solver) from several starts of its own. Several layouts,
objectives and constraints, some with a parameter at its bound."""
import math
import os
import pathlib
import subprocess

import numpy as np
import polars as pl
import pytest
import scipy.linalg
import scipy.optimize

BIN = os.environ["RESPMAP_BIN"]
BASE = {"m_s": 350.0, "m_u": 50.0, "k_t": 200e3, "k1": 42e3, "k2": 10e3, "c": 944.0, "b": 220.0}
# ISO 8608 class C (geometric mean Gd(n0) = 256e-6 m³, n0 = 0.1 /m) at 20 m/s: white road
# velocity of intensity W = 2 π² Gd(n0) n0² v (docs/outputs.md).
W = 2 * math.pi**2 * 256e-6 * 0.1**2 * 20.0
# Elements (kind, node, node, parameter); "r" is the road. Nodes s, u, then any inner node.
LAYOUTS = {
    "shen-isd": [("k", "s", "u", "k1"), ("k", "s", "n", "k2"), ("c", "s", "n", "c"),
                 ("b", "n", "u", "b"), ("k", "u", "r", "k_t")],
    "conventional": [("k", "s", "u", "k1"), ("c", "s", "u", "c"), ("k", "u", "r", "k_t")],
    "parallel-inerter": [("k", "s", "u", "k1"), ("c", "s", "u", "c"), ("b", "s", "u", "b"),
                         ("k", "u", "r", "k_t")],
    "centring-inerter": [("k", "s", "u", "k1"), ("c", "s", "n", "c"), ("b", "n", "u", "b"),
                         ("k", "n", "u", "k2"), ("k", "u", "r", "k_t")],
}


def rms(layout, p):
    """acc_rms, travel_rms, tyre_force_rms of the passive layout at parameters p."""
    els = LAYOUTS[layout]
    nodes = ["s", "u"] + sorted({x for e in els for x in e[1:3]} - {"s", "u", "r"})
    n = len(nodes)
    M, C, K = (np.zeros((n, n)) for _ in range(3))
    M[0, 0], M[1, 1] = p["m_s"], p["m_u"]
    for kind, a, b, name in els:
        mat = {"k": K, "c": C, "b": M}[kind]
        ia, ib = nodes.index(a), (nodes.index(b) if b != "r" else None)
        mat[ia, ia] += p[name]
        if ib is not None:
            mat[ib, ib] += p[name]
            mat[ia, ib] -= p[name]
            mat[ib, ia] -= p[name]
    # x = [y, v]: y the node positions less the road's, v their velocities.
    Mi = np.linalg.inv(M)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-Mi @ K, -Mi @ C]])
    B = np.concatenate([-np.ones(n), np.zeros(n)])[:, None]
    P = scipy.linalg.solve_continuous_lyapunov(A, -W * B @ B.T)
    acc = A[n]
    travel = np.zeros(2 * n)
    travel[0], travel[1] = 1.0, -1.0
    tyre = np.zeros(2 * n)
    tyre[1] = p["k_t"]
    return {name: math.sqrt(r @ P @ r) for name, r in
            [("acc_rms", acc), ("travel_rms", travel), ("tyre_force_rms", tyre)]}


def independent_optimum(layout, over, objective, bound):
    """SLSQP in the unit box (log where the axis is) from a 3^d lattice of starts."""
    metric, limit = bound

    def params(u):
        p = dict(BASE)
        for ui, (name, lo, hi, log) in zip(u, over):
            ui = min(max(ui, 0.0), 1.0)
            p[name] = lo * (hi / lo) ** ui if log else lo + ui * (hi - lo)
        return p

    f0 = rms(layout, params([0.5] * len(over)))[objective]
    best = None
    for start in np.array(np.meshgrid(*[[0.2, 0.5, 0.8]] * len(over))).reshape(len(over), -1).T:
        r = scipy.optimize.minimize(
            lambda u: rms(layout, params(u))[objective] / f0, start, method="SLSQP",
            bounds=[(0.0, 1.0)] * len(over),
            constraints=[{"type": "ineq",
                          "fun": lambda u: (limit - rms(layout, params(u))[metric]) / limit}],
            options={"ftol": 1e-15, "maxiter": 500})
        if r.success and (limit - rms(layout, params(r.x))[metric]) / limit > -1e-9:
            if best is None or r.fun < best.fun:
                best = r
    assert best is not None
    p = params(best.x)
    return p, rms(layout, p)[objective]


def spec_text(name, layout, over):
    lines = [f'name = "{name}"', "[model]", f'layout = "{layout}"', "[road]",
             'kind = "iso8608"', 'class = "C"', "speed = 20.0", "[rms]", "[sweep]"]
    for p, lo, hi, log in over:
        spacing = ', spacing = "log"' if log else ""
        lines.append(f"{p} = {{ start = {lo}, stop = {hi}, steps = 6{spacing} }}")
    return "\n".join(lines) + "\n"


PROBLEMS = [
    # The problem: interior in all three, the travel bound active.
    ("shen-isd", [("b", 50.0, 1000.0, True), ("k2", 2e3, 1e5, True), ("c", 200.0, 5000.0, True)],
     "acc_rms", ("travel_rms", 0.011)),
    # A softer main spring always rides better: k1 sits at its lower bound.
    ("conventional", [("k1", 20e3, 60e3, False), ("c", 300.0, 5000.0, True)],
     "acc_rms", ("travel_rms", 0.012)),
    ("parallel-inerter", [("b", 10.0, 500.0, True), ("c", 300.0, 5000.0, True)],
     "tyre_force_rms", ("acc_rms", 1.8)),
    ("centring-inerter", [("b", 20.0, 1000.0, True), ("k2", 2e3, 1e5, True), ("c", 200.0, 5000.0, True)],
     "travel_rms", ("acc_rms", 1.7)),
]


@pytest.mark.parametrize("method", ["cobyla", "slsqp"])
@pytest.mark.parametrize("layout,over,objective,bound", PROBLEMS, ids=[p[0] for p in PROBLEMS])
def test_optimum_matches_an_independent_nlp_solve(tmp_path, layout, over, objective, bound, method):
    spec = tmp_path / "opt.toml"
    spec.write_text(spec_text("opt", layout, over))
    subprocess.run([BIN, "optimize", str(spec), "--minimize", objective, "--subject-to",
                    f"{bound[0]}<={bound[1]}", "--method", method, "-o", str(tmp_path)], check=True,
                   capture_output=True)
    df = pl.read_parquet(tmp_path / "opt" / "optimum.parquet")
    assert df.schema["feasible"] == pl.Boolean and df.schema["evaluations"] == pl.Int64
    best = df.filter(pl.col("feasible") & pl.col("converged")).sort("objective").row(0, named=True)
    p, f = independent_optimum(layout, over, objective, bound)
    assert abs(best["objective"] - f) <= 1e-6 * f, (best["objective"], f)
    assert best[bound[0]] <= bound[1] * (1 + 1e-9)
    for name, lo, hi, _ in over:
        assert abs(best[name] - p[name]) <= 1e-3 * abs(p[name]), (name, best[name], p[name])
    # respmap's own row agrees with the independent H2 at its answer.
    mine = rms(layout, {**BASE, **{n: best[n] for n, *_ in over}})
    for m in ("acc_rms", "travel_rms", "tyre_force_rms"):
        assert abs(best[m] - mine[m]) <= 1e-9 * mine[m], (m, best[m], mine[m])


def test_pareto_levels_match_independent_epsilon_constraint_solves(tmp_path):
    layout, over = PROBLEMS[0][0], PROBLEMS[0][1]
    spec = tmp_path / "front.toml"
    spec.write_text(spec_text("front", layout, over))
    subprocess.run([BIN, "optimize", str(spec), "--pareto", "acc_rms,travel_rms", "--points", "4",
                    "-o", str(tmp_path)], check=True, capture_output=True)
    df = pl.read_parquet(tmp_path / "front" / "pareto.parquet")
    assert df.height == 4 and df["feasible"].all() and df["converged"].all()
    for row in df.iter_rows(named=True):
        p, f = independent_optimum(layout, over, "acc_rms", ("travel_rms", row["epsilon"]))
        assert abs(row["objective"] - f) <= 1e-6 * f, (row["epsilon"], row["objective"], f)
        assert row["travel_rms"] <= row["epsilon"] * (1 + 1e-9)


def test_exact_gradients_equal_central_differences_of_the_independent_h2(tmp_path):
    layout, over = PROBLEMS[0][0], PROBLEMS[0][1]
    spec = tmp_path / "grad.toml"
    spec.write_text(spec_text("grad", layout, over))
    subprocess.run([BIN, "optimize", str(spec), "--minimize", "acc_rms", "--subject-to",
                    "travel_rms<=0.011", "--gradient", "-o", str(tmp_path)], check=True,
                   capture_output=True)
    df = pl.read_parquet(tmp_path / "grad" / "optimum.parquet")
    for row in df.iter_rows(named=True):
        p = {**BASE, **{n: row[n] for n, *_ in over}}
        for name, *_ in over:
            h = 1e-5 * p[name]
            hi, lo = rms(layout, {**p, name: p[name] + h}), rms(layout, {**p, name: p[name] - h})
            for m in ("acc_rms", "travel_rms", "tyre_force_rms"):
                fd = (hi[m] - lo[m]) / (2 * h)
                scale = max(abs(fd), rms(layout, p)[m] / p[name])
                assert abs(row[f"d{m}_d{name}"] - fd) <= 1e-6 * scale, (m, name, row[f"d{m}_d{name}"], fd)
