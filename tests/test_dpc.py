"""DPC and the shared features: the torch rollout is the simulator, gradients are right, training tracks."""

from __future__ import annotations

import mlflow
import numpy as np
import pytest
import torch

from lbcx.app import run
from lbcx.config import compose_config
from lbcx.controllers.constant import Constant
from lbcx.controllers.dpc import DPC, rollout, to_batch
from lbcx.learning.features import Features
from lbcx.loop.simulate import simulate


def test_features_layout_and_padding(short_tou, building):
    f = Features("tou", 4)
    x = building.state_from_temps(short_tou.T0)
    obs = short_tou.observe(building, short_tou.n_steps - 2, x, np.zeros((2, 6)), 4)  # 2 steps left
    v = f(obs)
    assert v.shape == (2, f.size) == (2, 10 + 6 * 4 + 24 + 2)
    t_oa = v[:, 10:14]
    assert np.allclose(t_oa[:, 2:], t_oa[:, 1:2])  # padded by repeating the last forecast
    assert np.allclose(t_oa[:, 0], (short_tou.w[:, -2, 0] - 24.0) / 6.0)
    onehot = v[:, 34:58]
    assert np.all(onehot.sum(1) == 1) and onehot[0, 13] == 1  # 13:50
    assert Features("rtp", 4).size == f.size + 4 and Features("pc", 4).size == f.size + 4
    table = f.exogenous_table(short_tou, building)
    assert np.allclose(table[short_tou.n_steps - 2], v[:, 10:])


def test_torch_rollout_is_the_simulator(short_tou, building):
    rng = np.random.default_rng(0)
    u = rng.uniform(building.lb, building.ub, size=(2, short_tou.n_steps, 6))

    class Schedule(Constant):
        def act(self, obs):
            return u[:, obs.t]

    ref = simulate(Schedule(building), short_tou, building)
    f = Features("tou", 3)
    batch = to_batch(short_tou, building, f, torch.float64, "cpu")
    cost, _ = rollout(None, batch, building, f, actions=torch.as_tensor(u))
    assert np.allclose(cost.numpy(), ref.daily_cost, rtol=1e-12)
    # In pieces of 5 steps (as training runs it, there compiled) the same numbers to the last bit.
    pieces, acts = rollout(None, batch, building, f, actions=torch.as_tensor(u), chunk=5)
    assert torch.equal(pieces, cost) and torch.equal(acts, torch.as_tensor(u))


def test_randomized_training_rolls_each_day_through_its_own_drawn_building(short_tou, building):
    """Domain randomisation: the ensemble of [days, 5] coefficients steps each day exactly as that
    day's own perturbed building does in the numpy simulator, from the randomised start; draws are
    lbcx.plants.rom.draw's, so a zero spread gives the model back."""
    import dataclasses

    from lbcx.plants.rom import draw

    d = DPC(building, "tou", 3, hidden=[8], trainer={"dtype": "float64", "randomize_dynamics": 0.1,
                                                      "randomize_gains": 0.2, "randomize_T0_k": 1.0},
            progress=False)
    batch = to_batch(short_tou, building, d.features, torch.float64, "cpu")
    drawn, ensemble = d.ensemble(batch, np.random.default_rng(3))
    A, B = draw(building, 0.1, 0.2, np.random.default_rng(3), 2)
    assert np.allclose(ensemble.A.numpy(), A) and not np.allclose(A[0], A[1])
    T0 = np.array([[building.C[z] * v + building.mean_output[z] for z, v in enumerate(x)] for x in drawn.x0.numpy()])
    assert 0.1 < np.abs(T0 - short_tou.T0).mean() < 3.0
    u = np.random.default_rng(0).uniform(building.lb, building.ub, size=(2, short_tou.n_steps, 6))
    cost, _ = rollout(None, drawn, ensemble, d.features, actions=torch.as_tensor(u))
    for day in range(2):
        own = dataclasses.replace(building, A=tuple(A[day]), B=tuple(tuple(r) for r in B[:, day]))

        class Schedule(Constant):
            def act(self, obs, day=day):
                return u[day:day + 1, obs.t]

        sc = dataclasses.replace(short_tou.subset([day]), T0=T0[day:day + 1])
        assert cost[day].item() == pytest.approx(simulate(Schedule(own), sc, own).daily_cost[0], rel=1e-12)
    assert np.allclose(draw(building, 0.0, 0.0, np.random.default_rng(1), 2)[0], building.A)
    with pytest.raises(ValueError, match=r"trainer.randomize_dynamics, trainer.randomize_gains, "
                                         r"trainer.randomize_T0_k: must be >= 0"):
        DPC(building, "tou", 3, hidden=[8], trainer={"randomize_gains": -0.1})


