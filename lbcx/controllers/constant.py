"""Constant: the same action at every step (min-power idling, full cooling, or any box point).

Useful as a reference (what does doing nothing cost?) and for sanity checks
of the building and the data.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from lbcx.building.physics import N_ACTIONS, Building
from lbcx.controllers.base import ControllerBase
from lbcx.inputs.scenario import Observation, Scenario


@dataclass
class Constant(ControllerBase):
    """Apply ``action`` (``min_power``, ``max_cooling`` or six numbers) at every step."""

    uses_lookahead = False
    model_free = True
    order, colour = 3, "C3"

    building: Building
    action: str | Sequence[float] = "min_power"
    name: str = "constant"

    def __post_init__(self) -> None:
        b = self.building
        named = {"min_power": b.u_min_power, "max_cooling": np.r_[b.ub[:-1], b.lb[-1]]}
        if isinstance(self.action, str):
            if self.action not in named:
                raise ValueError(f"controller.action={self.action!r}: expected {sorted(named)} or 6 numbers")
            self.u = named[self.action]
        else:
            self.u = np.asarray(self.action, dtype=float)
            if self.u.shape != (N_ACTIONS,):
                raise ValueError(f"controller.action: expected {N_ACTIONS} numbers, got {self.u.shape}")

    def reset(self, scenario: Scenario) -> None:
        pass

    def act(self, obs: Observation) -> np.ndarray:
        return np.tile(self.u, (obs.T.shape[0], 1))
