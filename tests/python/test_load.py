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
REF = json.loads((ROOT.parent / "shared/reference/step.json").read_text())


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
