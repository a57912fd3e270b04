"""The report's robustness section: regret under forecast error, plant mismatch and a climate shift.

Under each condition (``conf/condition/``, tag ``condition``) a cell's daily costs are paired with
those of OPT under the same condition, which knows the true weather and the true building and runs
on the test site: their relative difference is the regret against perfect information, what the
condition costs a controller on top of its own sub-optimality.  Each regret comes with a paired
bootstrap interval over the test days (the cell's seeds averaged per day) and, for the learners,
the mean and t interval over seeds.  Written to the report's folder:

* ``robustness_regret.{md,csv}``: every cell under every condition, both intervals (the long table);
* ``robustness_forecast.md``, ``robustness_plant.md``, ``robustness_sensors.md``: regret against forecast
  error, against plant mismatch and against plant mismatch read through noisy sensors, one row per
  cell, one column per condition in order of severity;
* ``robustness_climate.md``: each cell in distribution (the training site's test month), on the
  hottest fifth of those days, and on another site;
* ``robustness_ranking.md``: the largest changes of each cell's rank against perfect information;
* ``fig_robust_forecast.png``, ``fig_robust_plant.png``, ``fig_robust_sensors.png``: regret against the
  condition, a line per cell, per program;
* ``robustness_findings.md``: which controller degrades least and most, where the ranking changes,
  in words generated from the numbers.
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import permutations

import numpy as np
import pandas as pd

from lbcx.reports.compare import Cell, cell_label, compare, daily_costs, find_cell, hottest_fifth
from lbcx.reports.facts import ControllerFacts, kind_of
from lbcx.reports.runs import PROGRAMS, markdown, table_rel_error
from lbcx.reports.stats import fmt, seed_interval
from lbcx.reports.style import LINESTYLES, MARKERS, palette
from lbcx.tracking.plots import headless, legend_below, save

#: The pseudo-condition of the perfect condition's runs scored on the hottest fifth of their test days.
HOTTEST = "perfect, hottest fifth"
#: The families with an axis of severity: a table and a figure each.
AXES = {"forecast": "forecast error", "plant": "plant mismatch", "sensors": "plant mismatch, noisy sensors"}
#: The changes of rank the findings name.
TOP_CHANGES = 3
#: Fewer paired test days than this support no claim that two cells swapped order.
MIN_DAYS = 5


@dataclass(frozen=True)
class Scored:
    """One condition's cells: what it is (``family``, ``severity``), each cell's error over seeds (``rel``,
    as :func:`table_rel_error` gives it) and its daily test costs (``daily``, by cell).  Under a condition
    run on several buildings (plant seeds), ``daily`` is indexed by (plant seed, date) and ``rel``'s
    error and interval are over the buildings (each building's error the mean of its seeds)."""

    family: str
    severity: float
    rel: pd.DataFrame
    daily: dict[Cell, pd.DataFrame]
    seed_intervals: bool = True
    buildings: int = 1


def score_conditions(runs: pd.DataFrame) -> tuple[dict[str, Scored], list[str]]:
    """Per condition of ``runs`` (:func:`lbcx.reports.runs.load_condition_runs`), its cells scored, and notes
    naming what could not be.  A condition without its own OPT run borrows the OPT of another with the
    same baseline key (a forecast changes no baseline: OPT reads the true weather).  A condition run on
    several buildings pools them (:func:`pool_buildings`), each against its own OPT.  When some condition
    other than perfect has runs, the perfect condition's cells are also scored on the hottest fifth of
    OPT's test days (:data:`HOTTEST`, family ``climate``, no interval over seeds: the seeds' errors are
    over all days)."""
    out, notes = {}, []
    opts = runs[runs["controller"] == "opt"]
    seeds = runs["plant_seed"] if "plant_seed" in runs else pd.Series(pd.NA, index=runs.index)
    for cond, g in runs.groupby("condition", sort=False):
        parts = {}
        for seed, b in g.groupby(seeds[g.index], sort=True, dropna=False):
            for prog, p in b.groupby("program", sort=False):
                if not (p["controller"] == "opt").any() and "tags.baseline_key" in runs:
                    same = opts[opts["tags.baseline_key"] == p["tags.baseline_key"].iloc[0]].head(1)
                    if same.empty:
                        where = cond if pd.isna(seed) else f"{cond} (plant seed {seed})"
                        notes.append(f"{where}/{prog}: no OPT run of its baseline key, so no regret")
                    b = pd.concat([b, same])
            rel = table_rel_error(b)
            parts[seed] = (rel, daily_costs(rel))
        family, severity = str(g["family"].iloc[0]), float(g["severity"].iloc[0])
        if len(parts) == 1:
            ((rel, daily),) = parts.values()
            out[cond] = Scored(family, severity, rel, daily)
        else:
            out[cond] = Scored(family, severity, *pool_buildings(parts), buildings=len(parts))
    if "perfect" in out and any(sc.family != "perfect" for sc in out.values()):
        perfect, hot = out["perfect"], {}
        for prog in PROGRAMS:
            opt = find_cell(perfect.daily, prog, "opt")
            if opt is not None:
                days = opt.index[hottest_fifth(opt)]
                hot |= {k: d.loc[d.index.intersection(days)] for k, d in perfect.daily.items() if k[0] == prog}
        out[HOTTEST] = Scored("climate", 0.5, perfect.rel, hot, seed_intervals=False)
    return out, notes


def pool_buildings(parts: dict[object, tuple[pd.DataFrame, dict[Cell, pd.DataFrame]]]
                   ) -> tuple[pd.DataFrame, dict[Cell, pd.DataFrame]]:
    """One condition's buildings (``{plant seed: (rel, daily)}``) as one: each cell's daily costs indexed
    by (plant seed, date), so a paired comparison pairs a building's day with the same building's day;
    its error the mean of the buildings' errors, with the t interval over the buildings (``rel_low``,
    ``rel_high``) and their number (``buildings``)."""
    rels = pd.concat([rel.assign(plant_seed=seed) for seed, (rel, _) in parts.items()], ignore_index=True)
    rows = []
    for _, g in rels.groupby(["program", "controller", "lookahead"], dropna=False, sort=True):
        mean, low, high, n = seed_interval(g["rel_error_vs_opt"])
        rows.append({**g.iloc[0].to_dict(), "rel_error_vs_opt": mean, "rel_low": low, "rel_high": high,
                     "seeds": int(g["seeds"].max()), "buildings": n,
                     "rel_error (95% CI over seeds)": fmt(mean, low, high, 4),
                     "cost_mean": g["cost_mean"].mean(), "run_ids": ",".join(g["run_ids"])})
    cells = {cell for _, daily in parts.values() for cell in daily}
    daily = {cell: pd.concat({seed: d[cell] for seed, (_, d) in parts.items() if cell in d}, names=["plant_seed"])
             for cell in cells}
    return pd.DataFrame(rows).drop(columns="plant_seed"), daily


def table_regret(scored: dict[str, Scored]) -> pd.DataFrame:
    """One row per (condition, program, cell) but OPT: ``regret`` against that condition's OPT on the same
    test days with its paired interval over the days (``low``, ``high``, ``days``; over each building's
    days against its own OPT when the condition has several buildings: ``buildings``, those the cell ran
    on), and the mean of the seeds' errors with its interval (``seed_mean``, ``seed_low``, ``seed_high``)
    or, over several buildings, the mean of the buildings' errors with the interval over buildings
    (``building_mean``, ...); only the cells run under some condition other than perfect (none without one)."""
    rows = []
    for cond, sc in scored.items():
        for _, r in sc.rel[sc.rel["controller"] != "opt"].iterrows():
            mine = sc.daily.get((r["program"], r["controller"], r["lookahead"]))
            opt = find_cell(sc.daily, r["program"], "opt")
            if mine is None or opt is None:
                continue
            spread = (r["rel_error_vs_opt"], r["rel_low"], r["rel_high"]) if sc.seed_intervals else (np.nan,) * 3
            over = ("building_mean", "building_low", "building_high") if sc.buildings > 1 else \
                ("seed_mean", "seed_low", "seed_high")
            rows.append({"condition": cond, "family": sc.family, "severity": sc.severity, "program": r["program"],
                         "controller": r["controller"], "lookahead": r["lookahead"],
                         "cell": cell_label(r["controller"], r["lookahead"]), "seeds": r["seeds"],
                         "buildings": int(r["buildings"]) if sc.buildings > 1 else 1, **_regret(mine, opt),
                         "seed_mean": np.nan, "seed_low": np.nan, "seed_high": np.nan,
                         "building_mean": np.nan, "building_low": np.nan, "building_high": np.nan,
                         **dict(zip(over, spread, strict=True))})
    out = pd.DataFrame(rows)
    if out.empty:
        return out
    out["lookahead"] = out["lookahead"].astype("Int64")
    real = (out["family"] != "perfect") & (out["condition"] != HOTTEST)
    shifted = out.loc[real, ["program", "cell"]].drop_duplicates()
    out = out.merge(shifted, on=["program", "cell"])
    return out.sort_values(["family", "severity", "program", "cell"], key=_family_order).reset_index(drop=True)


def _regret(mine: pd.DataFrame, opt: pd.DataFrame) -> dict[str, object]:
    regret, low, high, days = compare(mine, opt)
    return {"regret": regret, "low": low, "high": high, "days": days,
            "regret (95% CI over days)": fmt(regret, low, high, 4)}


def _family_order(col: pd.Series) -> pd.Series:
    order = ["perfect", *AXES, "climate"]
    return col.map(lambda f: order.index(f) if f in order else len(order)) if col.name == "family" else col


def _cell_order(cells: pd.DataFrame, facts: ControllerFacts) -> list[tuple[str, str]]:
    """(program, cell) by program, then controller kind in the figures' order (its class's ``order``), the
    plain cell of a kind before its variants."""
    key = {c: (facts[c].order, c != kind_of(c)) for c in cells["controller"]}
    return sorted(set(zip(cells["program"], cells["cell"], strict=True)),
                  key=lambda pc: (PROGRAMS.index(pc[0]) if pc[0] in PROGRAMS else 9,
                                  key[cells.loc[cells["cell"] == pc[1], "controller"].iloc[0]], pc[1]))


def table_by_condition(regret: pd.DataFrame, families: tuple[str, ...], facts: ControllerFacts) -> pd.DataFrame:
    """One row per (program, cell), one column per condition of ``families`` (and perfect) in order of
    severity: ``regret [low, high]`` over the test days; the cells in the figures' order."""
    d = regret[regret["family"].isin(("perfect", *families))]
    if d.empty:
        return pd.DataFrame()
    conds = list(d.sort_values(["family", "severity"], key=_family_order)["condition"].drop_duplicates())
    wide = d.pivot_table(index=["program", "cell"], columns="condition", values="regret (95% CI over days)",
                         aggfunc="first")
    cells = pd.MultiIndex.from_tuples(_cell_order(d, facts), names=["program", "cell"])
    return wide.reindex(index=cells, columns=conds).fillna("-").reset_index()


def ranking_changes(regret: pd.DataFrame, scored: dict[str, Scored]) -> pd.DataFrame:
    """Every pair of cells of a program whose order by regret under a condition is the reverse of their
    order with perfect information: ``ahead`` (the one with less regret with perfect information) and
    ``behind``, the ranks of ``ahead`` (1: least regret) under both, and the relative difference of
    their mean costs (ahead over behind, paired on the test days, with its interval) under both;
    ``supported``: the interval lies below 0 with perfect information and above 0 under the condition,
    over at least :data:`MIN_DAYS` days, so the swap is more than day-to-day noise.  Supported swaps
    first, each kind by the size of the change of that difference."""
    rows = []
    perfect = regret[regret["condition"] == "perfect"]
    for (prog, cond), g in regret[regret["condition"] != "perfect"].groupby(["program", "condition"], sort=False):
        base, now = perfect[perfect["program"] == prog].set_index("cell"), g.set_index("cell")
        both = [c for c in now.index if c in base.index]
        rank_base, rank_now = base.loc[both, "regret"].rank(method="min"), now.loc[both, "regret"].rank(method="min")
        for a, b in permutations(both, 2):
            if not (base.loc[a, "regret"] < base.loc[b, "regret"] and now.loc[a, "regret"] > now.loc[b, "regret"]):
                continue
            before = _pair(scored["perfect"], prog, base.loc[a], base.loc[b])
            after = _pair(scored[cond], prog, now.loc[a], now.loc[b])
            rows.append({"program": prog, "condition": cond, "ahead": a, "behind": b,
                         "rank_perfect": int(rank_base[a]), "rank": int(rank_now[a]),
                         "ahead vs behind, perfect": fmt(*before[:3], 4),
                         "ahead vs behind, condition": fmt(*after[:3], 4),
                         "supported": bool(before[2] < 0 < after[1] and after[3] >= MIN_DAYS),
                         "shift": after[0] - before[0]})
    out = pd.DataFrame(rows)
    if out.empty:
        return out
    return out.sort_values(["supported", "shift"], ascending=False).reset_index(drop=True)


def _pair(sc: Scored, program: str, a: pd.Series, b: pd.Series) -> tuple[float, float, float, int]:
    return compare(find_cell(sc.daily, program, a["controller"], a["lookahead"]),
                   find_cell(sc.daily, program, b["controller"], b["lookahead"]))


def findings(regret: pd.DataFrame, changes: pd.DataFrame) -> list[str]:
    """Sentences from the numbers: per program, the cells that degrade least and most under forecast
    error and under plant mismatch (the mean rise of regret over the family's conditions) and under
    each climate condition; the largest supported changes of ranking."""
    lines = []
    base = regret[regret["condition"] == "perfect"].set_index(["program", "cell"])["regret"]
    known = regret.set_index(["program", "cell"]).index.isin(base.index)
    groups = [(name, regret["family"] == family) for family, name in AXES.items()]
    groups += [(cond, regret["condition"] == cond)
               for cond in regret.loc[regret["family"] == "climate", "condition"].drop_duplicates()]
    for name, mask in groups:
        d = regret[mask & known]
        for prog in [p for p in PROGRAMS if p in set(d["program"])]:
            g = d[d["program"] == prog]
            rise = (g["regret"] - g["cell"].map(base.loc[prog])).groupby(g["cell"]).mean().dropna().sort_values()
            if len(rise) < 2:
                continue
            conds = ", ".join(g["condition"].drop_duplicates())
            label = name if name == conds else f"{name} ({conds})"
            lines.append(f"{prog.upper()}, {label}: {rise.index[0]} degrades least (regret "
                         f"{_points(rise.iloc[0])} on average), {rise.index[-1]} most ({_points(rise.iloc[-1])}).")
    supported = changes[changes["supported"]] if len(changes) else changes
    for _, c in supported.head(TOP_CHANGES).iterrows():
        lines.append(f"{c['program'].upper()} under {c['condition']}: {c['behind']} overtakes {c['ahead']} "
                     f"({c['ahead']} rank {c['rank_perfect']} -> {c['rank']}; {c['ahead']} vs {c['behind']} "
                     f"{c['ahead vs behind, perfect']} with perfect information, {c['ahead vs behind, condition']} "
                     "under the condition).")
    if not len(supported):
        lines.append("No condition changes the ranking of the cells beyond the day-to-day noise of the test days.")
    if len(changes) > len(supported):
        lines.append(f"{len(changes) - len(supported)} more swap(s) of order are within that noise "
                     "(robustness_ranking.md).")
    return lines


def _points(rise: float) -> str:
    return f"{rise * 100:+.1f} points"


def fig_regret(regret: pd.DataFrame, family: str, facts: ControllerFacts):
    """Regret against the conditions of ``family`` (perfect first, in order of severity), a line per cell
    with its 95% interval over the test days, a panel per program; each kind in its class's colour."""
    import matplotlib.pyplot as plt

    d = regret[regret["family"].isin(("perfect", family))]
    progs = [p for p in PROGRAMS if p in set(d["program"])]
    if d["family"].eq(family).sum() == 0 or not progs:
        return None
    conds = list(d.sort_values(["family", "severity"], key=_family_order)["condition"].drop_duplicates())
    # A controller's colour is its kind's in every figure (mpc@identified is MPC's); each variant of a
    # kind (model source, randomised training) takes its own marker and line style.
    kind = {c: kind_of(c) for c in d["controller"]}
    colours = palette(sorted(set(kind.values())), facts)
    fig, axes = plt.subplots(1, len(progs), figsize=(6.5 * len(progs), 4.8), squeeze=False)
    for ax, prog in zip(axes[0], progs, strict=True):
        cells = [c for p, c in _cell_order(d, facts) if p == prog]
        seen: dict[str, int] = {}
        for i, cell in enumerate(cells):
            r = d[(d["program"] == prog) & (d["cell"] == cell)].set_index("condition").reindex(conds)
            k = kind[r["controller"].dropna().iloc[0]]
            j = seen[k] = seen.get(k, -1) + 1
            x = np.arange(len(conds)) + 0.06 * (i - (len(cells) - 1) / 2)  # side by side, intervals apart
            err = np.abs(np.vstack([r["regret"] - r["low"], r["high"] - r["regret"]]).astype(float))
            ax.errorbar(x, r["regret"].to_numpy(float), yerr=err, marker=MARKERS[j % len(MARKERS)], ms=5,
                        capsize=3, lw=1.3, ls=LINESTYLES[j % len(LINESTYLES)], color=colours[k], label=cell)
        ax.set_xticks(np.arange(len(conds)), [c.replace(" + ", "\n+ ") for c in conds])  # "+ sensors" below
        ax.axhline(0.0, color="grey", lw=0.8)
        ax.set(title=f"{prog.upper()}: regret vs {AXES[family]}", ylabel="regret vs OPT of the condition")
        legend_below(ax, ncol=3, below=0.22)  # under the two-line condition names
    return fig


INTRO = ("Each cell against OPT under the same condition (clairvoyant of the true weather and the true "
         "building, on the test site): the regret against perfect information.  Intervals are 95%, paired "
         "bootstrap over the test days with each cell's seeds averaged per day; the long table adds the "
         "interval over seeds.")

CONTEXT = {
    "robustness_forecast.md": "Regret against OPT with perfect information, per forecast condition (95% interval "
                              "over the test days, seeds averaged per day).",
    "robustness_plant.md": "Regret against OPT of the true building, per plant-mismatch condition.",
    "robustness_sensors.md": "Regret against OPT of the true building, per plant-mismatch condition, the "
                             "controllers reading noisy zone temperature sensors (and the models identified "
                             "from them).",
    "robustness_climate.md": "Each cell in distribution (the training site's test month), on its hottest fifth "
                             "of days, and on another test site (learners trained on the first).",
    "robustness_ranking.md": "Pairs of cells whose order by regret a condition reverses, with the paired "
                             "difference under perfect information and under the condition; supported: beyond "
                             "the day-to-day noise.",
    "robustness_regret.md": "Every cell under every condition: regret with its interval over the test days "
                            "and, for several seeds, over the seeds.",
    "robustness_findings.md": "Generated from the tables above.",
    "fig_robust_forecast.png": "Regret against forecast error, a line per cell.",
    "fig_robust_plant.png": "Regret against plant mismatch, a line per cell.",
    "fig_robust_sensors.png": "Regret against plant mismatch with noisy sensors, a line per cell.",
}


def section(runs: pd.DataFrame, out) -> list[str]:
    """Write the section's tables and figures into ``out``; their file names, in reading order (none
    without runs under a condition other than perfect)."""
    scored, notes = score_conditions(runs) if len(runs) else ({}, [])
    regret = table_regret(scored)
    if regret.empty:
        return []
    changes = ranking_changes(regret, scored)
    facts = ControllerFacts.of_runs(runs)
    tables = {f"robustness_{family}": table_by_condition(regret, (family,), facts)
              for family in (*AXES, "climate") if regret["family"].eq(family).any()}
    tables |= {"robustness_ranking": changes, "robustness_regret": regret}
    names = []
    for stem, df in tables.items():
        if len(df):
            df.to_csv(out / f"{stem}.csv", index=False)
            (out / f"{stem}.md").write_text(markdown(df))
            names.append(f"{stem}.md")
    lines = findings(regret, changes) + [f"Not scored: {n}." for n in notes]
    (out / "robustness_findings.md").write_text("".join(f"- {line}\n" for line in lines))
    names.append("robustness_findings.md")
    headless()
    for family in AXES:
        fig = fig_regret(regret, family, facts)
        if fig is not None:
            save(fig, out / f"fig_robust_{family}.png")
            names.append(f"fig_robust_{family}.png")
    return names
