"""System identification: exact recovery from noise-free data, the model file, bad tables, the CLI."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from lbcx.controllers.constant import Constant
from lbcx.identify import identify, load_trajectories
from lbcx.identify.data import from_frame
from lbcx.identify.fit import coefficients
from lbcx.identify.model_file import save_model
from lbcx.inputs.fetch import DataError, load_model
from lbcx.loop.simulate import simulate
from lbcx.plants.rom import Perturbed


class RandomFlows(Constant):
    """Uniform random actions in the box (seeded): every regressor of the step is excited."""

    def act(self, obs):
        rng = np.random.default_rng(obs.t)
        return rng.uniform(self.building.lb, self.building.ub, size=(obs.x.shape[0], 6))


def table(plant, scenario) -> pd.DataFrame:
    return simulate(RandomFlows(plant), scenario, plant).trajectories()


@pytest.mark.parametrize("method", ["output_error", "one_step"])
@pytest.mark.parametrize("perturbed", [False, True])
def test_noise_free_data_give_the_plants_coefficients_back(short_tou, building, method, perturbed):
    plant = Perturbed(dynamics=0.2, gains=0.3, seed=3).building(building) if perturbed else building
    traj = from_frame(table(plant, short_tou), "sim")
    assert traj.T.shape == (2, 48, 5) and traj.days == ("2020-08-03", "2020-08-04")
    fit = identify(traj, building, method)  # the nominal model gives C, mean_output, neighbours
    np.testing.assert_allclose(coefficients(fit.building), coefficients(plant), rtol=1e-6)
    assert max(fit.stats["train_open_loop_rmse_k"]) < 1e-6 and fit.stderr.shape == (5, 5)


def test_a_wrong_neighbour_cannot_be_fitted_away(short_tou, building):
    """The neighbour regressor matters: with zone 1's neighbour wrong the fit no longer reproduces the data."""
    from dataclasses import replace

    traj = from_frame(table(building, short_tou), "sim")
    wrong = replace(building, neighbor=(2, *building.neighbor[1:]) if building.neighbor[0] != 2
                    else (3, *building.neighbor[1:]))
    assert max(identify(traj, wrong, "one_step").stats["train_open_loop_rmse_k"]) > 1e-3


def test_model_file_round_trips_and_runs_in_place_of_the_published_model(short_tou, building, tmp_path):
    from lbcx.building.physics import Building
    from lbcx.config import compose_config
    from lbcx.experiment.assembly import build

    plant = Perturbed(dynamics=0.2, gains=0.3, seed=3).building(building)
    path = save_model(tmp_path / "m.yaml", plant, {"source": "test", "stderr": {"A": np.zeros(5)}})
    text = path.read_text()
    assert text.startswith("# A five-zone ROM") and "identified:" in text and "source: test" in text
    assert Building.from_model(load_model(path)) == Building.from_model(load_model(path), T_init=plant.T_init)
    exp = build(compose_config([f"building.model={path}", "progress=false"]))
    np.testing.assert_array_equal(coefficients(exp.building), coefficients(plant))
    assert exp.building.C == building.C and exp.building.u_min == building.u_min
    with pytest.raises(ValueError, match=r"building\.model=.*nope\.yaml: file not found"):
        from lbcx.config import validate

        validate(compose_config([f"building.model={tmp_path}/nope.yaml"]))


def test_unset_model_keeps_the_config_hash():
    from lbcx import tracking

    full = {"building": {"params": {"comfort_penalty": 10.0}, "model": None}, "controller": {"name": "rbc"}}
    before = {"building": {"params": {"comfort_penalty": 10.0}}, "controller": {"name": "rbc"}}
    assert tracking.config_hash(full) == tracking.config_hash(before)


def test_bad_tables_get_one_error_naming_file_and_column(short_tou, building, tmp_path):
    df = table(building, short_tou)
    cases = {
        "no T_3": (df.drop(columns="T_3"), r"column 'T_3' missing"),
        "in F": (df.assign(T_oa=df["T_oa"] * 1.8 + 32), r"column 'T_oa' is .* outside -60\.\.60: expected C"),
        "in W": (df.assign(m_2=df["m_2"] * 1000), r"column 'm_2' is .* outside 0\.\.20: expected kg/s"),
        "gap": (df.drop(index=10), r"day 2020-08-03 has a gap in its 5-minute steps at 2020-08-03 10:55:00"),
        "short day": (df.drop(index=47), r"day 2020-08-03 has 47 steps where another has 48"),
        "order": (df.iloc[::-1], r"rows not in time order"),
        "blank": (df.assign(T_1=df["T_1"].where(df.index != 5)), r"column 'T_1' has missing or non-numeric"),
    }
    for name, (bad, pattern) in cases.items():
        path = tmp_path / f"{name.replace(' ', '_')}.csv"
        bad.to_csv(path, index=False)
        with pytest.raises(DataError, match=rf"{path}: {pattern}"):
            load_trajectories(path)
    with pytest.raises(DataError, match=r"no column 'timestamp'"):
        from_frame(df.drop(columns=["date", "time"]), "x")


