"""Gymnasium environments of the building, for RLC and any other RL library.

``gymnasium.make("lbcx/SmallOffice-v0", program="tou", lookahead=3, split="train")``
"""

from __future__ import annotations

import gymnasium

from lbcx.envs.building import SmallOfficeEnv

ENV_ID = "lbcx/SmallOffice-v0"

if ENV_ID not in gymnasium.registry:
    gymnasium.register(id=ENV_ID, entry_point="lbcx.envs.building:SmallOfficeEnv")

__all__ = ["ENV_ID", "SmallOfficeEnv"]
