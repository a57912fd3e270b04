"""The Hydra app and MLflow tracking, on short days in a temporary store."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import mlflow
import pandas as pd
import pytest
from hydra.errors import ConfigCompositionException, MissingConfigException

from lbcx.app import run
from lbcx.config import ConfigError, compose_config
from lbcx.experiment.assembly import build

ROOT = Path(__file__).resolve().parents[1]
SHORT = ["days.test.limit=1", "days.train.limit=1", "days.val.limit=1", "days.start_step=120", "days.n_steps=24",
         "progress=false"]


def cfg_of(*overrides: str):
    return compose_config(overrides)


@pytest.mark.parametrize("group,options", [("program", ["tou", "rtp", "pc"]),
                                           ("controller", ["opt", "rbc", "replay", "constant", "mpc", "mpcc"]),
                                           ("controller", ["dpc", "mpccl", "rlc"]),
                                           ("data", ["greensboro", "miami", "csv"]),
                                           ("forecast", ["perfect", "noisy", "persistence"]),
                                           ("plant", ["nominal", "perturbed"])])
def test_every_group_composes(group, options):
    for opt in options:
        cfg = cfg_of(f"{group}={opt}", "lookahead=3")
        assert cfg[group].name == opt.replace("_", "-") and cfg.lookahead == 3
        # each controller picks its trainer: learners their own, the others none
        assert cfg.trainer.name == {"dpc": "dpc", "mpccl": "mpccl", "rlc": "ppo"}.get(opt, "none")


def test_data_group_picks_the_weather_file():
    assert cfg_of().data.tmy_file == "723170TYA.CSV"
    assert cfg_of("data=miami").data.tmy_file == "12839.tm2"


@pytest.mark.parametrize(
    ("overrides", "error", "message"),
    [
        (["controller=nope"], MissingConfigException, "controller/nope"),
        (["program=nope"], MissingConfigException, "program/nope"),
        (["lookahed=3"], ConfigCompositionException, "lookahed"),
        (["lookahead=0"], ConfigError, "lookahead=0"),
        (["lookahead=289"], ConfigError, "lookahead=289"),
        (["building.params.u_min.5=17.0"], ConfigError,
         r"building.params.u_min\[5\]=17.0 > building.params.u_max\[5\]"),
        (["days.test.start=2021-08-01", "days.test.end=2021-08-03"], ConfigError,
         "days.test: the selection matches no whole day"),
        (["days.test.start=2020-08-30", "days.test.end=2020-09-02"], ConfigError,
         r"days.test: 2 of 4 selected days \(2020-09-01, 2020-09-02\) are not whole days of .*2020-08-31 23:55"),
        (["+controler=mpc"], ConfigError, r"^controler: unknown key \(did you mean 'controller'\?\)"),
        (["+days.tset.limit=2"], ConfigError, r"days.tset: unknown key \(did you mean 'test'\?\)"),
        (["+days.test.limt=3"], ConfigError, r"days.test.limt: unknown key \(did you mean 'limit'\?\)"),
        (["+data.tmy=x"], ConfigError, r"data.tmy: unknown key"),
        (["+mlflow.uri=x"], ConfigError, r"mlflow.uri: unknown key"),
        (["+building.parms.u_min=[0]"], ConfigError, r"building.parms: unknown key \(did you mean 'params'\?\)"),
        (["seed=-1"], ConfigError, "seed=-1: must be a non-negative integer"),
        (["threads=0"], ConfigError, "threads=0: must be at least 1"),
        (["days.test.start=2020-08-05", "days.test.end=2020-08-01"], ConfigError, "days.test: the selection"),
        (["data.exogenous_csv=/no/such.csv"], ConfigError, "data.exogenous_csv=/no/such.csv: file not found"),
        (["data.dir=/no/such/dir"], ConfigError, "data.dir=/no/such/dir: not a directory"),
        (["data=csv"], ConfigError, "data=csv: data.exogenous_csv is not set"),
        (["data=nope"], MissingConfigException, "data/nope"),
        (["lookahead=abc"], ConfigCompositionException, "lookahead=abc"),
        (["days.test.limt=3"], ConfigCompositionException, "days.test.limt"),
        (["workers=0"], ConfigError, "workers=0: must be at least 1"),
        (["building.params.u_min=[0.22,0.22]"], ConfigError, r"building.params.u_min: 2 entries, expected 6"),
        (["building.params.u_max=3"], ConfigError, r"building.params.u_max=3: expected a list of 6 numbers"),
        (["controller=opt", "trainer=rbc_grid"], ConfigError, "trainer=rbc_grid: controller=opt takes no trainer"),
        (["controller=opt", "+trainer.epochs=3"], ConfigError,
         r"trainer.epochs: unknown key; expected one of \['name'\]"),
        (["controller=rbc", "trainer=dpc"], ConfigError,
         "trainer=dpc does not fit controller=rbc: it takes trainer=rbc_grid"),
        (["controller=dpc", "trainer.lr=fast"], ConfigCompositionException, "trainer.lr"),
        (["controller=dpc", "trainer.epoch=3"], ConfigCompositionException, "trainer.epoch"),
        (["days.test.dates=[2020-08-05,2020-08-05]"], ConfigError, "days.test.dates: 2020-08-05 given more than once"),
        (["days.val.start=2020-07-30", "days.val.end=2020-08-02"], ConfigError,
         r"days.val and days.test overlap on 2 day\(s\) \(2020-08-01, 2020-08-02\): the splits must be"),
        (["days.train.end=2020-07-26"], ConfigError, r"days.train and days.val overlap on 2 day\(s\) \(2020-07-25, "),
        (["days.train.dates=[2020-08-09]"], ConfigError, r"days.train and days.test overlap on 1 day\(s\)"),
        (["days.start_step=280", "days.n_steps=20"], ConfigError,
         "days.start_step=280, days.n_steps=20: window does not fit a day of 288 steps"),
        (["controller=opt", "+controller.startz=[mid]"], ConfigError,
         r"controller.startz: unknown key \(did you mean 'starts'\?\)"),
        (["+program.nuu=3"], ConfigError, "program.nuu: unknown key"),
        (["+building.params.u_mn=[0]"], ConfigError, r"building.params.u_mn: unknown key \(did you mean 'u_min'\?\)"),
        (["+building.gains.shgcc=0.3"], ConfigError, "building.gains.shgcc: unknown key"),
        (["controller=dpc", "+trainer.epochz=3"], ConfigError,
         r"trainer.epochz: unknown key \(did you mean 'epochs'\?\)"),
        (["controller=rlc", "+trainer.iteration=3"], ConfigError,
         r"trainer.iteration: unknown key \(did you mean 'iterations'\?\)"),
        (["controller=mpccl", "+trainer.tbtt=3"], ConfigError,
         r"trainer.tbtt: unknown key \(did you mean 'tbptt'\?\)"),
    ],
)
def test_config_errors_name_the_key(overrides, error, message):
    with pytest.raises(error, match=message):
        build(cfg_of(*overrides))


@pytest.fixture
def store(store, tmp_path, monkeypatch):
    """The shared store, run from inside ``tmp_path`` (Hydra's and MLflow's relative paths land there)."""
    monkeypatch.chdir(tmp_path)
    return store


def _runs(uri, program="tou"):
    mlflow.set_tracking_uri(uri)
    return mlflow.search_runs(experiment_names=[f"lbcx-{program}"])


def test_run_names_tell_the_cells_and_seeds_apart():
    """The UI's run name: a seed for a learner, the condition, building and model source where they are
    not the paper's; no K for a controller that does not look ahead."""
    from lbcx.app import run_name

    cases = {("controller=dpc", "lookahead=3", "seed=1", "+condition=mismatch_mid", "plant.seed=2"):
             "dpc-tou-K3-s1-mismatch_mid-p2",
             ("controller=mpc", "lookahead=48", "model=oracle", "program=pc"): "mpc-pc-K48-oracle",
             ("controller=rbc", "seed=3", "+condition=noise_mid"): "rbc-tou-noise_mid",
             ("controller=opt", "lookahead=6"): "opt-tou"}
    for overrides, name in cases.items():
        cfg = cfg_of(*overrides)
        assert run_name(cfg, cfg.controller) == name, overrides


