"""Identify the five-zone ROM from operating data and write it as a model file.

    python -m lbcx.cli.identify DATA [--out runs/identified.yaml] [--held-out-days 7] [--train-days N]
                                [--method output_error|one_step] [--prior MODEL] [--figure FILE]

``DATA``: a CSV or parquet trajectory table (``timestamp``, ``T_1..T_5``, ``m_1..m_5``,
``T_supply``, ``T_oa``, ``Q_solar_1..5``), or the run id of an lbcx run in the MLflow store in use
(``MLFLOW_TRACKING_URI``; default the embedded one), whose ``trajectories.parquet`` it reads.  The
last ``--held-out-days`` days are held out; the model is fitted on the ``--train-days`` before
them (default all).  ``C``, ``mean_output``, the neighbours and the HVAC coefficients come from
``--prior`` (default the published ``models.p``).  Prints per zone the one-step and 24-hour
open-loop RMSE on the held-out days and the coefficients with their standard errors; writes the
model file (``building.model=<file>`` runs lbcx on it) and a figure of predicted against measured
zone temperatures on the held-out days.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pandas as pd

from lbcx.building.physics import Building
from lbcx.cli import entry
from lbcx.identify import identify, load_trajectories, open_loop_rmse, save_model
from lbcx.identify.fit import METHODS, coefficients, simulate
from lbcx.inputs.fetch import DataError, fetch, load_model

COEF_NAMES = ("A", "B_outdoor", "B_supply", "B_neighbour", "B_solar")


def fig_held_out(fit_building: Building, prior: Building, held_out, title: str):
    """Measured zone temperatures on the held-out days beside the identified and the prior model's open-loop
    predictions (each day from its first measurement)."""
    import matplotlib.pyplot as plt

    fitted, nominal = simulate(fit_building, held_out), simulate(prior, held_out)
    n = held_out.T.shape[1]
    hours = np.arange(held_out.n_days * n) / 12.0
    fig, axes = plt.subplots(5, 1, figsize=(12, 11), sharex=True)
    for z, ax in enumerate(axes):
        ax.plot(hours, held_out.T[:, :, z].ravel(), color="k", lw=1, label="measured")
        ax.plot(hours, fitted[:, :, z].ravel(), color="C0", lw=1, label="identified, open loop")
        ax.plot(hours, nominal[:, :, z].ravel(), color="C1", lw=0.8, ls="--", label="prior model, open loop")
        ax.set(ylabel=f"T_{z + 1} (C)")
    axes[0].legend(loc="upper right", ncol=3, fontsize=8)
    axes[0].set_title(title)
    axes[-1].set(xlabel="hours from the first held-out day 00:00")
    fig.tight_layout()
    return fig


def main(argv: list[str] | None = None) -> pd.DataFrame:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("data", help="a trajectory CSV/parquet file, or an lbcx run id")
    parser.add_argument("--out", default="runs/identified.yaml", help="the model file to write")
    parser.add_argument("--held-out-days", type=int, default=7)
    parser.add_argument("--train-days", type=int, default=None, help="days fitted, just before the held-out ones")
    parser.add_argument("--method", choices=METHODS, default="output_error")
    parser.add_argument("--prior", default=None, help="model file giving C, mean_output, neighbours, HVAC")
    parser.add_argument("--figure", default=None, help="default: the model file's name with .png")
    args = parser.parse_args(argv)
    if args.prior and not Path(args.prior).expanduser().is_file():
        raise DataError(f"--prior {args.prior}: file not found (a model file, e.g. from --out, or models.p)")
    traj = load_trajectories(args.data)
    held = args.held_out_days
    if held < 1 or held >= traj.n_days:
        parser.error(f"--held-out-days {held}: {traj.source} has {traj.n_days} days; hold out 1..{traj.n_days - 1}")
    n_train = traj.n_days - held if args.train_days is None else args.train_days
    if not 1 <= n_train <= traj.n_days - held:
        parser.error(f"--train-days {n_train}: 1..{traj.n_days - held} days lie before the {held} held out")
    train = traj.subset(slice(traj.n_days - held - n_train, traj.n_days - held))
    held_out = traj.subset(slice(traj.n_days - held, traj.n_days))
    prior = Building.from_model(load_model(Path(args.prior).expanduser() if args.prior else fetch("models.p")))
    fit = identify(train, prior, args.method, held_out)
    table = pd.DataFrame({"zone": [f"T_{z + 1}" for z in range(5)],
                          "held_out_one_step_rmse_k": fit.stats["held_out_one_step_rmse_k"],
                          "held_out_24h_open_loop_rmse_k": fit.stats["held_out_open_loop_rmse_k"],
                          "prior_24h_open_loop_rmse_k": open_loop_rmse(prior, held_out).tolist()})
    coef, se = coefficients(fit.building), fit.stderr
    coefs = pd.DataFrame({f"{name}": [f"{coef[i, z]:.6g} +- {se[i, z]:.2g}" for z in range(5)]
                          for i, name in enumerate(COEF_NAMES)}, index=[f"zone {z + 1}" for z in range(5)])
    out = save_model(args.out, fit.building, {
        "source": traj.source, "method": fit.method, "seconds": round(fit.seconds, 3),
        "train_days": [train.days[0], train.days[-1], train.n_days],
        "held_out_days": [held_out.days[0], held_out.days[-1], held_out.n_days],
        "stderr": {"A": se[0], "B": se[1:]}, "rmse_k": fit.stats})
    figure = Path(args.figure) if args.figure else out.with_suffix(".png")
    title = (f"{traj.source}: held-out days {held_out.days[0]}..{held_out.days[-1]}, fitted on {train.n_days} days "
             f"({fit.method})")
    fig = fig_held_out(fit.building, prior, held_out, title)
    figure.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(figure, dpi=110)
    with pd.option_context("display.width", 200):
        print(f"identified from {train.n_days} days of {traj.source} in {fit.seconds:.1f} s ({fit.method})")
        print(table.round(4).to_string(index=False))
        print(coefs.to_string())
    print(f"model file: {out}  (run lbcx on it: python run.py building.model={out})\nfigure: {figure}")
    return table


if __name__ == "__main__":
    entry(main)
