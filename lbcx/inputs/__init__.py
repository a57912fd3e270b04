"""Inputs of an experiment: the building model, prices, comfort band, exogenous days.

``load_inputs`` is the one entry point: it fetches the published files
(:mod:`lbcx.inputs.fetch`), generates or reads the exogenous inputs
(:mod:`lbcx.inputs.weather`, :mod:`lbcx.inputs.series`), validates everything and
returns an :class:`Inputs`.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from lbcx.building.physics import Building
from lbcx.inputs.fetch import DataError, cache_dir, fetch, file_sha256, load_model, safe_unpickle
from lbcx.inputs.series import STEPS_PER_DAY, load_comfort_band, load_exogenous, load_prices
from lbcx.inputs.weather import GainsModel, cached_exogenous

__all__ = ["DATA_PERIOD", "STEPS_PER_DAY", "DataError", "GainsModel", "Inputs", "fetch", "load_inputs", "safe_unpickle",
           "select_days"]


#: The days the inputs cover: a day before the price file (``forecast=persistence``) to its end.
DATA_PERIOD = ("2020-06-30", "2020-09-01")


@dataclass(frozen=True)
class Inputs:
    """Everything read from disk, validated, before any experiment runs."""

    building: Building
    prices: pd.DataFrame
    exogenous: pd.DataFrame
    exogenous_path: Path
    band_lo: np.ndarray
    band_hi: np.ndarray
    #: sha256 of the exogenous file, taken when it was read: runs are keyed on it (lbcx.tracking).
    exogenous_sha256: str


def load_inputs(
    gains: GainsModel | None = None,
    exogenous_csv: str | os.PathLike | None = None,
    building_overrides: Mapping[str, Any] | None = None,
    data_dir: str | os.PathLike | None = None,
    period: tuple[str, str] = DATA_PERIOD,
    model_file: str | os.PathLike | None = None,
) -> Inputs:
    """Load the building, prices, band and exogenous inputs.

    ``exogenous_csv`` (a file in the upstream schema) wins over the generated
    TMY inputs of ``gains``; generated inputs are cached in the ``data/``
    folder so that runs and plots read the same numbers.  The generated
    ``period`` starts a day before the price file, so that the first training
    day has a previous day (``forecast=persistence``).
    """
    model = load_model(Path(model_file).expanduser() if model_file else fetch("models.p", data_dir))
    building = Building.from_model(model, **dict(building_overrides or {}))
    prices = load_prices(fetch("real_time_price.csv", data_dir))
    lo, hi = load_comfort_band(fetch("comfort-band.csv", data_dir))
    if exogenous_csv:
        path = Path(exogenous_csv).expanduser()
        if not path.is_file():
            raise DataError(f"data.exogenous_csv={path}: file not found")
    else:
        path = cached_exogenous(gains or GainsModel(), period[0], period[1], cache_dir())
    exogenous = load_exogenous(path)
    return Inputs(building, prices, exogenous, path, lo, hi, file_sha256(path))


def select_days(start: str, end: str, limit: int | None = None, dates: list[str] | None = None,
                key: str = "days") -> list[pd.Timestamp]:
    """Days from ``start`` to ``end`` inclusive (or an explicit ``dates`` list), first ``limit`` of them."""
    if dates:
        days = [pd.Timestamp(d).normalize() for d in dates]
        twice = sorted({d.strftime("%Y-%m-%d") for d in days if days.count(d) > 1})
        if twice:  # a day twice would be simulated twice and weigh double in every mean
            raise ValueError(f"{key}.dates: {', '.join(twice)} given more than once")
    else:
        try:
            days = list(pd.date_range(pd.Timestamp(start), pd.Timestamp(end), freq="D"))
        except (ValueError, TypeError) as err:
            raise ValueError(f"{key}: bad date range {start!r} to {end!r} ({err})") from err
    if limit is not None:
        if limit <= 0:
            raise ValueError(f"{key}.limit={limit}: must be a positive number of days")
        days = days[:limit]
    if not days:
        raise ValueError(f"{key}: the selection {start!r} to {end!r} matches no day")
    return days
