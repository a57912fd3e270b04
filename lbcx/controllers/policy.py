"""What the learned policies (DPC, RLC) share: their config fields, their features, their trainer.

Both map the eq.-14 features (:mod:`lbcx.features`) to an action through a
network sized per program, are trained by their ``trainer`` config (checked
against the class's ``trainer_defaults``), and can skip training by loading
the best checkpoint of an earlier run.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, ClassVar

from lbcx.building.physics import Building
from lbcx.features import Features
from lbcx.training import trainer_config

#: Hidden layer sizes per program (paper: [512, 512] for TOU and RTP, [32, 32] for PC).
PAPER_HIDDEN: dict[str, tuple[int, ...]] = {"tou": (512, 512), "rtp": (512, 512), "pc": (32, 32)}


@dataclass
class PolicyLearner:
    """Config fields and set-up common to DPC and RLC (subclasses call ``super().__post_init__()``)."""

    #: The trainer keys the learner reads (checked before any work starts); set by each subclass.
    trainer_defaults: ClassVar[dict[str, Any]] = {}

    building: Building
    program: str
    lookahead: int
    #: Hidden layer sizes for every program; None: ``hidden_by_program``.
    hidden: Sequence[int] | None = None
    hidden_by_program: Mapping[str, Sequence[int]] = field(default_factory=lambda: dict(PAPER_HIDDEN))
    trainer: Mapping[str, Any] = field(default_factory=dict)
    #: A run id: load its best checkpoint and skip training.
    checkpoint: str | None = None
    seed: int = 0
    progress: bool = True
    history: list[dict[str, float]] = field(default_factory=list, init=False, repr=False)

    def __post_init__(self) -> None:
        self.cfg = trainer_config(self.trainer, self.trainer_defaults)
        self.features = Features(self.program, self.lookahead)

    @property
    def hidden_layers(self) -> list[int]:
        """``hidden`` if given, else the program's entry of ``hidden_by_program`` (default [512, 512])."""
        if self.hidden is not None:
            return list(self.hidden)
        return list(dict(self.hidden_by_program).get(self.program, (512, 512)))
