"""The ``parallel`` section: a DPC run alone beside two such runs as a grid and side by side."""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[2]


def _run_py(args: list[str], store: str, side_by_side: int = 1, stagger_s: float = 0.0) -> float:
    """Wall seconds of one ``run.py`` command into ``store``; with ``side_by_side`` copies started
    ``stagger_s`` apart, as from separate terminals (each its own run dir and the next seed), the
    longest of their own wall times."""
    flags = [a for a in args if a.startswith("-")]  # Hydra's flags before the overrides
    overrides = [a for a in args if not a.startswith("-")]
    procs: dict[subprocess.Popen, float] = {}
    for i in range(side_by_side):
        if i:
            time.sleep(stagger_s)
        own = [f"{a}-{i}" if a.startswith("hydra.run.dir=") else f"seed={int(a[5:]) + i}" if a.startswith("seed=")
               else a for a in overrides] if i else overrides
        cmd = [sys.executable, "run.py", *flags, *own, f"mlflow.tracking_uri={store}"]
        proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.DEVNULL, env={**os.environ, "MPLBACKEND": "Agg"})
        procs[proc] = time.perf_counter()
    walls: dict[subprocess.Popen, float] = {}
    while len(walls) < len(procs):
        for p, started in procs.items():
            if p not in walls and p.poll() is not None:
                if p.returncode:
                    raise subprocess.CalledProcessError(p.returncode, p.args)
                walls[p] = time.perf_counter() - started
        time.sleep(0.05)
    return max(walls.values())


def bench_parallel(epochs: int = 6, repeats: int = 1) -> list[dict[str, Any]]:
    """One DPC run alone against two such runs as a grid (two parallel jobs), interleaved."""
    import mlflow

    dpc = ["controller=dpc", "program=tou", "lookahead=3", f"trainer.epochs={epochs}", "progress=false",
           "force=true", "trainer.val_every=1000"]
    #: name: (overrides, runs started side by side, seconds between their starts)
    variants = {"one run alone": (["seed=0"], 1, 0.0),
                "two-job grid": (["-m", "seed=1,2"], 1, 0.0),
                "two plain runs side by side": (["seed=3"], 2, 0.0),
                "two plain runs, the second 10 s later": (["seed=5"], 2, 10.0),
                "two-job grid, threads = cores": (["-m", "seed=1,2", f"threads={os.cpu_count()}"], 1, 0.0)}
    rows: list[dict[str, Any]] = []
    with tempfile.TemporaryDirectory() as tmp:
        store = f"sqlite:///{tmp}/mlflow.db"
        _run_py(["controller=opt", "program=tou", "progress=false"], store)  # the baseline, outside the timings
        mlflow.set_tracking_uri(store)
        for rep in range(repeats):
            for name, (extra, side_by_side, stagger_s) in variants.items():
                since = int(time.time() * 1000)
                wall = _run_py([*dpc, *extra, f"hydra.sweep.dir={tmp}/sweep{rep}-{len(rows)}",
                                f"hydra.run.dir={tmp}/run{rep}-{len(rows)}"], store, side_by_side, stagger_s)
                runs = mlflow.search_runs(experiment_names=["lbcx-tou"],
                                          filter_string=f"tags.controller = 'dpc' and attributes.start_time >= {since}")
                per_epoch = sorted(float(t) / epochs for t in runs["metrics.train/time_s"])
                rows.append({"bench": "parallel DPC tou K=3", "variant": name, "repeat": rep, "wall_s": round(wall, 1),
                             "train_s_per_epoch": ", ".join(f"{t:.2f}" for t in per_epoch)})
    alone = {r["repeat"]: r["wall_s"] for r in rows if r["variant"] == "one run alone"}
    for r in rows:
        r["wall_over_alone"] = round(r["wall_s"] / alone[r["repeat"]], 2)
        r["target_wall_over_alone"] = float("nan") if "threads = cores" in r["variant"] else 1.25
    return rows
