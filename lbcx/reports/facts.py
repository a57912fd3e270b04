"""The controllers' facts in the reports: those their classes set (:class:`lbcx.controllers.base.Facts`).

A run names its controller's class in the config it logged (``controller._target_``, the column
``params.controller._target_`` of a runs table); :func:`run_facts` imports it and reads its facts.  A run that
logged none, or whose class cannot be imported here (a controller from a folder no longer on the path), gets
:data:`UNKNOWN`: a controller that uses the lookahead and a model, learns nothing, and is ranked (and coloured)
after the known ones.  The reports group runs by the name in their ``controller`` column:
:class:`ControllerFacts` gives each name the facts of its runs' class.
"""

from __future__ import annotations

import functools
import logging
from collections.abc import Mapping
from dataclasses import dataclass

import pandas as pd
from hydra.utils import get_object

from lbcx.controllers.base import Facts

log = logging.getLogger(__name__)

#: The column of a runs table naming each run's controller class (the logged config, flattened).
TARGET = "params.controller._target_"
#: The facts of a controller whose class is not known here: the defaults.
UNKNOWN = Facts()


def kind_of(controller: str) -> str:
    """The controller of a name with its ``variant``: ``mpc@identified`` is MPC, ``dpc+dr`` DPC."""
    return controller.split("@")[0].split("+")[0]


@functools.cache
def facts_of(target: object) -> Facts:
    """The facts of the class at the dotted path ``target``; :data:`UNKNOWN` for none or one not importable
    (looked up once per process, so one that is not is named once)."""
    if not isinstance(target, str) or not target:  # NaN: a run that logged no target
        return UNKNOWN
    try:
        return Facts.of(get_object(target))
    except Exception as err:  # whatever importing its module raises: the run is still reported
        log.warning("controller class %s cannot be imported (%s): reported as a controller of unknown facts",
                    target, err)
        return UNKNOWN


def run_facts(runs: pd.DataFrame) -> pd.Series:
    """Each run's :class:`Facts`, those of the class its ``controller._target_`` names."""
    targets = runs[TARGET] if TARGET in runs else pd.Series(None, index=runs.index, dtype=object)
    return pd.Series([facts_of(t) if isinstance(t, str) else UNKNOWN for t in targets], index=runs.index,
                     dtype=object)


@dataclass(frozen=True)
class ControllerFacts:
    """The facts of each controller name of a runs table: its newest run's class's.  A variant's name
    (``mpc@identified``) has its kind's facts; a name no run carries, :data:`UNKNOWN`."""

    kinds: Mapping[str, Facts]

    @classmethod
    def of_runs(cls, runs: pd.DataFrame) -> ControllerFacts:
        """From ``runs`` (newest first, as :mod:`lbcx.reports.runs` loads them)."""
        kinds: dict[str, Facts] = {}
        for name, facts in zip(runs.get("controller", []), run_facts(runs), strict=True):
            kinds.setdefault(kind_of(name), facts)
        return cls(kinds)

    def __getitem__(self, name: str) -> Facts:
        return self.kinds.get(kind_of(name), UNKNOWN)
