"""What every receding-horizon controller shares: the fixed-size horizon, warm starts, fallbacks.

MPC (:mod:`lbcx.controllers.mpc`), MPC-C (:mod:`lbcx.controllers.mpcc`) and
MPC-CL plan over the next K steps, apply the first action and re-plan.  Near
the end of the day the horizon shortens to the steps left (no wrap-around).
To keep *one* parametric problem per K, built once and reused for every step
and day, the problem always has K stages; the stages past the end of the day
are padded: their actions are pinned to minimum power by the bounds and their
cost is zero (price 0, a comfort band wide open, no power limit), so they
change neither the optimum nor its cost.  (Which is also why a controller may
drop padding it does not need: MPC and MPC-C plan the day's last windows over
K/2, K/4, ... stages, :meth:`RecedingHorizon.sizes`.)

A solve that fails or does not converge never crashes the day and never
passes silently: it is counted (``failures``, logged as
``test/solver_failures``) and the controller applies the next action of its
previous plan, or the safe minimum-power action when it has none.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from lbcx.building.physics import N_ACTIONS, N_ZONES, Building, Weights
from lbcx.controllers.base import ControllerBase
from lbcx.inputs.scenario import Observation, Scenario
from lbcx.solvers.horizon import Plan, Window, padded, window


@dataclass
class RecedingHorizon(ControllerBase):
    """The receding-horizon loop; subclasses implement :meth:`solve` for one day's window.

    ``horizon`` overrides the experiment's ``lookahead`` (default: plan over the
    observation's lookahead, the K of the config).
    """

    building: Building
    horizon: int | None = None
    name: str = "receding"
    stats: list[dict[str, Any]] = field(default_factory=list, init=False, repr=False)
    _plans: list[Plan | None] = field(default_factory=list, init=False, repr=False)
    _days: list[str] = field(default_factory=list, init=False, repr=False)

    def solve(self, win: Window, warm: Plan | None) -> tuple[Plan | None, dict[str, Any]]:
        """Plan over ``win`` from the shifted previous plan ``warm``; ``(None, info)`` on failure."""
        raise NotImplementedError

    def with_model(self, building: Building) -> RecedingHorizon:
        """The same controller planning on another model (``model=adaptive`` re-identifies it between days)."""
        return replace(self, building=building)

    @property
    def shrinks(self) -> bool:
        """Whether the day's last windows are planned over fewer stages (:meth:`sizes`)."""
        return False

    def sizes(self, K: int) -> list[int]:
        """The horizons planned over: ``K``, and (:attr:`shrinks`) near the end of the day ``K/2, K/4, ...``
        (down to 3).

        A window with fewer than ``K`` stages left in the day plans over the shortest of them that
        holds those stages (:meth:`trimmed`).  Its padded stages cost nothing and their actions are
        pinned, so the optimum is the same, and a solve's time is about linear in the stages.  Not
        for a problem that values the state after the K-th stage (MPC-CL's terminal cost).
        """
        out = [K]
        while self.shrinks and out[-1] // 2 >= 3:
            out.append(out[-1] // 2)
        return out

    def trimmed(self, win: Window, warm: Plan | None) -> tuple[Window, Plan | None]:
        """``win`` on the shortest of :meth:`sizes` that holds its valid stages, and ``warm`` cut to match."""
        k = min(s for s in self.sizes(win.K) if s >= win.n_valid)
        return win.head(k), None if warm is None else warm.head(k)

    def prepare(self, K: int, has_limit: bool, weights: Weights) -> None:
        """Build the K-step problem(s) now (done lazily by the first solve otherwise): a one-off cost
        that benchmarks keep apart from the per-step time."""

    def reset(self, scenario: Scenario) -> None:
        self.stats = []
        self._weights = scenario.weights  # the penalty weights, part of every horizon's problem
        self._plans = [None] * scenario.n_days
        self._days = [d.strftime("%Y-%m-%d") for d in scenario.days]

    def act(self, obs: Observation) -> np.ndarray:
        K = self.horizon or obs.lookahead
        out = np.empty((obs.x.shape[0], N_ACTIONS))
        pad = padded(obs, K)
        for d in range(obs.x.shape[0]):
            win = window(obs, d, K, pad)
            prev = self._plans[d]
            warm = prev.shifted() if prev is not None else None
            tic = time.perf_counter()
            plan, info = self.solve(win, warm)
            info = {"date": self._days[d], "t": obs.t, "solve_s": time.perf_counter() - tic, **info}
            if plan is None:
                plan = warm if warm is not None else self.idle_plan(K)
            self.stats.append(info)
            self._plans[d] = plan
            out[d] = plan.u[0]
        return out

    @property
    def failures(self) -> int:
        """Solves that failed or did not converge (each replaced by the fallback)."""
        return sum(not s["success"] for s in self.stats)

    def idle_plan(self, K: int) -> Plan:
        """The safe fallback: minimum power for the whole horizon."""
        return Plan(np.tile(self.building.u_min_power, (K, 1)), np.zeros((K, N_ZONES)))
