"""The paper's tables and figures, rebuilt from the MLflow store alone.

    python -m lbcx.cli.reports [tables] [figures] [--store sqlite:///runs/mlflow.db] [--out runs/reports]

Reads only finished runs (``mlflow.search_runs`` plus their artifacts), keeps
the newest run per (program, controller, lookahead, seed), one cell per (program,
controller) for the controllers that do not use the lookahead (``K_FREE``: their
tables show none), and writes to ``--out``:

* ``table2_time.{md,csv}``: training and per-day test time per controller and
  lookahead, per program, beside the paper's Table 2 (means over seeds);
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
* ``fig5_6_learning_curves.png``: DPC, RLC and MPC-CL training cost against
  episodes and against wall time, log axes, mean and band over lookaheads;
* ``fig9_11_hottest_<program>_<controller>.png``: the hottest test day, OPT beside
  the best controller (Figures 9-11);
* ``fig12_pc_daily_cost.png``: PC daily cost of each controller with the daily
  mean outdoor temperature (Figure 12);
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

from lbcx.cli.compare import daily_costs, find_cell, paper_claims, table_comparisons, table_wins
from lbcx.paper import TEST_S, TRAIN_S
from lbcx.plots import K_FREE, PROGRAMS, fig_hottest_day, fig_rel_error, headless, save
from lbcx.stats import fmt, seed_interval

log = logging.getLogger(__name__)

LEARNERS = ("dpc", "rlc", "mpccl")
#: Controllers whose results do not depend on the lookahead K: a run of one fills its cell at any K.


def paper_grid() -> dict[str, list[int]]:
    """The paper's grid, controller -> lookaheads, as ``conf/experiment/paper.yaml`` defines it."""
    from omegaconf import OmegaConf

    from lbcx.app import CONF_DIR

    return {str(k): [int(x) for x in v] for k, v in OmegaConf.load(CONF_DIR / "experiment" / "paper.yaml").grid.items()}


def load_runs(store: str) -> pd.DataFrame:
    """Newest FINISHED run per (program, controller, lookahead, seed) in every ``lbcx-*`` experiment, of one
    setting per program: the building, data and days (tag ``baseline_key``) with the most
    (controller, lookahead) cells, ties to the newest.  A one-day run on another site beside the paper
    grid (with the OPT run it brings along, which is newer than the grid's) is left out, and said to
    be (``runs.attrs["left_out"]``), rather than mixed into its tables.

    Column ``lookahead`` is <NA> for the ``K_FREE`` controllers: each is one cell per setting, its
    newest run, whatever K it was launched with (tag ``lookahead``: OPT computed as the baseline of
    ``python run.py`` carries the default K=12, parallel jobs of a grid may each have computed one).
    """
    if store.startswith("sqlite:///") and not Path(store.removeprefix("sqlite:///")).is_file():
        raise FileNotFoundError(f"--store {store}: no such file (a new, empty store would report nothing)")
    mlflow.set_tracking_uri(store)
    exps = [e.experiment_id for e in mlflow.search_experiments() if e.name.startswith("lbcx-")]
    if not exps:
        return pd.DataFrame()
    runs = mlflow.search_runs(experiment_ids=exps, filter_string="attributes.status = 'FINISHED'",
                              order_by=["attributes.start_time DESC"])
    if runs.empty:
        return runs
    runs = runs.rename(columns={"tags.controller": "controller", "tags.program": "program"})
    runs, left_out = _without_test_selected(runs)
    runs, other = _paper_setting_only(runs)
    left_out += other
    runs["lookahead"] = runs["tags.lookahead"].astype(int).astype("Int64").mask(runs["controller"].isin(K_FREE))
    key = runs["tags.baseline_key"] if "tags.baseline_key" in runs else pd.Series("", index=runs.index)
    keep = pd.Series(True, index=runs.index)
    for prog, grp in runs.groupby("program", sort=True):  # newest first within each program
        cells = grp.assign(key=key[grp.index]).drop_duplicates(["key", "controller", "lookahead"])
        counts = cells["key"].value_counts(sort=False)  # keys in order of first (newest) appearance
        ref = counts.index[int(np.argmax(counts.to_numpy()))]
        other = grp.index[key[grp.index] != ref]
        keep[other] = False
        if len(other):
            left_out.append(f"{prog}: {len(other)} finished run(s) of another building, data or days than the "
                            f"{counts[ref]} cells of baseline_key {ref}: {', '.join(runs.loc[other, 'run_id'])}")
    runs["seed"] = runs["tags.seed"].fillna(0).astype(int) if "tags.seed" in runs else 0
    out = runs[keep].drop_duplicates(["program", "controller", "lookahead", "seed"]).reset_index(drop=True)
    out.attrs["left_out"] = left_out
    return out


