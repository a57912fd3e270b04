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
from dataclasses import dataclass, field, replace
from functools import lru_cache
from typing import Any

import casadi as ca
import numpy as np
from tqdm.auto import tqdm

from lbcx.building import physics as phy
from lbcx.building.backends import Ops, get_ops
from lbcx.building.physics import N_ACTIONS, N_ZONES, Building
from lbcx.scenario import Observation, Scenario

DEFAULT_IPOPT: dict[str, Any] = {
    "tol": 1e-8,
    "acceptable_tol": 1e-6,
    "max_iter": 3000,
    "print_level": 0,
    "sb": "yes",
    # Monotone barrier: fewer iterations than "adaptive" on PC days and equal or lower local optima
    # (8 test days per program, measured).
    "mu_strategy": "monotone",
    # Keep iterates inside the action box: the chiller's max(T_oa - T_s, 0) kinks at
    # T_s = T_oa, which sits on the bound T_s = 16 C on mild nights.
    "bound_relax_factor": 0.0,
}


def initial_guess(building: Building, kind: str, n_steps: int) -> np.ndarray:
    """Constant action schedules IPOPT starts from.

    The day problem is nonconvex and IPOPT finds local optima that differ by a
    few hundredths of a percent depending on the start; OPT keeps the best of
    its ``starts`` (``min_power``: idle; ``cool``: triple minimum flow at 12 C;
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
class StageNLP:
    """What every N-stage CasADi NLP here shares, whatever its variable order: the parameters
    ``[x0, vec(W), P, LO, HI(, LIM)]`` and the ``n_aux`` aux points ``y`` per stage of the
    squared-distance terms (:func:`projection_ops`; none in the kinked form)."""

    n_steps: int
    has_limit: bool
    n_aux: int
    aux_bounds: ca.Function  # (P, LO, HI, LIM) [1, N] each -> lower, upper [n_aux, N]
    aux_values: ca.Function  # (X_prev, U, W) [., N] -> the projected quantities [n_aux, N]

    def params(self, x0: np.ndarray, w: np.ndarray, price: np.ndarray, lo: np.ndarray, hi: np.ndarray,
               limit: np.ndarray | None) -> np.ndarray:
        """The parameter vector (``w`` is ``[N, 6]``)."""
        parts = [x0, w.T.ravel(order="F"), price, lo, hi]
        if self.has_limit:
            parts.append(limit)
        return np.concatenate([np.asarray(p, dtype=float).ravel(order="F") for p in parts])

    def aux_box(self, price: np.ndarray, lo: np.ndarray, hi: np.ndarray,
                limit: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper bounds ``[N, n_aux]`` of the aux points (computed once per solve, used twice)."""
        if not self.n_aux:  # the kinked form: nothing to evaluate (MPC calls this at every step)
            return np.zeros((self.n_steps, 0)), np.zeros((self.n_steps, 0))
        lim = np.zeros(self.n_steps) if limit is None else limit
        lb, ub = self.aux_bounds(*(np.asarray(a, dtype=float).reshape(1, -1) for a in (price, lo, hi, lim)))
        return lb.full().T, ub.full().T  # [N, n_aux]

    def aux_guess(self, x0: np.ndarray, u: np.ndarray, x_next: np.ndarray, w: np.ndarray,
                  box: tuple[np.ndarray, np.ndarray]) -> np.ndarray:
        """The optimal aux points for given actions and states (their projections): ``[N, n_aux]``.

        With these the NLP's objective at the initial guess is the true cost of the guess.
        """
        if not self.n_aux:
            return np.zeros((self.n_steps, 0))
        x_prev = np.vstack([x0, x_next[:-1]])
        v = self.aux_values(x_prev.T, u.T, np.asarray(w).T).full().T
        return np.clip(v, *box)


