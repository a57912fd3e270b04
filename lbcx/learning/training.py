"""The epoch loop every gradient-trained controller shares: curves, checkpoints, resume, best-of.

A learner (DPC, MPC-CL) supplies what is its own -- one epoch of updates, a
validation score, its state as a checkpoint -- and :func:`train` does the
rest the same way for all of them:

* a learning curve per epoch to the tracker (MLflow): ``train/cost_mean`` and
  ``val/cost_mean`` with the number of training days seen (episodes) as the
  step, ``train/wall_s`` beside them;
* checkpoints as run artifacts: ``checkpoints/last.pt`` every
  ``checkpoint_every`` epochs and at the end, ``checkpoints/best.pt`` whenever
  the validation cost (or, without validation days, the training cost) improves;
* ``resume_from=<run id>`` continues that run from its ``last.pt`` (epoch,
  optimiser, curve), carrying its ``best.pt`` along;
* the best state is loaded back at the end, so the test uses it.
"""

from __future__ import annotations

import copy
import dataclasses
import logging
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any, Protocol

import numpy as np
import torch
from tqdm.auto import tqdm

from lbcx.resources import threads

log = logging.getLogger(__name__)


class Trainable(Protocol):
    """What :func:`train` needs from a learner."""

    history: list[dict[str, float]]

    def state(self, epoch: int, episodes: int) -> dict[str, Any]: ...

    def load(self, ckpt: dict[str, Any]) -> tuple[int, int]: ...


def train(learner: Trainable, epoch_fn: Callable[[int, np.random.Generator], list[float]],
          val_fn: Callable[[], float] | None, cfg: dict[str, Any], tracker: Any = None, seed: int = 0,
          progress: bool = True, desc: str = "epochs") -> None:
    """Run ``cfg['epochs']`` epochs of ``epoch_fn`` (returns the daily training costs it saw)."""
    epochs = int(cfg["epochs"])
    start, episodes, best, best_state = 0, 0, float("inf"), None
    by_val = val_fn is not None
    if cfg.get("resume_from"):
        prev_best = download(cfg["resume_from"], "best.pt")
        start, episodes = learner.load(download(cfg["resume_from"], "last.pt"))
        start += 1
        # The best so far comes along, so the resumed run's best.pt is never worse than the old one.
        best, best_state = score(prev_best["history"], by_val), prev_best
        if tracker is not None:
            upload(tracker, prev_best, "best.pt")
            for row in learner.history:  # the curve so far, so the new run shows all of it
                tracker.log_metrics(metrics(row), step=row["episodes"])
        log.info("resuming run %s at epoch %d", cfg["resume_from"], start)
    wall0 = time.perf_counter() - (learner.history[-1]["wall_s"] if learner.history else 0.0)
    bar = tqdm(range(start, epochs), desc=desc, disable=not progress, leave=False)
    for epoch in bar:
        threads.rebalance()  # another job may have started or ended: this one's share of the cores
        # One generator per epoch, from the seed and the epoch alone: a run resumed at epoch e draws
        # the shuffles the uninterrupted run drew there, so it computes the same curve (one generator
        # for the run, reseeded at the resume, drew others: the config hash leaves resume_from out).
        costs = epoch_fn(epoch, np.random.default_rng([seed, epoch]))
        episodes += len(costs)
        row = {"epoch": epoch, "episodes": episodes, "wall_s": time.perf_counter() - wall0,
               "train/cost_mean": float(np.mean(costs))}
        last = epoch == epochs - 1
        if by_val and (epoch % int(cfg["val_every"]) == 0 or last):
            row["val/cost_mean"] = val_fn()
        learner.history.append(row)
        bar.set_postfix(cost=f"{row['train/cost_mean']:.1f}", val=f"{row.get('val/cost_mean', float('nan')):.1f}")
        improved = score([row], by_val) < best
        if improved:
            best, best_state = score([row], by_val), copy.deepcopy(learner.state(epoch, episodes))
        if tracker is not None:
            tracker.log_metrics(metrics(row), step=episodes)
            if improved:
                upload(tracker, best_state, "best.pt")
            if epoch % int(cfg["checkpoint_every"]) == 0 or last:
                upload(tracker, learner.state(epoch, episodes), "last.pt")
    if best_state is not None:
        history = learner.history
        learner.load(best_state)
        learner.history = history  # keep the whole curve, not the best checkpoint's prefix


