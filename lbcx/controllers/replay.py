"""Replay: apply an action schedule from a CSV and report what it costs.

For users holding a schedule from another tool or a real building log.  The
CSV has one row per day and step: ``date`` (YYYY-MM-DD), ``step`` (0..287,
5-minute steps from midnight), ``m_1``..``m_5`` (kg/s) and ``T_supply`` (C).
Values outside the building's action box are refused (almost surely other
units, e.g. T_supply in F); with ``allow_clip`` they are clipped by the
simulator, as for every controller, with a warning.  Line numbers in messages
count the header as line 1, as a spreadsheet or editor shows them.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from lbcx.building.physics import ACTION_NAMES, Building
from lbcx.controllers.base import ControllerBase
from lbcx.inputs.fetch import DataError
from lbcx.inputs.scenario import Observation, Scenario

log = logging.getLogger(__name__)

COLUMNS = ("date", "step", *ACTION_NAMES)
UNITS = {**{c: "kg/s" for c in ACTION_NAMES[:-1]}, "T_supply": "C (in F?)"}


def load_schedule(path: str | Path) -> pd.DataFrame:
    """Read and check a schedule CSV; index ``(date, step)``, column ``line`` the CSV line of each row."""
    path = Path(path)
    if not path.is_file():
        raise DataError(f"controller.path={path}: file not found")
    try:
        df = pd.read_csv(path)
    except Exception as err:
        raise DataError(f"{path}: cannot be read as CSV ({err})") from err
    missing = [c for c in COLUMNS if c not in df.columns]
    if missing:
        raise DataError(f"{path}: column {missing[0]!r} missing; found {', '.join(map(str, df.columns))}; "
                        f"expected {', '.join(COLUMNS)}")
    df = df[list(COLUMNS)].copy()
    df["line"] = np.arange(len(df)) + 2
    dates = pd.to_datetime(df["date"], format="%Y-%m-%d", errors="coerce")
    if dates.isna().any():
        i = int(dates.isna().to_numpy().argmax())
        raise DataError(f"{path}: column 'date' must hold YYYY-MM-DD dates (line {i + 2} has {df['date'].iloc[i]!r})")
    df["date"] = dates.dt.strftime("%Y-%m-%d")
    for col in COLUMNS[1:]:
        values = pd.to_numeric(df[col], errors="coerce")
        if values.isna().any():
            raise DataError(f"{path}: column {col!r} has {int(values.isna().sum())} missing or non-numeric values "
                            f"(first at line {int(values.isna().to_numpy().argmax()) + 2})")
        df[col] = values
    bad = ((df["step"] < 0) | (df["step"] > 287) | (df["step"] % 1 != 0)).to_numpy()
    if bad.any():
        i = int(bad.argmax())
        raise DataError(f"{path}: column 'step' must hold integers 0..287 (line {i + 2} has {df['step'].iloc[i]:g})")
    df["step"] = df["step"].astype(int)
    dup = df.duplicated(["date", "step"])
    if dup.any():
        r = df[dup].iloc[0]
        raise DataError(f"{path}: duplicate row for date {r['date']} step {r['step']} (line {r['line']})")
    return df.set_index(["date", "step"]).sort_index()


def day_steps(scenario: Scenario) -> np.ndarray:
    """The schedule's ``step`` (0..287, 5 minutes from midnight) of each of the scenario's steps."""
    return np.asarray((scenario.times.hour * 60 + scenario.times.minute) // 5)


def _clock(step: int) -> str:
    return f"{step * 5 // 60:02d}:{step * 5 % 60:02d}"


@dataclass
class Replay(ControllerBase):
    """Plays back the actions of a schedule CSV for the scenario's days.

    ``building`` gives the action box the schedule is checked against (no box
    check without it); ``allow_clip`` lets values outside the box through, for
    the plant to clip, instead of refusing the file.
    """

    uses_lookahead = False
    model_free = True
    order, colour = 2, "C2"

    path: str
    building: Building | None = None
    name: str = "replay"
    allow_clip: bool = False
    _plan: np.ndarray | None = field(default=None, init=False, repr=False)

    def __post_init__(self) -> None:
        self.schedule = load_schedule(self.path)
        if self.building is not None:
            self._check_box(self.building)

    def _check_box(self, b: Building) -> None:
        vals = self.schedule[list(ACTION_NAMES)].to_numpy()
        out = (vals < b.lb) | (vals > b.ub)
        if not out.any():
            return
        if self.allow_clip:  # the simulator clips them, as it clips every controller's actions: say so
            cols = [f"{c} ({n})" for c, n in zip(ACTION_NAMES, out.sum(0), strict=True) if n]
            log.warning("%s: %d of %d values outside the action box, clipped by the plant: %s",
                        self.path, int(out.sum()), out.size, ", ".join(cols))
            return
        lines = self.schedule["line"].to_numpy()
        rows = np.flatnonzero(out.any(1))
        r = rows[np.argmin(lines[rows])]  # first in the file, not in (date, step) order
        j = int(out[r].argmax())
        (date, step), col = self.schedule.index[r], ACTION_NAMES[j]
        raise DataError(f"{self.path}: column {col!r} is {vals[r, j]:g} at line {lines[r]} (date {date}, step {step}), "
                        f"outside the action box {b.lb[j]:g}..{b.ub[j]:g} {UNITS[col]}; {int(out.sum())} of {out.size} "
                        "values outside (controller.allow_clip=true lets the plant clip them)")

    def validate(self, scenario: Scenario) -> None:
        """Raise a DataError unless the schedule has an action for every (day, step) of ``scenario``."""
        steps = day_steps(scenario)
        for day in scenario.days:
            key = day.strftime("%Y-%m-%d")
            missing = pd.MultiIndex.from_product([[key], steps]).difference(self.schedule.index)
            if len(missing):
                first = int(missing[0][1])
                raise DataError(f"{self.path}: no action for date {key} at {len(missing)} of {len(steps)} steps "
                                f"(first step {first}, {_clock(first)})")

    def reset(self, scenario: Scenario) -> None:
        self.validate(scenario)
        steps = day_steps(scenario)
        plan = np.empty((scenario.n_days, scenario.n_steps, len(ACTION_NAMES)))
        for d, day in enumerate(scenario.days):
            idx = pd.MultiIndex.from_product([[day.strftime("%Y-%m-%d")], steps])
            plan[d] = self.schedule.loc[idx, list(ACTION_NAMES)].to_numpy()
        self._plan = plan

    def act(self, obs: Observation) -> np.ndarray:
        if self._plan is None:
            raise RuntimeError("Replay.act called before reset")
        return self._plan[:, obs.t]


def write_schedule(path: str | Path, scenario: Scenario, u: np.ndarray) -> None:
    """Write actions ``[B, N, 6]`` of ``scenario`` as a schedule CSV (the inverse of load).

    17 significant digits, so that the CSV holds the very floats: replaying it gives the same
    actions, states and costs to the bit (with 10 digits a replayed step cost moved by 1e-7).
    """
    steps = day_steps(scenario)
    B, N, _ = u.shape
    df = pd.DataFrame(u.reshape(B * N, -1), columns=list(ACTION_NAMES))
    df.insert(0, "step", np.tile(steps, B))
    df.insert(0, "date", np.repeat([d.strftime("%Y-%m-%d") for d in scenario.days], N))
    df.to_csv(path, index=False, float_format="%.17g")