def _left_out(runs: pd.DataFrame, mask: pd.Series, why: str) -> tuple[pd.DataFrame, list[str]]:
    """``runs`` without those of ``mask``, and a note naming them (none when there are none)."""
    out = runs.index[mask]
    if not len(out):
        return runs, []
    return runs.drop(index=out), [f"{len(out)} {why}: {', '.join(runs.loc[out, 'run_id'])}"]


def _param(runs: pd.DataFrame, name: str, default: str) -> pd.Series:
    col = f"params.{name}"
    return runs[col].fillna(default) if col in runs else pd.Series(default, index=runs.index)


def _without_test_selected(runs: pd.DataFrame) -> tuple[pd.DataFrame, list[str]]:
    """Leave out learner runs that validated on their test days (made before the validation split:
    a learning curve, ``val/cost_mean``, but no tag ``val_days``), and say so."""
    validated = _metric(runs, "val/cost_mean").notna()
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
                                  "the paper's; tag condition)")


def _metric(runs: pd.DataFrame, name: str) -> pd.Series:
    col = f"metrics.{name}"
    return runs[col] if col in runs else pd.Series(np.nan, index=runs.index)


def table_time(runs: pd.DataFrame) -> pd.DataFrame:
    """Table 2: train and test time per controller and lookahead, ours beside the paper's (one row per
    K-free controller, with no lookahead)."""
    rows = []
    for (ctrl, k), grp in runs.groupby(["controller", "lookahead"], dropna=False):
        key = (ctrl, None if ctrl in K_FREE or ctrl in ("dpc", "rlc") else int(k))
        row: dict[str, object] = {"controller": ctrl, "lookahead": k}
        for prog in PROGRAMS:
            r = grp[grp["program"] == prog]
            train = _metric(r, "train/time_s")
            test = _metric(r, "test/time_per_day_s")
            row[f"{prog}_train_s"] = float(train.mean()) if len(r) else np.nan
            row[f"{prog}_test_s"] = float(test.mean()) if len(r) else np.nan
            row[f"{prog}_paper_train_s"] = TRAIN_S.get(key, {}).get(prog, np.nan)
            row[f"{prog}_paper_test_s"] = TEST_S.get(key, {}).get(prog, np.nan)
        rows.append(row)
    out = pd.DataFrame(rows)
    if len(out):
        out["lookahead"] = out["lookahead"].astype("Int64")
    return out


