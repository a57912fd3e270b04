"""What the learned policies (DPC, RLC) share: their config fields, their features, their trainer.

Both map the eq.-14 features (:mod:`lbcx.learning.features`) to an action through a
network sized per program (``hidden_by_program``, set in the controller's YAML),
are trained by their ``trainer`` config (over the class's ``trainer_schema``,
:mod:`lbcx.learning.trainers`), and can skip training by loading the best checkpoint of
an earlier run.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, ClassVar

from lbcx.building.physics import Building
from lbcx.controllers.base import ControllerBase
from lbcx.learning.features import Features
from lbcx.learning.training import trainer_config


@dataclass
class PolicyLearner(ControllerBase):
    """Config fields and set-up common to DPC and RLC (subclasses call ``super().__post_init__()``)."""

    learner = True

    #: The trainer settings the learner reads (checked before any work starts); set by each subclass.
    trainer_schema: ClassVar[type]

    building: Building
    program: str
    lookahead: int
    #: Hidden layer sizes for every program; None: ``hidden_by_program``.
    hidden: Sequence[int] | None = None
    #: Hidden layer sizes by program name (the controller's YAML holds the paper's).
    hidden_by_program: Mapping[str, Sequence[int]] = field(default_factory=dict)
    trainer: Mapping[str, Any] = field(default_factory=dict)
    #: A run id: load its best checkpoint and skip training.
    checkpoint: str | None = None
    seed: int = 0
    progress: bool = True
    history: list[dict[str, float]] = field(default_factory=list, init=False, repr=False)

    def __post_init__(self) -> None:
        self.cfg = trainer_config(self.trainer, self.trainer_schema)
        self.features = Features(self.program, self.lookahead)
        #: The network's hidden layer sizes (a program without sizes is refused here, before any work).
        self.hidden_layers = self._hidden_sizes()

    def _hidden_sizes(self) -> list[int]:
        """``hidden`` if given, else the program's entry of ``hidden_by_program``."""
        if self.hidden is not None:
            return list(self.hidden)
        sizes = dict(self.hidden_by_program)
        if self.program not in sizes:
            raise ValueError(f"controller.hidden_by_program has no entry for program {self.program!r} "
                             f"(has {sorted(sizes)}): add one, or set controller.hidden")
        return list(sizes[self.program])
