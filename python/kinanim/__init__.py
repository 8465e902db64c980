"""kinanim from Python: the program's own pipeline on trials as numpy arrays.

    import kinanim
    trial = kinanim.read("trial_001.csv")          # Trial: markers, (frames, 3) arrays in metres
    a = kinanim.analyze(trial, filter="auto")       # dict: the fields of `kinanim analyze --json`
    a["joints"][0]["alpha_deg"]                     # numpy array, one value per frame
    c = kinanim.coord(["session/"], block=30)       # dict: `kinanim coord --json`

Every number is the program's: `analyze` and `coord` run the same library (kinanim-pipeline) and
return the same fields and units as the command's `--json` (degrees where the name says
`_deg`). Per-frame series — one value per frame, or one vector per frame — come as float64
numpy arrays, `(frames,)` or `(frames, k)` (NaN where the JSON has null); other values are
plain Python values (a plane's `normal` is a list). Bad input raises `kinanim.InputError` (a `ValueError`) naming
the file and the place.
"""

from __future__ import annotations

import json as _json
import os as _os
from typing import Any as _Any, Optional as _Optional, Sequence as _Sequence, Tuple as _Tuple, Union as _Union

import numpy as _np

from ._kinanim import InputError, Trial, __version__, read, write
from . import _kinanim

__all__ = ["InputError", "Trial", "read", "write", "analyze", "coord", "to_pandas", "__version__"]

_PathLike = _Union[str, "_os.PathLike[str]"]


def _is_number(v: _Any) -> bool:
    return v is None or (isinstance(v, (int, float)) and not isinstance(v, bool))


def _series(v: _Any, frames: int) -> _Any:
    """The JSON values with one value per frame (a list of `frames` numbers or nulls) as float64
    arrays, and one vector per frame (`frames` lists of equal length, or nulls) as
    `(frames, k)` arrays; NaN for null. Everything else stays as the JSON has it."""
    if isinstance(v, dict):
        return {k: _series(x, frames) for k, x in v.items()}
    if isinstance(v, list):
        if frames > 0 and len(v) == frames:
            if all(_is_number(x) for x in v):
                return _np.array([_np.nan if x is None else float(x) for x in v], dtype=_np.float64)
            rows = [x for x in v if x is not None]
            if rows and all(isinstance(x, list) and all(_is_number(y) for y in x) for x in rows):
                width = {len(x) for x in rows}
                if len(width) == 1:
                    (k,) = width
                    return _np.array(
                        [[_np.nan] * k if x is None else [_np.nan if y is None else float(y) for y in x] for x in v],
                        dtype=_np.float64,
                    )
        return [_series(x, frames) for x in v]
    return v


def _counts(**values: int) -> None:
    """Whole numbers that must not be negative, refused as the command refuses them."""
    for name, v in values.items():
        if isinstance(v, bool) or not isinstance(v, int) or v < 0:
            raise InputError(f"{name} = {v!r}: expected a whole number >= 0")


def analyze(
    trial_or_path: _Union[Trial, _PathLike],
    *,
    model: str = "auto",
    filter: str = "none",
    max_gap: int = 0,
    plane: str = "auto",
    release_method: _Optional[str] = None,
    side: _Optional[str] = None,
    rate_hz: _Optional[float] = None,
    units: _Optional[str] = None,
    target: _Optional[_Tuple[float, float]] = None,
) -> dict:
    """Analyses a trial as `kinanim analyze --json` does, with the command's option names.

    model: "auto", "arm5", "ball" or a TOML model file; filter: "none", "auto", "gcv" or a
    cutoff in Hz ("6"); max_gap: frames of gap to fill; plane: "auto", "H,V" or "fit";
    release_method: "paper", "fit" or "finger"; side: "left" or "right"; target: (x, y) metres.
    """
    if not isinstance(trial_or_path, Trial):
        trial_or_path = _os.fspath(trial_or_path)
    _counts(max_gap=max_gap)
    text = _kinanim.analyze_json(
        trial_or_path,
        model=model,
        filter=str(filter),
        max_gap=max_gap,
        plane=plane,
        release_method=release_method,
        side=side,
        rate_hz=rate_hz,
        units=units,
        target=target,
    )
    report = _json.loads(text)
    return _series(report, int(report.get("frames") or 0))


def coord(
    paths: _Union[_PathLike, _Sequence[_PathLike]],
    *,
    block: int = 30,
    permutations: int = 1000,
    seed: int = 1,
    bootstrap: int = 1000,
    hold_x: str = "own",
    variables: _Union[str, _Sequence[str]] = "speed,angle,height",
    model: str = "auto",
    filter: str = "none",
    max_gap: int = 0,
    target: _Optional[_Tuple[float, float]] = None,
) -> dict:
    """The coordination of release variables per block, as `kinanim coord --json` gives it."""
    if isinstance(paths, (str, _os.PathLike)):
        paths = [paths]
    if not isinstance(variables, str):
        variables = ",".join(variables)
    _counts(block=block, permutations=permutations, seed=seed, bootstrap=bootstrap, max_gap=max_gap)
    text = _kinanim.coord_json(
        [_os.fspath(p) for p in paths],
        block=block,
        permutations=permutations,
        seed=seed,
        bootstrap=bootstrap,
        hold_x=hold_x,
        variables=variables,
        model=model,
        filter=str(filter),
        max_gap=max_gap,
        target=target,
    )
    return _json.loads(text)


def to_pandas(trial: Trial):
    """The trial as a pandas DataFrame: one row per frame (indexed by frame number), columns
    `time_s` and `<marker>_x`, `_y`, `_z` in metres. Needs pandas."""
    try:
        import pandas as pd
    except ImportError as e:  # pragma: no cover - depends on the environment
        raise ImportError("kinanim.to_pandas needs pandas (pip install pandas)") from e
    columns = {"time_s": trial.time_s}
    for name in trial.markers:
        p = trial.positions(name)
        for k, axis in enumerate("xyz"):
            columns[f"{name}_{axis}"] = p[:, k]
    return pd.DataFrame(columns, index=pd.Index(trial.frame_numbers, name="frame"))


Trial.to_pandas = to_pandas  # type: ignore[attr-defined]
