"""The ``trainer`` group's schemas: one dataclass per trainer, the one home of its defaults.

:func:`lbcx.config.register` puts each into Hydra's ConfigStore (``trainer/<name>_schema``);
``conf/trainer/<name>.yaml`` selects it and may override values.  Hydra then refuses a misspelt
key (``trainer.epoch=3``) or a wrong type (``trainer.lr=fast``) itself, before any work.  A learner
names its schema (``trainer_schema``) and reads its settings through
:func:`lbcx.learning.training.trainer_config`, so a learner built in Python gets the same defaults.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

#: RLC's default budget in environment steps, the policy's decisions (the same on every machine;
#: docs/decisions.md has its wall time here).
ENV_STEPS_BUDGET = 1_830_000


@dataclass
class NoTrainer:
    """Controllers without offline training (OPT, MPC, MPC-C, RBC as stored, replay, constant)."""

    name: str = "none"


@dataclass
class DPCTrainer:
    """DPC training (eq. 13): Adam on the mean daily cost of shuffled batches of training days,
    rolled out through the exact torch plant."""

    name: str = "dpc"
    epochs: int = 100
    lr: float = 1e-3
    #: ``constant``, or ``cosine`` (decays to 0 over the epochs).
    lr_schedule: str = "constant"
    #: Days per gradient step (31 July days: 4 steps per epoch at 8).
    batch_days: int = 8
    #: Validation every N epochs (the best checkpoint by validation cost is tested).
    val_every: int = 5
    checkpoint_every: int = 5
    grad_clip: float = 10.0
    #: ``float32`` trains faster; ``float64`` matches the numpy simulator to round-off.
    dtype: str = "float32"
    #: Training runs the closed loop compiled (``torch.compile``) in pieces of N steps; 0 runs it
    #: eagerly.  The first compilation of a configuration on a machine takes tens of seconds; torch
    #: caches it on disk, so later trainings of the same configuration start in seconds.
    compile_steps: int = 4
    #: Domain randomisation (all 0, the default: train on the model alone).  Each training day runs on
    #: its own building drawn around the model, its decays and couplings off by a relative
    #: ``randomize_dynamics`` and its heat-gain coupling by ``randomize_gains`` (standard deviations,
    #: as a perturbed plant's: lbcx.plants.rom.draw), from the model's initial zone temperatures plus
    #: N(0, randomize_T0_k^2) K; the validation days run on one fixed draw of the same ensemble.
    randomize_dynamics: float = 0.0
    randomize_gains: float = 0.0
    randomize_T0_k: float = 0.0
    #: A run id: continue that run from its last checkpoint.
    resume_from: str | None = None


@dataclass
class MPCCLTrainer:
    """MPC-CL training (eq. 11): batches of training days in closed loop through the layer, Adam on theta."""

    name: str = "mpccl"
    #: Chosen on the validation days at K=12 on TOU (docs/decisions.md).
    epochs: int = 11
    #: theta's useful scale is O(10) (cost units per K of state): 0.3 learns steadily, 1.0 random-walks.
    lr: float = 0.3
    #: Days per layer call and gradient step.
    batch_days: int = 8
    val_every: int = 2
    checkpoint_every: int = 1
    #: Truncated back-propagation: an update every N steps of the day (null: whole days, eq. 11 as
    #: written), the cuts at a random offset per batch.  96 (8 h) spans the pre-cooling before the
    #: 12:00-18:00 peak and what it saves in the peak; shorter chunks cut that link and do not learn.
    tbptt: int | None = 96
    #: Training solves the layer every N steps (at most every K, a plan's length) and applies that
    #: plan's next actions in between (1: every step, as the controller runs at test time and on the
    #: validation days).  4 trains in about a quarter of the layer calls, to a lower validation cost
    #: than 1 at K=12 (docs/decisions.md).
    replan_every: int = 4
    #: diffcp's derivative mode: ``lpgd`` (two solves with the objective tilted by +-lpgd_tau x the
    #: incoming gradient), ``dense`` (exact, a dense factorisation of the KKT system) or ``lsqr``.
    derivative: str = "lpgd"
    #: LPGD's perturbation: 1e-2 agrees with finite differences.
    lpgd_tau: float = 0.01
    #: Cone solver diffcp uses inside the training layer: Clarabel, SCS or ECOS.
    layer_solver: str = "Clarabel"
    resume_from: str | None = None


@dataclass
class PPOTrainer:
    """PPO for RLC (RLlib).  Training stops at the first budget reached (null: no limit from that one)
    or when the validation cost plateaus."""

    name: str = "ppo"
    iterations: int | None = None
    env_steps: int | None = ENV_STEPS_BUDGET
    wall_s: float | None = None
    #: Stop once ``plateau_checks`` validation checks in a row have not beaten the best before them by
    #: more than ``plateau_tol`` (relative), but not before ``plateau_after`` of the budget is used (PPO's
    #: validation cost can dip early, rise and fall again); null checks: train to the budget.
    plateau_checks: int | None = 10
    plateau_tol: float = 0.005
    plateau_after: float = 0.5
    #: A number, or RLlib's schedule ``[[env_steps, lr], ...]`` from step 0, linear between its points.
    lr: Any = 3e-4
    #: Environment steps per update (16 x 288: three days of 96 decisions per environment of the
    #: 1 x 16 sampling at action_repeat 3) and per SGD minibatch; SGD passes over each batch.
    train_batch_size: int = 4608
    minibatch_size: int = 576
    num_epochs: int = 10
    gamma: float = 0.99
    lambda_: float = 0.95
    clip_param: float = 0.2
    entropy_coeff: float = 0.0
    #: The value loss is clipped here and weighted by vf_loss_coeff; PPO learns from reward_scale x
    #: (-stage cost), so that a day's return is O(10), not O(1000) (curves stay in cost units).  The
    #: observations need no running normalisation: the features are scaled to O(1) by fixed,
    #: documented constants (lbcx.learning.features.FeatureScales), the same at training and test time.
    vf_clip_param: float = 10.0
    vf_loss_coeff: float = 1.0
    reward_scale: float = 0.01
    #: Stabilisers of continuous-control PPO (CleanRL's): the gradient's global norm clipped at
    #: grad_clip (null: none, RLlib's default), one learned log std per action (free_log_std; false:
    #: output per state, RLlib's default); use_kl_loss: PPO's adaptive KL penalty, starting at
    #: kl_coeff and adapted towards kl_target (RLlib's defaults).
    grad_clip: float | None = 0.5
    use_kl_loss: bool = True
    kl_coeff: float = 0.2
    kl_target: float = 0.01
    free_log_std: bool = True
    #: The Gaussian policy's initial log std in the [-1, 1] action space (null: RLlib's, std about 1).
    init_log_std: float | None = None
    #: Sampling: each env runner steps num_envs_per_env_runner days as one batch
    #: (lbcx.envs.SmallOfficeVecEnv) with one policy forward pass per step; 0 runners samples in the
    #: training process (on one machine PPO samples and learns in turn, so a remote runner only adds
    #: a process); N remote runners spread over a Ray cluster's nodes.
    num_env_runners: int = 0
    num_envs_per_env_runner: int = 16
    #: null: start Ray locally (num_cpus null = all); ``auto`` or ``ray://host:10001`` attaches to a cluster.
    ray_address: str | None = None
    num_cpus: int | None = None
    #: Plant steps each action is held for (frame skip): the policy decides every action_repeat
    #: 5-minute steps, in training and at the test, and PPO's env steps, batches and gamma count its
    #: decisions; 1: every step, as the paper's RLC.
    action_repeat: int = 3
    val_every: int = 10
    checkpoint_every: int = 10
    resume_from: str | None = None


def _rbc_grid() -> dict[str, Any]:
    return {"precool_start": ["06:00", "08:00", "09:00", "10:00", "11:00"],
            "precool_sp": [20.5, 21.5, 22.5, 23.5], "occupied_sp": [23.0, 23.5, 24.0],
            "p_flow": [0.25, 0.5, 1.0], "p_temp": [0.5, 1.0], "night_sp": 27.5, "occupied": ["07:00", "18:00"]}


@dataclass
class RBCGridTrainer:
    """Re-tune the RBC set-point schedule on the training days before testing
    (:class:`lbcx.controllers.rbc.RBCGrid`); the best schedule and the table go to the run."""

    name: str = "rbc_grid"
    grid: dict[str, Any] = field(default_factory=_rbc_grid)


#: Every trainer schema by its name in the ``trainer`` group.
SCHEMAS: dict[str, type] = {"none": NoTrainer, "dpc": DPCTrainer, "mpccl": MPCCLTrainer, "ppo": PPOTrainer,
                            "rbc_grid": RBCGridTrainer}