def table_rel_error(runs: pd.DataFrame) -> pd.DataFrame:
    """Relative error vs OPT per program, controller and lookahead (Figure 7's numbers): the mean over
    the cell's seeds, its 95% interval (``rel_low``, ``rel_high``; none for one seed) and ``seeds``;
    ``run_id`` is the newest seed's run, ``run_ids`` all of them."""
    per_run = runs[["program", "controller", "lookahead", "run_id"]].assign(
        rel=_metric(runs, "test/rel_error_vs_opt").to_numpy(), cost=_metric(runs, "test/cost_mean").to_numpy(),
        tpd=_metric(runs, "test/time_per_day_s").to_numpy())
    rows = []
    for (prog, ctrl, k), g in per_run.groupby(["program", "controller", "lookahead"], dropna=False, sort=True):
        mean, low, high, n = seed_interval(g["rel"])
        rows.append({"program": prog, "controller": ctrl, "lookahead": k, "rel_error_vs_opt": mean,
                     "rel_low": low, "rel_high": high, "seeds": n,
                     "rel_error (95% CI over seeds)": fmt(mean, low, high, 4), "cost_mean": g["cost"].mean(),
                     "time_per_day_s": g["tpd"].mean(), "run_id": g["run_id"].iloc[0],
                     "run_ids": ",".join(g["run_id"])})
    out = pd.DataFrame(rows, columns=["program", "controller", "lookahead", "rel_error_vs_opt", "rel_low", "rel_high",
                                      "seeds", "rel_error (95% CI over seeds)", "cost_mean", "time_per_day_s",
                                      "run_id", "run_ids"])
    out["lookahead"] = out["lookahead"].astype("Int64")
    return out.reset_index(drop=True)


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
    Markdown."""
    df.to_csv(out / f"{stem}.csv", index=False)
    md = df.copy()
    if "lookahead" in md:
        md["lookahead"] = [("-" if pd.isna(k) else str(int(k))) for k in md["lookahead"]]
    (out / f"{stem}.md").write_text(md.to_markdown(index=False, floatfmt=".4g") + "\n")
    return [f"{stem}.md", f"{stem}.csv"]


def tables(runs: pd.DataFrame, out: Path) -> dict[str, pd.DataFrame]:
    out.mkdir(parents=True, exist_ok=True)
    rel = table_rel_error(runs)
    best = table_best(rel)
    daily = daily_costs(rel)
    result = {"table2_time": table_time(runs), "rel_error": rel, "best_of_kind": best,
              "comparisons": table_comparisons(rel, daily)}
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
             "fig12_pc_daily_cost.png": _fig_pc_daily(rel)}
    written = []
    for name, fig in drawn.items():
        if fig is not None:
            save(fig, out / name)
            written.append(name)
    return written


def _fig_best(best: pd.DataFrame, runs: pd.DataFrame):
    """Figure 8: best of each kind, a bar per controller with seaborn's 95% interval over its seeds."""
    import matplotlib.pyplot as plt
    import seaborn as sns

    if not len(best):
        return None
    ids = {i for ids in best["run_ids"] for i in ids.split(",")}
    seeds = runs[runs["run_id"].isin(ids)].assign(rel=_metric(runs, "test/rel_error_vs_opt"))
    fig, ax = plt.subplots(figsize=(9, 4))
    sns.barplot(data=seeds, x="program", y="rel", hue="controller", errorbar=("ci", 95), seed=0, ax=ax,
                order=[p for p in PROGRAMS if p in set(seeds["program"])])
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
    sns.scatterplot(data=tou, x="time_per_day_s", y="cost_mean", hue="controller", style="controller", s=70, ax=ax)
    ax.set(xscale="log", xlabel="online time per day (s)", ylabel="mean daily cost", title="TOU")
    return fig


def _fig_learning_curves(runs: pd.DataFrame):
    """Figures 5-6: learning curves of the learners vs episodes and vs wall time."""
    import matplotlib.pyplot as plt
    import seaborn as sns

    client = mlflow.MlflowClient()
    curves = []
    for _, r in runs[runs["controller"].isin(LEARNERS)].iterrows():
        cost = client.get_metric_history(r["run_id"], "train/cost_mean")
        wall = {m.step: m.value for m in client.get_metric_history(r["run_id"], "train/wall_s")}
        curves += [{"controller": r["controller"], "program": r["program"], "lookahead": r["lookahead"],
                    "episodes": m.step, "wall_s": wall.get(m.step, np.nan), "cost": m.value} for m in cost]
    if not curves:
        return None
    c = pd.DataFrame(curves)
    fig, axes = plt.subplots(2, len(PROGRAMS), figsize=(14, 7))
    for j, prog in enumerate(PROGRAMS):
        d = c[c["program"] == prog]
        for i, x in enumerate(("episodes", "wall_s")):
            ax = axes[i, j]
            if len(d):
                sns.lineplot(data=d, x=x, y="cost", hue="controller", errorbar=("pi", 100), marker="o", ax=ax)
                ax.set(xscale="log", yscale="log")
            ax.set(title=f"{prog.upper()}: training cost vs {x}", xlabel=x, ylabel="mean daily cost")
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
            run_id = row["run_id"].iloc[0]
            try:
                traj = pd.read_parquet(mlflow.artifacts.download_artifacts(run_id=run_id,
                                                                           artifact_path="trajectories.parquet"))
                daily = pd.read_csv(mlflow.artifacts.download_artifacts(run_id=run_id, artifact_path="daily.csv"))
            except Exception as err:  # a run without artifacts is reported, not fatal
                log.warning("run %s: no trajectories (%s)", run_id, err)
                continue
            hottest = daily.loc[daily["mean_T_oa"].idxmax(), "date"]
            cost = float(daily.set_index("date").loc[hottest, "cost"])
            out[f"fig9_11_hottest_{prog}_{who}.png"] = fig_hottest_day(
                traj, hottest, f"{prog.upper()} {who} on the hottest test day {hottest} (cost {cost:.1f})")
    return out


