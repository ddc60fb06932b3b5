"""Typed interface of the respmap module (see __init__.py for the documentation)."""
import os
from typing import Any, Iterable, Mapping, Optional, Union

import polars as pl

__version__: str
ENGINE_VERSION: str

Spec = Union[str, os.PathLike[str], Mapping[str, Any]]

class SpecError(ValueError):
    """Bad input; ``key`` names the spec key or argument."""
    key: str

class Maps(dict[str, pl.DataFrame]):
    units: dict[str, dict[str, str]]

def run(
    spec: Spec,
    *,
    out: Union[str, os.PathLike[str], None] = ...,
    threads: Optional[int] = ...,
    progress: bool = ...,
) -> Maps: ...
def plan(spec: Spec) -> dict[str, Any]: ...
def simulate(
    spec: Spec,
    point: Union[int, Mapping[str, Any]] = ...,
    *,
    dt_out: float = ...,
    realisation: Optional[int] = ...,
) -> pl.DataFrame: ...
def optimize(
    spec: Spec,
    *,
    minimize: Optional[str] = ...,
    maximize: Optional[str] = ...,
    subject_to: Iterable[str] = ...,
    over: Iterable[str] = ...,
    starts: int = ...,
    map: Optional[str] = ...,
    max_evaluations: Optional[int] = ...,
    pareto: Optional[Iterable[str]] = ...,
    points: Optional[int] = ...,
    gradient: bool = ...,
    method: Optional[str] = ...,
    out: Union[str, os.PathLike[str], None] = ...,
    threads: Optional[int] = ...,
) -> pl.DataFrame: ...
def read(path: Union[str, os.PathLike[str]]) -> pl.DataFrame: ...
def units(source: Union[str, os.PathLike[str], Maps], stem: Optional[str] = ...) -> dict[str, str]: ...