def test_cli_writes_the_model_file_the_figure_and_the_held_out_rmse(short_tou, building, tmp_path, capsys):
    from lbcx.building.physics import Building
    from lbcx.cli import identify as cli

    days = simulate(RandomFlows(building), short_tou, building).trajectories()
    stamps = pd.to_datetime(days["date"] + " " + days["time"])
    csv = tmp_path / "bms.csv"
    days.drop(columns=["date", "step", "time"]).assign(timestamp=stamps).to_csv(csv, index=False)
    out = cli.main([str(csv), "--out", str(tmp_path / "id.yaml"), "--held-out-days", "1"])
    assert (tmp_path / "id.yaml").is_file() and (tmp_path / "id.png").stat().st_size > 0
    assert (out["held_out_24h_open_loop_rmse_k"] < 1e-6).all() and (out["prior_24h_open_loop_rmse_k"] < 1e-6).all()
    printed = capsys.readouterr().out
    assert "identified from 1 days" in printed and "building.model=" in printed
    b = Building.from_model(load_model(tmp_path / "id.yaml"))
    np.testing.assert_allclose(coefficients(b), coefficients(building), rtol=1e-6)
    with pytest.raises(SystemExit):
        cli.main([str(csv), "--held-out-days", "2"])


def test_an_edited_model_file_with_a_wrong_shape_names_the_key(building, tmp_path):
    import yaml

    path = save_model(tmp_path / "m.yaml", building)
    doc = yaml.safe_load(path.read_text())
    doc["B"] = doc["B"][:3]
    path.write_text(yaml.safe_dump(doc))
    with pytest.raises(DataError, match=r"m\.yaml: key 'B' has shape \(3, 5\), expected \(4, 5\)"):
        load_model(path)


SHORT = ["days.train.limit=2", "days.val.limit=1", "days.test.limit=1", "days.start_step=120", "days.n_steps=48",
         "progress=false"]


def test_identified_model_is_what_controllers_get_and_opt_keeps_the_plant():
    """model=identified: RBC runs the plant's first training days, the model is fitted from them (exact here:
    noise-free data of the nominal plant), controllers plan on it, OPT on the plant."""
    from lbcx.config import compose_config
    from lbcx.experiment.assembly import build

    exp = build(compose_config(["model=identified", "model.days=2", *SHORT]))
    assert exp.identified is not None and exp.identified.train_days == ("2020-07-01", "2020-07-02")
    np.testing.assert_allclose(coefficients(exp.building), coefficients(exp.inputs.building), rtol=1e-6)
    assert exp.building is not exp.inputs.building and exp.simulated is exp.inputs.building
    perturbed = build(compose_config(["model=identified", "plant=perturbed", "plant.dynamics=0.2", *SHORT]))
    assert perturbed.controller(compose_config(["controller=opt", *SHORT]).controller).building is perturbed.simulated
    assert perturbed.controller().building is perturbed.building  # RBC, the default controller: the model
    np.testing.assert_allclose(coefficients(perturbed.building), coefficients(perturbed.simulated), rtol=1e-6)
    oracle = build(compose_config(["model=oracle", "plant=perturbed", "plant.dynamics=0.2", *SHORT]))
    assert oracle.building == oracle.simulated != oracle.inputs.building and oracle.identified is None
    assert build(compose_config(SHORT)).model is None  # model=exact: the published model
    with pytest.raises(ValueError, match=r"model\.method='fast'"):
        build(compose_config(["model=identified", "model.method=fast", *SHORT]))


def test_a_run_on_the_identified_model_logs_it(store, tmp_path, monkeypatch):
    import mlflow
    from omegaconf import OmegaConf

    from lbcx import tracking
    from lbcx.app import run
    from lbcx.config import compose_config

    monkeypatch.chdir(tmp_path)
    row = run(compose_config(["model=identified", "model.days=1", "baseline=false", f"mlflow.tracking_uri={store}",
                              *SHORT])).iloc[0]
    client = mlflow.MlflowClient(store)
    r = client.get_run(row["run_id"])
    assert r.data.metrics["model/train_open_loop_rmse_k_max"] < 1e-6 and r.data.metrics["model/days"] == 1
    assert "identified_model.yaml" in {a.path for a in client.list_artifacts(row["run_id"])}
    exact = OmegaConf.to_container(compose_config(SHORT), resolve=True)
    assert tracking.config_hash(exact) == tracking.config_hash({k: v for k, v in exact.items() if k != "model"})



