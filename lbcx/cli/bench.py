"""``make bench``'s entry point: the command line of :mod:`lbcx.bench` (its docstring is the ``--help``).

    python -m lbcx.cli.bench [section ...] [--days N] [--programs ...] [--lookaheads ...] ...
"""

from __future__ import annotations

import argparse
from dataclasses import fields

import pandas as pd

import lbcx.bench
from lbcx.bench.mpc import RECEDING
from lbcx.bench.suite import SECTIONS, Settings, run
from lbcx.cli import compose, entry


def parser() -> argparse.ArgumentParser:
    """The options, one per field of :class:`~lbcx.bench.suite.Settings` (its defaults), after the sections."""
    d = Settings()
    p = argparse.ArgumentParser(description=lbcx.bench.__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("sections", nargs="*", help=f"any of {', '.join(SECTIONS)} (default: all)")
    p.add_argument("--days", type=int, default=d.days, help="test days per program")
    p.add_argument("--programs", nargs="*", default=list(d.programs))
    p.add_argument("--lookaheads", nargs="*", type=int, default=list(d.lookaheads))
    p.add_argument("--mpc", nargs="*", default=list(d.mpc), choices=list(RECEDING),
                   help="which receding-horizon controllers the mpc section times")
    p.add_argument("--repeats", type=int, default=d.repeats,
                   help="mpc section: runs per controller, program and K (the median and the range); "
                        "parallel section: interleaved rounds")
    p.add_argument("--mpccl-epochs", type=int, default=d.mpccl_epochs)
    p.add_argument("--mpccl-lookaheads", nargs="*", type=int, default=list(d.mpccl_lookaheads),
                   help="mpccl section: the lookaheads to train (the paper's 3, 6, 12; 24 and 48 beyond it)")
    p.add_argument("--mpccl-override", nargs="*", default=list(d.mpccl_override),
                   help="config overrides for the MPC-CL runs, e.g. trainer.replan_every=3")
    p.add_argument("--dpc-epochs", type=int, default=d.dpc_epochs)
    p.add_argument("--seeds", type=int, default=len(d.seeds),
                   help="dpc, mpccl and rlc sections: training runs per setting (then their mean and 95%% "
                        "interval)")
    p.add_argument("--first-seed", type=int, default=d.seeds[0],
                   help="the seeds are first-seed, first-seed + 1, ... (to add seeds to an earlier table)")
    p.add_argument("--parallel-epochs", type=int, default=d.parallel_epochs,
                   help="parallel section: DPC epochs per run")
    p.add_argument("--rlc-override", nargs="*", default=list(d.rlc_override),
                   help="config overrides for the RLC run, e.g. trainer.grad_clip=0.5")
    return p


def _sections(p: argparse.ArgumentParser, args: argparse.Namespace) -> list[str]:
    """The sections to run (all if none is named), once the options are checked: argparse's one-line error else."""
    sections = args.sections or list(SECTIONS)
    if args.repeats < 1:
        p.error(f"--repeats {args.repeats}: expected at least 1")
    if args.seeds < 1 or args.first_seed < 0:
        p.error(f"--seeds {args.seeds} --first-seed {args.first_seed}: expected --seeds >= 1 and "
                "--first-seed >= 0")
    if "mpccl" in sections and not args.mpccl_lookaheads:
        p.error("--mpccl-lookaheads: give at least one lookahead")
    if unknown := sorted(set(sections) - set(SECTIONS)):
        p.error(f"unknown section(s) {unknown}; expected any of {list(SECTIONS)}")
    return sections


def _check_configs(sections: list[str], settings: Settings) -> None:
    """Compose the configs the sections make of the command line's programs and overrides, so that a bad
    one stops the command in one line (:func:`lbcx.cli.compose`) before any section runs."""
    if {"opt", "mpc"} & set(sections):
        for prog in settings.programs:
            compose([f"program={prog}"])
    for name, overrides in (("mpccl", settings.mpccl_override), ("rlc", settings.rlc_override)):
        if name in sections:
            compose([f"controller={name}", *overrides])


def main(argv: list[str] | None = None) -> pd.DataFrame:
    p = parser()
    args = p.parse_args(argv)
    sections = _sections(p, args)
    seeds = range(args.first_seed, args.first_seed + args.seeds)
    given = {f.name: getattr(args, f.name) for f in fields(Settings) if f.name != "seeds"}
    settings = Settings(**given, seeds=seeds)
    _check_configs(sections, settings)
    return run(sections, settings)


if __name__ == "__main__":
    entry(main)