def trainer_config(trainer: Any, schema: type) -> dict[str, Any]:
    """The learner's ``trainer`` config over its schema's defaults (:mod:`lbcx.learning.trainers`); unknown keys
    are refused by name (Hydra refuses them first in a run; this covers learners built in Python)."""
    defaults = {k: v for k, v in dataclasses.asdict(schema()).items() if k != "name"}
    given = {k: v for k, v in dict(trainer or {}).items() if k != "name"}
    unknown = sorted(set(given) - set(defaults))
    if unknown:
        raise ValueError(f"trainer: unknown key(s) {unknown}; expected {sorted(defaults)}")
    return {**defaults, **given}


def score(history: list[dict[str, float]], by_val: bool) -> float:
    """Best-checkpoint criterion over ``history`` rows (inf when none has it)."""
    key = "val/cost_mean" if by_val else "train/cost_mean"
    return min((r[key] for r in history if key in r), default=float("inf"))


def plateaued(history: list[dict[str, float]], checks: int | None, tol: float = 0.0) -> bool:
    """Whether the last ``checks`` validation costs of ``history`` all failed to beat the best before them
    by more than ``tol`` (relative); never with fewer checks than that, or with ``checks`` None."""
    vals = [r["val/cost_mean"] for r in history if "val/cost_mean" in r]
    if checks is None or len(vals) <= checks:
        return False
    return min(vals[-checks:]) > (1.0 - tol) * min(vals[:-checks])


def budget_share(history: list[dict[str, float]], iterations: int | None = None, env_steps: float | None = None,
                 wall_s: float | None = None) -> float:
    """The share of its budget that ``history`` has used: the largest over the budgets set (iterations,
    env steps, wall seconds), 1.0 when none is set (nothing but the plateau can end such a run)."""
    if not history:
        return 0.0
    last = history[-1]
    shares = [len(history) / iterations if iterations else None,
              last["env_steps"] / env_steps if env_steps else None,
              last["wall_s"] / wall_s if wall_s else None]
    shares = [s for s in shares if s is not None]
    return max(shares) if shares else 1.0


def curve_summary(history: list[dict[str, float]]) -> dict[str, float]:
    """What a learning curve cost: env steps per second over the whole run, and the wall seconds and env
    steps at which the best validation cost (the tested checkpoint) was reached."""
    last = history[-1]
    rows = [r for r in history if "val/cost_mean" in r]
    best = min(rows, key=lambda r: r["val/cost_mean"]) if rows else last
    return {"train/env_steps_per_s": last["env_steps"] / max(last["wall_s"], 1e-9),
            "train/time_to_best_s": best["wall_s"], "train/env_steps_to_best": best["env_steps"]}


def metrics(row: dict[str, float]) -> dict[str, float]:
    return {k: v for k, v in row.items() if "/" in k} | {"train/wall_s": row["wall_s"]}


def upload(tracker: Any, state: dict[str, Any], name: str) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / name
        torch.save(state, path)
        tracker.log_artifact(str(path), artifact_path="checkpoints")


def artifact_path(run_id: str, name: str) -> str:
    """Local copy of ``checkpoints/<name>`` (a file or folder) of an MLflow run; one clear error if missing."""
    import mlflow

    try:
        return mlflow.artifacts.download_artifacts(run_id=run_id, artifact_path=f"checkpoints/{name}")
    except Exception as err:  # mlflow raises several types for a missing run or artifact
        raise ValueError(f"checkpoint {name} of run {run_id!r} not found in the MLflow store ({err})") from err


def download(run_id: str, name: str) -> dict[str, Any]:
    """A checkpoint of an MLflow run, loaded with ``weights_only`` (tensors and plain data only)."""
    return torch.load(artifact_path(run_id, name), map_location="cpu", weights_only=True)
