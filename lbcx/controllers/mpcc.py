"""MPC-C: receding-horizon control on the convex twin (paper section 3.3).

Same loop as MPC, but each step's K-step problem uses the convexified model:
the bilinear cooling ``m (T_s - T)`` and the chiller load ``sum(m) (T_oa -
T_s)`` linearised around the current operating point (the last applied
action and the current zone temperatures), the chiller's ``max(., 0)`` and
the fan's ``k1 m^3`` kept (both convex).  The plant stays exact.

The problem is one cvxpy problem per K, written in DPP form and compiled
once: the linearised dynamics enter as the coefficients of
:func:`lbcx.building.physics.linear_coefficients` (so the solver plans on
the physics module's own twin), the stage cost is
:func:`lbcx.building.physics.cost_terms` written on per-stage cvxpy
expressions.  Each step only writes parameter values and calls the solver.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from functools import lru_cache
from typing import Any

import cvxpy as cp
import numpy as np

from lbcx.building import physics as phy
from lbcx.building.backends import Ops, get_ops
from lbcx.building.physics import N_ACTIONS, N_ZONES, Building
from lbcx.controllers.receding import Plan, RecedingHorizon, Window


@dataclass(frozen=True)
class ConvexProblem:
    """The parametric K-step convex problem and its parameters (by name)."""

    problem: cp.Problem
    params: dict[str, cp.Parameter]
    U: cp.Variable  # [K, 6]
    X: cp.Variable  # [K + 1, 5]
    K: int
    cache: dict[str, Any] = field(default_factory=dict, compare=False, repr=False)

    def set(self, win: Window, building: Building, theta: np.ndarray | None = None,
            q: np.ndarray | None = None) -> None:
        """Write one window's numbers into the parameters."""
        F, G, c, g, h = phy.linear_coefficients(building, win.u_prev, win.T0, win.w)
        lbu, ubu = win.action_bounds(building)
        values = {"x0": win.x0, "F": F, "G": G, "c": c, "g": g, "h": h,
                  # The planner's price must be >= 0 for the problem to stay convex (DAP and TOU are).
                  "price": np.maximum(win.price, 0.0), "lo": win.lo, "hi": win.hi, "lbu": lbu, "ubu": ubu}
        if win.limit is not None:
            values["limit"] = win.limit
        if "theta" in self.params:
            values["theta"] = np.zeros(N_ZONES) if theta is None else theta
        if "q" in self.params:
            values["q"] = np.zeros(N_ZONES) if q is None else q
        for k, v in values.items():
            self.params[k].value = np.asarray(v, dtype=float)


def projection_ops() -> tuple[Ops, list[cp.Constraint]]:
    """cvxpy ops whose squared distances use one violation variable, and the list of its constraints.

    ``dist(v, [lo, hi])^2 = min_{lo <= v - z <= hi} z^2``: the violation ``z`` is
    ``v`` minus its projection on the interval (OPT's exact reformulation,
    :func:`lbcx.controllers.opt.projection_ops`, written with ``z = v - y``).  cvxpy
    writes ``max(., 0)^2`` with two epigraph variables, four inequalities and an
    equality per entry; this form needs one variable and two inequalities, so the
    K=48 conic problem shrinks from 1445 variables and 2501 rows to 965 and 1781,
    and Clarabel needs fewer iterations (TOU K=48, 3 days: 13.2 against 17.3 mean,
    same costs to 1e-5).  Only for affine ``v`` (the zone temperatures): the square
    of a convex ``v`` (the PC penalty's power, with the fan's cube) is not DCP, and
    those keep ``max(v - hi, 0)^2``.
    """
    cons: list[cp.Constraint] = []
    plain = get_ops("cvxpy")

    def sqdist(v: cp.Expression, lo: Any, hi: Any) -> cp.Expression:
        if not v.is_affine():
            return phy.outside_sq(v, lo, hi, plain)
        z = cp.Variable(v.shape)  # z = v - y, the violation: y = v - z in [lo, hi]
        cons.extend(([] if lo is None else [v - z >= lo]) + ([] if hi is None else [v - z <= hi]))
        return cp.square(z)

    return replace(plain, sqdist=sqdist), cons


