"""Gymnasium environments of the building over given days, for RLC and any other RL library.

``SmallOfficeEnv(scenario, building, lookahead)`` is a day at a time; ``SmallOfficeVecEnv(num_envs,
scenario, building, ...)`` steps a batch of days as one array.  The registered ``lbcx/SmallOffice-v0``
that composes lbcx's config for a program and split is the pipeline's
(:mod:`lbcx.experiment.environments`).
"""

from __future__ import annotations

from lbcx.envs.building import DayBatch, SmallOfficeEnv, SmallOfficeVecEnv

__all__ = ["DayBatch", "SmallOfficeEnv", "SmallOfficeVecEnv"]
