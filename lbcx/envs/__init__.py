"""Gymnasium environments of the building, for RLC and any other RL library.

``gymnasium.make("lbcx/SmallOffice-v0", program="tou", lookahead=3, split="train")``, or a batch of
days stepped as one array: ``gymnasium.make_vec("lbcx/SmallOffice-v0", num_envs=64,
vectorization_mode="vector_entry_point", ...)``.
"""

from __future__ import annotations

import gymnasium

from lbcx.envs.building import DayBatch, SmallOfficeEnv, SmallOfficeVecEnv

ENV_ID = "lbcx/SmallOffice-v0"

if ENV_ID not in gymnasium.registry:
    gymnasium.register(id=ENV_ID, entry_point="lbcx.envs.building:SmallOfficeEnv",
                       vector_entry_point="lbcx.envs.building:SmallOfficeVecEnv")

__all__ = ["ENV_ID", "DayBatch", "SmallOfficeEnv", "SmallOfficeVecEnv"]
