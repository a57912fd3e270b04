"""MLflow: one run per experiment job, its params, tags, metrics and artifacts.

A run that raises is marked FAILED (mlflow's ``start_run`` context does this
on any exception); only a run that completed is FINISHED.  The OPT baseline
of ``test/rel_error_vs_opt`` is looked up in the store by a key of everything
OPT depends on (program, building, data, test days); when missing it is
computed first as its own run.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import logging
import sqlite3
import subprocess
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import mlflow
import numpy as np
import pandas as pd
from filelock import FileLock, Timeout
from hydra.experimental.callback import Callback
from omegaconf import DictConfig, OmegaConf
from sqlalchemy import event
from sqlalchemy.engine import Engine

from lbcx.app import CONF_DIR, ConfigError, Experiment, build, evaluate
from lbcx.data.fetch import file_sha256
from lbcx.threads import use_threads

log = logging.getLogger(__name__)

SUMMARY_KPIS = ("cost", "energy_kwh", "discomfort_kh", "peak_kw", "limit_excess_kwh", "time_per_day_s")


def kpi_metric(kpi: str) -> str:
    """The MLflow metric holding a per-day KPI's mean over the test days."""
    return "test/time_per_day_s" if kpi == "time_per_day_s" else f"test/{kpi}_mean"


def _summary(run_id: str, name: str, cfg: DictConfig, rel: float, means: dict[str, float],
             **extra: Any) -> dict[str, Any]:
    """The row of a run in the table ``run`` returns."""
    return {"run_id": run_id, "controller": name, "program": cfg.program.name, "lookahead": cfg.lookahead,
            "rel_error_vs_opt": rel, **extra, **{f"{k}_mean": v for k, v in means.items()}}


def _flatten(d: Any, prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    if isinstance(d, dict):
        for k, v in d.items():
            out.update(_flatten(v, f"{prefix}{k}."))
    else:
        out[prefix[:-1]] = d
    return out


def _git_commit() -> str:
    try:
        return subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True, check=True,
                              cwd=Path(__file__).parent).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def file_digest(path: str | Path) -> str:
    """sha256 of a file's bytes (16 hex digits): what a run read, not what the file is called."""
    return file_sha256(path)[:16]


def input_digests(exp: Experiment, controller: dict[str, Any]) -> dict[str, str]:
    """The contents of the files a run reads beyond the pinned upstream ones: the exogenous data
    (generated or the user's CSV) and any controller setting naming a file (replay's schedule).

    Part of the config hash, so an edited file is not taken for the finished run of its old contents,
    and two sites' files of the same name are two configs.
    """
    out = {"exogenous": exp.inputs.exogenous_sha256[:16]}  # hashed once, when it was read
    for k, v in sorted(controller.items()):
        if isinstance(v, str) and ("/" in v or "." in v) and _is_file(v):  # a path, not a name like "cpu"
            out[f"controller.{k}"] = file_digest(v)
    return out


def _is_file(v: str) -> bool:
    try:
        return Path(v).is_file()
    except OSError:  # e.g. a long string setting: ENAMETOOLONG
        return False


def baseline_key(cfg: DictConfig, exp: Experiment) -> str:
    """Hash of what OPT's test cost depends on: program, building, data (the exogenous file's
    contents) and test days."""
    parts = {
        "program": OmegaConf.to_container(cfg.program, resolve=True),
        "building": OmegaConf.to_container(cfg.building, resolve=True),
        "exogenous": exp.inputs.exogenous_sha256[:16],
        "days": [d.strftime("%Y-%m-%d") for d in exp.test_days],
        "window": [cfg.days.start_step, cfg.days.n_steps],
    }
    return hashlib.sha256(json.dumps(parts, sort_keys=True, default=str).encode()).hexdigest()[:16]


#: Keys that change how a run is carried out or where it is logged, not what it computes.
UNHASHED = ("progress", "force", "workers", "threads", "mlflow", "hydra")


def config_hash(full: dict[str, Any], inputs: dict[str, str] | None = None) -> str:
    """Hash of the resolved config that determines a run's results, with the digests of the files it
    reads (:func:`input_digests`; tag ``config_hash``)."""
    parts = {k: v for k, v in full.items() if k not in UNHASHED}
    if inputs:
        parts["inputs"] = inputs
    parts["data"] = {k: v for k, v in dict(parts.get("data", {})).items() if k != "dir"}
    trainer = dict(parts.get("trainer") or {})
    trainer.pop("resume_from", None)  # a resumed run computes what the interrupted one would have
    parts["trainer"] = trainer
    if isinstance(parts.get("controller"), dict):
        parts["controller"] = {k: v for k, v in parts["controller"].items() if k not in ("progress", "trainer")}
    return hashlib.sha256(json.dumps(parts, sort_keys=True, default=str).encode()).hexdigest()[:16]


