"""The paper's tables and figures, rebuilt from the MLflow store alone.

    python -m lbcx.cli.reports [tables] [figures] [report] [results] [--store sqlite:///runs/mlflow.db]
                               [--robust-store STORE] [--out runs/reports]

``--robust-store`` without ``--store``: the report of a robustness store alone (no paper grid).

Reads only finished runs (``mlflow.search_runs`` plus their artifacts), keeps
the newest run per (program, controller, lookahead, seed), one cell per (program,
controller) for the controllers that do not use the lookahead (``K_FREE``: their
tables show none), and writes to ``--out``:

* ``table2_time.{md,csv}``: training and per-day test time per controller and
  lookahead, per program, beside the paper's Table 2 (means over seeds);
* ``wall_time.{md,csv}``: how long the runs took, per controller and in all;
* ``rel_error.{md,csv}`` and ``fig7_rel_error_vs_lookahead.png``: relative
  error vs OPT against the lookahead, one panel per program (Figure 7): the mean
  over seeds, its 95% interval and the number of seeds;
* ``best_of_kind.{md,csv}`` and ``fig8_best_of_kind.png`` (Figure 8, bars with
  seaborn's 95% interval over seeds);
* ``comparisons.{md,csv}``: each cell against OPT, against MPC at the same K and
  (MPC-CL) against MPC-48, paired on the test days, with a bootstrap interval;
* ``wins_<program>.{md,csv}``: on how many test days each controller (at its best
  lookahead) costs less than each other one;
* ``paper_claims.{md,csv}``: the paper's findings, each reproduced, not
  reproduced or lacking runs here, with its evidence;
* ``fig13_cost_vs_online_time.png``: mean cost against online time per day, TOU;
* ``fig5_6_learning_curves.png``: DPC, RLC and MPC-CL validation cost against
  training days seen and against wall time, log axes, one line per run;
* ``fig9_11_hottest_<program>_<controller>.png``: the hottest test day, OPT beside
  the best controller (Figures 9-11);
* ``fig12_pc_daily_cost.png``: PC daily cost of OPT, RBC and each kind's best lookahead per
  test day, with the day's mean outdoor temperature in a panel below (Figure 12);
* the robustness section (:mod:`lbcx.reports.robustness`), from the runs under a condition other than
  perfect information;
* ``index.md``: every table and figure with a line of context, the list of
  expected runs that are missing (named, never dropped silently), and the runs
  left out because they ran on another building, data or days than most of
  their program's runs.
"""

from __future__ import annotations

import argparse
import logging
from pathlib import Path
from typing import Any

import mlflow
import numpy as np
import pandas as pd

from lbcx.reports import robustness
from lbcx.reports.compare import cell_label, daily_costs, find_cell, paper_claims, table_comparisons, table_wins
from lbcx.reports.paper import TEST_S, TRAIN_S
from lbcx.reports.runs import artifact, check_store, load_condition_runs, load_runs, markdown, metric, table_rel_error
from lbcx.tracking.plots import (
    K_FREE,
    PROGRAMS,
    fig_hottest_day,
    fig_rel_error,
    headless,
    legend_below,
    palette,
    readable_scale,
    save,
)

log = logging.getLogger(__name__)
#: The store the reports read by default: the one `python run.py` writes.
DEFAULT_STORE = "sqlite:///runs/mlflow.db"

LEARNERS = ("dpc", "rlc", "mpccl")


def paper_grid() -> dict[str, list[int]]:
    """The paper's grid, controller -> lookaheads, as ``conf/experiment/paper.yaml`` defines it."""
    from omegaconf import OmegaConf

    from lbcx.config import CONF_DIR

    return {str(k): [int(x) for x in v] for k, v in OmegaConf.load(CONF_DIR / "experiment" / "paper.yaml").grid.items()}


def table_time(runs: pd.DataFrame) -> pd.DataFrame:
    """Table 2: train and test time per controller and lookahead, ours beside the paper's (one row per
    K-free controller, with no lookahead)."""
    rows = []
    for (ctrl, k), grp in runs.groupby(["controller", "lookahead"], dropna=False):
        key = (ctrl, None if ctrl in K_FREE or ctrl in ("dpc", "rlc") else int(k))
        row: dict[str, object] = {"controller": ctrl, "lookahead": k}
        for prog in PROGRAMS:
            r = grp[grp["program"] == prog]
            train = metric(r, "train/time_s")
            test = metric(r, "test/time_per_day_s")
            row[f"{prog}_train_s"] = float(train.mean()) if len(r) else np.nan
            row[f"{prog}_test_s"] = float(test.mean()) if len(r) else np.nan
            row[f"{prog}_paper_train_s"] = TRAIN_S.get(key, {}).get(prog, np.nan)
            row[f"{prog}_paper_test_s"] = TEST_S.get(key, {}).get(prog, np.nan)
        rows.append(row)
    out = pd.DataFrame(rows)
    if len(out):
        out["lookahead"] = out["lookahead"].astype("Int64")
    return out


