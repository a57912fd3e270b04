"""The nonconvex problems on CasADi: OPT's day NLP and MPC's K-stage NLP, and how they are solved.

Both are built once per (building, size, program kind) as parametric CasADi
problems -- every stage the same :func:`lbcx.building.physics.step` and
:func:`~lbcx.building.physics.stage_cost` the simulator uses -- and reused
across days and steps.  The day problem is multiple shooting on IPOPT; the
stage problem orders its variables stage by stage for FATROP (a Riccati
recursion over the stages), with IPOPT for first and failed solves.  Their
functions can be compiled to C (:mod:`lbcx.solvers.compiled`).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from functools import lru_cache
from typing import Any

import casadi as ca
import numpy as np

from lbcx.building import physics as phy
from lbcx.building.backends import Ops, get_ops
from lbcx.building.physics import N_ACTIONS, N_ZONES, Building
from lbcx.solvers.compiled import compile_functions
from lbcx.solvers.horizon import Plan, Window

DEFAULT_IPOPT: dict[str, Any] = {
    "tol": 1e-8,
    "acceptable_tol": 1e-6,
    "max_iter": 3000,
    "print_level": 0,
    "sb": "yes",
    # Monotone barrier: fewer iterations than "adaptive" on PC days and equal or lower local optima.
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
    limit are gone, so IPOPT needs far fewer iterations on PC days.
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


def stage_functions(building: Building, has_limit: bool, weights: phy.Weights, smooth: bool) -> StageFunctions:
    """The stage's functions; ``smooth``: comfort and PC terms by aux points, else ``max(., 0)^2``."""
    xs, us, ws = ca.SX.sym("x", N_ZONES), ca.SX.sym("u", N_ACTIONS), ca.SX.sym("w", 6)
    pr, lo, hi, lim = (ca.SX.sym(n) for n in ("price", "lo", "hi", "limit"))
    ops, aux = projection_ops() if smooth else (get_ops("casadi"), [])
    cost = phy.stage_cost(building, xs, us, ws, phy.Stage(pr, lo, hi, weights, lim if has_limit else None), ops)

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
def build_day_problem(building: Building, n_steps: int, has_limit: bool, weights: phy.Weights,
                      ipopt: tuple[tuple[str, Any], ...] = (), smooth: bool = True) -> DayProblem:
    """Build (once, cached) the multiple-shooting NLP of a day of ``n_steps``.

    ``smooth``: write the comfort and PC terms with aux variables
    (:func:`projection_ops`) rather than ``max(., 0)^2``.  Same optimum; fewer
    iterations for OPT's cold day solves, more for MPC's warm-started short ones.
    """
    f = stage_functions(building, has_limit, weights, smooth)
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


#: IPOPT for many small warm-started solves: looser tolerances than OPT's day problem
#: (the plan is re-solved five minutes later), monotone barrier from a small mu.
MPC_IPOPT: dict[str, Any] = {
    **DEFAULT_IPOPT,
    "tol": 1e-6,
    "acceptable_tol": 1e-4,
    "max_iter": 200,
    "mu_strategy": "monotone",
}


#: Added when a previous plan exists (all steps but the first of a day).  The shifted plan is
#: nearly optimal, so start the barrier small and push the iterate and multipliers off the bounds
#: as little as possible: far fewer iterations per solve, same costs.
#: MUMPS' scaling and permutation passes cost more than they save on these small, well-scaled systems.
WARM_IPOPT: dict[str, Any] = {
    "warm_start_init_point": "yes",
    "mu_init": 1e-6,
    "warm_start_bound_push": 1e-9,
    "warm_start_mult_bound_push": 1e-9,
    "warm_start_slack_bound_push": 1e-9,
    "mumps_permuting_scaling": 0,
    "mumps_scaling": 0,
}


#: FATROP solves from the shifted previous plan (the first solve of a day, with no plan to shift,
#: is IPOPT's): start the barrier small and keep the iterate close to the nearly optimal guess,
#: which takes fewer iterations than a larger mu_init and avoids its long solves on PC.
FATROP_OPTS: dict[str, Any] = {"tol": 1e-6, "print_level": 0, "mu_init": 1e-6, "bound_push": 1e-8}


