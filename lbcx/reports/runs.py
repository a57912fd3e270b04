"""The store's finished runs as tables, for the reports: which runs count, and each cell's error over seeds.

* :func:`load_runs`: the paper's setting (perfect forecasts, the model as the plant, the training
  site), one run per (program, controller, lookahead, seed);
* :func:`load_condition_runs`: the robustness conditions (``conf/condition``, tag ``condition``), one
  run per (condition, plant seed, program, controller, lookahead, seed), with each condition's family
  and severity;
* :func:`table_rel_error`: per cell, the error vs OPT as the mean and 95% interval over its seeds.

Runs that would mislead a table are left out and named (``runs.attrs["left_out"]``), never dropped
silently.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from pathlib import Path

import mlflow
import numpy as np
import pandas as pd

from lbcx.reports.facts import run_facts
from lbcx.reports.stats import fmt, seed_interval

#: The DR programs, in the order the reports show them.
PROGRAMS = ("tou", "rtp", "pc")


@contextlib.contextmanager
def _reading(store: str) -> Iterator[None]:
    """Inside the block MLflow's fluent API reads ``store``; the tracking URI before it is restored after."""
    before = mlflow.get_tracking_uri()
    mlflow.set_tracking_uri(store)
    try:
        yield
    finally:
        mlflow.set_tracking_uri(before)


def check_store(store: str, option: str = "--store") -> None:
    """A sqlite store that is not there is a typo: MLflow would create it empty, and the report say nothing."""
    if store.startswith("sqlite:///") and not Path(store.removeprefix("sqlite:///")).is_file():
        raise FileNotFoundError(f"{option} {store}: no such file (a new, empty store would report nothing)")


def finished_runs(store: str) -> tuple[pd.DataFrame, list[str]]:
    """Every FINISHED run of the ``lbcx-*`` experiments, newest first, with columns ``controller``,
    ``program``, ``lookahead`` (<NA> for a controller whose class does not use one, :mod:`lbcx.reports.facts`),
    ``seed`` and ``store`` (where its
    metric histories and artifacts are fetched from: :func:`artifact`); learner runs that chose their
    checkpoint on the test days are left out, and the note naming them returned.  MLflow's tracking URI
    is left as it was."""
    check_store(store)
    with _reading(store):
        exps = [e.experiment_id for e in mlflow.search_experiments() if e.name.startswith("lbcx-")]
        runs = mlflow.search_runs(experiment_ids=exps, filter_string="attributes.status = 'FINISHED'",
                                  order_by=["attributes.start_time DESC"]) if exps else pd.DataFrame()
    if runs.empty:
        return runs, []
    runs = runs.rename(columns={"tags.controller": "controller", "tags.program": "program"})
    runs, left_out = _without_test_selected(runs)
    k_free = pd.Series([not f.uses_lookahead for f in run_facts(runs)], index=runs.index)
    runs["lookahead"] = runs["tags.lookahead"].astype(int).astype("Int64").mask(k_free)
    runs["seed"] = runs["tags.seed"].fillna(0).astype(int) if "tags.seed" in runs else 0
    runs["store"] = store
    return runs, left_out


def artifact(run_id: str, store: str, path: str) -> str:
    """A local copy of the artifact ``path`` of run ``run_id``, fetched from its ``store``."""
    return mlflow.artifacts.download_artifacts(run_id=run_id, artifact_path=path, tracking_uri=store)


def load_runs(store: str) -> pd.DataFrame:
    """Newest FINISHED run per (program, controller, lookahead, seed) in every ``lbcx-*`` experiment, of one
    setting per program: the building, data and days (tag ``baseline_key``) with the most
    (controller, lookahead) cells, ties to the newest.  A one-day run on another site beside the paper
    grid (with the OPT run it brings along, which is newer than the grid's) is left out, and said to
    be (``runs.attrs["left_out"]``), rather than mixed into its tables; so are the runs under a
    robustness condition (:func:`load_condition_runs` has those).

    Column ``lookahead`` is <NA> for the controllers that do not use one: each is one cell per setting, its
    newest run, whatever K it was launched with (tag ``lookahead``: OPT computed as the baseline of
    ``python run.py`` carries the default K=12, parallel jobs of a grid may each have computed one).
    """
    runs, left_out = finished_runs(store)
    if runs.empty:
        return runs
    runs, other = _paper_setting_only(runs)
    runs, keys = _one_setting(runs, ["program"])
    out = runs.drop_duplicates(["program", "controller", "lookahead", "seed"]).reset_index(drop=True)
    out.attrs["left_out"] = left_out + other + keys
    return out


