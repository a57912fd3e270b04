"""A batch of days as arrays, the one place observations are made, and the controller interface.

``Scenario`` holds everything a day needs (exogenous inputs, prices, limits,
comfort band, initial temperatures) for ``B`` days at once, so the simulator
and the learners are vectorised over days.  ``Scenario.observe`` builds what a
controller may see at step ``t`` (paper section 2.5): exact K-step forecasts
of weather (assumption A.2) by default, or what the scenario's forecast model
(:mod:`lbcx.inputs.forecast`) makes of them, and the program's information, where RTP
is forecast by the day-ahead price.  The plant always runs on ``Scenario.w``.

A controller is built from config (``_target_`` + ``hydra.utils.instantiate``)
with the :class:`~lbcx.building.Building` and its own parameters, then:

* ``reset(scenario)`` once per batch of days;
* ``act(obs) -> [B, 6]`` at every step, batched over days;
* learners also ``fit(train_scenario, tracker, val=val_scenario)``: train on the
  training days, log curves and checkpoints to the tracker (the ``mlflow``
  module in a run), score checkpoints on ``val``;
* optionally ``validate(scenario)``: refuse, before any work, days it cannot act on.

Causal controllers must decide from the observation alone.  ``reset`` sees the
whole scenario so a controller can size buffers; only the OPT baseline (an
oracle by definition: open-loop with perfect knowledge, paper section 3.1)
reads the future from it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from functools import cached_property
from typing import Any, Protocol, runtime_checkable

import numpy as np
import pandas as pd

from lbcx.building.physics import Building, Stage, Weights, temps
from lbcx.inputs import Inputs
from lbcx.inputs.forecast import PERFECT, Forecast
from lbcx.inputs.programs import Program
from lbcx.inputs.series import STEPS_PER_DAY, stack_days


@dataclass(frozen=True)
class Observation:
    """What every controller sees at step ``t`` (batched over days).

    Forecast arrays cover ``k = min(K, steps left in the day)`` steps starting
    at ``t`` (no wrap-around past the end of the day).
    """

    t: int
    x: np.ndarray  # [B, 5] state
    T: np.ndarray  # [B, 5] zone temperatures
    u_prev: np.ndarray  # [B, 6] action applied at t-1 (initial action at t=0)
    w: np.ndarray  # [B, k, 6] outdoor temperature and heat gains
    price: np.ndarray  # [B, k] price forecast (DAP for RTP)
    limit: np.ndarray | None  # [B, k] power limit, None if the program has none
    band_lo: np.ndarray  # [k]
    band_hi: np.ndarray  # [k]
    lookahead: int
    n_steps: int  # steps in the day (the horizon end)
    hour: float = 0.0  # time of day of step t in hours, [0, 24)

    @property
    def horizon(self) -> int:
        return self.w.shape[1]


@dataclass(frozen=True)
class Scenario:
    """``B`` days of one program, steps ``start_step .. start_step + n_steps - 1`` of each."""

    program: str
    days: tuple[pd.Timestamp, ...]
    times: pd.DatetimeIndex  # time stamps of the first day's steps (for plots)
    w: np.ndarray  # [B, N, 6]
    price: np.ndarray  # [B, N] charged
    price_forecast: np.ndarray  # [B, N] seen by controllers
    limit: np.ndarray | None  # [B, N]
    weights: Weights  # comfort mu (the building's) and PC nu (the program's)
    band_lo: np.ndarray  # [N]
    band_hi: np.ndarray  # [N]
    T0: np.ndarray  # [B, 5]
    event: tuple[str, str] = ("12:00", "18:00")  # the program's high-cost window (rule-based pre-cooling)
    #: What controllers are told of the weather ahead (the plant runs on ``w``).
    forecast: Forecast = PERFECT
    #: The previous day's inputs ``[B, N, 6]``, for forecasts that need them (persistence).
    w_prev: np.ndarray | None = None
    #: Step of the day of this scenario's first step (``make_scenario``'s ``start_step``).
    first_step: int = 0

    @property
    def n_days(self) -> int:
        return self.w.shape[0]

    @property
    def n_steps(self) -> int:
        return self.w.shape[1]

    @property
    def stages(self) -> Stage:
        """The charged price, band, limit and weights of every step: what the plant's cost needs."""
        return Stage(self.price, self.band_lo, self.band_hi, self.weights, self.limit)

    @cached_property
    def hours(self) -> np.ndarray:
        """``[N]`` time of day of each step (h); read at every step, where indexing ``times`` costs 0.1 ms."""
        hours = np.asarray(self.times.hour + self.times.minute / 60.0, dtype=float)
        hours.flags.writeable = False
        return hours

    def subset(self, idx: Sequence[int] | np.ndarray) -> Scenario:
        """The scenario restricted to days ``idx`` (in that order)."""
        idx = np.asarray(idx, dtype=int)
        return replace(
            self,
            days=tuple(self.days[i] for i in idx),
            w=self.w[idx], price=self.price[idx], price_forecast=self.price_forecast[idx],
            limit=None if self.limit is None else self.limit[idx], T0=self.T0[idx],
            w_prev=None if self.w_prev is None else self.w_prev[idx],
        )

    def observe(self, building: Building, t: int, x: np.ndarray, u_prev: np.ndarray,
                lookahead: int) -> Observation:
        """The observation at step ``t`` of a rollout on the model ``building`` from its state ``x``
        (exact readings: learners' training rollouts, tests)."""
        return self.observation(t, temps(building, x), x, u_prev, lookahead)

    def observation(self, t: int, T: np.ndarray, x: np.ndarray, u_prev: np.ndarray, lookahead: int) -> Observation:
        """The observation at step ``t`` from the zone temperatures ``T`` as read and the model state ``x`` they
        stand for (a plant's :class:`~lbcx.plants.base.Reading`); the single place forecasts are made."""
        end = min(t + lookahead, self.n_steps)
        sl = slice(t, end)
        return Observation(
            t=t, x=x, T=T, u_prev=u_prev,
            w=self.forecast.weather(self.w, self.w_prev, self.days, self.first_step, t, end),
            price=self.price_forecast[:, sl],
            limit=None if self.limit is None else self.limit[:, sl],
            band_lo=self.band_lo[sl], band_hi=self.band_hi[sl],
            lookahead=lookahead, n_steps=self.n_steps,
            hour=float(self.hours[t]),
        )