#: Added for PC (a power limit in the problem): no second-order corrections.  On the windows that
#: see the limit ahead, FATROP's corrections cycle: a corrected step raises the objective, the
#: filter accepts it, the next steps walk back, for hundreds of iterations.  Not for TOU and RTP,
#: where the corrections save iterations.
FATROP_PC_OPTS: dict[str, Any] = {"max_soc": 0}


@dataclass(frozen=True)
class StageProblem(StageNLP):
    """The K-step NLP in the stage order a structure-exploiting solver reads.

    Decision vector ``z = [x_0, u_0, y_0, x_1, ..., u_{K-1}, y_{K-1}, x_K]``:
    states, actions and (smooth form only) the stage's ``n_aux`` aux points;
    constraints ``[x_0 - x0, x_1 - f(x_0, u_0), ..., x_K - f(x_{K-1}, u_{K-1})]``,
    all equalities; parameters and aux points as every NLP here (:class:`lbcx.solvers.nlp.StageNLP`).
    """

    nlp: dict[str, ca.SX]
    opts: dict[str, Any]
    #: The NLP's functions and derivatives (objective, constraints, gradient, Jacobian, Hessian of
    #: the Lagrangian), built once and shared by every day's solver; compiled C by default.
    functions: dict[str, ca.Function]
    #: ``n_valid -> (lbu, ubu, lbx, ubx)`` of the kinked form (no aux points), read-only (:meth:`window_bounds`).
    _bounds_memo: dict[int, tuple[np.ndarray, ...]] = field(default_factory=dict, compare=False, repr=False)

    def new_solver(self) -> ca.Function:
        """A FATROP solver with its own memory, on the shared :attr:`functions`.

        FATROP carries state from one call to the next (the same problem takes
        a different number of iterations depending on the call before it), so a
        solver shared across days would make a day's plan depend on the other
        days in the batch and on their order.  MPC gives each day its own.
        CasADi's function cache (``cache``) hands it the derivatives already
        built, so a new solver costs milliseconds.
        """
        return ca.nlpsol(f"mpc_{self.n_steps}", "fatrop", self.nlp, {**self.opts, "cache": self.functions})

    def pack(self, x0: np.ndarray, u: np.ndarray, y: np.ndarray, x_next: np.ndarray) -> np.ndarray:
        """``z`` from ``x_0 [5]``, actions ``[K, 6]``, aux points ``[K, n_aux]`` and ``x_1..x_K [K, 5]``."""
        return np.concatenate([x0, np.hstack([u, y, x_next]).ravel()])

    def unpack(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Actions ``[K, 6]``, aux points ``[K, n_aux]`` and states ``x_1..x_K`` ``[K, 5]`` from ``z``."""
        a = N_ACTIONS + self.n_aux
        body = np.asarray(z).ravel()[N_ZONES:].reshape(self.n_steps, a + N_ZONES)
        return body[:, :N_ACTIONS], body[:, N_ACTIONS:a], body[:, a:]

    def window_bounds(self, win: Window, building: Building,
                      box: tuple[np.ndarray, np.ndarray]) -> tuple[np.ndarray, ...]:
        """``(lbu, ubu, lbx, ubx)`` of ``win``: its action box and :meth:`bounds`.

        Without aux points they depend on the stages left in the day alone (the
        problem is its building's), so they are built once per ``n_valid``, not
        at every step, and handed out read-only.
        """
        if self.n_aux:
            lbu, ubu = win.action_bounds(building)
            return (lbu, ubu, *self.bounds(lbu, ubu, box))
        if win.n_valid not in self._bounds_memo:
            lbu, ubu = win.action_bounds(building)
            arrays = (lbu, ubu, *self.bounds(lbu, ubu, box))
            for a in arrays:
                a.flags.writeable = False
            self._bounds_memo[win.n_valid] = arrays
        return self._bounds_memo[win.n_valid]

    def bounds(self, lbu: np.ndarray, ubu: np.ndarray,
               box: tuple[np.ndarray, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
        """The action box ``[K, 6]`` and aux intervals on every stage; states free (``x_0`` by its equality)."""
        free = np.full((self.n_steps, N_ZONES), np.inf)
        return (np.concatenate([-free[0], np.hstack([lbu, box[0], -free]).ravel()]),
                np.concatenate([free[0], np.hstack([ubu, box[1], free]).ravel()]))


@lru_cache(maxsize=32)
def build_stage_problem(building: Building, K: int, has_limit: bool, weights: phy.Weights, smooth: bool = False,
                        fatrop: tuple[tuple[str, Any], ...] = (), compile: bool = False) -> StageProblem:
    """Build (once per K and options, cached) the stage-ordered K-step NLP with FATROP.

    ``structure_detection: auto`` reads the stages off the sparsity of the
    constraint Jacobian; every constraint is an equality.  ``smooth``: the aux
    points of :func:`projection_ops` ride with each stage's actions.
    ``compile``: the NLP's functions as C (:func:`lbcx.solvers.compiled.compile_functions`).
    """
    f = stage_functions(building, has_limit, weights, smooth)
    X = [ca.SX.sym(f"x{k}", N_ZONES) for k in range(K + 1)]
    U = [ca.SX.sym(f"u{k}", N_ACTIONS) for k in range(K)]
    Y = [ca.SX.sym(f"y{k}", f.n_aux) for k in range(K)]
    x0, W = ca.SX.sym("x0", N_ZONES), ca.SX.sym("W", 6, K)
    P, LO, HI, LIM = (ca.SX.sym(name, 1, K) for name in ("P", "LO", "HI", "LIM"))
    z, g, J = [X[0]], [X[0] - x0], 0
    for k in range(K):
        z += [U[k], Y[k], X[k + 1]]
        g.append(X[k + 1] - f.step(X[k], U[k], W[:, k]))
        J += f.cost(X[k], U[k], W[:, k], P[k], LO[k], HI[k], LIM[k] if has_limit else 0.0, Y[k])
    p = [x0, ca.vec(W), ca.vec(P), ca.vec(LO), ca.vec(HI)] + ([ca.vec(LIM)] if has_limit else [])
    gg = ca.vertcat(*g)
    opts = {"structure_detection": "auto", "equality": [True] * gg.shape[0], "print_time": False,
            "record_time": True, "fatrop": {**FATROP_OPTS, **(FATROP_PC_OPTS if has_limit else {}), **dict(fatrop)}}
    nlp = {"x": ca.vertcat(*z), "p": ca.vertcat(*p), "f": J, "g": gg}
    # A first solver generates the derivatives; its function cache is what every day's solver reuses.
    functions = ca.nlpsol(f"mpc_{K}", "fatrop", nlp, opts).cache()
    if compile:
        functions = compile_functions(functions, f"mpc-K{K}{'-pc' if has_limit else ''}{'-smooth' if smooth else ''}")
    return StageProblem(nlp=nlp, opts=opts, functions=functions, n_steps=K, has_limit=has_limit, n_aux=f.n_aux,
                        aux_bounds=f.aux_bounds.map(K), aux_values=f.aux_values.map(K))


def solve_stage(prob: StageProblem, solver: ca.Function, win: Window, building: Building,
                warm: Plan) -> tuple[Plan | None, dict[str, Any]]:
    """One FATROP solve of ``win`` (``solver``: one of ``prob.new_solver()``) from the shifted plan ``warm``."""
    data = (win.price, win.lo, win.hi, win.limit)
    box = prob.aux_box(*data)
    lbu, ubu, lbx, ubx = prob.window_bounds(win, building, box)
    u0, x0 = np.clip(warm.u, lbu, ubu), warm.x
    z0 = prob.pack(win.x0, u0, prob.aux_guess(win.x0, u0, x0, win.w, box), x0)
    sol = solver(x0=z0, p=prob.params(win.x0, win.w, *data), lbx=lbx, ubx=ubx, lbg=0.0, ubg=0.0)
    st = solver.stats()
    info = {"success": bool(st["success"]), "status": str(st["return_status"]),
            "iterations": int(st["iter_count"]), "objective": float(sol["f"]),
            "solver_s": float(st.get("t_wall_total", float("nan")))}
    if not st["success"]:
        return None, info
    u, _, x = prob.unpack(sol["x"].full())
    return Plan(np.clip(u, lbu, ubu), x), info
