"""The schema of the experiment config: Hydra structured configs.

``conf/config.yaml`` lists ``lbcx_schema`` first in its defaults, so every
YAML file and command-line override is merged onto these dataclasses: a
misspelt key (``lookahed: 3``, ``days.tset``) or a wrong type
(``lookahead=abc``) is refused by Hydra with the key named, before any data
is loaded.  Each trainer has its own schema (:mod:`lbcx.learning.trainers`), selected by
its YAML file.  The groups whose content is a ``_target_`` and its arguments
(building, program, controller) are typed ``Any`` here; their keys are checked
against the signature of the target by :func:`check_target_keys`.

:func:`validate` is every check of a composed config's values, run before any data is loaded:
a bad value is one :class:`ConfigError` naming its key.
"""

from __future__ import annotations

import difflib
import inspect
import os
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

from hydra import compose, initialize_config_dir
from hydra.core.config_store import ConfigStore
from hydra.utils import get_object
from omegaconf import MISSING, DictConfig, OmegaConf

from lbcx.building.physics import N_ACTIONS, Building
from lbcx.inputs.series import STEPS_PER_DAY
from lbcx.learning.trainers import SCHEMAS, NoTrainer

#: Keys Hydra's ``instantiate`` reads itself.
HYDRA_KEYS = {"_target_", "_partial_", "_convert_", "_recursive_", "_args_"}


@dataclass
class DaySplit:
    """Days of one split: a date range, or explicit dates, optionally only the first ``limit``."""

    start: str = MISSING
    end: str = MISSING
    limit: int | None = None
    dates: list[str] | None = None
    #: Keep only the N hottest of the selected days (by daily mean outdoor temperature of their site).
    hottest: int | None = None


@dataclass
class Days:
    """The three disjoint splits: learners train on ``train``, choose their checkpoint on ``val``;
    every controller is scored once, on ``test``."""

    train: DaySplit = field(default_factory=DaySplit)
    val: DaySplit = field(default_factory=DaySplit)
    test: DaySplit = field(default_factory=DaySplit)
    #: A window of each day (tests use short days): first step and number of 5-minute steps.
    start_step: int = 0
    n_steps: int = 288


@dataclass
class DataConf:
    """Where the exogenous inputs come from (the ``data`` group)."""

    name: str = MISSING
    #: Folder already holding the upstream files (else they are downloaded into ``data/``).
    dir: str | None = None
    #: TMY file shipped in pvlib's data folder, the weather of the generated inputs.
    tmy_file: str = "723170TYA.CSV"
    #: A CSV in the upstream exogenous schema (T_oa, Q_solar_1..5); wins over the TMY inputs.
    exogenous_csv: str | None = None


@dataclass
class MlflowConf:
    tracking_uri: str = MISSING
    experiment: str = MISSING


@dataclass
class LbcxConfig:
    """Top level of ``conf/config.yaml``."""

    building: Any = MISSING
    program: Any = MISSING
    controller: Any = MISSING
    trainer: Any = MISSING
    #: What controllers are told of the weather ahead (``conf/forecast``, :mod:`lbcx.inputs.forecast`).
    forecast: Any = MISSING
    #: Learners train and validate on ``forecast`` too; false: on perfect forecasts.
    forecast_in_training: bool = True
    #: The building the simulator runs (``conf/plant``, :mod:`lbcx.plants.rom`); controllers keep the model.
    plant: Any = MISSING
    #: Where the controllers' model comes from (``conf/model``, :mod:`lbcx.identify.protocol`): the
    #: published one (``exact``) or identified from the building's own operation (``identified``).
    model: Any = MISSING
    #: The robustness condition this run belongs to (``+condition=...``, ``conf/condition``; tag ``condition``).
    condition: str = "perfect"
    data: DataConf = field(default_factory=DataConf)
    #: Another site for the test days (climate shift): ``+data@test_data=miami``.  None: ``data``'s.
    test_data: DataConf | None = None
    #: Forecast lookahead K in 5-minute steps (1..288).
    lookahead: int = 12
    seed: int = 0
    progress: bool = True
    #: Compute OPT (the baseline of test/rel_error_vs_opt) when the store has no matching OPT run.
    baseline: bool = True
    #: Processes the test days are spread over (independent closed loops); 1 = in process.
    workers: int = 1
    #: torch and BLAS threads of this job; None: the cores it was given (lbcx.resources.threads.cores_given).
    threads: int | None = None
    #: Re-run even when the store has a FINISHED run with the same config (tag config_hash).
    force: bool = False
    #: An experiment's grid: the lookaheads each controller runs with; other (controller, lookahead)
    #: jobs of a sweep are skipped.  None: everything runs.
    grid: Any = None
    #: An experiment's seeds per controller: a sweep's ``seed=s`` job of controller ``c`` runs only
    #: if ``s < seeds[c]`` (1 for a controller it does not name).  None: every seed runs.
    seeds: Any = None
    #: Per-controller config merged on top when that controller runs (e.g. smaller training budgets).
    overrides_by_controller: Any = None
    days: Days = field(default_factory=Days)
    mlflow: MlflowConf = field(default_factory=MlflowConf)


