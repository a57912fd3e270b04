"""EnergyPlus run in a thread of its own, stepped from lbcx's loop one 5-minute zone timestep at a time.

EnergyPlus's run loop calls back; lbcx's loop steps its plant.  They meet through two queues:
EnergyPlus runs in a background thread (``api.runtime.run_energyplus``), and at every zone timestep of
the weather-file run period (after warm-up) it

* hands the step's readings to the loop at ``callback_end_zone_timestep_after_zone_reporting`` (the
  step is over, the meters hold its energy), then
* waits, at the next step's first ``callback_after_predictor_after_hvac_managers`` (inside the HVAC
  simulation, after the building's setpoint and availability managers ran, before any component is
  simulated), for the action of that step from the loop, and sets the actuators.

EnergyPlus may split a zone timestep into shorter HVAC steps; the callback then runs once per HVAC
step, and every call after the first sets the same action again (the setpoint managers rewrite the
nodes each time).  HVAC-step variables (supply flows and temperatures) are averaged over the HVAC
steps at ``callback_end_system_timestep_after_hvac_reporting``.  Sizing and warm-up days run under
the building's own controls.  An exception inside a callback stops EnergyPlus and is raised in the
loop's thread; a loop that stops early (``close``) stops EnergyPlus.  Each :class:`Run` has its own
EnergyPlus state.
"""

from __future__ import annotations

import contextlib
import ctypes
import queue
import threading
import traceback
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from lbcx.plants.energyplus.idf import Zone

#: ``api.exchange.kind_of_sim``: the weather-file run period (1 is a sizing design day).
RUN_PERIOD = 3
#: ``AirLoopHVAC`` ``Availability Status``: the unit off, or on whenever air is asked for.
FORCE_OFF, CYCLE_ON = 1.0, 2.0
#: Meters of the step's electricity, J: all HVAC, the fans, the DX cooling.
METERS = {"hvac": "Electricity:HVAC", "fans": "Fans:Electricity", "cooling": "Cooling:Electricity",
          "gas": "NaturalGas:HVAC"}
_STOP = object()
_lock = threading.Lock()  # pyenergyplus's module-level list of registered callbacks


class EnergyPlusError(RuntimeError):
    """EnergyPlus failed or stopped before the loop was done with it."""


@dataclass(frozen=True)
class Step:
    """What EnergyPlus reports of one zone timestep (arrays per zone, in the plant's zone order)."""

    #: Zone mean air temperatures over the step, C.
    T: np.ndarray
    T_oa: float
    #: Heat gains: transmitted solar through the windows and internal convective gains, W.
    solar_w: np.ndarray
    internal_w: np.ndarray
    #: Supply air into each zone: mass flow (time average, kg/s) and temperature (flow-weighted, C).
    flow: np.ndarray
    supply_T: np.ndarray
    #: Metered electricity over the step, kW: all HVAC, fans, DX cooling; gas of the heating coils, kW.
    p_hvac: float
    p_fans: float
    p_cooling: float
    p_gas: float


