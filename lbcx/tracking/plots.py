"""Figures drawn from run results, shared by the runs' own artifacts and the reports.

``fig_hottest_day`` draws one day of a run's trajectories (each run's
``hottest_day.png``, the reports' Figures 9-11) and returns the matplotlib
figure; :func:`save` writes and closes it.  The reports' other figures are
:mod:`lbcx.reports.figures`.
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd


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


def legend_below(ax, handles: list | None = None, labels: list[str] | None = None, ncol: int = 4,
                 below: float = 0.2) -> None:
    """The axes' legend under its x label, so that it covers no data: its top ``below`` axes heights
    under the axes (short axes need a larger fraction to clear their label)."""
    if handles is None:
        handles, labels = ax.get_legend_handles_labels()
    if handles:
        ax.legend(handles, labels, loc="upper center", bbox_to_anchor=(0.5, -below), ncol=ncol, frameon=False)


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
