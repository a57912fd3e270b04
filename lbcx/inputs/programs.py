"""Demand-response programs: what is charged, what controllers see, power limits.

A program turns a batch of day timestamps (and the price file) into per-step
arrays.  Windows are half-open, ``[start, end)``: the TOU peak "12:00 - 18:00"
charges 10 at 12:00 and 1 again at 18:00, as the paper's off-peak
"18:00 - 12:00 next day" reads.  All values come from ``conf/program/*.yaml``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from lbcx.inputs.fetch import DataError


@dataclass(frozen=True)
class Profiles:
    """Per-step arrays ``[n_days, n_steps]`` of a program.

    ``price`` is charged; ``price_forecast`` is what controllers may see
    (equal to ``price`` except RTP, forecast by the day-ahead price);
    ``limit`` is the power limit in kW, or ``None`` when the program has none.
    """

    price: np.ndarray
    price_forecast: np.ndarray
    limit: np.ndarray | None
    nu: float


def _minutes(hhmm: str, key: str) -> int:
    try:
        h, m = (int(v) for v in str(hhmm).split(":"))
    except ValueError as err:
        raise ValueError(f"program.{key}={hhmm!r}: expected HH:MM") from err
    if not (0 <= h <= 24 and 0 <= m < 60) or h * 60 + m > 24 * 60:
        raise ValueError(f"program.{key}={hhmm!r}: not a time of day")
    return h * 60 + m


def window_mask(times: pd.DatetimeIndex, start: str, end: str, keys: tuple[str, str]) -> np.ndarray:
    """True for steps with ``start <= time of day < end``."""
    s, e = _minutes(start, keys[0]), _minutes(end, keys[1])
    if s > e:
        raise ValueError(f"program.{keys[0]}={start} is after program.{keys[1]}={end}")
    minute = times.hour * 60 + times.minute
    return np.asarray((minute >= s) & (minute < e))


@dataclass(frozen=True)
class TOU:
    """Time-of-use: ``peak_price`` in ``[peak_start, peak_end)``, else ``offpeak_price``."""

    name: str = "tou"
    peak_price: float = 10.0
    offpeak_price: float = 1.0
    peak_start: str = "12:00"
    peak_end: str = "18:00"

    @property
    def event(self) -> tuple[str, str]:
        """The high-cost window, for rule-based pre-cooling."""
        return self.peak_start, self.peak_end

    def profiles(self, times: pd.DatetimeIndex, n_days: int, prices: pd.DataFrame | None = None) -> Profiles:
        peak = window_mask(times, self.peak_start, self.peak_end, ("peak_start", "peak_end"))
        price = np.where(peak, self.peak_price, self.offpeak_price).astype(float).reshape(n_days, -1)
        return Profiles(price=price, price_forecast=price.copy(), limit=None, nu=0.0)


@dataclass(frozen=True)
class RTP:
    """Real-time pricing: the realised ``charged`` column is billed, ``forecast`` (DAP) is seen."""

    name: str = "rtp"
    charged: str = "RTP"
    forecast: str = "DAP"
    event_start: str = "12:00"
    event_end: str = "18:00"

    @property
    def event(self) -> tuple[str, str]:
        """Typical high-price window of the DAP (afternoon), for rule-based pre-cooling."""
        return self.event_start, self.event_end

    def profiles(self, times: pd.DatetimeIndex, n_days: int, prices: pd.DataFrame | None = None) -> Profiles:
        if prices is None:
            raise DataError("RTP needs the price file (real_time_price.csv)")
        missing = times.difference(prices.index)
        if len(missing):
            raise DataError(
                f"real_time_price.csv: no price for {len(missing)} selected steps "
                f"(first {missing[0]}); the file spans {prices.index[0]} to {prices.index[-1]}"
            )
        rows = prices.loc[times]
        return Profiles(
            price=rows[self.charged].to_numpy(float).reshape(n_days, -1),
            price_forecast=rows[self.forecast].to_numpy(float).reshape(n_days, -1),
            limit=None,
            nu=0.0,
        )


@dataclass(frozen=True)
class PC:
    """Power-constrained: flat ``price``, ``limit_event`` kW in the event, ``limit_base`` otherwise.

    Power above the limit costs ``nu * (P - limit)_+^2`` per step.
    """

    name: str = "pc"
    price: float = 1.0
    limit_event: float = 15.0
    limit_base: float = 25.0
    event_start: str = "12:30"
    event_end: str = "16:30"
    nu: float = 10.0

    @property
    def event(self) -> tuple[str, str]:
        return self.event_start, self.event_end

    def profiles(self, times: pd.DatetimeIndex, n_days: int, prices: pd.DataFrame | None = None) -> Profiles:
        if self.nu < 0:
            raise ValueError(f"program.nu={self.nu}: must be >= 0")
        event = window_mask(times, self.event_start, self.event_end, ("event_start", "event_end"))
        limit = np.where(event, self.limit_event, self.limit_base).astype(float).reshape(n_days, -1)
        price = np.full_like(limit, self.price)
        return Profiles(price=price, price_forecast=price.copy(), limit=limit, nu=float(self.nu))


Program = TOU | RTP | PC
