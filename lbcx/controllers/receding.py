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
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from lbcx.building.physics import N_ACTIONS, N_ZONES, Building
from lbcx.scenario import Observation, Scenario

#: Comfort band (C) and power limit (kW) of padded stages: never binding, and small enough to keep
#: the solvers' problem data well scaled (1e6 here made Clarabel stall near the end of the day).
OPEN_BAND = (-50.0, 100.0)
OPEN_LIMIT = 1e3


@dataclass(frozen=True)
class Window:
    """The padded K-step horizon of one day at one step."""

    x0: np.ndarray  # [5]
    T0: np.ndarray  # [5]
    u_prev: np.ndarray  # [6] last applied action (the convex twin's linearisation point)
    w: np.ndarray  # [K, 6]
    price: np.ndarray  # [K]
    lo: np.ndarray  # [K]
    hi: np.ndarray  # [K]
    limit: np.ndarray | None  # [K]
    n_valid: int  # stages inside the day; the rest are padding
    hour: float = 0.0  # time of day of the first stage (h)
    day: int = 0  # the day's index in the scenario's batch (solvers that keep per-day state)

    @property
    def K(self) -> int:
        return self.w.shape[0]

    def head(self, k: int) -> Window:
        """The first ``k`` stages; for ``k >= n_valid`` the same problem with less of its padding."""
        if not self.n_valid <= k <= self.K:
            raise ValueError(f"head({k}) of a window with {self.n_valid} valid stages of {self.K}")
        return replace(self, w=self.w[:k], price=self.price[:k], lo=self.lo[:k], hi=self.hi[:k],
                       limit=None if self.limit is None else self.limit[:k])

    def action_bounds(self, building: Building) -> tuple[np.ndarray, np.ndarray]:
        """``[K, 6]`` lower and upper action bounds; padded stages pinned to minimum power."""
        lb = np.tile(building.lb, (self.K, 1))
        ub = np.tile(building.ub, (self.K, 1))
        lb[self.n_valid:] = ub[self.n_valid:] = building.u_min_power
        return lb, ub


def padded(obs: Observation, K: int) -> dict[str, np.ndarray | None]:
    """All days' horizons as arrays of K stages, padded past the end of the day.

    ``w [B, K, 6]``, ``price [B, K]``, ``limit [B, K]`` or None, ``lo``/``hi [K]``.
    """
    pad = K - obs.horizon
    return {
        "w": np.concatenate([obs.w, np.repeat(obs.w[:, -1:], pad, axis=1)], axis=1),
        "price": np.concatenate([obs.price, np.zeros((obs.price.shape[0], pad))], axis=1),
        "lo": np.concatenate([obs.band_lo, np.full(pad, OPEN_BAND[0])]),
        "hi": np.concatenate([obs.band_hi, np.full(pad, OPEN_BAND[1])]),
        "limit": None if obs.limit is None else np.concatenate(
            [obs.limit, np.full((obs.limit.shape[0], pad), OPEN_LIMIT)], axis=1),
    }


def window(obs: Observation, d: int, K: int, p: dict[str, np.ndarray | None] | None = None) -> Window:
    """Day ``d``'s horizon of ``K`` stages from the observation (``p``: :func:`padded`, if at hand)."""
    p = padded(obs, K) if p is None else p
    return Window(obs.x[d], obs.T[d], obs.u_prev[d], p["w"][d], p["price"][d], p["lo"], p["hi"],
                  None if p["limit"] is None else p["limit"][d], obs.horizon, obs.hour, d)


@dataclass
class Plan:
    """A solution over the horizon: actions ``[k, 6]``, states ``x_1..x_k`` ``[k, 5]``, solver extras
    (``k``: the stages planned, ``K`` or fewer at the end of the day, :meth:`RecedingHorizon.sizes`)."""

    u: np.ndarray
    x: np.ndarray
    extra: dict[str, Any] = field(default_factory=dict)

    def _per_stage(self, f: Callable[[np.ndarray], np.ndarray]) -> Plan:
        """``f`` applied to every array with a row per stage: the actions, the states and 2-D extras."""
        return Plan(f(self.u), f(self.x), {key: f(v) if isinstance(v, np.ndarray) and v.ndim == 2 else v
                                           for key, v in self.extra.items()})

    def head(self, k: int) -> Plan:
        """The first ``k`` stages (a warm start for a window planned over fewer stages, :meth:`Window.head`)."""
        if k > self.u.shape[0]:
            raise ValueError(f"head({k}) of a plan of {self.u.shape[0]} stages")
        return self._per_stage(lambda a: a[:k])

    def shifted(self) -> Plan:
        """The plan one step later: drop the first stage, repeat the last (warm start)."""
        return self._per_stage(lambda a: np.vstack([a[1:], a[-1:]]))


@dataclass
class RecedingHorizon:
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

    def prepare(self, K: int, has_limit: bool, nu: float) -> None:
        """Build the K-step problem(s) now (done lazily by the first solve otherwise): a one-off cost
        that benchmarks keep apart from the per-step time."""

    def reset(self, scenario: Scenario) -> None:
        self.stats = []
        self._nu = float(scenario.nu)  # the PC penalty weight, part of every horizon's problem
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
