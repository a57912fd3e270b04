"""What a run logs, written once: what every run logs, and what each kind of controller adds.

README's "What a run logs" names the same (``tests/test_logging.py`` checks the two against each other
and a run of every kind against this), and the app checks each run it logs against it
(:func:`missing`), so a run that logs less says so in the job's log.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from lbcx.tracking import SUMMARY_KPIS, kpi_metric


@dataclass(frozen=True)
class Logged:
    """Names a run logs: tags, metrics and artifact paths (a path ending in ``/`` is a folder's prefix)."""

    tags: tuple[str, ...] = ()
    metrics: tuple[str, ...] = ()
    artifacts: tuple[str, ...] = ()

    def __or__(self, other: Logged) -> Logged:
        return Logged(self.tags + other.tags, self.metrics + other.metrics, self.artifacts + other.artifacts)

    def without(self, *names: str) -> Logged:
        keep = lambda group: tuple(n for n in group if n not in names)  # noqa: E731
        return Logged(keep(self.tags), keep(self.metrics), keep(self.artifacts))


#: The relative cost of every run on the ROM plant (unless ``baseline=false``): over OPT's on the same days.
REL_ERROR = "test/rel_error_vs_opt"
#: Every run: its cell and provenance, its test KPIs (the relative cost on EnergyPlus is
#: ``test/rel_error_vs_native``), its tables, trajectories and figure.
EVERY_RUN = Logged(
    tags=("controller", "program", "lookahead", "seed", "condition", "git_commit", "baseline_key", "config_hash"),
    metrics=(*(kpi_metric(k) for k in SUMMARY_KPIS), REL_ERROR, "test/wall_per_day_s"),
    artifacts=("config.yaml", "daily.csv", "trajectories.parquet", "hottest_day.png"))
#: A controller that trains on the training days (it has ``fit``: RBC's schedule search, the learners).
TRAINS = Logged(tags=("val_days", "training_key"), metrics=("train/time_s",))
#: A learner that trained (rather than loaded another run's checkpoint): its curves, memory and checkpoints.
LEARNS = Logged(metrics=("train/cost_mean", "val/cost_mean", "train/wall_s", "train/peak_rss_gb"),
                artifacts=("checkpoints/",))
#: An optimisation-based controller (it keeps solver ``stats``): one row per solve and their summary.
SOLVES = Logged(metrics=("test/solver_failures", "test/solves", "test/solve_s_median", "test/solve_s_p95"),
                artifacts=("solver_stats.csv",))
#: Logged where they apply, beyond the kinds above: the input files' digests, the solver's iterations where
#: it reports them, RLC's env steps, the run whose training a run reused.
WHERE_THEY_APPLY = Logged(tags=("input_sha256.*", "trained_by"),
                          metrics=("test/iterations_median", "train/env_steps", "test/rel_error_vs_native"))


def expected(trains: bool, learns: bool, solves: bool) -> Logged:
    """What a run of a controller of that kind logs."""
    out = EVERY_RUN
    for kind, applies in ((TRAINS, trains), (LEARNS, learns), (SOLVES, solves)):
        if applies:
            out = out | kind
    return out


def of(controller: Any, learner: bool, trained: bool, relative: str | None) -> Logged:
    """What the run of ``controller`` logs: ``learner`` its fact, ``trained`` whether it trained this run,
    ``relative`` the metric of its cost relative to the plant's reference (``test/rel_error_vs_opt``; on
    EnergyPlus ``test/rel_error_vs_native``), None without a reference's cost to compare with."""
    out = expected(hasattr(controller, "fit"), learner and trained, bool(getattr(controller, "stats", None)))
    out = out.without(REL_ERROR)
    return out if relative is None else out | Logged(metrics=(relative,))


def missing(run_id: str, logged: Logged) -> list[str]:
    """The names of ``logged`` that run ``run_id`` of the active store lacks."""
    import mlflow

    client = mlflow.MlflowClient()
    data = client.get_run(run_id).data
    paths = [a.path + ("/" if a.is_dir else "") for a in client.list_artifacts(run_id)]
    return ([f"tag {t}" for t in logged.tags if t not in data.tags]
            + [f"metric {m}" for m in logged.metrics if m not in data.metrics]
            + [f"artifact {a}" for a in logged.artifacts if not any(p.startswith(a) for p in paths)])