def previous_runs(h: str) -> pd.DataFrame:
    """Runs of the active experiment with this config hash, newest first."""
    return mlflow.search_runs(filter_string=f"tags.config_hash = '{h}'", order_by=["attributes.start_time DESC"])


def _sqlite_file(uri: str) -> Path | None:
    """The database file of an embedded sqlite store, its folder created; None for other stores."""
    if not uri.startswith("sqlite:///"):
        return None
    path = Path(uri.removeprefix("sqlite:///")).expanduser().resolve()
    path.parent.mkdir(parents=True, exist_ok=True)  # before first use: sqlite creates only the file
    return path


#: How long a writer waits for another one's lock on an embedded store before it fails.
SQLITE_BUSY_TIMEOUT_S = 300


@event.listens_for(Engine, "connect")
def _sqlite_busy_timeout(dbapi_con: Any, _record: Any) -> None:
    """Every sqlite connection waits for another process's write lock instead of failing after 5 s.

    With WAL journaling and pysqlite's transactions (which begin at the first write, not the first
    read) a writer never holds a stale read snapshot, so concurrent runs queue on this timeout.
    """
    if isinstance(dbapi_con, sqlite3.Connection):
        dbapi_con.execute(f"PRAGMA busy_timeout = {SQLITE_BUSY_TIMEOUT_S * 1000}")


def store_lock(uri: str, name: str) -> FileLock:
    """A lock shared by the processes of this machine that use store ``uri``: beside an embedded store's
    file, else in the temporary folder, keyed on the store's address."""
    db = _sqlite_file(uri)
    folder = db.parent / ".locks" if db is not None else Path(tempfile.gettempdir()) / "lbcx-locks"
    folder.mkdir(parents=True, exist_ok=True)
    tag = db.name if db is not None else hashlib.sha256(uri.encode()).hexdigest()[:16]
    return FileLock(folder / f"{tag}.{name}.lock")


def init_store(uri: str) -> None:
    """Create the store and run MLflow's schema migrations, one process at a time.

    Processes that open a brand-new store together race on the migrations (``duplicate column
    name``, alembic's ``expected to match one row``), so creation holds the store's lock; a process
    that gets it after another sees the tables made and only checks them.  WAL journaling lets
    readers and one writer proceed together; it is a property of the file, set once here.
    """
    mlflow.set_tracking_uri(uri)
    with store_lock(uri, "init"):
        if (path := _sqlite_file(uri)) is not None:
            with contextlib.closing(sqlite3.connect(path, timeout=SQLITE_BUSY_TIMEOUT_S)) as con:
                con.execute("PRAGMA journal_mode=WAL")
        mlflow.MlflowClient().search_experiments(max_results=1)


class StoreInit(Callback):
    """Hydra callback: initialise the MLflow store before a multirun launches its jobs."""

    def on_multirun_start(self, config: DictConfig, **kwargs: Any) -> None:
        init_store(str(config.mlflow.tracking_uri))


def setup(cfg: DictConfig) -> None:
    """Open the store (created once, whoever comes first); artifacts of an embedded sqlite store live
    beside it (``runs/artifacts``)."""
    uri, name = cfg.mlflow.tracking_uri, cfg.mlflow.experiment
    init_store(uri)
    db = _sqlite_file(uri)
    if db is not None and mlflow.get_experiment_by_name(name) is None:
        with contextlib.suppress(mlflow.exceptions.MlflowException):  # created meanwhile by a parallel job
            mlflow.create_experiment(name, artifact_location=(db.parent / "artifacts" / name).as_uri())
    mlflow.set_experiment(name)


def find_baseline(key: str) -> float | None:
    """``test/cost_mean`` of the newest FINISHED OPT run with this baseline key, if any."""
    runs = mlflow.search_runs(
        filter_string=f"tags.baseline_key = '{key}' and tags.controller = 'opt' and attributes.status = 'FINISHED'",
        order_by=["attributes.start_time DESC"], max_results=1,
    )
    if len(runs) == 0 or "metrics.test/cost_mean" not in runs:
        return None
    return float(runs["metrics.test/cost_mean"].iloc[0])