def load_condition_runs(store: str) -> pd.DataFrame:
    """Newest FINISHED run per (condition, plant seed, program, controller, lookahead, seed), one setting
    per condition, program and plant seed as :func:`load_runs` chooses it.  A perturbed plant's seed is a
    building of its own (``plant_seed``, <NA> for the nominal plant); a learner trained with domain
    randomisation, or a controller given an identified or oracle model, is a cell of its own (its
    controller named with :func:`variant`'s suffix).  Columns ``condition`` (tag ``condition``;
    runs without one are ``perfect``), ``family`` (``forecast``, ``plant`` or ``climate``: what the
    condition changes; ``perfect`` for none) and ``severity`` (the order within a family: the
    forecast's temperature error in K, persistence after every noise level; the plant's dynamics
    mismatch; 1 for another test site; 0 for perfect).  Runs whose settings are not their condition's
    (a noisy forecast under the default tag ``perfect``, or a condition run with other scales than its
    newest run) are left out and named.  Runs on a perturbed plant whose sensors are noisy
    (``plant.sensor_k``) are a condition of their own, named after both (``mismatch_mid + sensors 0.2 K``),
    with their own OPT runs, in the family ``sensors`` (severity: the plant's mismatch)."""
    runs, _ = finished_runs(store)  # the runs that chose on test days are named by load_runs
    if runs.empty:
        return runs
    forecast, plant = _param(runs, "forecast.name", "perfect"), _param(runs, "plant.name", "nominal")
    site = _param(runs, "test_data.name", "")
    runs["condition"] = runs["tags.condition"].fillna("perfect") if "tags.condition" in runs else "perfect"
    sensor = pd.to_numeric(_param(runs, "plant.sensor_k", "0"), errors="coerce").fillna(0.0)
    noisy = (plant != "nominal") & (sensor > 0)
    runs["family"] = np.select([forecast != "perfect", noisy, plant != "nominal", site != ""],
                               ["forecast", "sensors", "plant", "climate"], "perfect")
    noise = pd.to_numeric(_param(runs, "forecast.temp_k", "nan"), errors="coerce")
    mismatch = pd.to_numeric(_param(runs, "plant.dynamics", "nan"), errors="coerce")
    runs["severity"] = np.select([forecast == "persistence", forecast != "perfect", plant != "nominal", site != ""],
                                 [np.inf, noise, mismatch, 1.0], 0.0)
    why = "run(s) whose forecast, plant or test site is not their tag condition's (give them +condition=...)"
    runs, mixed = _left_out(runs, (runs["condition"] == "perfect") & (runs["family"] != "perfect"), why)
    sensors = runs["family"] == "sensors"
    if sensors.any():
        named = sensor[runs.index][sensors].map(lambda k: f" + sensors {k:g} K")
        runs.loc[sensors, "condition"] = runs.loc[sensors, "condition"] + named
    newest = runs.groupby("condition")[["family", "severity"]].transform("first")  # newest first
    other = (runs["family"] != newest["family"]) | (runs["severity"].fillna(-1) != newest["severity"].fillna(-1))
    runs, more = _left_out(runs, other, why)
    mixed += more
    runs["plant_seed"] = pd.to_numeric(_param(runs, "plant.seed", "nan"), errors="coerce").astype("Int64")
    runs["controller"] = runs["controller"] + variant(runs)
    runs, keys = _one_setting(runs, ["condition", "program", "plant_seed"])
    out = runs.drop_duplicates(["condition", "plant_seed", "program", "controller", "lookahead", "seed"])
    out = out.reset_index(drop=True)
    out.attrs["left_out"] = mixed + keys
    return out


#: The trainer keys of domain randomisation (lbcx.learning.trainers.DPCTrainer): a run with one > 0 is its own cell.
RANDOMIZE = ("trainer.randomize_dynamics", "trainer.randomize_gains", "trainer.randomize_T0_k")


def variant(runs: pd.DataFrame) -> pd.Series:
    """What makes a run its own cell beside the controller's name: ``+dr`` for a learner trained with domain
    randomisation, ``@<model>`` for a controller given a model other than the exact one (``model`` group) that
    needs one (not ``model_free``: OPT plans on the plant itself)."""
    dr = pd.concat([pd.to_numeric(_param(runs, k, "0"), errors="coerce").fillna(0) > 0 for k in RANDOMIZE], axis=1)
    model = _param(runs, "model.name", "exact")
    needs_model = pd.Series([not f.model_free for f in run_facts(runs)], index=runs.index)
    by_model = needs_model & (model != "exact")
    return (pd.Series(np.where(dr.any(axis=1), "+dr", ""), index=runs.index)
            + pd.Series(np.where(by_model, "@" + model, ""), index=runs.index))


def _one_setting(runs: pd.DataFrame, by: list[str]) -> tuple[pd.DataFrame, list[str]]:
    """Per group of ``by``, the runs of the baseline key with the most (controller, lookahead) cells (ties
    to the newest); the others left out and named."""
    key = runs["tags.baseline_key"] if "tags.baseline_key" in runs else pd.Series("", index=runs.index)
    keep = pd.Series(True, index=runs.index)
    notes = []
    for group, grp in runs.groupby(by, sort=True, dropna=False):  # newest first within each group
        cells = grp.assign(key=key[grp.index]).drop_duplicates(["key", "controller", "lookahead"])
        counts = cells["key"].value_counts(sort=False)  # keys in order of first (newest) appearance
        ref = counts.index[int(np.argmax(counts.to_numpy()))]
        other = grp.index[key[grp.index] != ref]
        keep[other] = False
        if len(other):
            name = "/".join(str(g) for g in (group if isinstance(group, tuple) else (group,)))
            notes.append(f"{name}: {len(other)} finished run(s) of another building, data or days than the "
                         f"{counts[ref]} cells of baseline_key {ref}: {', '.join(runs.loc[other, 'run_id'])}")
    return runs[keep], notes


