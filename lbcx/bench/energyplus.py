"""The ``energyplus`` section: a month of the building under its own controls on EnergyPlus, and the same
month of the ROM plant, timed in turn (wall seconds; their ratio is what the machine's load cannot move)."""

from __future__ import annotations

import time
from typing import Any

from lbcx.config import compose_config
from lbcx.controllers.constant import Constant
from lbcx.experiment.assembly import build
from lbcx.loop.simulate import simulate


def bench_energyplus(repeats: int = 1) -> list[dict[str, Any]]:
    native = build(compose_config(["plant=energyplus", "controller=native", "progress=false"]))
    rom = build(compose_config(["progress=false"]))
    month = native.scenario("test")
    rows = []
    for _ in range(repeats):  # the two plants interleaved, so both see the same load
        tic = time.perf_counter()
        simulate(native.controller(), month, native.test_plant())
        ep = time.perf_counter() - tic
        tic = time.perf_counter()
        simulate(Constant(rom.building), rom.scenario("test"), rom.test_plant())
        rows.append({"bench": "energyplus", "variant": f"native controls, {month.n_days} days (August)",
                     "wall_s": round(ep, 2), "s_per_day": round(ep / month.n_days, 3),
                     "rom_wall_s": round(time.perf_counter() - tic, 3)})
    return rows
