"""Is the comfort problem binding?  Idle and full cooling on every July/August day.

    python -m lbcx.cli.check_data [override ...]

Reports, for the occupied hours (comfort band 20-24.5 C), how hot the
perimeter zones get with minimum cooling and how cold full cooling holds them.
"""

from __future__ import annotations

import sys

import numpy as np

from lbcx.cli import compose, entry
from lbcx.controllers.constant import Constant
from lbcx.experiment.assembly import build
from lbcx.inputs.scenario import make_scenario
from lbcx.loop.simulate import simulate


def main(overrides: list[str]) -> str:
    exp = build(compose(overrides))
    sc = make_scenario(exp.inputs, exp.program, [d for split in exp.days.values() for d in split])
    occupied = sc.band_hi < 25.0
    lines = [f"exogenous file: {exp.inputs.exogenous_path.name}; {sc.n_days} days; "
             f"T_oa {sc.w[:, :, 0].min():.1f} to {sc.w[:, :, 0].max():.1f} C; "
             f"peak gain per zone (kW) {np.round(sc.w[:, :, 1:].max(axis=(0, 1)), 2).tolist()}"]
    for action in ("min_power", "max_cooling"):
        r = simulate(Constant(exp.building, action), sc, exp.building)
        T = r.T[:, :-1][:, occupied]  # [days, occupied steps, zones]
        hot_days = int((T[:, :, :4].max(axis=(1, 2)) > 24.5).sum())
        lines.append(
            f"{action}: occupied-hours zone temperature max {T.max():.2f} C, min {T.min():.2f} C; "
            f"perimeter max per zone {np.round(T[:, :, :4].max(axis=(0, 1)), 2).tolist()}; "
            f"days with a perimeter zone above 24.5 C: {hot_days}/{sc.n_days}; "
            f"mean occupied-hours temperature {T.mean():.2f} C"
        )
    text = "\n".join(lines)
    print(text)
    return text


if __name__ == "__main__":
    if {"-h", "--help"} & set(sys.argv[1:]):
        print(__doc__)
    else:
        entry(main, sys.argv[1:])
