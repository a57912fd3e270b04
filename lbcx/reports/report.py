"""The report: every table and figure of the store's runs, with a line of context each, in ``index.md``
(:func:`report`), or the same for publishing, saying what made it (:func:`results`)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from lbcx.reports import robustness
from lbcx.reports.figures import figures
from lbcx.reports.paper_tables import missing_runs, tables
from lbcx.reports.runs import load_condition_runs, load_runs

#: The line of context ``index.md`` gives each table and figure (Figures 9-11 and the wins: :func:`report`).
CONTEXT = {
    "table2_time.md": "Training (total) and test (per day) seconds, ours beside the paper's Table 2.",
    "wall_time.md": "How long the reported runs took, per controller (each run from its start to its end; a "
                    "run that loaded another's training, or resumed an interrupted one, counts its own time).",
    "rel_error.md": "Relative error of the mean test cost vs OPT, per program, controller and lookahead.",
    "best_of_kind.md": "Each controller at its best lookahead, per program (Figure 8's numbers).",
    "comparisons.md": "Each cell against OPT, MPC at the same K and (MPC-CL) MPC-48: the relative difference of "
                      "the mean daily cost (negative: cheaper), paired on the test days, with a seeded bootstrap "
                      "95% interval over the days.",
    "paper_claims.md": "The paper's findings, checked against this store's runs and intervals.",
    "fig7_rel_error_vs_lookahead.png": "Figure 7: relative error vs lookahead, one panel per program; the "
                                       "controllers that do not use K (OPT at 0, RBC) as horizontal levels.",
    "fig8_best_of_kind.png": "Figure 8: the best of each kind per program.",
    "fig13_cost_vs_online_time.png": "Figure 13: mean daily cost against online time per day, TOU.",
    "fig5_6_learning_curves.png": "Figures 5-6: each learner run's validation cost vs training days seen (top) and "
                                  "wall time (bottom).",
    "fig12_pc_daily_cost.png": "Figure 12: PC cost of OPT, RBC and each kind at its best lookahead on each test "
                               "day (top, log axis), and the day's mean outdoor temperature (bottom).",
}


def paper_runs(store: str | None) -> pd.DataFrame:
    """The paper grid's runs of ``store`` (:func:`load_runs`); none without a store."""
    return pd.DataFrame() if store is None else load_runs(store)


def report(store: str | None, out: Path, robust_store: str | None = None, preamble: tuple[str, ...] = (), *,
           runs: pd.DataFrame | None = None, condition_runs: pd.DataFrame | None = None) -> Path:
    """Tables, figures and ``index.md`` (``preamble``: lines after its title); the robustness section from
    ``robust_store`` (default: ``store``; ``store`` None: the robustness section alone).  ``runs`` and
    ``condition_runs``: the stores' runs as :func:`load_runs` and :func:`load_condition_runs` return them,
    when the caller has read them already."""
    if store is None and robust_store is None:
        raise ValueError("report: give a store, a robustness store or both")
    runs = paper_runs(store) if runs is None else runs
    out.mkdir(parents=True, exist_ok=True)
    lines = ["# lbcx report", "", *preamble]
    lines += [f"Store: `{store}`; {len(runs)} finished runs (newest per program, controller, seed and, for the "
              "controllers that use one, lookahead).", ""] if store else [
              "No store of the paper grid given: the robustness section alone.", ""]
    if condition_runs is None:
        condition_runs = load_condition_runs(robust_store or store)
    if not runs.empty:
        made = tables(runs, out)
        names = [f"{k}.md" for k in made] + figures(runs, out)
        lines += _entries(out, {name: CONTEXT.get(name) or (
            "Figures 9-11: the hottest test day." if "hottest" in name else
            "Test days on which the row's controller costs less than the column's (each at its best "
            "lookahead)." if "wins_" in name else "") for name in names})
    elif store and not condition_runs.empty:  # a store of robustness runs alone: no paper grid to miss
        lines += ["No runs of the paper grid here: only runs under robustness conditions (the robustness "
                  "section below).", ""]
    elif store:
        lines += ["No finished runs: run `python run.py -m +experiment=paper` (or `smoke`) first."]
    if runs.attrs.get("left_out"):
        lines += ["## Runs left out", ""] + [f"- {m}" for m in runs.attrs["left_out"]] + [""]
    if not runs.empty:
        lines += ["## Missing runs of the paper grid", ""]
        lines += [f"- {m}" for m in missing_runs(runs)] or ["None."]
        lines += [""]
    lines += _robustness(condition_runs, out)
    path = out / "index.md"
    path.write_text("\n".join(lines) + "\n")
    return path


def results(store: str | None, out: Path, robust_store: str | None = None, *,
            runs: pd.DataFrame | None = None) -> Path:
    """:func:`report` for publishing (``make results``, into ``docs/results/``): ``out``'s tables and figures
    are written anew (none left from an earlier report), and ``index.md`` says what made them -- the
    stores, the commits their runs ran on, the day the newest run ended, the cores of the machine that
    wrote the pages."""
    import os

    for old in [p for pattern in ("*.md", "*.csv", "*.png") for p in out.glob(pattern)]:
        old.unlink()
    runs = paper_runs(store) if runs is None else runs
    condition_runs = load_condition_runs(robust_store or store)
    made = f"Written by `python -m lbcx.cli.reports results` (`make results`) on a machine with {os.cpu_count()} cores"
    if store is None:
        lines = [f"{made}, from the robustness store `{robust_store}` alone: {_provenance(condition_runs)}."]
    else:
        lines = [f"{made}, from the store `{store}`: {_provenance(runs)}."]
    if robust_store and store:
        lines.append(f"The robustness section from the store `{robust_store}`: "
                     f"{_provenance(condition_runs)}.")
    lines += ["Every number and figure below is the store's, written by that command.", ""]
    return report(store, out, robust_store, tuple(lines), runs=runs, condition_runs=condition_runs)


def _provenance(runs: pd.DataFrame) -> str:
    """``N runs at commit `abc` (n), ...; the newest ended on DAY`` (or that there are none)."""
    if runs.empty:
        return "no finished runs"
    commit = runs["tags.git_commit"] if "tags.git_commit" in runs else pd.Series(np.nan, index=runs.index)
    counts = commit.fillna("unknown").str[:10].value_counts()
    at = ", ".join(f"`{c}` ({n})" for c, n in counts.items())
    newest = runs["end_time"].max()
    return f"{len(runs)} run{'s' * (len(runs) != 1)} at commit {at}; the newest ended on {newest:%Y-%m-%d}"


def _robustness(runs: pd.DataFrame, out: Path) -> list[str]:
    """The robustness section's lines of ``index.md`` from the runs under a condition (none without)."""
    names = robustness.section(runs, out)
    if not names:
        return []
    lines = ["# Robustness: forecast error, plant mismatch, climate shift", "", robustness.INTRO, ""]
    lines += _entries(out, {name: robustness.CONTEXT.get(name, "") for name in names})
    if runs.attrs.get("left_out"):
        lines += ["## Runs left out of the robustness section", ""] + [f"- {m}" for m in runs.attrs["left_out"]]
    return [*lines, ""]


def _entries(out: Path, context: dict[str, str]) -> list[str]:
    """``index.md``'s lines for the files of ``context`` in ``out``: a heading and the line of context
    each, then a table's text or a figure's image."""
    lines = []
    for name, text in context.items():
        lines += [f"## {name}", "", text, ""]
        lines += [(out / name).read_text(), ""] if name.endswith(".md") else [f"![{name}]({name})", ""]
    return lines


