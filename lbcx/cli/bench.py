"""Benchmarks, printed beside the paper's numbers (Table 2).

    python -m lbcx.cli.bench [opt] [sim] [mpc] [--days N] [--programs tou rtp pc] [--lookaheads 3 6 12 24 36 48]

Every time is measured on this machine, one process, unless a column says
workers.  The ``machine`` rows time a fixed workload (:func:`reference_s`)
before and after the sections: a shared machine's speed drifts by tens of
percent from hour to hour, so compare two tables through their references.
Targets (issue tracker, 2-core machine, single worker): OPT <= 0.5 s per day;
MPC K=48 <= 2 s and K=12 <= 0.6 s per day; MPC-C K=48 <= 1.5 s.

* ``opt``: OPT per day with one IPOPT start (the default) and with the best of
  three, each also with the days spread over two workers (wall time per day);
  IPOPT iterations and the mean cost of each variant.
* ``sim``: simulator throughput in day-steps per second (31 days x 288 steps).
* ``mpc``: MPC (FATROP; ``--mpc mpc-ipopt`` adds it on IPOPT) and MPC-C per-day
  test time for each lookahead and program, per-solve median and 95th
  percentile, the solver's own reported time over the solve's wall time
  (MPC-C: Clarabel's update and solve), iterations per solve, failures,
  one-off build time (MPC: including compiling its functions to C when
  ``data/compiled/`` does not hold them yet), and the relative error vs OPT on the same days (the
  paper's Figure 7).  ``--repeats N`` runs each cell N times: the median per-day time and its range.
* ``dpc``: DPC trained on TOU with K=3 on the training days, its checkpoint chosen on
  the validation days: seconds per gradient step (8 days x 288 steps, one thread; target a
  third of 0.8 s), training wall time, the learning curve (cost vs episodes and
  seconds), test relative error vs OPT on August (target: within 2%), seconds until the
  validation cost came within 2% of OPT's on the validation days, online time per day;
  ``--seeds N`` trains N seeds and adds their mean and 95% interval.
* ``mpccl``: MPC-CL layer time per call (forward, backward) at each ``--mpccl-lookaheads`` K
  (default 3, 6, 12), the projected epoch time, a training run (``--mpccl-epochs``, default the trainer's) with its
  learning curve, the training's peak resident memory, its test error (of the checkpoint
  chosen on the validation days, and of the last epoch's, which nothing chose) beside OPT's,
  MPC-C's and MPC's at the same K and at K=48 (targets, K=12: training <= 1,200 s, within
  1% of MPC K=48, >= 15% below MPC K=12; K=48: peak memory <= 8 GB); ``--seeds N`` as for
  ``dpc``.
* ``parallel``: a DPC run alone (TOU K=3, ``--parallel-epochs`` epochs) beside a two-job grid of
  the same runs (``run.py -m seed=...``, the default launcher), two plain runs started side by side
  as from two terminals (together, and the second 10 s later), and the grid with each job forced to
  as many threads as the machine has cores: wall time of each command (of the longer run, side by
  side), training seconds per epoch of each run, and the wall time over the run's alone (target:
  <= 1.25), interleaved ``--repeats`` times.
* ``rlc``: env steps per second of one environment alone, of the trainer's batch of days alone, of
  RLlib's sampling and of PPO end to end (target: >= 5,000), interleaved; then PPO on TOU K=3 with
  the trainer's defaults (budget, plateau stop), tested once on August with the policy best on the
  validation days, which is what ``run.py`` tests (target: within 10% of OPT in <= 900 s), with
  the seconds until the validation cost came within 10% of OPT's; ``--seeds N`` trains N seeds one
  after the other and adds the mean and 95% interval.
  ``--first-seed S`` starts the seeds of all three learner sections at S.
* ``identify``: the ROM identified from 7 and 24 July days of RBC operation on each of five
  buildings per mismatch level (mid, high), read by sensors with 0.2 K noise, by the open-loop
  simulation error and by one-step least squares: the 24-hour open-loop RMSE per zone on the
  validation week against the true temperatures (target <= 0.1 K), the nominal model's, and the
  seconds per fit.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from lbcx.config import compose_config
from lbcx.controllers.constant import Constant
from lbcx.controllers.mpc import MPC
from lbcx.controllers.mpcc import MPCC
from lbcx.controllers.opt import OPT
from lbcx.experiment.assembly import build
from lbcx.learning.trainers import MPCCLTrainer
from lbcx.learning.training import score
from lbcx.loop.simulate import simulate
from lbcx.reports.paper import TRAIN_S, paper_test_s
from lbcx.reports.stats import fmt, seed_interval
from lbcx.resources import memory
from lbcx.solvers.nlp import build_day_problem

SECTIONS = ("opt", "sim", "mpc", "dpc", "parallel", "mpccl", "rlc", "identify")
ROOT = Path(__file__).resolve().parents[2]


def _experiment(program: str, days: int):
    return build(compose_config([f"program={program}", f"days.test.limit={days}", "progress=false"]))


def _learner(controller: str, program: str, K: int, seed: int, *overrides: str):
    """A learner's experiment on the full training, validation and test days (``overrides`` last)."""
    return build(compose_config([f"program={program}", f"lookahead={K}", "progress=false",
                                 f"controller={controller}", f"seed={seed}", *overrides]))