def test_a_run_with_noisy_sensors_logs_their_readings_and_a_fit_reads_them(store, tmp_path, monkeypatch):
    """A perturbed plant with plant.sensor_k=0.2: the trajectory table has the sensors' readings beside the
    true temperatures, and identifying from the run reads the readings, as a building's data would be."""
    import mlflow

    from lbcx.app import run
    from lbcx.config import compose_config

    monkeypatch.chdir(tmp_path)
    noisy = ["plant=perturbed", "plant.sensor_k=0.2", "baseline=false", f"mlflow.tracking_uri={store}"]
    row = run(compose_config([*noisy, *SHORT])).iloc[0]
    mlflow.set_tracking_uri(store)
    traj = pd.read_parquet(mlflow.artifacts.download_artifacts(run_id=row["run_id"],
                                                               artifact_path="trajectories.parquet"))
    noise = traj[[f"T_{z}_sensor" for z in range(1, 6)]].to_numpy() - traj[[f"T_{z}" for z in range(1, 6)]].to_numpy()
    assert noise.shape == (48, 5) and 0.15 < noise.std() < 0.25 and abs(noise.mean()) < 0.05
    data = load_trajectories(row["run_id"])
    np.testing.assert_array_equal(data.T[0], traj[[f"T_{z}_sensor" for z in range(1, 6)]].to_numpy())
    with pytest.raises(DataError, match=r"sensor columns \['T_2_sensor', .*'T_5_sensor'\] missing"):
        from_frame(traj.drop(columns=["T_2_sensor", "T_5_sensor"]), "t.csv")
    exact = run(compose_config(["baseline=false", f"mlflow.tracking_uri={store}", *SHORT])).iloc[0]
    assert "T_1_sensor" not in pd.read_parquet(mlflow.artifacts.download_artifacts(
        run_id=exact["run_id"], artifact_path="trajectories.parquet")).columns


def test_learners_on_an_identified_model_share_training_only_on_the_same_plant():
    from lbcx import tracking

    def key(model: str, plant_seed: int) -> str:
        return tracking.training_key({"model": {"name": model}, "plant": {"name": "perturbed", "seed": plant_seed},
                                      "controller": {"name": "dpc", "seed": 0}}, {})

    assert key("exact", 1) == key("exact", 2)  # the model is the published one whatever the plant
    assert key("identified", 1) != key("identified", 2)  # each plant's data give their own model


class Planner(RandomFlows):
    """Random actions that say which model they were given: as MPC does, it is rebuilt on a new model."""

    def with_model(self, building):
        return Planner(building)


def test_adaptive_model_reidentifies_between_test_days_from_their_own_data(short_tou, building):
    """model=adaptive on a perturbed plant with exact sensors: day 1 runs on the published model, and from
    day 1's own data the model of day 2 is the plant's to 1e-6; the rollout is the days' own, in order
    (these actions do not depend on the model); a controller without with_model runs as it is."""
    from lbcx.identify.protocol import Adaptive

    plant = Perturbed(dynamics=0.2, gains=0.3, seed=3).building(building)
    given = []

    def run(controller, scenario):
        given.append(controller.building)
        return simulate(controller, scenario, plant)

    def sensed(r):
        return from_frame(r.trajectories(), "test days")

    rollout, fits = Adaptive(progress=False).test(Planner(building), short_tou, run, sensed)
    assert len(fits) == 1 and fits[0].train_days == ("2020-08-03",)
    assert given[0] is building
    np.testing.assert_allclose(coefficients(given[1]), coefficients(plant), rtol=1e-6)
    by_day = [simulate(RandomFlows(building), short_tou.subset([d]), plant).cost for d in range(2)]
    np.testing.assert_array_equal(rollout.cost, np.concatenate(by_day))
    given.clear()
    _, none = Adaptive(progress=False).test(RandomFlows(building), short_tou, run, sensed)
    assert none == [] and len(given) == 1
    with pytest.raises(ValueError, match=r"model.every=0"):
        Adaptive(every=0)


def test_an_adaptive_run_logs_its_refits(store, tmp_path, monkeypatch):
    """python run.py model=adaptive controller=mpcc on a perturbed plant: MPC-C re-identifies after each of
    the first two of three test days, from noise-free data, and the run logs it."""
    import mlflow

    from lbcx.app import run
    from lbcx.config import compose_config

    monkeypatch.chdir(tmp_path)
    days = [s for s in SHORT if not s.startswith(("days.test.limit", "days.n_steps"))]
    row = run(compose_config(["model=adaptive", "controller=mpcc", "lookahead=6", "plant=perturbed",
                              "plant.dynamics=0.1", "baseline=false", f"mlflow.tracking_uri={store}",
                              "days.test.limit=3", "days.n_steps=24", *days])).iloc[0]
    m = mlflow.MlflowClient(store).get_run(row["run_id"]).data.metrics
    assert m["model/refits"] == 2 and m["model/days"] == 2 and m["model/train_open_loop_rmse_k_max"] < 1e-6
