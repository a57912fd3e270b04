"""RLC: PPO on the building environment with Ray RLlib (paper sections 3.5, 4.2).

Training runs RLlib's PPO (new API stack, torch) on
:class:`lbcx.envs.SmallOfficeVecEnv` over the training days: each env runner
steps ``num_envs_per_env_runner`` days as one numpy batch (RLlib's vector entry
point), with one policy forward pass per step for all of them; policy and value
networks per program (``hidden_by_program``), GAE, a budget in env steps,
iterations or wall seconds, and a stop when the validation cost plateaus.
Ray starts locally by default and PPO samples in the training process
(``num_env_runners=0``: on one machine sampling and learning take turns, so a
remote runner would only add a process); ``trainer.ray_address`` attaches to a
running cluster (``auto`` or ``ray://host:port``), where ``num_env_runners``
remote samplers spread over its nodes.  A job launched as a Ray task
(``hydra/launcher=ray``) finds Ray connected and does not start it again: its
env runners are actors of that cluster, owned by the job and stopped with it.

The test evaluation runs the deterministic (mean) action of the trained
policy through the same simulator as every other controller.  Curves,
checkpoints (RLlib's own checkpoint directory plus the curve so far), best-of,
resume and evaluation from a run id follow :mod:`lbcx.learning.training`'s conventions.
RLC keeps its own loop rather than :func:`lbcx.learning.training.train` because RLlib's
``Algorithm`` owns the optimiser, the samplers and a checkpoint directory that a
state dict cannot hold, and its budget is iterations, environment steps or wall
seconds rather than epochs.
"""

from __future__ import annotations

import json
import logging
import tempfile
import time
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
import torch
from tqdm.auto import tqdm

from lbcx.building.physics import N_ACTIONS
from lbcx.controllers.policy import PolicyLearner
from lbcx.inputs.scenario import Observation, Scenario
from lbcx.learning.features import unit_to_box
from lbcx.learning.trainers import PPOTrainer
from lbcx.learning.training import artifact_path, budget_share, curve_summary, metrics, plateaued, score

log = logging.getLogger(__name__)

ENV_NAME = "lbcx_small_office"


def lr_setting(value: Any) -> float | list[list[float]]:
    """``trainer.lr``: a learning rate, or RLlib's schedule ``[[env_steps, lr], ...]`` from step 0.

    A schedule is interpolated linearly between its points and held after the
    last (e.g. ``[[0, 3e-4], [3000000, 3e-5]]`` anneals over about an hour of
    sampling here).
    """
    if isinstance(value, (int, float)):
        return float(value)
    try:
        points = [[float(step), float(lr)] for step, lr in value]
    except (TypeError, ValueError):
        raise ValueError(f"trainer.lr={value!r}: expected a number or [[env_steps, lr], ...]") from None
    steps = [p[0] for p in points]
    if not points or steps[0] != 0 or steps != sorted(steps) or any(lr <= 0 for _, lr in points):
        raise ValueError(f"trainer.lr={value!r}: a schedule starts at env step 0, its steps increase and "
                         "its rates are > 0")
    return [[int(step), lr] for step, lr in points]


def grad_clip_setting(value: Any) -> float | None:
    """``trainer.grad_clip``: the gradient's global-norm limit, or None (no clipping)."""
    if value is not None and not (isinstance(value, (int, float)) and value > 0):
        raise ValueError(f"trainer.grad_clip={value!r}: expected null or a positive number (global norm)")
    return None if value is None else float(value)


def _env_creator(cfg: Mapping[str, Any]) -> gym.Env | gym.vector.VectorEnv:
    """RLlib's env creator: the days of ``num_envs`` environments as one batch (its vector entry
    point), or one day at a time when RLlib asks for a single environment."""
    from lbcx.envs import SmallOfficeEnv, SmallOfficeVecEnv

    cfg = dict(cfg)
    scale = float(cfg.pop("reward_scale", 1.0))
    if "num_envs" in cfg:
        return SmallOfficeVecEnv(**cfg, reward_scale=scale)
    if int(cfg.pop("action_repeat", 1)) != 1:
        raise ValueError("trainer.action_repeat: RLC samples from the vector environment (SmallOfficeVecEnv)")
    env: gym.Env = SmallOfficeEnv(**cfg)
    return env if scale == 1.0 else gym.wrappers.TransformReward(env, lambda r: scale * r)


