"""The Python module `respmap` (installed by `pip install .`): the same maps as the CLI for a
spec given as a path, a TOML string and a dict; plan, simulate, optimize and read as their
commands; errors as exceptions; Ctrl-C as KeyboardInterrupt with nothing left half-written."""
import os
import pathlib
import signal
import subprocess
import sys
import textwrap
import time
import tomllib

import polars as pl
import pytest
from polars.testing import assert_frame_equal

import respmap  # installed by scripts/test with `pip install .`

ROOT = pathlib.Path(__file__).resolve().parents[2]
BIN = os.environ["RESPMAP_BIN"]
SMALL = ROOT / "tests/specs/small.toml"
STEP = ROOT / "tests/specs/step-both.toml"


def cli(*args):
    subprocess.run([BIN, *map(str, args)], check=True, capture_output=True)


def test_run_with_a_path_a_toml_string_and_a_dict_equals_the_cli(tmp_path):
    cli("run", STEP, "-o", tmp_path / "cli", "-q")
    name = tomllib.loads(STEP.read_text())["name"]
    stems = sorted(p.stem for p in (tmp_path / "cli" / name).glob("*.parquet"))
    assert len(stems) >= 2, stems
    text = STEP.read_text()
    for spec in (STEP, str(STEP), text, tomllib.loads(text)):
        maps = respmap.run(spec, progress=False)
        assert sorted(maps) == stems
        for stem in stems:
            want = pl.read_parquet(tmp_path / "cli" / name / f"{stem}.parquet")
            assert_frame_equal(maps[stem], want)
    assert maps.units["time"]["zs_peak"] == "m"


def test_run_with_out_writes_the_cli_bytes(tmp_path):
    cli("run", STEP, "-o", tmp_path / "cli", "-q")
    respmap.run(STEP, out=tmp_path / "py", threads=1, progress=False)
    name = tomllib.loads(STEP.read_text())["name"]
    files = sorted((tmp_path / "cli" / name).glob("*.parquet"))
    assert files
    for f in files:
        assert (tmp_path / "py" / name / f.name).read_bytes() == f.read_bytes(), f.name
    assert respmap.units(tmp_path / "py" / name / "time.parquet")["acc_rms"] == "m/s²"


def test_plan_counts_the_points_and_runs_nothing(tmp_path):
    p = respmap.plan(SMALL)
    assert p["points"] == 8  # b: 4 values x k2: 2
    assert [a["key"] for a in p["axes"]] == ["b", "k2"]
    assert p["axes"][0]["values"] == [0.0, 200.0, 400.0, 600.0]
    assert p["jobs"] == ["time"]
    assert p["estimate"]["core_seconds"] > 0
    assert respmap.plan(SMALL.read_text())["points"] == 8


def test_a_misspelt_key_is_a_spec_error_naming_it():
    spec = {"name": "x", "model": {"c_maxx": 1500.0}, "time": {"duration": 1.0}}
    with pytest.raises(respmap.SpecError) as e:
        respmap.run(spec, progress=False)
    assert e.value.key == "model.c_maxx"
    assert "model.c_maxx" in str(e.value) and "c_max" in str(e.value)
    assert isinstance(e.value, ValueError)
    with pytest.raises(respmap.SpecError) as e:
        respmap.run({"name": "x", "time": {"duration": 1.0}, "sweep": {"b": {"start": 0.0}}}, progress=False)
    assert e.value.key.startswith("sweep.b")
    with pytest.raises(respmap.SpecError) as e:
        respmap.plan({"name": "x", "time": {"duration": object()}})
    assert e.value.key == "time.duration"


def test_a_missing_spec_file_is_an_os_error(tmp_path):
    with pytest.raises(OSError):
        respmap.run(tmp_path / "missing.toml", progress=False)


