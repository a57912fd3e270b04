"""OPT: the full-day open-loop optimum of the exact nonconvex problem (paper section 3.1, eq. 5).

With a perfect model and perfect forecasts (assumptions A.1, A.2) solving the
whole day once at t=0 and applying the plan is optimal: the baseline of every
relative error.  OPT is an oracle: it plans on the charged price (RTP, not
the DAP forecast), read from the scenario at ``reset``.

The NLP is built once per (building, day length, program kind) as a parametric
CasADi problem -- multiple shooting, every stage the same
:func:`lbcx.building.physics.step` and :func:`~lbcx.building.physics.stage_cost`
the simulator uses -- and reused across days with IPOPT.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any

import casadi as ca
import numpy as np
from tqdm.auto import tqdm

from lbcx.building import physics as phy
from lbcx.building.backends import get_ops
from lbcx.building.physics import N_ACTIONS, N_ZONES, Building
from lbcx.scenario import Observation, Scenario

DEFAULT_IPOPT: dict[str, Any] = {
    "tol": 1e-8,
    "acceptable_tol": 1e-6,
    "max_iter": 3000,
    "print_level": 0,
    "sb": "yes",
    "mu_strategy": "adaptive",
    # Keep iterates inside the action box: the chiller's max(T_oa - T_s, 0) kinks at
    # T_s = T_oa, which sits on the bound T_s = 16 C on mild nights.
    "bound_relax_factor": 0.0,
}


def initial_guess(building: Building, kind: str, n_steps: int) -> np.ndarray:
    """Constant action schedules IPOPT starts from.

    The day problem is nonconvex and IPOPT finds local optima that differ by a
    few tenths of a percent depending on the start; OPT keeps the best of
    several starts (``min_power``: idle; ``cool``: triple minimum flow at 12 C;
    ``mid``: the middle of the box).
    """
    lb, ub = building.lb, building.ub
    guesses = {
        "min_power": building.u_min_power,
        "cool": np.minimum(np.r_[3.0 * lb[:N_ZONES], 12.0], ub),
        "mid": 0.5 * (lb + ub),
    }
    if kind not in guesses:
        raise ValueError(f"controller.starts: unknown start {kind!r}; expected one of {sorted(guesses)}")
    return np.tile(np.clip(guesses[kind], lb, ub), (n_steps, 1))


@dataclass(frozen=True)
class DayProblem:
    """A parametric day-long NLP and the bookkeeping to fill and read it."""

    solver: ca.Function
    n_steps: int
    has_limit: bool

    def params(self, x0: np.ndarray, w: np.ndarray, price: np.ndarray, lo: np.ndarray, hi: np.ndarray,
               limit: np.ndarray | None) -> np.ndarray:
        parts = [x0, w.T.ravel(order="F"), price, lo, hi]
        if self.has_limit:
            parts.append(limit)
        return np.concatenate([np.asarray(p, dtype=float).ravel(order="F") for p in parts])

    def pack(self, u: np.ndarray, x_next: np.ndarray) -> np.ndarray:
        """Decision vector from actions ``[N, 6]`` and states ``x_1..x_N`` ``[N, 5]``."""
        return np.concatenate([u.ravel(), x_next.ravel()])

    def unpack(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        n = self.n_steps
        z = np.asarray(z).ravel()
        return z[: n * N_ACTIONS].reshape(n, N_ACTIONS), z[n * N_ACTIONS:].reshape(n, N_ZONES)

    def bounds(self, building: Building) -> tuple[np.ndarray, np.ndarray]:
        """Action box on every step; states are free."""
        n = self.n_steps
        lbx = np.concatenate([np.tile(building.lb, n), np.full(n * N_ZONES, -np.inf)])
        ubx = np.concatenate([np.tile(building.ub, n), np.full(n * N_ZONES, np.inf)])
        return lbx, ubx


@lru_cache(maxsize=16)
def build_day_problem(building: Building, n_steps: int, has_limit: bool, nu: float,
                      ipopt: tuple[tuple[str, Any], ...] = ()) -> DayProblem:
    """Build (once, cached) the multiple-shooting NLP of a day of ``n_steps``."""
    ops = get_ops("casadi")
    xs, us, ws = ca.SX.sym("x", N_ZONES), ca.SX.sym("u", N_ACTIONS), ca.SX.sym("w", 6)
    pr, lo, hi, lim = (ca.SX.sym(n) for n in ("price", "lo", "hi", "limit"))
    f_step = ca.Function("step", [xs, us, ws], [phy.step(building, xs, us, ws, ops)])
    cost = phy.stage_cost(building, xs, us, ws, pr, lo, hi, lim if has_limit else None, nu, ops)
    f_cost = ca.Function("cost", [xs, us, ws, pr, lo, hi, lim], [cost])

    n = n_steps
    U = ca.SX.sym("U", N_ACTIONS, n)
    X = ca.SX.sym("X", N_ZONES, n)  # X[:, k] is x_{k+1}
    x0 = ca.SX.sym("x0", N_ZONES)
    W = ca.SX.sym("W", 6, n)
    P, LO, HI, LIM = (ca.SX.sym(name, 1, n) for name in ("P", "LO", "HI", "LIM"))
    X_prev = ca.horzcat(x0, X[:, : n - 1])
    g = X - f_step.map(n)(X_prev, U, W)
    J = ca.sum2(f_cost.map(n)(X_prev, U, W, P, LO, HI, LIM if has_limit else ca.DM.zeros(1, n)))
    p = [x0, ca.vec(W), ca.vec(P), ca.vec(LO), ca.vec(HI)] + ([ca.vec(LIM)] if has_limit else [])
    # z = [u_0 (6), u_1 (6), ..., x_1 (5), x_2 (5), ...]
    z = ca.vertcat(ca.vec(U), ca.vec(X))
    opts = {"ipopt": {**DEFAULT_IPOPT, **dict(ipopt)}, "print_time": False, "record_time": True}
    solver = ca.nlpsol("opt_day", "ipopt", {"x": z, "p": ca.vertcat(*p), "f": J, "g": ca.vec(g)}, opts)
    return DayProblem(solver=solver, n_steps=n, has_limit=has_limit)


def rollout_states(building: Building, x0: np.ndarray, u: np.ndarray, w: np.ndarray) -> np.ndarray:
    """States ``x_1..x_N`` of the exact model under actions ``u`` (initial guesses)."""
    xs, x = [], x0
    for t in range(u.shape[0]):
        x = phy.step(building, x, u[t], w[t])
        xs.append(x)
    return np.array(xs)


@dataclass
class OPT:
    """Open-loop optimal control with CasADi + IPOPT, one solve per day."""

    building: Building
    ipopt: dict[str, Any] = field(default_factory=dict)
    starts: tuple[str, ...] = ("min_power", "cool", "mid")
    progress: bool = True
    name: str = "opt"
    stats: list[dict[str, Any]] = field(default_factory=list, init=False)
    _plan: np.ndarray | None = field(default=None, init=False, repr=False)

    def problem(self, scenario: Scenario) -> DayProblem:
        return build_day_problem(self.building, scenario.n_steps, scenario.limit is not None,
                                 float(scenario.nu), tuple(sorted(self.ipopt.items())))

    def solve_day(self, scenario: Scenario, d: int, u_guess: np.ndarray | None = None) -> tuple[np.ndarray, dict]:
        """Locally optimal actions ``[N, 6]`` of day ``d`` from one start, and solver statistics."""
        prob = self.problem(scenario)
        b = self.building
        x0 = b.state_from_temps(scenario.T0[d])
        if u_guess is None:
            u_guess = initial_guess(b, "min_power", scenario.n_steps)
        limit = None if scenario.limit is None else scenario.limit[d]
        z0 = prob.pack(u_guess, rollout_states(b, x0, u_guess, scenario.w[d]))
        p = prob.params(x0, scenario.w[d], scenario.price[d], scenario.band_lo, scenario.band_hi, limit)
        lbx, ubx = prob.bounds(b)
        tic = time.perf_counter()
        sol = prob.solver(x0=z0, p=p, lbx=lbx, ubx=ubx, lbg=0.0, ubg=0.0)
        wall = time.perf_counter() - tic
        st = prob.solver.stats()
        u, _ = prob.unpack(sol["x"].full())
        info = {"date": scenario.days[d].strftime("%Y-%m-%d"), "status": st["return_status"],
                "success": bool(st["success"]), "iterations": int(st["iter_count"]),
                "objective": float(sol["f"]), "solve_s": wall}
        return np.clip(u, b.lb, b.ub), info

    def best_of_starts(self, scenario: Scenario, d: int) -> tuple[np.ndarray, dict]:
        """Solve day ``d`` from every start; keep the lowest objective among converged solves."""
        if not self.starts:
            raise ValueError("controller.starts: give at least one initial guess")
        results = [self.solve_day(scenario, d, initial_guess(self.building, k, scenario.n_steps))
                   for k in self.starts]
        ok = [r for r in results if r[1]["success"]] or results
        u, info = min(ok, key=lambda r: r[1]["objective"])
        info = {**info, "start": self.starts[[r[1] is info for r in results].index(True)],
                "solve_s": sum(r[1]["solve_s"] for r in results),
                "iterations_all": [r[1]["iterations"] for r in results],
                "objectives_all": [r[1]["objective"] for r in results]}
        return u, info

    def reset(self, scenario: Scenario) -> None:
        plans, self.stats = [], []
        for d in tqdm(range(scenario.n_days), desc="OPT days", disable=not self.progress, leave=False):
            u, info = self.best_of_starts(scenario, d)
            plans.append(u)
            self.stats.append(info)
        self._plan = np.stack(plans)

    def act(self, obs: Observation) -> np.ndarray:
        if self._plan is None:
            raise RuntimeError("OPT.act called before reset")
        return self._plan[:, obs.t]
