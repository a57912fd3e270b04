"""The closed loop: one engine for every controller, vectorised over days.

At each step the plant's sensors are read, the controller gets its observation and
decides, the plant applies the action (clipped to its box) and advances, and the
stage cost is charged on what the plant applied and metered
(:func:`lbcx.building.physics.charged`).  Everything is recorded in a :class:`Rollout`.
The plant is anything with :class:`lbcx.plants.base.Plant`'s methods; a
:class:`~lbcx.building.physics.Building` given instead is run as the ROM plant.
"""

from __future__ import annotations

import copy
import time
from dataclasses import dataclass, replace

import numpy as np
import pandas as pd
from joblib import Parallel, delayed, parallel_config
from tqdm.auto import tqdm

from lbcx.building import physics as phy
from lbcx.building.physics import ACTION_NAMES, COST_TERMS, Building
from lbcx.inputs.scenario import Controller, Scenario
from lbcx.plants.base import Plant
from lbcx.plants.rom import RomPlant
from lbcx.resources.threads import per_worker


@dataclass
class Rollout:
    """Per-step record of a closed-loop run over ``B`` days of ``N`` steps."""

    scenario: Scenario
    T: np.ndarray  # [B, N+1, 5] true zone temperatures
    u: np.ndarray  # [B, N, 6] applied (clipped) actions
    p_chiller: np.ndarray  # [B, N] kW
    p_fan: np.ndarray
    p_total: np.ndarray
    energy_cost: np.ndarray  # [B, N]
    comfort_cost: np.ndarray
    pc_cost: np.ndarray
    cost: np.ndarray
    controller_time_s: float  # reset + all act calls, summed over the whole batch (one worker's compute)
    wall_s: float = float("nan")  # wall-clock time of the whole closed loop

    @property
    def daily_cost(self) -> np.ndarray:
        return self.cost.sum(axis=1)

    def trajectories(self, sensed: np.ndarray | None = None) -> pd.DataFrame:
        """Long table, one row per day and step: temperatures, actions, power, cost terms; ``sensed``
        ``[D, N, 5]``: what the sensors read of the zone temperatures, beside the true ones (``T_1_sensor``...)."""
        B, N = self.cost.shape
        sc = self.scenario
        cols: dict[str, np.ndarray] = {
            "date": np.repeat([d.strftime("%Y-%m-%d") for d in sc.days], N),
            "step": np.tile(np.arange(N), B),
            "time": np.tile(sc.times.strftime("%H:%M"), B),
        }
        for z in range(phy.N_ZONES):
            cols[f"T_{z + 1}"] = self.T[:, :-1, z].ravel()
        if sensed is not None:
            for z in range(phy.N_ZONES):
                cols[f"T_{z + 1}_sensor"] = sensed[:, :, z].ravel()
        for i, name in enumerate(ACTION_NAMES):
            cols[name] = self.u[:, :, i].ravel()
        for i, name in enumerate(phy.EXO_NAMES):
            cols[name] = sc.w[:, :, i].ravel()
        cols["price"] = sc.price.ravel()
        cols["price_forecast"] = sc.price_forecast.ravel()
        if sc.limit is not None:
            cols["limit"] = sc.limit.ravel()
        cols["band_lo"] = np.tile(sc.band_lo, B)
        cols["band_hi"] = np.tile(sc.band_hi, B)
        for name in ("p_chiller", "p_fan", "p_total", *COST_TERMS):
            cols[name] = getattr(self, name).ravel()
        return pd.DataFrame(cols)


def check_actions(plant: Plant, u: np.ndarray, n_days: int) -> np.ndarray:
    """The controller's action as a float array, its shape and finiteness checked (the plant clips it)."""
    u = np.asarray(u, dtype=float)
    if u.shape != (n_days, plant.lb.size):
        raise ValueError(f"controller returned actions of shape {u.shape}, expected {(n_days, plant.lb.size)}")
    if not np.all(np.isfinite(u)):
        raise ValueError("controller returned non-finite actions")
    return u


def simulate(
    controller: Controller,
    scenario: Scenario,
    plant: Plant | Building,
    lookahead: int = 12,
    progress: bool = False,
    u_init: np.ndarray | None = None,
    workers: int = 1,
) -> Rollout:
    """Run ``controller`` in closed loop on ``plant`` over every day of ``scenario`` (a ``Building``: the
    ROM plant with exact sensors).

    ``u_init`` is the action taken to be applied before step 0 (the first
    linearisation point of convex controllers); default minimum power.

    ``workers > 1`` runs the days as independent closed loops in that many
    processes (days never interact: each starts from its own ``T0``).  Worth
    it for optimisation-based controllers, whose solves are per day anyway;
    vectorised policies (RBC, DPC) are fastest with one worker.  Each worker
    gets a copy of the controller; the per-day ``stats`` lists of those copies
    are concatenated back onto ``controller.stats`` in day order.
    """
    tic = time.perf_counter()
    plant = RomPlant(plant) if isinstance(plant, Building) else plant
    if plant.continuous:
        out = _simulate_in_turn(controller, scenario, plant, lookahead, progress, u_init)
    elif workers > 1 and scenario.n_days > 1:
        out = _simulate_parallel(controller, scenario, plant, lookahead, progress, u_init, workers)
    else:
        out = _simulate(controller, scenario, plant, lookahead, progress, u_init)
    out.wall_s = time.perf_counter() - tic
    return out


