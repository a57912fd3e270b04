"""The Gymnasium environment: API-conformant, and its reward is minus the simulator's cost."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from lbcx.controllers.constant import Constant
from lbcx.envs import SmallOfficeEnv, SmallOfficeVecEnv
from lbcx.experiment.environments import ENV_ID
from lbcx.loop.simulate import simulate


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


def _schedule(building, scenario):
    return np.random.default_rng(0).uniform(building.lb, building.ub, size=(scenario.n_steps, 6))


def test_vector_env_days_cost_what_the_single_env_and_the_simulator_charge(short_tou, building):
    """Two days stepped as one batch: each day's return is minus the simulator's cost of that day, its
    observations are the single env's, all episodes end together and the next step starts new days."""
    u = _schedule(building, short_tou)

    class Schedule(Constant):
        def act(self, obs):
            return np.repeat(u[obs.t][None], obs.x.shape[0], axis=0)

    ref = simulate(Schedule(building), short_tou, building).daily_cost
    vec = SmallOfficeVecEnv(2, lookahead=3, scenario=short_tou, building=building, reward_scale=0.5)
    single = SmallOfficeEnv(lookahead=3, scenario=short_tou, building=building)
    obs, _ = vec.reset(seed=0, options={"days": [1, 0]})
    first, _ = single.reset(options={"day": 0})
    assert obs.shape == (2, single.features.size) and obs.dtype == np.float32
    np.testing.assert_array_equal(obs[1], first)
    total = np.zeros(2)
    for t in range(short_tou.n_steps):
        a = np.repeat(single.u_to_action(u[t])[None], 2, axis=0)
        obs, reward, term, trunc, info = vec.step(a)
        first, _, done, _, _ = single.step(a[1])
        assert done == (t == short_tou.n_steps - 1)
        np.testing.assert_allclose(obs[1], first, rtol=1e-6)
        assert term.tolist() == [t == short_tou.n_steps - 1] * 2 and not trunc.any() and info == {}
        total += reward
    np.testing.assert_allclose(-total / 0.5, ref[[1, 0]], rtol=1e-7)
    obs, reward, term, trunc, _ = vec.step(np.zeros((2, 6), np.float32))  # next-step autoreset
    assert reward.tolist() == [0.0, 0.0] and not term.any() and not trunc.any()
    assert vec.batch.t == 0


def test_vector_env_holds_each_action_for_action_repeat_steps(short_tou, building):
    """action_repeat=5 on a 48-step day: 10 steps, the last holding its action for the day's 3 remaining
    plant steps; each step's reward is minus the cost of the plant steps it held, so the day's return is
    minus the simulator's cost of the held schedule, and its observations are the single env's there."""
    u = _schedule(building, short_tou)

    class Held(Constant):
        def act(self, obs):
            return np.repeat(u[obs.t - obs.t % 5][None], obs.x.shape[0], axis=0)

    ref = simulate(Held(building), short_tou, building).daily_cost
    vec = SmallOfficeVecEnv(2, lookahead=3, scenario=short_tou, building=building, action_repeat=5)
    single = SmallOfficeEnv(lookahead=3, scenario=short_tou, building=building)
    vec.reset(options={"days": [0, 1]})
    single.reset(options={"day": 1})
    total, steps = np.zeros(2), 0
    while True:
        a = np.repeat(single.u_to_action(u[5 * steps])[None], 2, axis=0)
        obs, reward, term, _, _ = vec.step(a)
        for _ in range(min(5, short_tou.n_steps - 5 * steps)):
            first, _, _, _, _ = single.step(a[1])
        np.testing.assert_allclose(obs[1], first, rtol=1e-6)
        total, steps = total + reward, steps + 1
        if term.all():
            break
    assert steps == 10 and vec.batch.t == short_tou.n_steps
    np.testing.assert_allclose(-total, ref, rtol=1e-7)
    with pytest.raises(ValueError, match="action_repeat=0: must be >= 1"):
        SmallOfficeVecEnv(1, scenario=short_tou, building=building, action_repeat=0)


def test_vector_env_is_registered_seeded_and_refuses_bad_days(short_tou, building):
    vec = gym.make_vec(ENV_ID, num_envs=3, vectorization_mode="vector_entry_point", scenario=short_tou,
                       building=building)
    assert isinstance(vec.unwrapped, SmallOfficeVecEnv) and vec.observation_space.shape[0] == 3
    env = SmallOfficeVecEnv(16, scenario=short_tou, building=building)
    draws = [env.reset(seed=s) and env.batch.days.tolist() for s in (4, 4, 5)]
    assert draws[0] == draws[1] != draws[2] and set(draws[0]) == {0, 1}
    with pytest.raises(ValueError, match=r"options\.days has 2 days for num_envs=16"):
        env.reset(options={"days": [0, 1]})
    with pytest.raises(ValueError, match=r"options\.days=2: the scenario has days 0\.\.1"):
        SmallOfficeVecEnv(1, scenario=short_tou, building=building).reset(options={"days": [2]})
    with pytest.raises(ValueError, match="num_envs=0"):
        SmallOfficeVecEnv(0, scenario=short_tou, building=building)