class Run:
    """One EnergyPlus simulation of a prepared building file, stepped by :meth:`step`."""

    def __init__(self, idf: Path, epw: Path, out: Path, zones: list[Zone], timeout_s: float = 600.0) -> None:
        from pyenergyplus.api import EnergyPlusAPI

        self.api, self.idf, self.epw, self.out, self.zones = EnergyPlusAPI(), idf, epw, out, zones
        self.timeout_s = timeout_s
        self._obs: queue.Queue = queue.Queue()
        self._act: queue.Queue = queue.Queue()
        self._handles: dict[str, Any] | None = None
        self._action: np.ndarray | None = None  # flows [Z] and supply temperature, or None: native
        self._waiting, self._stopping, self._started = True, False, False
        self.design: dict[str, np.ndarray] = {}
        self._acc = self._fresh()
        self.state = self.api.state_manager.new_state()
        self.api.runtime.set_console_output_status(self.state, False)
        self._request()
        self._thread = threading.Thread(target=self._main, name="energyplus", daemon=True)

    # --- the loop's side
    def start(self) -> Step:
        """Run sizing and warm-up; the readings at the end of the last warm-up step."""
        self._thread.start()
        return self._get()

    def step(self, action: np.ndarray | None) -> Step:
        """Apply ``action`` (``[Z + 1]``: each zone's supply flow, the supply air temperature; None: the
        building's own controls) for one step; that step's readings."""
        self._act.put(action)
        return self._get()

    def close(self) -> None:
        """Stop EnergyPlus (early, if it still runs) and free its state."""
        if self._thread.is_alive():
            self._stopping = True
            self.api.runtime.stop_simulation(self.state)
            self._act.put(_STOP)
            self._thread.join(timeout=60)
        if self.state is not None:
            self.api.state_manager.delete_state(self.state)
            self.state = None
            _malloc_trim()

    def _get(self) -> Step:
        try:
            kind, payload = self._obs.get(timeout=self.timeout_s)
        except queue.Empty:
            self.close()
            raise EnergyPlusError(f"EnergyPlus gave no step within {self.timeout_s:g} s") from None
        if kind == "step":
            return payload
        self.close()
        if kind == "error":  # the exception raised in EnergyPlus's thread, its traceback kept as the cause
            raise EnergyPlusError(f"inside EnergyPlus's callback: {_one_line(payload)}") from payload
        raise EnergyPlusError(f"EnergyPlus ended (exit status {payload}) before the loop was done; "
                              f"{self.out / 'eplusout.err'}:\n{_tail(self.out / 'eplusout.err')}")

    # --- EnergyPlus's side (its thread)
    def _main(self) -> None:
        rt = self.api.runtime
        with _lock:
            from pyenergyplus import runtime

            n0 = len(runtime.all_callbacks)
            rt.callback_after_predictor_after_hvac_managers(self.state, self._act_cb)
            rt.callback_end_system_timestep_after_hvac_reporting(self.state, self._hvac_cb)
            rt.callback_end_zone_timestep_after_zone_reporting(self.state, self._zone_cb)
            ours = runtime.all_callbacks[n0:]
        try:
            rc = rt.run_energyplus(self.state, ["-w", str(self.epw), "-d", str(self.out), str(self.idf)])
        except BaseException as err:  # surfaced in the loop's thread
            self._obs.put(("error", err))
            rc = -1
        finally:
            with _lock:
                runtime.all_callbacks[:] = [c for c in runtime.all_callbacks if all(c is not o for o in ours)]
        self._obs.put(("exit", rc))

    def _live(self, s: Any) -> bool:
        ex = self.api.exchange
        return not self._stopping and ex.kind_of_sim(s) == RUN_PERIOD and not ex.warmup_flag(s)

    def _guarded(fn):
        def call(self: Run, s: Any) -> None:
            try:
                if self._live(s):
                    fn(self, s)
            except BaseException as err:  # surfaced in the loop's thread; EnergyPlus stops
                self._stopping = True
                self._obs.put(("error", err))
                self.api.runtime.stop_simulation(s)
        return call

    @_guarded
    def _act_cb(self, s: Any) -> None:
        if self._handles is None:
            self._handles = self._find_handles(s)
        if not self._started:  # the first step of the run period: hand over the warm-up's last readings
            self._started = True
            self._obs.put(("step", self._reading(s, initial=True)))
        if self._waiting:
            msg = self._act.get(timeout=self.timeout_s)
            if msg is _STOP:
                self._stopping = True
                self.api.runtime.stop_simulation(s)
                return
            self._action, self._waiting = msg, False
        if self._action is not None:
            self._actuate(s, self._action)

    @_guarded
    def _hvac_cb(self, s: Any) -> None:
        if self._handles is None:
            return
        ex, h, a = self.api.exchange, self._handles, self._acc
        dt = ex.system_time_step(s) * 3600.0
        m = np.array([ex.get_variable_value(s, i) for i in h["flow"]])
        a["dt"] += dt
        a["m"] += m * dt
        a["mT"] += m * np.array([ex.get_variable_value(s, i) for i in h["supply_T"]]) * dt

    @_guarded
    def _zone_cb(self, s: Any) -> None:
        if not self._started:
            return
        self._obs.put(("step", self._reading(s)))
        self._acc, self._waiting = self._fresh(), True

    def _actuate(self, s: Any, u: np.ndarray) -> None:
        ex, h = self.api.exchange, self._handles
        for i, flow in enumerate(u[:-1]):
            ex.set_actuator_value(s, h["a_flow"][i], float(flow))
            ex.set_actuator_value(s, h["a_on"][i], CYCLE_ON if flow > 0 else FORCE_OFF)
            for node in h["a_T"][i]:
                ex.set_actuator_value(s, node, float(u[-1]))

    def _fresh(self) -> dict[str, Any]:
        z = len(self.zones)
        return {"dt": 0.0, "m": np.zeros(z), "mT": np.zeros(z)}

    def _request(self) -> None:
        ex, s = self.api.exchange, self.state
        ex.request_variable(s, "Site Outdoor Air Drybulb Temperature", "Environment")
        for z in self.zones:
            for name in ("Zone Mean Air Temperature", "Zone Total Internal Convective Heating Rate",
                         "Enclosure Windows Total Transmitted Solar Radiation Rate"):
                ex.request_variable(s, name, z.name)
            for name in ("System Node Mass Flow Rate", "System Node Temperature"):
                ex.request_variable(s, name, z.inlet_node)

    def _find_handles(self, s: Any) -> dict[str, Any]:
        ex = self.api.exchange

        def found(h: int, what: str) -> int:
            if h < 0:
                raise EnergyPlusError(f"{self.idf}: EnergyPlus has no {what}")
            return h

        def var(name: str, key: str) -> int:
            return found(ex.get_variable_handle(s, name, key), f"variable {name!r} of {key!r}")

        def act(kind: str, control: str, key: str) -> int:
            return found(ex.get_actuator_handle(s, kind, control, key), f"actuator {kind} / {control} of {key!r}")

        zs = self.zones
        self.design = _design(ex, s, zs)
        return {
            "T_oa": var("Site Outdoor Air Drybulb Temperature", "Environment"),
            "T": [var("Zone Mean Air Temperature", z.name) for z in zs],
            "internal": [var("Zone Total Internal Convective Heating Rate", z.name) for z in zs],
            "solar": [var("Enclosure Windows Total Transmitted Solar Radiation Rate", z.name) for z in zs],
            "flow": [var("System Node Mass Flow Rate", z.inlet_node) for z in zs],
            "supply_T": [var("System Node Temperature", z.inlet_node) for z in zs],
            "meters": {k: found(ex.get_meter_handle(s, m), f"meter {m}") for k, m in METERS.items()},
            "a_flow": [act("AirTerminal:SingleDuct:ConstantVolume:NoReheat", "Mass Flow Rate", z.terminal)
                       for z in zs],
            "a_on": [act("AirLoopHVAC", "Availability Status", z.unit) for z in zs],
            "a_T": [[act("System Node Setpoint", "Temperature Setpoint", n) for n in z.setpoint_nodes] for z in zs],
        }

    def _reading(self, s: Any, initial: bool = False) -> Step:
        ex, h, a = self.api.exchange, self._handles, self._acc
        get = lambda hs: np.array([ex.get_variable_value(s, i) for i in hs])  # noqa: E731
        now_T = get(h["supply_T"])
        if initial:
            flow, supply, kw = get(h["flow"]), now_T, dict.fromkeys(METERS, np.nan)
        else:
            step_s = ex.zone_time_step(s) * 3600.0
            flow = a["m"] / max(a["dt"], 1e-9)
            with np.errstate(invalid="ignore", divide="ignore"):
                supply = np.where(a["m"] > 0, a["mT"] / np.maximum(a["m"], 1e-12), now_T)
            kw = {k: ex.get_meter_value(s, m) / step_s / 1000.0 for k, m in h["meters"].items()}
        return Step(get(h["T"]), ex.get_variable_value(s, h["T_oa"]), get(h["solar"]), get(h["internal"]),
                    flow, supply, kw["hvac"], kw["fans"], kw["cooling"], kw["gas"])


