"""What the sections share: their experiments, OPT's costs and the seconds to reach them, the summary over
seeds, the reference workload."""

from __future__ import annotations

import time
from typing import Any

import numpy as np
import pandas as pd

from lbcx.config import compose_config
from lbcx.controllers.opt import OPT
from lbcx.experiment.assembly import build
from lbcx.loop.simulate import simulate
from lbcx.reports.stats import fmt, seed_interval


def _experiment(program: str, days: int):
    return build(compose_config([f"program={program}", f"days.test.limit={days}", "progress=false"]))


def _learner(controller: str, program: str, K: int, seed: int, *overrides: str):
    """A learner's experiment on the full training, validation and test days (``overrides`` last)."""
    return build(compose_config([f"program={program}", f"lookahead={K}", "progress=false",
                                 f"controller={controller}", f"seed={seed}", *overrides]))


def splits(exp: Any) -> tuple[Any, Any, Any]:
    """The experiment's training, validation and test scenarios."""
    return exp.scenario("train"), exp.scenario("val"), exp.scenario("test")


def opt_costs(exp: Any, *scenarios: Any) -> list[Any]:
    """OPT's mean daily cost on each of ``scenarios`` (the days over two workers): what a learner is scored by."""
    return [simulate(OPT(exp.building, progress=False), sc, exp.building, workers=2).daily_cost.mean()
            for sc in scenarios]


def s_to_within(curve: pd.DataFrame, opt_val: Any, share: float) -> float:
    """Wall seconds of a learning curve's first validation within ``share`` of ``opt_val``, OPT's cost on the
    validation days; NaN if none came that close."""
    hit = curve[(curve.get("val/cost_mean", pd.Series(dtype=float)) - opt_val) / opt_val <= share]
    return float(hit["wall_s"].iloc[0]) if len(hit) else float("nan")


def over_seeds(rows: list[dict[str, Any]], keys: tuple[str, ...]) -> list[dict[str, Any]]:
    """One row: each of ``keys`` as the mean and 95% interval over the seeds' rows (none for one seed)."""
    if len(rows) < 2:
        return []
    summary: dict[str, Any] = {"bench": rows[0]["bench"], "variant": f"over {len(rows)} seeds: mean [95% interval]"}
    for key in keys:
        summary[key] = fmt(*seed_interval([r[key] for r in rows])[:3], 4)
    return [summary]


def reference_s(repeats: int = 3) -> float:
    """Seconds for a fixed workload (sparse LDL-like factorisations and a Python loop), best of ``repeats``.

    A shared or throttled machine runs the same code at different speeds from
    hour to hour, by tens of percent.  Printed before and after the
    sections, it says how fast the machine was while they ran, so two tables
    can be compared: scale each by its reference.
    """
    import scipy.sparse as sp
    from scipy.sparse.linalg import splu

    n = 6000
    rng = np.random.default_rng(0)
    bands = [rng.standard_normal(n - abs(k)) for k in range(-20, 21, 4)]
    A = (sp.diags(bands, list(range(-20, 21, 4)), shape=(n, n)) + 50.0 * sp.eye(n)).tocsc()
    best = float("inf")
    for _ in range(repeats):
        tic = time.perf_counter()
        for _ in range(60):
            splu(A).solve(np.ones(n))
        acc = 0.0
        for i in range(1_500_000):
            acc += i * 1e-9
        best = min(best, time.perf_counter() - tic)
    return best