def test_run_logs_everything_and_reuses_the_baseline(store):
    table = run(cfg_of(*SHORT, f"mlflow.tracking_uri={store}"))
    assert list(table["controller"]) == ["opt", "rbc"]  # the missing OPT baseline came first
    assert table["lookahead"].isna().all()  # neither looks ahead: no K in their rows
    runs = _runs(store)
    assert set(runs["status"]) == {"FINISHED"} and len(runs) == 2
    rbc = runs[runs["tags.controller"] == "rbc"].iloc[0]
    opt = runs[runs["tags.controller"] == "opt"].iloc[0]
    for m in ("cost_mean", "rel_error_vs_opt", "energy_kwh_mean", "discomfort_kh_mean", "peak_kw_mean",
              "time_per_day_s"):
        assert f"metrics.test/{m}" in runs and rbc[f"metrics.test/{m}"] == rbc[f"metrics.test/{m}"]
    assert opt["metrics.train/time_s"] != opt["metrics.train/time_s"]  # OPT does not train: no training time
    assert rbc["metrics.train/time_s"] >= 0
    rel = (rbc["metrics.test/cost_mean"] - opt["metrics.test/cost_mean"]) / opt["metrics.test/cost_mean"]
    assert rbc["metrics.test/rel_error_vs_opt"] == pytest.approx(rel)
    assert rel > 0  # OPT is no worse than RBC
    assert rbc["tags.program"] == "tou" and rbc["tags.lookahead"] == "12" and len(rbc["tags.git_commit"]) > 0
    assert rbc["params.controller._target_"] == "lbcx.controllers.rbc.RBC"
    arts = {a.path for a in mlflow.MlflowClient().list_artifacts(rbc["run_id"])}
    assert (Path(store.removeprefix("sqlite:///")).parent / "artifacts" / "lbcx-tou").is_dir()
    assert not Path("mlruns").exists()  # nothing lands outside the store's folder
    assert {"config.yaml", "daily.csv", "trajectories.parquet", "hottest_day.png"} <= arts
    experiment = mlflow.get_experiment_by_name("lbcx-tou")  # the UI opens it on its runs table, described
    assert experiment.tags["mlflow.experimentKind"] == "custom_model_development"
    assert "TOU demand-response program" in experiment.tags["mlflow.note.content"]
    from lbcx.cli.ui import runs_pages  # what `make ui` prints before serving

    assert runs_pages(store, "127.0.0.1", 5000) == {
        "lbcx-tou": f"http://127.0.0.1:5000/#/experiments/{experiment.experiment_id}/runs"}
    # A second run finds the OPT baseline in the store instead of recomputing it.
    table2 = run(cfg_of(*SHORT, f"mlflow.tracking_uri={store}", "controller=constant"))
    assert list(table2["controller"]) == ["constant"]
    assert len(_runs(store)) == 3


