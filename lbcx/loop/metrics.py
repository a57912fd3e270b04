"""Per-day KPIs of a rollout, computed the same way for every controller (BOPTEST-style)."""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd

from lbcx.building.physics import Building, band_deviation, power
from lbcx.loop.simulate import Rollout

KPIS = ("cost", "energy_cost", "comfort_cost", "pc_cost", "energy_kwh", "discomfort_kh", "peak_kw",
        "limit_excess_kwh", "time_per_day_s")


def model_power(model: Building, rollout: Rollout) -> np.ndarray:
    """``[B, N]`` kW: the model's power formula on the actions the plant applied and the step's inputs, beside
    what the plant metered (the same on the ROM plant; EnergyPlus meters its own equipment)."""
    sc = rollout.scenario
    return power(model, rollout.u, sc.w[:, : sc.n_steps])[2]


def daily_kpis(rollout: Rollout, dt_h: float, model: Building | None = None) -> pd.DataFrame:
    """One row per day (and ``energy_kwh_model``, the ``model``'s power formula's energy, given a model).

    * ``cost`` (and its parts): the paper's daily cost, eq. (5);
    * ``energy_kwh``: HVAC energy, sum of P tau;
    * ``discomfort_kh``: kelvin-hours outside the comfort band, summed over zones;
    * ``peak_kw``: highest 5-minute power;
    * ``limit_excess_kwh``: energy above the power limit (PC; 0 otherwise);
    * ``time_per_day_s``: controller wall time (reset + act) divided by the days of the batch.
    """
    sc = rollout.scenario
    T = rollout.T[:, :-1]  # temperatures charged at each step
    dev = band_deviation(T, sc.band_lo[None, :, None], sc.band_hi[None, :, None])
    excess = (np.zeros_like(rollout.p_total) if sc.limit is None
              else np.maximum(rollout.p_total - sc.limit, 0.0))
    model_kwh = {} if model is None else {"energy_kwh_model": model_power(model, rollout).sum(1) * dt_h}
    return pd.DataFrame({
        "date": [d.strftime("%Y-%m-%d") for d in sc.days],
        "cost": rollout.cost.sum(1),
        "energy_cost": rollout.energy_cost.sum(1),
        "comfort_cost": rollout.comfort_cost.sum(1),
        "pc_cost": rollout.pc_cost.sum(1),
        "energy_kwh": rollout.p_total.sum(1) * dt_h,
        "discomfort_kh": dev.sum(axis=(1, 2)) * dt_h,
        "peak_kw": rollout.p_total.max(1),
        "limit_excess_kwh": excess.sum(1) * dt_h,
        "time_per_day_s": np.full(sc.n_days, rollout.controller_time_s / sc.n_days),
        "mean_T_oa": sc.w[:, :, 0].mean(1),
        **model_kwh,
    })


def solver_metrics(stats: list[dict[str, Any]] | None) -> dict[str, float]:
    """Solve counts and times of optimisation-based controllers (empty for the others)."""
    if not stats:
        return {}
    st = pd.DataFrame(stats)
    out = {"test/solver_failures": float((~st["success"].astype(bool)).sum()), "test/solves": float(len(st))}
    if "solve_s" in st:
        out["test/solve_s_median"] = float(st["solve_s"].median())
        out["test/solve_s_p95"] = float(st["solve_s"].quantile(0.95))
    if "iterations" in st:
        out["test/iterations_median"] = float(st["iterations"].median())
    return out
