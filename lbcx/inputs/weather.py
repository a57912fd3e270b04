"""Exogenous inputs from a typical-meteorological-year file shipped with pvlib.

The paper's EnergyPlus export (outdoor temperature and per-zone solar gains)
is not published, so lbcx builds the same schema from real weather:

* outdoor temperature: the TMY dry-bulb, interpolated from hourly to 5 minutes;
* per perimeter zone: plane-of-array irradiance on that zone's facade
  (pvlib transposition, Hay-Davies sky model) x glazing area x SHGC;
* plus every zone's internal gains (people, lighting, plug loads) at the DOE
  reference small-office densities and weekday schedules, because the ROM has
  one heat-gain input per zone.

All geometry, densities and schedules come from :class:`GainsModel`, filled
from ``conf/building/*.yaml`` where each value is cited.  TMY months come from
different years; every row is mapped onto the calendar year of the price file
(2020) so that July/August line up with its dates.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from lbcx.building.physics import EXO_NAMES, N_ZONES
from lbcx.inputs.fetch import DataError

TMY_FILES = ("723170TYA.CSV", "12839.tm2")


@dataclass(frozen=True)
class GainsModel:
    """Geometry and internal-load parameters of the heat-gain generator.

    Lengths in metres, areas in m^2, powers in W.  Zones 1-4 are the
    perimeter zones facing ``facade_azimuth`` (degrees clockwise from north;
    south, east, north, west); zone 5 is the core with no glazing.
    """

    tmy_file: str = "723170TYA.CSV"
    year: int = 2020
    facade_azimuth: tuple[float, ...] = (180.0, 90.0, 0.0, 270.0)
    facade_length_m: tuple[float, ...] = (27.69, 18.46, 27.69, 18.46)
    wall_height_m: float = 3.05
    window_to_wall: float = 0.212
    shgc: float = 0.39
    albedo: float = 0.2
    zone_area_m2: tuple[float, ...] = (113.45, 67.30, 113.45, 67.30, 149.66)
    people_per_m2: float = 0.0538
    sensible_w_per_person: float = 72.0
    lighting_w_per_m2: float = 10.76
    plug_w_per_m2: float = 10.76
    occupancy_schedule: tuple[float, ...] = field(default=(
        0, 0, 0, 0, 0, 0, 0.1, 0.2, 0.95, 0.95, 0.95, 0.95,
        0.5, 0.95, 0.95, 0.95, 0.95, 0.3, 0.1, 0.1, 0.1, 0.1, 0.05, 0.05))
    lighting_schedule: tuple[float, ...] = field(default=(
        0.05, 0.05, 0.05, 0.05, 0.05, 0.1, 0.1, 0.3, 0.9, 0.9, 0.9, 0.9,
        0.9, 0.9, 0.9, 0.9, 0.9, 0.5, 0.3, 0.3, 0.2, 0.2, 0.1, 0.05))
    plug_schedule: tuple[float, ...] = field(default=(
        0.4, 0.4, 0.4, 0.4, 0.4, 0.4, 0.4, 0.4, 0.9, 0.9, 0.9, 0.9,
        0.8, 0.9, 0.9, 0.9, 0.9, 0.5, 0.4, 0.4, 0.4, 0.4, 0.4, 0.4))
    gain_scale: float = 1.0

    def __post_init__(self) -> None:
        if self.tmy_file not in TMY_FILES:
            raise DataError(f"data.tmy_file={self.tmy_file!r}: expected one of {TMY_FILES}")
        for name in ("facade_azimuth", "facade_length_m"):
            if len(getattr(self, name)) != N_ZONES - 1:
                raise DataError(f"building.gains.{name} needs {N_ZONES - 1} perimeter values")
        if len(self.zone_area_m2) != N_ZONES:
            raise DataError(f"building.gains.zone_area_m2 needs {N_ZONES} values")
        for name in ("occupancy_schedule", "lighting_schedule", "plug_schedule"):
            if len(getattr(self, name)) != 24:
                raise DataError(f"building.gains.{name} needs 24 hourly fractions")

    @property
    def glazing_m2(self) -> np.ndarray:
        return np.array(self.facade_length_m) * self.wall_height_m * self.window_to_wall

    def digest(self) -> str:
        """Short hash of every parameter: names the cached file."""
        blob = json.dumps(asdict(self), sort_keys=True).encode()
        return hashlib.sha256(blob).hexdigest()[:12]


def read_tmy(name: str) -> tuple[pd.DataFrame, float, float, float]:
    """Hourly ``temp_air, ghi, dni, dhi`` of a pvlib-shipped TMY file, and lat, lon, UTC offset.

    The index is naive local standard time, hour-ending as in the file.
    """
    import pvlib

    path = Path(pvlib.__file__).parent / "data" / name
    if not path.is_file():
        raise DataError(f"{path}: TMY file not shipped with this pvlib ({pvlib.__version__})")
    if name.lower().endswith(".csv"):
        df, meta = pvlib.iotools.read_tmy3(str(path), map_variables=True)
        df = df[["temp_air", "ghi", "dni", "dhi"]]
    else:
        df, meta = pvlib.iotools.read_tmy2(str(path))
        df = pd.DataFrame({"temp_air": df["DryBulb"] / 10.0, "ghi": df["GHI"],
                           "dni": df["DNI"], "dhi": df["DHI"]}, index=df.index)
    df = df.astype(float)
    df.index = df.index.tz_localize(None)
    return df, float(meta["latitude"]), float(meta["longitude"]), float(meta["TZ"])


def _onto_year(df: pd.DataFrame, year: int) -> pd.DataFrame:
    """Map TMY rows (each month from its own year) onto one calendar year."""
    out = df.copy()
    out.index = pd.DatetimeIndex([ts.replace(year=year) for ts in df.index])
    out = out[~out.index.duplicated(keep="first")].sort_index()
    return out


def _hourly_profile(hourly: tuple[float, ...], index: pd.DatetimeIndex) -> np.ndarray:
    return np.asarray(hourly, dtype=float)[index.hour]


def generate(gains: GainsModel, start: str, end: str) -> pd.DataFrame:
    """5-minute exogenous frame (``T_oa``, ``Q_solar_1..5`` in kW) from ``start`` to ``end`` (exclusive)."""
    import pvlib

    hourly, lat, lon, tz_hours = read_tmy(gains.tmy_file)
    hourly = _onto_year(hourly, gains.year)
    grid = pd.date_range(start, end, freq="5min", inclusive="left")
    if len(grid) == 0:
        raise DataError(f"weather: empty range {start} to {end}")

    def interp(series: pd.Series, shift: pd.Timedelta) -> np.ndarray:
        s = series.copy()
        s.index = s.index + shift
        t_src = s.index.as_unit("s").asi8.astype(float)
        return np.interp(grid.as_unit("s").asi8.astype(float), t_src, s.to_numpy())

    # Temperatures are instantaneous at the stamp; irradiance is the mean of the
    # hour ending at the stamp, so it is centred half an hour earlier.
    t_oa = interp(hourly["temp_air"], pd.Timedelta(0))
    half = pd.Timedelta(minutes=-30)
    ghi, dni, dhi = (np.maximum(interp(hourly[c], half), 0.0) for c in ("ghi", "dni", "dhi"))

    tz = f"Etc/GMT{int(-tz_hours):+d}"  # POSIX sign: UTC-5 is Etc/GMT+5
    aware = grid.tz_localize(tz)
    sun = pvlib.solarposition.get_solarposition(aware, lat, lon)
    dni_extra = pvlib.irradiance.get_extra_radiation(aware).to_numpy()
    q = np.zeros((len(grid), N_ZONES))
    for z, (az, area) in enumerate(zip(gains.facade_azimuth, gains.glazing_m2, strict=True)):
        poa = pvlib.irradiance.get_total_irradiance(
            surface_tilt=90.0, surface_azimuth=az,
            solar_zenith=sun["apparent_zenith"].to_numpy(), solar_azimuth=sun["azimuth"].to_numpy(),
            dni=dni, ghi=ghi, dhi=dhi, dni_extra=dni_extra, albedo=gains.albedo, model="haydavies",
        )["poa_global"]
        q[:, z] = np.nan_to_num(np.asarray(poa, dtype=float)).clip(min=0.0) * area * gains.shgc

    internal_w_per_m2 = (
        gains.people_per_m2 * gains.sensible_w_per_person * _hourly_profile(gains.occupancy_schedule, grid)
        + gains.lighting_w_per_m2 * _hourly_profile(gains.lighting_schedule, grid)
        + gains.plug_w_per_m2 * _hourly_profile(gains.plug_schedule, grid)
    )
    q += internal_w_per_m2[:, None] * np.asarray(gains.zone_area_m2)[None, :]
    q_kw = gains.gain_scale * q / 1000.0
    frame = pd.DataFrame(q_kw, index=grid, columns=list(EXO_NAMES[1:]))
    frame.insert(0, "T_oa", t_oa)
    frame.index.name = "Datetime"
    return frame


def cached_exogenous(gains: GainsModel, start: str, end: str, folder: Path) -> Path:
    """Generate (once) and cache the exogenous CSV; returns its path."""
    tag = Path(gains.tmy_file).stem.lower()
    s, e = pd.Timestamp(start), pd.Timestamp(end)
    path = folder / f"exogenous-{tag}-{s:%Y%m%d}-{e:%Y%m%d}-{gains.digest()}.csv"
    if not path.is_file():
        frame = generate(gains, start, end)
        tmp = path.with_suffix(f".tmp{np.random.randint(1 << 30)}")
        frame.to_csv(tmp, float_format="%.6f")
        tmp.replace(path)  # atomic: parallel runs never read a half-written cache
    return path
