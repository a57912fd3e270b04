"""The small office as Gymnasium environments: one episode is one day.

* observation: the feature vector of eq. 14 (:mod:`lbcx.learning.features`, the one
  DPC uses), float32;
* action: the 6-D box normalised to ``[-1, 1]`` (clipped, then scaled to
  ``[lb, ub]``), so off-the-shelf policies with Gaussian heads fit it;
* reward: minus the stage cost of :func:`lbcx.building.physics.plant_step`
  (the one cost definition), charged on the realised price;
* reset: random days of the split (seeded through ``reset(seed=...)``), or
  ``options={"day": i}`` (``"days"`` for the vector env); every episode starts
  from the scenario's ``T0``.

:class:`SmallOfficeEnv` is one day at a time (its cost terms in ``info``);
:class:`SmallOfficeVecEnv` steps ``num_envs`` days as one batch, which is what
RLC samples from: every episode lasts the day's ``n_steps``, so the batch's
days start and end together and one observation and one plant step serve them
all.  Both step :class:`DayBatch`, the one loop body: the exact bilinear plant
(the simulator's own step) and the observation of :meth:`Scenario.observe`.
"""

from __future__ import annotations

from typing import Any, ClassVar

import gymnasium as gym
import numpy as np

from lbcx.building import physics as phy
from lbcx.building.physics import N_ACTIONS, Building
from lbcx.inputs.scenario import Scenario
from lbcx.learning.features import Features, box_to_unit, unit_to_box


def _spaces(features: Features) -> tuple[gym.spaces.Box, gym.spaces.Box]:
    # Features are scaled to O(1) (lbcx.learning.features.FeatureScales); the bound only guards against nonsense.
    return (gym.spaces.Box(-100.0, 100.0, (features.size,), np.float32),
            gym.spaces.Box(-1.0, 1.0, (N_ACTIONS,), np.float32))


class DayBatch:
    """A batch of days of one scenario stepped together from step 0: state, previous action, clock."""

    def __init__(self, scenario: Scenario, building: Building, lookahead: int) -> None:
        self.scenario, self.building, self.lookahead = scenario, building, int(lookahead)
        self.features = Features(scenario.program, self.lookahead)
        self.days = np.zeros(0, dtype=int)
        self.t = 0
        self._sc: Scenario | None = None

    def start(self, days: np.ndarray, key: str = "days") -> np.ndarray:
        """Start ``days`` (indices into the scenario) from ``T0``; their first observations ``[B, size]``.

        A day out of range is refused naming the reset option ``key`` it came from.
        """
        n = self.scenario.n_days
        days = np.asarray(days, dtype=int)
        bad = days[(days < 0) | (days >= n)]
        if bad.size:
            raise ValueError(f"options.{key}={int(bad[0])}: the scenario has days 0..{n - 1}")
        self.days, self._sc, self.t = days, self.scenario.subset(days), 0
        self._stages = self._sc.stages
        self.x = self.building.state_from_temps(self._sc.T0)
        self.u_prev = np.repeat(self.building.u_min_power[None], len(days), axis=0)
        return self.observe()

    def observe(self) -> np.ndarray:
        """The features of the current step (after the last step: that step's forecasts), float32."""
        t = min(self.t, self.scenario.n_steps - 1)
        obs = self._sc.observe(self.building, t, self.x, self.u_prev, self.lookahead)
        return self.features(obs).astype(np.float32)

    def step(self, action: np.ndarray) -> dict[str, np.ndarray]:
        """Apply ``action`` ``[B, 6]`` in ``[-1, 1]`` to every day; the step's cost terms ``[B]``."""
        if self._sc is None:
            raise RuntimeError("step() before reset()")
        if self.t >= self.scenario.n_steps:
            raise RuntimeError("step() after the end of the day; call reset()")
        u = unit_to_box(self.building, action)
        self.x, terms = phy.plant_step(self.building, self.x, u, self._sc.w[:, self.t], self._stages.at(self.t))
        self.u_prev, self.t = u, self.t + 1
        return terms

    def hold(self, action: np.ndarray, repeat: int) -> np.ndarray:
        """Apply ``action`` for ``repeat`` steps (fewer at the day's end); their summed cost ``[B]``."""
        cost = self.step(action)["cost"]
        for _ in range(min(int(repeat) - 1, self.scenario.n_steps - self.t)):
            cost = cost + self.step(action)["cost"]
        return np.asarray(cost, dtype=float)

    @property
    def done(self) -> bool:
        return self.t == self.scenario.n_steps