def table_best(rel: pd.DataFrame) -> pd.DataFrame:
    """Best of each kind per program (Figure 8): the lookahead with the lowest relative error."""
    rel = rel[rel["controller"] != "opt"].dropna(subset=["rel_error_vs_opt"])
    idx = rel.groupby(["program", "controller"])["rel_error_vs_opt"].idxmin()
    return rel.loc[idx].sort_values(["program", "rel_error_vs_opt"]).reset_index(drop=True)


def missing_runs(runs: pd.DataFrame, grid: dict[str, list[int]] | None = None) -> list[str]:
    """The grid's cells (default the paper's) that ``runs`` has no run for, as ``program/controller/K=k``.
    A K-free controller's cells are filled by any run of it in the program, whatever its K."""
    grid = paper_grid() if grid is None else grid
    have = {(p, c, None if c in K_FREE else int(k)) for p, c, k in
            zip(runs.get("program", []), runs.get("controller", []), runs.get("lookahead", []), strict=True)}
    return [f"{p}/{c}/K={k}" for p in PROGRAMS for c, ks in grid.items() for k in ks
            if (p, c, None if c in K_FREE else k) not in have]


def _write(df: pd.DataFrame, out: Path, stem: str) -> list[str]:
    """``stem.csv`` and ``stem.md``; no lookahead (K-free controllers) is an empty field in the CSV, "-" in the
    Markdown; other missing values blank.  The runs' ``store`` is said once, in ``index.md``, not on every row."""
    df = df.drop(columns="store", errors="ignore")
    df.to_csv(out / f"{stem}.csv", index=False)
    md = df.copy()
    if "lookahead" in md:
        md["lookahead"] = [("-" if pd.isna(k) else str(int(k))) for k in md["lookahead"]]
    (out / f"{stem}.md").write_text(markdown(md))
    return [f"{stem}.md", f"{stem}.csv"]


def table_wall_time(runs: pd.DataFrame) -> pd.DataFrame:
    """How long the runs took, per controller: how many, minutes in all (each run from its start to its
    end), the mean and the longest run; then every controller together, the time during which at least
    one run was going (the grid's wall time, however many jobs ran at once and however often it was
    resumed), and the time from the first run's start to the last one's end (which includes any pause
    between launches)."""
    s = (runs["end_time"] - runs["start_time"]).dt.total_seconds()
    rows = [{"controller": c, "runs": len(d), "minutes": d.sum(min_count=1) / 60, "mean_run_s": d.mean(),
             "longest_run_s": d.max()} for c, d in s.groupby(runs["controller"], sort=False)]
    rows.append({"controller": "all", "runs": len(s), "minutes": s.sum(min_count=1) / 60, "mean_run_s": s.mean(),
                 "longest_run_s": s.max()})
    busy, reach = 0.0, None
    ended = runs.dropna(subset=["start_time", "end_time"])
    for start, end in sorted(zip(ended["start_time"], ended["end_time"], strict=True)):
        if reach is None or start > reach:
            busy, reach = busy + (end - start).total_seconds(), end
        elif end > reach:
            busy, reach = busy + (end - reach).total_seconds(), end
    rows.append({"controller": "with a run going", "runs": len(s), "minutes": busy / 60})
    span = (runs["end_time"].max() - runs["start_time"].min()).total_seconds()
    rows.append({"controller": "first start to last end", "runs": len(s), "minutes": span / 60})
    return pd.DataFrame(rows)


def tables(runs: pd.DataFrame, out: Path) -> dict[str, pd.DataFrame]:
    out.mkdir(parents=True, exist_ok=True)
    rel = table_rel_error(runs)
    best = table_best(rel)
    daily = daily_costs(rel)
    result = {"table2_time": table_time(runs), "wall_time": table_wall_time(runs), "rel_error": rel,
              "best_of_kind": best, "comparisons": table_comparisons(rel, daily)}
    for prog in PROGRAMS:
        if (best["program"] == prog).any() and find_cell(daily, prog, "opt") is not None:
            result[f"wins_{prog}"] = table_wins(best, daily, prog)
    result["paper_claims"] = paper_claims(rel, daily)
    for stem, df in result.items():
        _write(df, out, stem)
    return result


