"""The experiment, read top to bottom: :func:`run` is the whole pipeline of one job.

    run(cfg)
      select     the experiment's grid and per-controller overrides   (in_grid, with_controller_overrides)
      build      validate the config, load every input                (build -> Experiment)
      open       threads, the MLflow store, checks needing the store (open_store, preflight)
      baseline   the reference's mean test cost (OPT's; on EnergyPlus the building's own controls'):
                 found in the store, or run first (baseline)
      run_controller
        decide   FINISHED already (skip), interrupted (resume), or new (decide -> Job)
        fit      learners train on the training days, validate on the validation days
        evaluate the closed loop on the exact plant over the test days, per-day KPIs
        log      metrics, daily table, trajectories, hottest-day figure (log_results)

``run.py`` is a thin Hydra entry point around :func:`run`; tests call it with
configs from Hydra's compose API (:func:`lbcx.config.compose_config`).  The checks of a config's
values are :func:`lbcx.config.validate`; what one config builds is :mod:`lbcx.experiment.assembly`.
MLflow is reached only through :mod:`lbcx.tracking`.
"""

from __future__ import annotations

import contextlib
import logging
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from hydra.utils import get_object
from omegaconf import DictConfig, OmegaConf

from lbcx import tracking
from lbcx.building.physics import Building
from lbcx.config import CONF_DIR, ConfigError
from lbcx.controllers.base import Facts
from lbcx.experiment.assembly import Experiment, build, sensed
from lbcx.identify import Fit, save_model
from lbcx.inputs.scenario import Scenario
from lbcx.loop.metrics import daily_kpis, model_power, solver_metrics
from lbcx.loop.simulate import Rollout, simulate
from lbcx.resources import memory
from lbcx.resources.threads import use_threads
from lbcx.tracking import contract
from lbcx.tracking.plots import fig_hottest_day, headless, save

log = logging.getLogger(__name__)


# --- the pipeline -------------------------------------------------------------------------------------------


def evaluate(exp: Experiment, controller: Any, scenario: Scenario) -> tuple[Rollout, pd.DataFrame]:
    """Closed loop on the test plant and the per-day KPIs; the model source runs the days (an adaptive
    one re-identifies between them: its fits are logged on the active run)."""

    def run(c: Any, sc: Scenario) -> Rollout:
        return simulate(c, sc, exp.test_plant(), exp.cfg.lookahead, progress=exp.cfg.progress, workers=exp.cfg.workers)

    rollout, fits = exp.source.test(controller, scenario, run, lambda r: sensed(exp, r, "the test days so far"))
    if fits:
        log_adaptive(fits)
    return rollout, daily_kpis(rollout, exp.building.dt_h, exp.building)


def run(cfg: DictConfig) -> pd.DataFrame:
    """One job: its controller's run, with the reference's (OPT's) first when the store has no baseline for it."""
    if not in_grid(cfg):
        log.info("%s with lookahead=%s, seed=%s is not in this experiment's grid: skipped", cfg.controller.name,
                 cfg.lookahead, cfg.seed)
        return pd.DataFrame(columns=["run_id", "controller", "program", "lookahead"])
    cfg = with_controller_overrides(cfg)
    exp = build(cfg)
    open_store(exp)
    preflight(exp)
    key = tracking.baseline_key(cfg, exp.test_site.exogenous_sha256, exp.days["test"])
    # One reference run per baseline key, whoever needs it first: concurrent runs of the setting wait for it.
    lock = tracking.store_lock(cfg.mlflow.tracking_uri, f"baseline-{key}")
    with tracking.held(lock, f"the {exp.reference} baseline another run computes"):
        ref, rows = baseline(exp, key)
        if ref is None and cfg.controller.name == exp.reference:  # the baseline the others wait for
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
    """The reference's (OPT's) mean test cost for this setting, and the rows of the runs made to get it: found
    in the store, or computed now as its own run (unless ``baseline=false`` or the job is the reference)."""
    ref = tracking.find_baseline(key, exp.reference)
    if ref is not None or not exp.cfg.baseline or exp.cfg.controller.name == exp.reference:
        return ref, []
    ref_cfg = OmegaConf.load(CONF_DIR / "controller" / f"{exp.reference}.yaml")
    ref_cfg.pop("defaults", None)
    if "progress" in ref_cfg:
        ref_cfg.progress = exp.cfg.progress
    log.info("no %s baseline for this program/data/days in the store: computing it first", exp.reference)
    row = run_controller(exp, ref_cfg, key, None)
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
    parts = [controller_cfg.name, cfg.program.name, *([f"K{cfg.lookahead}"] if uses_lookahead(controller_cfg) else []),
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


def uses_lookahead(controller_cfg: DictConfig) -> bool:
    """Whether the controller's class says its decisions depend on K (:class:`lbcx.controllers.base.ControllerBase`)."""
    return Facts.of(get_object(controller_cfg._target_)).uses_lookahead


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
    rel = tracking.rel_metric(exp.reference)
    return summary(r["run_id"], exp.cfg, job, {rel: r.get(f"metrics.{rel}", float("nan"))}, means, skipped=True)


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
        ref = means["cost"] if job.name == exp.reference else ref
        rel_name = tracking.rel_metric(exp.reference)
        rel = {rel_name: (means["cost"] - ref) / ref if ref else float("nan")}
        daily[rel_name.removeprefix("test/")] = rel[rel_name]
        readings = sensed(exp, rollout, "the test days").T if exp.sensors.temp_k else None
        log_results(job, controller, rollout, daily, means, rel, trained, readings, exp.building)
        if exp.identified is not None:
            log_identified(exp.identified)
        logged = contract.of(controller, Facts.of(controller).learner, "train/peak_rss_gb" in trained,
                             rel_name if ref else None)
        if gaps := contract.missing(run_id, logged):
            log.warning("%s logged no %s (README, 'What a run logs')", job.run_name, ", ".join(gaps))
    return summary(run_id, exp.cfg, job, rel, means)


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
                rel: dict[str, float], trained: dict[str, float], readings: np.ndarray | None = None,
                model: Building | None = None) -> None:
    """Metrics, the daily table, every step's trajectory (with the noisy sensors' ``readings`` of the zone
    temperatures beside the true ones, if the plant has such sensors, and the ``model``'s power formula on the
    applied actions beside the metered power), the hottest test day's figure, solver stats."""
    headless()
    stats = getattr(controller, "stats", None)
    tracking.log_metrics({**{tracking.kpi_metric(k): v for k, v in means.items()},
                          **rel, **trained,
                          "test/wall_per_day_s": rollout.wall_s / len(daily), **solver_metrics(stats)})
    traj = rollout.trajectories(readings)
    if model is not None:
        traj["p_total_model"] = model_power(model, rollout).ravel()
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


def summary(run_id: str, cfg: DictConfig, job: Job, rel: dict[str, float], means: dict[str, float],
            **extra: Any) -> dict[str, Any]:
    """The row of a run in the table :func:`run` returns (no lookahead for a controller that does not use one);
    ``rel``: its relative cost, by metric name (``test/rel_error_vs_opt``)."""
    return {"run_id": run_id, "controller": job.name, "program": cfg.program.name,
            "lookahead": cfg.lookahead if uses_lookahead(job.controller_cfg) else pd.NA,
            **{k.removeprefix("test/"): v for k, v in rel.items()}, **extra,
            **{f"{k}_mean": v for k, v in means.items()}}
