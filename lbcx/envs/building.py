"""The small office as a Gymnasium environment: one episode is one day.

* observation: the feature vector of eq. 14 (:mod:`lbcx.features`, the one
  DPC uses), float32;
* action: the 6-D box normalised to ``[-1, 1]`` (clipped, then scaled to
  ``[lb, ub]``), so off-the-shelf policies with Gaussian heads fit it;
* reward: minus the stage cost of :func:`lbcx.building.physics.plant_step`
  (the one cost definition), charged on the realised price; the cost terms
  are in ``info``;
* reset: a random day of the split (seeded through ``reset(seed=...)``), or
  ``options={"day": i}``; every episode starts from the scenario's ``T0``.

The plant steps with the exact bilinear model, the simulator's own step.
"""

from __future__ import annotations

from typing import Any, ClassVar

import gymnasium as gym
import numpy as np

from lbcx.building import physics as phy
from lbcx.building.physics import N_ACTIONS, Building
from lbcx.features import Features
from lbcx.scenario import Scenario


def unit_to_box(building: Building, a: np.ndarray) -> np.ndarray:
    """Actions in ``[-1, 1]^6`` (clipped first) to the action box ``[lb, ub]``."""
    a = np.clip(np.asarray(a, dtype=float), -1.0, 1.0)
    return building.lb + 0.5 * (a + 1.0) * (building.ub - building.lb)


class SmallOfficeEnv(gym.Env):
    """The five-zone building under one DR program, a day per episode."""

    metadata: ClassVar[dict[str, Any]] = {"render_modes": []}

    def __init__(self, program: str = "tou", lookahead: int = 3, split: str = "train",
                 overrides: tuple[str, ...] = (), scenario: Scenario | None = None,
                 building: Building | None = None):
        if scenario is None or building is None:
            from lbcx.app import build, compose_config

            exp = build(compose_config([f"program={program}", f"lookahead={lookahead}", "progress=false",
                                        *overrides]))
            scenario, building = exp.scenario(split), exp.building
        self.scenario, self.building, self.lookahead = scenario, building, int(lookahead)
        self.features = Features(scenario.program, self.lookahead)
        # Features are scaled to O(1) (lbcx.features.FeatureScales); the bound only guards against nonsense.
        self.observation_space = gym.spaces.Box(-100.0, 100.0, (self.features.size,), np.float32)
        self.action_space = gym.spaces.Box(-1.0, 1.0, (N_ACTIONS,), np.float32)
        self._lb, self._ub = building.lb, building.ub
        self.day = 0
        self._day_sc: Scenario | None = None

    def action_to_u(self, action: np.ndarray) -> np.ndarray:
        """``[-1, 1]^6`` to the action box (clipped first)."""
        return unit_to_box(self.building, action)

    def u_to_action(self, u: np.ndarray) -> np.ndarray:
        """The inverse of :meth:`action_to_u` (for replaying schedules)."""
        return (2.0 * (np.asarray(u, dtype=float) - self._lb) / (self._ub - self._lb) - 1.0).astype(np.float32)

    def _obs(self) -> np.ndarray:
        t = min(self.t, self.scenario.n_steps - 1)  # after the last step: that step's forecasts
        obs = self._day_sc.observe(self.building, t, self.x[None], self.u_prev[None], self.lookahead)
        return self.features(obs)[0].astype(np.float32)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        n = self.scenario.n_days
        day = (options or {}).get("day")
        self.day = int(self.np_random.integers(n)) if day is None else int(day)
        if not 0 <= self.day < n:
            raise ValueError(f"options.day={self.day}: the scenario has days 0..{n - 1}")
        self._day_sc = self.scenario.subset([self.day])
        self._stages = self._day_sc.stages
        self.t = 0
        self.x = self.building.state_from_temps(self.scenario.T0[self.day])
        self.u_prev = self.building.u_min_power
        return self._obs(), {"date": self.scenario.days[self.day].strftime("%Y-%m-%d")}

    def step(self, action: np.ndarray):
        if self._day_sc is None:
            raise RuntimeError("step() before reset()")
        if self.t >= self.scenario.n_steps:
            raise RuntimeError("step() after the end of the day; call reset()")
        sc, t = self._day_sc, self.t
        u = self.action_to_u(action)
        x, terms = phy.plant_step(self.building, self.x[None], u[None], sc.w[:, t], self._stages.at(t))
        self.x, self.u_prev, self.t = x[0], u, t + 1
        info = {k: float(v[0]) for k, v in terms.items() if k in phy.COST_TERMS}
        return self._obs(), -info["cost"], self.t == sc.n_steps, False, info
