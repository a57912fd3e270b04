"""MLflow, thinly: the store, the keys runs are found by, and what a run logs.

The embedded sqlite store takes parallel writers (creation under a file lock,
WAL, a busy timeout).  Runs are found by two keys: ``config_hash`` (the
resolved config and the contents of the files it reads: a FINISHED run of it
is reused) and ``baseline_key`` (everything OPT's test cost depends on: the
baseline of ``test/rel_error_vs_opt``).  :func:`started` opens a run with its
tags, params and config; a run whose block raises is marked FAILED.  The
pipeline that calls these is :mod:`lbcx.app`.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import logging
import os
import sqlite3
import subprocess
import tempfile
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

import mlflow
import numpy as np
import pandas as pd
from filelock import FileLock, Timeout
from omegaconf import DictConfig, OmegaConf
from sqlalchemy import event
from sqlalchemy.engine import Engine

from lbcx.inputs.fetch import file_sha256

log = logging.getLogger(__name__)

SUMMARY_KPIS = ("cost", "energy_kwh", "discomfort_kh", "peak_kw", "limit_excess_kwh", "time_per_day_s")


def kpi_metric(kpi: str) -> str:
    """The MLflow metric holding a per-day KPI's mean over the test days."""
    return "test/time_per_day_s" if kpi == "time_per_day_s" else f"test/{kpi}_mean"


def _flatten(d: Any, prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    if isinstance(d, dict):
        for k, v in d.items():
            out.update(_flatten(v, f"{prefix}{k}."))
    else:
        out[prefix[:-1]] = d
    return out


def git_commit() -> str:
    """The commit of the code that runs (a run's tag)."""
    try:
        return subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True, check=True,
                              cwd=Path(__file__).parent).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def file_digest(path: str | Path) -> str:
    """sha256 of a file's bytes (16 hex digits): what a run read, not what the file is called."""
    return file_sha256(path)[:16]


def input_digests(exogenous_sha256: str, controller: Mapping[str, Any]) -> dict[str, str]:
    """The contents of the files a run reads beyond the pinned upstream ones: the exogenous data
    (generated or the user's CSV) and any controller setting naming a file (replay's schedule).

    Part of the config hash, so an edited file is not taken for the finished run of its old contents,
    and two sites' files of the same name are two configs.
    """
    out = {"exogenous": exogenous_sha256[:16]}  # hashed once, when it was read
    for k, v in sorted(controller.items()):
        if isinstance(v, str) and ("/" in v or "." in v) and _is_file(v):  # a path, not a name like "cpu"
            out[f"controller.{k}"] = file_digest(v)
    return out


def _is_file(v: str) -> bool:
    try:
        return Path(v).is_file()
    except OSError:  # e.g. a long string setting: ENAMETOOLONG
        return False


def building_part(building: Mapping[str, Any]) -> dict[str, Any]:
    """The building config as hashed: ``model`` (a model file in place of the published one) by its
    contents, and left out when unset, so runs on the published model keep the keys they had."""
    out = dict(building)
    model = out.pop("model", None)
    if model is not None:
        out["model"] = file_digest(str(Path(str(model)).expanduser()))
    return out


