"""The ``sim`` section: the simulator's throughput in day-steps per second."""

from __future__ import annotations

import time
from typing import Any

from lbcx.config import compose_config
from lbcx.controllers.constant import Constant
from lbcx.experiment.assembly import build
from lbcx.loop.simulate import simulate


def bench_sim() -> list[dict[str, Any]]:
    exp = build(compose_config(["progress=false"]))
    sc = exp.scenario("test")
    tic = time.perf_counter()
    simulate(Constant(exp.building), sc, exp.building)
    wall = time.perf_counter() - tic
    return [{"bench": "simulator", "variant": f"{sc.n_days} days vectorised",
             "s_per_day": round(wall / sc.n_days, 4), "day_steps_per_s": round(sc.n_days * sc.n_steps / wall)}]
