"""Loads respmap's Parquet map with real pyarrow, pandas and Polars: schema, metadata, values."""
import hashlib
import json
import os
import pathlib
import subprocess
import sys

import pandas as pd
import polars as pl
import pyarrow.parquet as pq

ROOT = pathlib.Path(__file__).resolve().parents[2]
BIN = os.environ["RESPMAP_BIN"]
# The independent reference, copied into the repository (tests/data/reference/README.md).
REF = json.loads((ROOT / "tests/data/reference/step.json").read_text())


def run(tmp_path):
    out = tmp_path / "out"
    subprocess.run([BIN, "run", str(ROOT / "sweeps/paper-step.toml"), "--quiet", "--out", str(out)], check=True)
    return out / "paper-step" / "time.parquet"


def test_schema_and_metadata(tmp_path):
    path = run(tmp_path)
    f = pq.ParquetFile(path)
    meta = {k.decode(): v.decode() for k, v in f.schema_arrow.metadata.items()}
    spec = (ROOT / "sweeps/paper-step.toml").read_text()
    assert meta["respmap.spec"] == spec
    assert meta["respmap.spec_sha256"] == hashlib.sha256(spec.encode()).hexdigest()
    assert meta["respmap.version"]
    names = f.schema_arrow.names
    assert names[:4] == ["point", "layout", "law", "sensor"]
    for col in ["m_s", "m_u", "k_t", "k1", "k2", "c", "b", "c_min", "c_max", "height", "duration",
                "zs_peak", "zs_peak_time", "zs_overshoot", "settling_time", "acc_peak", "acc_rms",
                "travel_peak", "tyre_force_peak", "tyre_force_rms", "switches", "sliding", "status"]:
        assert col in names
    assert str(f.schema_arrow.field("point").type) == "uint64"
    assert f.metadata.row_group(0).column(0).compression == "ZSTD"


def test_pandas_and_polars_agree_with_the_reference(tmp_path):
    path = run(tmp_path)
    df = pd.read_parquet(path)
    pl_df = pl.read_parquet(path)
    assert len(df) == len(pl_df) == 8
    assert list(df["point"]) == list(range(8))
    assert (df["status"] == "ok").all()
    # Parameters a point does not use are null: conventional rows have no b or k2.
    conv = df[df["layout"] == "conventional"]
    assert conv["b"].isna().all() and conv["k2"].isna().all()
    assert df[df["law"] == "passive"]["sensor"].isna().all()
    cases = {(c["model_and_control"]["layout"], c["model_and_control"]["law"]): c for c in REF["cases"]}
    for (layout, law), case in cases.items():
        rows = pl_df.filter((pl.col("layout") == layout) & (pl.col("law") == law))
        if layout == "shen-isd":
            rows = rows.filter(pl.col("b") == case["model_and_control"]["b"])
        assert rows.height >= 1
        for name, want in case["metrics"].items():
            got = rows[name][0]
            tol = 1e-4 if name == "settling_time" else 1e-6 * abs(want)
            assert abs(got - want) <= tol, (layout, law, name, got, want)


def test_frequency_map_and_curves_load_in_pandas_and_polars(tmp_path):
    spec = tmp_path / "f.toml"
    spec.write_text(
        'name = "f"\n[model]\nlayout = "conventional"\n'
        "[frequency]\nf_min = 0.5\nf_max = 20.0\npoints = 200\ncurves = true\n"
        "[sweep]\nc = [800.0, 1500.0]\n"
    )
    out = tmp_path / "out"
    subprocess.run([BIN, "run", str(spec), "--quiet", "--out", str(out)], check=True)
    fmap = out / "f" / "frequency.parquet"
    f = pq.ParquetFile(fmap)
    meta = {k.decode(): v.decode() for k, v in f.schema_arrow.metadata.items()}
    assert meta["respmap.spec"] == spec.read_text()
    assert str(f.schema_arrow.field("modal_freq").type) == "list<element: double not null>"
    df = pd.read_parquet(fmap)
    pl_df = pl.read_parquet(fmap)
    assert len(df) == len(pl_df) == 2 and (df["status"] == "ok").all()
    for o in ["zs", "acc", "travel", "tyre"]:
        for s in ["peak", "peak_freq", "band_rms"]:
            assert f"{o}_{s}" in df.columns
    # More damping lowers the body resonance peak; two oscillatory modes per row.
    assert df["zs_peak"][1] < df["zs_peak"][0]
    assert all(len(m) == 2 for m in pl_df["modal_freq"].to_list())
    assert list(df["modal_freq"][0]) == sorted(df["modal_freq"][0])
    curves = pl.read_parquet(out / "f" / "frequency_curves.parquet")
    assert curves.height == 2 * 200
    one = curves.filter(pl.col("point") == 1)
    assert one.height == 200 and one["freq"].is_sorted()
    # The grid maximum never exceeds the refined peak.
    assert one["zs_gain"].max() <= df["zs_peak"][1] * (1 + 1e-12)
    assert set(["zs_phase", "acc_phase", "travel_phase", "tyre_phase"]) <= set(curves.columns)


