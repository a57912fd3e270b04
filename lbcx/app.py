"""The experiment: config -> data -> scenario -> controller -> simulator -> metrics -> tracker.

``run.py`` is a thin Hydra entry point around :func:`run`; tests call
:func:`run` with configs from Hydra's compose API.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd
from hydra import compose, initialize_config_dir
from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf

from lbcx import config as schema
from lbcx.building.physics import N_ACTIONS, Building
from lbcx.data import GainsModel, Inputs, load_inputs, select_days
from lbcx.data.series import STEPS_PER_DAY
from lbcx.metrics import daily_kpis
from lbcx.programs import Program
from lbcx.scenario import Scenario, make_scenario
from lbcx.simulate import Rollout, simulate

log = logging.getLogger(__name__)

#: The project's Hydra config folder.
CONF_DIR = Path(__file__).resolve().parents[1] / "conf"


def compose_config(overrides: list[str] | tuple[str, ...] = ()) -> DictConfig:
    """The experiment config with Hydra overrides, outside a Hydra app (tools, benchmarks, tests)."""
    with initialize_config_dir(str(CONF_DIR), version_base="1.3"):
        return compose("config", overrides=list(overrides))


class ConfigError(ValueError):
    """A configuration value that cannot work; the message names the key."""


def validate(cfg: DictConfig) -> None:
    """Refuse bad configs before any work starts, naming the key."""
    if (msg := schema.unknown_schema_keys(cfg)) is not None:
        raise ConfigError(msg)
    missing = sorted(k for k in OmegaConf.missing_keys(cfg) if not k.startswith("hydra"))
    if missing:
        raise ConfigError(f"{missing[0]}: required value not set (`???` in the config); give it on the "
                          f"command line, e.g. {missing[0]}=...")
    if "_target_" not in cfg.controller:
        raise ConfigError("controller: missing _target_ (pick one of conf/controller/*.yaml)")
    if "_target_" not in cfg.program:
        raise ConfigError("program: missing _target_ (pick one of conf/program/*.yaml)")
    k = cfg.lookahead
    if not isinstance(k, int) or not 1 <= k <= STEPS_PER_DAY:
        raise ConfigError(f"lookahead={k}: must be an integer number of 5-minute steps in 1..{STEPS_PER_DAY}")
    lo, hi = cfg.building.params.u_min, cfg.building.params.u_max
    for key, v in (("u_min", lo), ("u_max", hi)):
        if not OmegaConf.is_list(v):
            raise ConfigError(f"building.params.{key}={v}: expected a list of {N_ACTIONS} numbers (m_1..m_5, T_supply)")
        if len(v) != N_ACTIONS:
            raise ConfigError(f"building.params.{key}: {len(v)} entries, expected {N_ACTIONS} (m_1..m_5, T_supply)")
    for i, (a, b) in enumerate(zip(lo, hi, strict=True)):
        if a > b:
            raise ConfigError(f"building.params.u_min[{i}]={a} > building.params.u_max[{i}]={b}")
    s, n = cfg.days.start_step, cfg.days.n_steps
    if not (0 <= s < STEPS_PER_DAY and 1 <= n <= STEPS_PER_DAY - s):
        raise ConfigError(f"days.start_step={s}, days.n_steps={n}: window does not fit a day of "
                          f"{STEPS_PER_DAY} steps")
    problems = [
        schema.check_target_keys(cfg.controller, "controller", bound=("building",)),
        schema.check_target_keys(cfg.program, "program"),
        schema.unknown_keys([str(k) for k in cfg.building], ["params", "gains"], "building"),
        schema.unknown_keys(list(cfg.building.params), list(Building.__dataclass_fields__), "building.params"),
        schema.check_target_keys(OmegaConf.create({"_target_": "lbcx.data.GainsModel", **cfg.building.gains}),
                                 "building.gains"),
    ]
    trainer_defaults = schema.trainer_defaults(cfg.controller)
    trainer_name, trainer_keys = cfg.trainer.get("name", "none"), [str(k) for k in cfg.trainer if k != "name"]
    if trainer_defaults is None:
        if trainer_name != "none" or trainer_keys:
            # It would be ignored, yet be part of the config hash: the same run twice under two hashes.
            with_keys = f" with {', '.join(sorted(trainer_keys))}" if trainer_keys else ""
            problems.append(f"trainer={trainer_name}{with_keys}: controller={cfg.controller.name} takes no trainer "
                            "(trainer=none)")
    elif trainer_keys and not set(trainer_keys) & set(trainer_defaults):
        problems.append(f"trainer={trainer_name} does not fit controller={cfg.controller.name}: none of its keys "
                        f"{sorted(trainer_keys)} is one of {sorted(trainer_defaults)}")
    else:
        problems.append(schema.unknown_keys(trainer_keys, list(trainer_defaults), "trainer"))
    if (msg := next((p for p in problems if p), None)) is not None:
        raise ConfigError(msg)
    if cfg.workers < 1:
        raise ConfigError(f"workers={cfg.workers}: must be at least 1")
    if cfg.threads is not None and cfg.threads < 1:
        raise ConfigError(f"threads={cfg.threads}: must be at least 1 (or null: the cores this job was given)")
    if cfg.seed < 0:
        raise ConfigError(f"seed={cfg.seed}: must be a non-negative integer (numpy and torch seeds)")
    if cfg.data.name == "csv" and not cfg.data.exogenous_csv:
        raise ConfigError("data=csv: data.exogenous_csv is not set; give data.exogenous_csv=/path/to/file.csv")
    if cfg.data.exogenous_csv is not None and not Path(cfg.data.exogenous_csv).expanduser().is_file():
        raise ConfigError(f"data.exogenous_csv={cfg.data.exogenous_csv}: file not found")
    if cfg.data.dir is not None and not Path(cfg.data.dir).is_dir():
        raise ConfigError(f"data.dir={cfg.data.dir}: not a directory")


@dataclass
class Experiment:
    """Everything built from one config, before any controller runs."""

    cfg: DictConfig
    inputs: Inputs
    program: Program
    train_days: list[pd.Timestamp]
    test_days: list[pd.Timestamp]

    @property
    def building(self) -> Building:
        return self.inputs.building

    def scenario(self, split: str) -> Scenario:
        days = self.train_days if split == "train" else self.test_days
        return make_scenario(self.inputs, self.program, days, self.cfg.days.start_step, self.cfg.days.n_steps)

    def controller(self, cfg: DictConfig | None = None) -> Any:
        # _partial_: the building is a frozen dataclass, not config; pass it at call time.
        make = instantiate(cfg if cfg is not None else self.cfg.controller, _partial_=True, _convert_="all")
        return make(building=self.building)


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
    return days


def build(cfg: DictConfig) -> Experiment:
    """Validate the config and load every input."""
    validate(cfg)
    gains = GainsModel(**OmegaConf.to_container(cfg.building.gains, resolve=True), tmy_file=cfg.data.tmy_file)
    params = OmegaConf.to_container(cfg.building.params, resolve=True)
    inputs = load_inputs(gains, cfg.data.exogenous_csv, params, cfg.data.dir)
    program = instantiate(cfg.program)
    return Experiment(cfg, inputs, program, _days(cfg, "train", inputs), _days(cfg, "test", inputs))


def evaluate(exp: Experiment, controller: Any, scenario: Scenario) -> tuple[Rollout, pd.DataFrame]:
    """Closed loop on the exact plant and the per-day KPIs."""
    rollout = simulate(controller, scenario, exp.building, exp.cfg.lookahead, progress=exp.cfg.progress,
                       workers=exp.cfg.workers)
    return rollout, daily_kpis(rollout, exp.building.dt_h)