class SmallOfficeEnv(gym.Env):
    """The five-zone building under one DR program, a day per episode."""

    metadata: ClassVar[dict[str, Any]] = {"render_modes": []}

    def __init__(self, scenario: Scenario, building: Building, lookahead: int = 3):
        self.batch = DayBatch(scenario, building, lookahead)
        self.scenario, self.building, self.lookahead = scenario, building, self.batch.lookahead
        self.features = self.batch.features
        self.observation_space, self.action_space = _spaces(self.features)
        self.day = 0

    def action_to_u(self, action: np.ndarray) -> np.ndarray:
        """``[-1, 1]^6`` to the action box (clipped first)."""
        return unit_to_box(self.building, action)

    def u_to_action(self, u: np.ndarray) -> np.ndarray:
        """The inverse of :meth:`action_to_u` (for replaying schedules)."""
        return box_to_unit(self.building, u)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        day = (options or {}).get("day")
        self.day = int(self.np_random.integers(self.scenario.n_days)) if day is None else int(day)
        obs = self.batch.start(np.array([self.day]), key="day")
        return obs[0], {"date": self.scenario.days[self.day].strftime("%Y-%m-%d")}

    def step(self, action: np.ndarray):
        terms = self.batch.step(np.asarray(action)[None])
        info = {k: float(v[0]) for k, v in terms.items() if k in phy.COST_TERMS}
        return self.batch.observe()[0], -info["cost"], self.batch.done, False, info


class SmallOfficeVecEnv(gym.vector.VectorEnv):
    """``num_envs`` days of the building stepped as one batch (Gymnasium's vector API, next-step autoreset).

    Every day has the scenario's ``n_steps``, so all episodes end on the same step; the step after
    that starts a fresh draw of ``num_envs`` days (reward 0, not terminated), as Gymnasium's
    ``NEXT_STEP`` autoreset does and RLlib's env runners expect.  ``reward_scale`` multiplies the
    rewards (PPO's value loss is clipped; the cost itself is unchanged).  ``action_repeat``: each
    step holds its action for that many plant steps (fewer at the day's end) and rewards their
    summed cost, so a day is ``ceil(n_steps / action_repeat)`` steps.  ``infos`` are empty: the
    cost terms are :class:`SmallOfficeEnv`'s.
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": [], "autoreset_mode": gym.vector.AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int, scenario: Scenario, building: Building, lookahead: int = 3,
                 reward_scale: float = 1.0, action_repeat: int = 1):
        if int(num_envs) < 1:
            raise ValueError(f"num_envs={num_envs}: must be >= 1")
        if int(action_repeat) < 1:
            raise ValueError(f"action_repeat={action_repeat}: must be >= 1 (plant steps an action is held)")
        self.action_repeat = int(action_repeat)
        self.batch = DayBatch(scenario, building, lookahead)
        self.scenario, self.building, self.features = scenario, building, self.batch.features
        self.num_envs, self.reward_scale = int(num_envs), float(reward_scale)
        self.single_observation_space, self.single_action_space = _spaces(self.features)
        self.observation_space = gym.vector.utils.batch_space(self.single_observation_space, self.num_envs)
        self.action_space = gym.vector.utils.batch_space(self.single_action_space, self.num_envs)
        self._autoreset = False

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """Start ``num_envs`` days drawn with replacement, or ``options={"days": [...]}``."""
        super().reset(seed=seed)
        days = (options or {}).get("days")
        if days is None:
            days = self.np_random.integers(self.scenario.n_days, size=self.num_envs)
        elif len(days) != self.num_envs:
            raise ValueError(f"options.days has {len(days)} days for num_envs={self.num_envs}")
        self._autoreset = False
        return self.batch.start(np.asarray(days)), {}

    def step(self, actions: np.ndarray):
        if self._autoreset:
            obs, _ = self.reset()
            zeros = np.zeros(self.num_envs, dtype=bool)
            return obs, np.zeros(self.num_envs), zeros, zeros, {}
        cost = self.batch.hold(np.asarray(actions).reshape(self.num_envs, N_ACTIONS), self.action_repeat)
        done = self.batch.done
        self._autoreset = done
        return (self.batch.observe(), -self.reward_scale * cost,
                np.full(self.num_envs, done), np.zeros(self.num_envs, dtype=bool), {})