def baseline_key(cfg: DictConfig, exogenous_sha256: str, test_days: list[pd.Timestamp]) -> str:
    """Hash of what OPT's test cost depends on: program, building and plant, data (the exogenous
    file's contents) and test days."""
    parts = {
        "program": OmegaConf.to_container(cfg.program, resolve=True),
        "building": building_part(OmegaConf.to_container(cfg.building, resolve=True)),
        "plant": OmegaConf.to_container(cfg.plant, resolve=True),
        "exogenous": exogenous_sha256[:16],
        "days": [d.strftime("%Y-%m-%d") for d in test_days],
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
    if "building" in parts:
        parts["building"] = building_part(parts["building"])
    if dict(parts.get("model") or {}).get("name") == "exact":  # the published model: keys as before the group
        parts.pop("model")
    trainer = dict(parts.get("trainer") or {})
    trainer.pop("resume_from", None)  # a resumed run computes what the interrupted one would have
    parts["trainer"] = trainer
    if isinstance(parts.get("controller"), dict):
        if "seed" not in parts["controller"]:  # a controller that takes no seed computes the same at every seed
            parts.pop("seed", None)
        parts["controller"] = {k: v for k, v in parts["controller"].items() if k not in ("progress", "trainer")}
    return hashlib.sha256(json.dumps(parts, sort_keys=True, default=str).encode()).hexdigest()[:16]


#: Config keys only a run's test depends on, or nothing it computes (an experiment's grid and seeds):
#: runs that differ in these alone train the same learner.
NOT_TRAINING = ("plant", "test_data", "condition", "baseline", "grid", "seeds", "overrides_by_controller")


def training_key(full: dict[str, Any], inputs: dict[str, str]) -> str:
    """Hash of what a learner's training and its choice of checkpoint depend on (tag ``training_key``):
    the run's :func:`config_hash` without what only its test depends on -- the plant (unless the model is
    identified from the plant's own operation), the test site and days, the condition, and the forecast
    unless ``forecast_in_training`` -- or nothing it computes."""
    from_plant = dict(full.get("model") or {}).get("name", "exact") != "exact"
    parts = {k: v for k, v in full.items() if k not in NOT_TRAINING or (k == "plant" and from_plant)}
    parts["days"] = {k: v for k, v in dict(parts.get("days") or {}).items() if k != "test"}
    if not full.get("forecast_in_training"):
        parts.pop("forecast", None)
    return config_hash(parts, {k: v for k, v in inputs.items() if k != "test_exogenous"})


def trained_run(key: str) -> str | None:
    """The newest FINISHED run of the active experiment with this :func:`training_key` that kept a best
    checkpoint (it trained, rather than loaded another run's), if any."""
    runs = mlflow.search_runs(filter_string=f"tags.training_key = '{key}' and attributes.status = 'FINISHED'",
                              order_by=["attributes.start_time DESC"])
    return next((str(r) for r in runs.get("run_id", []) if has_checkpoint(str(r), "checkpoints/best")), None)


def previous_runs(h: str) -> pd.DataFrame:
    """Runs of the active experiment with this config hash, newest first."""
    return mlflow.search_runs(filter_string=f"tags.config_hash = '{h}'", order_by=["attributes.start_time DESC"])


def absolute_store(uri: str, base: str | os.PathLike) -> str:
    """``uri`` with an embedded sqlite store's relative path made absolute against ``base`` (the folder
    the command was launched from); other stores as they are."""
    if not uri.startswith("sqlite:///"):
        return uri
    path = Path(uri.removeprefix("sqlite:///")).expanduser()
    return f"sqlite:///{path if path.is_absolute() else (Path(base) / path).resolve()}"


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


def experiment_tags(cfg: DictConfig) -> dict[str, str]:
    """An lbcx experiment's tags: MLflow's UI opens it on its runs table (an experiment of model
    development, not MLflow 3's GenAI pages), under a description of what its runs are."""
    return {"mlflow.experimentKind": "custom_model_development",
            "mlflow.note.content": f"lbcx: building-HVAC controllers on the five-zone small office under the "
                                   f"{cfg.program.name.upper()} demand-response program. One run per controller, "
                                   "lookahead K, seed and condition (the run name says which); "
                                   "test/rel_error_vs_opt is its cost on the test days over OPT's on the same "
                                   "days (on EnergyPlus test/rel_error_vs_native: over the building's own "
                                   "controls'). `make report` compares the cells with their intervals."}


def setup(cfg: DictConfig) -> None:
    """Open the store (created once, whoever comes first) and the run's experiment, tagged
    (:func:`experiment_tags`); artifacts of an embedded sqlite store live beside it (``runs/artifacts``)."""
    uri, name = cfg.mlflow.tracking_uri, cfg.mlflow.experiment
    init_store(uri)
    db = _sqlite_file(uri)
    tags = experiment_tags(cfg)
    if db is not None and mlflow.get_experiment_by_name(name) is None:
        with contextlib.suppress(mlflow.exceptions.MlflowException):  # created meanwhile by a parallel job
            mlflow.create_experiment(name, artifact_location=(db.parent / "artifacts" / name).as_uri(), tags=tags)
    experiment = mlflow.set_experiment(name)
    for k, v in tags.items():  # an experiment made by an older lbcx, or by another client
        if experiment.tags.get(k) != v:
            mlflow.MlflowClient().set_experiment_tag(experiment.experiment_id, k, v)


def rel_metric(reference: str) -> str:
    """The metric of a run's cost relative to ``reference``'s on the same days: ``test/rel_error_vs_opt``."""
    return f"test/rel_error_vs_{reference}"


def find_baseline(key: str, reference: str = "opt") -> float | None:
    """``test/cost_mean`` of the newest FINISHED run of ``reference`` (OPT) with this baseline key, if any."""
    runs = mlflow.search_runs(
        filter_string=f"tags.baseline_key = '{key}' and tags.controller = '{reference}' "
                      "and attributes.status = 'FINISHED'",
        order_by=["attributes.start_time DESC"], max_results=1,
    )
    if len(runs) == 0 or "metrics.test/cost_mean" not in runs:
        return None
    return float(runs["metrics.test/cost_mean"].iloc[0])


def interrupted_with_checkpoint(prev: pd.DataFrame, controller_cfg: DictConfig) -> str | None:
    """The newest FAILED or killed run of a learner that left a last checkpoint, if any."""
    trainer = controller_cfg.get("trainer")
    if not len(prev) or not isinstance(trainer, DictConfig) or "resume_from" not in trainer or trainer.resume_from:
        return None
    for _, r in prev.iterrows():
        if r["status"] in ("FAILED", "KILLED") and has_checkpoint(r["run_id"], "checkpoints/last"):
            return str(r["run_id"])
    return None


def has_run(run_id: str) -> bool:
    """Whether the store holds a run with this id."""
    try:
        mlflow.MlflowClient().get_run(run_id)
    except mlflow.exceptions.MlflowException:
        return False
    return True


def has_checkpoint(run_id: str, artifact: str) -> bool:
    """Whether the run logged a checkpoint ``folder/name`` (a file ``name.*`` or a folder ``name``)."""
    folder, name = artifact.split("/")
    return any(Path(a.path).name.split(".")[0] == name for a in mlflow.MlflowClient().list_artifacts(run_id, folder))


def mark_killed(run_id: str) -> None:
    """End a run that never ended itself (its process was killed) as KILLED."""
    mlflow.MlflowClient().set_terminated(run_id, "KILLED")


@contextlib.contextmanager
def started(run_name: str, tags: Mapping[str, Any], config: Mapping[str, Any]) -> Iterator[str]:
    """A new run of the active experiment with its tags, the config as params and ``config.yaml``;
    yields its id.  FINISHED when the block ends, FAILED when it raises."""
    with mlflow.start_run(run_name=run_name) as run:
        mlflow.set_tags(dict(tags))
        mlflow.log_params({k: str(v)[:500] for k, v in _flatten(dict(config)).items() if not k.startswith("hydra")})
        mlflow.log_text(OmegaConf.to_yaml(OmegaConf.create(dict(config))), "config.yaml")
        yield run.info.run_id


def log_metrics(metrics: Mapping[str, float]) -> None:
    """The finite ones of ``metrics`` on the active run (MLflow refuses NaN in some stores)."""
    mlflow.log_metrics({k: float(v) for k, v in metrics.items() if np.isfinite(v)})


def log_folder(folder: str | Path) -> None:
    """Every file of ``folder`` as an artifact of the active run."""
    mlflow.log_artifacts(str(folder), artifact_path=None)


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