def _simulate_day(controller: Controller, scenario: Scenario, plant: Plant, lookahead: int,
                  u_init: np.ndarray | None) -> tuple[Rollout, list]:
    """One worker's job: private copies of the controller and the plant on one day."""
    rollout = _simulate(controller, scenario, plant, lookahead, False, u_init)
    return rollout, list(getattr(controller, "stats", None) or [])


def _simulate_parallel(controller: Controller, scenario: Scenario, plant: Plant, lookahead: int,
                       progress: bool, u_init: np.ndarray | None, workers: int) -> Rollout:
    B = scenario.n_days
    u_inits = np.broadcast_to(plant.u_rest if u_init is None else u_init, (B, plant.lb.size))
    jobs = (delayed(_simulate_day)(copy.copy(controller), scenario.subset([d]), copy.copy(plant), lookahead,
                                   u_inits[d:d + 1]) for d in range(B))
    # Each worker's BLAS/OpenMP pools get its share of this job's cores.
    with parallel_config(backend="loky", inner_max_num_threads=per_worker(workers)):
        results = Parallel(n_jobs=workers, return_as="generator")(jobs)
        parts = list(tqdm(results, total=B, desc=f"{getattr(controller, 'name', 'controller')} days "
                          f"({workers} workers)", disable=not progress, leave=False))
    if hasattr(controller, "stats"):
        controller.stats = [s for _, stats in parts for s in stats]
    return concat([r for r, _ in parts], scenario)


def _simulate_in_turn(controller: Controller, scenario: Scenario, plant: Plant, lookahead: int,
                      progress: bool, u_init: np.ndarray | None) -> Rollout:
    """A continuous plant's days, one after another on the one building (the controller ``reset`` for each
    day); the controller's per-day ``stats`` kept in day order."""
    parts, stats = [], []
    try:
        plant.reset(scenario)  # the run over all the days; each day's reset then continues it
        for d in tqdm(range(scenario.n_days), desc=f"{getattr(controller, 'name', 'controller')} days on "
                      f"{plant.name}", disable=not progress, leave=False):
            parts.append(_simulate(controller, scenario.subset([d]), plant, lookahead, False, u_init))
            stats += list(getattr(controller, "stats", None) or [])
    finally:
        plant.close()  # the run ends with the loop
    if hasattr(controller, "stats"):
        controller.stats = stats
    return concat(parts, scenario)


def concat(rollouts: list[Rollout], scenario: Scenario) -> Rollout:
    """Rollouts of some of ``scenario``'s days each, in day order, as the one rollout of ``scenario``."""
    arrays = {k: np.concatenate([getattr(r, k) for r in rollouts])
              for k in ("T", "u", "p_chiller", "p_fan", "p_total", *COST_TERMS)}
    return replace(rollouts[0], scenario=scenario, controller_time_s=sum(r.controller_time_s for r in rollouts),
                   **arrays)


def _simulate(controller: Controller, scenario: Scenario, plant: Plant, lookahead: int,
              progress: bool, u_init: np.ndarray | None) -> Rollout:
    B, N = scenario.n_days, scenario.n_steps
    u_prev = np.broadcast_to(plant.u_rest if u_init is None else u_init, (B, plant.lb.size)).copy()
    T, u = np.empty((B, N + 1, scenario.T0.shape[1])), np.empty((B, N, plant.lb.size))
    rec = {k: np.zeros((B, N)) for k in ("p_chiller", "p_fan", "p_total", *COST_TERMS)}
    stages = scenario.stages
    plant.reset(scenario)

    tic = time.perf_counter()
    controller.reset(scenario)
    ctrl_time = time.perf_counter() - tic

    steps = tqdm(range(N), desc=f"{getattr(controller, 'name', 'controller')} x {B} days",
                 disable=not progress, leave=False)
    for t in steps:
        reading = plant.read(t)
        obs = scenario.observation(t, reading.T, reading.x, u_prev, lookahead)
        tic = time.perf_counter()
        action = controller.act(obs)
        ctrl_time += time.perf_counter() - tic
        step = plant.apply(t, None if action is None else check_actions(plant, action, B))
        terms = phy.charged(plant.dt_h, step.T, step.p_total, stages.at(t))
        for k, v in {"p_chiller": step.p_chiller, "p_fan": step.p_fan, "p_total": step.p_total, **terms}.items():
            rec[k][:, t] = v
        T[:, t], u[:, t] = step.T, step.u
        u_prev = step.u
    T[:, N] = plant.temps()
    return Rollout(scenario=scenario, T=T, u=u, controller_time_s=ctrl_time, **rec)