def bench_opt(programs: list[str], days: int) -> list[dict[str, Any]]:
    rows = []
    for prog in programs:
        exp = _experiment(prog, days)
        sc = exp.scenario("test")
        build_day_problem.cache_clear()
        tic = time.perf_counter()
        OPT(exp.building, progress=False).problem(sc)
        build_s = time.perf_counter() - tic
        for label, starts, workers in (("3 starts", ("min_power", "cool", "mid"), 1),
                                       ("1 start", ("min_power",), 1),
                                       ("3 starts, 2 workers", ("min_power", "cool", "mid"), 2),
                                       ("1 start, 2 workers", ("min_power",), 2)):
            opt = OPT(exp.building, starts=starts, progress=False)
            r = simulate(opt, sc, exp.building, workers=workers)
            st = pd.DataFrame(opt.stats)
            its = np.concatenate(st["iterations_all"]) if "iterations_all" in st else st["iterations"]
            rows.append({"bench": f"OPT {prog}", "variant": label,
                         "s_per_day": round(r.controller_time_s / sc.n_days, 3),
                         "wall_s_per_day": round(r.wall_s / sc.n_days, 3),
                         "paper_s_per_day": paper_test_s("opt", None, prog), "target_s": 0.5,
                         "iterations_median": float(np.median(its)), "build_s": round(build_s, 2),
                         "converged": f"{int(st['success'].sum())}/{len(st)}",
                         "cost_mean": round(float(r.daily_cost.mean()), 3)})
    return rows


def bench_sim() -> list[dict[str, Any]]:
    exp = build(compose_config(["progress=false"]))
    sc = exp.scenario("test")
    tic = time.perf_counter()
    simulate(Constant(exp.building), sc, exp.building)
    wall = time.perf_counter() - tic
    return [{"bench": "simulator", "variant": f"{sc.n_days} days vectorised",
             "s_per_day": round(wall / sc.n_days, 4), "day_steps_per_s": round(sc.n_days * sc.n_steps / wall)}]


MPC_TARGETS = {("mpc", 48): 2.0, ("mpc", 12): 0.6, ("mpcc", 48): 1.5}
#: The receding-horizon controllers the mpc section times, by name: (the paper's name, a factory).
#: ``mpc-ipopt`` is MPC with its IPOPT solver instead of FATROP, for comparison.
RECEDING: dict[str, tuple[str, Any]] = {"mpc": ("mpc", MPC), "mpc-ipopt": ("mpc", partial(MPC, solver="ipopt")),
                                        "mpcc": ("mpcc", MPCC)}


