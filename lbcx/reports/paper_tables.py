"""The paper's tables, from the store's runs: Table 2's times beside the paper's, the wall time of the
runs, the relative error per cell, the best of each kind, the paired comparisons, the wins per test day and
the paper's claims, each written as ``stem.md`` and ``stem.csv``; and the cells of a grid that have no run."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from lbcx.reports.compare import daily_costs, find_cell, paper_claims, table_comparisons, table_wins
from lbcx.reports.facts import ControllerFacts
from lbcx.reports.paper import paper_test_s, paper_train_s
from lbcx.reports.runs import PROGRAMS, markdown, metric, table_rel_error


def paper_grid() -> dict[str, list[int]]:
    """The paper's grid, controller -> lookaheads, as ``conf/experiment/paper.yaml`` defines it."""
    from omegaconf import OmegaConf

    from lbcx.config import CONF_DIR

    return {str(k): [int(x) for x in v] for k, v in OmegaConf.load(CONF_DIR / "experiment" / "paper.yaml").grid.items()}


def table_time(runs: pd.DataFrame) -> pd.DataFrame:
    """Table 2: train and test time per controller and lookahead, ours beside the paper's (one row per
    controller that does not use the lookahead, with none)."""
    rows = []
    for (ctrl, k), grp in runs.groupby(["controller", "lookahead"], dropna=False):
        key = None if pd.isna(k) else int(k)
        row: dict[str, object] = {"controller": ctrl, "lookahead": k}
        for prog in PROGRAMS:
            r = grp[grp["program"] == prog]
            train = metric(r, "train/time_s")
            test = metric(r, "test/time_per_day_s")
            row[f"{prog}_train_s"] = float(train.mean()) if len(r) else np.nan
            row[f"{prog}_test_s"] = float(test.mean()) if len(r) else np.nan
            row[f"{prog}_paper_train_s"] = paper_train_s(ctrl, key, prog)
            row[f"{prog}_paper_test_s"] = paper_test_s(ctrl, key, prog)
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
    The cells of a controller that does not use the lookahead are filled by any run of it in the program,
    whatever its K."""
    grid = paper_grid() if grid is None else grid
    facts = ControllerFacts.of_runs(runs)
    have = {(p, c, None if pd.isna(k) else int(k)) for p, c, k in
            zip(runs.get("program", []), runs.get("controller", []), runs.get("lookahead", []), strict=True)}
    return [f"{p}/{c}/K={k}" for p in PROGRAMS for c, ks in grid.items() for k in ks
            if (p, c, k if facts[c].uses_lookahead else None) not in have]


def _write(df: pd.DataFrame, out: Path, stem: str) -> list[str]:
    """``stem.csv`` and ``stem.md``; no lookahead (a controller that uses none) is an empty field in the CSV, "-" in the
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


