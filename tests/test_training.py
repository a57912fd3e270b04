"""The shared epoch loop (lbcx.learning.training): a run interrupted and resumed is the run that was not."""

from __future__ import annotations

import copy
from typing import Any

import numpy as np
import pytest
import torch

from lbcx.learning import training

TARGETS = torch.tensor([[1.0, -2.0], [3.0, 0.5], [-1.0, 4.0], [2.0, 2.0]])
CFG = {"epochs": 6, "val_every": 2, "checkpoint_every": 1}


class Toy:
    """A two-number learner on Adam: each epoch visits the targets in the order its generator draws."""

    def __init__(self) -> None:
        self.w = torch.nn.Parameter(torch.zeros(2))
        self.optimizer = torch.optim.Adam([self.w], lr=0.3)
        self.history: list[dict[str, float]] = []

    def state(self, epoch: int, episodes: int) -> dict[str, Any]:
        return {"w": self.w.detach().clone(), "optimizer": copy.deepcopy(self.optimizer.state_dict()),
                "epoch": epoch, "episodes": episodes, "history": copy.deepcopy(self.history)}

    def load(self, ckpt: dict[str, Any]) -> tuple[int, int]:
        with torch.no_grad():
            self.w.copy_(ckpt["w"])
        self.optimizer.load_state_dict(ckpt["optimizer"])
        self.history = copy.deepcopy(ckpt["history"])
        return ckpt["epoch"], ckpt["episodes"]

    def epoch_fn(self, crash_at: int | None = None):
        def run(epoch: int, rng: np.random.Generator) -> list[float]:
            if epoch == crash_at:
                raise KeyboardInterrupt("killed")
            costs = []
            for i in rng.permutation(len(TARGETS)):
                loss = ((self.w - TARGETS[i]) ** 2).sum()
                self.optimizer.zero_grad()
                loss.backward()
                self.optimizer.step()
                costs.append(float(loss.detach()))
            return costs
        return run

    def val(self) -> float:
        return float(((self.w.detach() - TARGETS.mean(0)) ** 2).sum())


class Store:
    """A stand-in for MLflow: what each run logged, checkpoints read back as torch.load would."""

    def __init__(self) -> None:
        self.runs: dict[str, dict[str, Any]] = {}

    def tracker(self, run_id: str) -> Any:
        files = self.runs.setdefault(run_id, {})

        class Tracker:
            def log_metrics(self, m: dict[str, float], step: int) -> None:
                files.setdefault("metrics", []).append((step, m))

            def log_artifact(self, path: str, artifact_path: str) -> None:
                files[path.rsplit("/", 1)[-1]] = torch.load(path, weights_only=True)

        return Tracker()


def test_a_resumed_run_is_the_uninterrupted_run(monkeypatch):
    store = Store()
    monkeypatch.setattr(training, "download", lambda rid, name: store.runs[rid][name])
    straight = Toy()
    training.train(straight, straight.epoch_fn(), straight.val, CFG, store.tracker("a"), seed=3, progress=False)
    killed = Toy()
    with pytest.raises(KeyboardInterrupt):  # after epochs 0-3 and their checkpoints
        training.train(killed, killed.epoch_fn(crash_at=4), killed.val, CFG, store.tracker("b"), seed=3,
                       progress=False)
    assert store.runs["b"]["last.pt"]["epoch"] == 3
    resumed = Toy()
    training.train(resumed, resumed.epoch_fn(), resumed.val, {**CFG, "resume_from": "b"}, store.tracker("c"),
                   seed=3, progress=False)

    def curve(learner: Toy) -> list[tuple[int, int, float, float]]:
        return [(r["epoch"], r["episodes"], r["train/cost_mean"], r.get("val/cost_mean", -1.0))
                for r in learner.history]

    assert len(curve(straight)) == 6
    assert curve(resumed) == curve(straight)  # bit for bit: the same shuffles, the same Adam steps
    assert torch.equal(resumed.w, straight.w)  # both end on the best checkpoint, the same one
    # The new run logged the old curve and its own epochs, each epoch once.
    assert [s for s, _ in store.runs["c"]["metrics"]] == [r[1] for r in curve(straight)]
    # Another seed draws other orders: the test above would see a resume that reseeded.
    other = Toy()
    training.train(other, other.epoch_fn(), other.val, CFG, None, seed=4, progress=False)
    assert curve(other) != curve(straight)


def test_plateau_waits_for_its_checks_and_counts_only_real_improvements():
    """Stop when the last N validation costs all fail to beat the best before them by more than tol."""
    from lbcx.learning.training import curve_summary, plateaued

    def rows(vals):
        return [{"wall_s": 10.0 * i, "env_steps": 100.0 * i, **({} if v is None else {"val/cost_mean": v})}
                for i, v in enumerate(vals)]

    falling = rows([100, None, 90, 80, None, 70])
    assert not plateaued(falling, 2) and not plateaued(falling, None)
    flat = rows([100, 90, 91, 90.5])
    assert plateaued(flat, 2) and not plateaued(flat, 3)  # the last 3 checks hold the drop to 90
    assert not plateaued(rows([100, 90]), 2)  # fewer checks than asked: never
    slow = rows([100, 99.9, 99.8])  # 0.1% better each check
    assert not plateaued(slow, 2, tol=0.0) and plateaued(slow, 2, tol=0.005)
    from lbcx.learning.training import budget_share

    h = rows([100, None, 80])  # 3 iterations, 200 env steps, 20 s
    assert budget_share(h, env_steps=800) == 0.25 and budget_share(h, iterations=4) == 0.75
    assert budget_share(h, iterations=30, env_steps=800, wall_s=40) == 0.5  # the budget nearest its end
    assert budget_share(h) == 1.0 and budget_share([], env_steps=800) == 0.0
    summary = curve_summary(rows([100, None, 80, 85]))
    assert summary == {"train/env_steps_per_s": 10.0, "train/time_to_best_s": 20.0, "train/env_steps_to_best": 200.0}
