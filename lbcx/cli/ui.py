"""Serve an lbcx store in MLflow's UI, printing the address of each experiment's runs table first.

    python -m lbcx.cli.ui --store sqlite:///runs/mlflow.db --port 5000     # make ui STORE=...

MLflow's own ``mlflow ui`` opens on its home page; the runs table of an lbcx experiment (one per
program, ``lbcx-tou``, ...) is one address away, printed here before the server starts.  A sqlite
store that is not there is refused: MLflow would create it empty and serve nothing.
"""

from __future__ import annotations

import argparse
import os
import sys

import mlflow

from lbcx.cli import entry
from lbcx.config import ConfigError
from lbcx.reports.runs import check_store


def runs_pages(store: str, host: str, port: int) -> dict[str, str]:
    """Experiment name -> the address of its runs table in the UI served from ``host:port``."""
    mlflow.set_tracking_uri(store)
    experiments = mlflow.MlflowClient().search_experiments(filter_string="name LIKE 'lbcx-%'")
    return {e.name: f"http://{host}:{port}/#/experiments/{e.experiment_id}/runs"
            for e in sorted(experiments, key=lambda e: e.name)}


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--store", default=os.environ.get("MLFLOW_TRACKING_URI", "sqlite:///runs/mlflow.db"))
    parser.add_argument("--host", default="127.0.0.1")
    parser.add_argument("--port", type=int, default=5000)
    parser.add_argument("--no-serve", action="store_true", help="print the addresses only")
    args = parser.parse_args(argv)
    try:
        check_store(args.store)
    except FileNotFoundError as err:
        raise ConfigError(str(err)) from err
    pages = runs_pages(args.store, args.host, args.port)
    if not pages:
        print(f"{args.store}: no lbcx experiment yet (run `python run.py` first)", flush=True)
    for name, url in pages.items():
        print(f"{name}: {url}", flush=True)
    if not args.no_serve:
        os.execvp(sys.executable, [sys.executable, "-m", "mlflow", "ui", "--backend-store-uri", args.store,
                                   "--host", args.host, "--port", str(args.port)])


if __name__ == "__main__":
    entry(main)
