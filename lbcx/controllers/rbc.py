"""RBC: rule-based pre-cooling (paper section 3.6), and the grid search that tunes it.

"Prior to high-cost events, pre-cool the building while maintaining thermal
comfort.  Otherwise, follow a temperature set point with minimal control
effort."  Each zone gets ``cooling`` flow when it is above its set point
(plus half the band width) and minimum flow otherwise; the supply air is
cold while any zone cools and as warm as allowed otherwise.  The set-point
schedule (pre-cool window and levels) per program is found by
:func:`grid_search` on training days and stored in ``conf/controller/rbc.yaml``.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np
import pandas as pd
from tqdm.auto import tqdm

from lbcx.building.physics import N_ZONES, Building
from lbcx.controllers.base import ControllerBase
from lbcx.inputs.programs import _minutes
from lbcx.inputs.scenario import Observation, Scenario
from lbcx.learning.trainers import RBCGridTrainer
from lbcx.loop.simulate import simulate


def setpoint_profile(setpoints: Sequence[Sequence[Any]], times: pd.DatetimeIndex) -> np.ndarray:
    """Piecewise-constant set point at each time of day from ``[[HH:MM, degC], ...]``."""
    if not setpoints:
        raise ValueError("controller.setpoints: give at least one [HH:MM, degC] pair")
    pts = sorted((_minutes(str(hhmm), "setpoints"), float(sp)) for hhmm, sp in setpoints)
    starts = np.array([p[0] for p in pts])
    values = np.array([p[1] for p in pts])
    minute = np.asarray(times.hour * 60 + times.minute)
    idx = np.searchsorted(starts, minute, side="right") - 1
    return values[np.maximum(idx, 0)]


@dataclass
class RBC(ControllerBase):
    """Bang-bang set-point follower with a pre-cooling schedule.

    ``schedules`` maps program names to ``{setpoints, p_flow, p_temp}``;
    ``program`` picks one.  ``p_flow`` is the fraction of the flow range used
    when cooling, ``p_temp`` the fraction of the supply-temperature range below
    its maximum.
    """

    uses_lookahead = False
    model_free = True
    order, colour = 1, "C1"

    building: Building
    program: str
    schedules: Mapping[str, Mapping[str, Any]]
    band_width: float = 0.5
    #: The trainer config; with a ``grid`` (``trainer=rbc_grid``) :meth:`fit` re-tunes the schedule
    #: on the training days instead of using the stored one.
    trainer: Mapping[str, Any] | None = None
    progress: bool = False
    name: str = "rbc"
    #: The trainer it reads (the app refuses others): ``trainer=rbc_grid``'s grid.
    trainer_schema: ClassVar[type] = RBCGridTrainer
    _sp_hi: np.ndarray | None = field(default=None, init=False, repr=False)

    def __post_init__(self) -> None:
        if self.program not in self.schedules:
            raise ValueError(f"controller.schedules has no entry for program {self.program!r} "
                             f"(have {sorted(self.schedules)})")
        self._use(self.schedules[self.program])

    def fit(self, train: Scenario, tracker: Any = None, val: Scenario | None = None) -> None:
        """Grid-search the schedule on ``train`` when the trainer gives a grid; log the table and choice."""
        grid = (self.trainer or {}).get("grid")
        if grid is None:
            return
        try:
            space = RBCGrid(**{k: tuple(v) if isinstance(v, list) else v for k, v in grid.items()})
        except TypeError as err:
            raise ValueError(f"trainer.grid: {err}") from err
        best, table = grid_search(self.building, train, train.event[0], space, progress=self.progress)
        self.schedules = {**self.schedules, self.program: best}
        self._use(best)
        if tracker is not None:
            tracker.log_dict({"schedules": {self.program: best}}, "rbc_schedule.yaml")
            tracker.log_text(table.sort_values("cost_mean").to_csv(index=False), "rbc_grid.csv")
            tracker.log_metric("train/cost_mean", float(table["cost_mean"].min()))

    def _use(self, sched: Mapping[str, Any]) -> None:
        self.setpoints = [list(p) for p in sched["setpoints"]]
        self.p_flow = float(sched.get("p_flow", 1.0))
        self.p_temp = float(sched.get("p_temp", 1.0))
        for key, v in (("p_flow", self.p_flow), ("p_temp", self.p_temp)):
            if not 0.0 <= v <= 1.0:
                raise ValueError(f"controller.schedules.{self.program}.{key}={v}: must be in [0, 1]")
        lb, ub = self.building.lb, self.building.ub
        self.u_cool = np.r_[lb[:N_ZONES] + self.p_flow * (ub[:N_ZONES] - lb[:N_ZONES]),
                            ub[N_ZONES] - self.p_temp * (ub[N_ZONES] - lb[N_ZONES])]
        self.u_idle = self.building.u_min_power

    def reset(self, scenario: Scenario) -> None:
        self._sp_hi = setpoint_profile(self.setpoints, scenario.times) + self.band_width / 2

    def act(self, obs: Observation) -> np.ndarray:
        if self._sp_hi is None:
            raise RuntimeError("RBC.act called before reset")
        hot = obs.T > self._sp_hi[obs.t]  # noqa: SIM300  [B, 5] zones above their set point
        u = np.empty((obs.T.shape[0], N_ZONES + 1))
        u[:, :N_ZONES] = np.where(hot, self.u_cool[:N_ZONES], self.u_idle[:N_ZONES])
        u[:, N_ZONES] = np.where(hot.any(axis=1), self.u_cool[N_ZONES], self.u_idle[N_ZONES])
        return u


@dataclass(frozen=True)
class RBCGrid:
    """The search space: pre-cool start, pre-cool and occupied set points, cooling strength."""

    precool_start: tuple[str, ...] = ("06:00", "08:00", "09:00", "10:00", "11:00")
    precool_sp: tuple[float, ...] = (20.5, 21.5, 22.5, 23.5)
    occupied_sp: tuple[float, ...] = (23.0, 23.5, 24.0)
    p_flow: tuple[float, ...] = (0.25, 0.5, 1.0)
    p_temp: tuple[float, ...] = (0.5, 1.0)
    night_sp: float = 27.5
    occupied: tuple[str, str] = ("07:00", "18:00")


def schedule_of(event_start: str, precool_start: str, precool_sp: float, occupied_sp: float,
                night_sp: float, occupied: tuple[str, str]) -> list[list[Any]]:
    """Set points: night, occupied, pre-cool from ``precool_start`` to the event, occupied, night."""
    pts = {occupied[0]: occupied_sp, occupied[1]: night_sp, "00:00": night_sp}
    pts[precool_start] = precool_sp
    pts[event_start] = occupied_sp
    ordered = sorted(pts.items(), key=lambda kv: _minutes(kv[0], "setpoints"))
    # Pre-cooling that starts before the occupied period keeps its set point until the event.
    out, ev, pc = [], _minutes(event_start, "event"), _minutes(precool_start, "precool")
    for hhmm, sp in ordered:
        m = _minutes(hhmm, "setpoints")
        if pc <= m < ev and hhmm != precool_start:
            sp = precool_sp
        out.append([hhmm, float(sp)])
    return out


def grid_search(building: Building, train: Scenario, event_start: str, grid: RBCGrid | None = None,
                progress: bool = True) -> tuple[dict[str, Any], pd.DataFrame]:
    """Evaluate every schedule of ``grid`` on the training days; return the best and the table.

    Reproducible: the grid is enumerated in a fixed order and ties keep the
    first candidate.
    """
    grid = grid or RBCGrid()
    rows = []
    combos = list(itertools.product(grid.precool_start, grid.precool_sp, grid.occupied_sp,
                                    grid.p_flow, grid.p_temp))
    for start, pre, occ, pf, pt in tqdm(combos, desc="RBC grid", disable=not progress, leave=False):
        if _minutes(start, "precool_start") >= _minutes(event_start, "event_start") or pre > occ:
            continue
        sched = {"setpoints": schedule_of(event_start, start, pre, occ, grid.night_sp, grid.occupied),
                 "p_flow": pf, "p_temp": pt}
        ctrl = RBC(building, program=train.program, schedules={train.program: sched})
        cost = simulate(ctrl, train, building).daily_cost.mean()
        rows.append({"precool_start": start, "precool_sp": pre, "occupied_sp": occ, "p_flow": pf,
                     "p_temp": pt, "cost_mean": cost, "schedule": sched})
    table = pd.DataFrame(rows)
    best = table.loc[table["cost_mean"].idxmin()]
    return dict(best["schedule"]), table.drop(columns="schedule")
