"""A building's EnergyPlus input file: read, prepared for a lock-stepped run, and its zones found.

The file is edited as text, object by object (``Class, field, ...;``), keeping what the building is
and changing only how it is run: 12 timesteps an hour (lbcx's 5-minute step), the weather-file run
period over the requested days of the calendar year, sizing kept (the reference buildings are
autosized), daylight saving off (the building's clock is the step index's), and no report files but
the sizing table (``.eio``).

:func:`zones` finds, per conditioned zone, what the plant actuates and reads: the packaged unit
(``AirLoopHVAC``) that serves it, its terminal, the zone inlet node, and the nodes whose temperature
setpoints make the unit's supply air temperature (found through the unit's
``SetpointManager:SingleZone:Reheat`` and ``SetpointManager:MixedAir`` objects).
"""

from __future__ import annotations

import datetime as dt
from dataclasses import dataclass
from pathlib import Path

from lbcx.inputs.fetch import DataError

#: Report objects dropped from the prepared file (speed: EnergyPlus writes no tables, SQL or series).
DROPPED = ("OUTPUT:", "OUTPUTCONTROL:TABLE", "UTILITYCOST", "ENVIRONMENTALIMPACTFACTORS", "FUELFACTORS",
           "RUNPERIODCONTROL:DAYLIGHTSAVINGTIME")
STEPS_PER_HOUR = 12

Objects = list[list[str]]


def parse(text: str) -> Objects:
    """The objects of an IDF text: ``[class, field1, field2, ...]`` each, comments dropped."""
    body = "\n".join(line.split("!", 1)[0] for line in text.splitlines())
    return [[f.strip() for f in chunk.split(",")] for chunk in body.split(";") if chunk.strip()]


def write(objects: Objects) -> str:
    return "\n".join(o[0] + ",\n" + ",\n".join("    " + f for f in o[1:]) + ";\n" for o in objects)


def read(path: Path) -> Objects:
    """The objects of the building file at ``path``; a missing or empty file is one error naming it."""
    if not path.is_file():
        raise DataError(f"{path}: no such EnergyPlus building file")
    objects = parse(path.read_text(errors="replace"))
    if not any(o[0].upper() == "ZONE" for o in objects):
        raise DataError(f"{path}: not an EnergyPlus building file (no Zone objects)")
    return objects


def prepared(objects: Objects, first: dt.date, last: dt.date) -> str:
    """The building's file set to run ``first`` .. ``last`` (one calendar year) at 5-minute steps."""
    if first.year != last.year:
        raise ValueError(f"an EnergyPlus run spans one calendar year, not {first} .. {last}")
    out = []
    for o in objects:
        cls = o[0].upper()
        if cls.startswith(DROPPED) and not cls.startswith("OUTPUT:DIAGNOSTICS"):
            continue
        o = list(o)
        if cls == "TIMESTEP":
            o[1] = str(STEPS_PER_HOUR)
        elif cls == "SIMULATIONCONTROL":  # sizing yes, design-day runs no, the weather-file period yes
            o[1:] = ["Yes", "Yes", "Yes", "No", "Yes", "No", "1"]
        elif cls == "SIZING:PARAMETERS" and len(o) > 3:
            o[3] = str(STEPS_PER_HOUR)  # the building's one-hour averaging window at 12 steps an hour
        elif cls == "RUNPERIOD":
            o[2:9] = [str(first.month), str(first.day), str(first.year), str(last.month), str(last.day),
                      str(last.year), ""]
        out.append(o)
    out.append(["OutputControl:Files", *["No"] * 3, "Yes", *["No"] * 29])  # only the sizing table (.eio)
    return write(out)


@dataclass(frozen=True)
class Zone:
    """One conditioned zone and the unit that serves it, by their EnergyPlus names."""

    name: str
    unit: str
    terminal: str
    inlet_node: str
    #: Nodes whose temperature setpoints set the unit's supply air temperature (coil outlets, supply outlet).
    setpoint_nodes: tuple[str, ...]


def _by_class(objects: Objects) -> dict[str, Objects]:
    out: dict[str, Objects] = {}
    for o in objects:
        out.setdefault(o[0].upper(), []).append(o)
    return out


def zones(objects: Objects, path: Path) -> list[Zone]:
    """The conditioned zones of a building served one unit each, with a constant-volume terminal; one error
    naming ``path`` and what is missing when the building is not of that kind."""
    by = _by_class(objects)
    need = ("SETPOINTMANAGER:SINGLEZONE:REHEAT", "AIRTERMINAL:SINGLEDUCT:CONSTANTVOLUME:NOREHEAT", "AIRLOOPHVAC")
    missing = [c for c in need if c not in by]
    if missing:
        raise DataError(f"{path}: lbcx's EnergyPlus plant drives single-zone units with constant-volume terminals; "
                        f"this file has no {', '.join(missing)} objects")
    terminal = {o[4].upper(): o[1] for o in by["AIRTERMINAL:SINGLEDUCT:CONSTANTVOLUME:NOREHEAT"]}
    unit = {o[10].upper(): o[1] for o in by["AIRLOOPHVAC"] if len(o) > 10}  # by supply side outlet node
    coil_nodes = ({o[5].upper() for o in by.get("COILSYSTEM:COOLING:DX", []) if len(o) > 5}
                  | {o[-1].upper() for c, objs in by.items() if c.startswith("COIL:HEATING:") for o in objs})
    mixed = by.get("SETPOINTMANAGER:MIXEDAIR", [])
    found = []
    for spm in by["SETPOINTMANAGER:SINGLEZONE:REHEAT"]:  # name, variable, min, max, zone, zone node, inlet, node
        zone, inlet, supply = spm[5], spm[7], spm[8]
        if inlet.upper() not in terminal or supply.upper() not in unit:
            raise DataError(f"{path}: zone {zone}: no constant-volume terminal at {inlet} or no unit supplying "
                            f"{supply}")
        coils = tuple(o[6] for o in mixed if len(o) > 6 and o[3].upper() == supply.upper()
                      and o[6].upper() in coil_nodes)
        found.append(Zone(zone, unit[supply.upper()], terminal[inlet.upper()], inlet, (*coils, supply)))
    return found
