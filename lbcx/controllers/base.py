"""The one controller interface.

A controller is built from config (``_target_`` + ``hydra.utils.instantiate``)
with the :class:`~lbcx.building.Building` and its own parameters, then:

* ``reset(scenario)`` once per batch of days;
* ``act(obs) -> [B, 6]`` at every step, batched over days;
* learners also ``fit(train_scenario, tracker, val=test_scenario)``: train on the
  training days, log curves and checkpoints to the tracker (the ``mlflow``
  module in a run), score checkpoints on ``val``.

Causal controllers must decide from the observation alone.  ``reset`` sees the
whole scenario so a controller can size buffers; only the OPT baseline (an
oracle by definition: open-loop with perfect knowledge, paper section 3.1)
reads the future from it.
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np

from lbcx.scenario import Observation, Scenario


@runtime_checkable
class Controller(Protocol):
    """Reset for a batch of days, act on an observation."""

    name: str

    def reset(self, scenario: Scenario) -> None: ...

    def act(self, obs: Observation) -> np.ndarray: ...


@runtime_checkable
class Learner(Controller, Protocol):
    """A controller with offline training on training days."""

    def fit(self, train: Scenario, tracker: Any = None, val: Scenario | None = None) -> None: ...
