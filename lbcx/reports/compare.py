"""Paired comparisons on the test days, wins, and the paper's findings as checks (for the reports).

Every comparison pairs two cells (program, controller, lookahead) on the test days they share,
each cell's daily cost averaged over its seeds; :mod:`lbcx.reports.stats` gives the intervals.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy import stats as sps

from lbcx.reports.runs import PROGRAMS, artifact
from lbcx.reports.stats import fmt, paired_interval, wins

log = logging.getLogger(__name__)

Cell = tuple[str, str, object]  # program, controller, lookahead (<NA> for a controller that does not use one)


def cell_label(controller: str, lookahead: object) -> str:
    return controller if pd.isna(lookahead) else f"{controller}-{int(lookahead)}"


def daily_costs(rel: pd.DataFrame) -> dict[Cell, pd.DataFrame]:
    """Per cell of ``rel`` (one row per cell, its seeds' ``run_ids`` in its ``store``): the test days' cost
    averaged over the seeds, and the day's mean outdoor temperature; columns ``cost``, ``mean_T_oa``, by date."""
    out = {}
    for _, r in rel.iterrows():
        frames = []
        for run_id in str(r["run_ids"]).split(","):
            try:
                path = artifact(run_id, r["store"], "daily.csv")
            except Exception as err:  # a run without artifacts is reported, not fatal
                log.warning("run %s: no daily.csv (%s)", run_id, err)
                continue
            frames.append(pd.read_csv(path)[["date", "cost", "mean_T_oa"]])
        if frames:
            out[(r["program"], r["controller"], r["lookahead"])] = pd.concat(frames).groupby("date").mean()
    return out


def find_cell(daily: dict[Cell, pd.DataFrame], program: str, controller: str, lookahead: object = None):
    """The cell's days; a cell without a lookahead (its controller uses none) whatever the K asked for."""
    for (p, c, k), d in daily.items():
        if p == program and c == controller and (pd.isna(k) or lookahead is None or k == lookahead):
            return d
    return None


def compare(a: pd.DataFrame, b: pd.DataFrame) -> tuple[float, float, float, int]:
    """``(rel, low, high, days)``: ``a``'s mean cost over ``b``'s on their common days, paired interval."""
    both = a[["cost"]].join(b[["cost"]], lsuffix="_a", rsuffix="_b", how="inner")
    if both.empty:
        return float("nan"), float("nan"), float("nan"), 0
    return (*paired_interval(both["cost_a"].to_numpy(), both["cost_b"].to_numpy()), len(both))


def references(controller: str, lookahead: object) -> list[tuple[str, str, object]]:
    """What a cell is compared with: OPT; MPC at the same K (for a cell with a lookahead: MPC-C, MPC-CL, DPC,
    RLC, ...); MPC-48 (MPC-CL)."""
    refs = [("opt", "opt", None)]
    if not pd.isna(lookahead) and controller != "mpc":
        refs.append((f"mpc-{int(lookahead)}", "mpc", lookahead))
    if controller == "mpccl":
        refs.append(("mpc-48", "mpc", 48))
    return refs


def table_comparisons(rel: pd.DataFrame, daily: dict[Cell, pd.DataFrame]) -> pd.DataFrame:
    """Each cell against its :func:`references` on the same test days: the relative difference of the
    mean daily cost (negative: cheaper) with its paired bootstrap interval over the days."""
    rows = []
    for _, r in rel.iterrows():
        if r["controller"] == "opt":
            continue
        mine = daily.get((r["program"], r["controller"], r["lookahead"]))
        for name, ctrl, k in references(r["controller"], r["lookahead"]):
            ref = find_cell(daily, r["program"], ctrl, k)
            if mine is None or ref is None:
                continue
            diff, low, high, n = compare(mine, ref)
            rows.append({"program": r["program"], "controller": r["controller"], "lookahead": r["lookahead"],
                         "against": name, "rel_diff": diff, "low": low, "high": high, "days": n,
                         "seeds": r["seeds"], "rel_diff (95% CI over days)": fmt(diff, low, high, 4)})
    return pd.DataFrame(rows)


def table_wins(best: pd.DataFrame, daily: dict[Cell, pd.DataFrame], program: str) -> pd.DataFrame:
    """On how many of the program's test days each controller (at its best lookahead, and OPT) costs
    less than each other one."""
    cells = [("opt", None)] + [(c, k) for c, k in zip(best.loc[best["program"] == program, "controller"],
                                                      best.loc[best["program"] == program, "lookahead"], strict=True)]
    costs = {cell_label(c, k): find_cell(daily, program, c, k) for c, k in cells}
    frame = pd.concat({n: d["cost"] for n, d in costs.items() if d is not None}, axis=1).dropna()
    return wins(frame).reset_index()


# --- the paper's findings ------------------------------------------------------------------------
# Each claim is about the controllers the paper names, so the checks name them too.

#: The kinds Figure 8 ranks, those its best-of-kind claims are about.
FIGURE8_KINDS = ("mpc", "mpcc", "mpccl", "dpc", "rlc")
#: The learners whose degradation on the hottest PC days the paper claims (Figure 12).
FIGURE12_LEARNERS = ("dpc", "rlc")


@dataclass(frozen=True)
class Claim:
    """One of the paper's qualitative findings and how this store's runs check it."""

    text: str
    check: Callable[[pd.DataFrame, dict[Cell, pd.DataFrame]], tuple[str, str]]


def _pair(daily: dict[Cell, pd.DataFrame], program: str, a: tuple[str, object], b: tuple[str, object]):
    da, db = find_cell(daily, program, *a), find_cell(daily, program, *b)
    return None if da is None or db is None else compare(da, db)


def _mpc_falls(rel: pd.DataFrame, daily: dict[Cell, pd.DataFrame]) -> tuple[str, str]:
    found = {p: _pair(daily, p, ("mpc", 48), ("mpc", 3)) for p in PROGRAMS}
    have = {p: v for p, v in found.items() if v is not None}
    if not have:
        return "not enough runs", "needs MPC at K=3 and K=48"
    text = "; ".join(f"{p.upper()} MPC-48 vs MPC-3 {fmt(*v[:3], 3)}" for p, v in have.items())
    return ("reproduced" if all(v[2] < 0 for v in have.values()) else "not reproduced"), text


def _within_opt(controller: str, k: int, program: str, bound: float):
    def check(rel: pd.DataFrame, daily: dict[Cell, pd.DataFrame]) -> tuple[str, str]:
        v = _pair(daily, program, (controller, k), ("opt", None))
        if v is None:
            return "not enough runs", f"needs {controller.upper()}-{k} and OPT on {program.upper()}"
        seeds = rel[(rel["program"] == program) & (rel["controller"] == controller) & (rel["lookahead"] == k)]
        n = int(seeds["seeds"].iloc[0]) if len(seeds) else 0
        verdict = "reproduced" if v[2] <= bound else "not reproduced"
        return verdict, f"vs OPT {fmt(*v[:3], 3)} over {v[3]} days, {n} seed(s); bound +{bound:.0%}"
    return check


def _mpccl_vs(ref_k: int, bound: float):
    def check(rel: pd.DataFrame, daily: dict[Cell, pd.DataFrame]) -> tuple[str, str]:
        v = _pair(daily, "tou", ("mpccl", 12), ("mpc", ref_k))
        if v is None:
            return "not enough runs", f"needs MPC-CL-12 and MPC-{ref_k} on TOU"
        return ("reproduced" if v[2] <= bound else "not reproduced"), f"TOU: {fmt(*v[:3], 3)} (bound {bound:+.0%})"
    return check


def _mpcc_beats_mpc_pc(rel: pd.DataFrame, daily: dict[Cell, pd.DataFrame]) -> tuple[str, str]:
    ks = sorted(int(k) for k in rel.loc[(rel["program"] == "pc") & (rel["controller"] == "mpcc"), "lookahead"])
    pairs = {k: _pair(daily, "pc", ("mpcc", k), ("mpc", k)) for k in ks}
    pairs = {k: v for k, v in pairs.items() if v is not None}
    if not pairs:
        return "not enough runs", "needs MPC and MPC-C on PC at the same K"
    better = [k for k, v in pairs.items() if v[2] < 0]
    verdict = "reproduced" if len(better) > len(pairs) / 2 else "not reproduced"
    return verdict, f"MPC-C cheaper (interval below 0) at K = {better or 'none'} of {sorted(pairs)}"


def _mean_difference(a: np.ndarray, b: np.ndarray, axis: int = -1) -> np.ndarray:
    return a.mean(axis=axis) - b.mean(axis=axis)


def hottest_fifth(days: pd.DataFrame) -> pd.Series:
    """The days (rows) whose mean outdoor temperature is in the top fifth of ``days``."""
    return days["mean_T_oa"] >= days["mean_T_oa"].quantile(0.8)


def _hottest_pc_days(rel: pd.DataFrame, daily: dict[Cell, pd.DataFrame]) -> tuple[str, str]:
    opt = find_cell(daily, "pc", "opt")
    best = rel[(rel["program"] == "pc") & rel["controller"].isin(FIGURE12_LEARNERS)].dropna(subset=["rel_error_vs_opt"])
    if opt is None or best.empty:
        return "not enough runs", "needs OPT and DPC or RLC on PC"
    parts, verdicts = [], []
    for c, g in best.groupby("controller"):
        k = g.loc[g["rel_error_vs_opt"].idxmin(), "lookahead"]
        d = find_cell(daily, "pc", c, k).join(opt[["cost"]], rsuffix="_opt", how="inner")
        err = d["cost"] / d["cost_opt"] - 1
        hot = hottest_fifth(d)
        if hot.sum() < 2 or (~hot).sum() < 2:
            return "not enough runs", "needs at least 10 PC test days"
        res = sps.bootstrap((err[hot].to_numpy(), err[~hot].to_numpy()), _mean_difference, vectorized=True,
                            n_resamples=2000, method="percentile", rng=np.random.default_rng(0))
        low, high = res.confidence_interval
        parts.append(f"{cell_label(c, k)}: error on the hottest fifth of days minus the rest "
                     f"{fmt(err[hot].mean() - err[~hot].mean(), low, high, 3)}")
        verdicts.append(low > 0)
    return ("reproduced" if all(verdicts) else "not reproduced"), "; ".join(parts)


def _best_of_kind(program: str, top: tuple[str, ...]):
    """The paper's best-of-kind ranking (Figure 8): ``top`` are the kinds it names best on ``program``;
    reproduced when this store's best cells of those kinds are its best ones too."""
    kinds = FIGURE8_KINDS

    def check(rel: pd.DataFrame, daily: dict[Cell, pd.DataFrame]) -> tuple[str, str]:
        r = rel[(rel["program"] == program) & rel["controller"].isin(kinds)].dropna(subset=["rel_error_vs_opt"])
        best = r.loc[r.groupby("controller")["rel_error_vs_opt"].idxmin()].sort_values("rel_error_vs_opt")
        if len(best) < len(kinds):
            return "not enough runs", f"needs every kind on {program.upper()} (have {sorted(best['controller'])})"
        ranked = [(c, k) for c, k in zip(best["controller"], best["lookahead"], strict=True)]
        text = ", ".join(f"{cell_label(c, k)} {v:+.1%}" for (c, k), v in zip(ranked, best["rel_error_vs_opt"],
                                                                               strict=True))
        v = _pair(daily, program, ranked[len(top) - 1], ranked[len(top)])
        gap = f"; {cell_label(*ranked[len(top) - 1])} vs {cell_label(*ranked[len(top)])} {fmt(*v[:3], 3)}" if v else ""
        verdict = "reproduced" if {c for c, _ in ranked[:len(top)]} == set(top) else "not reproduced"
        return verdict, f"{program.upper()} best of each kind: {text}{gap}"
    return check


def _rlc_beats_short_mpc(rel: pd.DataFrame, daily: dict[Cell, pd.DataFrame]) -> tuple[str, str]:
    parts, verdicts = [], []
    for p in PROGRAMS:
        for other in ("mpc", "mpcc"):
            v = _pair(daily, p, ("rlc", 3), (other, 3))
            if v is not None:
                parts.append(f"{p.upper()} RLC-3 vs {other.upper()}-3 {fmt(*v[:3], 3)}")
                verdicts.append(v[2] < 0)
    if not verdicts:
        return "not enough runs", "needs RLC-3 beside MPC-3 or MPC-C-3 on a program"
    return ("reproduced" if all(verdicts) else "not reproduced"), "; ".join(parts)


CLAIMS = (
    Claim("MPC's error falls as its lookahead grows (Figure 7).", _mpc_falls),
    Claim("DPC-3 is within a few percent (5%) of OPT on TOU.", _within_opt("dpc", 3, "tou", 0.05)),
    Claim("RLC-3 is near OPT on TOU (within 10%; the paper: +10.1%).", _within_opt("rlc", 3, "tou", 0.10)),
    Claim("RLC, the one controller without a model, beats MPC and MPC-C at the short lookahead (K=3).",
          _rlc_beats_short_mpc),
    Claim("DPC is the best of its kind on TOU (Figure 8).", _best_of_kind("tou", ("dpc",))),
    Claim("DPC and MPC are the two best kinds on RTP (Figure 8).", _best_of_kind("rtp", ("dpc", "mpc"))),
    Claim("MPC-C is the best of its kind on PC (Figure 8).", _best_of_kind("pc", ("mpcc",))),
    Claim("MPC-CL-12 is close to MPC-48 on TOU (no more than 2% dearer).", _mpccl_vs(48, 0.02)),
    Claim("MPC-CL-12 is well below MPC-12 on TOU (at least 10% cheaper).", _mpccl_vs(12, -0.10)),
    Claim("MPC-C beats MPC on PC.", _mpcc_beats_mpc_pc),
    Claim("The learners (DPC, RLC) degrade on the hottest PC test days, out of their training "
          "distribution (Figure 12).", _hottest_pc_days),
)


def paper_claims(rel: pd.DataFrame, daily: dict[Cell, pd.DataFrame]) -> pd.DataFrame:
    """Each claim of :data:`CLAIMS`: reproduced, not reproduced or not enough runs, and the evidence."""
    rows = []
    for claim in CLAIMS:
        verdict, evidence = claim.check(rel, daily)
        rows.append({"claim": claim.text, "this store": verdict, "evidence (95% intervals)": evidence})
    return pd.DataFrame(rows)