def _design(ex: Any, s: Any, zones: list[Zone]) -> dict[str, np.ndarray]:
    """The sized units: each terminal's largest flow and the unit's least outdoor air, kg/s."""
    def value(name: str, key: str) -> float:
        h = ex.get_internal_variable_handle(s, name, key)
        return ex.get_internal_variable_value(s, h) if h >= 0 else np.nan

    return {"flow_max": np.array([value("AirTerminal:SingleDuct:ConstantVolume:NoReheat Maximum Mass Flow Rate",
                                        z.terminal) for z in zones]),
            "outdoor_air_min": np.array([value("Outdoor Air Controller Minimum Mass Flow Rate",
                                               f"{z.unit}_OA_Controller") for z in zones])}


def _one_line(err: BaseException) -> str:
    """``KeyError: 'x' (bridge.py:181 in _act_cb)``: the exception and where it was raised."""
    frame = traceback.extract_tb(err.__traceback__)[-1] if err.__traceback__ else None
    where = f" ({Path(frame.filename).name}:{frame.lineno} in {frame.name})" if frame else ""
    return f"{type(err).__name__}: {err}{where}"


def _tail(path: Path, n: int = 8) -> str:
    return "".join(path.read_text(errors="replace").splitlines(keepends=True)[-n:]) if path.is_file() else ""


def _malloc_trim() -> None:
    """Hand the freed EnergyPlus heap back to the system (tens of MB per run)."""
    with contextlib.suppress(OSError, AttributeError):
        ctypes.CDLL("libc.so.6").malloc_trim(0)
