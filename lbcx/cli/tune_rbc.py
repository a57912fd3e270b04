"""Grid-search the RBC schedule of each program on the training days.

    python -m lbcx.cli.tune_rbc [program ...] [--out runs/rbc_search] [override ...]

Prints the chosen schedules as YAML for ``conf/controller/rbc.yaml`` and
writes each program's full grid table to ``<out>/<program>.csv``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import yaml

from lbcx.cli import compose, entry
from lbcx.controllers.rbc import grid_search
from lbcx.experiment.assembly import build


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("programs", nargs="*", default=["tou", "rtp", "pc"])
    parser.add_argument("--out", default="runs/rbc_search")
    parser.add_argument("--override", action="append", default=[], help="Hydra override, repeatable")
    args = parser.parse_args(argv)
    cfgs = {prog: compose([f"program={prog}", *args.override]) for prog in args.programs}  # composed before any search
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    schedules = {}
    for prog, cfg in cfgs.items():
        exp = build(cfg)
        best, table = grid_search(exp.building, exp.scenario("train"), exp.program.event[0],
                                  progress=cfg.progress)
        table.sort_values("cost_mean").to_csv(out / f"{prog}.csv", index=False)
        schedules[prog] = best
        print(f"# {prog}: best training cost {table['cost_mean'].min():.2f} of {len(table)} candidates")
    print(yaml.safe_dump({"schedules": schedules}, default_flow_style=None, sort_keys=False))
    return schedules


if __name__ == "__main__":
    entry(main)