def plot_day(traj: pd.DataFrame, date: str, path: Path, title: str) -> None:
    """Zone temperatures with the comfort band, controls, and power of one day."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import seaborn as sns

    day = traj[traj["date"] == date].copy()
    day["hour"] = day["step"] / 12.0
    sns.set_theme(style="whitegrid")
    fig, axes = plt.subplots(1, 3, figsize=(16, 4.2))
    temps = day.melt(id_vars="hour", value_vars=[f"T_{z}" for z in range(1, 6)], var_name="zone",
                     value_name="T")
    sns.lineplot(temps, x="hour", y="T", hue="zone", ax=axes[0])
    axes[0].fill_between(day["hour"], day["band_lo"], day["band_hi"], color="green", alpha=0.1,
                         label="comfort band")
    axes[0].set(ylabel="zone temperature (C)", title="temperatures")
    flows = day.melt(id_vars="hour", value_vars=[f"m_{z}" for z in range(1, 6)], var_name="flow",
                     value_name="kg/s")
    sns.lineplot(flows, x="hour", y="kg/s", hue="flow", ax=axes[1])
    ax2 = axes[1].twinx()
    ax2.plot(day["hour"], day["T_supply"], color="black", ls="--", label="T_supply")
    ax2.set_ylabel("supply air (C)")
    ax2.grid(False)
    axes[1].set(title="controls")
    power = day.melt(id_vars="hour", value_vars=["p_chiller", "p_fan", "p_total"], var_name="power",
                     value_name="kW")
    sns.lineplot(power, x="hour", y="kW", hue="power", ax=axes[2])
    if "limit" in day:
        axes[2].plot(day["hour"], day["limit"], color="red", ls=":", label="limit")
    axes[2].set(title="power")
    for ax in axes:
        ax.set_xlabel("hour of day")
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def solver_metrics(stats: list[dict[str, Any]] | None) -> dict[str, float]:
    """Solve counts and times of optimisation-based controllers (empty for the others)."""
    if not stats:
        return {}
    st = pd.DataFrame(stats)
    out = {"test/solver_failures": float((~st["success"].astype(bool)).sum()), "test/solves": float(len(st))}
    if "solve_s" in st:
        out["test/solve_s_median"] = float(st["solve_s"].median())
        out["test/solve_s_p95"] = float(st["solve_s"].quantile(0.95))
    if "iterations" in st:
        out["test/iterations_median"] = float(st["iterations"].median())
    return out


def run_controller(exp: Experiment, controller_cfg: DictConfig, key: str,
                   baseline: float | None) -> dict[str, Any]:
    """One tracked run: train (learners), test, log everything; returns the summary row."""
    cfg = exp.cfg
    name = controller_cfg.name
    full = OmegaConf.to_container(cfg, resolve=True)
    full["controller"] = OmegaConf.to_container(controller_cfg, resolve=True)
    run_name = f"{name}-{cfg.program.name}-K{cfg.lookahead}"
    inputs = input_digests(exp, full["controller"])
    h = config_hash(full, inputs)
    prev = previous_runs(h)
    done = prev[prev["status"] == "FINISHED"] if len(prev) else prev
    if len(done) and not cfg.force:
        r = done.iloc[0]
        log.info("%s: already FINISHED in the store with the same config (run %s); skipping (force=true re-runs)",
                 run_name, r["run_id"])
        means = {k: r.get(f"metrics.{kpi_metric(k)}", float("nan")) for k in SUMMARY_KPIS}
        return _summary(r["run_id"], name, cfg, r.get("metrics.test/rel_error_vs_opt", float("nan")), means,
                        skipped=True)
    resume = _interrupted_with_checkpoint(prev, controller_cfg)
    if resume is not None:
        log.info("%s: resuming the interrupted run %s from its last checkpoint", run_name, resume)
        if prev.set_index("run_id").loc[resume, "status"] == "RUNNING":  # killed: it never ended itself
            mlflow.MlflowClient().set_terminated(resume, "KILLED")
        controller_cfg = OmegaConf.merge(controller_cfg, {"trainer": {"resume_from": resume}})
        full["controller"]["trainer"]["resume_from"] = resume
    with mlflow.start_run(run_name=run_name) as run:
        mlflow.set_tags({"controller": name, "program": cfg.program.name, "lookahead": cfg.lookahead,
                         "git_commit": _git_commit(), "baseline_key": key, "seed": cfg.seed, "config_hash": h,
                         **{f"input_sha256.{k}": v for k, v in inputs.items()}})
        params = {k: str(v)[:500] for k, v in _flatten(full).items() if not k.startswith("hydra")}
        mlflow.log_params(params)
        mlflow.log_text(OmegaConf.to_yaml(OmegaConf.create(full)), "config.yaml")
        controller = exp.controller(controller_cfg)
        tic = time.perf_counter()
        if hasattr(controller, "fit"):
            controller.fit(exp.scenario("train"), mlflow, val=exp.scenario("test"))
        train_s = time.perf_counter() - tic
        try:
            rollout, daily = evaluate(exp, controller, exp.scenario("test"))
        finally:
            if hasattr(controller, "close"):  # release training resources (e.g. RLlib's actors)
                controller.close()
        means = {k: float(daily[k].mean()) for k in SUMMARY_KPIS}
        ref = means["cost"] if name == "opt" else baseline
        rel = (means["cost"] - ref) / ref if ref else float("nan")
        daily["rel_error_vs_opt"] = rel
        metrics = {
            **{kpi_metric(k): v for k, v in means.items()},
            "test/rel_error_vs_opt": rel,
            "train/time_s": train_s,
            "test/wall_per_day_s": rollout.wall_s / len(daily),
            **solver_metrics(getattr(controller, "stats", None)),
        }
        mlflow.log_metrics({k: v for k, v in metrics.items() if np.isfinite(v)})
        traj = rollout.trajectories()
        hottest = daily.loc[daily["mean_T_oa"].idxmax(), "date"]
        with tempfile.TemporaryDirectory() as tmp:
            tmp_path = Path(tmp)
            daily.to_csv(tmp_path / "daily.csv", index=False)
            traj.to_parquet(tmp_path / "trajectories.parquet", index=False)
            hot_cost = daily.set_index("date").loc[hottest, "cost"]
            plot_day(traj, hottest, tmp_path / "hottest_day.png",
                     f"{run_name} on the hottest test day {hottest} (cost {hot_cost:.1f})")
            if getattr(controller, "stats", None):
                pd.DataFrame(controller.stats).to_csv(tmp_path / "solver_stats.csv", index=False)
            mlflow.log_artifacts(tmp, artifact_path=None)
        return _summary(run.info.run_id, name, cfg, rel, means)


def _interrupted_with_checkpoint(prev: pd.DataFrame, controller_cfg: DictConfig) -> str | None:
    """The newest FAILED or killed run of a learner that left a last checkpoint, if any."""
    trainer = controller_cfg.get("trainer")
    if not len(prev) or not isinstance(trainer, DictConfig) or "resume_from" not in trainer or trainer.resume_from:
        return None
    for _, r in prev.iterrows():
        if r["status"] in ("FAILED", "KILLED", "RUNNING"):
            arts = {a.path for a in mlflow.MlflowClient().list_artifacts(r["run_id"], "checkpoints")}
            if any(p.startswith("checkpoints/last") for p in arts):
                return str(r["run_id"])
    return None


def in_grid(cfg: DictConfig) -> bool:
    """Whether this (controller, lookahead) belongs to the experiment's grid (always, without a grid)."""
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


