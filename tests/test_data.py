"""Data: fetching, hashes, safe unpickling, validation of every input file."""

from __future__ import annotations

import os
import pickle
import shutil

import numpy as np
import pandas as pd
import pytest

from lbcx.inputs import DataError, select_days
from lbcx.inputs.fetch import fetch, file_sha256, load_model, safe_unpickle
from lbcx.inputs.series import load_comfort_band, load_exogenous
from lbcx.inputs.weather import GainsModel, generate


def test_fetch_uses_data_dir_and_checks_hash(tmp_path, monkeypatch):
    given = tmp_path / "given"
    given.mkdir()
    shutil.copy(fetch("comfort-band.csv"), given / "comfort-band.csv")  # wherever this checkout found it
    monkeypatch.setenv("LBCX_DATA_DIR", str(given))
    src = fetch("comfort-band.csv")
    assert src == given / "comfort-band.csv"
    bad = tmp_path / "comfort-band.csv"
    bad.write_text(src.read_text().replace("28.0", "29.0", 1))
    with pytest.raises(DataError, match=r"comfort-band.csv: sha256 .* does not match"):
        fetch("comfort-band.csv", tmp_path)


def test_missing_file_without_network_names_the_file(tmp_path, monkeypatch):
    monkeypatch.setenv("LBCX_CACHE_DIR", str(tmp_path / "cache"))
    import importlib

    fetch_module = importlib.import_module("lbcx.inputs.fetch")
    monkeypatch.setattr(fetch_module, "BASE_URL", "http://127.0.0.1:9/")  # nothing listens there
    with pytest.raises(DataError, match=r"models.p: not in LBCX_DATA_DIR .* downloading .* set LBCX_DATA_DIR to"):
        fetch("models.p", tmp_path)


class Evil:
    def __reduce__(self):
        return (os.system, ("echo pwned",))


def test_unsafe_pickle_is_refused(tmp_path):
    path = tmp_path / "models.p"
    path.write_bytes(pickle.dumps({"A": Evil()}))
    with pytest.raises(DataError, match=r"models.p: the pickle asks for posix.system"):
        safe_unpickle(path)


def test_model_shapes_validated(tmp_path, model):
    bad = dict(model)
    bad["B"] = np.zeros((5, 5))
    path = tmp_path / "models.p"
    path.write_bytes(pickle.dumps(bad))
    with pytest.raises(DataError, match=r"key 'B' has shape \(5, 5\), expected \(4, 5\)"):
        load_model(path)
    del bad["B"]
    path.write_bytes(pickle.dumps(bad))
    with pytest.raises(DataError, match="key 'B' missing"):
        load_model(path)


@pytest.fixture
def exo_csv(tmp_path, inputs):
    """Three days of the generated inputs as a user CSV."""
    df = inputs.exogenous.loc["2020-08-01":"2020-08-03"].copy()
    path = tmp_path / "exo.csv"
    df.to_csv(path)
    return df, path


def test_user_csv_roundtrip(exo_csv):
    df, path = exo_csv
    got = load_exogenous(path)
    assert got.shape == (3 * 288, 6)
    assert np.allclose(got.to_numpy(), df.to_numpy())


@pytest.mark.parametrize(
    ("mutate", "message"),
    [
        (lambda d: d.drop(columns="Q_solar_3"), r"exo.csv: column 'Q_solar_3' missing"),
        (lambda d: d.assign(T_oa=d["T_oa"].where(d.index != d.index[10])), r"exo.csv: column 'T_oa' has 1 missing"),
        (lambda d: d.drop(index=d.index[100:103]), r"exo.csv: index gap of 0 days 00:20:00"),
        (lambda d: d.iloc[::2], r"exo.csv: index gap of 0 days 00:10:00"),
        (lambda d: d.set_axis(pd.date_range("2020-08-01", periods=len(d), freq="7min")), r"exo.csv: index step of"),
        # Out of order or twice: the first place where a timestamp does not follow its predecessor.
        (lambda d: d.iloc[[*range(100), 101, 100, *range(102, len(d))]],
         r"exo.csv: index not increasing: 2020-08-01 08:20:00 \(line 103\) follows 2020-08-01 08:25:00 \(line 102\)"),
        (lambda d: d.iloc[[*range(51), 50, *range(51, len(d))]],
         r"exo.csv: timestamp 2020-08-01 04:10:00 repeated \(lines 52 and 53\)"),
        (lambda d: d.set_axis([*d.index[:7], pd.NaT, *d.index[8:]]), r"exo.csv: first column is empty at line 9"),
        # Other units: every cost computed from them would be meaningless.
        (lambda d: d.assign(Q_solar_2=d["Q_solar_2"] * 1000), r"exo.csv: column 'Q_solar_2' is \S+ at 2020-08-01 "
         r"\S+, outside -5..25: expected kW per zone \(in W\?"),
        (lambda d: d.assign(T_oa=d["T_oa"] * 1.8 + 32), r"exo.csv: column 'T_oa' is \S+ at .* expected C \(in F\?\)"),
    ],
)
def test_bad_user_csv(exo_csv, mutate, message):
    df, path = exo_csv
    mutate(df).to_csv(path)
    with pytest.raises(DataError, match=message):
        load_exogenous(path)


@pytest.mark.parametrize("col", ["Q_solar_1", "Q_solar_2", "Q_solar_3", "Q_solar_4", "Q_solar_5"])
def test_heat_gains_ten_times_too_large_are_refused(exo_csv, col):
    df, path = exo_csv
    df[col] *= 10
    df.to_csv(path)
    at = df.index[(df[col] > 25).to_numpy().argmax()]
    with pytest.raises(DataError, match=rf"exo.csv: column '{col}' is \S+ at {at}, outside -5..25: expected kW per "):
        load_exogenous(path)


