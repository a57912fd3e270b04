"""The experiment, read top to bottom: :func:`run` is the whole pipeline of one job.

    run(cfg)
      select     the experiment's grid and per-controller overrides   (in_grid, with_controller_overrides)
      build      validate the config, load every input                (build -> Experiment)
      open       threads, the MLflow store, checks needing the store (open_store, preflight)
      baseline   OPT's mean test cost: found in the store, or run first (baseline)
      run_controller
        decide   FINISHED already (skip), interrupted (resume), or new (decide -> Job)
        fit      learners train on the training days, validate on the validation days
        evaluate the closed loop on the exact plant over the test days, per-day KPIs
        log      metrics, daily table, trajectories, hottest-day figure (log_results)

``run.py`` is a thin Hydra entry point around :func:`run`; tests call it with
configs from Hydra's compose API (:func:`compose_config`).  MLflow is reached
only through :mod:`lbcx.tracking`.
"""

from __future__ import annotations

import contextlib
import logging
import tempfile
import time
from dataclasses import dataclass, field, replace
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from hydra import compose, initialize_config_dir
from hydra.utils import get_object, instantiate
from omegaconf import DictConfig, OmegaConf

from lbcx import config as schema
from lbcx import tracking
from lbcx.building.physics import N_ACTIONS, Building
from lbcx.data import GainsModel, Inputs, load_inputs, select_days
from lbcx.data.series import STEPS_PER_DAY
from lbcx.forecast import PERFECT, Forecast
from lbcx.identify import Fit, Trajectories, save_model
from lbcx.identify.protocol import Exact, Source
from lbcx.learning.trainers import SCHEMAS, NoTrainer
from lbcx.loop.metrics import daily_kpis, solver_metrics
from lbcx.loop.simulate import Rollout, simulate
from lbcx.plant import EXACT, Sensors
from lbcx.programs import Program
from lbcx.resources import memory
from lbcx.resources.threads import use_threads
from lbcx.scenario import Scenario, make_scenario
from lbcx.tracking.plots import K_FREE, fig_hottest_day, headless, save