def test_periodic_curves_carry_a_boolean_flag_in_pandas_and_polars(tmp_path):
    out = tmp_path / "out"
    spec = ROOT / "tests/specs/periodic-small.toml"
    subprocess.run([BIN, "run", str(spec), "--quiet", "--out", str(out)], check=True)
    fmap = pd.read_parquet(out / "periodic-small" / "frequency.parquet")
    assert (fmap["status"] == "ok").all() and "modal_freq" not in fmap.columns
    assert set(fmap["amplitude"]) == {0.01, 0.02}
    curves = pl.read_parquet(out / "periodic-small" / "frequency_curves.parquet")
    assert curves.schema["periodic"] == pl.Boolean
    assert pd.read_parquet(out / "periodic-small" / "frequency_curves.parquet")["periodic"].dtype == bool
    # Per point, the count of frequencies without a period-1 orbit is the map's non_periodic.
    flagged = curves.group_by("point").agg((~pl.col("periodic")).sum().alias("n")).sort("point")
    assert flagged["n"].to_list() == fmap.sort_values("point")["non_periodic"].tolist()
    for o in ["zs", "acc", "travel", "tyre"]:
        assert f"{o}_p2p_gain" in curves.columns


def test_rms_map_in_pandas_and_polars(tmp_path):
    out = tmp_path / "out"
    subprocess.run([BIN, "run", str(ROOT / "sweeps/comfort-b-c.toml"), "--quiet", "--out", str(out)], check=True)
    path = out / "comfort-b-c" / "rms.parquet"
    df = pd.read_parquet(path)
    pl_df = pl.read_parquet(path)
    assert len(df) == pl_df.height == 2 * 20 * 25
    for col in ["gd_n0", "speed", "acc_rms", "acc_wk_rms", "travel_rms", "tyre_force_rms",
                "tyre_load_ratio", "status"]:
        assert col in df.columns
    assert (df["status"] == "ok").all()
    assert (df["gd_n0"] == 256e-6).all() and (df["speed"] == 20.0).all()
    # Conventional rows do not use b; the Wk weighting lowers the RMS of these body spectra.
    assert df[df["layout"] == "conventional"]["b"].isna().all()
    assert (df["acc_wk_rms"] < df["acc_rms"]).all()
    # The conventional closed form var(z_s - z_u) = W (m_s + m_u) / (2c), in Polars.
    w = 2 * 3.141592653589793**2 * 256e-6 * 0.1**2 * 20.0
    conv = pl_df.filter(pl.col("layout") == "conventional")
    want = (w * 400.0 / (2 * conv["c"])).sqrt()
    assert ((conv["travel_rms"] - want).abs() / want).max() < 1e-10