@dataclass(frozen=True)
class DayProblem(StageNLP):
    """A parametric day-long NLP (OPT's; MPC's on IPOPT) and the bookkeeping to fill and read it.

    Decision vector ``z = [u_0..u_{N-1} (6 each), x_1..x_N (5 each), y_0..y_{N-1}]``:
    actions, states (multiple shooting) and, per stage, the ``n_aux`` points
    ``y`` of the squared-distance terms (:func:`projection_ops`).
    """

    solver: ca.Function

    def pack(self, u: np.ndarray, x_next: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Decision vector from actions ``[N, 6]``, states ``x_1..x_N`` ``[N, 5]`` and aux points ``[N, n_aux]``."""
        return np.concatenate([u.ravel(), x_next.ravel(), y.ravel()])

    def unpack(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        n, z = self.n_steps, np.asarray(z).ravel()
        nu, nx = n * N_ACTIONS, n * N_ZONES
        return (z[:nu].reshape(n, N_ACTIONS), z[nu:nu + nx].reshape(n, N_ZONES),
                z[nu + nx:].reshape(n, self.n_aux))

    def bounds(self, building: Building, box: tuple[np.ndarray, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
        """Action box on every step, free states, aux points in their intervals (``box``: :meth:`aux_box`)."""
        n = self.n_steps
        alb, aub = box
        lbx = np.concatenate([np.tile(building.lb, n), np.full(n * N_ZONES, -np.inf), alb.ravel()])
        ubx = np.concatenate([np.tile(building.ub, n), np.full(n * N_ZONES, np.inf), aub.ravel()])
        return lbx, ubx


def projection_ops() -> tuple[Ops, list[tuple[ca.SX, ca.SX, ca.SX, ca.SX]]]:
    """CasADi ops whose squared distances are smooth and exact, and the record of their aux variables.

    ``dist(v, [lo, hi])^2 = min_{lo <= y <= hi} (v - y)^2``: each call creates a
    variable ``y`` shaped like ``v``, bounded by ``[lo, hi]`` (bounds are cheap
    for IPOPT: no constraint rows), and returns ``(v - y)^2``.  The optimum over
    ``y`` is the projection of ``v``, so the problem's optimum and its cost are
    unchanged, but the kinks of ``max(., 0)^2`` at the band edges and the power
    limit are gone: on PC days IPOPT needs 2-5x fewer iterations (measured).
    Records ``(y, v, lower, upper)``, the bounds as expressions of the stage's parameters.
    """
    records: list[tuple[ca.SX, ca.SX, ca.SX, ca.SX]] = []

    def sqdist(v: ca.SX, lo: Any, hi: Any) -> ca.SX:
        y = ca.SX.sym(f"y{len(records)}", v.shape[0])
        ones = ca.DM.ones(v.shape[0])
        records.append((y, v, ones * (-np.inf if lo is None else lo), ones * (np.inf if hi is None else hi)))
        return (v - y) ** 2

    return replace(get_ops("casadi"), sqdist=sqdist), records


@dataclass(frozen=True)
class StageFunctions:
    """One stage of every CasADi NLP here, as functions of a stage's symbols.

    ``step (x, u, w) -> x+`` and ``cost (x, u, w, price, lo, hi, limit, y) ->
    stage cost`` are the physics module's one definition on CasADi symbols;
    OPT's day NLP and MPC's horizons (in either variable order) map them over
    their stages.  With ``n_aux`` > 0 (the smooth form, :func:`projection_ops`)
    ``aux_bounds (price, lo, hi, limit) -> lower, upper`` bound the stage's aux
    points ``y`` and ``aux_values (x, u, w)`` gives the quantities they project.
    """

    step: ca.Function
    cost: ca.Function
    aux_bounds: ca.Function
    aux_values: ca.Function
    n_aux: int


def stage_functions(building: Building, has_limit: bool, nu: float, smooth: bool) -> StageFunctions:
    """The stage's functions; ``smooth``: comfort and PC terms by aux points, else ``max(., 0)^2``."""
    xs, us, ws = ca.SX.sym("x", N_ZONES), ca.SX.sym("u", N_ACTIONS), ca.SX.sym("w", 6)
    pr, lo, hi, lim = (ca.SX.sym(n) for n in ("price", "lo", "hi", "limit"))
    ops, aux = projection_ops() if smooth else (get_ops("casadi"), [])
    cost = phy.stage_cost(building, xs, us, ws, pr, lo, hi, lim if has_limit else None, nu, ops)

    def stack(i: int) -> ca.SX:
        return ca.vertcat(*[r[i] for r in aux]) if aux else ca.SX(0, 1)

    ys = stack(0)
    return StageFunctions(
        step=ca.Function("step", [xs, us, ws], [phy.step(building, xs, us, ws, get_ops("casadi"))]),
        cost=ca.Function("cost", [xs, us, ws, pr, lo, hi, lim, ys], [cost]),
        aux_bounds=ca.Function("aux_bounds", [pr, lo, hi, lim], [stack(2), stack(3)]),
        aux_values=ca.Function("aux_values", [xs, us, ws], [stack(1)]),
        n_aux=ys.shape[0])


@lru_cache(maxsize=16)
def build_day_problem(building: Building, n_steps: int, has_limit: bool, nu: float,
                      ipopt: tuple[tuple[str, Any], ...] = (), smooth: bool = True) -> DayProblem:
    """Build (once, cached) the multiple-shooting NLP of a day of ``n_steps``.

    ``smooth``: write the comfort and PC terms with aux variables
    (:func:`projection_ops`) rather than ``max(., 0)^2``.  Same optimum; fewer
    iterations for OPT's cold day solves, more for MPC's warm-started short ones.
    """
    f = stage_functions(building, has_limit, nu, smooth)
    n, n_aux = n_steps, f.n_aux
    U = ca.SX.sym("U", N_ACTIONS, n)
    X = ca.SX.sym("X", N_ZONES, n)  # X[:, k] is x_{k+1}
    Y = ca.SX.sym("Y", n_aux, n)
    x0 = ca.SX.sym("x0", N_ZONES)
    W = ca.SX.sym("W", 6, n)
    P, LO, HI, LIM = (ca.SX.sym(name, 1, n) for name in ("P", "LO", "HI", "LIM"))
    X_prev = ca.horzcat(x0, X[:, : n - 1])
    g = X - f.step.map(n)(X_prev, U, W)
    J = ca.sum2(f.cost.map(n)(X_prev, U, W, P, LO, HI, LIM if has_limit else ca.DM.zeros(1, n), Y))
    p = [x0, ca.vec(W), ca.vec(P), ca.vec(LO), ca.vec(HI)] + ([ca.vec(LIM)] if has_limit else [])
    z = ca.vertcat(ca.vec(U), ca.vec(X), ca.vec(Y))
    opts = {"ipopt": {**DEFAULT_IPOPT, **dict(ipopt)}, "print_time": False, "record_time": True}
    solver = ca.nlpsol("opt_day", "ipopt", {"x": z, "p": ca.vertcat(*p), "f": J, "g": ca.vec(g)}, opts)
    return DayProblem(solver=solver, n_steps=n, has_limit=has_limit, n_aux=n_aux,
                      aux_bounds=f.aux_bounds.map(n), aux_values=f.aux_values.map(n))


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
    starts: tuple[str, ...] = ("min_power",)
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
        data = (scenario.price[d], scenario.band_lo, scenario.band_hi, limit)
        x_guess = rollout_states(b, x0, u_guess, scenario.w[d])
        box = prob.aux_box(*data)
        z0 = prob.pack(u_guess, x_guess, prob.aux_guess(x0, u_guess, x_guess, scenario.w[d], box))
        p = prob.params(x0, scenario.w[d], *data)
        lbx, ubx = prob.bounds(b, box)
        tic = time.perf_counter()
        sol = prob.solver(x0=z0, p=p, lbx=lbx, ubx=ubx, lbg=0.0, ubg=0.0)
        wall = time.perf_counter() - tic
        st = prob.solver.stats()
        u, _, _ = prob.unpack(sol["x"].full())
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
