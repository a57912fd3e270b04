"""MPC: receding-horizon control on the exact nonconvex model (paper section 3.2, eq. 7).

At every step, solve the K-step problem with the bilinear plant and the exact
cost (CasADi), apply the first action, re-plan at the next step.  No terminal
cost.  Two solvers, one NLP (the stage functions of
:func:`lbcx.solvers.nlp.stage_functions`), built once per K and reused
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
  to C by default (``compile``, :mod:`lbcx.solvers.compiled`).
* ``ipopt``: OPT's multiple-shooting NLP
  (:func:`lbcx.solvers.nlp.build_day_problem` with ``n_steps = K``),
  warm-started primal and dual.

Like every causal controller it plans on what the observation shows: for RTP
the day-ahead price, not the price it is charged.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import casadi as ca
import numpy as np

from lbcx.building.physics import Building, Weights
from lbcx.controllers.receding import RecedingHorizon
from lbcx.inputs.scenario import Scenario
from lbcx.solvers.horizon import Plan, Window
from lbcx.solvers.nlp import (
    MPC_IPOPT,
    WARM_IPOPT,
    DayProblem,
    StageProblem,
    build_day_problem,
    build_stage_problem,
    rollout_states,
    solve_stage,
)


@dataclass
class MPC(RecedingHorizon):
    """Nonconvex MPC with CasADi (FATROP or IPOPT), warm-started.

    One solve per day and step, not one NLP stacking all days' horizons of a
    step: the stacked blocks would share one step length and barrier, so every
    block would wait for the slowest.
    """

    order, colour = 4, "C4"

    solver: str = "fatrop"
    ipopt: dict[str, Any] = field(default_factory=dict)
    fatrop: dict[str, Any] = field(default_factory=dict)
    warm_start: bool = True
    #: FATROP's NLP functions as compiled C, cached on disk (:mod:`lbcx.solvers.compiled`): same plans, less time.
    compile: bool = True
    #: Aux-variable form of the comfort and PC terms (see build_day_problem); off by default: FATROP
    #: solves the kinked form faster (docs/decisions.md).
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

    def with_model(self, building: Building) -> MPC:
        """The same MPC on another model, its NLP functions on CasADi's virtual machine: a re-identified
        model (``model=adaptive``, every night) would otherwise cost a C compile per horizon size, tens
        of seconds each, to save about a seventh of the solve time (docs/decisions.md)."""
        return replace(self, building=building, compile=False)

    def prepare(self, K: int, has_limit: bool, weights: Weights) -> None:
        for k in self.sizes(K):
            # IPOPT's: cold (with FATROP: the first solve of a day, and the retries) and warm (IPOPT alone).
            for warm in (False, True) if self.solver == "ipopt" else (False,):
                self.problem(k, has_limit, weights, warm)
            if self.solver == "fatrop":  # the graph, its derivatives (compiled); each day's solver at first use
                self.stage_problem(k, has_limit, weights)

    def stage_problem(self, K: int, has_limit: bool, weights: Weights) -> StageProblem:
        return build_stage_problem(self.building, K, has_limit, weights, self.smooth,
                                   tuple(sorted(self.fatrop.items())), self.compile)

    def problem(self, K: int, has_limit: bool, weights: Weights, warm: bool) -> DayProblem:
        return build_day_problem(self.building, K, has_limit, weights, self._opts(warm), smooth=self.smooth)

    def reset(self, scenario: Scenario) -> None:
        super().reset(scenario)
        self._day_solvers: dict[tuple[int, int, bool], ca.Function] = {}  # FATROP, one per day (and K)

    def solve(self, win: Window, warm: Plan | None) -> tuple[Plan | None, dict[str, Any]]:
        win, warm = self.trimmed(win, warm)
        if self.solver == "fatrop" and warm is not None:
            prob = self.stage_problem(win.K, win.limit is not None, self._weights)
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
        prob = self.problem(win.K, win.limit is not None, self._weights, warm is not None)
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
