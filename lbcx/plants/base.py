"""What the closed loop calls of the building it runs.

A plant runs a :class:`~lbcx.inputs.scenario.Scenario`'s days: :meth:`Plant.reset` starts them,
then at every step ``t`` the loop reads its sensors (:meth:`Plant.read`), asks the controller for an
action and hands it over (:meth:`Plant.apply`), which advances the building one step and reports what the
equipment applied and the electric power it metered.  The loop charges the DR program's cost on that
report (:func:`lbcx.building.physics.charged`), so every plant is scored by the same formula.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol

import numpy as np

if TYPE_CHECKING:
    from lbcx.inputs.scenario import Scenario


@dataclass(frozen=True)
class Reading:
    """What the controllers may know of the building at a step, batched over days."""

    #: ``[B, Z]`` zone temperatures as the sensors read them.
    T: np.ndarray
    #: ``[B, Z]`` the ROM state those readings stand for (what model-based controllers start from).
    x: np.ndarray


@dataclass(frozen=True)
class Applied:
    """What one step did, batched over days."""

    #: ``[B, A]`` the action the equipment applied (the requested one clipped to the plant's box).
    u: np.ndarray
    #: ``[B, Z]`` the true zone temperatures at the start of the step (comfort is charged on them).
    T: np.ndarray
    #: ``[B]`` metered electric power of the step, kW: cooling, fans, and their sum.
    p_chiller: np.ndarray
    p_fan: np.ndarray
    p_total: np.ndarray


class Plant(Protocol):
    """The building a closed loop runs (see the module docstring)."""

    name: str
    #: Lower and upper bounds of the action the plant accepts, ``[A]`` each.
    lb: np.ndarray
    ub: np.ndarray
    #: Hours per step (the cost of energy is ``price * p_total * dt_h``).
    dt_h: float
    #: ``[A]`` the action taken as the one before the first step (the controllers' ``u_prev`` at step 0).
    u_rest: np.ndarray
    #: True: one building living through the days one after another (the loop runs them in turn, each
    #: ``reset`` continuing from where the last left it); False (the ROM): the days side by side, each
    #: from the scenario's ``T0``.
    continuous: bool

    def reset(self, scenario: Scenario) -> None:
        """Start the scenario's days at their first step."""

    def read(self, t: int) -> Reading:
        """The sensors' reading at step ``t`` of the scenario."""

    def apply(self, t: int, u: np.ndarray | None) -> Applied:
        """Apply ``u`` ``[B, A]`` during step ``t`` and advance to step ``t + 1``; None: the building's own
        controls decide (a plant without controls of its own refuses it)."""

    def temps(self) -> np.ndarray:
        """``[B, Z]`` the true zone temperatures now (after the last step applied)."""
