"""respmap from Python: response maps of vehicle suspensions with an inerter.

Every function runs respmap's own commands in-process (the CLI's code paths, so a map written
from Python has the CLI's bytes), without the GIL, on respmap's worker pool. Bad input raises
:class:`SpecError` (a ``ValueError``) whose ``key`` names the spec key or argument; unreadable
or unwritable files raise ``OSError``; Ctrl-C raises ``KeyboardInterrupt`` within a second and
leaves no temporary file behind.

A spec is a path to a TOML file, a TOML string or a dict (the TOML's tables as nested dicts,
``[[chart]]`` as a list of dicts). A relative ``[road] file`` in a dict or string spec is
relative to the current directory; in a spec file, to the file's folder.

    >>> import respmap
    >>> maps = respmap.run({"name": "demo", "control": {"law": "on-off"},
    ...                     "time": {"duration": 5.0},
    ...                     "sweep": {"b": {"start": 0.0, "stop": 1000.0, "steps": 11}}})
    >>> maps["time"].sort("zs_peak").head(3)
"""
from __future__ import annotations

import os
import pathlib
import sys
import tempfile
from typing import Any, Callable, Iterable, Mapping, Optional, Union

import polars as pl

from . import _respmap
from ._respmap import SpecError

__all__ = ["run", "plan", "simulate", "optimize", "read", "units", "SpecError", "Maps"]
__version__ = _respmap.__version__
ENGINE_VERSION = _respmap.ENGINE_VERSION

Spec = Union[str, "os.PathLike[str]", Mapping[str, Any]]


class Maps(dict):
    """The maps of a run, keyed by file stem (``"time"``, ``"frequency"``,
    ``"frequency_curves"``, ``"rms"``), each a ``polars.DataFrame``; ``units[stem]`` maps each
    column with a unit to it (the file's ``respmap.units``)."""

    def __init__(self) -> None:
        super().__init__()
        self.units: dict[str, dict[str, str]] = {}


def _is_path(spec: Any) -> bool:
    if isinstance(spec, os.PathLike):
        return True
    return isinstance(spec, str) and "\n" not in spec and "=" not in spec


def _with_absolute_road_file(d: Mapping[str, Any]) -> dict:
    d = dict(d)
    road = d.get("road")
    if isinstance(road, Mapping) and isinstance(road.get("file"), str):
        road = dict(road)
        road["file"] = os.path.abspath(road["file"])
        d["road"] = road
    return d


def _spec_file(spec: Spec, work: pathlib.Path) -> str:
    """A path to the spec as a file: the file given, else one written under ``work``."""
    if _is_path(spec):
        return os.fspath(spec)
    if isinstance(spec, Mapping):
        text = _respmap.toml_of(_with_absolute_road_file(spec))
    elif isinstance(spec, str):
        text = spec
        if sys.version_info >= (3, 11):
            import tomllib

            try:
                parsed = tomllib.loads(spec)
            except tomllib.TOMLDecodeError:
                parsed = None  # respmap's own parse names the line
            if parsed is not None and isinstance(parsed.get("road"), dict) and "file" in parsed["road"]:
                text = _respmap.toml_of(_with_absolute_road_file(parsed))
    else:
        err = SpecError(f"spec: a path, a TOML string or a dict, not {type(spec).__name__}")
        err.key = "spec"
        raise err
    path = work / "spec.toml"
    path.write_text(text)
    return str(path)


class _Progress:
    """A bar over the points: tqdm's (terminal or notebook) where tqdm is installed, else a
    line rewritten on a terminal's stderr, else nothing."""

    def __init__(self, total: int, name: str, show: bool) -> None:
        self.total, self.bar, self.line = total, None, False
        if not show:
            return
        try:
            from tqdm.auto import tqdm

            self.bar = tqdm(total=total, desc=name, unit="pt")
        except ImportError:
            self.line = sys.stderr.isatty()
        self.name = name

    def __call__(self, done: int) -> None:
        if self.bar is not None:
            self.bar.update(done - self.bar.n)
        elif self.line:
            sys.stderr.write(f"\r{self.name}: {done}/{self.total} points")
            sys.stderr.flush()

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
        elif self.line:
            sys.stderr.write("\n")


def _units_of_file(path: Union[str, os.PathLike]) -> dict[str, str]:
    import pyarrow.parquet as pq

    meta = pq.read_schema(path).metadata or {}
    text = meta.get(b"respmap.units", b"").decode()
    return dict(kv.split("=", 1) for kv in text.split(";") if "=" in kv)


def read(path: Union[str, os.PathLike]) -> pl.DataFrame:
    """A respmap Parquet file (a map, optimum, Pareto set or time history) as a DataFrame;
    its units are :func:`units` of the same path."""
    return pl.read_parquet(path)


def units(source: Union[str, os.PathLike, Maps], stem: Optional[str] = None) -> dict[str, str]:
    """The unit of each column that has one (``{"zs_peak": "m", …}``): of a respmap Parquet
    file, or of map ``stem`` of a :class:`Maps`."""
    if isinstance(source, Maps):
        if stem is None:
            if len(source.units) != 1:
                raise ValueError(f"name the map: one of {', '.join(source.units)}")
            stem = next(iter(source.units))
        return dict(source.units[stem])
    return _units_of_file(source)


def plan(spec: Spec) -> dict:
    """The checked plan, without running: ``points`` (the grid's size), ``axes`` (key,
    spacing, len, values), ``jobs`` (the files a run writes), ``estimate`` (core_seconds,
    fixed_seconds, bytes) and ``text`` (what ``respmap plan`` prints)."""
    with tempfile.TemporaryDirectory(prefix="respmap-") as work:
        return _respmap.plan(_spec_file(spec, pathlib.Path(work)))


