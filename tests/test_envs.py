"""The Gymnasium environment: API-conformant, and its reward is minus the simulator's cost."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from lbcx.controllers.constant import Constant
from lbcx.envs import ENV_ID, SmallOfficeEnv
from lbcx.simulate import simulate


def test_env_checker_passes(short_tou, building):
    check_env(SmallOfficeEnv(lookahead=3, scenario=short_tou, building=building), skip_render_check=True)


def test_episode_reward_is_minus_the_simulator_cost(short_tou, building):
    rng = np.random.default_rng(0)
    u = rng.uniform(building.lb, building.ub, size=(short_tou.n_steps, 6))

    class Schedule(Constant):
        def act(self, obs):
            return np.repeat(u[obs.t][None], obs.x.shape[0], axis=0)

    ref = simulate(Schedule(building), short_tou, building).daily_cost
    env = SmallOfficeEnv(lookahead=3, scenario=short_tou, building=building)
    for day in (0, 1):
        obs, info = env.reset(seed=0, options={"day": day})
        assert obs.shape == (env.features.size,) and info["date"] == short_tou.days[day].strftime("%Y-%m-%d")
        total, done, steps = 0.0, False, 0
        while not done:
            obs, reward, done, truncated, info = env.step(env.u_to_action(u[steps]))
            total, steps = total + reward, steps + 1
            assert not truncated and "comfort_cost" in info
        assert steps == short_tou.n_steps
        assert -total == pytest.approx(ref[day], rel=1e-7)  # actions pass through float32
    with pytest.raises(RuntimeError, match="after the end of the day"):
        env.step(np.zeros(6))


def test_registered_and_seeded(short_tou, building):
    assert ENV_ID in gym.registry
    env = SmallOfficeEnv(scenario=short_tou, building=building)
    days = [env.reset(seed=s)[1]["date"] for s in (1, 1, 2, 3, 4)]
    assert days[0] == days[1] and len(set(days)) == 2  # the same seed draws the same day; both days occur
    with pytest.raises(ValueError, match=r"options\.day=5"):
        env.reset(options={"day": 5})