def task_env() -> dict[str, str]:
    """``${lbcx_task_env:}``: what a Ray task needs of the launching shell's environment (``runtime_env``
    of ``conf/hydra/launcher/ray.yaml``), each when it is set there: ``LBCX_DATA_DIR`` and
    ``MLFLOW_TRACKING_URI``, paths made absolute against the launch folder (a task runs in the folder
    and environment of ``ray start``)."""
    from lbcx.tracking import absolute_store

    env = {}
    if os.environ.get("LBCX_DATA_DIR"):
        env["LBCX_DATA_DIR"] = str(Path(os.environ["LBCX_DATA_DIR"]).expanduser().resolve())
    if os.environ.get("MLFLOW_TRACKING_URI"):
        env["MLFLOW_TRACKING_URI"] = absolute_store(os.environ["MLFLOW_TRACKING_URI"], os.getcwd())
    return env


def register() -> None:
    """Put the schemas into Hydra's ConfigStore and the ``lbcx_task_env`` resolver into OmegaConf
    (idempotent): the top level and each trainer's."""
    if not OmegaConf.has_resolver("lbcx_task_env"):
        OmegaConf.register_new_resolver("lbcx_task_env", task_env)
    cs = ConfigStore.instance()
    cs.store(name="lbcx_schema", node=LbcxConfig)
    for name, node in SCHEMAS.items():
        cs.store(group="trainer", name=f"{name}_schema", node=node)