log = logging.getLogger(__name__)
#: The model source of an experiment built without one (the published model).
EXACT_MODEL = Exact()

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
    _check_shape(cfg)
    problems = [
        schema.check_target_keys(cfg.controller, "controller", bound=("building",)),
        schema.check_target_keys(cfg.program, "program"),
        schema.check_target_keys(cfg.forecast, "forecast"),
        schema.check_target_keys(cfg.plant, "plant"),
        schema.check_target_keys(cfg.model, "model"),
        schema.unknown_keys([str(k) for k in cfg.building], ["params", "gains", "model"], "building"),
        schema.unknown_keys(list(cfg.building.params), list(Building.__dataclass_fields__), "building.params"),
        schema.check_target_keys(OmegaConf.create({"_target_": "lbcx.data.GainsModel", **cfg.building.gains}),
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
    if (msg := schema.unknown_schema_keys(cfg)) is not None:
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
    wanted = schema.trainer_schema(cfg.controller)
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
        ``forecast_in_training``, and always with exact sensors (they train on the model)."""
        forecast = self.forecast if split == "test" or self.cfg.forecast_in_training else PERFECT
        inputs = self.test_site if split == "test" else self.inputs
        sc = make_scenario(inputs, self.program, self.days[split], self.cfg.days.start_step,
                           self.cfg.days.n_steps, forecast=forecast)
        return replace(sc, sensors=self.sensors) if split == "test" else sc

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
    inputs = _site(cfg, cfg.data)
    test_inputs = None if cfg.get("test_data") is None else _site(cfg, cfg.test_data)
    program = instantiate(cfg.program)
    days = {split: _days(cfg, split, test_inputs if split == "test" and test_inputs else inputs)
            for split in ("train", "val", "test")}
    _disjoint(days)
    try:
        forecast, plant, source = instantiate(cfg.forecast), instantiate(cfg.plant), instantiate(cfg.model)
    except Exception as err:  # hydra wraps the models' own ValueError
        raise ConfigError(str(err.__cause__ or err)) from err
    exp = Experiment(cfg, inputs, program, days, forecast, plant.building(inputs.building), test_inputs,
                     plant.sensors)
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
    r = simulate(controller, sc, exp.simulated, exp.cfg.lookahead)
    return sensed(exp, r, f"{operator} on {len(days)} training days")


def sensed(exp: Experiment, r: Rollout, source: str) -> Trajectories:
    """A rollout's operating data as the plant's sensors read the zone temperatures."""
    sc = r.scenario
    T = np.stack([exp.sensors.read(r.T[:, t], sc.days, sc.first_step + t) for t in range(sc.n_steps)], axis=1)
    return Trajectories(tuple(d.strftime("%Y-%m-%d") for d in sc.days), T, r.u, sc.w[:, : sc.n_steps], source)


def _site(cfg: DictConfig, data: DictConfig) -> Inputs:
    """The published files and one site's weather and gains (``data`` or ``test_data``)."""
    gains = GainsModel(**OmegaConf.to_container(cfg.building.gains, resolve=True), tmy_file=data.tmy_file)
    params = OmegaConf.to_container(cfg.building.params, resolve=True)
    return load_inputs(gains, data.exogenous_csv, params, data.dir, model_file=cfg.building.get("model"))


def evaluate(exp: Experiment, controller: Any, scenario: Scenario) -> tuple[Rollout, pd.DataFrame]:
    """Closed loop on the exact plant and the per-day KPIs; the model source runs the days (an adaptive
    one re-identifies between them: its fits are logged on the active run)."""

    def run(c: Any, sc: Scenario) -> Rollout:
        return simulate(c, sc, exp.simulated, exp.cfg.lookahead, progress=exp.cfg.progress, workers=exp.cfg.workers)

    rollout, fits = exp.source.test(controller, scenario, run, lambda r: sensed(exp, r, "the test days so far"))
    if fits:
        log_adaptive(fits)
    return rollout, daily_kpis(rollout, exp.building.dt_h)


# --- the pipeline -------------------------------------------------------------------------------------------


def run(cfg: DictConfig) -> pd.DataFrame:
    """One job: its controller's run, with OPT's first when the store has no baseline for it."""
    if not in_grid(cfg):
        log.info("%s with lookahead=%s, seed=%s is not in this experiment's grid: skipped", cfg.controller.name,
                 cfg.lookahead, cfg.seed)
        return pd.DataFrame(columns=["run_id", "controller", "program", "lookahead"])
    cfg = with_controller_overrides(cfg)
    exp = build(cfg)
    open_store(exp)
    preflight(exp)
    key = tracking.baseline_key(cfg, exp.test_site.exogenous_sha256, exp.days["test"])
    # One OPT per baseline key, whoever needs it first: concurrent runs of the same setting wait for it.
    lock = tracking.store_lock(cfg.mlflow.tracking_uri, f"baseline-{key}")
    with tracking.held(lock, "the OPT baseline another run computes"):
        ref, rows = baseline(exp, key)
        if ref is None and cfg.controller.name == "opt":  # this run is the baseline the others wait for
            return pd.DataFrame([run_controller(exp, cfg.controller, key, None)])
    rows.append(run_controller(exp, cfg.controller, key, ref))
    return pd.DataFrame(rows)


def in_grid(cfg: DictConfig) -> bool:
    """Whether this (controller, lookahead, seed) belongs to the experiment's grid (always, without one)."""
    if cfg.get("seeds") and cfg.seed >= int(cfg.seeds.get(cfg.controller.name, 1)):
        return False
    if not cfg.get("grid"):
        return True
    allowed = cfg.grid.get(cfg.controller.name)
    return allowed is not None and cfg.lookahead in list(allowed)


def with_controller_overrides(cfg: DictConfig) -> DictConfig:
    """``cfg`` with the experiment's overrides for its controller merged in."""
    extra = (cfg.get("overrides_by_controller") or {}).get(cfg.controller.name)
    if not extra:
        return cfg
    merged = OmegaConf.merge(cfg, OmegaConf.create(OmegaConf.to_container(extra, resolve=False)))
    assert isinstance(merged, DictConfig)
    return merged


def open_store(exp: Experiment) -> None:
    """Size this job's threads to its cores, and open the MLflow store and the program's experiment."""
    use_threads(exp.cfg.threads)
    tracking.setup(exp.cfg)


#: Run ids a controller config may name, and the checkpoint artifact each must have.
RUN_ID_KEYS = {("controller", "checkpoint"): "checkpoints/best", ("trainer", "resume_from"): "checkpoints/last"}


def preflight(exp: Experiment) -> None:
    """Everything that can be checked before any work: the controller builds from its settings and
    accepts the test days (a replay schedule covers them), and the runs it names exist in the store
    with the checkpoint it needs."""
    cfg = exp.cfg
    try:
        controller = exp.controller(cfg.controller)
        if hasattr(controller, "validate"):
            controller.validate(exp.scenario("test"))
    except ValueError as err:  # the controllers' own checks of their settings (DataError included)
        raise ConfigError(str(err)) from err
    for (group, key), artifact in RUN_ID_KEYS.items():
        node = cfg.controller if group == "controller" else cfg.controller.get("trainer")
        run_id = node.get(key) if isinstance(node, DictConfig) else None
        if not run_id:
            continue
        if not tracking.has_run(str(run_id)):
            raise ConfigError(f"{group}.{key}={run_id}: no such run in {cfg.mlflow.tracking_uri}")
        if not tracking.has_checkpoint(str(run_id), artifact):
            raise ConfigError(f"{group}.{key}={run_id}: the run has no {artifact} checkpoint (it trained no "
                              "learner, or died before its first checkpoint)")


def baseline(exp: Experiment, key: str) -> tuple[float | None, list[dict[str, Any]]]:
    """OPT's mean test cost for this setting, and the rows of the runs made to get it: found in the
    store, or computed now as its own run (unless ``baseline=false`` or the job is OPT itself)."""
    ref = tracking.find_baseline(key)
    if ref is not None or not exp.cfg.baseline or exp.cfg.controller.name == "opt":
        return ref, []
    opt_cfg = OmegaConf.load(CONF_DIR / "controller" / "opt.yaml")
    opt_cfg.pop("defaults", None)
    opt_cfg.progress = exp.cfg.progress
    log.info("no OPT baseline for this program/data/days in the store: computing it first")
    row = run_controller(exp, opt_cfg, key, None)
    return row["cost_mean"], [row]


@dataclass
class Job:
    """What one controller's run is, before it starts: its name, keys, resolved config, and the
    FINISHED run it can be skipped for (``done``) or the interrupted one it resumes."""

    name: str
    run_name: str
    controller_cfg: DictConfig
    full: dict[str, Any]
    inputs: dict[str, str]
    config_hash: str
    done: pd.Series | None = None
    resume: str | None = None
    tags: dict[str, Any] = field(default_factory=dict)


def resolved(exp: Experiment, controller_cfg: DictConfig) -> tuple[dict[str, Any], dict[str, str], str]:
    """The run's resolved config, the digests of the files it reads, and its key (tag ``config_hash``)."""
    full = OmegaConf.to_container(exp.cfg, resolve=True)
    full["controller"] = OmegaConf.to_container(controller_cfg, resolve=True)
    inputs = tracking.input_digests(exp.inputs.exogenous_sha256, full["controller"])
    if exp.test_inputs is not None:  # a climate shift: the test site's file too
        inputs["test_exogenous"] = exp.test_inputs.exogenous_sha256[:16]
    return full, inputs, tracking.config_hash(full, inputs)


def run_name(cfg: DictConfig, controller_cfg: DictConfig) -> str:
    """The run's name in the MLflow UI: controller, program, K (for a controller that looks ahead),
    seed (for one that takes a seed: the learners), then what differs from the paper's setting (condition, plant
    seed of a perturbed plant, model source), e.g. ``dpc-tou-K3-s1-mismatch_mid-p2``."""
    name = controller_cfg.name
    parts = [name, cfg.program.name, *([] if name in K_FREE else [f"K{cfg.lookahead}"]),
             *([f"s{cfg.seed}"] if "seed" in controller_cfg else [])]  # a controller that takes a seed
    if cfg.condition != "perfect":
        parts.append(cfg.condition)
    if "seed" in cfg.plant:
        parts.append(f"p{cfg.plant.seed}")
    if cfg.model.name != "exact":
        parts.append(cfg.model.name)
    return "-".join(str(p) for p in parts)


def decide(exp: Experiment, controller_cfg: DictConfig, key: str,
           keyed: tuple[dict[str, Any], dict[str, str], str]) -> Job:
    """From the run's :func:`resolved` config, input digests and key, find a FINISHED run to skip for, or
    an interrupted learner to resume.  Called under the key's run lock (:func:`tracking.store_lock`: the
    processes beside an embedded store, or of this machine), so none of them is making this run: one left
    RUNNING was killed, and is marked KILLED (whether or not it is resumed).  A job of the same config on
    another machine of a tracking server's cluster is outside that lock: its live run would read KILLED
    until it ends (MLflow then sets FINISHED)."""
    cfg = exp.cfg
    full, inputs, h = keyed
    job = Job(controller_cfg.name, run_name(cfg, controller_cfg), controller_cfg, full, inputs, h)
    prev = tracking.previous_runs(h)
    if len(prev):
        for run_id in prev.loc[prev["status"] == "RUNNING", "run_id"]:
            tracking.mark_killed(run_id)
        prev["status"] = prev["status"].replace("RUNNING", "KILLED")
    done = prev[prev["status"] == "FINISHED"] if len(prev) else prev
    if len(done) and not cfg.force:
        job.done = done.iloc[0]
        return job
    job.resume = tracking.interrupted_with_checkpoint(prev, controller_cfg)
    if job.resume is not None:
        job.controller_cfg = OmegaConf.merge(controller_cfg, {"trainer": {"resume_from": job.resume}})
        full["controller"]["trainer"]["resume_from"] = job.resume
    job.tags = {"controller": job.name, "program": cfg.program.name, "lookahead": cfg.lookahead,
                "git_commit": tracking.git_commit(), "baseline_key": key, "seed": cfg.seed, "config_hash": h,
                "condition": cfg.condition,
                **{f"input_sha256.{k}": v for k, v in inputs.items()}}
    if is_learner(controller_cfg):  # where a learner chose its checkpoint, and what its training was
        val = exp.days["val"]
        job.tags["val_days"] = f"{val[0]:%Y-%m-%d}..{val[-1]:%Y-%m-%d} ({len(val)})"
        job.tags["training_key"] = tracking.training_key(full, inputs)
        reuse_training(job, cfg.force)
    return job


def is_learner(controller_cfg: DictConfig) -> bool:
    return hasattr(get_object(controller_cfg._target_), "fit")


def reuse_training(job: Job, force: bool) -> None:
    """A learner whose training another FINISHED run already did (the same training key: it differs only
    in what the test depends on, e.g. the plant or the test site) loads that run's best checkpoint
    instead of training again (tag ``trained_by``); not when resuming, forced, or given a checkpoint."""
    if job.resume is not None or force or job.controller_cfg.get("checkpoint"):
        return
    trained = tracking.trained_run(job.tags["training_key"])
    if trained is None:
        return
    log.info("%s: the same training as run %s; loading its best checkpoint", job.run_name, trained)
    job.controller_cfg = OmegaConf.merge(job.controller_cfg, {"checkpoint": trained})
    job.full["controller"]["checkpoint"] = trained
    job.tags["trained_by"] = trained


def run_controller(exp: Experiment, controller_cfg: DictConfig, key: str, ref: float | None) -> dict[str, Any]:
    """One tracked run, or the FINISHED run of the same config it is skipped for; its summary row.

    Jobs of the same config (a deterministic controller in a ``seed`` sweep: the seed is not part of
    its key) run one at a time: the later ones find the first's run and skip.  So do learners of the
    same training (:func:`reuse_training`): the later ones load the first's checkpoint.
    """
    keyed = resolved(exp, controller_cfg)
    uri = exp.cfg.mlflow.tracking_uri
    with contextlib.ExitStack() as locks:
        locks.enter_context(tracking.held(tracking.store_lock(uri, f"run-{keyed[2]}"),
                                          "an identical run another job is making"))
        if is_learner(controller_cfg):  # the same training in another job: wait for it, then reuse it
            locks.enter_context(tracking.held(tracking.store_lock(uri, f"train-{tracking.training_key(*keyed[:2])}"),
                                              "the same training in another job"))
        job = decide(exp, controller_cfg, key, keyed)
        if job.done is None:
            return make_run(exp, job, ref)
    r = job.done
    log.info("%s: already FINISHED in the store with the same config (run %s); skipping (force=true re-runs)",
             job.run_name, r["run_id"])
    means = {k: r.get(f"metrics.{tracking.kpi_metric(k)}", float("nan")) for k in tracking.SUMMARY_KPIS}
    return summary(r["run_id"], exp.cfg, job.name, r.get("metrics.test/rel_error_vs_opt", float("nan")), means,
                   skipped=True)


def make_run(exp: Experiment, job: Job, ref: float | None) -> dict[str, Any]:
    """Fit (learners), evaluate on the test days, log, inside a tracked run (FAILED if it raises)."""
    if job.resume is not None:
        log.info("%s: resuming the interrupted run %s from its last checkpoint", job.run_name, job.resume)
    with tracking.started(job.run_name, job.tags, job.full) as run_id:
        controller = exp.controller(job.controller_cfg)
        trained = fit(exp, controller)
        try:
            rollout, daily = evaluate(exp, controller, exp.scenario("test"))
        finally:
            if hasattr(controller, "close"):  # release training resources (e.g. RLlib's actors)
                controller.close()
        means = {k: float(daily[k].mean()) for k in tracking.SUMMARY_KPIS}
        ref = means["cost"] if job.name == "opt" else ref
        rel = (means["cost"] - ref) / ref if ref else float("nan")
        daily["rel_error_vs_opt"] = rel
        readings = sensed(exp, rollout, "the test days").T if exp.sensors.temp_k else None
        log_results(job, controller, rollout, daily, means, rel, trained, readings)
        if exp.identified is not None:
            log_identified(exp.identified)
    return summary(run_id, exp.cfg, job.name, rel, means)


def log_identified(fit: Fit) -> None:
    """The identified model (``identified_model.yaml``, with its standard errors) and its fit's RMSE."""
    rmse = fit.stats["train_open_loop_rmse_k"]
    tracking.log_metrics({"model/train_open_loop_rmse_k_max": max(rmse), "model/identify_s": fit.seconds,
                          "model/days": float(len(fit.train_days))})
    with tempfile.TemporaryDirectory() as tmp:
        about = {"method": fit.method, "train_days": list(fit.train_days), "stderr": fit.stderr, "rmse_k": fit.stats}
        save_model(Path(tmp) / "identified_model.yaml", fit.building, about)
        tracking.log_folder(Path(tmp))


def log_adaptive(fits: list[Fit]) -> None:
    """An adaptive model's re-identifications: how many, their seconds, the last model and its fit."""
    tracking.log_metrics({"model/refits": float(len(fits)), "model/refit_s_total": sum(f.seconds for f in fits)})
    log_identified(fits[-1])


def fit(exp: Experiment, controller: Any) -> dict[str, float]:
    """Train a learner on the training days, choosing its checkpoint on the validation days (never the
    test days: they are touched once, by :func:`evaluate`); its seconds (``train/time_s``) and, for a
    learner that trained (rather than loaded a checkpoint), the peak resident memory of the training
    process (``train/peak_rss_gb``, :mod:`lbcx.resources.memory`; RLlib's env runners not counted) and what the
    learner reports of its curve (``train_summary``: e.g. RLC's env steps per second).  A controller
    that does not train logs no training time (Table 2 leaves its cell blank)."""
    if not hasattr(controller, "fit"):
        return {}
    memory.reset_peak()
    tic = time.perf_counter()
    controller.fit(exp.scenario("train"), tracking.mlflow, val=exp.scenario("val"))
    seconds = {"train/time_s": time.perf_counter() - tic}
    if getattr(controller, "checkpoint", None):  # it loaded another run's training: no training to measure
        return seconds
    return {**seconds, "train/peak_rss_gb": memory.peak_rss_gb(), **getattr(controller, "train_summary", {})}


def log_results(job: Job, controller: Any, rollout: Rollout, daily: pd.DataFrame, means: dict[str, float],
                rel: float, trained: dict[str, float], readings: np.ndarray | None = None) -> None:
    """Metrics, the daily table, every step's trajectory (with the noisy sensors' ``readings`` of the zone
    temperatures beside the true ones, if the plant has such sensors), the hottest test day's figure, solver
    stats."""
    headless()
    stats = getattr(controller, "stats", None)
    tracking.log_metrics({**{tracking.kpi_metric(k): v for k, v in means.items()},
                          "test/rel_error_vs_opt": rel, **trained,
                          "test/wall_per_day_s": rollout.wall_s / len(daily), **solver_metrics(stats)})
    traj = rollout.trajectories(readings)
    hottest = daily.loc[daily["mean_T_oa"].idxmax(), "date"]
    hot_cost = daily.set_index("date").loc[hottest, "cost"]
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        daily.to_csv(folder / "daily.csv", index=False)
        traj.to_parquet(folder / "trajectories.parquet", index=False)
        save(fig_hottest_day(traj, hottest, f"{job.run_name} on the hottest test day {hottest} "
                                            f"(cost {hot_cost:.1f})"), folder / "hottest_day.png")
        if stats:
            pd.DataFrame(stats).to_csv(folder / "solver_stats.csv", index=False)
        tracking.log_folder(folder)


def summary(run_id: str, cfg: DictConfig, name: str, rel: float, means: dict[str, float],
            **extra: Any) -> dict[str, Any]:
    """The row of a run in the table :func:`run` returns (no lookahead for a controller that has none)."""
    return {"run_id": run_id, "controller": name, "program": cfg.program.name,
            "lookahead": pd.NA if name in K_FREE else cfg.lookahead,
            "rel_error_vs_opt": rel, **extra, **{f"{k}_mean": v for k, v in means.items()}}
