"""Plant variants: the simulated building is a second parameter set; controllers keep the model."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from lbcx.config import ConfigError, compose_config
from lbcx.experiment.assembly import build
from lbcx.plants.rom import MAX_DECAY, Nominal, Perturbed

BASE = ["program=tou", "days.test.limit=2", "days.start_step=120", "days.n_steps=48", "progress=false"]


def test_nominal_is_the_model_and_perturbed_a_seeded_parameter_set(building):
    assert Nominal().building(building) is building
    p = Perturbed(dynamics=0.05, gains=0.1, seed=1).building(building)
    assert p == Perturbed(dynamics=0.05, gains=0.1, seed=1).building(building)  # drawn from the seed alone
    assert p != Perturbed(dynamics=0.05, gains=0.1, seed=2).building(building)
    rel_a = np.array(p.A) / np.array(building.A) - 1
    rel_b = np.array(p.B) / np.array(building.B) - 1
    assert 0 < np.abs(rel_a).max() < 0.25 and 0 < np.abs(rel_b[3]).max() < 0.5
    assert max(p.A) <= MAX_DECAY and (p.inv_cop, p.k1, p.u_max) == (building.inv_cop, building.k1, building.u_max)
    assert Perturbed(dynamics=0.0, gains=0.0).building(building) == building
    with pytest.raises(ValueError, match=r"plant.dynamics=-0.1"):
        Perturbed(dynamics=-0.1)


def test_the_simulator_runs_the_plant_and_only_opt_plans_on_it():
    from lbcx.app import evaluate

    nominal = build(compose_config([*BASE, "controller=mpc"]))
    exp = build(compose_config([*BASE, "controller=mpc", "plant=perturbed", "plant.dynamics=0.1"]))
    assert nominal.simulated == nominal.building and exp.simulated != exp.building
    mpc = exp.controller()
    assert mpc.building == exp.building  # the controller keeps the model
    opt = exp.controller(compose_config([*BASE, "controller=opt", "plant=perturbed", "plant.dynamics=0.1"]).controller)
    assert opt.building == exp.simulated  # the baseline is the optimum of the true building
    test = exp.scenario("test")
    _, on_plant = evaluate(exp, mpc, test)
    _, on_model = evaluate(nominal, nominal.controller(), nominal.scenario("test"))
    _, best = evaluate(exp, opt, test)
    assert not np.allclose(on_plant["cost"], on_model["cost"])  # the mismatch shows in the cost
    assert np.all(best["cost"] <= on_plant["cost"] + 1e-6)
    with pytest.raises(ConfigError, match=r"plant.dynamics=-1.0"):
        build(compose_config([*BASE, "plant=perturbed", "plant.dynamics=-1.0"]))


def test_sensors_are_seeded_per_day_and_step_with_the_configured_spread(building):
    from lbcx.plants.rom import EXACT, Sensors

    days = tuple(pd.Timestamp("2020-08-01") + pd.Timedelta(days=d) for d in range(40))
    T = np.full((40, 5), 24.0)
    sensors = Sensors(temp_k=0.3, seed=1)
    reads = np.stack([sensors.read(T, days, step) for step in range(100)])
    assert np.array_equal(reads[7], sensors.read(T, days, 7))  # the same reading for every controller
    assert not np.array_equal(reads[7], reads[8]) and not np.array_equal(reads[7][0], reads[7][1])
    assert not np.array_equal(reads[7], Sensors(temp_k=0.3, seed=2).read(T, days, 7))
    assert (reads - 24.0).std() == pytest.approx(0.3, rel=0.05) and abs((reads - 24.0).mean()) < 0.01
    assert EXACT.read(T, days, 0) is T
    with pytest.raises(ConfigError, match=r"plant.sensor_k=-0.5"):
        build(compose_config([*BASE, "plant=perturbed", "plant.sensor_k=-0.5"]))


def test_noisy_sensors_change_what_controllers_read_not_what_the_plant_does():
    from lbcx.app import evaluate
    from lbcx.controllers.constant import Constant

    exact = build(compose_config([*BASE, "controller=mpc"]))
    noisy = build(compose_config([*BASE, "controller=mpc", "plant=perturbed", "plant.dynamics=0", "plant.gains=0",
                                  "plant.sensor_k=0.5"]))
    assert noisy.simulated == exact.building and exact.test_plant().sensors.temp_k == 0.0
    test = noisy.scenario("test")
    plant = noisy.test_plant()
    plant.reset(test)
    reading = plant.read(5)
    obs = test.observation(5, reading.T, reading.x, np.zeros((2, 6)), 3)
    assert 0 < np.abs(obs.T - test.T0).max() < 3.0 and np.array_equal(plant.temps(), test.T0)
    assert np.allclose(obs.x, exact.building.state_from_temps(obs.T))  # state and temperatures read alike
    # A controller that ignores what it reads costs the same: the plant steps on the true state.
    _, blind_exact = evaluate(exact, Constant(exact.building), exact.scenario("test"))
    _, blind_noisy = evaluate(noisy, Constant(noisy.building), test)
    assert np.array_equal(blind_exact["cost"], blind_noisy["cost"])
    _, mpc_exact = evaluate(exact, exact.controller(), exact.scenario("test"))
    _, mpc_noisy = evaluate(noisy, noisy.controller(), test)
    assert not np.allclose(mpc_exact["cost"], mpc_noisy["cost"])


def test_the_models_power_beside_the_metered_is_the_metered_on_the_rom_plant():
    from lbcx.loop.metrics import daily_kpis, model_power
    from lbcx.loop.simulate import simulate

    exp = build(compose_config(BASE))
    r = simulate(exp.controller(), exp.scenario("test"), exp.test_plant())
    assert np.array_equal(model_power(exp.building, r), r.p_total)  # one formula, the ROM plant meters it
    daily = daily_kpis(r, exp.building.dt_h, exp.building)
    assert np.array_equal(daily["energy_kwh_model"], daily["energy_kwh"]) and daily["energy_kwh"].min() > 0