@lru_cache(maxsize=32)
def build_convex_problem(building: Building, K: int, has_limit: bool, nu: float,
                         terminal: str | None = None) -> ConvexProblem:
    """Build (once, cached) the DPP problem over ``K`` stages.

    ``terminal`` adds MPC-CL's learned value of the state left at the end of
    the horizon: ``linear`` ``theta . x_K``, or ``quadratic``
    ``theta . x_K + sum(q * x_K^2)`` with ``q >= 0`` (convex).
    """
    if terminal not in (None, "linear", "quadratic"):
        raise ValueError(f"controller.form={terminal!r}: expected linear or quadratic")
    ops, aux_bounds = projection_ops()
    P = {
        "x0": cp.Parameter(N_ZONES, name="x0"),
        "F": cp.Parameter((N_ZONES, N_ZONES), name="F"),
        "G": cp.Parameter((N_ZONES, N_ACTIONS), name="G"),
        "c": cp.Parameter((K, N_ZONES), name="c"),
        "g": cp.Parameter((K, N_ACTIONS), name="g"),
        "h": cp.Parameter(K, name="h"),
        "price": cp.Parameter(K, nonneg=True, name="price"),
        "lo": cp.Parameter(K, name="lo"),
        "hi": cp.Parameter(K, name="hi"),
        "lbu": cp.Parameter((K, N_ACTIONS), name="lbu"),
        "ubu": cp.Parameter((K, N_ACTIONS), name="ubu"),
    }
    if has_limit:
        P["limit"] = cp.Parameter(K, name="limit")
    if terminal:
        P["theta"] = cp.Parameter(N_ZONES, name="theta")
    if terminal == "quadratic":
        P["q"] = cp.Parameter(N_ZONES, nonneg=True, name="q")
    U = cp.Variable((K, N_ACTIONS), name="U")
    X = cp.Variable((K + 1, N_ZONES), name="X")
    # Epigraph of the chiller's max(load, 0): the price multiplies the power, and DPP forbids a
    # parameter times an expression holding parameters (the load's coefficients).  At the optimum
    # S = max(load, 0) wherever power costs something.
    S = cp.Variable(K, nonneg=True, name="S")
    load = cp.sum(cp.multiply(P["g"], U), axis=1) + P["h"]
    cons = [X[0] == P["x0"], X[1:] == X[:-1] @ P["F"].T + U @ P["G"].T + P["c"], P["lbu"] <= U, P["ubu"] >= U,
            load <= S]
    stage = []
    for k in range(K):
        p_total = phy.power_linearized(building, U[k], None, None, ops, load=S[k])[2]
        stage.append(phy.cost_terms(building, X[k], U[k], None, P["price"][k], P["lo"][k], P["hi"][k],
                                    P["limit"][k] if has_limit else None, nu, ops, p_total=p_total)["cost"])
    objective = cp.sum(cp.hstack(stage))
    if terminal:
        objective = objective + P["theta"] @ X[K]
    if terminal == "quadratic":
        objective = objective + cp.sum(cp.multiply(P["q"], cp.square(X[K])))
    problem = cp.Problem(cp.Minimize(objective), cons + aux_bounds)
    if not problem.is_dcp(dpp=True):  # a modelling error, not a user error
        raise RuntimeError("MPC-C problem is not DPP")
    return ConvexProblem(problem, P, U, X, K)


