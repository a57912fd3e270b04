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

Each source's ``model(nominal, plant, operate)`` gives the controllers' model and, when it was
identified, its :class:`~lbcx.identify.fit.Fit`; ``operate(operator, days)`` is
:func:`lbcx.app.operate` (the app owns the controllers and the closed loop) and gives the
trajectories of the building's operation.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from lbcx.building.physics import Building
from lbcx.identify.data import Trajectories
from lbcx.identify.fit import METHODS, Fit, identify

#: ``operate(operator, days)``: the trajectories of the building under that controller on its first days.
Operate = Callable[[str, int | None], Trajectories]


@dataclass(frozen=True)
class Exact:
    """The controllers' model is the building's published model."""

    name: str = "exact"

    def model(self, nominal: Building, plant: Building, operate: Operate) -> tuple[Building, Fit | None]:
        return nominal, None


@dataclass(frozen=True)
class Oracle:
    """The controllers' model is the plant itself (the best any identification could do)."""

    name: str = "oracle"

    def model(self, nominal: Building, plant: Building, operate: Operate) -> tuple[Building, Fit | None]:
        return plant, None


@dataclass(frozen=True)
class Identified:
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
