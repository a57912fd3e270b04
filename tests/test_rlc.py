"""RLC: a tiny PPO run through the app trains, tracks, checkpoints, resumes and evaluates (slow: Ray)."""

from __future__ import annotations

import mlflow
import pytest
from hydra.errors import ConfigCompositionException

from lbcx.app import run
from lbcx.config import compose_config

TINY = ["controller=rlc", "lookahead=3", "days.train.limit=2", "days.val.limit=1", "days.test.limit=1",
        "days.start_step=120", "days.n_steps=24", "controller.hidden=[16]", "trainer.train_batch_size=96",
        "trainer.minibatch_size=48",
        "trainer.num_epochs=2", "trainer.val_every=1", "trainer.checkpoint_every=1", "trainer.num_env_runners=1",
        "trainer.num_envs_per_env_runner=1",
        "trainer.num_cpus=2", "baseline=false", "progress=false"]


@pytest.mark.slow
def test_tiny_ppo_run_tracks_resumes_and_evaluates(store, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    client = mlflow.MlflowClient(store)
    first = run(compose_config([*TINY, "trainer.iterations=2", f"mlflow.tracking_uri={store}"])).iloc[0]
    rid = first["run_id"]
    assert client.get_run(rid).info.status == "FINISHED"
    curve = client.get_metric_history(rid, "train/cost_mean")
    # 96 env steps = 12 episodes of 8 decisions (24 plant steps, each decision held for 3 of them)
    assert len(curve) == 2 and [m.step for m in curve] == [12, 24]
    assert [m.value for m in client.get_metric_history(rid, "train/env_steps")] == [96, 192]
    assert len(client.get_metric_history(rid, "val/cost_mean")) == 2
    paths = {a.path for a in client.list_artifacts(rid, "checkpoints")}
    assert {"checkpoints/best", "checkpoints/last"} <= paths
    # Resume continues the iteration count and the curve, and carries the best policy so far along.
    second = run(compose_config([*TINY, "trainer.iterations=3", f"trainer.resume_from={rid}",
                                 f"mlflow.tracking_uri={store}"])).iloc[0]
    assert [m.step for m in client.get_metric_history(second["run_id"], "train/cost_mean")] == [12, 24, 36]
    assert "checkpoints/best" in {a.path for a in client.list_artifacts(second["run_id"], "checkpoints")}
    # Resumed with its budget already spent: no iteration runs, and the run tests the best policy it resumed.
    spent = run(compose_config([*TINY, "trainer.iterations=2", "trainer.checkpoint_every=2",
                                f"trainer.resume_from={rid}", f"mlflow.tracking_uri={store}"])).iloc[0]
    assert spent["run_id"] not in (rid, second["run_id"])
    assert len(client.get_metric_history(spent["run_id"], "train/cost_mean")) == 2
    assert spent["cost_mean"] == pytest.approx(first["cost_mean"], rel=1e-6)
    # Evaluation alone from the best checkpoint reproduces the first run's test cost.
    again = run(compose_config([*TINY, f"controller.checkpoint={rid}", f"mlflow.tracking_uri={store}"])).iloc[0]
    assert again["cost_mean"] == pytest.approx(first["cost_mean"], rel=1e-6)


def test_policy_decides_every_action_repeat_steps_and_holds_between(short_tou):
    """At the test RLC asks its policy every trainer.action_repeat steps of the day (from each day's
    step 0) and holds that action between, as the environment it trained in does."""
    import numpy as np
    import torch

    from lbcx.experiment.assembly import build
    from lbcx.loop.simulate import simulate

    exp = build(compose_config([*TINY, "trainer.action_repeat=5"]))
    rlc = exp.controller()
    asked = []

    class Module:  # the mean action grows with each call: a held action is one the policy gave earlier
        def forward_inference(self, batch):
            asked.append(len(asked))
            mean = torch.full((batch["obs"].shape[0], 6), -1.0 + 0.01 * len(asked))
            return {"action_dist_inputs": torch.cat([mean, torch.zeros_like(mean)], dim=1)}

    rlc._module = Module()
    for _ in range(2):  # a second rollout starts deciding afresh at its step 0
        rollout = simulate(rlc, short_tou, exp.building, 3)
        assert len(asked) in (10, 20)
        calls = np.repeat(np.arange(len(asked) - 10, len(asked)), 5)[: short_tou.n_steps]
        expected = np.stack([exp.building.lb + 0.5 * (0.01 * (c + 1)) * (exp.building.ub - exp.building.lb)
                             for c in calls])
        np.testing.assert_allclose(rollout.u[0], expected, rtol=1e-6)  # the policy runs in float32
    with pytest.raises(ValueError, match=r"trainer.action_repeat=0: expected an integer >= 1"):
        build(compose_config([*TINY, "trainer.action_repeat=0"])).controller()


def test_ppo_sees_scaled_rewards_of_the_same_env(short_tou, building):
    """RLC's env creator scales the reward (PPO's value loss is clipped); the cost itself is unchanged."""
    import numpy as np

    from lbcx.controllers.rlc import _env_creator

    cfg = {"scenario": short_tou, "building": building, "lookahead": 3}
    plain, scaled = _env_creator({**cfg, "reward_scale": 1.0}), _env_creator({**cfg, "reward_scale": 0.01})
    for env in (plain, scaled):
        env.reset(seed=0, options={"day": 1})
    a = np.full(6, 0.3, dtype=np.float32)
    for _ in range(5):
        _, r1, _, _, info1 = plain.step(a)
        _, r2, _, _, info2 = scaled.step(a)
        assert r1 == pytest.approx(-info1["cost"]) and r2 == pytest.approx(0.01 * r1, rel=1e-12)
        assert info2["cost"] == info1["cost"] > 0


@pytest.mark.slow
@pytest.mark.parametrize("free", [False, True])
def test_initial_log_std_reaches_the_learner_and_the_samplers(free: bool):
    """trainer.init_log_std sets the policy's starting log std for every state, where PPO learns and samples,
    whether the network outputs it per state or learns one vector (free_log_std)."""
    import numpy as np
    import torch

    from lbcx.controllers.rlc import _set_initial_log_std
    from lbcx.experiment.assembly import build

    exp = build(compose_config([*TINY, "trainer.iterations=1", f"trainer.free_log_std={str(free).lower()}"]))
    rlc = exp.controller()
    rlc._ray()
    algo = rlc.algorithm_config(exp.scenario("train")).build_algo()
    try:
        _set_initial_log_std(algo, -1.5)
        obs = torch.randn(4, rlc.features.size)
        for module in (algo.get_module(), algo.env_runner_group.foreach_env_runner(lambda r: r.module)[-1]):
            dist = module.forward_inference({"obs": obs})["action_dist_inputs"].detach().numpy()
            assert np.allclose(dist[:, 6:], -1.5)
        state = next(iter(algo.learner_group.get_weights().values()))
        if free:
            assert state["pi.net.mlp.0.bias"].shape == (6,) and np.allclose(state["pi.log_std"], -1.5)
        else:
            assert np.allclose(np.asarray(state["pi.net.mlp.0.bias"])[6:], -1.5)
    finally:
        algo.stop()


def test_env_runners_step_their_days_as_one_batch(short_tou, building):
    """RLlib's vector entry point asks the creator for num_envs environments: one batch of days, its
    rewards scaled as the single env's; each runner's seed (RLlib: seed + runner index) draws its own days."""
    import numpy as np

    from lbcx.controllers.rlc import _env_creator
    from lbcx.envs import SmallOfficeVecEnv

    cfg = {"scenario": short_tou, "building": building, "lookahead": 3, "reward_scale": 0.01}
    vec, single = _env_creator({**cfg, "num_envs": 4}), _env_creator(cfg)
    assert isinstance(vec, SmallOfficeVecEnv) and vec.num_envs == 4
    vec.reset(options={"days": [1] * 4})
    single.reset(options={"day": 1})
    a = np.full((4, 6), 0.3, dtype=np.float32)
    _, r_vec, _, _, _ = vec.step(a)
    _, r_single, _, _, _ = single.step(a[0])
    np.testing.assert_allclose(r_vec, r_single, rtol=1e-12)

    def days(seed: int) -> list[int]:
        env = _env_creator({**cfg, "num_envs": 8})
        env.reset(seed=seed)
        return env.batch.days.tolist()

    assert days(7) == days(7) and days(7) != days(8)


def test_learning_rate_takes_a_schedule_and_refuses_a_bad_one():
    """trainer.lr: a number, or RLlib's [[env_steps, lr], ...] from step 0 (annealing); bad ones name the key
    when the controller is built, before Ray starts; the schedule reaches the PPO config as given."""
    from lbcx.controllers.rlc import lr_setting
    from lbcx.experiment.assembly import build

    assert lr_setting(3e-4) == 3e-4
    assert lr_setting([[0, 3e-4], [1e6, 3e-5]]) == [[0, 3e-4], [1000000, 3e-5]]
    for bad in ([[5, 3e-4]], [[0, 3e-4], [10, -1.0]], [[0, 1e-3], [10, 1e-4], [5, 1e-5]], [1, 2], "fast"):
        with pytest.raises(ValueError, match=r"trainer\.lr="):
            lr_setting(bad)
    exp = build(compose_config([*TINY, "trainer.lr=[[0,3e-4],[1000,1e-5]]"]))
    assert exp.controller().algorithm_config(exp.scenario("train")).lr == [[0, 3e-4], [1000, 1e-5]]
    with pytest.raises(ValueError, match=r"trainer\.lr="):
        build(compose_config([*TINY, "trainer.lr=[[1,3e-4]]"])).controller()


def test_ppo_stabilisers_reach_the_config_and_a_bad_clip_is_refused():
    """trainer.grad_clip / use_kl_loss / free_log_std reach PPO as set (default: clip 0.5, KL penalty, one
    learned log std; null / false give RLlib's own defaults back); a bad clip names its key."""
    from lbcx.experiment.assembly import build

    def ppo(*overrides: str):
        exp = build(compose_config([*TINY, *overrides]))
        return exp.controller().algorithm_config(exp.scenario("train"))

    default = ppo()
    assert (default.grad_clip, default.use_kl_loss, default.model_config["free_log_std"]) == (0.5, True, True)
    rllib = ppo("trainer.grad_clip=null", "trainer.use_kl_loss=false", "trainer.free_log_std=false")
    assert (rllib.grad_clip, rllib.use_kl_loss, rllib.model_config["free_log_std"]) == (None, False, False)
    for bad in ("0", "-1"):
        with pytest.raises(ValueError, match=r"trainer\.grad_clip="):
            build(compose_config([*TINY, f"trainer.grad_clip={bad}"])).controller()
    with pytest.raises(ConfigCompositionException, match=r"trainer\.grad_clip"):  # not a number: the schema's type
        compose_config([*TINY, "trainer.grad_clip=fast"])


def test_plateau_stop_waits_for_its_share_of_the_budget():
    """A validation plateau ends training only once trainer.plateau_after of the budget is used (PPO's
    validation cost can dip early and rise before it falls for good); a share outside [0, 1] is refused."""
    from lbcx.experiment.assembly import build

    def rlc(*overrides: str):
        over = [*TINY, "trainer.env_steps=1000", "trainer.plateau_checks=2", *overrides]
        return build(compose_config(over)).controller()

    flat = [{"iteration": i, "wall_s": float(i), "env_steps": 100.0 * (i + 1), "val/cost_mean": v}
            for i, v in enumerate([100.0, 90.0, 95.0, 93.0])]  # 400 of 1000 env steps; 2 checks above 90
    early, late = rlc(), rlc()
    early.history, late.history = flat, [*flat, {**flat[-1], "env_steps": 500.0}]
    assert not early.plateau and late.plateau  # the default waits for half the budget
    anytime = rlc("trainer.plateau_after=0")
    anytime.history = flat
    assert anytime.plateau
    with pytest.raises(ValueError, match=r"trainer\.plateau_after="):
        rlc("trainer.plateau_after=1.5")