def test_robust_preset_trains_on_drawn_buildings_and_the_default_does_not():
    """trainer=dpc_robust: the spreads, start spread and epochs chosen on the validation week
    (docs/decisions.md); the default DPC trainer stays the paper's (no randomisation, 100 epochs); the
    preset on another controller is refused, naming the trainer it takes."""
    from lbcx.config import ConfigError, compose_config
    from lbcx.experiment.assembly import build

    robust = build(compose_config(["controller=dpc", "trainer=dpc_robust"])).controller().cfg
    assert (robust["randomize_dynamics"], robust["randomize_gains"], robust["randomize_T0_k"],
            robust["epochs"]) == (0.1, 0.2, 1.0, 300)
    plain = build(compose_config(["controller=dpc"])).controller().cfg
    assert (plain["randomize_dynamics"], plain["randomize_gains"], plain["epochs"]) == (0.0, 0.0, 100)
    with pytest.raises(ConfigError, match="does not fit controller=rlc: it takes trainer=ppo"):
        build(compose_config(["controller=rlc", "trainer=dpc_robust"]))


@pytest.mark.parametrize("compile_steps", [0, 3])
def test_gradient_matches_finite_differences(short_tou, building, compile_steps):
    """The training rollout's gradient, eager and compiled (in pieces of 3 of the 12 steps), against
    central differences of the eager rollout's cost, which the training rollout gives to round-off."""
    sc = short_tou.subset([0, 1])
    sc = type(sc)(**{**sc.__dict__, "w": sc.w[:, :12], "price": sc.price[:, :12],
                     "price_forecast": sc.price_forecast[:, :12], "band_lo": sc.band_lo[:12],
                     "band_hi": sc.band_hi[:12], "times": sc.times[:12]})
    d = DPC(building, "tou", 3, hidden=[8], trainer={"dtype": "float64", "compile_steps": compile_steps},
            progress=False)
    batch = to_batch(sc, building, d.features, torch.float64, "cpu")
    weight = d.policy.net[0].weight

    def loss() -> torch.Tensor:
        return rollout(d.policy, batch, building, d.features)[0].mean()

    d.policy.zero_grad()
    trained = d.train_rollout(batch).mean()
    trained.backward()
    assert trained.item() == pytest.approx(loss().item(), rel=1e-12)
    g = weight.grad[3, 1].item()
    eps = 1e-6
    with torch.no_grad():
        weight[3, 1] += eps
        up = loss().item()
        weight[3, 1] -= 2 * eps
        down = loss().item()
        weight[3, 1] += eps
    assert g != 0 and (up - down) / (2 * eps) == pytest.approx(g, rel=1e-5)


def test_same_seed_same_curve(short_tou, building):
    curves = []
    for _ in range(2):
        d = DPC(building, "tou", 3, hidden=[16], trainer={"epochs": 3, "batch_days": 1, "compile_steps": 0},
                progress=False)
        d.fit(short_tou)
        curves.append([h["train/cost_mean"] for h in d.history])
    assert curves[0] == curves[1]


TRAIN = ["controller=dpc", "lookahead=3", "days.train.limit=2", "days.val.limit=1", "days.test.limit=1",
         "days.start_step=120", "days.n_steps=24", "controller.hidden=[16]", "trainer.val_every=1",
         "trainer.checkpoint_every=1", "trainer.lr=1e-2", "trainer.compile_steps=0", "baseline=false",
         "progress=false"]


