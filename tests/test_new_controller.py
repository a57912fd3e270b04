"""Adding a controller takes one Python file and one YAML: shown with a tiny one outside the package."""

from __future__ import annotations

import os
import sqlite3
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

CONTROLLER = '''
from dataclasses import dataclass

import numpy as np

from lbcx.building.physics import Building
from lbcx.inputs.scenario import Observation, Scenario


@dataclass
class HalfFlow:
    """Every zone at half its flow range, supply air at its coldest."""

    building: Building
    share: float = 0.5
    name: str = "halfflow"

    def reset(self, scenario: Scenario) -> None:
        pass

    def act(self, obs: Observation) -> np.ndarray:
        b = self.building
        u = np.r_[b.lb[:-1] + self.share * (b.ub[:-1] - b.lb[:-1]), b.lb[-1]]
        return np.tile(u, (obs.T.shape[0], 1))
'''

YAML = """defaults:
  - /trainer@_global_.trainer: none
_target_: halfflow.HalfFlow
name: halfflow
share: 0.5
"""


def test_a_controller_from_one_file_and_one_yaml_runs_through_run_py(tmp_path):
    (tmp_path / "halfflow.py").write_text(CONTROLLER)
    (tmp_path / "conf" / "controller").mkdir(parents=True)
    (tmp_path / "conf" / "controller" / "halfflow.yaml").write_text(YAML)
    env = {**os.environ, "PYTHONPATH": f"{tmp_path}{os.pathsep}{os.environ.get('PYTHONPATH', '')}",
           "MPLBACKEND": "Agg"}
    cmd = [sys.executable, str(ROOT / "run.py"), "controller=halfflow", "controller.share=0.25",
           f"hydra.searchpath=[file://{tmp_path}/conf]", "days.test.limit=1", "days.start_step=120",
           "days.n_steps=12", "progress=false", f"mlflow.tracking_uri=sqlite:///{tmp_path}/mlflow.db",
           f"hydra.run.dir={tmp_path}/hydra"]
    out = subprocess.run(cmd, capture_output=True, text=True, cwd=tmp_path, env=env, timeout=300)
    assert out.returncode == 0, out.stderr[-3000:]
    con = sqlite3.connect(tmp_path / "mlflow.db")
    rows = dict(con.execute("select r.name, m.value from runs r join latest_metrics m on m.run_uuid = r.run_uuid "
                            "and m.key = 'test/rel_error_vs_opt' where r.status = 'FINISHED'").fetchall())
    assert set(rows) == {"opt-tou", "halfflow-tou-K12"}  # scored against OPT like any controller
    assert rows["halfflow-tou-K12"] > 0 == rows["opt-tou"]
    share = con.execute("select value from params where key = 'controller.share'").fetchone()[0]
    assert share == "0.25"
