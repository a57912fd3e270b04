"""Where the controllers' model comes from: the ``model`` group (the commissioning protocol).

* :class:`Exact` (default): the model is the published (or ``building.model``) one, the paper's
  setting.
* :class:`Oracle`: the model is the plant's own coefficients (what identification could at best
  give back): the reference row of a comparison of model sources.
* :class:`Identified`: the building first runs under its existing controller (``operator``,
  RBC) on the first ``days`` training days of the true plant, its zone temperatures read by the
  plant's sensors (``plant.sensor_k``); the ROM is identified from that data
  (:func:`lbcx.identify.identify`, with the published model's structure) and every controller
  plans or trains on it.  OPT stays the clairvoyant baseline on the true plant, so
  ``test/rel_error_vs_opt`` is the regret of the whole pipeline.
* :class:`Adaptive`: the controllers start from the published model; a controller that plans on
  its model as it runs (MPC, MPC-C: ``with_model``) re-identifies it from the data it has itself
  produced on the test days so far, its sensors' readings, every ``every`` nights, and plans the
  next day on that.  Learners and RBC keep the published model; OPT stays on the true plant.

Each source's ``model(nominal, plant, operate)`` gives the controllers' model and, when it was
identified, its :class:`~lbcx.identify.fit.Fit`; ``operate(operator, days)`` is
:func:`lbcx.experiment.assembly.operate` (the experiment owns the controllers and the closed loop) and gives the
trajectories of the building's operation.  Its ``test(controller, scenario, run, sensed)`` runs the
test days (``run(controller, scenario)`` is the app's closed loop, ``sensed(rollout)`` that rollout's
trajectories as the sensors read them) and gives the rollout and the fits made on the way.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from tqdm.auto import tqdm

from lbcx.building.physics import Building
from lbcx.identify.data import Trajectories
from lbcx.identify.fit import METHODS, Fit, identify
from lbcx.inputs.scenario import Scenario
from lbcx.loop.simulate import Rollout, concat

#: ``operate(operator, days)``: the trajectories of the building under that controller on its first days.
Operate = Callable[[str, int | None], Trajectories]
#: ``run(controller, scenario)``: the closed loop on the plant; ``sensed(rollout)``: its sensor data.
Run = Callable[[Any, Scenario], Rollout]
Sensed = Callable[[Rollout], Trajectories]


class Source:
    """What every model source shares: the test days run once, on the model the controller was built with."""

    def test(self, controller: Any, scenario: Scenario, run: Run, sensed: Sensed) -> tuple[Rollout, list[Fit]]:
        return run(controller, scenario), []


@dataclass(frozen=True)
class Exact(Source):
    """The controllers' model is the building's published model."""

    name: str = "exact"

    def model(self, nominal: Building, plant: Building, operate: Operate) -> tuple[Building, Fit | None]:
        return nominal, None


@dataclass(frozen=True)
class Oracle(Source):
    """The controllers' model is the plant itself (the best any identification could do)."""

    name: str = "oracle"

    def model(self, nominal: Building, plant: Building, operate: Operate) -> tuple[Building, Fit | None]:
        return plant, None


@dataclass(frozen=True)
class Identified(Source):
    """Identify the model from the building's own operation on its training days."""

    name: str = "identified"
    #: The controller the building runs while its data are logged (a ``conf/controller`` name).
    operator: str = "rbc"
    #: The first N training days of operation (null: all of them).
    days: int | None = None
    #: :mod:`lbcx.identify.fit`'s method.
    method: str = "output_error"

    def __post_init__(self) -> None:
        if self.method not in METHODS:
            raise ValueError(f"model.method={self.method!r}: expected one of {list(METHODS)}")
        if self.days is not None and self.days < 1:
            raise ValueError(f"model.days={self.days}: must be >= 1 (or null: every training day)")

    def model(self, nominal: Building, plant: Building, operate: Operate) -> tuple[Building, Fit | None]:
        """The model identified from the operation (``nominal`` gives C, mean_output, neighbours, HVAC)."""
        fit = identify(operate(self.operator, self.days), nominal, self.method)
        return fit.building, fit


@dataclass(frozen=True)
class Adaptive(Source):
    """Start from the published model; re-identify it from the test days' own data as they go by."""

    name: str = "adaptive"
    #: Re-identify after every N test days (1: nightly).
    every: int = 1
    #: Identify from the last N days of data (null: every test day so far, a growing window).
    window: int | None = None
    method: str = "output_error"
    progress: bool = True

    def __post_init__(self) -> None:
        if self.method not in METHODS:
            raise ValueError(f"model.method={self.method!r}: expected one of {list(METHODS)}")
        if self.every < 1 or (self.window is not None and self.window < 1):
            raise ValueError(f"model.every={self.every}, model.window={self.window}: must be >= 1 (window: or null)")

    def model(self, nominal: Building, plant: Building, operate: Operate) -> tuple[Building, Fit | None]:
        return nominal, None

    def test(self, controller: Any, scenario: Scenario, run: Run, sensed: Sensed) -> tuple[Rollout, list[Fit]]:
        """Day by day: run the day on the current model, add its data, re-identify every ``every`` days.
        A controller without ``with_model`` (a policy, RBC, OPT) or one trained on its model (MPC-CL: its
        terminal cost was learned for that model) runs all days at once, as it is."""
        if not hasattr(controller, "with_model") or hasattr(controller, "fit") or getattr(controller, "oracle", False):
            return run(controller, scenario), []
        nominal, current = controller.building, controller
        parts: list[Rollout] = []
        seen: list[Trajectories] = []
        fits: list[Fit] = []
        stats: list[Any] = []
        for d in tqdm(range(scenario.n_days), desc=f"{getattr(controller, 'name', 'controller')} adaptive days",
                      disable=not self.progress, leave=False):
            parts.append(run(current, scenario.subset([d])))
            stats += list(getattr(current, "stats", None) or [])
            seen.append(sensed(parts[-1]))
            if (d + 1) % self.every == 0 and d + 1 < scenario.n_days:
                recent = seen[-self.window:] if self.window else seen
                fits.append(identify(Trajectories.concat(recent, "the test days so far"), nominal, self.method))
                current = controller.with_model(fits[-1].building)
        if hasattr(controller, "stats"):
            controller.stats = stats
        return concat(parts, scenario), fits
