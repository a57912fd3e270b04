"""The ``rlc`` section: env steps per second, then PPO on TOU K=3 per seed, tested on August."""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

import numpy as np
import pandas as pd

from lbcx.bench.common import _learner, opt_costs, over_seeds, s_to_within, splits
from lbcx.learning.training import score
from lbcx.loop.simulate import simulate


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
    train, val, test = splits(exp)
    rows = rlc_throughput(exp.controller(), train)
    print(pd.DataFrame(rows).to_string(index=False), flush=True)
    opt_cost, opt_val = opt_costs(exp, test, val)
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
        last = rlc.history[-1]
        trained.append({"bench": f"RLC {program}", "variant": ", ".join([f"K={K}, seed {seed}", *overrides]),
                        "train_s": round(last["wall_s"], 0), "iterations": len(rlc.history),
                        "env_steps": int(last["env_steps"]),
                        "ppo_env_steps_per_s": round(summary["train/env_steps_per_s"]),
                        "stopped_on_plateau": bool(summary["train/stopped_on_plateau"]),
                        "s_to_best_val": round(summary["train/time_to_best_s"], 0),
                        "s_to_within_10pct_val": round(s_to_within(curve, opt_val, 0.10), 0),
                        "best_val_vs_opt": round(float(score(rlc.history, by_val=True) / opt_val - 1), 4),
                        "rel_error_vs_opt": round(float(tested / opt_cost - 1), 4),
                        "target_rel_error": 0.10, "target_train_s": 900.0,
                        "paper_rel_error": 0.101, "paper_train_s": 14400.0})
        print(pd.DataFrame(trained[-1:]).to_string(index=False), flush=True)
    return rows + trained + over_seeds(trained, ("rel_error_vs_opt", "train_s"))