def run(cfg: DictConfig) -> pd.DataFrame:
    """The app: validate, load, compute the OPT baseline if missing, run the controller."""
    if not in_grid(cfg):
        log.info("%s with lookahead=%s is not in this experiment's grid: skipped", cfg.controller.name, cfg.lookahead)
        return pd.DataFrame(columns=["run_id", "controller", "program", "lookahead"])
    cfg = with_controller_overrides(cfg)
    exp = build(cfg)
    use_threads(cfg.threads)
    setup(cfg)
    preflight(exp)
    key = baseline_key(cfg, exp)
    # One OPT per baseline key, whoever needs it first: concurrent runs of the same setting wait for it.
    with held(store_lock(cfg.mlflow.tracking_uri, f"baseline-{key}"), "the OPT baseline another run computes"):
        baseline = find_baseline(key)
        if baseline is None and cfg.controller.name == "opt":  # this run is the baseline the others wait for
            return pd.DataFrame([run_controller(exp, cfg.controller, key, None)])
        rows = []
        if baseline is None and cfg.baseline:
            opt_cfg = OmegaConf.load(CONF_DIR / "controller" / "opt.yaml")
            opt_cfg.pop("defaults", None)
            opt_cfg.progress = cfg.progress
            log.info("no OPT baseline for this program/data/days in the store: computing it first")
            rows.append(run_controller(exp, opt_cfg, key, None))
            baseline = rows[-1]["cost_mean"]
    rows.append(run_controller(exp, cfg.controller, key, baseline))
    return pd.DataFrame(rows)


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
    client = mlflow.MlflowClient()
    for (group, key), artifact in RUN_ID_KEYS.items():
        node = cfg.controller if group == "controller" else cfg.controller.get("trainer")
        run_id = node.get(key) if isinstance(node, DictConfig) else None
        if not run_id:
            continue
        try:
            client.get_run(str(run_id))
        except mlflow.exceptions.MlflowException as err:
            raise ConfigError(f"{group}.{key}={run_id}: no such run in {cfg.mlflow.tracking_uri}") from err
        folder, name = artifact.split("/")
        if not any(Path(a.path).name.startswith(name) for a in client.list_artifacts(str(run_id), folder)):
            raise ConfigError(f"{group}.{key}={run_id}: the run has no {artifact} checkpoint (it trained no "
                              "learner, or died before its first checkpoint)")


@contextlib.contextmanager
def held(lock: FileLock, what: str) -> Iterator[None]:
    """Hold ``lock``, saying so when another process has it."""
    try:
        lock.acquire(timeout=0)
    except Timeout:
        log.info("waiting for %s", what)
        lock.acquire()
    try:
        yield
    finally:
        lock.release()