def test_finished_config_is_skipped_unless_forced(store):
    cfg = [*SHORT, f"mlflow.tracking_uri={store}", "controller=constant", "baseline=false"]
    first = run(cfg_of(*cfg)).iloc[0]
    again = run(cfg_of(*cfg, "progress=true", "workers=2")).iloc[0]  # how it runs is not what it computes
    assert again["run_id"] == first["run_id"] and again["skipped"] and len(_runs(store)) == 1
    assert again["cost_mean"] == pytest.approx(first["cost_mean"])
    forced = run(cfg_of(*cfg, "force=true")).iloc[0]
    assert forced["run_id"] != first["run_id"] and len(_runs(store)) == 2
    other = run(cfg_of(*cfg, "lookahead=6")).iloc[0]
    assert other["run_id"] not in (first["run_id"], forced["run_id"])
    tags = _runs(store)["tags.config_hash"]
    assert tags.nunique() == 2 and tags.str.len().eq(16).all()


def test_failed_run_is_marked_failed(store, monkeypatch):
    import lbcx.app

    def crash(*args, **kwargs):
        raise RuntimeError("the closed loop crashed")

    monkeypatch.setattr(lbcx.app, "evaluate", crash)  # a failure once the run has started
    with pytest.raises(RuntimeError, match="the closed loop crashed"):
        run(cfg_of(*SHORT, f"mlflow.tracking_uri={store}", "controller=constant", "baseline=false"))
    runs = _runs(store)
    assert list(runs["status"]) == ["FAILED"]