def _read_all(files: Iterable[pathlib.Path]) -> Maps:
    maps = Maps()
    for f in files:
        maps[f.stem] = pl.read_parquet(f)
        maps.units[f.stem] = _units_of_file(f)
    return maps


def run(
    spec: Spec,
    *,
    out: Union[str, os.PathLike, None] = None,
    threads: Optional[int] = None,
    progress: bool = True,
) -> Maps:
    """Runs every grid point of ``spec`` and returns its maps by file stem. With ``out`` the
    files are also written to ``<out>/<name>/`` exactly as ``respmap run SPEC -o OUT`` writes
    them (the same bytes); without it they go to a temporary folder that is removed."""
    with tempfile.TemporaryDirectory(prefix="respmap-") as work:
        work = pathlib.Path(work)
        path = _spec_file(spec, work)
        p = _respmap.plan(path)
        dest = pathlib.Path(out) if out is not None else work / "out"
        bar = _Progress(p["points"], p["name"], progress)
        try:
            jobs = ["-j", str(threads)] if threads is not None else []
            _respmap.cli(["run", path, "-o", str(dest), "-q", *jobs], threads, bar)
        finally:
            bar.close()
        return _read_all(dest / p["name"] / f"{stem}.parquet" for stem in p["jobs"])


def simulate(
    spec: Spec,
    point: Union[int, Mapping[str, Any]] = 0,
    *,
    dt_out: float = 0.001,
    realisation: Optional[int] = None,
) -> pl.DataFrame:
    """One time history (t, z_s, z_u, …, sampled every ``dt_out`` s): of grid point ``point``
    of the spec's sweep (an index), or of its base point with ``{key: value}`` overrides (a
    model parameter, layout, law, sensor, height or duration), as ``respmap simulate --set``."""
    with tempfile.TemporaryDirectory(prefix="respmap-") as work:
        work = pathlib.Path(work)
        path = _spec_file(spec, work)
        if isinstance(point, Mapping):
            sets = dict(point)
        elif isinstance(point, int) and not isinstance(point, bool):
            sets = _respmap.point(path, point)
        else:
            err = SpecError(f"point: a grid point index or a dict of values, not {point!r}")
            err.key = "point"
            raise err
        args = ["simulate", path, "--dt-out", repr(float(dt_out)), "-o", str(work / "history.parquet")]
        for k, v in sets.items():
            v = ("true" if v else "false") if isinstance(v, bool) else v
            args += ["--set", f"{k}={v}"]
        if realisation is not None:
            args += ["--realisation", str(realisation)]
        _respmap.cli(args, 1, None)
        return pl.read_parquet(work / "history.parquet")


def optimize(
    spec: Spec,
    *,
    minimize: Optional[str] = None,
    maximize: Optional[str] = None,
    subject_to: Iterable[str] = (),
    over: Iterable[str] = (),
    starts: int = 3,
    map: Optional[str] = None,
    max_evaluations: Optional[int] = None,
    pareto: Optional[Iterable[str]] = None,
    points: Optional[int] = None,
    gradient: bool = False,
    method: Optional[str] = None,
    out: Union[str, os.PathLike, None] = None,
    threads: Optional[int] = None,
) -> pl.DataFrame:
    """The constrained optimum between grid points, as ``respmap optimize``: one row per
    start (the job's row at the answer, ``start_point``, ``objective``, ``start_objective``,
    ``feasible``, ``converged``, ``evaluations``, ``stop``; docs/optimize.md). ``subject_to``
    holds bounds such as ``"travel_rms<=0.011"``. With ``pareto=("A", "B")`` (instead of
    ``minimize``) the front refined at ``points`` levels of B, one row per level with its
    ``epsilon`` (``pareto.parquet``). ``gradient=True`` adds the exact sensitivities
    ``d{metric}_d{p}`` at each answer (the ``[rms]`` job, the linear frequency peaks);
    ``method="slsqp"`` searches on them (default ``"cobyla"``). With ``out`` the map and the result are kept under
    ``<out>/<name>/`` (a current map there is reused)."""
    with tempfile.TemporaryDirectory(prefix="respmap-") as work:
        work = pathlib.Path(work)
        path = _spec_file(spec, work)
        name = _respmap.plan(path)["name"]
        dest = pathlib.Path(out) if out is not None else work / "out"
        args = ["optimize", path, "-o", str(dest), "--starts", str(starts)]
        if minimize is not None:
            args += ["--minimize", minimize]
        if maximize is not None:
            args += ["--maximize", maximize]
        for b in [subject_to] if isinstance(subject_to, str) else subject_to:
            args += ["--subject-to", b]
        over = [over] if isinstance(over, str) else list(over)
        if over:
            args += ["--over", ",".join(over)]
        if map is not None:
            args += ["--map", map]
        if max_evaluations is not None:
            args += ["--max-evaluations", str(max_evaluations)]
        if pareto is not None:
            args += ["--pareto", ",".join([pareto] if isinstance(pareto, str) else pareto)]
        if points is not None:
            args += ["--points", str(points)]
        if gradient:
            args += ["--gradient"]
        if method is not None:
            args += ["--method", method]
        if threads is not None:
            args += ["-j", str(threads)]
        with open(os.devnull, "w") as quiet:
            # The CLI's report goes to standard output; from Python the rows are the answer.
            saved = os.dup(1)
            try:
                sys.stdout.flush()
                os.dup2(quiet.fileno(), 1)
                _respmap.cli(args, threads, None)
            finally:
                os.dup2(saved, 1)
                os.close(saved)
        return pl.read_parquet(dest / name / ("pareto.parquet" if pareto is not None else "optimum.parquet"))