@dataclass
class RLC(PolicyLearner):
    """A PPO policy; online, one forward pass of its mean action per step."""

    order, colour = 8, "C8"

    trainer_schema: ClassVar[type] = PPOTrainer

    name: str = "rlc"

    def __post_init__(self) -> None:
        super().__post_init__()
        lr_setting(self.cfg["lr"])  # bad settings fail here, not after Ray has started
        grad_clip_setting(self.cfg["grad_clip"])
        if not (isinstance(self.cfg["action_repeat"], int) and self.cfg["action_repeat"] >= 1):
            raise ValueError(f"trainer.action_repeat={self.cfg['action_repeat']!r}: expected an integer >= 1")
        if not 0.0 <= float(self.cfg["plateau_after"]) <= 1.0:
            raise ValueError(f"trainer.plateau_after={self.cfg['plateau_after']!r}: expected a share in [0, 1]")
        self._held: np.ndarray | None = None  # the action held between decisions (action_repeat > 1)
        self._module: Any = None  # the policy (RLlib RLModule) used online
        self._algo: Any = None  # the RLlib algorithm while training can continue
        self._best_state: Any = None  # the best policy's weights so far

    # --- RLlib plumbing
    def _ray(self) -> None:
        import ray
        from ray.tune.registry import register_env

        if not ray.is_initialized():
            address = self.cfg["ray_address"]
            kw: dict[str, Any] = {"include_dashboard": False, "log_to_driver": False}
            if address:
                kw["address"] = address
            elif self.cfg["num_cpus"]:
                kw["num_cpus"] = int(self.cfg["num_cpus"])
            ray.init(**kw)
        elif self.cfg["ray_address"] or self.cfg["num_cpus"]:
            # Already connected: this job is a Ray task (hydra/launcher=ray) or Ray was started earlier
            # in this process.  Its env runners are created on that cluster, owned by this job, and stop with it.
            log.info("Ray is already initialized: trainer.ray_address and trainer.num_cpus are not used")
        register_env(ENV_NAME, _env_creator)

    def algorithm_config(self, train: Scenario) -> Any:
        from ray.rllib.algorithms.ppo import PPOConfig
        from ray.rllib.core.rl_module.default_model_config import DefaultModelConfig

        c = self.cfg
        hidden = self.hidden_layers
        env_cfg = {"scenario": train, "building": self.building, "lookahead": self.lookahead,
                   "reward_scale": float(c["reward_scale"]), "action_repeat": int(c["action_repeat"])}
        return (PPOConfig()
                .environment(env=ENV_NAME, env_config=env_cfg)
                .env_runners(num_env_runners=int(c["num_env_runners"]),
                             num_envs_per_env_runner=int(c["num_envs_per_env_runner"]),
                             gym_env_vectorize_mode=gym.VectorizeMode.VECTOR_ENTRY_POINT)
                .training(lr=lr_setting(c["lr"]), train_batch_size_per_learner=int(c["train_batch_size"]),
                          minibatch_size=int(c["minibatch_size"]), num_epochs=int(c["num_epochs"]),
                          gamma=float(c["gamma"]), lambda_=float(c["lambda_"]), clip_param=float(c["clip_param"]),
                          entropy_coeff=float(c["entropy_coeff"]), vf_clip_param=float(c["vf_clip_param"]),
                          vf_loss_coeff=float(c["vf_loss_coeff"]), use_gae=True, use_kl_loss=bool(c["use_kl_loss"]),
                          kl_coeff=float(c["kl_coeff"]), kl_target=float(c["kl_target"]),
                          grad_clip=grad_clip_setting(c["grad_clip"]))
                .rl_module(model_config=DefaultModelConfig(fcnet_hiddens=hidden, head_fcnet_hiddens=[],
                                                           vf_share_layers=False,
                                                           free_log_std=bool(c["free_log_std"])))
                .debugging(seed=self.seed))

    def _restore(self, path: str) -> Any:
        """An Algorithm from a local copy of a run's checkpoint folder (:func:`artifact_path`); its curve
        into ``history``."""
        from ray.rllib.algorithms.algorithm import Algorithm

        self._ray()
        algo = Algorithm.from_checkpoint(str(Path(path) / "algorithm"))
        self.history = json.loads((Path(path) / "history.json").read_text())
        return algo

    def _save(self, algo: Any, tracker: Any, which: str) -> None:
        with tempfile.TemporaryDirectory() as tmp:
            algo.save_to_path(str(Path(tmp) / "algorithm"))
            (Path(tmp) / "history.json").write_text(json.dumps(self.history))
            tracker.log_artifacts(tmp, artifact_path=f"checkpoints/{which}")

    # --- training
    def fit(self, train: Scenario, tracker: Any = None, val: Scenario | None = None) -> None:
        """PPO until the budget is spent or the validation cost plateaus; curves per iteration; the best
        policy is kept for the test."""
        if self.checkpoint:
            algo = self._restore(artifact_path(self.checkpoint, "best"))
            self._module = algo.get_module()
            algo.stop()
            return
        c = self.cfg
        if self._algo is None:  # a second fit() continues training (up to a larger budget)
            self._algo = self._start(train, tracker)
        algo = self._algo
        self._module = algo.get_module()
        best, best_state = score(self.history, val is not None), self._best_state
        wall0 = time.perf_counter() - (self.history[-1]["wall_s"] if self.history else 0.0)
        bar, by_steps = self._bar()
        last = self._spent(wall0) or self.plateau
        while not last:  # decided once per iteration, so the last iteration is always the validated one
            row, last = self._iteration(algo, wall0, val)
            bar.update(row["env_steps"] - bar.n if by_steps else 1)
            bar.set_postfix(cost=f"{row['train/cost_mean']:.1f}", val=f"{row.get('val/cost_mean', float('nan')):.1f}")
            now = score([row], val is not None)
            improved = now < best
            if improved:
                best, best_state = now, self._module.get_state()
            if tracker is not None:
                tracker.log_metrics(_metrics(row), step=int(row["episodes"]))
                if improved:
                    self._save(algo, tracker, "best")
                if row["iteration"] % int(c["checkpoint_every"]) == 0 or last:
                    self._save(algo, tracker, "last")
        self._best_state = best_state
        if best_state is not None:
            self._module.set_state(best_state)

    def _start(self, train: Scenario, tracker: Any) -> Any:
        """The algorithm to train: restored from ``trainer.resume_from`` (with its best policy and curve),
        or built fresh on Ray."""
        c = self.cfg
        if not c["resume_from"]:
            self._ray()
            algo = self.algorithm_config(train).build_algo()
            if c["init_log_std"] is not None:
                _set_initial_log_std(algo, float(c["init_log_std"]))
            return algo
        # The best policy so far comes along, so the resumed run tests (and keeps as checkpoints/best)
        # the best of the whole curve, also when nothing after the resume beats it.
        best_path = artifact_path(c["resume_from"], "best")
        best_algo = self._restore(best_path)
        self._best_state = best_algo.get_module().get_state()
        best_algo.stop()
        algo = self._restore(artifact_path(c["resume_from"], "last"))  # its curve is the run's so far
        if tracker is not None:
            tracker.log_artifacts(best_path, artifact_path="checkpoints/best")
            for row in self.history:
                tracker.log_metrics(_metrics(row), step=int(row["episodes"]))
        return algo

    def _bar(self) -> tuple[Any, bool]:
        """Progress in env steps towards the budget (in iterations when the budget is iterations)."""
        c = self.cfg
        by_steps = c["env_steps"] is not None or c["iterations"] is None
        done = (self.history[-1]["env_steps"] if self.history else 0) if by_steps else len(self.history)
        bar = tqdm(desc="RLC env steps" if by_steps else "RLC iterations", disable=not self.progress, leave=False,
                   total=c["env_steps"] if by_steps else c["iterations"], unit_scale=by_steps, initial=done)
        return bar, by_steps

    def _iteration(self, algo: Any, wall0: float, val: Scenario | None) -> tuple[dict[str, float], bool]:
        """One PPO iteration, validated every ``trainer.val_every`` and on the last: its curve row (appended to
        ``history``) and whether it is the last (budget spent or validation plateaued)."""
        c = self.cfg
        res = algo.train()
        er = res.get("env_runners", {})
        it = len(self.history)
        row = {"iteration": it, "episodes": float(er.get("num_episodes_lifetime", 0)),
               "env_steps": float(res.get("num_env_steps_sampled_lifetime", 0)),
               "wall_s": time.perf_counter() - wall0,
               "train/cost_mean": -float(er.get("episode_return_mean", np.nan)) / float(c["reward_scale"])}
        last = self._spent(wall0, extra=row)
        self._module = algo.get_module()
        if val is not None and (it % int(c["val_every"]) == 0 or last):
            row["val/cost_mean"] = self.evaluate(val)
        self.history.append(row)
        if not last and self.plateau:  # this row was validated, and it was the last check allowed
            last = True
            log.info("RLC: validation cost has not improved in %d checks; stopping after %d iterations",
                     c["plateau_checks"], len(self.history))
        return row, last

    @property
    def plateau(self) -> bool:
        """Whether the validation curve so far has plateaued (``trainer.plateau_checks``, ``plateau_tol``) with
        at least ``trainer.plateau_after`` of the budget used."""
        c = self.cfg
        used = budget_share(self.history, c["iterations"], c["env_steps"], c["wall_s"])
        return used >= float(c["plateau_after"]) and plateaued(self.history, c["plateau_checks"],
                                                              float(c["plateau_tol"]))

    @property
    def train_summary(self) -> dict[str, float]:
        """Throughput and time to the tested (best-validated) policy, and whether a plateau ended training."""
        if not self.history:
            return {}
        return curve_summary(self.history) | {"train/stopped_on_plateau": float(self.plateau)}

    def close(self) -> None:
        """Stop the RLlib algorithm (its env-runner actors); the trained policy stays usable."""
        if self._algo is not None:
            self._algo.stop()
            self._algo = None

    def _spent(self, wall0: float, extra: dict[str, float] | None = None) -> bool:
        """Whether the budget is used up (counting the row about to be appended)."""
        c = self.cfg
        rows = self.history + ([extra] if extra else [])
        done_it = c["iterations"] is not None and len(rows) >= int(c["iterations"])
        done_steps = c["env_steps"] is not None and bool(rows) and rows[-1]["env_steps"] >= float(c["env_steps"])
        done_wall = c["wall_s"] is not None and time.perf_counter() - wall0 >= float(c["wall_s"])
        return bool(done_it or done_steps or done_wall)

    def evaluate(self, scenario: Scenario) -> float:
        from lbcx.loop.simulate import simulate

        return float(simulate(self, scenario, self.building, self.lookahead).daily_cost.mean())

    # --- the controller interface
    def reset(self, scenario: Scenario) -> None:
        if self._module is None:
            raise RuntimeError("RLC has no policy: train it (fit) or give controller.checkpoint=<run id>")
        self._held = None

    @torch.no_grad()
    def act(self, obs: Observation) -> np.ndarray:
        """The policy's mean action, decided every ``trainer.action_repeat`` steps of the day and held
        between, as in training."""
        if self._held is not None and obs.t % int(self.cfg["action_repeat"]) != 0:
            return self._held
        feats = torch.as_tensor(self.features(obs), dtype=torch.float32)
        dist = self._module.forward_inference({"obs": feats})["action_dist_inputs"]
        mean = dist[:, : dist.shape[1] // 2].numpy()  # Gaussian: the means come first
        self._held = unit_to_box(self.building, mean)
        return self._held


def _set_initial_log_std(algo: Any, value: float) -> None:
    """Start the policy's log standard deviations at ``value`` (all states), on the learner and the samplers.

    The policy head's last layer outputs the means, then the log standard deviations (RLlib's
    diagonal Gaussian); its log-std rows get zero weights and bias ``value``.  With
    ``free_log_std`` the log standard deviations are one learned vector (``pi.log_std``), set to ``value``.
    """
    weights = algo.learner_group.get_weights()
    for state in weights.values():
        if "pi.log_std" in state:
            state["pi.log_std"] = np.full_like(np.asarray(state["pi.log_std"]), value)
            continue
        last = sorted(k for k in state if k.startswith("pi.") and k.endswith(".bias"))[-1]
        bias, kernel = np.array(state[last], copy=True), np.array(state[last[:-4] + "weight"], copy=True)
        if bias.shape != (2 * N_ACTIONS,):
            raise RuntimeError(f"trainer.init_log_std: the policy head {last} has {bias.shape}, not mean and log-std")
        bias[N_ACTIONS:], kernel[N_ACTIONS:] = value, 0.0
        state[last], state[last[:-4] + "weight"] = bias, kernel
    algo.learner_group.set_weights(weights)
    # Wait for the remote samplers (the default, 0 s, sends the weights without waiting).
    algo.env_runner_group.sync_weights(from_worker_or_learner_group=algo.learner_group, timeout_seconds=60.0)


def _metrics(row: dict[str, float]) -> dict[str, float]:
    """The learning-curve metrics of :func:`lbcx.learning.training.metrics`, plus env steps (none NaN)."""
    out = {k: float(v) for k, v in metrics(row).items() if np.isfinite(v)}
    return out | {"train/env_steps": float(row["env_steps"])}