def test_failed_config_is_run_again(store):
    """Only FINISHED runs are reused: a FAILED (or killed) run of the same config is run again, not skipped."""
    cfg = [*SHORT, f"mlflow.tracking_uri={store}", "controller=constant", "baseline=false"]
    first = run(cfg_of(*cfg)).iloc[0]
    mlflow.MlflowClient(store).set_terminated(first["run_id"], "FAILED")
    again = run(cfg_of(*cfg)).iloc[0]
    assert again["run_id"] != first["run_id"] and not again.get("skipped", False)
    runs = _runs(store).set_index("run_id")
    assert runs.loc[again["run_id"], "status"] == "FINISHED" and runs.loc[first["run_id"], "status"] == "FAILED"
    assert again["cost_mean"] == pytest.approx(first["cost_mean"], rel=1e-12)


def test_runs_left_running_by_a_killed_process_are_marked_killed(store):
    """A process killed outright (a session's end) leaves its run RUNNING; the next launch of the same config,
    holding its key's lock, marks it KILLED, also when a FINISHED run is skipped for and nothing resumes."""
    cfg = [*SHORT, f"mlflow.tracking_uri={store}", "controller=constant", "baseline=false"]
    first = run(cfg_of(*cfg)).iloc[0]
    client = mlflow.MlflowClient(store)
    done = client.get_run(first["run_id"])
    zombie = client.create_run(done.info.experiment_id, tags={"config_hash": done.data.tags["config_hash"]})
    other = client.create_run(done.info.experiment_id, tags={"config_hash": "another config"})
    again = run(cfg_of(*cfg)).iloc[0]
    assert again["skipped"] and again["run_id"] == first["run_id"]
    assert client.get_run(zombie.info.run_id).info.status == "KILLED"
    assert client.get_run(other.info.run_id).info.status == "RUNNING"  # not this config's: left alone


def _site_csv(inputs, folder: Path, warmer: float) -> Path:
    """31 July (a train day) and 1 August (a test day) of the generated inputs as a user CSV, ``warmer`` C hotter."""
    df = inputs.exogenous.loc["2020-07-30":"2020-08-01"].copy()
    df["T_oa"] += warmer
    folder.mkdir()
    df.to_csv(folder / "weather.csv")
    return folder / "weather.csv"


