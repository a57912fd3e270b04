"""The experiment's assembly: everything one config builds before any controller runs.

:func:`build` validates the config (:func:`lbcx.config.validate`), loads every input
(:mod:`lbcx.inputs`), selects the three disjoint day splits, instantiates the program, the
forecast, the plant and the model source, and returns an :class:`Experiment`; :func:`operate`
runs the building's existing controller for the commissioning data a model is identified from.
The pipeline that runs an experiment is :func:`lbcx.app.run`.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from functools import partial
from typing import Any

import numpy as np
import pandas as pd
from hydra.utils import get_object, instantiate
from omegaconf import DictConfig, OmegaConf

from lbcx.building.physics import Building
from lbcx.config import CONF_DIR, ConfigError, validate
from lbcx.controllers.base import Facts
from lbcx.identify import Fit, Trajectories
from lbcx.identify.protocol import Exact, Source
from lbcx.inputs import DATA_PERIOD, GainsModel, Inputs, load_inputs, select_days
from lbcx.inputs.forecast import PERFECT, Forecast
from lbcx.inputs.programs import Program
from lbcx.inputs.scenario import Scenario, make_scenario
from lbcx.inputs.series import STEPS_PER_DAY
from lbcx.loop.simulate import Rollout, simulate
from lbcx.plants.base import Plant
from lbcx.plants.rom import EXACT, Nominal, Sensors

#: The model source of an experiment built without one (the published model).
EXACT_MODEL = Exact()


@dataclass
class Experiment:
    """Everything built from one config, before any controller runs."""

    cfg: DictConfig
    inputs: Inputs
    program: Program
    #: The days of each split (``train``, ``val``, ``test``), disjoint.
    days: dict[str, list[pd.Timestamp]]
    #: What controllers are told of the weather ahead.
    forecast: Forecast = PERFECT
    #: The building the closed loop steps (the model itself unless ``plant`` says otherwise).
    plant: Building | None = None
    #: The test days' site (``test_data``); None: ``inputs``.
    test_inputs: Inputs | None = None
    #: What controllers read of the zone temperatures on the test days (the plant's sensors).
    sensors: Sensors = EXACT
    #: The controllers' model when the ``model`` group gives another than the published one (None).
    model: Building | None = None
    #: How ``model`` was identified from the building's operation (``model=identified``).
    identified: Fit | None = None
    #: Where the model comes from (``conf/model``): it also runs the test days (``model=adaptive``
    #: re-identifies between them).
    source: Source = EXACT_MODEL
    #: The ``plant`` group's variant: it makes the plant of a test (:meth:`test_plant`).
    variant: Any = field(default_factory=Nominal)

    @property
    def test_site(self) -> Inputs:
        """The inputs of the test days (another site under a climate shift)."""
        return self.inputs if self.test_inputs is None else self.test_inputs

    @property
    def building(self) -> Building:
        """The model the controllers plan and train with."""
        return self.inputs.building if self.model is None else self.model

    @property
    def simulated(self) -> Building:
        """The building the closed loop steps."""
        return self.inputs.building if self.plant is None else self.plant

    def scenario(self, split: str) -> Scenario:
        """The days of ``split``; learners' days (train, val) on perfect forecasts unless
        ``forecast_in_training`` (the plant's sensors are the test plant's, :meth:`test_plant`)."""
        forecast = self.forecast if split == "test" or self.cfg.forecast_in_training else PERFECT
        inputs = self.test_site if split == "test" else self.inputs
        return make_scenario(inputs, self.program, self.days[split], self.cfg.days.start_step,
                             self.cfg.days.n_steps, forecast=forecast)

    @property
    def reference(self) -> str:
        """The controller every run is compared with: OPT on the ROM, the building's own controls on EnergyPlus."""
        return self.variant.reference

    def test_plant(self, sensors: Sensors | None = None) -> Plant:
        """A plant for the days of a test: the ``plant`` group's, read through its sensors (or ``sensors``)."""
        return self.variant.make(self.simulated, self.building, self.sensors if sensors is None else sensors)

    def controller(self, cfg: DictConfig | None = None) -> Any:
        """The controller on the model; an oracle (OPT, ``oracle = True``) on the plant it is the optimum of."""
        # _partial_: the building is a frozen dataclass, not config; pass it at call time.
        make = instantiate(cfg if cfg is not None else self.cfg.controller, _partial_=True, _convert_="all")
        return make(building=self.simulated if getattr(make.func, "oracle", False) else self.building)


