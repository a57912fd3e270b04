"""What controllers are told about the future weather: the ``forecast`` group.

A forecast model turns the true exogenous inputs of a batch of days into the
window a controller sees at step ``t`` (:meth:`lbcx.inputs.scenario.Scenario.observe`,
the one place observations are made).  The plant always runs on the true
inputs, and OPT, an oracle, reads them directly, so under a wrong forecast
``rel_error_vs_opt`` is the regret against perfect information.  Element 0 of a
window is the current step, which the building measures: it is always true.

* :class:`Perfect` (default): the true inputs, as the paper assumes (A.2).
* :class:`Noisy`: errors that grow with lead time, a random walk in the lead:
  the outdoor temperature off by ``temp_k`` K and the solar gains by a fraction
  ``solar_rel`` per square-root hour of lead (so one standard deviation after one
  hour), the gains kept nonnegative.  A realisation is drawn from
  ``(seed, day, issue step)``: every controller of a comparison sees the same wrong
  forecast, and a window is one consistent path over its lead times.
* :class:`Persistence`: the same hours of the previous day (what a building
  without a weather service has); the previous day must be in the weather file.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from lbcx.building.physics import N_EXO

#: Length of one 5-minute step in hours.
STEP_H = 5.0 / 60.0


class Forecast(Protocol):
    """``weather(w, w_prev, days, first_step, t, end) -> [B, end - t, 6]``, the window issued at ``t``."""

    def weather(self, w: np.ndarray, w_prev: np.ndarray | None, days: tuple[Any, ...], first_step: int,
                t: int, end: int) -> np.ndarray: ...


@dataclass(frozen=True)
class Perfect:
    """The true inputs."""

    name: str = "perfect"

    def weather(self, w: np.ndarray, w_prev: np.ndarray | None, days: tuple[Any, ...], first_step: int,
                t: int, end: int) -> np.ndarray:
        return w[:, t:end]


#: The default forecast model.
PERFECT = Perfect()


@dataclass(frozen=True)
class Noisy:
    """True inputs plus a random walk in lead time (see the module docstring)."""

    #: Outdoor temperature error, K per square-root hour of lead.
    temp_k: float = 0.5
    #: Solar gain error, relative, per square-root hour of lead.
    solar_rel: float = 0.1
    seed: int = 0
    name: str = "noisy"

    def __post_init__(self) -> None:
        if self.temp_k < 0 or self.solar_rel < 0:
            raise ValueError(f"forecast.temp_k={self.temp_k}, forecast.solar_rel={self.solar_rel}: must be >= 0")

    def weather(self, w: np.ndarray, w_prev: np.ndarray | None, days: tuple[Any, ...], first_step: int,
                t: int, end: int) -> np.ndarray:
        out = w[:, t:end].copy()
        k = end - t
        for d, day in enumerate(days):
            rng = np.random.default_rng([self.seed, day.toordinal(), first_step + t])
            walk = np.zeros((k, 2))
            walk[1:] = np.cumsum(rng.standard_normal((k - 1, 2)) * np.sqrt(STEP_H), axis=0)
            out[d, :, 0] += self.temp_k * walk[:, 0]
            out[d, :, 1:N_EXO] *= np.maximum(1.0 + self.solar_rel * walk[:, 1:2], 0.0)
        return out


@dataclass(frozen=True)
class Persistence:
    """Yesterday's inputs at the same times of day (the current step measured)."""

    name: str = "persistence"
    #: Read by ``make_scenario``: this model needs the day before each day.
    needs_previous_day: bool = True

    def weather(self, w: np.ndarray, w_prev: np.ndarray | None, days: tuple[Any, ...], first_step: int,
                t: int, end: int) -> np.ndarray:
        if w_prev is None:
            raise ValueError("forecast=persistence: the scenario has no previous days (make_scenario "
                             "loads them when the forecast needs them)")
        out = w_prev[:, t:end].copy()
        out[:, 0] = w[:, t]
        return out
