"""Trajectory tables for identification: read, check, and cut into days.

The columns are those of the ``trajectories.parquet`` lbcx logs for every run: the zone
temperatures ``T_1..T_5`` at the start of each 5-minute step (C), the actions applied during it
(``m_1..m_5`` in kg/s, ``T_supply`` in C) and the exogenous inputs (``T_oa`` in C,
``Q_solar_1..5`` in kW).  A run on a plant with noisy sensors (``plant.sensor_k``) logs their readings
beside the true temperatures (``T_1_sensor..T_5_sensor``); a fit reads those, as a building's would.
Time is either a ``timestamp`` column or lbcx's ``date`` and ``time``.
Each day is one segment: a transition is a pair of consecutive 5-minute rows of the same day
(lbcx's simulated days each start from their own initial temperatures).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from lbcx.building.physics import ACTION_NAMES, EXO_NAMES, N_ZONES
from lbcx.inputs.fetch import DataError
from lbcx.inputs.series import EXO_RANGES

TEMP_NAMES = tuple(f"T_{z + 1}" for z in range(N_ZONES))
#: What noisy sensors read of the zone temperatures, logged beside the true ones: a fit uses these if present.
SENSOR_NAMES = tuple(f"{t}_sensor" for t in TEMP_NAMES)
COLUMNS = (*TEMP_NAMES, *ACTION_NAMES, *EXO_NAMES)
STEP = pd.Timedelta(minutes=5)
#: Plausible ranges of each kind of column, to catch wrong units (the message names the unit expected).
RANGES = {"T": (-10.0, 60.0, "C (in F or K?)"), "m": (0.0, 20.0, "kg/s"), "T_supply": (0.0, 40.0, "C (in F?)"),
          "T_oa": EXO_RANGES["T_oa"], "Q_solar": EXO_RANGES["Q_solar"]}


@dataclass(frozen=True)
class Trajectories:
    """Days of operating data: ``T`` ``[D, N, 5]`` at the start of each step, ``u`` ``[D, N, 6]`` and
    ``w`` ``[D, N, 6]`` during it; every day has the same ``N`` consecutive steps."""

    days: tuple[str, ...]
    T: np.ndarray
    u: np.ndarray
    w: np.ndarray
    source: str

    @property
    def n_days(self) -> int:
        return len(self.days)

    @staticmethod
    def concat(parts: Sequence[Trajectories], source: str) -> Trajectories:
        """The days of ``parts``, in order, as one table."""
        return Trajectories(tuple(d for p in parts for d in p.days), np.concatenate([p.T for p in parts]),
                            np.concatenate([p.u for p in parts]), np.concatenate([p.w for p in parts]), source)

    def subset(self, idx: list[int] | np.ndarray | slice) -> Trajectories:
        idx = np.arange(self.n_days)[idx]
        return Trajectories(tuple(self.days[i] for i in idx), self.T[idx], self.u[idx], self.w[idx], self.source)


def _kind(col: str) -> str:
    if col in TEMP_NAMES or col in SENSOR_NAMES:
        return "T"
    if col.startswith("m_"):
        return "m"
    return "Q_solar" if col.startswith("Q_solar") else col


def from_frame(df: pd.DataFrame, source: str) -> Trajectories:
    """Check a trajectory table and cut it into days (one short error naming ``source`` and the column)."""
    if "timestamp" in df.columns:
        stamps = pd.to_datetime(df["timestamp"], errors="coerce")
    elif {"date", "time"} <= set(df.columns):
        stamps = pd.to_datetime(df["date"].astype(str) + " " + df["time"].astype(str), errors="coerce")
    else:
        raise DataError(f"{source}: no column 'timestamp' (or 'date' and 'time') to order the rows by")
    if stamps.isna().any():
        raise DataError(f"{source}: column 'timestamp' is not a time at row {int(stamps.isna().to_numpy().argmax())}")
    for col in COLUMNS:
        if col not in df.columns:
            raise DataError(f"{source}: column {col!r} missing (have {list(df.columns)})")
    some = [c for c in SENSOR_NAMES if c in df.columns]
    if some and len(some) < len(SENSOR_NAMES):
        missing = [c for c in SENSOR_NAMES if c not in df.columns]
        raise DataError(f"{source}: sensor columns {missing} missing beside {some} (give all five or none)")
    temps = SENSOR_NAMES if some else TEMP_NAMES
    values = {}
    for col in (*temps, *ACTION_NAMES, *EXO_NAMES):
        v = pd.to_numeric(df[col], errors="coerce").to_numpy(dtype=float)
        if not np.isfinite(v).all():
            raise DataError(f"{source}: column {col!r} has missing or non-numeric values "
                            f"(first at {stamps.iloc[int((~np.isfinite(v)).argmax())]})")
        lo, hi, unit = RANGES[_kind(col)]
        bad = (v < lo) | (v > hi)
        if bad.any():
            i = int(bad.argmax())
            raise DataError(f"{source}: column {col!r} is {v[i]:g} at {stamps.iloc[i]}, outside {lo:g}..{hi:g}: "
                            f"expected {unit}")
        values[col] = v
    stamps = stamps.reset_index(drop=True)
    step = stamps.diff().iloc[1:]
    if (step <= pd.Timedelta(0)).any():
        i = int((step <= pd.Timedelta(0)).to_numpy().argmax()) + 1
        raise DataError(f"{source}: rows not in time order: {stamps[i]} follows {stamps[i - 1]}; sort them by time")
    dates = stamps.dt.strftime("%Y-%m-%d")
    counts = dates.value_counts(sort=False)
    n = int(counts.max())
    for day, rows in counts.items():
        day_stamps = stamps[(dates == day).to_numpy()]
        gaps = (day_stamps.diff().iloc[1:] != STEP).to_numpy()
        if gaps.any():
            at = day_stamps.iloc[gaps.argmax() + 1]
            raise DataError(f"{source}: day {day} has a gap in its 5-minute steps at {at}")
        if rows != n:
            raise DataError(f"{source}: day {day} has {rows} steps where another has {n}; give every day the same "
                            "hours")
    if n < 2:
        raise DataError(f"{source}: a day needs at least two steps to give a transition")
    D = len(counts)

    def block(cols: tuple[str, ...]) -> np.ndarray:
        return np.stack([values[c] for c in cols], axis=-1).reshape(D, n, len(cols))

    return Trajectories(tuple(counts.index), block(temps), block(ACTION_NAMES), block(EXO_NAMES), source)


def load_trajectories(source: str | os.PathLike) -> Trajectories:
    """A trajectory table from a CSV or parquet file, or from the ``trajectories.parquet`` of an MLflow run
    (its run id, in the store in use)."""
    path = Path(source).expanduser()
    if path.suffix.lower() in (".csv", ".parquet", ".pq"):
        if not path.is_file():
            raise DataError(f"{path}: file not found")
        try:
            df = pd.read_csv(path) if path.suffix.lower() == ".csv" else pd.read_parquet(path)
        except (ValueError, OSError) as err:  # pandas' and pyarrow's errors for an empty or unreadable file
            raise DataError(f"{path}: not a readable {path.suffix.lower()[1:]} table ({type(err).__name__}: "
                            f"{err})") from err
        return from_frame(df, str(path))
    import mlflow

    try:
        local = mlflow.artifacts.download_artifacts(run_id=str(source), artifact_path="trajectories.parquet")
    except Exception as err:  # mlflow raises several types for a missing run or artifact
        raise DataError(f"{source}: neither a .csv/.parquet file nor a run with trajectories.parquet in the "
                        f"MLflow store ({err})") from err
    return from_frame(pd.read_parquet(local), f"run {source}")