def test_sharded_dataset_reads_as_one_table_in_pandas_polars_and_duckdb(tmp_path):
    """The chunk files of a sharded run are one dataset for every reader, equal to a single run."""
    import duckdb

    spec = ROOT / "sweeps/paper-b-k2.toml"
    single, sharded = tmp_path / "single", tmp_path / "sharded"
    subprocess.run([BIN, "run", str(spec), "--quiet", "--out", str(single)], check=True)
    for i in range(3):
        subprocess.run([BIN, "run", str(spec), "--quiet", "--out", str(sharded),
                        "--shard", f"{i}/3", "--chunk-points", "300"], check=True)
    want = pd.read_parquet(single / "paper-b-k2" / "time.parquet")
    folder = sharded / "paper-b-k2" / "time"
    assert len(list(folder.glob("chunk=*.parquet"))) == 7

    got_pd = pd.read_parquet(folder)
    pd.testing.assert_frame_equal(got_pd.reset_index(drop=True), want)

    got_pl = pl.scan_parquet(folder / "*.parquet").collect()
    assert got_pl.equals(pl.read_parquet(single / "paper-b-k2" / "time.parquet"))

    con = duckdb.connect()
    got_db = con.execute(
        f"select * from read_parquet('{folder}/*.parquet', union_by_name=true) order by point").df()
    assert len(got_db) == len(want) == 2091
    for col in ["point", "b", "k2", "zs_peak", "acc_rms", "switches", "status"]:
        assert (got_db[col].astype(str).values == want[col].astype(str).values).all(), col

    # Every chunk says where it sits in the plan.
    meta = pq.ParquetFile(folder / "chunk=000002.parquet").schema_arrow.metadata
    assert meta[b"respmap.chunk"] == b"2"
    assert meta[b"respmap.first_point"] == b"600"
    assert meta[b"respmap.plan_points"] == b"2091"
    assert meta[b"respmap.spec_sha256"] == hashlib.sha256(spec.read_bytes()).hexdigest().encode()


def test_best_and_pareto_agree_with_a_brute_force_pandas_search(tmp_path):
    """respmap best against an independent search over the same map in pandas."""
    out = tmp_path / "res"
    spec = ROOT / "sweeps/comfort-b-c.toml"
    res = subprocess.run([BIN, "best", str(spec), "-o", str(out), "--minimize", "acc_wk_rms",
                          "--subject-to", "tyre_load_ratio<0.25", "--where", "layout=shen-isd",
                          "--pareto", "acc_wk_rms,travel_rms", "--pareto-out", str(tmp_path / "p.parquet")],
                         check=True, capture_output=True, text=True)
    df = pd.read_parquet(out / "comfort-b-c" / "rms.parquet")
    ok = df[(df["status"] == "ok") & (df["layout"] == "shen-isd") & (df["tyre_load_ratio"] < 0.25)]
    want = ok.sort_values(["acc_wk_rms", "point"]).iloc[0]
    assert f"the best is point {int(want['point'])}:" in res.stdout, res.stdout

    front = pd.read_parquet(tmp_path / "p.parquet")
    objs = ["acc_wk_rms", "travel_rms"]
    pts = ok[objs].to_numpy()

    def dominated(v):
        return bool((((pts <= v).all(axis=1)) & ((pts < v).any(axis=1))).any())

    on_front = set(front["point"])
    for p, v in zip(ok["point"], pts):
        assert dominated(v) == (p not in on_front), p
    assert list(front["acc_wk_rms"]) == sorted(front["acc_wk_rms"])
    meta = pq.ParquetFile(tmp_path / "p.parquet").schema_arrow.metadata
    assert meta[b"respmap.selection"].startswith(b"pareto acc_wk_rms,travel_rms")


def test_counts_stay_integers_in_every_read(tmp_path):
    """A failed point makes switches/sliding null, and a model without stops or lift-off leaves
    stop_hits/lift_offs null: the file's pandas metadata names them nullable Int64, so the plain
    pandas read keeps them integers (Int64 with <NA>), as the nullable read and Polars do."""
    spec = tmp_path / "f.toml"
    spec.write_text('name = "f"\n[model]\nb = 0.0\nc = 0.0\n[time]\n[sweep]\nk2 = [0.0, 1000.0]\n')
    out = tmp_path / "o"
    subprocess.run([BIN, "run", str(spec), "--quiet", "--out", str(out)], check=True)
    path = out / "f" / "time.parquet"
    plain = pd.read_parquet(path)
    assert (plain["status"] != "ok").sum() == 1
    for col in ["switches", "sliding", "stop_hits", "lift_offs"]:
        assert str(plain[col].dtype) == "Int64", (col, plain[col].dtype)
    assert plain["switches"].isna().sum() == 1 and plain["stop_hits"].isna().all()
    assert plain["zs_peak"].dtype == "float64"
    assert pl.read_parquet(path).schema["switches"] == pl.Int64
    nullable = pd.read_parquet(path, dtype_backend="numpy_nullable")
    assert str(nullable["switches"].dtype) == "Int64"
    assert nullable["switches"].isna().sum() == 1
    units = dict(kv.split("=") for kv in
                 pq.ParquetFile(path).schema_arrow.metadata[b"respmap.units"].decode().split(";"))
    assert units["zs_peak"] == "m" and units["k2"] == "N/m" and units["switches"] == "count"


