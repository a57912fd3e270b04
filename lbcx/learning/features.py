"""The policy input of the learned controllers (paper eq. 14), shared by DPC and RLC, and their action scale.

``[x, T, K-step T_oa and solar forecasts, hour one-hot (24), sin/cos of the time
of day, K-step DAP (RTP) or power limit (PC)]``, each block scaled by the
documented constants of :class:`FeatureScales` so every entry is O(1).  The
forecast blocks always have K rows: near the end of the day the observation
is shorter and its last row is repeated.

The exogenous part depends only on what the observation shows (never on the
state), so a trainer can tabulate it once per scenario with
:meth:`Features.exogenous_table` and add the state part on the fly, keeping
the rollout differentiable in the state.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from lbcx.building.physics import N_ZONES, Building
from lbcx.inputs.scenario import Observation, Scenario

#: Which program-specific forecast block a program adds.
PROGRAM_BLOCK = {"tou": None, "rtp": "price", "pc": "limit"}


@dataclass(frozen=True)
class FeatureScales:
    """``(value - center) / scale`` per block; the defaults span this building's ranges."""

    temp_center: float = 24.0  # C, zone and outdoor temperatures
    temp_scale: float = 6.0
    state_scale: float = 6.0  # x = T - mean_output, in K
    solar_scale: float = 5.0  # kW per zone (generated gains peak near 4-6 kW)
    price_scale: float = 20.0  # cents/kWh (DAP of the test month peaks near 47)
    limit_center: float = 20.0  # kW (PC: 15 in the event, 25 outside)
    limit_scale: float = 10.0


@dataclass(frozen=True)
class Features:
    """Feature builder for one program and lookahead ``K``."""

    program: str
    K: int
    scales: FeatureScales = field(default_factory=FeatureScales)

    def __post_init__(self) -> None:
        if self.program not in PROGRAM_BLOCK:
            raise ValueError(f"program {self.program!r}: no feature layout (have {sorted(PROGRAM_BLOCK)})")
        if self.K < 1:
            raise ValueError(f"lookahead={self.K}: must be >= 1")

    @property
    def size(self) -> int:
        extra = self.K if PROGRAM_BLOCK[self.program] else 0
        return 2 * N_ZONES + 6 * self.K + 24 + 2 + extra

    def exogenous(self, obs: Observation) -> np.ndarray:
        """``[B, size - 10]``: forecasts (padded to K), time embedding, program block."""
        s = self.scales
        B = obs.w.shape[0]
        w = _pad(obs.w, self.K)  # [B, K, 6]
        t_oa = (w[..., 0] - s.temp_center) / s.temp_scale
        solar = w[..., 1:] / s.solar_scale
        onehot = np.zeros((B, 24))
        onehot[:, int(obs.hour) % 24] = 1.0
        angle = 2 * np.pi * obs.hour / 24.0
        clock = np.tile([np.sin(angle), np.cos(angle)], (B, 1))
        parts = [t_oa, solar.reshape(B, -1), onehot, clock]
        block = PROGRAM_BLOCK[self.program]
        if block == "price":
            parts.append(_pad(obs.price, self.K) / s.price_scale)
        elif block == "limit":
            if obs.limit is None:
                raise ValueError("program pc: the observation carries no power limit")
            parts.append((_pad(obs.limit, self.K) - s.limit_center) / s.limit_scale)
        return np.concatenate(parts, axis=1)

    def state(self, x: Any, T: Any) -> list[Any]:
        """The scaled state blocks (numpy or torch, differentiable)."""
        s = self.scales
        return [x / s.state_scale, (T - s.temp_center) / s.temp_scale]

    def __call__(self, obs: Observation) -> np.ndarray:
        """The whole feature vector ``[B, size]`` from an observation (numpy)."""
        return np.concatenate([*self.state(obs.x, obs.T), self.exogenous(obs)], axis=1)

    def exogenous_table(self, scenario: Scenario, building: Any) -> np.ndarray:
        """``[N, B, size - 10]``: the exogenous features of every step, from the same observations."""
        x = np.zeros((scenario.n_days, N_ZONES))
        u = np.zeros((scenario.n_days, 6))
        return np.stack([self.exogenous(scenario.observe(building, t, x, u, self.K))
                         for t in range(scenario.n_steps)])


def _pad(a: np.ndarray, K: int) -> np.ndarray:
    """Repeat the last row along axis 1 up to ``K`` rows."""
    n = a.shape[1]
    if n >= K:
        return a[:, :K]
    return np.concatenate([a, np.repeat(a[:, -1:], K - n, axis=1)], axis=1)


# The policies' action scale: a Gaussian head's [-1, 1]^6 and the building's action box.
def unit_to_box(building: Building, a: np.ndarray) -> np.ndarray:
    """Actions in ``[-1, 1]^6`` (clipped first) to the action box ``[lb, ub]``."""
    a = np.clip(np.asarray(a, dtype=float), -1.0, 1.0)
    return building.lb + 0.5 * (a + 1.0) * (building.ub - building.lb)


def box_to_unit(building: Building, u: np.ndarray) -> np.ndarray:
    """The inverse of :func:`unit_to_box` (for replaying schedules), float32."""
    return (2.0 * (np.asarray(u, dtype=float) - building.lb) / (building.ub - building.lb) - 1.0).astype(np.float32)
