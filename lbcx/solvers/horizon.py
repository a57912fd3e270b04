"""One K-step horizon as solver input (:class:`Window`) and output (:class:`Plan`).

Every receding-horizon problem has exactly K stages, so it is built once per K
and reused for every step and day; the stages past the end of the day are
padded: their actions pinned to minimum power by the bounds, their cost zero
(price 0, a comfort band wide open, no power limit), so they change neither
the optimum nor its cost.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from lbcx.building.physics import Building
from lbcx.inputs.scenario import Observation

#: Comfort band (C) and power limit (kW) of padded stages: never binding, and small enough to keep
#: the solvers' problem data well scaled (Clarabel stalls on much larger ones, such as 1e6).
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
