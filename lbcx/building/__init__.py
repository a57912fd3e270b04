"""Building physics, written once for numpy, torch and casadi."""

from lbcx.building.backends import NUMPY, Ops, get_ops
from lbcx.building.physics import (
    ACTION_NAMES,
    EXO_NAMES,
    N_ACTIONS,
    N_EXO,
    N_ZONES,
    Building,
    band_deviation,
    cost_terms,
    fan_power,
    power,
    power_linearized,
    stage_cost,
    step,
    step_linearized,
    temps,
)

__all__ = [
    "ACTION_NAMES",
    "EXO_NAMES",
    "NUMPY",
    "N_ACTIONS",
    "N_EXO",
    "N_ZONES",
    "Building",
    "Ops",
    "band_deviation",
    "cost_terms",
    "fan_power",
    "get_ops",
    "power",
    "power_linearized",
    "stage_cost",
    "step",
    "step_linearized",
    "temps",
]