def test_runs_are_keyed_on_file_contents_not_names(store, tmp_path, inputs):
    """Two sites' weather files of the same name are two baselines; an edited replay schedule is a new run."""
    a, b = _site_csv(inputs, tmp_path / "site_a", 0.0), _site_csv(inputs, tmp_path / "site_b", 6.0)
    base = [*SHORT, f"mlflow.tracking_uri={store}", "data=csv", "controller=constant", "days.train.dates=[2020-07-30]",
            "days.val.start=2020-07-31"]
    ra = run(cfg_of(*base, f"data.exogenous_csv={a}"))
    rb = run(cfg_of(*base, f"data.exogenous_csv={b}"))
    assert list(rb["controller"]) == ["opt", "constant"]  # site B's own OPT, not site A's
    assert rb["cost_mean"].iloc[0] > ra["cost_mean"].iloc[0]  # 6 C warmer outside costs more
    rel = rb["cost_mean"].iloc[1] / rb["cost_mean"].iloc[0] - 1
    assert rb["rel_error_vs_opt"].iloc[1] == pytest.approx(rel)
    # Replay: the same path with other contents is not the finished run of the old ones.
    sched = tmp_path / "schedule.csv"
    rows = [{"date": "2020-08-01", "step": t, "m_1": 1.0, "m_2": 1.0, "m_3": 1.0, "m_4": 1.0, "m_5": 1.5,
             "T_supply": 13.0} for t in range(288)]
    pd.DataFrame(rows).to_csv(sched, index=False)
    rep = [*SHORT, f"mlflow.tracking_uri={store}", "controller=replay", f"controller.path={sched}", "baseline=false"]
    first = run(cfg_of(*rep)).iloc[0]
    assert run(cfg_of(*rep)).iloc[0]["skipped"]  # unchanged: reused
    pd.DataFrame([{**r, "T_supply": 11.0} for r in rows]).to_csv(sched, index=False)
    edited = run(cfg_of(*rep)).iloc[0]
    assert edited["run_id"] != first["run_id"] and not edited.get("skipped", False)
    assert edited["cost_mean"] != pytest.approx(first["cost_mean"], rel=1e-6)
    tags = mlflow.MlflowClient(store).get_run(edited["run_id"]).data.tags
    assert len(tags["input_sha256.controller.path"]) == 16


def test_deterministic_controllers_run_once_across_seeds(store):
    """The seed is no part of a run's key for a controller that takes none: seed=1 finds seed=0's run."""
    cfg = [*SHORT, f"mlflow.tracking_uri={store}", "controller=constant", "baseline=false"]
    first = run(cfg_of(*cfg, "seed=0")).iloc[0]
    again = run(cfg_of(*cfg, "seed=1")).iloc[0]
    assert again["skipped"] and again["run_id"] == first["run_id"]


def test_experiment_seeds_select_the_jobs_of_a_sweep():
    from omegaconf import OmegaConf

    from lbcx.app import in_grid
    from lbcx.config import CONF_DIR

    assert OmegaConf.load(CONF_DIR / "experiment" / "paper.yaml").hydra.sweeper.params.seed == "0,1,2"
    seeds = {c: [s for s in (0, 1, 2) if in_grid(cfg_of("+experiment=paper", f"controller={c}", "lookahead=3",
                                                          f"seed={s}"))] for c in ("opt", "mpc", "dpc", "rlc")}
    assert seeds == {"opt": [0], "mpc": [0], "dpc": [0, 1, 2], "rlc": [0, 1]}


def test_a_bad_controller_setting_fails_before_the_baseline(store):
    with pytest.raises(Exception, match=r"controller.path=/no/such\.csv: file not found"):
        run(cfg_of(*SHORT, f"mlflow.tracking_uri={store}", "controller=replay", "controller.path=/no/such.csv"))
    assert len(_runs(store)) == 0  # no OPT computed (and no FAILED run) for a typo


@pytest.mark.parametrize(("overrides", "message"), [
    (["controller=dpc", "controller.checkpoint=0123abcd"], r"controller.checkpoint=0123abcd: no such run in sqlite"),
    (["controller=dpc", "trainer.resume_from=0123abcd"], r"trainer.resume_from=0123abcd: no such run in sqlite"),
    (["controller=mpccl", "controller.checkpoint=RBC"], r"controller.checkpoint=.*: the run has no checkpoints/best"),
])
def test_a_bad_run_id_fails_before_any_work(store, overrides, message):
    if "controller.checkpoint=RBC" in overrides:  # a run that exists but trained nothing
        rbc = run(cfg_of(*SHORT, f"mlflow.tracking_uri={store}", "baseline=false")).iloc[0]["run_id"]
        overrides = [o.replace("RBC", rbc) for o in overrides]
    before = len(_runs(store))
    with pytest.raises(ConfigError, match=message):
        run(cfg_of(*SHORT, f"mlflow.tracking_uri={store}", *overrides))
    assert len(_runs(store)) == before  # no OPT baseline, no FAILED run


