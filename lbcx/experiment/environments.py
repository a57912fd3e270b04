"""The building's Gymnasium environments for one of lbcx's configs, registered as ``lbcx/SmallOffice-v0``.

After ``import lbcx.experiment.environments``:
``gymnasium.make("lbcx/SmallOffice-v0", program="tou", lookahead=3, split="train")`` is a day at a
time on that split's days, and ``gymnasium.make_vec("lbcx/SmallOffice-v0", num_envs=64,
vectorization_mode="vector_entry_point", ...)`` steps 64 of them as one batch.  ``overrides`` are
further Hydra overrides of the config (``("building.model=my.yaml",)``); given ``scenario`` and
``building``, no config is composed.
"""

from __future__ import annotations

from typing import Any

import gymnasium

from lbcx.building.physics import Building
from lbcx.config import compose_config
from lbcx.envs import SmallOfficeEnv, SmallOfficeVecEnv
from lbcx.experiment.assembly import build
from lbcx.inputs.scenario import Scenario

ENV_ID = "lbcx/SmallOffice-v0"


def _days(program: str, lookahead: int, split: str, overrides: tuple[str, ...],
          scenario: Scenario | None, building: Building | None) -> tuple[Scenario, Building]:
    """The given scenario and building, or those of lbcx's config for ``program`` and ``split``."""
    if scenario is not None and building is not None:
        return scenario, building
    exp = build(compose_config([f"program={program}", f"lookahead={lookahead}", "progress=false", *overrides]))
    return exp.scenario(split), exp.building


def day_env(program: str = "tou", lookahead: int = 3, split: str = "train", overrides: tuple[str, ...] = (),
            scenario: Scenario | None = None, building: Building | None = None) -> SmallOfficeEnv:
    """A day per episode of the config's ``split`` days under ``program``."""
    scenario, building = _days(program, lookahead, split, overrides, scenario, building)
    return SmallOfficeEnv(scenario, building, lookahead)


def batch_env(num_envs: int = 8, program: str = "tou", lookahead: int = 3, split: str = "train",
              overrides: tuple[str, ...] = (), scenario: Scenario | None = None,
              building: Building | None = None, **kw: Any) -> SmallOfficeVecEnv:
    """``num_envs`` of those days as one batch (``reward_scale``, ``action_repeat`` in ``kw``)."""
    scenario, building = _days(program, lookahead, split, overrides, scenario, building)
    return SmallOfficeVecEnv(num_envs, scenario, building, lookahead, **kw)


if ENV_ID not in gymnasium.registry:
    gymnasium.register(id=ENV_ID, entry_point=day_env, vector_entry_point=batch_env)