def make_scenario(
    inputs: Inputs,
    program: Program,
    days: Sequence[pd.Timestamp],
    start_step: int = 0,
    n_steps: int = STEPS_PER_DAY,
    T0: float | Sequence[float] | None = None,
    forecast: Forecast = PERFECT,
) -> Scenario:
    """Build the arrays of ``days`` under ``program``.

    ``start_step``/``n_steps`` cut a window out of each day (tests use short
    days); ``T0`` overrides the building's initial zone temperatures;
    ``forecast`` is what controllers are told of the weather ahead.
    """
    if not 0 <= start_step < STEPS_PER_DAY or not 1 <= n_steps <= STEPS_PER_DAY - start_step:
        raise ValueError(f"steps window start={start_step}, n={n_steps} does not fit in a day of "
                         f"{STEPS_PER_DAY} steps")
    days = tuple(pd.Timestamp(d).normalize() for d in days)
    sl = slice(start_step, start_step + n_steps)
    w = stack_days(inputs.exogenous, days, inputs.exogenous_path, "exogenous data")[:, sl]
    w_prev = None
    if getattr(forecast, "needs_previous_day", False):
        before = [d - pd.Timedelta(days=1) for d in days]
        w_prev = stack_days(inputs.exogenous, before, inputs.exogenous_path,
                            f"forecast={getattr(forecast, 'name', 'forecast')}'s previous day")[:, sl]
    offsets = pd.to_timedelta(np.arange(STEPS_PER_DAY)[sl] * 5, unit="min")
    stamps = pd.DatetimeIndex([d + o for d in days for o in offsets])
    prof = program.profiles(stamps, len(days), inputs.prices)
    t0 = np.asarray(inputs.building.T_init if T0 is None else T0, dtype=float)
    return Scenario(
        program=program.name, days=days, times=pd.DatetimeIndex(days[0] + offsets),
        w=w, price=prof.price, price_forecast=prof.price_forecast, limit=prof.limit,
        weights=Weights(mu=float(inputs.building.comfort_penalty), nu=prof.nu),
        band_lo=inputs.band_lo[sl].copy(), band_hi=inputs.band_hi[sl].copy(),
        T0=np.broadcast_to(t0, (len(days), 5)).copy(), event=tuple(program.event),
        forecast=forecast, w_prev=w_prev, first_step=start_step,
    )


@runtime_checkable
class Controller(Protocol):
    """Reset for a batch of days, act on an observation.  What the pipeline and the reports know of it besides
    (whether it uses the lookahead, needs a model, learns; its rank and colour in the figures) are class
    attributes with defaults: :class:`lbcx.controllers.base.ControllerBase`."""

    name: str

    def reset(self, scenario: Scenario) -> None: ...

    def act(self, obs: Observation) -> np.ndarray | None:
        """``[B, A]`` actions; None hands the step to the plant's own controls (``delegates``: Native)."""


@runtime_checkable
class Learner(Controller, Protocol):
    """A controller with offline training on training days."""

    def fit(self, train: Scenario, tracker: Any = None, val: Scenario | None = None) -> None: ...
