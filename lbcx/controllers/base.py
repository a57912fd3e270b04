"""What the pipeline and the reports know of a controller besides what it decides: its facts, class attributes.

:class:`ControllerBase` gives every fact its default; a controller class inherits it and sets only the facts
that differ (``uses_lookahead = False`` for one that ignores K, ...).  :class:`Facts` reads them off a class or
an instance, with the defaults where it sets none (a class that does not inherit :class:`ControllerBase`
too).  The app reads those of the controller it runs; the reports those of each run's logged
``controller._target_`` (:mod:`lbcx.reports.facts`).
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import ClassVar

#: The rank of a controller that sets no ``order``: after every built-in one (those among themselves by name).
UNRANKED = 100


class ControllerBase:
    """A controller's facts with their defaults: it plans over the lookahead on the model it is given, learns
    nothing offline, and comes after the built-in controllers in the figures, in a colour of its own."""

    #: Whether its decisions depend on the lookahead K.  One that does not is one cell per setting in the
    #: reports (no K in their tables, a level in Figure 7), and its runs are named without K.
    uses_lookahead: ClassVar[bool] = True
    #: Whether it needs no model of the building (OPT plans on the plant itself): its runs under another model
    #: source (``model=identified``, ...) are no cell of their own.
    model_free: ClassVar[bool] = False
    #: Whether it is trained offline on the training days (its validation curves are Figures 5-6).
    learner: ClassVar[bool] = False
    #: Its rank in the figures' legends and the robustness tables, lowest first (ties by name).
    order: ClassVar[int] = UNRANKED
    #: Its matplotlib colour in every figure; None: one of matplotlib's ten after the built-in controllers'.
    colour: ClassVar[str | None] = None
    #: Whether it hands every step to the plant's own controls (``act`` returns None): it runs only on a
    #: plant that has them.
    delegates: ClassVar[bool] = False


@dataclass(frozen=True)
class Facts:
    """A controller's facts as values (:class:`ControllerBase` says what each means); ``Facts()``: the defaults."""

    uses_lookahead: bool = ControllerBase.uses_lookahead
    model_free: bool = ControllerBase.model_free
    learner: bool = ControllerBase.learner
    order: int = ControllerBase.order
    colour: str | None = ControllerBase.colour
    delegates: bool = ControllerBase.delegates

    @classmethod
    def of(cls, controller: object) -> Facts:
        """The facts ``controller`` (a class or an instance) sets, the defaults for those it does not."""
        return cls(**{f.name: getattr(controller, f.name, f.default) for f in fields(cls)})
