"""The ``mpc`` section: MPC and MPC-C per-day test time per lookahead and program, beside OPT."""

from __future__ import annotations

import time
from functools import partial
from typing import Any

import numpy as np
import pandas as pd

from lbcx.bench.common import _experiment
from lbcx.controllers.mpc import MPC
from lbcx.controllers.mpcc import MPCC
from lbcx.controllers.opt import OPT
from lbcx.loop.simulate import simulate
from lbcx.reports.paper import paper_test_s

MPC_TARGETS = {("mpc", 48): 2.0, ("mpc", 12): 0.6, ("mpcc", 48): 1.5}
#: The receding-horizon controllers the mpc section times, by name: (the paper's name, a factory).
#: ``mpc-ipopt`` is MPC with its IPOPT solver instead of FATROP, for comparison.
RECEDING: dict[str, tuple[str, Any]] = {"mpc": ("mpc", MPC), "mpc-ipopt": ("mpc", partial(MPC, solver="ipopt")),
                                        "mpcc": ("mpcc", MPCC)}


def bench_mpc(programs: list[str], days: int, lookaheads: list[int],
              names: tuple[str, ...] = ("mpc", "mpcc"), repeats: int = 1) -> list[dict[str, Any]]:
    """One row per controller, program and K; with ``repeats`` > 1 each is run that many times (a new
    controller each time, its problems already built) and ``s_per_day`` is the median, beside the
    fastest and slowest run: on a shared machine identical runs differ by tens of percent within
    minutes, even while the reference workload does not move."""
    rows = []
    for prog in programs:
        exp = _experiment(prog, days)
        sc = exp.scenario("test")
        has_limit, weights = sc.limit is not None, sc.weights
        opt_cost = simulate(OPT(exp.building, progress=False), sc, exp.building).daily_cost.mean()
        for name in names:
            for K in lookaheads:
                paper_name, factory = RECEDING[name]
                per_day, stats, failures, build_s = [], [], 0, float("nan")
                for rep in range(repeats):
                    ctrl = factory(exp.building)
                    tic = time.perf_counter()  # one-off graph build / DPP compile, outside the per-day time
                    ctrl.prepare(K, has_limit, weights)
                    if rep == 0:
                        build_s = time.perf_counter() - tic
                    r = simulate(ctrl, sc, exp.building, lookahead=K)
                    per_day.append(r.controller_time_s / sc.n_days)
                    stats += ctrl.stats
                    failures += ctrl.failures
                st = pd.DataFrame(stats)
                rows.append({
                    "bench": f"{name.upper()} {prog}", "variant": f"K={K}",
                    "s_per_day": round(float(np.median(per_day)), 3),
                    **({"s_per_day_min": round(min(per_day), 3), "s_per_day_max": round(max(per_day), 3)}
                       if repeats > 1 else {}),
                    "paper_s_per_day": paper_test_s(paper_name, K, prog),
                    "target_s": MPC_TARGETS.get((name, K), float("nan")),
                    "solve_ms_median": round(1e3 * st["solve_s"].median(), 2),
                    "solve_ms_p95": round(1e3 * st["solve_s"].quantile(0.95), 2),
                    "solver_share": round(float(st["solver_s"].sum() / st["solve_s"].sum()), 2),
                    "iterations_median": float(st["iterations"].median()),
                    "failures": failures, "build_s": round(build_s, 2),
                    # Of the last run: the plans, so the costs, are the same in every run.
                    "rel_error_vs_opt": round(float((r.daily_cost.mean() - opt_cost) / opt_cost), 4),
                })
                print(pd.DataFrame(rows[-1:]).to_string(index=False, header=len(rows) == 1), flush=True)
    return rows
