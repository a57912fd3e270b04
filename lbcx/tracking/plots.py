"""Figures drawn from run results, shared by the runs' own artifacts and the reports.

``fig_hottest_day`` draws one day of a run's trajectories (each run's
``hottest_day.png``, the reports' Figures 9-11); ``fig_rel_error`` the
relative error against the lookahead (Figure 7).  Each returns a matplotlib
figure; :func:`save` writes and closes it.
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd

PROGRAMS = ("tou", "rtp", "pc")
#: Controllers that do not look ahead: one cell per setting, a level in Figure 7.
K_FREE = ("opt", "rbc", "replay", "constant")


def headless() -> None:
    """Draw off-screen (Agg), before any figure exists: runs and reports write files, never open windows."""
    import matplotlib

    matplotlib.use("Agg")


def save(fig, path: Path) -> None:
    """Write a figure (Agg, 110 dpi) and close it."""
    import matplotlib.pyplot as plt

    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


#: Figure 7's controllers in a fixed order, so that each has the same colour, marker and line style in every panel.
ORDER = (*K_FREE, "mpc", "mpcc", "mpccl", "dpc", "rlc")
#: Markers and line styles of the K-dependent controllers: hollow markers of other shapes and shrinking sizes
#: (nested where points coincide) and other dashes keep lines that coincide (MPC and MPC-C often do) in sight.
MARKERS = ("o", "s", "^", "D", "v", "P")
MARKER_SIZES = (11, 7, 9, 5, 8, 6)
LINESTYLES = ("-", "--", "-.", ":", (0, (5, 1)), (0, (3, 1, 1, 1, 1, 1)))
#: Line styles of the K-free controllers' levels (no marker).
LEVELS = (":", "--", "-.", (0, (1, 3)))


def palette(names) -> dict[str, str]:
    """Each controller's colour, the same in every figure and panel: its place in ``ORDER``, and names
    outside it after those, in sorted order (matplotlib's ten colours, so a second name outside
    ``ORDER`` shares OPT's)."""
    others = sorted(set(names) - set(ORDER))
    return {c: f"C{(ORDER.index(c) if c in ORDER else len(ORDER) + others.index(c)) % 10}" for c in names}


def legend_below(ax, handles: list | None = None, labels: list[str] | None = None, ncol: int = 4,
                 below: float = 0.2) -> None:
    """The axes' legend under its x label, so that it covers no data: its top ``below`` axes heights
    under the axes (short axes need a larger fraction to clear their label)."""
    if handles is None:
        handles, labels = ax.get_legend_handles_labels()
    if handles:
        ax.legend(handles, labels, loc="upper center", bbox_to_anchor=(0.5, -below), ncol=ncol, frameon=False)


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


def fig_rel_error(rel: pd.DataFrame):
    """Figure 7: relative error vs OPT against the lookahead, a panel per program.  K-dependent controllers
    are lines, each with its own colour, marker and line style; K-free ones (OPT at 0, RBC, ...) horizontal
    levels; every one named in the panel's legend.  The line is the mean over seeds; with ``rel_by_seed``,
    each seed's error is a small dot beside it (the intervals are in the tables: a t band over two
    seeds can span the figure).  A panel whose errors reach beyond ``SYMLOG_BEYOND`` gets a symmetric log
    axis (linear within ``SYMLOG_LINEAR`` of zero), so one controller far off leaves the others readable."""
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(PROGRAMS), figsize=(14, 4.8))
    for ax, prog in zip(axes, PROGRAMS, strict=True):
        d = rel[rel["program"] == prog].dropna(subset=["rel_error_vs_opt"])
        names = sorted(d["controller"].unique(), key=lambda c: (ORDER.index(c) if c in ORDER else len(ORDER), c))
        n_free = n_k = 0
        colors = palette(names)
        for c in names:
            color = colors[c]
            rows = d[d["controller"] == c]
            if c in K_FREE:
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
        ax.set_xticks(ks)  # the lookaheads run (none: only K-free levels, whose x means nothing)
        if not names:
            ax.text(0.5, 0.5, "no runs", transform=ax.transAxes, ha="center", va="center", color="grey")
        ax.set(title=prog.upper(), xlabel="lookahead K (5-min steps)", ylabel="relative error vs OPT")
        legend_below(ax)
    return fig


def fig_hottest_day(traj: pd.DataFrame, date: str, title: str):
    """Figures 9-11: zone temperatures with the comfort band, controls (air flows, supply air temperature on
    its own axis) and power (with the PC limit where there is one) over one day; each panel's legend, every
    line in it, under the panel."""
    import matplotlib.pyplot as plt
    import seaborn as sns

    day = traj[traj["date"] == date]
    hour = day["step"].to_numpy() / 12.0
    with sns.axes_style("whitegrid"):
        fig, axes = plt.subplots(1, 3, figsize=(16, 5))
    for z in range(1, 6):
        axes[0].plot(hour, day[f"T_{z}"], label=f"T_{z}")
    axes[0].fill_between(hour, day["band_lo"], day["band_hi"], color="green", alpha=0.1, label="comfort band")
    axes[0].set(ylabel="zone temperature (C)", title="temperatures")
    for z in range(1, 6):
        axes[1].plot(hour, day[f"m_{z}"], label=f"m_{z}")
    supply = axes[1].twinx()
    supply.plot(hour, day["T_supply"], color="black", ls="--", label="T_supply")
    supply.set_ylabel("supply air (C)")
    supply.grid(False)
    axes[1].set(ylabel="air flow (kg/s)", title="controls")
    for col in ("p_chiller", "p_fan", "p_total"):
        axes[2].plot(hour, day[col], label=col)
    if "limit" in day:
        axes[2].plot(hour, day["limit"], color="red", ls=":", label="limit")
    axes[2].set(ylabel="power (kW)", title="power")
    for ax in axes:
        ax.set_xlabel("hour of day")
    legend_below(axes[0], ncol=3)
    handles, labels = (a + b for a, b in zip(axes[1].get_legend_handles_labels(),
                                             supply.get_legend_handles_labels(), strict=True))
    legend_below(axes[1], handles, labels, ncol=3)
    legend_below(axes[2], ncol=4)
    fig.suptitle(title)
    return fig
