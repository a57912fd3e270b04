"""Native: the building's own controls as shipped (its thermostat schedule and unit controls).

The baseline a real building has today.  It decides nothing: it hands every step to the plant's own
controls (``act`` returns None), so it runs only on a plant that has them (``plant=energyplus``);
what the equipment then did is recorded as the applied action, like any controller's.
"""

from __future__ import annotations

from dataclasses import dataclass

from lbcx.building.physics import Building
from lbcx.controllers.base import ControllerBase
from lbcx.inputs.scenario import Observation, Scenario


@dataclass
class Native(ControllerBase):
    """Leave the building to its own controls."""

    delegates = True
    uses_lookahead = False
    model_free = True
    order, colour = -1, "black"  # the baseline of a real building: first in the legends

    building: Building
    name: str = "native"

    def reset(self, scenario: Scenario) -> None:
        pass

    def act(self, obs: Observation) -> None:
        return None
