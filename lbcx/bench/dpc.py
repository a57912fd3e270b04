"""The ``dpc`` section: DPC's gradient step, training and test on TOU K=3, per seed."""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

import numpy as np
import pandas as pd

from lbcx.bench.common import _learner, opt_costs, over_seeds, s_to_within, splits
from lbcx.loop.simulate import simulate
from lbcx.reports.paper import paper_test_s

#: The DPC benchmark's training settings and epochs (their choice: docs/decisions.md).
DPC_BENCH = ("trainer.lr=2e-3", "trainer.batch_days=8")
DPC_BENCH_EPOCHS = 110


def bench_dpc(program: str = "tou", K: int = 3, epochs: int = DPC_BENCH_EPOCHS, overrides: tuple[str, ...] = DPC_BENCH,
              seeds: Sequence[int] = (0,)) -> list[dict[str, Any]]:
    """Train DPC on the training days, choose its checkpoint on the validation days, test on August:
    curve, wall time, relative error vs OPT; one row per seed, then their mean and 95% interval."""
    from lbcx.controllers.dpc import DPC

    def experiment(seed: int) -> Any:
        return _learner("dpc", program, K, seed, f"trainer.epochs={epochs}", *overrides)

    exp = experiment(0)
    train, val, test = splits(exp)
    opt_cost, opt_val = opt_costs(exp, test, val)
    rows = []
    for seed in seeds:
        dpc = experiment(seed).controller()
        assert isinstance(dpc, DPC)
        step_s = dpc_step_s(dpc, train)
        tic = time.perf_counter()
        dpc.fit(train, None, val=val)
        train_s = time.perf_counter() - tic
        r = simulate(dpc, test, exp.building, K)
        curve = pd.DataFrame(dpc.history)
        print(f"DPC learning curve, seed {seed} (episodes = training days seen):")
        print(curve[[c for c in ("epoch", "episodes", "wall_s", "train/cost_mean", "val/cost_mean") if c in curve]]
              .iloc[:: max(1, len(curve) // 12)].to_string(index=False), flush=True)
        rows.append({"bench": f"DPC {program}", "variant": f"K={K}, {epochs} epochs, seed {seed}",
                     "train_s": round(train_s, 1), "paper_train_s": 3890.5, "target_train_s": 60.0,
                     "s_per_grad_step_8_days_1_thread": round(step_s, 3),
                     "s_per_day": round(r.controller_time_s / test.n_days, 4),
                     "paper_s_per_day": paper_test_s("dpc", None, program),
                     "rel_error_vs_opt": round(float(r.daily_cost.mean() / opt_cost - 1), 4), "target_rel_error": 0.02,
                     # the first validation within 2% of OPT on the validation days
                     "s_to_within_2pct_val": round(s_to_within(curve, opt_val, 0.02), 1)})
        print(pd.DataFrame(rows[-1:]).to_string(index=False), flush=True)
    return rows + over_seeds(rows, ("rel_error_vs_opt", "train_s"))


def dpc_step_s(dpc: Any, train: Any, days: int = 8, repeats: int = 3) -> float:
    """Median seconds of one DPC gradient step (rollout of ``days`` training days, backward, Adam) on one
    thread, the policy restored afterwards: the per-step cost the training loop pays."""
    import torch

    from lbcx.controllers.dpc import to_batch

    batch = to_batch(train, dpc.building, dpc.features, dpc.dtype, dpc.device).days(np.arange(days))
    saved = ({k: v.clone() for k, v in dpc.policy.state_dict().items()}, dpc.optimizer.state_dict())
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    times = []
    try:
        for _ in range(repeats + 1):  # the first warms up
            tic = time.perf_counter()
            dpc.optimizer.zero_grad()
            dpc.train_rollout(batch).mean().backward()
            dpc.optimizer.step()
            times.append(time.perf_counter() - tic)
    finally:
        torch.set_num_threads(threads)
        dpc.policy.load_state_dict(saved[0])
        dpc.optimizer.load_state_dict(saved[1])
    return float(np.median(times[1:]))