def figures(runs: pd.DataFrame, out: Path) -> list[str]:
    """Every figure the runs allow; returns the file names written."""
    headless()
    out.mkdir(parents=True, exist_ok=True)
    rel = table_rel_error(runs)
    best = table_best(rel)
    drawn = {"fig7_rel_error_vs_lookahead.png": fig_rel_error(rel), "fig8_best_of_kind.png": _fig_best(best, runs),
             "fig13_cost_vs_online_time.png": _fig_cost_vs_time(rel),
             "fig5_6_learning_curves.png": _fig_learning_curves(runs), **_figs_hottest(rel, best),
             "fig12_pc_daily_cost.png": _fig_pc_daily(rel, best)}
    written = []
    for name, fig in drawn.items():
        if fig is not None:
            save(fig, out / name)
            written.append(name)
    return written


def _fig_best(best: pd.DataFrame, runs: pd.DataFrame):
    """Figure 8: best of each kind, a bar per controller with seaborn's 95% interval over its seeds, on
    Figure 7's readable scale (RBC on PC, +800%, would flatten the others)."""
    import matplotlib.pyplot as plt
    import seaborn as sns

    if not len(best):
        return None
    ids = {i for ids in best["run_ids"] for i in ids.split(",")}
    seeds = runs[runs["run_id"].isin(ids)].assign(rel=metric(runs, "test/rel_error_vs_opt"))
    fig, ax = plt.subplots(figsize=(9, 4))
    sns.barplot(data=seeds, x="program", y="rel", hue="controller", errorbar=("ci", 95), seed=0, ax=ax,
                palette=palette(seeds["controller"].unique()),
                order=[p for p in PROGRAMS if p in set(seeds["program"])])
    readable_scale(ax, seeds["rel"].dropna().tolist())
    for bars in ax.containers:  # each bar's value, which a log axis makes hard to read off
        ax.bar_label(bars, labels=[f"{b.get_height():+.1%}" if b.get_height() == b.get_height() else "" for b in bars],
                     fontsize=7, padding=2)
    ax.margins(y=0.12)  # room for the tallest bar's value
    legend_below(ax, ncol=6)
    ax.set(ylabel="relative error vs OPT (best lookahead)")
    return fig


def _fig_cost_vs_time(rel: pd.DataFrame):
    """Figure 13: mean cost vs online time per day (TOU)."""
    import matplotlib.pyplot as plt
    import seaborn as sns

    tou = rel[rel["program"] == "tou"].dropna(subset=["time_per_day_s"])
    if not len(tou):
        return None
    fig, ax = plt.subplots(figsize=(7, 4.5))
    sns.scatterplot(data=tou, x="time_per_day_s", y="cost_mean", hue="controller", style="controller", s=70, ax=ax,
                    palette=palette(tou["controller"].unique()))
    ax.set(xscale="log", xlabel="online time per day (s)", ylabel="mean daily cost", title="TOU")
    return fig


def _fig_learning_curves(runs: pd.DataFrame):
    """Figures 5-6: each learner run's validation cost (what chooses its tested checkpoint) against the
    training days it has seen (samples: RLC's env steps / 288) and against its wall time, one line a run."""
    import matplotlib.pyplot as plt
    import seaborn as sns

    curves = []
    for _, r in runs[runs["controller"].isin(LEARNERS)].iterrows():
        client = mlflow.MlflowClient(tracking_uri=r["store"])
        cost = client.get_metric_history(r["run_id"], "val/cost_mean")
        wall = {m.step: m.value for m in client.get_metric_history(r["run_id"], "train/wall_s")}
        curves += [{"controller": r["controller"], "program": r["program"], "run": r["run_id"],
                    "training days seen": m.step, "wall s": wall.get(m.step, np.nan), "cost": m.value}
                   for m in sorted(cost, key=lambda m: m.step)]
    if not curves:
        return None
    c = pd.DataFrame(curves)
    colors = palette(c["controller"].unique())
    fig, axes = plt.subplots(2, len(PROGRAMS), figsize=(14, 7))
    for j, prog in enumerate(PROGRAMS):
        d = c[c["program"] == prog]
        for i, x in enumerate(("training days seen", "wall s")):
            ax = axes[i, j]
            if len(d):
                sns.lineplot(data=d, x=x, y="cost", hue="controller", units="run", estimator=None, sort=False,
                             marker=".", linewidth=1, ax=ax, palette=colors)
                ax.set(xscale="log", yscale="log")
            ax.set(title=f"{prog.upper()}: validation cost vs {x}", xlabel=x, ylabel="mean daily cost, validation days")
    return fig