def _fig_pc_daily(rel: pd.DataFrame):
    """Figure 12: PC daily cost per controller with the daily mean outdoor temperature."""
    import matplotlib.pyplot as plt
    import seaborn as sns

    days = []
    for _, r in rel[rel["program"] == "pc"].iterrows():
        try:
            daily = pd.read_csv(mlflow.artifacts.download_artifacts(run_id=r["run_id"], artifact_path="daily.csv"))
        except Exception:
            continue
        k_free = r["controller"] in K_FREE
        daily["controller"] = r["controller"] if k_free else f"{r['controller']}-{r['lookahead']}"
        days.append(daily)
    if not days:
        return None
    fig, ax = plt.subplots(figsize=(9, 4.5))
    sns.scatterplot(data=pd.concat(days), x="mean_T_oa", y="cost", hue="controller", ax=ax)
    ax.set(xlabel="daily mean outdoor temperature (C)", ylabel="daily cost", title="PC, test days")
    return fig


CONTEXT = {
    "table2_time.md": "Training (total) and test (per day) seconds, ours beside the paper's Table 2.",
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
    "fig5_6_learning_curves.png": "Figures 5-6: training cost vs episodes (top) and wall time (bottom).",
    "fig12_pc_daily_cost.png": "Figure 12: PC daily cost of each controller against the day's mean outdoor "
                               "temperature.",
}


def report(store: str, out: Path) -> Path:
    """Tables, figures and ``index.md``."""
    runs = load_runs(store)
    out.mkdir(parents=True, exist_ok=True)
    lines = ["# lbcx report", "", f"Store: `{store}`; {len(runs)} finished runs (newest per program, controller, "
             "seed and, for the controllers that use one, lookahead).", ""]
    if runs.empty:
        lines += ["No finished runs: run `python run.py -m +experiment=paper` (or `smoke`) first."]
    else:
        made = tables(runs, out)
        names = [f"{k}.md" for k in made] + figures(runs, out)
        for name in names:
            context = CONTEXT.get(name) or ("Figures 9-11: the hottest test day." if "hottest" in name else
                                            "Test days on which the row's controller costs less than the "
                                            "column's (each at its best lookahead)." if "wins_" in name else "")
            lines += [f"## {name}", "", context, ""]
            lines += [(out / name).read_text(), ""] if name.endswith(".md") else [f"![{name}]({name})", ""]
    if runs.attrs.get("left_out"):
        lines += ["## Runs left out", ""] + [f"- {m}" for m in runs.attrs["left_out"]] + [""]
    missing = missing_runs(runs) if not runs.empty else []
    lines += ["## Missing runs of the paper grid", ""]
    lines += [f"- {m}" for m in missing] or ["None."]
    path = out / "index.md"
    path.write_text("\n".join(lines) + "\n")
    return path


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("what", nargs="*", default=["report"], help="tables, figures or report (default)")
    parser.add_argument("--store", default="sqlite:///runs/mlflow.db")
    parser.add_argument("--out", default="runs/reports")
    args = parser.parse_args(argv)
    out = Path(args.out)
    try:
        runs = load_runs(args.store)
    except FileNotFoundError as err:
        parser.error(str(err))
    for line in runs.attrs.get("left_out", []):
        log.warning("left out of the report: %s", line)
    if "report" in args.what:
        print(report(args.store, out))
        return
    if "tables" in args.what:
        tables(runs, out)
    if "figures" in args.what:
        figures(runs, out)
    print(out)


if __name__ == "__main__":
    main()