def test_training_tracks_checkpoints_and_resumes(store, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    client = mlflow.MlflowClient(store)
    first = run(compose_config([*TRAIN, "trainer.epochs=4", f"mlflow.tracking_uri={store}"])).iloc[0]
    rid = first["run_id"]
    curve = client.get_metric_history(rid, "train/cost_mean")
    assert [m.step for m in curve] == [2, 4, 6, 8]  # episodes (days) seen
    assert curve[-1].value < curve[0].value  # training lowers the cost
    assert len(client.get_metric_history(rid, "val/cost_mean")) == 4
    assert len(client.get_metric_history(rid, "train/wall_s")) == 4
    assert {"checkpoints/best.pt", "checkpoints/last.pt"} <= {a.path for a in client.list_artifacts(rid, "checkpoints")}
    # Resume: the new run continues at epoch 4 and shows the whole curve.
    second = run(compose_config([*TRAIN, "trainer.epochs=6", f"trainer.resume_from={rid}",
                                 f"mlflow.tracking_uri={store}"])).iloc[0]
    steps = [m.step for m in client.get_metric_history(second["run_id"], "train/cost_mean")]
    assert steps == [2, 4, 6, 8, 10, 12]
    # Evaluation alone from the first run's best checkpoint reproduces its test cost.
    again = run(compose_config([*TRAIN, f"controller.checkpoint={rid}", f"mlflow.tracking_uri={store}"])).iloc[0]
    assert again["cost_mean"] == pytest.approx(first["cost_mean"], rel=1e-6)
    assert client.get_run(again["run_id"]).data.metrics["train/time_s"] < 5
    # Another network than the checkpoint's is one clear error naming the setting, not torch's size mismatch.
    other = [*TRAIN, f"controller.checkpoint={rid}", "controller.hidden=[8]", f"mlflow.tracking_uri={store}"]
    with pytest.raises(ValueError, match=r"layers \[16\], this config builds \[8\]: set controller.hidden=\[16\]"):
        run(compose_config(other))


@pytest.mark.parametrize("left_as", ["FAILED", "RUNNING"])
def test_interrupted_learner_is_resumed_on_rerun(store, left_as, tmp_path, monkeypatch):
    """Re-running the config of an interrupted training run resumes it from its last checkpoint: a run that
    crashed (FAILED), or one killed outright, which never ends itself (RUNNING) and is then marked KILLED."""
    monkeypatch.chdir(tmp_path)
    cfg = [*TRAIN, "trainer.epochs=2", f"mlflow.tracking_uri={store}"]
    first = run(compose_config(cfg)).iloc[0]
    client = mlflow.MlflowClient(store)
    client.update_run(first["run_id"], status=left_as)  # as if interrupted after its last checkpoint
    second = run(compose_config(cfg)).iloc[0]
    assert second["run_id"] != first["run_id"]
    assert client.get_run(second["run_id"]).data.params["controller.trainer.resume_from"] == first["run_id"]
    assert [m.step for m in client.get_metric_history(second["run_id"], "train/cost_mean")] == [2, 4]
    assert client.get_run(first["run_id"]).info.status == {"FAILED": "FAILED", "RUNNING": "KILLED"}[left_as]
    assert client.get_run(second["run_id"]).info.status == "FINISHED"


def test_bad_checkpoint_is_one_clear_error(store, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(ValueError, match=r"controller.checkpoint=nope: no such run in sqlite:///"):
        run(compose_config([*TRAIN, "controller.checkpoint=nope", f"mlflow.tracking_uri={store}"]))
    assert len(mlflow.search_runs(search_all_experiments=True)) == 0  # refused before OPT or any run


def test_settings_are_checked_against_the_trainer_schema_and_the_program_sizes(building):
    """A learner built in Python gets its trainer's defaults from lbcx.learning.trainers, refuses unknown
    trainer keys, and refuses a program its hidden_by_program does not size."""
    from lbcx.learning.trainers import DPCTrainer

    d = DPC(building, "tou", 3, hidden=[8], trainer={"epochs": 3}, progress=False)
    assert d.cfg["epochs"] == 3 and d.cfg["lr"] == DPCTrainer().lr and "name" not in d.cfg
    with pytest.raises(ValueError, match=r"trainer: unknown key\(s\) \['epoch'\]"):
        DPC(building, "tou", 3, hidden=[8], trainer={"epoch": 3})
    with pytest.raises(ValueError, match=r"controller\.hidden_by_program has no entry for program 'pc'"):
        DPC(building, "pc", 3, hidden_by_program={"tou": [8]})
    assert DPC(building, "pc", 3, hidden_by_program={"pc": [4, 4]}).hidden_layers == [4, 4]
    with pytest.raises(ValueError, match=r"trainer.compile_steps=-1: expected >= 0 \(0: eager\)"):
        DPC(building, "tou", 3, hidden=[8], trainer={"compile_steps": -1})


def test_no_cpp_compiler_is_one_clear_error_before_training(building, monkeypatch):
    import torch._inductor.cpp_builder as cpp

    def missing() -> str:
        raise cpp.exc.InvalidCxxCompiler

    monkeypatch.setattr(cpp, "get_cpp_compiler", missing)
    with pytest.raises(ValueError, match=r"none was found \(install g\+\+, or set CXX\): or set trainer.compile_steps"):
        DPC(building, "tou", 3, hidden=[8])
    assert DPC(building, "tou", 3, hidden=[8], trainer={"compile_steps": 0}).cfg["compile_steps"] == 0


def test_the_chosen_checkpoint_depends_on_the_validation_days_only(tmp_path, monkeypatch):
    """Moving the test days (a planted change) moves neither the validation curve nor the checkpoint
    kept for the test: the test days are touched once, by the final evaluation."""
    monkeypatch.chdir(tmp_path)
    kept = []
    for i, day in enumerate(("2020-08-05", "2020-08-20")):
        uri = f"sqlite:///{tmp_path}/s{i}/mlflow.db"
        r = run(compose_config([*TRAIN, "trainer.epochs=3", f"days.test.dates=[{day}]",
                                f"mlflow.tracking_uri={uri}"])).iloc[0]
        client = mlflow.MlflowClient(uri)
        val = [m.value for m in client.get_metric_history(r["run_id"], "val/cost_mean")]
        best = torch.load(client.download_artifacts(r["run_id"], "checkpoints/best.pt", str(tmp_path / f"b{i}")),
                          weights_only=True)
        tags = client.get_run(r["run_id"]).data.tags
        kept.append((val, best["epoch"], best["policy"], r["cost_mean"], tags["val_days"]))
    (val0, epoch0, pol0, cost0, tag0), (val1, epoch1, pol1, cost1, tag1) = kept
    assert len(val0) == 3 and val0 == val1 and epoch0 == epoch1
    assert all(torch.equal(pol0[k], pol1[k]) for k in pol0)
    assert cost0 != cost1  # the test itself did see other days
    assert tag0 == tag1 == "2020-07-25..2020-07-25 (1)"


def test_a_run_that_differs_only_in_its_test_reuses_the_training(store, tmp_path, monkeypatch):
    """A perturbed plant changes only the test: the run loads the nominal run's best checkpoint (no second
    training) and scores it as that checkpoint scores on the perturbed plant.  A noisy forecast, which
    training also sees by default, trains anew."""
    monkeypatch.chdir(tmp_path)
    cfg = [*TRAIN, "trainer.epochs=2", f"mlflow.tracking_uri={store}"]
    first = run(compose_config(cfg)).iloc[0]
    shifted = run(compose_config([*cfg, "plant=perturbed"])).iloc[0]
    client = mlflow.MlflowClient(store)
    tags, params = (lambda r: (r.data.tags, r.data.params))(client.get_run(shifted["run_id"]))
    assert tags["trained_by"] == first["run_id"] and params["controller.checkpoint"] == first["run_id"]
    assert tags["training_key"] == client.get_run(first["run_id"]).data.tags["training_key"]
    assert client.get_metric_history(shifted["run_id"], "val/cost_mean") == []  # it did not train
    assert 0.05 < client.get_run(first["run_id"]).data.metrics["train/peak_rss_gb"] < 64
    assert "train/peak_rss_gb" not in client.get_run(shifted["run_id"]).data.metrics  # it trained nothing
    loaded = run(compose_config([*cfg, "plant=perturbed", f"controller.checkpoint={first['run_id']}"])).iloc[0]
    assert loaded["run_id"] != shifted["run_id"] and loaded["cost_mean"] == shifted["cost_mean"] != first["cost_mean"]
    for other in ("forecast=noisy", "trainer.lr=2e-2"):  # what training sees: a training of its own
        again = run(compose_config([*cfg, other])).iloc[0]
        assert "trained_by" not in client.get_run(again["run_id"]).data.tags
        assert len(client.get_metric_history(again["run_id"], "val/cost_mean")) == 2