def _days(cfg: DictConfig, split: str, inputs: Inputs) -> list[pd.Timestamp]:
    sel = cfg.days[split]
    try:
        days = select_days(sel.start, sel.end, sel.limit, list(sel.dates) if sel.dates else None,
                           key=f"days.{split}")
    except ValueError as err:
        raise ConfigError(str(err)) from err
    steps = inputs.exogenous.index.normalize().value_counts()
    short = [d.strftime("%Y-%m-%d") for d in days if steps.get(d, 0) < STEPS_PER_DAY]
    if short:
        span = f"{inputs.exogenous_path} ({inputs.exogenous.index[0]} to {inputs.exogenous.index[-1]})"
        if len(short) == len(days):
            raise ConfigError(f"days.{split}: the selection matches no whole day of {span}")
        named = ", ".join(short[:3]) + (", ..." if len(short) > 3 else "")
        raise ConfigError(f"days.{split}: {len(short)} of {len(days)} selected days ({named}) are not whole "
                          f"days of {span}")
    if sel.hottest is not None:  # the hottest N, kept in date order
        mean_t = inputs.exogenous["T_oa"].groupby(inputs.exogenous.index.normalize()).mean()
        keep = set(sorted(days, key=lambda d: -mean_t[d])[: sel.hottest])
        days = [d for d in days if d in keep]
    return days


def _disjoint(days: dict[str, list[pd.Timestamp]]) -> None:
    """Refuse splits that share a day: a day seen in training or validation is no test of a learner."""
    names = list(days)
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            common = sorted(set(days[a]) & set(days[b]))
            if common:
                named = ", ".join(d.strftime("%Y-%m-%d") for d in common[:3]) + (", ..." if len(common) > 3 else "")
                raise ConfigError(f"days.{a} and days.{b} overlap on {len(common)} day(s) ({named}): "
                                  "the splits must be disjoint")


def build(cfg: DictConfig) -> Experiment:
    """Validate the config and load every input."""
    validate(cfg)
    try:
        forecast, plant, source = instantiate(cfg.forecast), instantiate(cfg.plant), instantiate(cfg.model)
    except Exception as err:  # hydra wraps the models' own ValueError
        raise ConfigError(str(err.__cause__ or err)) from err
    if Facts.of(get_object(cfg.controller._target_)).delegates and not plant.own_controls:
        raise ConfigError(f"controller={cfg.controller.name} hands every step to the building's own controls; "
                          f"plant={plant.name} has none (plant=energyplus has)")
    own = plant.site(DATA_PERIOD)  # a plant with inputs of its own (EnergyPlus): its gains and action box
    inputs = _site(cfg, cfg.data, own)
    test_inputs = None if cfg.get("test_data") is None else _site(cfg, cfg.test_data, own)
    program = instantiate(cfg.program)
    days = {split: _days(cfg, split, test_inputs if split == "test" and test_inputs else inputs)
            for split in ("train", "val", "test")}
    _disjoint(days)
    exp = Experiment(cfg, inputs, program, days, forecast, plant.building(inputs.building), test_inputs,
                     plant.sensors, variant=plant)
    model, fit = source.model(inputs.building, exp.simulated, partial(operate, exp))
    return replace(exp, model=None if model is inputs.building else model, identified=fit, source=source)


def operate(exp: Experiment, operator: str, n_days: int | None) -> Trajectories:
    """Commissioning data: the building under ``conf/controller/<operator>.yaml`` (on the published model)
    on its first ``n_days`` training days of the plant, the zone temperatures as its sensors read them."""
    node = OmegaConf.load(CONF_DIR / "controller" / f"{operator}.yaml")
    node.pop("defaults", None)
    root = OmegaConf.create({"program": OmegaConf.to_container(exp.cfg.program, resolve=True),
                             "trainer": {"name": "none"}, "progress": False, "seed": exp.cfg.seed,
                             "lookahead": exp.cfg.lookahead, "operator": node})
    controller = instantiate(root.operator, _partial_=True, _convert_="all")(building=exp.inputs.building)
    days = exp.days["train"][:n_days]
    sc = make_scenario(exp.inputs, exp.program, days, exp.cfg.days.start_step, exp.cfg.days.n_steps)
    r = simulate(controller, sc, exp.test_plant(EXACT), exp.cfg.lookahead)  # the sensors' noise: sensed()
    return sensed(exp, r, f"{operator} on {len(days)} training days")


def sensed(exp: Experiment, r: Rollout, source: str) -> Trajectories:
    """A rollout's operating data as the plant's sensors read the zone temperatures."""
    sc = r.scenario
    T = np.stack([exp.sensors.read(r.T[:, t], sc.days, sc.first_step + t) for t in range(sc.n_steps)], axis=1)
    return Trajectories(tuple(d.strftime("%Y-%m-%d") for d in sc.days), T, r.u, sc.w[:, : sc.n_steps], source)


def _site(cfg: DictConfig, data: DictConfig, own: tuple[Any, dict[str, Any]] | None = None) -> Inputs:
    """The published files and one site's weather and gains (``data`` or ``test_data``); ``own``: a plant's
    own exogenous file and action box (:meth:`lbcx.plants.energyplus.EnergyPlus.site`), which win."""
    gains = GainsModel(**OmegaConf.to_container(cfg.building.gains, resolve=True), tmy_file=data.tmy_file)
    params = OmegaConf.to_container(cfg.building.params, resolve=True)
    exogenous = data.exogenous_csv
    if own is not None:
        exogenous, box = own
        params = {**params, **box}
    return load_inputs(gains, exogenous, params, data.dir, DATA_PERIOD, model_file=cfg.building.get("model"))