def test_plot_refuses_empty_and_damaged_maps_without_a_panic(tmp_path):
    """A map with no rows, with NaN in a row whose status is ok, or in a codec respmap does not
    read, is an exit-2 error naming the file, not a panic (exit 101)."""
    spec = tmp_path / "bk.toml"
    spec.write_text('name = "bk"\n[time]\nduration = 1.0\n[sweep]\nb = [220.0, 500.0]\nk2 = [1e4, 2e4]\n')
    subprocess.run([BIN, "run", str(spec), "--quiet", "--out", str(tmp_path / "o")], check=True)
    table = pq.read_table(tmp_path / "o" / "bk" / "time.parquet")
    empty = tmp_path / "empty.parquet"
    pq.write_table(table.slice(0, 0), empty, compression="zstd")
    import pyarrow as pa
    col = table.schema.get_field_index("zs_peak")
    values = table.column(col).to_pylist()
    values[0] = float("nan")  # a NaN, not a null
    damaged_table = table.set_column(col, table.schema.field(col), pa.array(values, pa.float64()))
    damaged = tmp_path / "damaged.parquet"
    pq.write_table(damaged_table, damaged, compression="zstd")
    gzip = tmp_path / "gzip.parquet"
    pq.write_table(table, gzip, compression="gzip")
    for f, needle in [(empty, "the map has no rows"), (damaged, "zs_peak is NaN in row 0"),
                      (gzip, "is compressed with a codec respmap does not read")]:
        res = subprocess.run([BIN, "plot", "map", str(f), "--x", "b", "--y", "k2", "--z", "zs_peak",
                              "--out", str(tmp_path / "x.png")],
                             capture_output=True, text=True)
        assert res.returncode == 2, (f, res.returncode, res.stderr)
        assert needle in res.stderr, res.stderr
    # The same map rewritten by pyarrow with its default codec (Snappy) still plots.
    snappy = tmp_path / "snappy.parquet"
    pq.write_table(table, snappy)
    res = subprocess.run([BIN, "plot", "map", str(snappy), "--x", "b", "--y", "k2", "--z", "zs_peak",
                          "--out", str(tmp_path / "s.png")], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr


def test_a_profile_written_by_pandas_and_polars_runs(tmp_path):
    """A road profile as the engineer's own tools write it: Parquet from pandas (Snappy, its
    default) and from Polars (ZSTD), and a CSV from pandas, all give the same map as the
    shipped CSV they were read from."""
    road = pd.read_csv(ROOT / "sweeps/measured-road.csv", float_precision="round_trip")
    road.to_parquet(tmp_path / "road-pandas.parquet")
    assert pq.ParquetFile(tmp_path / "road-pandas.parquet").metadata.row_group(0).column(0).compression == "SNAPPY"
    pl.from_pandas(road).write_parquet(tmp_path / "road-polars.parquet")
    road.to_csv(tmp_path / "road-pandas.csv", index=False)
    maps = {}
    for name in ["road-pandas.parquet", "road-polars.parquet", "road-pandas.csv", str(ROOT / "sweeps/measured-road.csv")]:
        spec = tmp_path / "p.toml"
        spec.write_text(
            'name = "p"\n[control]\nlaw = "on-off"\n[road]\nkind = "profile"\n'
            f'file = "{name}"\nspeed = 15.0\n[time]\nduration = 3.0\n[sweep]\nb = [0.0, 500.0]\n'
        )
        out = tmp_path / ("out-" + pathlib.Path(name).name)
        subprocess.run([BIN, "run", str(spec), "--quiet", "--out", str(out)], check=True)
        df = pd.read_parquet(out / "p" / "time.parquet")
        assert (df["status"] == "ok").all()
        maps[name] = df[["zs_peak", "acc_rms", "travel_peak", "tyre_force_rms", "switches"]]
    first = next(iter(maps.values()))
    for name, df in maps.items():
        pd.testing.assert_frame_equal(df, first, check_exact=True, obj=name)