@pytest.mark.parametrize(
    ("index", "first"),
    [
        (lambda i: i.tz_localize("UTC"), r"2020-08-01 00:00:00\+00:00 \(line 2\)"),
        (lambda i: i.tz_localize("Etc/GMT+5"), r"2020-08-01 00:00:00-05:00 \(line 2\)"),
        # Offsets that change within the file (daylight saving time), from row 10 on.
        (lambda i: [str(t) for t in i[:10]] + [f"{t}-05:00" for t in i[10:]], r"2020-08-01 00:50:00-05:00 \(line 12\)"),
    ],
)
def test_timestamps_with_utc_offset_are_refused(exo_csv, index, first):
    df, path = exo_csv
    df.set_axis(index(df.index)).to_csv(path)
    with pytest.raises(DataError, match=rf"exo.csv: timestamp {first} has a UTC offset; timestamps must be local "
                       r"standard time without one"):
        load_exogenous(path)


@pytest.mark.parametrize("tmy_file", ["723170TYA.CSV", "12839.tm2"])
def test_generated_sites_pass_the_ranges_with_margin(tmy_file):
    from lbcx.inputs import load_inputs
    from lbcx.inputs.series import EXO_RANGES

    exo = load_inputs(GainsModel(tmy_file=tmy_file)).exogenous
    lo, hi, _ = EXO_RANGES["Q_solar"]
    q = exo.filter(like="Q_solar")
    assert q.to_numpy().min() >= 0 > lo and q.to_numpy().max() * 3 < hi  # peaks 6.0 (Greensboro), 6.5 kW (Miami)


def test_too_few_days_names_file(exo_csv, inputs):
    from lbcx.inputs import Inputs
    from lbcx.inputs.programs import TOU
    from lbcx.inputs.scenario import make_scenario

    _, path = exo_csv
    short = Inputs(inputs.building, inputs.prices, load_exogenous(path), path, inputs.band_lo, inputs.band_hi,
                   file_sha256(path))
    with pytest.raises(DataError, match=r"exo.csv: exogenous data covers 0 of the 288 steps of 2020-08-04"):
        make_scenario(short, TOU(), select_days("2020-08-03", "2020-08-05"))


def test_generated_weather_is_real_and_sane():
    df = generate(GainsModel(), "2020-08-01", "2020-08-03")
    assert list(df.columns) == ["T_oa", "Q_solar_1", "Q_solar_2", "Q_solar_3", "Q_solar_4", "Q_solar_5"]
    assert len(df) == 2 * 288 and (df.index.to_series().diff().iloc[1:] == pd.Timedelta("5min")).all()
    assert 10 < df["T_oa"].min() < df["T_oa"].max() < 40
    night, noon = df.between_time("02:00", "03:00"), df.between_time("12:00", "13:00")
    # Core zone (no glazing) only sees internal gains; the south facade gains sun around noon.
    assert np.allclose(night["Q_solar_5"], 149.66 * (0.4 * 10.76 + 0.05 * 10.76) / 1000, rtol=1e-6)
    assert (noon["Q_solar_1"] > night["Q_solar_1"].max() + 1.0).all()
    # East facade gets morning sun, west facade afternoon sun.
    morning, evening = df.between_time("08:00", "09:00").mean(), df.between_time("16:00", "17:00").mean()
    assert morning["Q_solar_2"] > evening["Q_solar_2"] and evening["Q_solar_4"] > morning["Q_solar_4"]


def test_select_days_errors():
    assert len(select_days("2020-07-01", "2020-07-31")) == 31
    assert len(select_days("2020-07-01", "2020-07-31", limit=3)) == 3
    with pytest.raises(ValueError, match="matches no day"):
        select_days("2020-08-05", "2020-08-01")
    with pytest.raises(ValueError, match=r"days.test.dates: 2020-08-05 given more than once"):
        select_days("", "", dates=["2020-08-05", "2020-08-06", "2020-08-05"], key="days.test")


def test_cache_is_reused(tmp_path, monkeypatch):
    from lbcx.inputs.weather import cached_exogenous

    g = GainsModel()
    p1 = cached_exogenous(g, "2020-08-01", "2020-08-02", tmp_path)
    mtime = p1.stat().st_mtime_ns
    assert cached_exogenous(g, "2020-08-01", "2020-08-02", tmp_path) == p1 and p1.stat().st_mtime_ns == mtime
    p2 = cached_exogenous(GainsModel(shgc=0.5), "2020-08-01", "2020-08-02", tmp_path)
    assert p2 != p1
    shutil.rmtree(tmp_path)


def test_bad_comfort_band_names_file_and_column(tmp_path):
    src = fetch("comfort-band.csv")
    df = pd.read_csv(src, index_col=0)
    lo, hi = load_comfort_band(src)
    assert (lo.min(), lo.max(), hi.min(), hi.max()) == (16.0, 20.0, 24.5, 28.0)
    df.iloc[100, 0] = 30.0  # comfort_min above comfort_max at 08:20
    bad = tmp_path / "comfort-band.csv"
    df.to_csv(bad)
    with pytest.raises(DataError, match=rf"{bad}: column 'comfort_min' exceeds 'comfort_max'"):
        load_comfort_band(bad)


def test_rtp_days_outside_the_price_file_are_named(inputs):
    from lbcx.inputs.programs import RTP

    times = pd.date_range("2021-08-03", periods=288, freq="5min")
    with pytest.raises(DataError, match=r"real_time_price.csv: no price for 288 selected steps \(first 2021-08-03"):
        RTP().profiles(times, 1, inputs.prices)