def _figs_hottest(rel: pd.DataFrame, best: pd.DataFrame) -> dict[str, Any]:
    """Figures 9-11: the hottest test day, OPT beside the best controller, per program."""
    out = {}
    for prog in PROGRAMS:
        b = best[best["program"] == prog]
        pair = [("opt", rel[(rel["program"] == prog) & (rel["controller"] == "opt")])]
        if len(b):
            pair.append((str(b["controller"].iloc[0]), b.iloc[:1]))
        for who, row in pair:
            if not len(row):
                continue
            run_id, store = row["run_id"].iloc[0], row["store"].iloc[0]
            try:
                traj = pd.read_parquet(artifact(run_id, store, "trajectories.parquet"))
                daily = pd.read_csv(artifact(run_id, store, "daily.csv"))
            except Exception as err:  # a run without artifacts is reported, not fatal
                log.warning("run %s: no trajectories (%s)", run_id, err)
                continue
            hottest = daily.loc[daily["mean_T_oa"].idxmax(), "date"]
            cost = float(daily.set_index("date").loc[hottest, "cost"])
            out[f"fig9_11_hottest_{prog}_{who}.png"] = fig_hottest_day(
                traj, hottest, f"{prog.upper()} {who} on the hottest test day {hottest} (cost {cost:.1f})")
    return out


def _fig_pc_daily(rel: pd.DataFrame, best: pd.DataFrame):
    """Figure 12: on each PC test day, the cost of the controllers without a lookahead (OPT, RBC, ...)
    and of each other kind at its best lookahead (its seeds' mean), log axis (a hot day can cost a
    controller tens of times OPT's), over the day's mean outdoor temperature."""
    import matplotlib.pyplot as plt
    import seaborn as sns

    cells = pd.concat([rel[(rel["program"] == "pc") & rel["controller"].isin(K_FREE)], best[best["program"] == "pc"]])
    daily = daily_costs(cells.drop_duplicates(["controller", "lookahead"]))
    if not daily:
        return None
    days = pd.concat([d.reset_index().assign(cell=cell_label(c, k), controller=c) for (_, c, k), d in daily.items()])
    days["test day"] = days["date"].rank(method="dense").astype(int)  # over every line's dates: a day is one x
    colours = palette(days["controller"].unique())
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(10, 6), sharex=True, height_ratios=(2, 1))
    sns.lineplot(data=days, x="test day", y="cost", hue="cell", marker="o", ax=top,
                 palette={cell: colours[c] for cell, c in zip(days["cell"], days["controller"], strict=True)})
    top.set(yscale="log", ylabel="daily cost", title="PC, test days: each kind at its best lookahead")
    legend_below(bottom, *top.get_legend_handles_labels(), ncol=7, below=0.45)  # the short bottom axes
    top.get_legend().remove()
    temps = days.groupby("test day")["mean_T_oa"].first()
    bottom.plot(temps.index, temps.to_numpy(), color="black", marker=".")
    bottom.set(xlabel="test day", ylabel="mean outdoor temperature (C)")
    return fig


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


def _paper_runs(store: str | None) -> pd.DataFrame:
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
    runs = _paper_runs(store) if runs is None else runs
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
    runs = _paper_runs(store) if runs is None else runs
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


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("what", nargs="*", default=["report"],
                        help="tables, figures, report (default) or results (the report, saying what made it)")
    parser.add_argument("--store", default=None,
                        help=f"the paper grid's store (default: {DEFAULT_STORE}; none when --robust-store is "
                             "given alone)")
    parser.add_argument("--robust-store", default=None, help="the robustness section's store (default: --store)")
    parser.add_argument("--out", default=None, help="default: runs/reports (results: docs/results)")
    args = parser.parse_args(argv)
    out = Path(args.out or ("docs/results" if "results" in args.what else "runs/reports"))
    store = args.store or (None if args.robust_store else DEFAULT_STORE)
    if store is None and {"tables", "figures"} & set(args.what):
        parser.error("tables and figures are of the paper grid's runs: give --store (--robust-store alone "
                     "makes the report's robustness section)")
    try:
        if args.robust_store:
            check_store(args.robust_store, "--robust-store")
        runs = _paper_runs(store)
    except FileNotFoundError as err:
        parser.error(str(err))
    if runs.empty and {"tables", "figures"} & set(args.what):
        parser.error(f"--store {store}: no finished lbcx runs to make tables or figures of")
    for line in runs.attrs.get("left_out", []):
        log.warning("left out of the report: %s", line)
    if "results" in args.what:
        print(results(store, out, args.robust_store, runs=runs))
        return
    if "report" in args.what:
        print(report(store, out, args.robust_store, runs=runs))
        return
    if "tables" in args.what:
        tables(runs, out)
    if "figures" in args.what:
        figures(runs, out)
    print(out)


if __name__ == "__main__":
    from lbcx.cli import entry

    entry(main)
