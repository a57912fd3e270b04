"""The paper's tables and figures, rebuilt from the MLflow store alone.

    python -m lbcx.cli.reports [tables] [figures] [report] [results] [--store sqlite:///runs/mlflow.db]
                               [--robust-store STORE] [--out runs/reports]

``--robust-store`` without ``--store``: the report of a robustness store alone (no paper grid).

Reads only finished runs (``mlflow.search_runs`` plus their artifacts), keeps
the newest run per (program, controller, lookahead, seed), one cell per (program,
controller) for the controllers that do not use the lookahead (their class's
``uses_lookahead``, :mod:`lbcx.reports.facts`: their tables show none), and writes to ``--out``:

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

The library behind it: :mod:`lbcx.reports` (``paper_tables``, ``figures``, ``report``).
"""

from __future__ import annotations

import argparse
import logging
from pathlib import Path

from lbcx.cli import entry
from lbcx.reports.figures import figures
from lbcx.reports.paper_tables import tables
from lbcx.reports.report import paper_runs, report, results
from lbcx.reports.runs import check_store

log = logging.getLogger(__name__)
#: The store the reports read by default: the one `python run.py` writes.
DEFAULT_STORE = "sqlite:///runs/mlflow.db"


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
        runs = paper_runs(store)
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
