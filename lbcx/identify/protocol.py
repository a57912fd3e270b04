"""Where the controllers' model comes from: the ``model`` group (the commissioning protocol).

* :class:`Exact` (default): the model is the published (or ``building.model``) one, the paper's
  setting.
* :class:`Identified`: the building first runs under its existing controller (``operator``,
  RBC) on the first ``days`` training days of the true plant, its zone temperatures read by the
  plant's sensors (``plant.sensor_k``); the ROM is identified from that data
  (:func:`lbcx.identify.identify`, with the published model's structure) and every controller
  plans or trains on it.  OPT stays the clairvoyant baseline on the true plant, so
  ``test/rel_error_vs_opt`` is the regret of the whole pipeline.

:func:`lbcx.app.build` runs the operation (it owns the controllers and the closed loop) and hands
its trajectories to :meth:`Identified.model`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from lbcx.building.physics import Building
from lbcx.identify.data import Trajectories
from lbcx.identify.fit import METHODS, Fit, identify


@dataclass(frozen=True)
class Exact:
    """The controllers' model is the building's published model."""

    name: str = "exact"
    #: No operating data is needed.
    operator: ClassVar[str | None] = None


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

    def fit(self, prior: Building, operated: Trajectories, held_out: Trajectories | None = None) -> Fit:
        """The identified model of ``operated`` (``prior`` gives C, mean_output, neighbours, HVAC)."""
        return identify(operated, prior, self.method, held_out)
