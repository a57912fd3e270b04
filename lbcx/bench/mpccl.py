"""The ``mpccl`` section: MPC-CL's layer time per call, then a training run per lookahead and seed."""

from __future__ import annotations

import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from lbcx.bench.common import _learner, over_seeds, splits
from lbcx.controllers.mpc import MPC
from lbcx.controllers.mpcc import MPCC
from lbcx.controllers.opt import OPT
from lbcx.learning.trainers import MPCCLTrainer
from lbcx.loop.simulate import simulate
from lbcx.reports.paper import TRAIN_S
from lbcx.resources import memory

#: MPC-CL targets (TOU, K=12): training time, and the test cost against MPC's at K=48 and K=12.
MPCCL_TARGETS = {"train_s": 360.0, "vs_mpc48": 0.01, "below_mpc12": 0.15}
#: MPC-CL's training-time target at the lookaheads beyond the paper's.
MPCCL_LONG_TRAIN_S = 1800.0


def mpccl_targets(K: int) -> dict[str, float]:
    """The targets of a K's row: K=12's (:data:`MPCCL_TARGETS`), the training time at K = 24 and 48,
    NaN where a K has none."""
    nan = float("nan")
    targets = {k: v if K == 12 else nan for k, v in MPCCL_TARGETS.items()}
    if K in (24, 48):
        targets["train_s"] = MPCCL_LONG_TRAIN_S
    return {f"target_{k}": v for k, v in targets.items()}


def bench_mpccl(lookaheads: list[int], epochs: int = MPCCLTrainer.epochs, batch_days: int = 8,
                seeds: Sequence[int] = (0,), overrides: tuple[str, ...] = ()) -> list[dict[str, Any]]:
    """MPC-CL on TOU: where a training step's time goes, then a training run per K.

    Per layer call (all training days in one batch): forward solve and backward (diffcp's
    lpgd: two tilted re-solves); the torch plant's share is small (see the
    ``dpc`` section).  Then ``epochs`` epochs over the training days in batches of
    ``batch_days`` with the trainer's defaults, the learning curve (episodes,
    seconds, validation cost on the validation days), and the test cost against
    OPT, MPC-C and MPC at the same K and at K=48; a training run per seed of ``seeds`` and K,
    then their mean and 95% interval.  ``overrides``: config overrides after the bench's own (e.g.
    ``trainer.replan_every=3``), to time a trainer variant exactly as the default is timed.
    """

    rows: list[dict[str, Any]] = []
    for K in lookaheads:
        k_rows = []
        for seed in seeds:
            k_rows.append(_mpccl_run(K, epochs, batch_days, seed, overrides))
            print(pd.DataFrame(k_rows[-1:]).to_string(index=False), flush=True)
        rows += k_rows + over_seeds(k_rows, ("vs_mpc48", "below_mpc_same_K", "train_s"))
    return rows


def _mpccl_run(K: int, epochs: int, batch_days: int, seed: int, overrides: tuple[str, ...] = ()) -> dict[str, Any]:
    """One MPC-CL training run at ``K`` and its test against OPT, MPC and MPC-C (the baselines once per K)."""
    from lbcx.controllers.mpccl import horizons

    exp = _learner("mpccl", "tou", K, seed, f"trainer.epochs={epochs}", f"trainer.batch_days={batch_days}", *overrides)
    train, val, test = splits(exp)
    ctrl = exp.controller()
    h = horizons(train, exp.building, K, ctrl.windows)
    probe = h.days(np.arange(train.n_days))
    probe = type(probe)(**{**probe.__dict__, "w": probe.w[:, 144:147]})  # three steps of every day
    tic = time.perf_counter()
    cost = ctrl.rollout(probe)
    fwd = (time.perf_counter() - tic) / 3
    tic = time.perf_counter()
    cost.mean().backward()
    bwd = (time.perf_counter() - tic) / 3
    ctrl.optimizer.zero_grad()
    memory.reset_peak()
    keeper = LastCheckpoint()
    tic = time.perf_counter()
    ctrl.fit(train, keeper, val=val)
    train_s = time.perf_counter() - tic
    peak = memory.peak_rss_gb()
    curve = pd.DataFrame(ctrl.history)
    print(f"MPC-CL K={K}, seed {seed}: learning curve (episodes = training days seen):")
    print(curve[["epoch", "episodes", "wall_s", "train/cost_mean", "val/cost_mean"]].to_string(index=False))

    b = exp.building
    costs = {"mpccl": float(simulate(ctrl, test, b, K, workers=2).daily_cost.mean()), **_baselines(b, test, K)}
    ctrl.load(keeper.last)  # the last epoch's theta, which no validation chose: how much the choice matters
    costs["mpccl_last_epoch"] = float(simulate(ctrl, test, b, K, workers=2).daily_cost.mean())
    variant = f"K={K}, {epochs} epochs x {batch_days}-day batches{''.join(f', {o}' for o in overrides)}, seed {seed}"
    return {"bench": "MPC-CL tou", "variant": variant,
            "layer_fwd_s_per_call_all_days": round(fwd, 3), "layer_bwd_s_per_call_all_days": round(bwd, 3),
            "epoch_s_projected_288_steps": round((fwd + bwd) * 288, 0), "train_s": round(train_s, 1),
            "peak_rss_gb": round(peak, 2), "target_peak_rss_gb": 8.0 if K == 48 else float("nan"),
            **mpccl_targets(K),
            "paper_train_s": TRAIN_S.get(("mpccl", K), {}).get("tou", float("nan")),
            **{f"rel_error_vs_opt_{k}": round(v / costs["opt"] - 1, 4) for k, v in costs.items() if k != "opt"},
            "vs_mpc48": round(costs["mpccl"] / costs["mpc48"] - 1, 4),
            "below_mpc_same_K": round(1 - costs["mpccl"] / costs["mpc"], 4)}


class LastCheckpoint:
    """A tracker for a benchmark's training: keeps the last checkpoint (``last.pt``) in memory, logs nothing."""

    def __init__(self) -> None:
        self.last: dict[str, Any] | None = None

    def log_metrics(self, *args: Any, **kwargs: Any) -> None:
        pass

    def log_artifact(self, path: str, artifact_path: str | None = None) -> None:
        import torch

        if Path(path).name == "last.pt":
            self.last = torch.load(path, weights_only=True)


#: Mean test costs of the baselines, per (K, test days), computed once per process.
_BASELINES: dict[tuple[int, tuple[Any, ...]], dict[str, float]] = {}


def _baselines(building: Any, test: Any, K: int) -> dict[str, float]:
    """Mean test costs of OPT, MPC and MPC-C at ``K`` and 48 on ``test``'s days (once per process)."""
    key = (K, tuple(test.days))
    if key not in _BASELINES:
        runs = {"opt": (OPT(building, progress=False), K), "mpcc": (MPCC(building), K), "mpc": (MPC(building), K),
                "mpc48": (MPC(building), 48), "mpcc48": (MPCC(building), 48)}
        _BASELINES[key] = {k: float(simulate(c, test, building, la, workers=2).daily_cost.mean())
                           for k, (c, la) in runs.items()}
    return _BASELINES[key]
