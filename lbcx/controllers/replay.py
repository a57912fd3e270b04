"""Replay: apply an action schedule from a CSV and report what it costs.

For users holding a schedule from another tool or a real building log.  The
CSV has one row per day and step: ``date`` (YYYY-MM-DD), ``step`` (0..287,
5-minute steps from midnight), ``m_1``..``m_5`` (kg/s) and ``T_supply`` (C).
Actions outside the box are clipped by the simulator, as for every controller.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from lbcx.building.physics import ACTION_NAMES, Building
from lbcx.data.fetch import DataError
from lbcx.scenario import Observation, Scenario

log = logging.getLogger(__name__)

COLUMNS = ("date", "step", *ACTION_NAMES)


def load_schedule(path: str | Path) -> pd.DataFrame:
    """Read and check a schedule CSV; index ``(date, step)``."""
    path = Path(path)
    if not path.is_file():
        raise DataError(f"controller.path={path}: file not found")
    df = pd.read_csv(path)
    for col in COLUMNS:
        if col not in df.columns:
            raise DataError(f"{path}: column {col!r} missing (need {', '.join(COLUMNS)})")
    try:
        df["date"] = pd.to_datetime(df["date"], format="%Y-%m-%d").dt.strftime("%Y-%m-%d")
    except ValueError as err:
        raise DataError(f"{path}: column 'date' must hold YYYY-MM-DD dates ({err})") from err
    for col in COLUMNS[1:]:
        values = pd.to_numeric(df[col], errors="coerce")
        if values.isna().any():
            raise DataError(f"{path}: column {col!r} has missing or non-numeric values "
                            f"(first at row {int(values.isna().to_numpy().argmax())})")
        df[col] = values
    if ((df["step"] < 0) | (df["step"] > 287) | (df["step"] % 1 != 0)).any():
        raise DataError(f"{path}: column 'step' must hold integers 0..287")
    df["step"] = df["step"].astype(int)
    dup = df.duplicated(["date", "step"])
    if dup.any():
        r = df[dup].iloc[0]
        raise DataError(f"{path}: duplicate row for date {r['date']} step {r['step']}")
    return df.set_index(["date", "step"]).sort_index()


@dataclass
class Replay:
    """Plays back the actions of a schedule CSV for the scenario's days."""

    path: str
    building: Building | None = None  # the action box, to say how much of the schedule the plant clips
    name: str = "replay"
    _plan: np.ndarray | None = field(default=None, init=False, repr=False)

    def __post_init__(self) -> None:
        self.schedule = load_schedule(self.path)
        if self.building is not None:
            vals = self.schedule[list(ACTION_NAMES)].to_numpy()
            out = (vals < self.building.lb) | (vals > self.building.ub)
            if out.any():  # the simulator clips them, as it clips every controller's actions: say so
                cols = [f"{c} ({n})" for c, n in zip(ACTION_NAMES, out.sum(0), strict=True) if n]
                log.warning("%s: %d of %d values outside the action box, clipped by the plant: %s",
                            self.path, int(out.sum()), out.size, ", ".join(cols))

    def reset(self, scenario: Scenario) -> None:
        steps = np.asarray((scenario.times.hour * 60 + scenario.times.minute) // 5)
        plan = np.empty((scenario.n_days, scenario.n_steps, len(ACTION_NAMES)))
        for d, day in enumerate(scenario.days):
            key = day.strftime("%Y-%m-%d")
            idx = pd.MultiIndex.from_product([[key], steps])
            missing = idx.difference(self.schedule.index)
            if len(missing):
                raise DataError(f"{self.path}: no action for date {key} at {len(missing)} steps "
                                f"(first step {missing[0][1]})")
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
    steps = np.asarray((scenario.times.hour * 60 + scenario.times.minute) // 5)
    B, N, _ = u.shape
    df = pd.DataFrame(u.reshape(B * N, -1), columns=list(ACTION_NAMES))
    df.insert(0, "step", np.tile(steps, B))
    df.insert(0, "date", np.repeat([d.strftime("%Y-%m-%d") for d in scenario.days], N))
    df.to_csv(path, index=False, float_format="%.17g")