def test_simulate_a_grid_point_and_overrides_as_the_cli(tmp_path):
    df = respmap.simulate(SMALL, 5)
    # Grid point 5 of b (4 values) x k2 (2 values), as the map's row with point = 5 says.
    m = respmap.run(SMALL, progress=False)["time"].filter(pl.col("point") == 5).row(0, named=True)
    cli("simulate", SMALL, "--set", f"b={m['b']!r}", "--set", f"k2={m['k2']!r}", "-o", tmp_path / "h.parquet")
    assert_frame_equal(df, pl.read_parquet(tmp_path / "h.parquet"))
    assert abs(df["z_s"].max() - m["zs_peak"]) < 1e-3 * m["zs_peak"]  # sampled at 1 ms
    df = respmap.simulate(SMALL, {"b": 500.0, "law": "passive"}, dt_out=0.01)
    cli("simulate", SMALL, "--set", "b=500.0", "--set", "law=passive", "--dt-out", "0.01", "-o", tmp_path / "p.parquet")
    assert_frame_equal(df, pl.read_parquet(tmp_path / "p.parquet"))
    with pytest.raises(respmap.SpecError) as e:
        respmap.simulate(SMALL, 8)
    assert e.value.key == "point"


def test_optimize_mirrors_the_cli(tmp_path):
    spec = ROOT / "tests/specs/optimize-h2.toml"
    cli("optimize", spec, "--minimize", "acc_rms", "--subject-to", "travel_rms<=0.011", "-o", tmp_path / "cli")
    df = respmap.optimize(spec, minimize="acc_rms", subject_to=["travel_rms<=0.011"], out=tmp_path / "py")
    f = "optimize-h2/optimum.parquet"
    assert (tmp_path / "py" / f).read_bytes() == (tmp_path / "cli" / f).read_bytes()
    assert_frame_equal(df, respmap.read(tmp_path / "cli" / f))
    best = df.filter(pl.col("feasible") & pl.col("converged")).sort("objective").row(0, named=True)
    assert abs(best["objective"] - 1.58444) < 5e-6
    front = respmap.optimize(spec, pareto=("acc_rms", "travel_rms"), points=3, out=tmp_path / "py")
    cli("optimize", spec, "--pareto", "acc_rms,travel_rms", "--points", "3", "-o", tmp_path / "cli")
    f = "optimize-h2/pareto.parquet"
    assert (tmp_path / "py" / f).read_bytes() == (tmp_path / "cli" / f).read_bytes()
    assert front.height == 3 and "epsilon" in front.columns
    with pytest.raises(respmap.SpecError) as e:
        respmap.optimize(spec, minimize="acc_rmss")
    assert e.value.key == "--minimize"


def test_ctrl_c_raises_keyboard_interrupt_within_a_second_and_leaves_no_temporary(tmp_path):
    out = tmp_path / "out"
    child = textwrap.dedent(f"""
        import sys, time, respmap
        spec = {{"name": "long", "control": {{"law": "on-off"}}, "time": {{"duration": 5.0}},
                 "sweep": {{"b": {{"start": 0.0, "stop": 1000.0, "steps": 400}},
                           "k2": {{"start": 1e3, "stop": 1e5, "steps": 400}}}}}}
        print("start", flush=True)
        try:
            respmap.run(spec, out={str(out)!r}, progress=False)
            print("finished")
        except KeyboardInterrupt:
            print("interrupted", time.monotonic(), flush=True)
    """)
    p = subprocess.Popen([sys.executable, "-c", child], stdout=subprocess.PIPE, text=True)
    assert p.stdout.readline().strip() == "start"
    time.sleep(2.0)
    sent = time.monotonic()
    p.send_signal(signal.SIGINT)
    line = p.stdout.readline().split()
    p.wait(timeout=30)
    assert line and line[0] == "interrupted", line
    assert float(line[1]) - sent < 1.0, float(line[1]) - sent
    left = [q.name for q in out.rglob("*")] if out.exists() else []
    assert not [n for n in left if ".tmp-" in n or n.endswith(".parquet")], left
