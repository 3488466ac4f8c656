"""heavylift from Python: the model algorithms on numpy arrays, the thesis experiments and
their sweeps as dicts, recorded series as numpy arrays.

    >>> import heavylift as hl
    >>> m = hl.Model("heavy-lift-light")
    >>> q = [0.0, -1.2, 1.1, 0.8, 0.5, 0.3]
    >>> m.fk(q)[:3, 3]                       # endpoint position in the base frame, m
    >>> r = hl.run("force-impact")           # the same dict as `heavylift run --json`
    >>> r["metrics"]["steady_contact_force_n"], r["units"]["steady_contact_force_n"]
    >>> s = r["series"]["force_impact"]      # column name -> numpy array
    >>> s["t_s"], s["contact_force_z_payload_n"]

Units are SI and every column and metric name carries its unit and frame (`_m`, `_n`,
`_base`, ...); `units` maps each metric to its unit. Bad input raises ValueError with the
message the CLI gives (including "did you mean" for a mistyped name or key).
"""

from __future__ import annotations

import csv
import json
import os
from typing import Any, Dict, Iterable, Mapping, Optional, Union

import numpy as np

from ._native import Model, experiments, show, sweepable
from . import _native

__all__ = [
    "Model",
    "experiments",
    "show",
    "run",
    "sweep",
    "sweepable",
    "load_series",
    "load_run",
]

PathLike = Union[str, "os.PathLike[str]"]


def _toml_value(v: Any) -> str:
    """A Python value as the TOML text `--set key=value` takes."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float, np.integer, np.floating)):
        return repr(float(v)) if isinstance(v, (float, np.floating)) else str(int(v))
    if isinstance(v, str):
        return v
    if isinstance(v, (list, tuple, np.ndarray)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise ValueError(f"cannot pass {v!r} ({type(v).__name__}) as a parameter value")


def _overrides(set: Optional[Mapping[str, Any]]) -> list:
    if set is None:
        return []
    if not isinstance(set, Mapping):
        raise ValueError("set= takes a dict {'dotted.key': value}")
    return [f"{k}={_toml_value(v)}" for k, v in set.items()]


def _columns(columns: Iterable[str], rows) -> Dict[str, np.ndarray]:
    columns = list(columns)
    a = np.asarray(rows, dtype=float).reshape(-1, len(columns))
    return {c: a[:, i].copy() for i, c in enumerate(columns)}


def run(name: str, set: Optional[Mapping[str, Any]] = None, out: Optional[PathLike] = None) -> dict:
    """Run experiment `name` (see `experiments()`) with parameters `set` ({"dotted.key":
    value}, the keys `heavylift show NAME` lists, as `--set`).

    Returns the dict of `heavylift run NAME --json` (`experiment`, `pass`, `metrics` name ->
    number or bool, `units` name -> unit, `checks`, `notes`) plus `series`: each recorded
    series as {column: numpy array}. `out` also writes the run's folder (CSVs, SVG plots,
    result.json, config.toml) as `heavylift run --out` does.
    """
    text, series = _native.run_json(name, _overrides(set), None if out is None else os.fspath(out))
    result = json.loads(text)
    result["series"] = {s: _columns(cols, rows) for s, cols, rows in series}
    return result


def sweep(
    name: str,
    trials: int = 20,
    seed: int = 0,
    jobs: int = 1,
    set: Optional[Mapping[str, Any]] = None,
) -> dict:
    """`trials` randomised trials of `name` (one of `sweepable()`) over its `[envelope]`,
    from `seed`, on `jobs` threads. Returns the dict of `heavylift sweep NAME --json`
    (success rate with its Wilson interval, failures by kind, percentiles, every trial)."""
    if isinstance(trials, bool) or int(trials) != trials or trials < 1:
        raise ValueError(f"trials = {trials!r}: a whole number >= 1")
    if isinstance(jobs, bool) or int(jobs) != jobs or jobs < 1:
        raise ValueError(f"jobs = {jobs!r}: a whole number >= 1")
    if isinstance(seed, bool) or int(seed) != seed or seed < 0:
        raise ValueError(f"seed = {seed!r}: a whole number >= 0")
    return json.loads(_native.sweep_json(name, int(trials), int(seed), int(jobs), _overrides(set)))


def load_series(path: PathLike) -> Dict[str, np.ndarray]:
    """A series CSV (as `heavylift run --out DIR` writes, or a log in the same shape) as
    {column: numpy array of float}. Reads a UTF-8 BOM, `,` `;` or tab separators and quoted
    headers; a value that is not a number raises ValueError naming its line and column."""
    with open(path, newline="", encoding="utf-8-sig") as f:
        text = f.read()
    lines = text.splitlines()
    if not lines:
        raise ValueError(f"{os.fspath(path)}: empty file")
    try:
        dialect = csv.Sniffer().sniff(lines[0], delimiters=",;\t")
    except csv.Error:
        dialect = csv.excel
    reader = csv.reader(lines, dialect)
    header = [h.strip() for h in next(reader)]
    rows = []
    for lineno, row in enumerate(reader, start=2):
        if not row or all(not c.strip() for c in row):
            continue
        if len(row) != len(header):
            raise ValueError(
                f"{os.fspath(path)}:{lineno}: {len(row)} fields, the header has {len(header)}"
            )
        try:
            rows.append([float(c) for c in row])
        except ValueError:
            bad = next(i for i, c in enumerate(row) if not _is_float(c))
            raise ValueError(
                f"{os.fspath(path)}:{lineno}: column `{header[bad]}`: `{row[bad]}` is not a number"
            ) from None
    return _columns(header, rows)


def _is_float(s: str) -> bool:
    try:
        float(s)
        return True
    except ValueError:
        return False


def load_run(folder: PathLike) -> dict:
    """A run folder written by `heavylift run --out DIR` (or `run(..., out=DIR)`): its
    result.json as a dict, with `series` {name: {column: numpy array}} from its CSVs."""
    folder = os.fspath(folder)
    with open(os.path.join(folder, "result.json"), encoding="utf-8") as f:
        result = json.load(f)
    result["series"] = {
        n[: -len(".csv")]: load_series(os.path.join(folder, n))
        for n in sorted(os.listdir(folder))
        if n.endswith(".csv")
    }
    return result