def _left_out(runs: pd.DataFrame, mask: pd.Series, why: str) -> tuple[pd.DataFrame, list[str]]:
    """``runs`` without those of ``mask``, and a note naming them (none when there are none)."""
    out = runs.index[mask]
    if not len(out):
        return runs, []
    return runs.drop(index=out), [f"{len(out)} {why}: {', '.join(runs.loc[out, 'run_id'])}"]


def markdown(df: pd.DataFrame) -> str:
    """A table as Markdown, numbers to 4 significant digits, missing values blank."""
    return df.astype(object).where(df.notna(), None).to_markdown(index=False, floatfmt=".4g", missingval="") + "\n"


def _param(runs: pd.DataFrame, name: str, default: str) -> pd.Series:
    col = f"params.{name}"
    return runs[col].fillna(default) if col in runs else pd.Series(default, index=runs.index)


def _without_test_selected(runs: pd.DataFrame) -> tuple[pd.DataFrame, list[str]]:
    """Leave out learner runs that validated on their test days (made before the validation split:
    a learning curve, ``val/cost_mean``, but no tag ``val_days``), and say so."""
    validated = metric(runs, "val/cost_mean").notna()
    tagged = runs["tags.val_days"].notna() if "tags.val_days" in runs else pd.Series(False, index=runs.index)
    return _left_out(runs, validated & ~tagged,
                     "learner run(s) that chose their checkpoint on the test days (before days.val)")


def _paper_setting_only(runs: pd.DataFrame) -> tuple[pd.DataFrame, list[str]]:
    """Leave out runs under a robustness condition (a forecast other than perfect, a plant other than the
    model, another test site): the paper's tables compare controllers with perfect information on the
    model, and such a run shares its cell and its baseline with the paper's.  Say so."""
    other = ((_param(runs, "forecast.name", "perfect") != "perfect")
             | (_param(runs, "plant.name", "nominal") != "nominal") | (_param(runs, "test_data.name", "") != ""))
    return _left_out(runs, other, "run(s) under a robustness condition (forecast, plant or test site other than "
                                  "the paper's; tag condition), in the robustness section instead")


def metric(runs: pd.DataFrame, name: str) -> pd.Series:
    col = f"metrics.{name}"
    return runs[col] if col in runs else pd.Series(np.nan, index=runs.index)


def table_rel_error(runs: pd.DataFrame) -> pd.DataFrame:
    """Relative error vs OPT per program, controller and lookahead (Figure 7's numbers): the mean over
    the cell's seeds, its 95% interval (``rel_low``, ``rel_high``; none for one seed), ``seeds`` and each
    seed's error (``rel_by_seed``, comma-separated in the order of the seeds, ``nan`` for a run without one);
    ``run_id`` is the newest seed's run, ``run_ids`` all of them in the same order, ``store`` the store
    they are in."""
    per_run = runs[["program", "controller", "lookahead", "seed", "run_id", "store"]].assign(
        rel=metric(runs, "test/rel_error_vs_opt").to_numpy(), cost=metric(runs, "test/cost_mean").to_numpy(),
        tpd=metric(runs, "test/time_per_day_s").to_numpy())
    rows = []
    for (prog, ctrl, k), g in per_run.groupby(["program", "controller", "lookahead"], dropna=False, sort=True):
        mean, low, high, n = seed_interval(g["rel"])
        by_seed = g.sort_values("seed", kind="stable")  # g itself is newest first
        rows.append({"program": prog, "controller": ctrl, "lookahead": k, "rel_error_vs_opt": mean,
                     "rel_low": low, "rel_high": high, "seeds": n,
                     "rel_by_seed": ",".join(f"{v:.6g}" for v in by_seed["rel"]),
                     "rel_error (95% CI over seeds)": fmt(mean, low, high, 4), "cost_mean": g["cost"].mean(),
                     "time_per_day_s": g["tpd"].mean(), "run_id": g["run_id"].iloc[0],
                     "run_ids": ",".join(by_seed["run_id"]), "store": g["store"].iloc[0]})
    out = pd.DataFrame(rows, columns=["program", "controller", "lookahead", "rel_error_vs_opt", "rel_low", "rel_high",
                                      "seeds", "rel_by_seed", "rel_error (95% CI over seeds)", "cost_mean",
                                      "time_per_day_s", "run_id", "run_ids", "store"])
    out["lookahead"] = out["lookahead"].astype("Int64")
    return out.reset_index(drop=True)