def bench_mpc(programs: list[str], days: int, lookaheads: list[int],
              names: tuple[str, ...] = ("mpc", "mpcc"), repeats: int = 1) -> list[dict[str, Any]]:
    """One row per controller, program and K; with ``repeats`` > 1 each is run that many times (a new
    controller each time, its problems already built) and ``s_per_day`` is the median, beside the
    fastest and slowest run: on a shared machine identical runs differ by tens of percent within
    minutes, even while the reference workload does not move."""
    rows = []
    for prog in programs:
        exp = _experiment(prog, days)
        sc = exp.scenario("test")
        has_limit, weights = sc.limit is not None, sc.weights
        opt_cost = simulate(OPT(exp.building, progress=False), sc, exp.building).daily_cost.mean()
        for name in names:
            for K in lookaheads:
                paper_name, factory = RECEDING[name]
                per_day, stats, failures, build_s = [], [], 0, float("nan")
                for rep in range(repeats):
                    ctrl = factory(exp.building)
                    tic = time.perf_counter()  # one-off graph build / DPP compile, outside the per-day time
                    ctrl.prepare(K, has_limit, weights)
                    if rep == 0:
                        build_s = time.perf_counter() - tic
                    r = simulate(ctrl, sc, exp.building, lookahead=K)
                    per_day.append(r.controller_time_s / sc.n_days)
                    stats += ctrl.stats
                    failures += ctrl.failures
                st = pd.DataFrame(stats)
                rows.append({
                    "bench": f"{name.upper()} {prog}", "variant": f"K={K}",
                    "s_per_day": round(float(np.median(per_day)), 3),
                    **({"s_per_day_min": round(min(per_day), 3), "s_per_day_max": round(max(per_day), 3)}
                       if repeats > 1 else {}),
                    "paper_s_per_day": paper_test_s(paper_name, K, prog),
                    "target_s": MPC_TARGETS.get((name, K), float("nan")),
                    "solve_ms_median": round(1e3 * st["solve_s"].median(), 2),
                    "solve_ms_p95": round(1e3 * st["solve_s"].quantile(0.95), 2),
                    "solver_share": round(float(st["solver_s"].sum() / st["solve_s"].sum()), 2),
                    "iterations_median": float(st["iterations"].median()),
                    "failures": failures, "build_s": round(build_s, 2),
                    # Of the last run: the plans, so the costs, are the same in every run.
                    "rel_error_vs_opt": round(float((r.daily_cost.mean() - opt_cost) / opt_cost), 4),
                })
                print(pd.DataFrame(rows[-1:]).to_string(index=False, header=len(rows) == 1), flush=True)
    return rows


#: The DPC benchmark's training settings and epochs (their choice: docs/decisions.md).
DPC_BENCH = ("trainer.lr=2e-3", "trainer.batch_days=8")
DPC_BENCH_EPOCHS = 110


