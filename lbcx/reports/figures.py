"""The paper's figures, from the store's runs: Figures 7 (relative error against the lookahead), 8 (the best
of each kind), 13 (cost against online time), 5-6 (learning curves), 9-11 (the hottest test day,
:func:`lbcx.tracking.plots.fig_hottest_day`) and 12 (PC's daily cost); :func:`figures` writes every one the
runs allow.  Each controller has its colour and place (:mod:`lbcx.reports.style`) from its class's facts."""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any

import mlflow
import numpy as np
import pandas as pd

from lbcx.reports.compare import cell_label, daily_costs
from lbcx.reports.facts import ControllerFacts
from lbcx.reports.paper_tables import table_best
from lbcx.reports.runs import PROGRAMS, artifact, metric, table_rel_error
from lbcx.reports.style import LEVELS, LINESTYLES, MARKER_SIZES, MARKERS, palette, rank
from lbcx.tracking.plots import fig_hottest_day, headless, legend_below, save

log = logging.getLogger(__name__)

#: Figures 7 and 8 turn their axis symmetric-log where an error reaches beyond this, linear within SYMLOG_LINEAR.
SYMLOG_BEYOND = 0.5
SYMLOG_LINEAR = 0.05


def seed_values(joined: object) -> list[float]:
    """The seeds' errors of a ``rel_by_seed`` cell ("0.021,0.034"; empty or NaN: none)."""
    return [float(v) for v in str(joined).split(",") if v.strip() not in ("", "nan")] if joined == joined else []


def readable_scale(ax, errors) -> None:
    """A symmetric log y axis (linear within ``SYMLOG_LINEAR`` of zero) where a relative error reaches beyond
    ``SYMLOG_BEYOND``, so that one controller far off leaves the others readable; else linear."""
    if len(errors) and max(abs(v) for v in errors) > SYMLOG_BEYOND:
        ax.set_yscale("symlog", linthresh=SYMLOG_LINEAR)


def fig_rel_error(rel: pd.DataFrame, facts: ControllerFacts):
    """Figure 7: relative error vs OPT against the lookahead, a panel per program.  The cells with a lookahead
    are lines, each controller with its own colour, marker and line style; those without (OPT at 0, RBC, ...)
    horizontal levels; every one named in the panel's legend, in the order of their classes' ``order``.  The
    line is the mean over seeds; with ``rel_by_seed``, each seed's error is a small dot beside it (the
    intervals are in the tables: a t band over two seeds can span the figure).  A panel whose errors reach
    beyond ``SYMLOG_BEYOND`` gets a symmetric log axis (linear within ``SYMLOG_LINEAR`` of zero), so one
    controller far off leaves the others readable."""
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(PROGRAMS), figsize=(14, 4.8))
    for ax, prog in zip(axes, PROGRAMS, strict=True):
        d = rel[rel["program"] == prog].dropna(subset=["rel_error_vs_opt"])
        names = sorted(d["controller"].unique(), key=lambda c: rank(c, facts))
        n_free = n_k = 0
        colors = palette(names, facts)
        for c in names:
            color = colors[c]
            rows = d[d["controller"] == c]
            if rows["lookahead"].isna().all():  # a controller that does not use the lookahead
                ax.axhline(float(rows["rel_error_vs_opt"].iloc[0]), color=color, ls=LEVELS[n_free % len(LEVELS)],
                           lw=1.5, label=c)
                n_free += 1
            else:
                rows = rows.sort_values("lookahead")
                ks = rows["lookahead"].astype(int).to_numpy()
                ax.plot(ks, rows["rel_error_vs_opt"].to_numpy(), color=color,
                        marker=MARKERS[n_k % len(MARKERS)], ls=LINESTYLES[n_k % len(LINESTYLES)], mfc="none",
                        ms=MARKER_SIZES[n_k % len(MARKER_SIZES)], mew=1.5, label=c)
                for k, seeds in zip(ks, rows.get("rel_by_seed", [""] * len(rows)), strict=True):
                    ys = seed_values(seeds)
                    if len(ys) > 1:
                        ax.scatter([k] * len(ys), ys, s=9, color=color, alpha=0.6, lw=0, zorder=3)
                n_k += 1
        readable_scale(ax, [*d["rel_error_vs_opt"], *(v for x in d.get("rel_by_seed", ()) for v in seed_values(x))])
        ks = sorted(int(k) for k in d["lookahead"].dropna().unique())
        ax.set_xticks(ks)  # the lookaheads run (none: only levels, whose x means nothing)
        if not names:
            ax.text(0.5, 0.5, "no runs", transform=ax.transAxes, ha="center", va="center", color="grey")
        ax.set(title=prog.upper(), xlabel="lookahead K (5-min steps)", ylabel="relative error vs OPT")
        legend_below(ax)
    return fig




