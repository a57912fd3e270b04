"""Reading and validating the 5-minute time series: prices, comfort band, exogenous inputs.

Every check raises one :class:`~lbcx.data.fetch.DataError` that names the file
and, where it applies, the column, so a user holding their own data knows what
to fix.
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from lbcx.building.physics import EXO_NAMES
from lbcx.data.fetch import DataError

STEP = pd.Timedelta(minutes=5)
STEPS_PER_DAY = 288


def read_5min_csv(path: str | os.PathLike, columns: Sequence[str]) -> pd.DataFrame:
    """Read a CSV whose first column is a 5-minute DatetimeIndex and check it.

    Checks, each with its own message: the file exists and parses, every
    required column is there, no value is missing, the index is strictly
    increasing with a 5-minute step and no gaps.
    """
    path = Path(path)
    if not path.is_file():
        raise DataError(f"{path}: file not found")
    try:
        df = pd.read_csv(path, index_col=0)
    except Exception as err:
        raise DataError(f"{path}: cannot be read as CSV ({err})") from err
    try:
        df.index = pd.DatetimeIndex(pd.to_datetime(df.index))
    except Exception as err:
        raise DataError(f"{path}: first column must hold timestamps ({err})") from err
    for col in columns:
        if col not in df.columns:
            raise DataError(f"{path}: column {col!r} missing (have {list(df.columns)})")
    df = df[list(columns)]
    for col in columns:
        values = pd.to_numeric(df[col], errors="coerce")
        bad = values.isna()
        if bad.any():
            raise DataError(
                f"{path}: column {col!r} has {int(bad.sum())} missing or non-numeric values "
                f"(first at {df.index[bad.to_numpy().argmax()]})"
            )
        df[col] = values.astype(float)
    if len(df) < 2:
        raise DataError(f"{path}: fewer than two rows")
    diffs = df.index.to_series().diff().iloc[1:]
    wrong = diffs != STEP
    if wrong.any():
        i = int(np.argmax(wrong.to_numpy()))
        before, after, delta = df.index[i], df.index[i + 1], diffs.iloc[i]
        kind = "gap" if delta > STEP and delta % STEP == pd.Timedelta(0) else "step"
        raise DataError(
            f"{path}: index {kind} of {delta} between {before} and {after}; "
            "expected a regular 5-minute step"
        )
    return df


def day_block(df: pd.DataFrame, day: pd.Timestamp, path: str | os.PathLike, what: str) -> pd.DataFrame:
    """The 288 rows of one day (00:00 to 23:55), or a clear error."""
    start = pd.Timestamp(day).normalize()
    block = df.loc[start : start + pd.Timedelta(days=1) - STEP]
    if len(block) != STEPS_PER_DAY:
        raise DataError(
            f"{path}: {what} covers {len(block)} of the {STEPS_PER_DAY} steps of {start.date()}; "
            f"the file spans {df.index[0]} to {df.index[-1]}, too few days for the selection"
        )
    return block


def stack_days(df: pd.DataFrame, days: Iterable[pd.Timestamp], path: str | os.PathLike,
               what: str) -> np.ndarray:
    """Array ``[n_days, 288, n_columns]`` of the given days."""
    return np.stack([day_block(df, d, path, what).to_numpy() for d in days])


def load_prices(path: str | os.PathLike) -> pd.DataFrame:
    """The upstream ``real_time_price.csv``: DAP and RTP in cents/kWh."""
    return read_5min_csv(path, ("DAP", "RTP"))


def load_comfort_band(path: str | os.PathLike) -> tuple[np.ndarray, np.ndarray]:
    """``(lo, hi)`` arrays of 288 steps from ``comfort-band.csv`` (one day)."""
    df = read_5min_csv(path, ("comfort_min", "comfort_max"))
    if len(df) < STEPS_PER_DAY:
        raise DataError(f"{path}: {len(df)} rows, expected {STEPS_PER_DAY} (one day)")
    lo = df["comfort_min"].to_numpy()[:STEPS_PER_DAY]
    hi = df["comfort_max"].to_numpy()[:STEPS_PER_DAY]
    if np.any(lo > hi):
        raise DataError(f"{path}: column 'comfort_min' exceeds 'comfort_max' at some step")
    return lo, hi


#: Plausible ranges of the exogenous columns in the model's units: outdoor air in C, heat gain per
#: zone in kW (the generated Greensboro and Miami peaks are 2-6 kW).  Outside them the file is
#: almost surely in other units (F, W), and every cost computed from it would be meaningless.
EXO_RANGES = {"T_oa": (-60.0, 60.0, "C (in F?)"), "Q_solar": (-50.0, 100.0, "kW (in W?)")}


def load_exogenous(path: str | os.PathLike) -> pd.DataFrame:
    """A user or generated exogenous file in the upstream schema (T_oa, Q_solar_1..5), in the model's units."""
    df = read_5min_csv(path, EXO_NAMES)
    for col in EXO_NAMES:
        lo, hi, unit = EXO_RANGES["T_oa" if col == "T_oa" else "Q_solar"]
        bad = (df[col] < lo) | (df[col] > hi)
        if bad.any():
            at = df.index[bad.to_numpy().argmax()]
            raise DataError(f"{path}: column {col!r} is {df.loc[at, col]:g} at {at}, outside {lo:g}..{hi:g}: "
                            f"expected {unit}")
    return df
