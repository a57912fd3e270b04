"""MPC-CL: theta = 0 is MPC-C, the layer's gradient is right, training tracks and resumes."""

from __future__ import annotations

import mlflow
import numpy as np
import pytest
import torch

from lbcx.app import run
from lbcx.config import compose_config
from lbcx.controllers.mpcc import MPCC
from lbcx.controllers.mpccl import MPCCL, horizons, terminal_window
from lbcx.inputs import select_days
from lbcx.inputs.programs import TOU
from lbcx.inputs.scenario import make_scenario
from lbcx.loop.simulate import simulate


@pytest.fixture(scope="module")
def hour_before_peak(inputs):
    """Two July days, 11:00-12:00 (12 steps)."""
    return make_scenario(inputs, TOU(), select_days("2020-07-06", "2020-07-07"), start_step=132, n_steps=12)


def test_terminal_windows():
    assert terminal_window(11.0, 12, 24) == 12  # horizon ends at 12:00
    assert terminal_window(23.5, 12, 24) == 23  # clipped to the end of the day
    assert terminal_window(6.0, 12, 4) == 1


def test_zero_theta_is_mpcc(short_tou, building):
    a, b = MPCC(building), MPCCL(building, lookahead=6, progress=False)
    ra, rb = simulate(a, short_tou, building, lookahead=6), simulate(b, short_tou, building, lookahead=6)
    assert a.failures == 0 and b.failures == 0
    assert np.abs(ra.u - rb.u).max() < 1e-4 and np.allclose(ra.daily_cost, rb.daily_cost, rtol=1e-7)  # solver tol
    # The layer's closed loop (torch plant) realises the same cost as the simulator.
    layer_cost = b.rollout(horizons(short_tou, building, 6, 24)).detach().numpy()
    assert np.allclose(layer_cost, ra.daily_cost, rtol=1e-4)


# Points away from active-set changes (the loss is piecewise smooth): seed 0's largest coordinate
# sits on a kink with a plan held for three steps (central differences at 0.01 / 0.03 / 0.1 disagree).
@pytest.mark.parametrize(("replan_every", "seed"), [(1, 0), (3, 1)])
def test_layer_gradient_matches_finite_differences(hour_before_peak, building, replan_every, seed):
    """d(realised cost)/d(theta) through every solve and the plant, on 2 days x 1 hour."""
    m = MPCCL(building, lookahead=6, progress=False)
    h = horizons(hour_before_peak, building, 6, 24)
    with torch.no_grad():
        m.theta[:] = torch.as_tensor(np.random.default_rng(seed).normal(scale=0.5, size=(24, 5)))
    m.rollout(h, replan_every=replan_every).mean().backward()
    grad = m.theta.grad.clone()
    j, z = np.unravel_index(int(grad.abs().argmax()), grad.shape)
    assert j in set(h.j) and abs(grad[j, z]) > 1e-3
    eps = 0.03
    with torch.no_grad():
        m.theta[j, z] += eps
        up = m.rollout(h, replan_every=replan_every).mean().item()
        m.theta[j, z] -= 2 * eps
        down = m.rollout(h, replan_every=replan_every).mean().item()
    assert (up - down) / (2 * eps) == pytest.approx(grad[j, z].item(), rel=0.05)


def test_replanning_every_third_step_applies_the_plan_in_between(hour_before_peak, building):
    m = MPCCL(building, lookahead=6, progress=False)
    h = horizons(hour_before_peak, building, 6, 24)
    layer, names = m.layer(6, False, h.stages.weights)
    plans = []

    def recorded(*args, **kwargs):
        out = layer(*args, **kwargs)
        plans.append(out[0].detach())
        return out

    m._layers[(6, False, h.stages.weights)] = (recorded, names)
    with torch.no_grad():
        m.rollout(h, replan_every=3)
    assert len(plans) == 4  # 12 steps: solved at steps 0, 3, 6 and 9
    # The plant ran the first three actions of each plan, which the plant step's clamp leaves alone here.
    with torch.no_grad():
        lb, ub = (torch.as_tensor(v) for v in (building.lb, building.ub))
        applied = torch.cat([torch.maximum(torch.minimum(p[:, :3], ub), lb) for p in plans], dim=1)
        x = h.x0
        from lbcx.building import physics as phy
        from lbcx.building.backends import get_ops
        cost = torch.zeros(x.shape[0], dtype=torch.float64)
        for t in range(12):
            x, terms = phy.plant_step(building, x, applied[:, t], h.w[:, t], h.stages.at(t), get_ops("torch"))
            cost = cost + terms["cost"]
    m._layers.clear()
    assert torch.allclose(m.rollout(h, replan_every=3).detach(), cost, rtol=1e-6)
    # Training holds a plan for at most its K steps: every 6 steps here, twice in the 12 of an epoch.
    m = MPCCL(building, lookahead=6, progress=False, trainer={"replan_every": 7, "epochs": 1, "tbptt": None})
    m._layers[(6, False, h.stages.weights)] = (recorded, names)
    plans.clear()
    m.fit(hour_before_peak)
    assert len(plans) == 2
    with pytest.raises(ValueError, match=r"trainer\.replan_every=0: must be >= 1"):
        MPCCL(building, lookahead=6, progress=False, trainer={"replan_every": 0}).fit(hour_before_peak)


# 10:00-14:00: the planner with K=6 (30 min) does not see the 12:00 peak coming; a terminal cost can tell it.
TRAIN = ["controller=mpccl", "lookahead=6", "days.train.limit=2", "days.val.limit=1", "days.test.limit=1",
         "days.start_step=120", "days.n_steps=48", "trainer.lr=1.0", "baseline=false", "progress=false"]


@pytest.mark.slow
def test_training_lowers_cost_tracks_and_resumes(store, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    client = mlflow.MlflowClient(store)
    first = run(compose_config([*TRAIN, "trainer.epochs=3", f"mlflow.tracking_uri={store}"])).iloc[0]
    curve = client.get_metric_history(first["run_id"], "train/cost_mean")
    assert [m.step for m in curve] == [2, 4, 6]
    assert curve[-1].value < curve[0].value
    # val_every=2 (default): epochs 0 and 2 (the last) are validated.
    assert [m.step for m in client.get_metric_history(first["run_id"], "val/cost_mean")] == [2, 6]
    arts = {a.path for a in client.list_artifacts(first["run_id"], "checkpoints")}
    assert {"checkpoints/best.pt", "checkpoints/last.pt"} <= arts
    second = run(compose_config([*TRAIN, "trainer.epochs=4", f"trainer.resume_from={first['run_id']}",
                                 f"mlflow.tracking_uri={store}"])).iloc[0]
    assert [m.step for m in client.get_metric_history(second["run_id"], "train/cost_mean")] == [2, 4, 6, 8]
    again = run(compose_config([*TRAIN, f"controller.checkpoint={first['run_id']}",
                                f"mlflow.tracking_uri={store}"])).iloc[0]
    assert again["cost_mean"] == pytest.approx(first["cost_mean"], rel=1e-6)