def test_a_replay_missing_test_steps_fails_before_the_baseline(store, tmp_path):
    schedule = tmp_path / "schedule.csv"
    rows = ["date,step,m_1,m_2,m_3,m_4,m_5,T_supply"] + [f"2020-08-01,{t},1,1,1,1,1,12" for t in range(120, 140)]
    schedule.write_text("\n".join(rows) + "\n")  # 20 of the window's 24 steps
    with pytest.raises(ConfigError, match=r"schedule.csv: no action for date 2020-08-01 at 4 of 24 steps"):
        run(cfg_of(*SHORT, f"mlflow.tracking_uri={store}", "controller=replay", f"controller.path={schedule}"))
    assert len(_runs(store)) == 0


def test_run_sizes_torch_threads_to_the_setting(store):
    import torch

    run(cfg_of(*SHORT, f"mlflow.tracking_uri={store}", "controller=constant", "baseline=false", "threads=1"))
    assert torch.get_num_threads() == 1
    cfg = cfg_of(*SHORT, f"mlflow.tracking_uri={store}", "controller=constant", "baseline=false", "threads=2")
    run(cfg)
    assert torch.get_num_threads() == 2
    assert len(_runs(store)) == 1  # threads change how a run computes, not what: the second is skipped


def test_a_jobs_threads_do_not_leak_into_the_next_job_of_the_process(monkeypatch):
    """A launcher's OMP_NUM_THREADS is the share; a job's own threads=N (also written to the variable, for
    its child processes) is not taken as the next job's share."""
    import importlib

    import lbcx.resources.threads

    saved = (lbcx.resources.threads._LAUNCHER_THREADS, lbcx.resources.threads._job_threads)
    monkeypatch.setenv("OMP_NUM_THREADS", "3")
    th = importlib.reload(lbcx.resources.threads)  # as a loky worker started with 3 threads imports it
    try:
        assert th.cores_given() == 3 and th.use_threads(1) == 1 and th.per_worker(1) == 1
        assert th.cores_given() == 3 and th.use_threads(None) == 3 and th.per_worker(2) == 1
    finally:
        th._LAUNCHER_THREADS, th._job_threads = saved  # this process's own start, for the tests after


def test_plain_runs_side_by_side_split_the_cores(tmp_path, monkeypatch):
    """Two run.py processes started as from two terminals (no launcher's OMP_NUM_THREADS): each holds a
    lock file while a job runs, and each sizes its pools to the CPUs over the jobs running; a job sized
    automatically takes its new share between epochs; one that has ended or been killed no longer
    counts, and its file goes."""
    import torch

    import lbcx.resources.threads as th

    monkeypatch.setattr(th, "_job_threads", th._job_threads)  # restored after, with the pools below
    monkeypatch.setattr(th, "_auto", th._auto)
    monkeypatch.setenv("OMP_NUM_THREADS", os.environ.get("OMP_NUM_THREADS", "1"))  # use_threads writes it
    monkeypatch.setattr(th, "JOBS_DIR", tmp_path / "jobs")
    monkeypatch.setattr(th, "_LAUNCHER_THREADS", "")
    monkeypatch.setattr(th.os, "sched_getaffinity", lambda pid: {0, 1})
    other = subprocess.Popen([sys.executable, "-c", "import sys, time; import lbcx.resources.threads as th; "
                              "th.JOBS_DIR = th.Path(sys.argv[1]); job = th.registered(); job.__enter__(); "
                              "print('held', flush=True); time.sleep(60)", str(tmp_path / "jobs")],
                             stdout=subprocess.PIPE, text=True)
    saved = torch.get_num_threads()
    try:
        assert other.stdout.readline().strip() == "held"
        assert th.running_jobs() == 1 and th.cores_given() == 2  # this process has not registered
        with th.registered():
            assert th.running_jobs() == 2 and th.cores_given() == 1
            assert th.use_threads(None) == 1 and torch.get_num_threads() == 1
            other.kill()
            other.wait()
            assert th.running_jobs() == 1 and [p.name for p in (tmp_path / "jobs").iterdir()] == [str(os.getpid())]
            assert th.rebalance() == 2 and torch.get_num_threads() == 2  # the other job ended: both cores
            th.use_threads(1)
            assert th.rebalance() == 1  # threads given: kept
        assert list((tmp_path / "jobs").iterdir()) == [] and th.running_jobs() == 1  # a finished job: gone
    finally:
        other.kill()
        th.use_threads(saved)