@dataclass
class MPCC(RecedingHorizon):
    """Convex MPC with cvxpy (Clarabel by default; OSQP cannot take the fan's cube, SCS/ECOS can)."""

    solver: str = "CLARABEL"
    solver_options: dict[str, Any] = field(default_factory=dict)
    name: str = "mpcc"

    #: The terminal-cost form of the planned problem (MPC-CL sets one).
    terminal_form = None

    def prepare(self, K: int, has_limit: bool, nu: float) -> None:
        build_convex_problem(self.building, K, has_limit, nu, self.terminal_form).problem.get_problem_data(self.solver)

    def convex_problem(self, win: Window) -> ConvexProblem:
        return build_convex_problem(self.building, win.K, win.limit is not None, self._nu, self.terminal_form)

    def solve(self, win: Window, warm: Plan | None) -> tuple[Plan | None, dict[str, Any]]:
        cvx = self.convex_problem(win)
        cvx.set(win, self.building)
        return solve_convex(cvx, self.solver, self.solver_options, warm is not None)


#: Clarabel settings under the user's ``solver_options``.  Iterative refinement of each KKT solve
#: (on by default) took half of Clarabel's time here for no change in the iterations or the optimum
#: (K=48: 15 iterations either way, objective equal to 1e-9); presolve off was about 10% faster
#: again, same iterations and costs.  TOU K=48, 3 days, with :func:`projection_ops`: 6.8 s per day
#: before both changes and the smaller form, 2.8 s after (refinement off alone: 4.0-4.7 s).
CLARABEL_DEFAULTS: dict[str, Any] = {"iterative_refinement_enable": False, "presolve_enable": False}


def solve_convex(cvx: ConvexProblem, solver: str, options: dict[str, Any],
                 warm: bool) -> tuple[Plan | None, dict[str, Any]]:
    """Solve, and read the plan; ``(None, info)`` unless the solver reports an optimum.

    With Clarabel the parameters are applied to the compiled problem and the
    solver is called on the resulting data directly, reading the actions and
    states from the primal vector.  ``Problem.solve`` would also recover the
    duals of every constraint and re-evaluate the objective tree, which costs
    more than the solve itself for this small problem (a profile: 13 of 20 ms
    at K=12).  Other solvers take the standard path.
    """
    if solver.upper() != "CLARABEL":
        return _solve_standard(cvx, solver, options, warm)
    data, chain, inverse = cvx.problem.get_problem_data(solver, enforce_dpp=True)
    # The solver cache lets Clarabel update the previous solver's data in place (same sparsity)
    # instead of setting up a new one.
    tic = time.perf_counter()
    raw = chain.solver.solve_via_data(data, True, False, {**CLARABEL_DEFAULTS, **options}, solver_cache=cvx.cache)
    status = str(raw.status)
    # Wall time of the data update and the solve (Clarabel's own solve_time read above the caller's
    # wall clock here, so it is not used).
    info = {"success": status in ("Solved", "AlmostSolved"), "status": status, "iterations": int(raw.iterations),
            "solver_s": time.perf_counter() - tic}
    if not info["success"]:
        return None, info
    # The last reduction that records variable offsets maps the solver's primal vector.
    offsets = [i.var_offsets for i in inverse if hasattr(i, "var_offsets")][-1]
    z = np.asarray(raw.x)
    U = z[offsets[cvx.U.id]: offsets[cvx.U.id] + cvx.U.size].reshape(cvx.U.shape, order="F")
    X = z[offsets[cvx.X.id]: offsets[cvx.X.id] + cvx.X.size].reshape(cvx.X.shape, order="F")
    return Plan(U, X[1:]), info


def _solve_standard(cvx: ConvexProblem, solver: str, options: dict[str, Any],
                    warm: bool) -> tuple[Plan | None, dict[str, Any]]:
    try:
        cvx.problem.solve(solver=solver, warm_start=warm, **options)
    except cp.error.SolverError as err:
        return None, {"success": False, "status": f"solver error: {err}"[:200], "iterations": -1}
    st = cvx.problem.solver_stats
    ok = cvx.problem.status in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE)
    info = {"success": ok, "status": cvx.problem.status,
            "iterations": int(st.num_iters) if st and st.num_iters is not None else -1,
            "solver_s": float(st.solve_time) if st and st.solve_time is not None else float("nan")}
    if not ok:
        return None, info
    return Plan(np.asarray(cvx.U.value), np.asarray(cvx.X.value[1:])), info
