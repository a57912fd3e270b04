"""Climate shift: train on one site, test on another; the hottest test days alone."""

from __future__ import annotations

import numpy as np
import pytest

from lbcx import tracking
from lbcx.config import ConfigError, compose_config
from lbcx.experiment.assembly import build

BASE = ["program=tou", "days.test.limit=3", "progress=false"]


def test_the_test_days_come_from_the_test_site_and_the_baseline_is_keyed_on_it():
    home = build(compose_config(BASE))
    shifted = build(compose_config([*BASE, "+data@test_data=miami"]))
    assert shifted.cfg.test_data.tmy_file == "12839.tm2" and shifted.cfg.data.name == "greensboro"
    # Training and validation stay at home; the test days are Miami's, hotter.
    assert np.array_equal(shifted.scenario("train").w, home.scenario("train").w)
    assert shifted.scenario("test").w[:, :, 0].mean() > home.scenario("test").w[:, :, 0].mean() + 1.0
    keys = [tracking.baseline_key(e.cfg, e.test_site.exogenous_sha256, e.days["test"]) for e in (home, shifted)]
    assert keys[0] != keys[1]  # OPT's baseline is computed on the test site


def test_the_hottest_test_days_alone():
    every = build(compose_config(["program=tou", "progress=false"]))
    hot = build(compose_config(["program=tou", "progress=false", "days.test.hottest=5"]))
    mean_t = {d: every.scenario("test").subset([i]).w[0, :, 0].mean() for i, d in enumerate(every.days["test"])}
    assert len(hot.days["test"]) == 5 and hot.days["test"] == sorted(hot.days["test"])
    assert min(mean_t[d] for d in hot.days["test"]) >= sorted(mean_t.values())[-5]
    with pytest.raises(ConfigError, match=r"days.test.hottest=0: must be >= 1"):
        build(compose_config(["days.test.hottest=0"]))
    with pytest.raises(ConfigError, match=r"test_data.exogenous_csv=/no/such.csv: file not found"):
        build(compose_config(["+data@test_data=csv", "test_data.exogenous_csv=/no/such.csv"]))


@pytest.mark.parametrize("condition,check", [
    ("noise_mid", lambda c: c.forecast.name == "noisy" and c.forecast.temp_k == 1.0),
    ("persistence", lambda c: c.forecast.name == "persistence"),
    ("mismatch_high", lambda c: c.plant.name == "perturbed" and c.plant.dynamics == 0.1),
    ("miami", lambda c: c.test_data.name == "miami" and c.data.name == "greensboro"),
    ("perfect", lambda c: c.forecast.name == "perfect" and c.plant.name == "nominal" and c.test_data is None),
])
def test_robustness_conditions_compose(condition, check):
    from lbcx.app import in_grid

    cfg = compose_config(["+experiment=robustness", f"+condition={condition}", "controller=mpc", "lookahead=48"])
    assert cfg.condition == condition and check(cfg) and in_grid(cfg)
    assert not in_grid(compose_config(["+experiment=robustness", f"+condition={condition}", "controller=mpc",
                                       "lookahead=12"]))
    build(cfg)