def test_user_errors_print_one_line_without_a_traceback(store, tmp_path):
    cmd = [sys.executable, str(ROOT / "run.py"), *SHORT, f"mlflow.tracking_uri={store}", "+controler=mpc",
           f"hydra.run.dir={tmp_path}/h"]
    out = subprocess.run(cmd, capture_output=True, text=True, cwd=tmp_path, timeout=300)
    text = (out.stdout + out.stderr).strip()
    assert out.returncode == 2, text
    assert "Traceback" not in text and len(text.splitlines()) == 1, text
    assert "controler: unknown key (did you mean 'controller'?)" in text


@pytest.mark.slow
def test_multirun_grid(store, tmp_path):
    """`run.py -m controller=opt,rbc program=tou,rtp,pc`: six runs, each RBC scored against its program's OPT."""
    # One job at a time: each program's OPT finishes before its RBC looks for the baseline.
    cmd = [sys.executable, str(ROOT / "run.py"), "-m", "controller=opt,rbc", "program=tou,rtp,pc", *SHORT,
           f"mlflow.tracking_uri={store}", f"hydra.sweep.dir={tmp_path}/sweep", "hydra.launcher.n_jobs=1"]
    out = subprocess.run(cmd, capture_output=True, text=True, cwd=tmp_path, timeout=900)
    assert out.returncode == 0, out.stderr[-3000:]
    for program in ("tou", "rtp", "pc"):
        runs = _runs(store, program)
        assert sorted(runs["tags.controller"]) == ["opt", "rbc"] and set(runs["status"]) == {"FINISHED"}
        opt = runs[runs["tags.controller"] == "opt"].iloc[0]
        rbc = runs[runs["tags.controller"] == "rbc"].iloc[0]
        rel = rbc["metrics.test/cost_mean"] / opt["metrics.test/cost_mean"] - 1
        assert rbc["metrics.test/rel_error_vs_opt"] == pytest.approx(rel) and rel > 0


@pytest.mark.slow
def test_parallel_multirun_loses_nothing(store, tmp_path):
    """Three jobs at a time write into one brand-new sqlite store: every run FINISHED, with its metrics."""
    cmd = [sys.executable, str(ROOT / "run.py"), "-m", "controller=rbc,constant", "program=tou,rtp,pc", *SHORT,
           f"mlflow.tracking_uri={store}", "baseline=false", f"hydra.sweep.dir={tmp_path}/sweep",
           "hydra.launcher.n_jobs=3"]
    out = subprocess.run(cmd, capture_output=True, text=True, cwd=tmp_path, timeout=900)
    assert out.returncode == 0, out.stderr[-3000:]
    mlflow.set_tracking_uri(store)
    runs = mlflow.search_runs(search_all_experiments=True)
    assert len(runs) == 6 and set(runs["status"]) == {"FINISHED"}
    assert runs["metrics.test/cost_mean"].notna().all()
    assert sorted(zip(runs["tags.controller"], runs["tags.program"], strict=True)) == sorted(
        (c, p) for c in ("rbc", "constant") for p in ("tou", "rtp", "pc"))


