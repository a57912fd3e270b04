"""MPC: receding-horizon control on the exact nonconvex model (paper section 3.2, eq. 7).

At every step, solve the K-step problem with the bilinear plant and the exact
cost (CasADi), apply the first action, re-plan at the next step.  No terminal
cost.  Two solvers, one NLP (the stage functions of
:func:`lbcx.controllers.opt.stage_functions`), built once per K and reused
for every step and day (FATROP: a solver per day, below); the day's last
windows are planned over K/2, K/4, ... stages, each size built once too
(:meth:`lbcx.controllers.receding.RecedingHorizon.sizes`); warm-started from
the previous plan shifted by one step (``warm_start: false``: FATROP starts
every solve from minimum power, IPOPT cold):

* ``fatrop`` (default): FATROP, an interior-point method that exploits the
  optimal-control structure (a Riccati recursion over the stages instead of
  a sparse factorisation of the whole KKT matrix).  The variables are in
  stage order ``x_0, u_0, x_1, ..., x_K`` (:func:`build_stage_problem`);
  warm starts are primal only.  The first solve of a day (nothing to start
  from) is IPOPT's, and so is the retry of a failed FATROP solve.  FATROP
  keeps state between calls, so every day gets its own solver: a day's plan
  never depends on the other days of the batch, their order or the workers.
  The days' solvers share one set of NLP functions and derivatives, compiled
  to C by default (``compile``, :mod:`lbcx.compiled`).
* ``ipopt``: OPT's multiple-shooting NLP
  (:func:`lbcx.controllers.opt.build_day_problem` with ``n_steps = K``),
  warm-started primal and dual.

Like every causal controller it plans on what the observation shows: for RTP
the day-ahead price, not the price it is charged.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any

import casadi as ca
import numpy as np

from lbcx.building.physics import N_ACTIONS, N_ZONES, Building
from lbcx.compiled import compile_functions
from lbcx.controllers.opt import (
    DEFAULT_IPOPT,
    DayProblem,
    StageNLP,
    build_day_problem,
    rollout_states,
    stage_functions,
)
from lbcx.controllers.receding import Plan, RecedingHorizon, Window
from lbcx.scenario import Scenario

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
#: as little as possible: 2-3 iterations per solve instead of 8 (measured, K=48, same costs).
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
#: is IPOPT's): start the barrier small and keep the iterate close to the nearly optimal guess.
#: TOU K=12, 2 days: 4.9 iterations per solve (mu_init 1e-2: 6.7); PC K=48: 9.5 (mu_init 1e-2:
#: 26.6, with solves up to 328 iterations).
FATROP_OPTS: dict[str, Any] = {"tol": 1e-6, "print_level": 0, "mu_init": 1e-6, "bound_push": 1e-8}
#: Added for PC (a power limit in the problem).  On the windows that see the limit ahead, FATROP's
#: second-order corrections cycled: a corrected step raised the objective by 5-20%, the filter took
#: it, the next steps walked back, for up to 606 iterations (a 0.42 s solve).  Without them the
#: worst of those windows took 90.  PC K=48, 6 test days: 2.47 -> 2.07 s per day (K=24, 3 days:
#: 1.00 -> 0.93; K=12: 0.61 -> 0.56), daily costs equal or lower by up to 0.15.  Not for TOU and
#: RTP: there they saved iterations (TOU K=12, 3 days: 5.2 against 5.4 per solve, 6% less time).
FATROP_PC_OPTS: dict[str, Any] = {"max_soc": 0}


@dataclass(frozen=True)
class StageProblem(StageNLP):
    """The K-step NLP in the stage order a structure-exploiting solver reads.

    Decision vector ``z = [x_0, u_0, y_0, x_1, ..., u_{K-1}, y_{K-1}, x_K]``:
    states, actions and (smooth form only) the stage's ``n_aux`` aux points;
    constraints ``[x_0 - x0, x_1 - f(x_0, u_0), ..., x_K - f(x_{K-1}, u_{K-1})]``,
    all equalities; parameters and aux points as every NLP here (:class:`lbcx.controllers.opt.StageNLP`).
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

        FATROP carries state from one call to the next (measured: the same
        problem took 2 or 5 iterations depending on the call before it), so a
        solver shared across days would make a day's plan depend on the other
        days in the batch and on their order.  MPC gives each day its own.
        CasADi's function cache (``cache``) hands it the derivatives already
        built, so a new solver costs milliseconds (K=48: 0.04 s instead of 0.11).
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
def build_stage_problem(building: Building, K: int, has_limit: bool, nu: float, smooth: bool = False,
                        fatrop: tuple[tuple[str, Any], ...] = (), compile: bool = False) -> StageProblem:
    """Build (once per K and options, cached) the stage-ordered K-step NLP with FATROP.

    ``structure_detection: auto`` reads the stages off the sparsity of the
    constraint Jacobian; every constraint is an equality.  ``smooth``: the aux
    points of :func:`lbcx.controllers.opt.projection_ops` ride with each stage's actions.
    ``compile``: the NLP's functions as C (:func:`lbcx.compiled.compile_functions`).
    """
    f = stage_functions(building, has_limit, nu, smooth)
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


