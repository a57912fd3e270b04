"""Benchmarks, printed beside the paper's numbers.

    python -m lbcx.bench [--days N] [--programs tou rtp pc]

* OPT wall time per day (paper Table 2: 25.5 / 15.6 / 34.6 s for TOU / RTP / PC;
  target here <= 0.5 s per day on a 2-core machine), with IPOPT iterations;
* simulator throughput in day-steps per second (31 days x 288 steps, vectorised).
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import pandas as pd

from lbcx.app import build, compose_config
from lbcx.controllers.constant import Constant
from lbcx.controllers.opt import OPT
from lbcx.simulate import simulate

PAPER_OPT_S = {"tou": 25.5, "rtp": 15.6, "pc": 34.6}


def main(argv: list[str] | None = None) -> pd.DataFrame:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--days", type=int, default=5, help="test days per program for OPT")
    parser.add_argument("--programs", nargs="*", default=["tou", "rtp", "pc"])
    args = parser.parse_args(argv)
    rows = []
    for prog in args.programs:
        exp = build(compose_config([f"program={prog}", f"days.test.limit={args.days}", "progress=false"]))
        sc = exp.scenario("test")
        opt = OPT(exp.building, progress=False)
        tic = time.perf_counter()
        opt.reset(sc)
        wall = (time.perf_counter() - tic) / sc.n_days
        st = pd.DataFrame(opt.stats)
        per_start = np.mean([s / len(opt.starts) for s in st["solve_s"]])
        rows.append({"bench": f"OPT {prog}", "ours_s_per_day": round(wall, 3),
                     "per_start_s": round(per_start, 3), "paper_s_per_day": PAPER_OPT_S[prog],
                     "target_s": 0.5, "iterations_median": float(np.median(np.concatenate(st["iterations_all"]))),
                     "converged": f"{int(st['success'].sum())}/{len(st)}",
                     "cost_mean": round(st["objective"].mean(), 3)})
    exp = build(compose_config(["progress=false"]))
    sc = exp.scenario("test")
    tic = time.perf_counter()
    simulate(Constant(exp.building), sc, exp.building)
    wall = time.perf_counter() - tic
    rows.append({"bench": "simulator", "ours_s_per_day": round(wall / sc.n_days, 4),
                 "day_steps_per_s": round(sc.n_days * sc.n_steps / wall)})
    table = pd.DataFrame(rows)
    with pd.option_context("display.width", 200, "display.max_columns", 20):
        print(table.to_string(index=False))
    return table


if __name__ == "__main__":
    main()
