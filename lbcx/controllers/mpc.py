"""MPC: receding-horizon control on the exact nonconvex model (paper section 3.2, eq. 7).

At every step, solve the K-step problem with the bilinear plant and the exact
cost (CasADi + IPOPT), apply the first action, re-plan at the next step.  No
terminal cost.  The K-step problem is OPT's parametric multiple-shooting NLP
(:func:`lbcx.controllers.opt.build_day_problem` with ``n_steps = K``): built
once per K and reused for every step and day; every solve is warm-started
from the previous plan shifted by one step, primal and dual.

Like every causal controller it plans on what the observation shows: for RTP
the day-ahead price, not the price it is charged.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from lbcx.controllers.opt import DEFAULT_IPOPT, DayProblem, build_day_problem, rollout_states
from lbcx.controllers.receding import Plan, RecedingHorizon, Window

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


@dataclass
class MPC(RecedingHorizon):
    """Nonconvex MPC with CasADi + IPOPT, warm-started.

    One solve per day and step.  Stacking all days' horizons of a step into one
    NLP (to pay IPOPT's fixed cost per call once) was tried and was 2-3x
    slower: the blocks share one step length and barrier, so every block waits
    for the slowest (mean iterations 28 instead of 8.6, TOU K=48, measured).
    """

    ipopt: dict[str, Any] = field(default_factory=dict)
    warm_start: bool = True
    #: Aux-variable form of the comfort and PC terms (see build_day_problem); off: measured slower here.
    smooth: bool = False
    name: str = "mpc"

    def _opts(self, warm: bool) -> tuple[tuple[str, Any], ...]:
        return tuple(sorted({**MPC_IPOPT, **(WARM_IPOPT if warm else {}), **self.ipopt}.items()))

    def problem(self, K: int, has_limit: bool, nu: float, warm: bool) -> DayProblem:
        return build_day_problem(self.building, K, has_limit, nu, self._opts(warm), smooth=self.smooth)

    def solve(self, win: Window, warm: Plan | None) -> tuple[Plan | None, dict[str, Any]]:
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
