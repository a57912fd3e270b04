"""The embedded store under parallel writers: runs started together into a new store all finish."""

from __future__ import annotations

import os
import sqlite3
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
TINY = ["days.test.limit=1", "days.start_step=120", "days.n_steps=12", "progress=false"]


@pytest.mark.slow
def test_plain_runs_and_a_multirun_started_together_into_a_new_store_all_finish(store, tmp_path):
    """Three plain runs and a two-job multirun open one brand-new sqlite store at once (they used to
    race on MLflow's schema migrations); all need the same missing OPT baseline, computed once, and
    the two identical RBC jobs (RBC takes no seed) make one run."""
    env = {**os.environ, "MPLBACKEND": "Agg"}
    jobs = [[*TINY, "controller=rbc", f"controller.band_width={w}", f"seed={i}", f"hydra.run.dir={tmp_path}/run{i}"]
            for i, w in enumerate((0.4, 0.5, 0.6))]
    jobs.append(["-m", *TINY, "controller=rbc,constant", "seed=9", f"hydra.sweep.dir={tmp_path}/sweep"])
    procs = [subprocess.Popen([sys.executable, "run.py", *args, f"mlflow.tracking_uri={store}"], cwd=ROOT, env=env,
                              stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True) for args in jobs]
    outs = [p.communicate(timeout=600)[0] for p in procs]
    for p, out in zip(procs, outs, strict=True):
        assert p.returncode == 0, out[-3000:]
    con = sqlite3.connect(tmp_path / "mlflow.db")
    rows = con.execute("select r.name, r.status, m.value from runs r join latest_metrics m "
                       "on m.run_uuid = r.run_uuid and m.key = 'test/cost_mean'").fetchall()
    names = sorted(name for name, _, _ in rows)
    assert names == ["constant-tou", "opt-tou", *["rbc-tou"] * 3], rows  # none looks ahead or takes a seed
    assert {status for _, status, _ in rows} == {"FINISHED"}
    mode = con.execute("pragma journal_mode").fetchone()[0]
    assert mode == "wal"
