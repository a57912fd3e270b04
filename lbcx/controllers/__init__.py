"""Controllers, one per file, all behind :class:`~lbcx.controllers.base.Controller`."""

from lbcx.controllers.base import Controller, Learner

__all__ = ["Controller", "Learner"]
