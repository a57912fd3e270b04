"""Reading and validating the 5-minute time series: prices, comfort band, exogenous inputs.

Every check raises one :class:`~lbcx.inputs.fetch.DataError` that names the file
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
from lbcx.inputs.fetch import DataError

STEP = pd.Timedelta(minutes=5)
STEPS_PER_DAY = 288


def _has_offset(value: object) -> bool:
    """Whether one raw timestamp carries a UTC offset (``+00:00``, ``-05:00``, ``Z``)."""
    try:
        return pd.Timestamp(value).tzinfo is not None
    except (ValueError, TypeError):
        return False


def _parse_index(path: Path, raw: pd.Index) -> pd.DatetimeIndex:
    """The first column as a naive DatetimeIndex, or a clear error.

    Timestamps with a UTC offset are refused: every file is matched to the
    others and to the day selection by wall-clock time in local standard time,
    and an offset (or one that changes with daylight saving time) would either
    shift the data by hours or be silently dropped.
    """
    try:
        index = pd.to_datetime(raw)
        err = None
    except (ValueError, TypeError) as parse_err:  # pandas raises on offsets that change within the file
        index, err = None, parse_err
    if index is None or index.tz is not None:
        at = next((i for i, v in enumerate(raw) if _has_offset(v)), None)
        if at is not None:
            raise DataError(f"{path}: timestamp {raw[at]} (line {at + 2}) has a UTC offset; timestamps must be "
                            "local standard time without one, like 2020-07-01 00:00:00")
        raise DataError(f"{path}: first column must hold timestamps ({err})") from err
    return pd.DatetimeIndex(index)


def read_5min_csv(path: str | os.PathLike, columns: Sequence[str]) -> pd.DataFrame:
    """Read a CSV whose first column is a 5-minute DatetimeIndex and check it.

    Checks, each with its own message: the file exists and parses, timestamps
    carry no UTC offset, every required column is there, no value is missing,
    the index is strictly increasing (no repeated or out-of-order timestamp)
    with a 5-minute step and no gaps.  Line numbers in messages count the
    header as line 1.
    """
    path = Path(path)
    if not path.is_file():
        raise DataError(f"{path}: file not found")
    try:
        df = pd.read_csv(path, index_col=0)
    except Exception as err:
        raise DataError(f"{path}: cannot be read as CSV ({err})") from err
    df.index = _parse_index(path, df.index)
    empty = df.index.isna()
    if empty.any():
        raise DataError(f"{path}: first column is empty at line {int(empty.argmax()) + 2}; expected a timestamp")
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
    back = (diffs <= pd.Timedelta(0)).to_numpy()
    if back.any():  # before the step check, which would call a row out of order a gap
        i = int(np.argmax(back))
        before, after = df.index[i], df.index[i + 1]
        if before == after:
            raise DataError(f"{path}: timestamp {before} repeated (lines {i + 2} and {i + 3})")
        raise DataError(f"{path}: index not increasing: {after} (line {i + 3}) follows {before} (line {i + 2}); "
                        "sort the rows by time")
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


#: Plausible ranges ``(lo, hi, unit hint)`` of the exogenous columns in the model's units; outside them the file
#: is almost surely in other units (F, W) or scaled wrongly, and every cost computed from it would be meaningless.
#: T_oa: outdoor air in C, -60..60 covers every inhabited climate.
#: Q_solar_i: total heat gain of zone i in kW (solar through the glazing plus people, lighting, plug loads).  The
#: generated Greensboro and Miami inputs peak at 6.0 and 6.5 kW (zones of 67-150 m2, conf/building/small_office.yaml);
#: 25 kW is about 170 W/m2 on the largest zone (150 m2), 370 W/m2 on the smallest, beyond any office, so gains 10x
#: too large are refused.  The -5 kW floor leaves room for exports that net window heat loss against the gains
#: (a few hundred W per zone at summer temperatures).
EXO_RANGES = {"T_oa": (-60.0, 60.0, "C (in F?)"), "Q_solar": (-5.0, 25.0, "kW per zone (in W?)")}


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
