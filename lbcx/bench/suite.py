"""What ``python -m lbcx.cli.bench`` runs: the chosen sections between two reference workloads, as one table."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import pandas as pd

from lbcx.bench.common import reference_s
from lbcx.bench.dpc import DPC_BENCH_EPOCHS, bench_dpc
from lbcx.bench.energyplus import bench_energyplus
from lbcx.bench.identify import bench_identify
from lbcx.bench.mpc import bench_mpc
from lbcx.bench.mpccl import bench_mpccl
from lbcx.bench.opt import bench_opt
from lbcx.bench.parallel import bench_parallel
from lbcx.bench.rlc import bench_rlc
from lbcx.bench.sim import bench_sim
from lbcx.learning.trainers import MPCCLTrainer


@dataclass(frozen=True)
class Settings:
    """The sections' settings, each named as the command line's option (``--mpccl-epochs``: ``mpccl_epochs``);
    the defaults are the command line's."""

    days: int = 3
    programs: Sequence[str] = ("tou", "rtp", "pc")
    lookaheads: Sequence[int] = (3, 6, 12, 24, 36, 48)
    mpc: Sequence[str] = ("mpc", "mpcc")
    repeats: int = 1
    mpccl_epochs: int = MPCCLTrainer.epochs
    mpccl_lookaheads: Sequence[int] = (3, 6, 12)
    mpccl_override: Sequence[str] = ()
    dpc_epochs: int = DPC_BENCH_EPOCHS
    seeds: Sequence[int] = range(1)
    parallel_epochs: int = 6
    rlc_override: Sequence[str] = ()


Rows = list[dict[str, Any]]

#: Each section's rows from the settings, in the order the sections run.
RUNNERS: dict[str, Callable[[Settings], Rows]] = {
    "opt": lambda s: bench_opt(s.programs, s.days),
    "sim": lambda s: bench_sim(),
    "mpc": lambda s: bench_mpc(s.programs, s.days, s.lookaheads, tuple(s.mpc), s.repeats),
    "dpc": lambda s: bench_dpc(epochs=s.dpc_epochs, seeds=s.seeds),
    "parallel": lambda s: bench_parallel(s.parallel_epochs, s.repeats),
    "mpccl": lambda s: bench_mpccl(s.mpccl_lookaheads, epochs=s.mpccl_epochs, seeds=s.seeds,
                                   overrides=tuple(s.mpccl_override)),
    "rlc": lambda s: bench_rlc(overrides=tuple(s.rlc_override), seeds=s.seeds),
    "identify": lambda s: bench_identify(),
    "energyplus": lambda s: bench_energyplus(s.repeats),
}
SECTIONS = tuple(RUNNERS)


def _machine(when: str) -> dict[str, Any]:
    return {"bench": "machine", "variant": f"reference workload, {when}", "reference_s": round(reference_s(), 3)}


def run(sections: Sequence[str], settings: Settings) -> pd.DataFrame:
    """The rows of each of ``sections`` (in :data:`SECTIONS`' order), between the reference workload's
    before and after; printed, and returned as one table."""
    rows = [_machine("before")]
    for name, runner in RUNNERS.items():
        if name in sections:
            rows += runner(settings)
    rows.append(_machine("after"))
    table = pd.DataFrame(rows)
    with pd.option_context("display.width", 250, "display.max_columns", 30):
        print(table.to_string(index=False))
    return table
