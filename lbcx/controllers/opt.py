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
from typing import Any, ClassVar

import numpy as np
from tqdm.auto import tqdm

from lbcx.building.physics import Building
from lbcx.controllers.base import ControllerBase
from lbcx.inputs.scenario import Observation, Scenario
from lbcx.solvers.nlp import DayProblem, build_day_problem, initial_guess, rollout_states


@dataclass
class OPT(ControllerBase):
    """Open-loop optimal control with CasADi + IPOPT, one solve per day."""

    #: The clairvoyant baseline: built on the simulated plant (``lbcx.plants.rom``), not the controllers' model.
    oracle: ClassVar[bool] = True
    uses_lookahead = False
    model_free = True
    order, colour = 0, "C0"

    building: Building
    ipopt: dict[str, Any] = field(default_factory=dict)
    starts: tuple[str, ...] = ("min_power",)
    progress: bool = True
    name: str = "opt"
    stats: list[dict[str, Any]] = field(default_factory=list, init=False)
    _plan: np.ndarray | None = field(default=None, init=False, repr=False)

    def problem(self, scenario: Scenario) -> DayProblem:
        return build_day_problem(self.building, scenario.n_steps, scenario.limit is not None,
                                 scenario.weights, tuple(sorted(self.ipopt.items())))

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