def unknown_keys(keys: list[str], allowed: list[str], where: str) -> str | None:
    """A message naming the first unknown key (with a close match), or None."""
    for k in keys:
        if k not in allowed:
            close = difflib.get_close_matches(k, allowed, n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            return f"{where}.{k}: unknown key{hint}; expected one of {sorted(allowed)}".lstrip(".")
    return None


def unknown_schema_keys(node: DictConfig, where: str = "") -> str | None:
    """The first key of ``node`` (or of a nested schema node) that its dataclass does not declare.

    Hydra merges ``+key=value`` appends onto the schema without complaint (its own hint for a
    misspelt group, ``controler=mpc`` -> ``+controler=mpc``, would run the default controller), so
    every level with a dataclass schema is walked here.  ``Any`` fields (the groups) are checked
    against their targets by :func:`check_target_keys`.
    """
    schema = OmegaConf.get_type(node)
    if not (inspect.isclass(schema) and hasattr(schema, "__dataclass_fields__")):
        return None
    allowed = [f.name for f in fields(schema)]
    keys = [str(k) for k in node if str(k) != "hydra"]
    if (msg := unknown_keys(keys, allowed, where.rstrip("."))) is not None:
        return msg
    children = (node._get_node(k) for k in keys)
    nested = (c for c in children if isinstance(c, DictConfig) and not c._is_missing() and not c._is_none())
    return next((m for c in nested if (m := unknown_schema_keys(c, f"{where}{c._key()}.")) is not None), None)


def check_target_keys(node: DictConfig, where: str, bound: tuple[str, ...] = ()) -> str | None:
    """Check a ``_target_`` node's keys against the target's signature.

    ``bound`` names arguments supplied at call time (the building), which the
    config must not set.  Returns an error message or None.
    """
    target = node.get("_target_")
    try:
        obj = get_object(target)
    except Exception as err:  # hydra raises ImportError or ValueError variants
        return f"{where}._target_={target}: cannot be imported ({err})"
    if inspect.isclass(obj) and hasattr(obj, "__dataclass_fields__"):
        allowed = [f.name for f in fields(obj) if f.init]
        var_kw = False
    else:
        params = inspect.signature(obj).parameters.values()
        allowed = [p.name for p in params]
        var_kw = any(p.kind is p.VAR_KEYWORD for p in params)
    allowed = [a for a in allowed if a not in bound]
    keys = [str(k) for k in node if k not in HYDRA_KEYS]
    return None if var_kw else unknown_keys(keys, allowed, where)


def trainer_schema(node: DictConfig) -> type | None:
    """The trainer schema a controller class reads (``trainer_schema``); None: it takes no trainer."""
    try:
        return getattr(get_object(node.get("_target_")), "trainer_schema", None)
    except Exception:  # reported by check_target_keys
        return None


register()


# --- the values of a composed config -----------------------------------------------------------------

CONF_DIR = Path(__file__).resolve().parents[1] / "conf"


def compose_config(overrides: list[str] | tuple[str, ...] = ()) -> DictConfig:
    """The experiment config with Hydra overrides, outside a Hydra app (tools, benchmarks, tests)."""
    with initialize_config_dir(str(CONF_DIR), version_base="1.3"):
        return compose("config", overrides=list(overrides))


class ConfigError(ValueError):
    """A configuration value that cannot work; the message names the key."""


def validate(cfg: DictConfig) -> None:
    """Refuse bad configs before any work starts, naming the key."""
    _check_shape(cfg)
    problems = [
        check_target_keys(cfg.controller, "controller", bound=("building",)),
        check_target_keys(cfg.program, "program"),
        check_target_keys(cfg.forecast, "forecast"),
        check_target_keys(cfg.plant, "plant"),
        check_target_keys(cfg.model, "model"),
        unknown_keys([str(k) for k in cfg.building], ["params", "gains", "model"], "building"),
        unknown_keys(list(cfg.building.params), list(Building.__dataclass_fields__), "building.params"),
        check_target_keys(OmegaConf.create({"_target_": "lbcx.inputs.GainsModel", **cfg.building.gains}),
                                 "building.gains"),
        _trainer_problem(cfg),
    ]
    if (msg := next((p for p in problems if p), None)) is not None:
        raise ConfigError(msg)
    model = cfg.building.get("model")
    if model is not None and not Path(str(model)).expanduser().is_file():
        raise ConfigError(f"building.model={model}: file not found (a model file from python -m lbcx.cli.identify, "
                          "or null for the published model)")
    _check_values(cfg)


def _check_shape(cfg: DictConfig) -> None:
    """Keys the schema knows, values set, groups chosen, the lookahead, action box and day window."""
    if (msg := unknown_schema_keys(cfg)) is not None:
        raise ConfigError(msg)
    missing = sorted(k for k in OmegaConf.missing_keys(cfg) if not k.startswith("hydra"))
    if missing:
        raise ConfigError(f"{missing[0]}: required value not set (`???` in the config); give it on the "
                          f"command line, e.g. {missing[0]}=...")
    if "_target_" not in cfg.controller:
        raise ConfigError("controller: missing _target_ (pick one of conf/controller/*.yaml)")
    for group in ("program", "forecast", "plant", "model"):
        if "_target_" not in cfg[group]:
            raise ConfigError(f"{group}: missing _target_ (pick one of conf/{group}/*.yaml)")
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


def _trainer_problem(cfg: DictConfig) -> str | None:
    """The trainer against the one its controller reads (a trainer it does not use would be ignored,
    yet be part of the config hash: the same run twice under two hashes).  Its keys and types were
    checked by Hydra against the trainer's own schema (:mod:`lbcx.learning.trainers`)."""
    wanted = trainer_schema(cfg.controller)
    given = OmegaConf.get_type(cfg.trainer)
    name = cfg.trainer.get("name", "none")
    if given is NoTrainer or given is wanted:
        return None
    if wanted is None:
        return f"trainer={name}: controller={cfg.controller.name} takes no trainer (trainer=none)"
    expected = next((n for n, s in SCHEMAS.items() if s is wanted), wanted.__name__)
    return f"trainer={name} does not fit controller={cfg.controller.name}: it takes trainer={expected}"


def _check_values(cfg: DictConfig) -> None:
    """Counts, the seed and the data files."""
    if cfg.workers < 1:
        raise ConfigError(f"workers={cfg.workers}: must be at least 1")
    if cfg.threads is not None and cfg.threads < 1:
        raise ConfigError(f"threads={cfg.threads}: must be at least 1 (or null: the cores this job was given)")
    if cfg.seed < 0:
        raise ConfigError(f"seed={cfg.seed}: must be a non-negative integer (numpy and torch seeds)")
    for key in ("data", "test_data"):
        data = cfg.get(key)
        if data is None:
            continue
        if data.name == "csv" and not data.exogenous_csv:
            raise ConfigError(f"{key}=csv: {key}.exogenous_csv is not set; give {key}.exogenous_csv=/path/to/file.csv")
        if data.exogenous_csv is not None and not Path(data.exogenous_csv).expanduser().is_file():
            raise ConfigError(f"{key}.exogenous_csv={data.exogenous_csv}: file not found")
        if data.dir is not None and not Path(data.dir).is_dir():
            raise ConfigError(f"{key}.dir={data.dir}: not a directory")
    for split in ("train", "val", "test"):
        n = cfg.days[split].hottest
        if n is not None and n < 1:
            raise ConfigError(f"days.{split}.hottest={n}: must be >= 1 (or null: every selected day)")