def bench_dpc(program: str = "tou", K: int = 3, epochs: int = DPC_BENCH_EPOCHS, overrides: tuple[str, ...] = DPC_BENCH,
              seeds: Sequence[int] = (0,)) -> list[dict[str, Any]]:
    """Train DPC on the training days, choose its checkpoint on the validation days, test on August:
    curve, wall time, relative error vs OPT; one row per seed, then their mean and 95% interval."""
    from lbcx.controllers.dpc import DPC

    def experiment(seed: int) -> Any:
        return _learner("dpc", program, K, seed, f"trainer.epochs={epochs}", *overrides)

    exp = experiment(0)
    train, val, test = (exp.scenario(s) for s in ("train", "val", "test"))
    opt_cost, opt_val = (simulate(OPT(exp.building, progress=False), sc, exp.building, workers=2).daily_cost.mean()
                         for sc in (test, val))
    rows = []
    for seed in seeds:
        dpc = experiment(seed).controller()
        assert isinstance(dpc, DPC)
        step_s = dpc_step_s(dpc, train)
        tic = time.perf_counter()
        dpc.fit(train, None, val=val)
        train_s = time.perf_counter() - tic
        r = simulate(dpc, test, exp.building, K)
        curve = pd.DataFrame(dpc.history)
        print(f"DPC learning curve, seed {seed} (episodes = training days seen):")
        print(curve[[c for c in ("epoch", "episodes", "wall_s", "train/cost_mean", "val/cost_mean") if c in curve]]
              .iloc[:: max(1, len(curve) // 12)].to_string(index=False), flush=True)
        hit = curve[(curve.get("val/cost_mean", pd.Series(dtype=float)) - opt_val) / opt_val <= 0.02]
        rows.append({"bench": f"DPC {program}", "variant": f"K={K}, {epochs} epochs, seed {seed}",
                     "train_s": round(train_s, 1), "paper_train_s": 3890.5, "target_train_s": 60.0,
                     "s_per_grad_step_8_days_1_thread": round(step_s, 3),
                     "s_per_day": round(r.controller_time_s / test.n_days, 4),
                     "paper_s_per_day": paper_test_s("dpc", None, program),
                     "rel_error_vs_opt": round(float(r.daily_cost.mean() / opt_cost - 1), 4), "target_rel_error": 0.02,
                     # the first validation within 2% of OPT on the validation days
                     "s_to_within_2pct_val": round(float(hit["wall_s"].iloc[0]), 1) if len(hit) else float("nan")})
        print(pd.DataFrame(rows[-1:]).to_string(index=False), flush=True)
    return rows + over_seeds(rows, ("rel_error_vs_opt", "train_s"))


def dpc_step_s(dpc: Any, train: Any, days: int = 8, repeats: int = 3) -> float:
    """Median seconds of one DPC gradient step (rollout of ``days`` training days, backward, Adam) on one
    thread, the policy restored afterwards: the per-step cost the training loop pays."""
    import torch

    from lbcx.controllers.dpc import to_batch

    batch = to_batch(train, dpc.building, dpc.features, dpc.dtype, dpc.device).days(np.arange(days))
    saved = ({k: v.clone() for k, v in dpc.policy.state_dict().items()}, dpc.optimizer.state_dict())
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    times = []
    try:
        for _ in range(repeats + 1):  # the first warms up
            tic = time.perf_counter()
            dpc.optimizer.zero_grad()
            dpc.train_rollout(batch).mean().backward()
            dpc.optimizer.step()
            times.append(time.perf_counter() - tic)
    finally:
        torch.set_num_threads(threads)
        dpc.policy.load_state_dict(saved[0])
        dpc.optimizer.load_state_dict(saved[1])
    return float(np.median(times[1:]))


def over_seeds(rows: list[dict[str, Any]], keys: tuple[str, ...]) -> list[dict[str, Any]]:
    """One row: each of ``keys`` as the mean and 95% interval over the seeds' rows (none for one seed)."""
    if len(rows) < 2:
        return []
    summary: dict[str, Any] = {"bench": rows[0]["bench"], "variant": f"over {len(rows)} seeds: mean [95% interval]"}
    for key in keys:
        summary[key] = fmt(*seed_interval([r[key] for r in rows])[:3], 4)
    return [summary]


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


#: MPC-CL targets (TOU, K=12): training time, and the test cost against MPC's at K=48 and K=12.
MPCCL_TARGETS = {"train_s": 360.0, "vs_mpc48": 0.01, "below_mpc12": 0.15}
#: MPC-CL's training-time target at the lookaheads beyond the paper's.
MPCCL_LONG_TRAIN_S = 1800.0


def mpccl_targets(K: int) -> dict[str, float]:
    """The targets of a K's row: K=12's (:data:`MPCCL_TARGETS`), the training time at K = 24 and 48,
    NaN where a K has none."""
    nan = float("nan")
    targets = {k: v if K == 12 else nan for k, v in MPCCL_TARGETS.items()}
    if K in (24, 48):
        targets["train_s"] = MPCCL_LONG_TRAIN_S
    return {f"target_{k}": v for k, v in targets.items()}


def bench_mpccl(lookaheads: list[int], epochs: int = MPCCLTrainer.epochs, batch_days: int = 8,
                seeds: Sequence[int] = (0,), overrides: tuple[str, ...] = ()) -> list[dict[str, Any]]:
    """MPC-CL on TOU: where a training step's time goes, then a training run per K.

    Per layer call (all training days in one batch): forward solve and backward (diffcp's
    lpgd: two tilted re-solves); the torch plant's share is small (see the
    ``dpc`` section).  Then ``epochs`` epochs over the training days in batches of
    ``batch_days`` with the trainer's defaults, the learning curve (episodes,
    seconds, validation cost on the validation days), and the test cost against
    OPT, MPC-C and MPC at the same K and at K=48; a training run per seed of ``seeds`` and K,
    then their mean and 95% interval.  ``overrides``: config overrides after the bench's own (e.g.
    ``trainer.replan_every=3``), to time a trainer variant exactly as the default is timed.
    """

    rows: list[dict[str, Any]] = []
    for K in lookaheads:
        k_rows = []
        for seed in seeds:
            k_rows.append(_mpccl_run(K, epochs, batch_days, seed, overrides))
            print(pd.DataFrame(k_rows[-1:]).to_string(index=False), flush=True)
        rows += k_rows + over_seeds(k_rows, ("vs_mpc48", "below_mpc_same_K", "train_s"))
    return rows


def _mpccl_run(K: int, epochs: int, batch_days: int, seed: int, overrides: tuple[str, ...] = ()) -> dict[str, Any]:
    """One MPC-CL training run at ``K`` and its test against OPT, MPC and MPC-C (the baselines once per K)."""
    from lbcx.controllers.mpccl import horizons

    exp = _learner("mpccl", "tou", K, seed, f"trainer.epochs={epochs}", f"trainer.batch_days={batch_days}", *overrides)
    train, val, test = (exp.scenario(s) for s in ("train", "val", "test"))
    ctrl = exp.controller()
    h = horizons(train, exp.building, K, ctrl.windows)
    probe = h.days(np.arange(train.n_days))
    probe = type(probe)(**{**probe.__dict__, "w": probe.w[:, 144:147]})  # three steps of every day
    tic = time.perf_counter()
    cost = ctrl.rollout(probe)
    fwd = (time.perf_counter() - tic) / 3
    tic = time.perf_counter()
    cost.mean().backward()
    bwd = (time.perf_counter() - tic) / 3
    ctrl.optimizer.zero_grad()
    memory.reset_peak()
    keeper = LastCheckpoint()
    tic = time.perf_counter()
    ctrl.fit(train, keeper, val=val)
    train_s = time.perf_counter() - tic
    peak = memory.peak_rss_gb()
    curve = pd.DataFrame(ctrl.history)
    print(f"MPC-CL K={K}, seed {seed}: learning curve (episodes = training days seen):")
    print(curve[["epoch", "episodes", "wall_s", "train/cost_mean", "val/cost_mean"]].to_string(index=False))

    b = exp.building
    costs = {"mpccl": float(simulate(ctrl, test, b, K, workers=2).daily_cost.mean()), **_baselines(b, test, K)}
    ctrl.load(keeper.last)  # the last epoch's theta, which no validation chose: how much the choice matters
    costs["mpccl_last_epoch"] = float(simulate(ctrl, test, b, K, workers=2).daily_cost.mean())
    variant = f"K={K}, {epochs} epochs x {batch_days}-day batches{''.join(f', {o}' for o in overrides)}, seed {seed}"
    return {"bench": "MPC-CL tou", "variant": variant,
            "layer_fwd_s_per_call_all_days": round(fwd, 3), "layer_bwd_s_per_call_all_days": round(bwd, 3),
            "epoch_s_projected_288_steps": round((fwd + bwd) * 288, 0), "train_s": round(train_s, 1),
            "peak_rss_gb": round(peak, 2), "target_peak_rss_gb": 8.0 if K == 48 else float("nan"),
            **mpccl_targets(K),
            "paper_train_s": TRAIN_S.get(("mpccl", K), {}).get("tou", float("nan")),
            **{f"rel_error_vs_opt_{k}": round(v / costs["opt"] - 1, 4) for k, v in costs.items() if k != "opt"},
            "vs_mpc48": round(costs["mpccl"] / costs["mpc48"] - 1, 4),
            "below_mpc_same_K": round(1 - costs["mpccl"] / costs["mpc"], 4)}


class LastCheckpoint:
    """A tracker for a benchmark's training: keeps the last checkpoint (``last.pt``) in memory, logs nothing."""

    def __init__(self) -> None:
        self.last: dict[str, Any] | None = None

    def log_metrics(self, *args: Any, **kwargs: Any) -> None:
        pass

    def log_artifact(self, path: str, artifact_path: str | None = None) -> None:
        import torch

        if Path(path).name == "last.pt":
            self.last = torch.load(path, weights_only=True)


#: Mean test costs of the baselines, per (K, test days), computed once per process.
_BASELINES: dict[tuple[int, tuple[Any, ...]], dict[str, float]] = {}


def _baselines(building: Any, test: Any, K: int) -> dict[str, float]:
    """Mean test costs of OPT, MPC and MPC-C at ``K`` and 48 on ``test``'s days (once per process)."""
    key = (K, tuple(test.days))
    if key not in _BASELINES:
        runs = {"opt": (OPT(building, progress=False), K), "mpcc": (MPCC(building), K), "mpc": (MPC(building), K),
                "mpc48": (MPC(building), 48), "mpcc48": (MPCC(building), 48)}
        _BASELINES[key] = {k: float(simulate(c, test, building, la, workers=2).daily_cost.mean())
                           for k, (c, la) in runs.items()}
    return _BASELINES[key]


def rlc_throughput(rlc: Any, train: Any, iterations: int = 3) -> list[dict[str, Any]]:
    """Env steps per second, interleaved in one process: one environment alone, the batch of days the
    trainer samples alone (random actions), RLlib's sampling (policy forward and episode bookkeeping
    included) and PPO end to end (sampling and learning), each over the same training days.  With
    ``trainer.action_repeat`` > 1 an env step of the batch is one decision held for that many plant
    steps: each row gives plant steps per second too."""
    from lbcx.envs import SmallOfficeEnv, SmallOfficeVecEnv

    n_envs = int(rlc.cfg["num_envs_per_env_runner"])
    rng = np.random.default_rng(0)

    def env_sps(env: Any, n: int, steps: int = 2880) -> float:
        env.reset(seed=0)
        shape = (n, 6) if n > 1 else (6,)
        tic, done = time.perf_counter(), 0
        while done < steps:
            out = env.step(rng.uniform(-1, 1, shape).astype(np.float32))
            done += n
            if n == 1 and out[2]:
                env.reset()
        return done / (time.perf_counter() - tic)

    single = SmallOfficeEnv(lookahead=rlc.lookahead, scenario=train, building=rlc.building)
    repeat = int(rlc.cfg["action_repeat"])
    vec = SmallOfficeVecEnv(n_envs, lookahead=rlc.lookahead, scenario=train, building=rlc.building,
                            action_repeat=repeat)
    rlc._ray()
    algo = rlc.algorithm_config(train).build_algo()
    runner = algo.env_runner_group.local_env_runner if not rlc.cfg["num_env_runners"] else None
    names = ("one environment alone", f"{n_envs} days as one batch, alone", "RLlib sampling (policy and episodes)",
             "PPO end to end (sampling + learning)")
    rows: dict[str, list[float]] = {name: [] for name in names}
    try:
        done = algo.train()["num_env_steps_sampled_lifetime"]  # the first iteration warms up
        for _ in range(iterations):
            rows["one environment alone"].append(env_sps(single, 1))
            rows[f"{n_envs} days as one batch, alone"].append(env_sps(vec, n_envs, 288 // repeat * n_envs))
            steps = 0  # sampled here by hand: RLlib's lifetime count includes them
            if runner is not None:
                tic = time.perf_counter()
                steps = sum(len(e) for e in runner.sample(num_timesteps=int(rlc.cfg["train_batch_size"])))
                rows["RLlib sampling (policy and episodes)"].append(steps / (time.perf_counter() - tic))
            tic = time.perf_counter()
            before, done = done, algo.train()["num_env_steps_sampled_lifetime"]
            rows["PPO end to end (sampling + learning)"].append((done - before - steps) / (time.perf_counter() - tic))
    finally:
        algo.stop()
    layout = f"{rlc.cfg['num_env_runners']} runners x {n_envs} envs, {rlc.hidden_layers}, action_repeat {repeat}"
    held = {name: 1 if name == "one environment alone" else repeat for name in rows}
    return [{"bench": "RLC env steps/s", "variant": f"{name} ({layout})", "env_steps_per_s": round(float(np.median(v))),
             "range": f"{min(v):.0f}-{max(v):.0f}", "plant_steps_per_s": round(float(np.median(v)) * held[name]),
             "target_env_steps_per_s": 5000.0}
            for name, v in rows.items() if v]


def bench_rlc(program: str = "tou", K: int = 3, overrides: tuple[str, ...] = (),
              seeds: Sequence[int] = (0,)) -> list[dict[str, Any]]:
    """RLC on TOU K=3: env steps per second (:func:`rlc_throughput`), then PPO with the trainer's defaults
    (its budget and plateau stop), the policy best on the validation days tested once on August.

    ``overrides``: config overrides after the defaults (e.g. ``trainer.lr=1e-4``), to time a trainer
    variant exactly as the default is timed.  One training per seed, one after the other; then the
    mean and 95% interval over seeds.  Per seed: training seconds, env steps, the seconds until the
    validation cost first came within 10% of OPT's on the validation days, and to the tested policy.
    """

    def experiment(seed: int) -> Any:
        return _learner("rlc", program, K, seed, *overrides)

    exp = experiment(seeds[0])
    train, val, test = (exp.scenario(s) for s in ("train", "val", "test"))
    rows = rlc_throughput(exp.controller(), train)
    print(pd.DataFrame(rows).to_string(index=False), flush=True)
    opt_cost, opt_val = (simulate(OPT(exp.building, progress=False), sc, exp.building, workers=2).daily_cost.mean()
                         for sc in (test, val))
    trained = []
    for seed in seeds:
        rlc = experiment(seed).controller()
        try:
            rlc.fit(train, None, val=val)
            summary = rlc.train_summary
        finally:
            rlc.close()
        tested = simulate(rlc, test, exp.building, K).daily_cost.mean()
        curve = pd.DataFrame(rlc.history)
        print(f"RLC learning curve, seed {seed}:")
        print(curve[[c for c in ("iteration", "env_steps", "wall_s", "train/cost_mean", "val/cost_mean") if c in curve]]
              .dropna().to_string(index=False), flush=True)
        hit = curve[(curve.get("val/cost_mean", pd.Series(dtype=float)) - opt_val) / opt_val <= 0.10]
        last = rlc.history[-1]
        trained.append({"bench": f"RLC {program}", "variant": ", ".join([f"K={K}, seed {seed}", *overrides]),
                        "train_s": round(last["wall_s"], 0), "iterations": len(rlc.history),
                        "env_steps": int(last["env_steps"]),
                        "ppo_env_steps_per_s": round(summary["train/env_steps_per_s"]),
                        "stopped_on_plateau": bool(summary["train/stopped_on_plateau"]),
                        "s_to_best_val": round(summary["train/time_to_best_s"], 0),
                        "s_to_within_10pct_val": round(float(hit["wall_s"].iloc[0]), 0) if len(hit) else float("nan"),
                        "best_val_vs_opt": round(float(score(rlc.history, by_val=True) / opt_val - 1), 4),
                        "rel_error_vs_opt": round(float(tested / opt_cost - 1), 4),
                        "target_rel_error": 0.10, "target_train_s": 900.0,
                        "paper_rel_error": 0.101, "paper_train_s": 14400.0})
        print(pd.DataFrame(trained[-1:]).to_string(index=False), flush=True)
    return rows + trained + over_seeds(trained, ("rel_error_vs_opt", "train_s"))


def bench_identify(levels: Sequence[str] = ("mismatch_mid", "mismatch_high"), plant_seeds: Sequence[int] = range(5),
                   train_days: Sequence[int] = (7, 24), sensor_k: float = 0.2) -> list[dict[str, Any]]:
    """Identification from RBC operation, as ``model=identified`` logs it (the plant's sensors at
    ``sensor_k``): per building, level, training days and method, the 24-hour open-loop RMSE per zone
    on the validation week against the true temperatures (target <= 0.1 K), beside the nominal model's,
    and the seconds the fit took."""
    from lbcx.experiment.assembly import operate
    from lbcx.identify import identify, open_loop_rmse
    from lbcx.identify.data import Trajectories

    rows = []
    for level in levels:
        for seed in plant_seeds:
            exp = _learner("rbc", "tou", 12, 0, f"+condition={level}", f"plant.seed={seed}",
                           f"plant.sensor_k={sensor_k}")
            val = exp.scenario("val")
            r = simulate(exp.controller(), val, exp.simulated)
            days = tuple(str(d.date()) for d in val.days)
            held = Trajectories(days, r.T[:, :-1], r.u, val.w[:, : val.n_steps], "validation week, true temperatures")
            nominal = float(open_loop_rmse(exp.building, held).max())
            for n in train_days:
                data = operate(exp, "rbc", n)
                for method in ("output_error", "one_step"):
                    fit = identify(data, exp.building, method)
                    rmse = open_loop_rmse(fit.building, held)
                    rows.append({"bench": "identify", "variant": f"{level}, plant seed {seed}, {n} days, {method}",
                                 "fit_s": round(fit.seconds, 2), "val_24h_rmse_k_max": round(float(rmse.max()), 4),
                                 "val_24h_rmse_k": np.round(rmse, 3).tolist(), "nominal_rmse_k_max": round(nominal, 3),
                                 "target_rmse_k": 0.1})
                    print(pd.DataFrame(rows[-1:]).to_string(index=False), flush=True)
    return rows


def reference_s(repeats: int = 3) -> float:
    """Seconds for a fixed workload (sparse LDL-like factorisations and a Python loop), best of ``repeats``.

    A shared or throttled machine runs the same code at different speeds from
    hour to hour, by tens of percent.  Printed before and after the
    sections, it says how fast the machine was while they ran, so two tables
    can be compared: scale each by its reference.
    """
    import scipy.sparse as sp
    from scipy.sparse.linalg import splu

    n = 6000
    rng = np.random.default_rng(0)
    bands = [rng.standard_normal(n - abs(k)) for k in range(-20, 21, 4)]
    A = (sp.diags(bands, list(range(-20, 21, 4)), shape=(n, n)) + 50.0 * sp.eye(n)).tocsc()
    best = float("inf")
    for _ in range(repeats):
        tic = time.perf_counter()
        for _ in range(60):
            splu(A).solve(np.ones(n))
        acc = 0.0
        for i in range(1_500_000):
            acc += i * 1e-9
        best = min(best, time.perf_counter() - tic)
    return best


def main(argv: list[str] | None = None) -> pd.DataFrame:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("sections", nargs="*", help=f"any of {', '.join(SECTIONS)} (default: all)")
    parser.add_argument("--days", type=int, default=3, help="test days per program")
    parser.add_argument("--programs", nargs="*", default=["tou", "rtp", "pc"])
    parser.add_argument("--lookaheads", nargs="*", type=int, default=[3, 6, 12, 24, 36, 48])
    parser.add_argument("--mpc", nargs="*", default=["mpc", "mpcc"], choices=list(RECEDING),
                        help="which receding-horizon controllers the mpc section times")
    parser.add_argument("--repeats", type=int, default=1,
                        help="mpc section: runs per controller, program and K (the median and the range); "
                             "parallel section: interleaved rounds")
    parser.add_argument("--mpccl-epochs", type=int, default=MPCCLTrainer.epochs)
    parser.add_argument("--mpccl-lookaheads", nargs="*", type=int, default=[3, 6, 12],
                        help="mpccl section: the lookaheads to train (the paper's 3, 6, 12; 24 and 48 beyond it)")
    parser.add_argument("--mpccl-override", nargs="*", default=[],
                        help="config overrides for the MPC-CL runs, e.g. trainer.replan_every=3")
    parser.add_argument("--dpc-epochs", type=int, default=DPC_BENCH_EPOCHS)
    parser.add_argument("--seeds", type=int, default=1,
                        help="dpc, mpccl and rlc sections: training runs per setting (then their mean and 95%% "
                             "interval)")
    parser.add_argument("--first-seed", type=int, default=0,
                        help="the seeds are first-seed, first-seed + 1, ... (to add seeds to an earlier table)")
    parser.add_argument("--parallel-epochs", type=int, default=6, help="parallel section: DPC epochs per run")
    parser.add_argument("--rlc-override", nargs="*", default=[],
                        help="config overrides for the RLC run, e.g. trainer.grad_clip=0.5")
    args = parser.parse_args(argv)
    sections = args.sections or list(SECTIONS)
    if args.repeats < 1:
        parser.error(f"--repeats {args.repeats}: expected at least 1")
    if args.seeds < 1 or args.first_seed < 0:
        parser.error(f"--seeds {args.seeds} --first-seed {args.first_seed}: expected --seeds >= 1 and "
                     "--first-seed >= 0")
    if "mpccl" in sections and not args.mpccl_lookaheads:
        parser.error("--mpccl-lookaheads: give at least one lookahead")
    seeds = range(args.first_seed, args.first_seed + args.seeds)
    if unknown := sorted(set(sections) - set(SECTIONS)):
        parser.error(f"unknown section(s) {unknown}; expected any of {list(SECTIONS)}")
    rows: list[dict[str, Any]] = [{"bench": "machine", "variant": "reference workload, before",
                                   "reference_s": round(reference_s(), 3)}]
    if "opt" in sections:
        rows += bench_opt(args.programs, args.days)
    if "sim" in sections:
        rows += bench_sim()
    if "mpc" in sections:
        rows += bench_mpc(args.programs, args.days, args.lookaheads, tuple(args.mpc), args.repeats)
    if "dpc" in sections:
        rows += bench_dpc(epochs=args.dpc_epochs, seeds=seeds)
    if "parallel" in sections:
        rows += bench_parallel(args.parallel_epochs, args.repeats)
    if "mpccl" in sections:
        rows += bench_mpccl(args.mpccl_lookaheads, epochs=args.mpccl_epochs, seeds=seeds,
                            overrides=tuple(args.mpccl_override))
    if "rlc" in sections:
        rows += bench_rlc(overrides=tuple(args.rlc_override), seeds=seeds)
    if "identify" in sections:
        rows += bench_identify()
    rows.append({"bench": "machine", "variant": "reference workload, after",
                 "reference_s": round(reference_s(), 3)})
    table = pd.DataFrame(rows)
    with pd.option_context("display.width", 250, "display.max_columns", 30):
        print(table.to_string(index=False))
    return table


if __name__ == "__main__":
    main()
