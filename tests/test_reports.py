"""The smoke grid end to end, then the report built from the store alone (slow: 27 runs)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import mlflow
import pandas as pd
import pytest

from lbcx.reports import load_runs, missing_runs, report

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.slow
def test_smoke_grid_then_report(tmp_path):
    store = f"sqlite:///{tmp_path}/mlflow.db"
    cmd = [sys.executable, str(ROOT / "run.py"), "-m", "+experiment=smoke", "progress=false",
           f"mlflow.tracking_uri={store}", f"hydra.sweep.dir={tmp_path}/sweep", "hydra.launcher.n_jobs=2"]
    out = subprocess.run(cmd, capture_output=True, text=True, cwd=tmp_path, timeout=1200)
    assert out.returncode == 0, out.stderr[-3000:]
    mlflow.set_tracking_uri(store)
    runs = mlflow.search_runs(search_all_experiments=True)
    assert set(runs["status"]) == {"FINISHED"}
    cells = {(r["tags.program"], r["tags.controller"], int(r["tags.lookahead"])) for _, r in runs.iterrows()}
    expected = {(p, c, k) for p in ("tou", "rtp", "pc") for c, ks in
                {"opt": [3], "rbc": [3], "mpc": [3, 6], "mpcc": [3, 6], "mpccl": [3], "dpc": [3], "rlc": [3]}.items()
                for k in ks}
    assert cells == expected and len(runs) == len(expected)  # parallel jobs lost nothing, off-grid cells skipped
    # Re-launching the grid skips every finished run.
    again = subprocess.run(cmd, capture_output=True, text=True, cwd=tmp_path, timeout=1200)
    assert again.returncode == 0, again.stderr[-3000:]
    assert len(mlflow.search_runs(search_all_experiments=True)) == len(expected)
    # The report: every table and figure, non-empty, numbers equal to the runs' metrics.
    index = report(store, tmp_path / "reports")
    files = {p.name for p in (tmp_path / "reports").iterdir()}
    for name in ("table2_time.md", "rel_error.csv", "best_of_kind.csv", "fig7_rel_error_vs_lookahead.png",
                 "fig8_best_of_kind.png", "fig13_cost_vs_online_time.png", "fig5_6_learning_curves.png",
                 "fig12_pc_daily_cost.png", "fig9_11_hottest_tou_opt.png"):
        assert name in files and (tmp_path / "reports" / name).stat().st_size > 0, name
    rel = pd.read_csv(tmp_path / "reports" / "rel_error.csv")
    by_id = runs.set_index("run_id")
    for _, r in rel.iterrows():
        assert r["cost_mean"] == pytest.approx(by_id.loc[r["run_id"], "metrics.test/cost_mean"])
        assert r["rel_error_vs_opt"] == pytest.approx(by_id.loc[r["run_id"], "metrics.test/rel_error_vs_opt"])
    text = index.read_text()
    assert "Missing runs of the paper grid" in text and "tou/mpc/K=48" in text  # named, not dropped
    assert "tou/mpc/K=3" not in missing_runs(load_runs(store))


def _fake_run(program: str, controller: str, lookahead: int, key: str, cost: float) -> str:
    mlflow.set_experiment(f"lbcx-{program}")
    with mlflow.start_run() as r:
        mlflow.set_tags({"controller": controller, "program": program, "lookahead": lookahead, "baseline_key": key})
        mlflow.log_metrics({"test/cost_mean": cost, "test/rel_error_vs_opt": 0.0})
    return r.info.run_id


def test_report_keeps_one_setting_per_program_and_names_the_rest(tmp_path):
    store = f"sqlite:///{tmp_path}/mlflow.db"
    mlflow.set_tracking_uri(store)
    grid = [_fake_run("tou", c, k, "greensboro", 800.0 + k) for c, k in (("opt", 12), ("rbc", 12), ("mpc", 3))]
    # A side run on another site, newer, with the OPT baseline run() computes for it first: not the grid's.
    miami = [_fake_run("tou", "opt", 12, "miami", 1400.0), _fake_run("tou", "rbc", 12, "miami", 1500.0)]
    runs = load_runs(store)
    assert set(runs["run_id"]) == set(grid)
    assert runs.attrs["left_out"] == [f"tou: 2 finished run(s) of another building, data or days than the 3 "
                                      f"cells of baseline_key greensboro: {miami[1]}, {miami[0]}"]
    assert miami[0] in report(store, tmp_path / "reports").read_text()
    # Equal cells: the newest setting wins.
    m3 = _fake_run("tou", "mpc", 3, "miami", 1600.0)
    assert set(load_runs(store)["run_id"]) == {*miami, m3}
    with pytest.raises(FileNotFoundError, match=r"--store sqlite:///\S+/typo.db: no such file"):
        load_runs(f"sqlite:///{tmp_path}/typo.db")
