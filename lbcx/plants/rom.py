"""The ROM as the plant, against the model the controllers plan or train with: the ``plant`` group.

The physics is written once (:mod:`lbcx.building.physics`); a plant variant is a
second parameter set of the same model, not a second model.  Controllers keep
the nominal :class:`~lbcx.building.physics.Building`; only the closed loop steps
the plant's.  OPT, the clairvoyant baseline, plans on the plant itself, so
``rel_error_vs_opt`` counts what the mismatch costs.

* :class:`Nominal` (default): the plant is the model.
* :class:`Perturbed`: each zone's decay ``A`` and its couplings to outdoor air,
  supply air and the neighbouring zone (``B`` rows 0-2) are multiplied by
  ``1 + dynamics * N(0, 1)``, and its coupling to the heat gains (``B`` row 3) by
  ``1 + gains * N(0, 1)``, drawn once from ``seed``; the decays stay below 1
  (a stable building).  Optionally its sensors are noisy (``sensor_k``).

:class:`RomPlant` is the plant the closed loop steps (:class:`lbcx.plants.base.Plant`): a
:class:`~lbcx.building.physics.Building` parameter set and its sensors.

A plant's :class:`Sensors` say what the controllers read of the zone
temperatures on the test days: exact, or off by ``N(0, temp_k^2)`` K drawn from
``(seed, day, step)``, so every controller of a comparison reads the same
wrong value and the plant steps on the true one.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any

import numpy as np

from lbcx.building import physics as phy
from lbcx.building.physics import N_ZONES, Building
from lbcx.plants.base import Applied, Reading

if TYPE_CHECKING:
    from lbcx.inputs.scenario import Scenario

#: Largest decay a perturbed zone keeps (1 would be a zone that never forgets its state).
MAX_DECAY = 0.999
#: Appended to the sensors' seed key, so their draws are not a forecast's of the same (seed, day, step).
SENSOR_STREAM = 1


@dataclass(frozen=True)
class Sensors:
    """Zone temperature sensors: ``read`` adds ``N(0, temp_k^2)`` K, one draw per (seed, day, step)."""

    #: Standard deviation of each reading, K (0: exact).
    temp_k: float = 0.0
    seed: int = 0

    def read(self, T: np.ndarray, days: tuple[Any, ...], step: int) -> np.ndarray:
        """What the sensors report of the true temperatures ``T`` ``[B, 5]`` of ``days`` at ``step`` of the day."""
        if self.temp_k == 0.0:
            return T
        noise = np.stack([np.random.default_rng([self.seed, day.toordinal(), step, SENSOR_STREAM])
                          .standard_normal(N_ZONES) for day in days])
        return T + self.temp_k * noise


#: Sensors that read the true temperatures.
EXACT = Sensors()


class RomPlant:
    """The ROM as the plant: ``building``'s dynamics and power (:mod:`lbcx.building.physics`) stepped over
    a batch of days, each from its own ``T0``, read through ``sensors``."""

    name = "rom"
    continuous = False

    def __init__(self, building: Building, sensors: Sensors = EXACT) -> None:
        self.building, self.sensors = building, sensors
        self.lb, self.ub, self.dt_h = building.lb, building.ub, building.dt_h
        #: The action taken as applied before step 0: minimum power.
        self.u_rest = building.u_min_power
        self._x: np.ndarray | None = None
        self._sc: Scenario | None = None

    def reset(self, scenario: Scenario) -> None:
        self._sc = scenario
        self._x = self.building.state_from_temps(scenario.T0)

    def read(self, t: int) -> Reading:
        T = phy.temps(self.building, self._x)
        if self.sensors.temp_k == 0.0:
            return Reading(T, self._x)
        T = self.sensors.read(T, self._sc.days, self._sc.first_step + t)
        return Reading(T, self.building.state_from_temps(T))

    def apply(self, t: int, u: np.ndarray | None) -> Applied:
        if u is None:
            raise ValueError("the ROM plant has no controls of its own: a controller must act "
                             "(controller=native runs on plant=energyplus)")
        b, w = self.building, self._sc.w[:, t]
        u = np.clip(u, self.lb, self.ub)
        T = phy.temps(b, self._x)
        p_ch, p_fan, p_tot = phy.power(b, u, w)
        self._x = phy.step(b, self._x, u, w, T=T)
        return Applied(u, T, p_ch, p_fan, p_tot)

    def temps(self) -> np.ndarray:
        return phy.temps(self.building, self._x)


class RomVariant:
    """What the ROM's variants give the experiment: no inputs of their own (the ``data`` group's), and the
    :class:`RomPlant` of their simulated building."""

    sensors: Sensors
    #: The ROM has no controls of its own (``controller=native`` needs them).
    own_controls = False
    #: The controller every run is compared with (``test/rel_error_vs_opt``): the optimum on the plant.
    reference = "opt"

    def site(self, period: tuple[str, str]) -> None:
        """The ROM's plants take the site's inputs and the model's action box."""
        return None

    def make(self, simulated: Building, model: Building, sensors: Sensors) -> RomPlant:
        """The plant of a test: ``simulated`` read through ``sensors``."""
        return RomPlant(simulated, sensors)


@dataclass(frozen=True)
class Nominal(RomVariant):
    """The plant is the model."""

    name: str = "nominal"

    @property
    def sensors(self) -> Sensors:
        return EXACT

    def building(self, model: Building) -> Building:
        return model


@dataclass(frozen=True)
class Perturbed(RomVariant):
    """The model's coefficients with seeded multiplicative errors (see the module docstring)."""

    #: Relative standard deviation of ``A`` and ``B`` rows 0-2.
    dynamics: float = 0.05
    #: Relative standard deviation of the heat-gain coupling ``B`` row 3.
    gains: float = 0.1
    seed: int = 0
    #: Standard deviation of the zone temperature readings the controllers get, K (0: exact sensors).
    sensor_k: float = 0.0
    name: str = "perturbed"

    def __post_init__(self) -> None:
        if self.dynamics < 0 or self.gains < 0:
            raise ValueError(f"plant.dynamics={self.dynamics}, plant.gains={self.gains}: must be >= 0")
        if self.sensor_k < 0:
            raise ValueError(f"plant.sensor_k={self.sensor_k}: must be >= 0")

    @property
    def sensors(self) -> Sensors:
        return Sensors(self.sensor_k, self.seed)

    def building(self, model: Building) -> Building:
        A, B = draw(model, self.dynamics, self.gains, np.random.default_rng(self.seed))
        return replace(model, A=tuple(float(a) for a in A), B=tuple(tuple(float(v) for v in row) for row in B))


def draw(model: Building, dynamics: float, gains: float, rng: np.random.Generator,
         n: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The model's ``A`` and ``B`` with :class:`Perturbed`'s multiplicative errors: ``A [5]``, ``B [4, 5]``,
    or ``n`` draws at once, ``A [n, 5]``, ``B [4, n, 5]`` (a training ensemble, one building per day).

    ``A``'s errors are drawn first, then ``B``'s, from ``rng``; the decays are capped at :data:`MAX_DECAY`.
    """
    shape = (N_ZONES,) if n is None else (n, N_ZONES)
    A = np.minimum(np.array(model.A) * (1.0 + dynamics * rng.standard_normal(shape)), MAX_DECAY)
    scale = np.array([dynamics] * 3 + [gains]).reshape(4, *[1] * len(shape))
    B0 = np.array(model.B).reshape(4, *[1] * (len(shape) - 1), N_ZONES)
    return A, B0 * (1.0 + scale * rng.standard_normal((4, *shape)))
