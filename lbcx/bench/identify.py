"""The ``identify`` section: the ROM identified from RBC operation, its open-loop RMSE per fit."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import pandas as pd

from lbcx.bench.common import _learner
from lbcx.loop.simulate import simulate


def bench_identify(levels: Sequence[str] = ("mismatch_mid", "mismatch_high"), plant_seeds: Sequence[int] = range(5),
                   train_days: Sequence[int] = (7, 24), sensor_k: float = 0.2) -> list[dict[str, Any]]:
    """Identification from RBC operation, as ``model=identified`` logs it (the plant's sensors at
    ``sensor_k``): per building, level, training days and method, the 24-hour open-loop RMSE per zone
    on the validation week against the true temperatures (target <= 0.1 K), beside the nominal model's,
    and the seconds the fit took."""
    from lbcx.experiment.assembly import operate
    from lbcx.identify import identify, open_loop_rmse
    from lbcx.identify.data import Trajectories

    rows = []
    for level in levels:
        for seed in plant_seeds:
            exp = _learner("rbc", "tou", 12, 0, f"+condition={level}", f"plant.seed={seed}",
                           f"plant.sensor_k={sensor_k}")
            val = exp.scenario("val")
            r = simulate(exp.controller(), val, exp.simulated)
            days = tuple(str(d.date()) for d in val.days)
            held = Trajectories(days, r.T[:, :-1], r.u, val.w[:, : val.n_steps], "validation week, true temperatures")
            nominal = float(open_loop_rmse(exp.building, held).max())
            for n in train_days:
                data = operate(exp, "rbc", n)
                for method in ("output_error", "one_step"):
                    fit = identify(data, exp.building, method)
                    rmse = open_loop_rmse(fit.building, held)
                    rows.append({"bench": "identify", "variant": f"{level}, plant seed {seed}, {n} days, {method}",
                                 "fit_s": round(fit.seconds, 2), "val_24h_rmse_k_max": round(float(rmse.max()), 4),
                                 "val_24h_rmse_k": np.round(rmse, 3).tolist(), "nominal_rmse_k_max": round(nominal, 3),
                                 "target_rmse_k": 0.1})
                    print(pd.DataFrame(rows[-1:]).to_string(index=False), flush=True)
    return rows
