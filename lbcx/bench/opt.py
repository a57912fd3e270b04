"""The ``opt`` section: OPT per day, one IPOPT start and the best of three, on one and two workers."""

from __future__ import annotations

import time
from typing import Any

import numpy as np
import pandas as pd

from lbcx.bench.common import _experiment
from lbcx.controllers.opt import OPT
from lbcx.loop.simulate import simulate
from lbcx.reports.paper import paper_test_s
from lbcx.solvers.nlp import build_day_problem


def bench_opt(programs: list[str], days: int) -> list[dict[str, Any]]:
    rows = []
    for prog in programs:
        exp = _experiment(prog, days)
        sc = exp.scenario("test")
        build_day_problem.cache_clear()
        tic = time.perf_counter()
        OPT(exp.building, progress=False).problem(sc)
        build_s = time.perf_counter() - tic
        for label, starts, workers in (("3 starts", ("min_power", "cool", "mid"), 1),
                                       ("1 start", ("min_power",), 1),
                                       ("3 starts, 2 workers", ("min_power", "cool", "mid"), 2),
                                       ("1 start, 2 workers", ("min_power",), 2)):
            opt = OPT(exp.building, starts=starts, progress=False)
            r = simulate(opt, sc, exp.building, workers=workers)
            st = pd.DataFrame(opt.stats)
            its = np.concatenate(st["iterations_all"]) if "iterations_all" in st else st["iterations"]
            rows.append({"bench": f"OPT {prog}", "variant": label,
                         "s_per_day": round(r.controller_time_s / sc.n_days, 3),
                         "wall_s_per_day": round(r.wall_s / sc.n_days, 3),
                         "paper_s_per_day": paper_test_s("opt", None, prog), "target_s": 0.5,
                         "iterations_median": float(np.median(its)), "build_s": round(build_s, 2),
                         "converged": f"{int(st['success'].sum())}/{len(st)}",
                         "cost_mean": round(float(r.daily_cost.mean()), 3)})
    return rows
