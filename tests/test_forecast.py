"""Forecast models: what controllers see of the future, never what the plant runs on."""

from __future__ import annotations

import numpy as np
import pytest

from lbcx.config import compose_config
from lbcx.controllers.mpc import MPC
from lbcx.experiment.assembly import build
from lbcx.inputs import select_days
from lbcx.inputs.forecast import Noisy, Perfect, Persistence
from lbcx.inputs.programs import TOU
from lbcx.inputs.scenario import make_scenario
from lbcx.loop.simulate import simulate


def _obs(sc, building, t, K):
    x = np.zeros((sc.n_days, 5))
    return sc.observe(building, t, x, np.tile(building.u_min_power, (sc.n_days, 1)), K)


def test_perfect_is_the_true_inputs(inputs, building):
    days = select_days("2020-08-03", "2020-08-04")
    sc = make_scenario(inputs, TOU(), days, start_step=120, n_steps=48)
    assert sc.forecast == Perfect()
    assert np.array_equal(_obs(sc, building, 10, 12).w, sc.w[:, 10:22])


def test_noisy_errors_grow_with_lead_and_are_one_realisation_per_issue(inputs, building):
    days = select_days("2020-08-01", "2020-08-31")
    noisy = Noisy(temp_k=1.0, solar_rel=0.2, seed=3)
    sc = make_scenario(inputs, TOU(), days, forecast=noisy)
    true = make_scenario(inputs, TOU(), days)
    o48, o12 = _obs(sc, building, 100, 48), _obs(sc, building, 100, 12)
    err = o48.w[:, :, 0] - true.w[:, 100:148, 0]
    assert np.all(err[:, 0] == 0.0)  # the current step is measured
    # A random walk in lead: std sqrt(lead h) x 1 K; 4 h ahead about 2 K, 1 h ahead about 1 K.
    assert 0.6 < err[:, 12].std() < 1.5 and 1.3 < err[:, 47].std() < 2.9
    assert np.array_equal(o12.w, o48.w[:, :12])  # one path: the shorter window is the longer one's start
    assert np.array_equal(_obs(sc, building, 100, 48).w, o48.w)  # keyed on (seed, day, issue step)
    assert not np.array_equal(_obs(sc, building, 101, 12).w[:, 1:], o48.w[:, 2:13])  # a new issue, a new draw
    assert np.all(o48.w[:, :, 1:] >= 0.0)
    assert np.array_equal(sc.w, true.w)  # the plant's inputs are untouched
    with pytest.raises(ValueError, match=r"forecast.temp_k=-1.0"):
        Noisy(temp_k=-1.0)


def test_persistence_shows_yesterday(inputs, building):
    """The first training day (1 July) has its previous day in the generated inputs too."""
    make_scenario(inputs, TOU(), select_days("2020-07-01", "2020-07-01"), forecast=Persistence())
    days = select_days("2020-08-03", "2020-08-03")
    sc = make_scenario(inputs, TOU(), days, forecast=Persistence())
    yesterday = make_scenario(inputs, TOU(), select_days("2020-08-02", "2020-08-02"))
    o = _obs(sc, building, 50, 24)
    assert np.array_equal(o.w[:, 1:], yesterday.w[:, 51:74]) and np.array_equal(o.w[:, 0], sc.w[:, 50])
    with pytest.raises(ValueError, match=r"persistence.s previous day covers 0 of the 288 steps of 2020-06-29"):
        make_scenario(inputs, TOU(), select_days("2020-06-30", "2020-06-30"), forecast=Persistence())


def test_a_wrong_forecast_reaches_mpc_and_not_the_plant_or_opt():
    """Through the app: a noisy forecast changes MPC's plans (and so its cost), not the plant's inputs nor
    OPT's cost, which stays the clairvoyant optimum below both."""
    from lbcx.controllers.opt import OPT

    base = ["program=tou", "days.test.limit=2", "days.start_step=120", "days.n_steps=48", "progress=false"]
    perfect = build(compose_config([*base, "controller=mpc"]))
    noisy = build(compose_config([*base, "controller=mpc", "forecast=noisy", "forecast.temp_k=3.0"]))
    mpc = [simulate(MPC(e.building), e.scenario("test"), e.building, 12) for e in (perfect, noisy)]
    opt = [simulate(OPT(e.building, progress=False), e.scenario("test"), e.building).daily_cost
           for e in (perfect, noisy)]
    assert not np.allclose(mpc[0].u, mpc[1].u)  # the planner saw other weather
    assert np.array_equal(opt[0], opt[1]) and np.all(opt[0] <= mpc[1].daily_cost + 1e-6)
    assert np.array_equal(noisy.scenario("test").w, perfect.scenario("test").w)
    assert noisy.scenario("train").forecast == noisy.scenario("test").forecast  # trained on the same model
    no_train = build(compose_config([*base, "forecast=noisy", "forecast_in_training=false"]))
    assert no_train.scenario("train").forecast == Perfect() and no_train.scenario("test").forecast != Perfect()
    with pytest.raises(ValueError, match=r"forecast.temp_k=-1.0"):
        build(compose_config([*base, "forecast=noisy", "forecast.temp_k=-1.0"]))