@dataclass
class MPC(RecedingHorizon):
    """Nonconvex MPC with CasADi (FATROP or IPOPT), warm-started.

    One solve per day and step.  Stacking all days' horizons of a step into one
    NLP (to pay IPOPT's fixed cost per call once) was tried and was 2-3x
    slower: the blocks share one step length and barrier, so every block waits
    for the slowest (mean iterations 28 instead of 8.6, TOU K=48, measured).
    """

    solver: str = "fatrop"
    ipopt: dict[str, Any] = field(default_factory=dict)
    fatrop: dict[str, Any] = field(default_factory=dict)
    warm_start: bool = True
    #: FATROP's NLP functions as compiled C, cached on disk (:mod:`lbcx.compiled`): same plans, 14-16% faster.
    compile: bool = True
    #: Aux-variable form of the comfort and PC terms (see build_day_problem); off: measured slower here.
    smooth: bool = False
    name: str = "mpc"

    def __post_init__(self) -> None:
        if self.solver not in ("fatrop", "ipopt"):
            raise ValueError(f"controller.solver={self.solver!r}: expected fatrop or ipopt")

    def _opts(self, warm: bool) -> tuple[tuple[str, Any], ...]:
        return tuple(sorted({**MPC_IPOPT, **(WARM_IPOPT if warm else {}), **self.ipopt}.items()))

    @property
    def shrinks(self) -> bool:
        """Plan the day's last windows over ``K/2, K/4, ...`` stages (:meth:`sizes`): a solve's time
        is about linear in the stages, FATROP's and IPOPT's alike."""
        return True

    def prepare(self, K: int, has_limit: bool, nu: float) -> None:
        for k in self.sizes(K):
            # IPOPT's: cold (with FATROP: the first solve of a day, and the retries) and warm (IPOPT alone).
            for warm in (False, True) if self.solver == "ipopt" else (False,):
                self.problem(k, has_limit, nu, warm)
            if self.solver == "fatrop":  # the graph, its derivatives (compiled); each day's solver at first use
                self.stage_problem(k, has_limit, nu)

    def stage_problem(self, K: int, has_limit: bool, nu: float) -> StageProblem:
        return build_stage_problem(self.building, K, has_limit, nu, self.smooth, tuple(sorted(self.fatrop.items())),
                                   self.compile)

    def problem(self, K: int, has_limit: bool, nu: float, warm: bool) -> DayProblem:
        return build_day_problem(self.building, K, has_limit, nu, self._opts(warm), smooth=self.smooth)

    def reset(self, scenario: Scenario) -> None:
        super().reset(scenario)
        self._day_solvers: dict[tuple[int, int, bool], ca.Function] = {}  # FATROP, one per day (and K)

    def solve(self, win: Window, warm: Plan | None) -> tuple[Plan | None, dict[str, Any]]:
        win, warm = self.trimmed(win, warm)
        if self.solver == "fatrop" and warm is not None:
            prob = self.stage_problem(win.K, win.limit is not None, self._nu)
            key = (win.day, win.K, win.limit is not None)
            if key not in self._day_solvers:
                self._day_solvers[key] = prob.new_solver()
            if self.warm_start:
                start = warm
            else:
                idle = self.idle_plan(win.K).u
                start = Plan(idle, rollout_states(self.building, win.x0, idle, win.w))
            plan, info = solve_stage(prob, self._day_solvers[key], win, self.building, start)
            if plan is None:
                # IPOPT, cold from the shifted plan's actions, before the caller's fallback.
                plan, cold = self._solve(win, None, guess=warm.u)
                info = {**cold, "retried": True, "iterations": info["iterations"] + cold["iterations"]}
            return plan, info
        # IPOPT, and FATROP's first solve of a day (no plan to start from): cold from minimum power.
        # A fallback plan (after a failed solve) has actions but no multipliers: start cold from its actions.
        use_warm = self.warm_start and warm is not None and "lam_u" in warm.extra
        plan, info = self._solve(win, warm if use_warm else None, guess=None if warm is None else warm.u)
        if plan is None and use_warm:
            # The aggressive warm start (tiny barrier) occasionally stalls; a cold solve from the
            # shifted plan's actions is the cheap second try before the caller's fallback.
            plan, cold = self._solve(win, None, guess=warm.u)
            info = {**cold, "retried": True, "iterations": info["iterations"] + cold["iterations"]}
        return plan, info

    def _solve(self, win: Window, warm: Plan | None,
               guess: np.ndarray | None = None) -> tuple[Plan | None, dict[str, Any]]:
        """One IPOPT solve: warm (primal and dual from ``warm``) or cold from actions ``guess``."""
        b = self.building
        prob = self.problem(win.K, win.limit is not None, self._nu, warm is not None)
        lbu, ubu = win.action_bounds(b)
        data = (win.price, win.lo, win.hi, win.limit)
        box = prob.aux_box(*data)
        lbx, ubx = prob.bounds(b, box)
        lbx[: lbu.size], ubx[: ubu.size] = lbu.ravel(), ubu.ravel()
        kw: dict[str, Any] = {}
        if warm is not None:
            ex = warm.extra
            kw = {"lam_x0": prob.pack(ex["lam_u"], ex["lam_x"], ex["lam_y"]), "lam_g0": ex["lam_g"].ravel()}
            u0, x0 = np.clip(warm.u, lbu, ubu), warm.x
        else:
            u0 = np.clip(guess, lbu, ubu) if guess is not None else np.tile(b.u_min_power, (win.K, 1))
            x0 = rollout_states(b, win.x0, u0, win.w)
        z0 = prob.pack(u0, x0, prob.aux_guess(win.x0, u0, x0, win.w, box))
        sol = prob.solver(x0=z0, p=prob.params(win.x0, win.w, *data), lbx=lbx, ubx=ubx, lbg=0.0, ubg=0.0, **kw)
        st = prob.solver.stats()
        info = {"success": bool(st["success"]), "status": st["return_status"], "iterations": int(st["iter_count"]),
                "objective": float(sol["f"]), "solver_s": float(st.get("t_wall_total", float("nan")))}
        if not st["success"]:
            return None, info
        u, x, _ = prob.unpack(sol["x"].full())
        lam_u, lam_x, lam_y = prob.unpack(sol["lam_x"].full())
        extra = {"lam_u": lam_u, "lam_x": lam_x, "lam_y": lam_y, "lam_g": sol["lam_g"].full().reshape(win.K, -1)}
        return Plan(np.clip(u, lbu, ubu), x, extra), info
