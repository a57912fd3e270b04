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
expressions.  Each step only computes the parameter values and calls the
solver; with Clarabel (the default) the compiled parameter-to-data map is
applied by hand and the solver's data overwritten in place
(:class:`ClarabelDirect`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from lbcx.building.physics import Weights
from lbcx.controllers.receding import RecedingHorizon
from lbcx.inputs.scenario import Scenario
from lbcx.solvers.convex import ConvexProblem, build_convex_problem, solve_convex
from lbcx.solvers.horizon import Plan, Window


@dataclass
class MPCC(RecedingHorizon):
    """Convex MPC with cvxpy (Clarabel by default; OSQP cannot take the fan's cube, SCS/ECOS can)."""

    order, colour = 5, "C5"

    solver: str = "CLARABEL"
    solver_options: dict[str, Any] = field(default_factory=dict)
    name: str = "mpcc"

    #: The terminal-cost form of the planned problem (MPC-CL sets one).
    terminal_form = None
    #: Per day of the batch, its Clarabel solvers (:class:`ClarabelDirect`); emptied by ``reset``.
    _memory: dict[int, dict[Any, Any]] = field(default_factory=dict, init=False, repr=False)

    @property
    def shrinks(self) -> bool:
        """Plan the day's last windows over ``K/2, K/4, ...`` stages (:meth:`sizes`): Clarabel's time is
        about linear in the stages; not with a terminal cost."""
        return self.terminal_form is None

    def prepare(self, K: int, has_limit: bool, weights: Weights) -> None:
        for k in self.sizes(K):
            build_convex_problem(self.building, k, has_limit, weights, self.terminal_form).problem.get_problem_data(
                self.solver)

    def convex_problem(self, win: Window) -> ConvexProblem:
        return build_convex_problem(self.building, win.K, win.limit is not None, self._weights, self.terminal_form)

    def reset(self, scenario: Scenario) -> None:
        super().reset(scenario)
        self._memory = {}

    def __getstate__(self) -> dict[str, Any]:
        # Clarabel solvers do not pickle (workers get copies of the controller); they are rebuilt per day.
        return {**self.__dict__, "_memory": {}}

    def day_memory(self, win: Window) -> dict[Any, Any]:
        """Where day ``win.day``'s solvers live: a day's plans never depend on the other days of the batch."""
        return self._memory.setdefault(win.day, {})

    def solve(self, win: Window, warm: Plan | None) -> tuple[Plan | None, dict[str, Any]]:
        planned = None if warm is None else warm.u.shape[0]  # the stages the last step planned over
        win, warm = self.trimmed(win, warm)
        cvx = self.convex_problem(win)
        # cvxpy warm-starts a problem from its own last solution: only when the last step solved this size.
        return solve_convex(cvx, cvx.values(win, self.building), self.solver, self.solver_options,
                            planned == win.K, memory=self.day_memory(win))