def figures(runs: pd.DataFrame, out: Path) -> list[str]:
    """Every figure the runs allow; returns the file names written."""
    headless()
    out.mkdir(parents=True, exist_ok=True)
    rel = table_rel_error(runs)
    best = table_best(rel)
    facts = ControllerFacts.of_runs(runs)
    drawn = {"fig7_rel_error_vs_lookahead.png": fig_rel_error(rel, facts),
             "fig8_best_of_kind.png": _fig_best(best, runs, facts),
             "fig13_cost_vs_online_time.png": _fig_cost_vs_time(rel, facts),
             "fig5_6_learning_curves.png": _fig_learning_curves(runs, facts), **_figs_hottest(rel, best),
             "fig12_pc_daily_cost.png": _fig_pc_daily(rel, best, facts)}
    written = []
    for name, fig in drawn.items():
        if fig is not None:
            save(fig, out / name)
            written.append(name)
    return written


def _fig_best(best: pd.DataFrame, runs: pd.DataFrame, facts: ControllerFacts):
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
                palette=palette(seeds["controller"].unique(), facts),
                order=[p for p in PROGRAMS if p in set(seeds["program"])])
    readable_scale(ax, seeds["rel"].dropna().tolist())
    for bars in ax.containers:  # each bar's value, which a log axis makes hard to read off
        ax.bar_label(bars, labels=[f"{b.get_height():+.1%}" if b.get_height() == b.get_height() else "" for b in bars],
                     fontsize=7, padding=2)
    ax.margins(y=0.12)  # room for the tallest bar's value
    legend_below(ax, ncol=6)
    ax.set(ylabel="relative error vs OPT (best lookahead)")
    return fig


def _fig_cost_vs_time(rel: pd.DataFrame, facts: ControllerFacts):
    """Figure 13: mean cost vs online time per day (TOU)."""
    import matplotlib.pyplot as plt
    import seaborn as sns

    tou = rel[rel["program"] == "tou"].dropna(subset=["time_per_day_s"])
    if not len(tou):
        return None
    fig, ax = plt.subplots(figsize=(7, 4.5))
    sns.scatterplot(data=tou, x="time_per_day_s", y="cost_mean", hue="controller", style="controller", s=70, ax=ax,
                    palette=palette(tou["controller"].unique(), facts))
    ax.set(xscale="log", xlabel="online time per day (s)", ylabel="mean daily cost", title="TOU")
    return fig


def _fig_learning_curves(runs: pd.DataFrame, facts: ControllerFacts):
    """Figures 5-6: each learner run's validation cost (what chooses its tested checkpoint) against the
    training days it has seen (samples: RLC's env steps / 288) and against its wall time, one line a run."""
    import matplotlib.pyplot as plt
    import seaborn as sns

    curves = []
    for _, r in runs[[facts[c].learner for c in runs["controller"]]].iterrows():
        client = mlflow.MlflowClient(tracking_uri=r["store"])
        cost = client.get_metric_history(r["run_id"], "val/cost_mean")
        wall = {m.step: m.value for m in client.get_metric_history(r["run_id"], "train/wall_s")}
        curves += [{"controller": r["controller"], "program": r["program"], "run": r["run_id"],
                    "training days seen": m.step, "wall s": wall.get(m.step, np.nan), "cost": m.value}
                   for m in sorted(cost, key=lambda m: m.step)]
    if not curves:
        return None
    c = pd.DataFrame(curves)
    colors = palette(c["controller"].unique(), facts)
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


def _fig_pc_daily(rel: pd.DataFrame, best: pd.DataFrame, facts: ControllerFacts):
    """Figure 12: on each PC test day, the cost of the controllers without a lookahead (OPT, RBC, ...)
    and of each other kind at its best lookahead (its seeds' mean), log axis (a hot day can cost a
    controller tens of times OPT's), over the day's mean outdoor temperature."""
    import matplotlib.pyplot as plt
    import seaborn as sns

    cells = pd.concat([rel[(rel["program"] == "pc") & rel["lookahead"].isna()], best[best["program"] == "pc"]])
    daily = daily_costs(cells.drop_duplicates(["controller", "lookahead"]))
    if not daily:
        return None
    days = pd.concat([d.reset_index().assign(cell=cell_label(c, k), controller=c) for (_, c, k), d in daily.items()])
    days["test day"] = days["date"].rank(method="dense").astype(int)  # over every line's dates: a day is one x
    colours = palette(days["controller"].unique(), facts)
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

