"""Adding a controller takes one Python file and one YAML: shown with a tiny one outside the package, run alone,
then in a grid beside OPT and RBC and reported from the store like any built-in controller."""

from __future__ import annotations

import os
import sqlite3
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

ROOT = Path(__file__).resolve().parents[1]

CONTROLLER = '''
from dataclasses import dataclass

import numpy as np

from lbcx.building.physics import Building
from lbcx.controllers.base import ControllerBase
from lbcx.inputs.scenario import Observation, Scenario


@dataclass
class HalfFlow(ControllerBase):
    """Every zone at half its flow range, supply air at its coldest."""

    # Its facts where they differ from ControllerBase's: it ignores the lookahead, comes first in the
    # figures' legends, in olive.
    uses_lookahead = False
    order = -1
    colour = "tab:olive"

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

#: Short test days: the runs take seconds.
SHORT = ("days.start_step=120", "days.n_steps=12", "progress=false")


def _run_py(folder: Path, *overrides: str) -> subprocess.CompletedProcess:
    """``run.py`` with the controller's file and YAML written into ``folder`` (on PYTHONPATH and
    ``hydra.searchpath``), into the store ``folder/mlflow.db``."""
    (folder / "halfflow.py").write_text(CONTROLLER)
    (folder / "conf" / "controller").mkdir(parents=True, exist_ok=True)
    (folder / "conf" / "controller" / "halfflow.yaml").write_text(YAML)
    env = {**os.environ, "PYTHONPATH": f"{folder}{os.pathsep}{os.environ.get('PYTHONPATH', '')}",
           "MPLBACKEND": "Agg"}
    cmd = [sys.executable, str(ROOT / "run.py"), *overrides, f"hydra.searchpath=[file://{folder}/conf]", *SHORT,
           f"mlflow.tracking_uri=sqlite:///{folder}/mlflow.db", f"hydra.run.dir={folder}/hydra",
           f"hydra.sweep.dir={folder}/sweep"]
    return subprocess.run(cmd, capture_output=True, text=True, cwd=folder, env=env, timeout=300)


def _finished(folder: Path) -> dict[str, float]:
    """Each FINISHED run's name and relative error vs OPT, read from the store."""
    con = sqlite3.connect(folder / "mlflow.db")
    return dict(con.execute("select r.name, m.value from runs r join latest_metrics m on m.run_uuid = r.run_uuid "
                            "and m.key = 'test/rel_error_vs_opt' where r.status = 'FINISHED'").fetchall())


def test_a_controller_from_one_file_and_one_yaml_runs_through_run_py(tmp_path):
    out = _run_py(tmp_path, "controller=halfflow", "controller.share=0.25", "days.test.limit=1")
    assert out.returncode == 0, out.stderr[-3000:]
    rows = _finished(tmp_path)
    assert set(rows) == {"opt-tou", "halfflow-tou"}  # scored against OPT like any controller; no K: it uses none
    assert rows["halfflow-tou"] > 0 == rows["opt-tou"]
    con = sqlite3.connect(tmp_path / "mlflow.db")
    share = con.execute("select value from params where key = 'controller.share'").fetchone()[0]
    assert share == "0.25"


def test_a_new_controller_in_a_grid_and_its_report(tmp_path, monkeypatch):
    """``run.py -m controller=opt,rbc,halfflow``, then the report's tables and Figure 7 from that store: the
    controller's row and legend entry with its error, no K (its class ignores it), first in the legend and in
    olive (its class's ``order`` and ``colour``), as the built-in ones get theirs from their classes."""
    import lbcx.reports.figures as figures_module
    from lbcx.reports.figures import figures
    from lbcx.reports.paper_tables import tables
    from lbcx.reports.runs import load_runs

    out = _run_py(tmp_path, "-m", "controller=opt,rbc,halfflow", "days.test.limit=2", "hydra.launcher.n_jobs=1")
    assert out.returncode == 0, out.stderr[-3000:]
    rows = _finished(tmp_path)
    assert set(rows) == {"opt-tou", "rbc-tou", "halfflow-tou"}
    monkeypatch.syspath_prepend(str(tmp_path))  # the reports import the class the runs logged as controller._target_
    runs = load_runs(f"sqlite:///{tmp_path}/mlflow.db")
    rel = tables(runs, tmp_path / "reports")["rel_error"].set_index("controller")
    assert pd.isna(rel.loc["halfflow", "lookahead"]) and rel.loc["halfflow", "rel_error_vs_opt"] == pytest.approx(
        rows["halfflow-tou"])
    md = (tmp_path / "reports" / "best_of_kind.md").read_text()
    assert any(line.split("|")[2].strip() == "halfflow" and line.split("|")[3].strip() == "-"
               for line in md.splitlines()[2:]), md
    saved, save = {}, figures_module.save
    monkeypatch.setattr(figures_module, "save", lambda fig, path: (saved.setdefault(path.name, fig), save(fig, path)))
    assert "fig7_rel_error_vs_lookahead.png" in figures(runs, tmp_path / "reports")
    tou = next(ax for ax in saved["fig7_rel_error_vs_lookahead.png"].axes if ax.get_title() == "TOU")
    labels = [t.get_text() for t in tou.get_legend().get_texts()]
    assert labels == ["halfflow", "opt", "rbc"]  # order -1, before OPT's 0 and RBC's 1
    lines = {ln.get_label(): ln for ln in tou.get_lines()}
    assert lines["halfflow"].get_color() == "tab:olive" and lines["opt"].get_color() == "C0"
    level = set(lines["halfflow"].get_ydata())  # a level: no K
    assert len(level) == 1 and level.pop() == pytest.approx(rows["halfflow-tou"])