@pytest.mark.slow
def test_multirun_through_the_ray_launcher(store, tmp_path):
    """`hydra/launcher=ray`: the same jobs as tasks on a (here local, 2-CPU) Ray, into the same store."""
    cmd = [sys.executable, str(ROOT / "run.py"), "-m", "hydra/launcher=ray", "controller=opt,rbc", *SHORT,
           f"mlflow.tracking_uri={store}", "baseline=false", f"hydra.sweep.dir={tmp_path}/sweep",
           "+hydra.launcher.ray.init.num_cpus=2", "+hydra.launcher.ray.init.include_dashboard=false"]
    out = subprocess.run(cmd, capture_output=True, text=True, cwd=tmp_path, timeout=300)
    assert out.returncode == 0, out.stderr[-3000:]
    assert "Ray Launcher is launching 2 jobs" in out.stdout + out.stderr
    runs = _runs(store)
    assert sorted(runs["tags.controller"]) == ["opt", "rbc"] and set(runs["status"]) == {"FINISHED"}
    assert runs["metrics.test/cost_mean"].notna().all() and runs["metrics.test/time_per_day_s"].notna().all()
    assert len(list((tmp_path / "sweep").glob("[01]-*"))) == 2  # each job's Hydra output dir
    assert not (tmp_path / "runs").exists()  # the jobs ran where the launch did, into the given store


def test_rbc_grid_search_through_the_app(store):
    """`trainer=rbc_grid` tunes the RBC schedule on the training days and logs the choice."""
    grid = "trainer.grid={precool_start: ['08:00', '10:00'], precool_sp: [21.5], occupied_sp: [24.0], " \
           "p_flow: [0.5, 1.0], p_temp: [1.0]}"
    table = run(cfg_of(*SHORT, f"mlflow.tracking_uri={store}", "controller=rbc", "trainer=rbc_grid", grid,
                       "baseline=false"))
    r = _runs(store).iloc[0]
    assert r["params.trainer.name"] == "rbc_grid" and r["metrics.train/cost_mean"] > 0
    arts = {a.path for a in mlflow.MlflowClient().list_artifacts(r["run_id"])}
    assert {"rbc_schedule.yaml", "rbc_grid.csv"} <= arts
    chosen = mlflow.artifacts.load_dict(f"runs:/{r['run_id']}/rbc_schedule.yaml")["schedules"]["tou"]
    assert chosen["p_flow"] in (0.5, 1.0)
    assert any(sp in chosen["setpoints"] for sp in (["08:00", 21.5], ["10:00", 21.5]))
    assert table["cost_mean"].iloc[0] > 0


def test_experiment_grids_compose_and_filter():
    from lbcx.app import in_grid, with_controller_overrides

    paper = cfg_of("+experiment=paper", "controller=mpccl", "lookahead=24")
    assert not in_grid(paper) and in_grid(cfg_of("+experiment=paper", "controller=mpccl", "lookahead=12"))
    assert in_grid(cfg_of("+experiment=paper", "controller=opt", "lookahead=3"))
    assert not in_grid(cfg_of("+experiment=paper", "controller=opt", "lookahead=6"))  # OPT once per program
    assert in_grid(cfg_of("controller=opt", "lookahead=6"))  # no experiment: no filter
    cells = sum(len(v) for v in paper.grid.values())
    assert cells == 1 + 1 + 6 + 6 + 3 + 4 + 4  # per program, as in the paper's Table 2 / Figure 7
    extended = cfg_of("+experiment=extended", "controller=mpccl", "lookahead=48")
    assert in_grid(extended) and list(extended.grid.mpccl) == [3, 6, 12, 24, 48]
    assert extended.grid.mpc == paper.grid.mpc and extended.seeds == paper.seeds  # the paper's cells kept
    smoke = with_controller_overrides(cfg_of("+experiment=smoke", "controller=rlc", "lookahead=3"))
    assert smoke.trainer.iterations == 1 and smoke.controller.hidden == [16] and smoke.days.n_steps == 24
    build(smoke)  # the merged config still validates (trainer keys included)
