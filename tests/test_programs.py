"""DR programs: price and limit profiles, RTP's forecast."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from lbcx.inputs import select_days
from lbcx.inputs.programs import PC, RTP, TOU
from lbcx.inputs.scenario import make_scenario

DAY = pd.date_range("2020-08-03", periods=288, freq="5min")


def test_tou_profile():
    p = TOU().profiles(DAY, 1)
    assert p.limit is None and p.nu == 0.0
    price = p.price[0]
    assert price[143] == 1.0 and price[144] == 10.0  # 11:55, 12:00
    assert price[215] == 10.0 and price[216] == 1.0  # 17:55, 18:00
    assert (price == 10.0).sum() == 72  # six hours
    assert np.array_equal(p.price_forecast, p.price)


def test_pc_profile():
    p = PC().profiles(DAY, 1)
    lim = p.limit[0]
    assert lim[149] == 25.0 and lim[150] == 15.0 and lim[197] == 15.0 and lim[198] == 25.0
    assert (lim == 15.0).sum() == 48 and np.all(p.price == 1.0) and p.nu == 10.0


def test_rtp_charges_rtp_and_shows_dap(inputs):
    p = RTP().profiles(DAY, 1, inputs.prices)
    rows = inputs.prices.loc[DAY]
    assert np.array_equal(p.price[0], rows["RTP"].to_numpy())
    assert np.array_equal(p.price_forecast[0], rows["DAP"].to_numpy())
    assert not np.array_equal(p.price, p.price_forecast)
    assert (p.price[0, 168], p.price_forecast[0, 168]) == (4.2, 4.9)  # 14:00, read off real_time_price.csv


def test_comfort_band_rows(inputs):
    """Table 1's band: [20, 24.5] C from 07:00 through 18:00 (the 18:00 row included, README), else [16, 28]."""
    sc = make_scenario(inputs, TOU(), select_days("2020-08-03", "2020-08-03"))
    assert (sc.band_lo[83], sc.band_lo[84]) == (16.0, 20.0)  # 06:55, 07:00
    assert (sc.band_hi[216], sc.band_hi[217]) == (24.5, 28.0)  # 18:00, 18:05
    assert (sc.band_lo == 20.0).sum() == (sc.band_hi == 24.5).sum() == 133


def test_bad_window_is_named():
    with pytest.raises(ValueError, match=r"program.peak_start=19:00 is after program.peak_end=18:00"):
        TOU(peak_start="19:00").profiles(DAY, 1)
    with pytest.raises(ValueError, match=r"program.event_start='12h30': expected HH:MM"):
        PC(event_start="12h30").profiles(DAY, 1)
    with pytest.raises(ValueError, match=r"program.nu=-1.0: must be >= 0"):
        PC(nu=-1.0).profiles(DAY, 1)


def test_observation_is_causal_and_truncated(inputs, building):
    sc = make_scenario(inputs, RTP(), select_days("2020-08-03", "2020-08-04"))
    x = building.state_from_temps(sc.T0)
    obs = sc.observe(building, 280, x, np.tile(building.u_min_power, (2, 1)), lookahead=12)
    assert obs.horizon == 8  # no wrap-around past the end of the day
    assert np.array_equal(obs.price, sc.price_forecast[:, 280:])  # DAP, not the charged RTP
    assert np.allclose(obs.T, 26.0)
    obs0 = sc.observe(building, 0, x, np.tile(building.u_min_power, (2, 1)), lookahead=12)
    assert obs0.w.shape == (2, 12, 6) and np.array_equal(obs0.w, sc.w[:, :12])


def test_weights_travel_together_from_building_and_program(inputs):
    """mu is the building's comfort penalty, nu the program's; the simulator charges both from the scenario."""
    from dataclasses import replace

    from lbcx.building.physics import Weights
    from lbcx.controllers.constant import Constant
    from lbcx.loop.simulate import simulate

    days = select_days("2020-08-03", "2020-08-03")
    mu7 = replace(inputs, building=replace(inputs.building, comfort_penalty=7.0))
    sc10, sc7 = (make_scenario(i, PC(nu=3.0), days, start_step=150, n_steps=12) for i in (inputs, mu7))
    assert sc10.weights == Weights(mu=10.0, nu=3.0) and sc7.weights == Weights(mu=7.0, nu=3.0)
    r10, r7 = (simulate(Constant(inputs.building, "max_cooling"), sc, inputs.building) for sc in (sc10, sc7))
    assert r10.comfort_cost.sum() > 0 and r10.pc_cost.sum() > 0
    np.testing.assert_allclose(r7.comfort_cost, 0.7 * r10.comfort_cost, rtol=1e-12)
    np.testing.assert_array_equal(r7.pc_cost, r10.pc_cost)
