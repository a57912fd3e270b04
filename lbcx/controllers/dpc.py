"""DPC: differentiable predictive control (paper sections 3.5, 4.3; eq. 13).

A policy network maps the features of eq. 14 (:mod:`lbcx.learning.features`) to an
action in the box.  It is trained offline by rolling it out in closed loop
through the *exact* plant written in torch (the one physics of
:mod:`lbcx.building.physics`) over whole training days, batched, and
descending the gradient of the realised mean daily cost.  Online it is one
forward pass per step.

With domain randomisation (``trainer.randomize_*``, off by default) each
training day is rolled out through its own building drawn around the model,
from a randomised start, so the policy must act on the state it reads rather
than on a schedule learned for one building.

Read top to bottom: the policy, the differentiable rollout, the training loop
(curves, checkpoints, resume), then the controller interface.

The sigmoid output keeps every action inside the box, so the action-bound
penalty of eq. 13 is identically zero here and is not computed.
"""

from __future__ import annotations

import dataclasses
import logging
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
import torch
from torch import nn

from lbcx.building import physics as phy
from lbcx.building.backends import get_ops
from lbcx.building.physics import Building
from lbcx.controllers.policy import PolicyLearner
from lbcx.inputs.scenario import Observation, Scenario
from lbcx.learning import training
from lbcx.learning.features import Features
from lbcx.learning.trainers import DPCTrainer
from lbcx.plants.rom import draw

log = logging.getLogger(__name__)
TORCH = get_ops("torch")
#: The trainer keys of domain randomisation (all 0: off).
RANDOMIZE = ("randomize_dynamics", "randomize_gains", "randomize_T0_k")
#: Appended to the seed for the validation days' fixed draw of the ensemble.
VAL_ENSEMBLE_STREAM = 7

# --- the policy -------------------------------------------------------------------------------
class Policy(nn.Module):
    """MLP with ReLU hidden layers; sigmoid output scaled into ``[lb, ub]``."""

    def __init__(self, n_in: int, hidden: Sequence[int], lb: np.ndarray, ub: np.ndarray,
                 u_init: np.ndarray | None = None):
        super().__init__()
        layers: list[nn.Module] = []
        for h in hidden:
            layers += [nn.Linear(n_in, h), nn.ReLU()]
            n_in = h
        layers.append(nn.Linear(n_in, len(lb)))
        self.net = nn.Sequential(*layers)
        if u_init is not None:  # see DPC.init
            # Start near a sensible action (minimum power) instead of the middle of the box,
            # which overcools at full fan power: the first epochs then refine instead of recover.
            frac = np.clip((u_init - lb) / (ub - lb), 0.05, 0.95)
            with torch.no_grad():
                layers[-1].bias.copy_(torch.as_tensor(np.log(frac / (1 - frac))))
                layers[-1].weight.mul_(0.1)
        self.register_buffer("lb", torch.as_tensor(lb, dtype=torch.float64))
        self.register_buffer("span", torch.as_tensor(ub - lb, dtype=torch.float64))

    def forward(self, feats: torch.Tensor) -> torch.Tensor:
        return self.lb + self.span * torch.sigmoid(self.net(feats))


# --- the differentiable closed loop ----------------------------------------------------------
@dataclass
class Batch:
    """One scenario's arrays as tensors, plus its tabulated exogenous features."""

    x0: torch.Tensor  # [B, 5]
    w: torch.Tensor  # [B, N, 6]
    stages: phy.Stage  # charged price and limit [B, N], band [N], weights
    exo: torch.Tensor  # [N, B, F]

    def days(self, idx: np.ndarray) -> Batch:
        i = torch.as_tensor(idx)
        return Batch(self.x0[i], self.w[i], self.stages.days(i), self.exo[:, i])


def to_batch(scenario: Scenario, building: Building, features: Features, dtype: torch.dtype,
             device: str) -> Batch:
    def t(a: np.ndarray) -> torch.Tensor:
        return torch.as_tensor(np.asarray(a), dtype=dtype, device=device)

    return Batch(t(building.state_from_temps(scenario.T0)), t(scenario.w), scenario.stages.map(t),
                 t(features.exogenous_table(scenario, building)))


def closed_loop(policy: nn.Module | None, building: Building, features: Features, x: torch.Tensor,
                exo: torch.Tensor, w: torch.Tensor, stages: phy.Stage,
                actions: torch.Tensor | None = None) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """``n`` steps of the closed loop on the exact torch plant from state ``x`` (``exo [n, B, F]``,
    ``w [B, n, 6]``, the stages of those steps): the state after them, their summed cost ``[B]`` and
    the actions ``[B, n, 6]``.  ``actions`` replaces the policy (to check the rollout against the
    simulator).  Training compiles this function (:class:`DPC`): one compiled piece per ``n`` steps."""
    ops = TORCH
    total = torch.zeros(x.shape[0], dtype=x.dtype, device=x.device)
    us = []
    for t in range(w.shape[1]):
        T = phy.temps(building, x, ops)
        u = (policy(torch.cat([*features.state(x, T), exo[t]], dim=1)).to(x.dtype) if actions is None
             else actions[:, t])
        x, terms = phy.plant_step(building, x, u, w[:, t], stages.at(t), ops, T=T)
        total = total + terms["cost"]
        us.append(u)
    return x, total, torch.stack(us, dim=1)


def rollout(policy: nn.Module | None, batch: Batch, building: Building, features: Features,
            actions: torch.Tensor | None = None, steps: Any = closed_loop,
            chunk: int | None = None) -> tuple[torch.Tensor, torch.Tensor]:
    """Whole days in closed loop: daily costs ``[B]`` and actions ``[B, N, 6]``.

    ``steps`` runs ``chunk`` steps at a time (default: the whole day at once); training passes
    :func:`closed_loop` compiled, in pieces of ``trainer.compile_steps``.
    """
    N = batch.w.shape[1]
    chunk = chunk or N
    x, total, us = batch.x0, 0.0, []
    for a in range(0, N, chunk):
        b = min(a + chunk, N)
        x, cost, u = steps(policy, building, features, x, batch.exo[a:b], batch.w[:, a:b],
                           batch.stages.at(slice(a, b)), None if actions is None else actions[:, a:b])
        total = total + cost
        us.append(u)
    return total, torch.cat(us, dim=1)


def _check_cpp_compiler() -> None:
    """``torch.compile`` on the CPU builds C++: refuse before any work when no compiler is found."""
    from torch._inductor.cpp_builder import get_cpp_compiler

    try:
        get_cpp_compiler()
    except Exception as e:  # torch raises its own InvalidCxxCompiler
        raise ValueError("trainer.compile_steps compiles DPC's training rollout with a C++ compiler, and "
                         "none was found (install g++, or set CXX): or set trainer.compile_steps=0") from e


# --- the controller and its training loop ----------------------------------------------------
@dataclass
class DPC(PolicyLearner):
    """A policy trained by back-propagating the realised cost through the exact plant."""

    order, colour = 7, "C7"

    trainer_schema: ClassVar[type] = DPCTrainer

    #: ``mid`` (default): start at the middle of the box; ``min_power``: output bias near minimum
    #: power (cheaper first epochs, not a lower final cost).
    init: str = "mid"
    device: str = "cpu"
    name: str = "dpc"

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.cfg["lr_schedule"] not in ("cosine", "constant"):
            raise ValueError(f"trainer.lr_schedule={self.cfg['lr_schedule']!r}: expected cosine or constant")
        if self.cfg["dtype"] not in ("float32", "float64"):
            raise ValueError(f"trainer.dtype={self.cfg['dtype']!r}: expected float32 or float64")
        self.dtype = getattr(torch, self.cfg["dtype"])
        if self.init not in ("mid", "min_power"):
            raise ValueError(f"controller.init={self.init!r}: expected mid or min_power")
        if any(float(self.cfg[k]) < 0 for k in RANDOMIZE):
            raise ValueError(f"trainer.{', trainer.'.join(RANDOMIZE)}: must be >= 0 (0: off)")
        if self.cfg["compile_steps"] < 0:
            raise ValueError(f"trainer.compile_steps={self.cfg['compile_steps']}: expected >= 0 (0: eager)")
        if self.cfg["compile_steps"] and self.device == "cpu":
            _check_cpp_compiler()
        self._steps = torch.compile(closed_loop) if self.cfg["compile_steps"] else closed_loop
        torch.manual_seed(self.seed)
        self.policy = Policy(self.features.size, self.hidden_layers, self.building.lb, self.building.ub,
                             self.building.u_min_power if self.init == "min_power" else None)
        self.policy.to(device=self.device, dtype=self.dtype)
        self.optimizer = torch.optim.Adam(self.policy.parameters(), lr=float(self.cfg["lr"]))

    # checkpoints: policy + optimizer + epoch + the curve so far
    def state(self, epoch: int, episodes: int) -> dict[str, Any]:
        return {"policy": self.policy.state_dict(), "optimizer": self.optimizer.state_dict(), "epoch": epoch,
                "episodes": episodes, "history": self.history, "features": self.features.size}

    def load(self, ckpt: Mapping[str, Any]) -> tuple[int, int]:
        if ckpt.get("features") != self.features.size:
            raise ValueError(f"checkpoint has {ckpt.get('features')} input features, this program and "
                             f"lookahead need {self.features.size}")
        # The hidden sizes the checkpoint's network has (each layer's weight is [out, in]; the last is the output).
        sizes = [int(v.shape[0]) for k, v in ckpt["policy"].items() if k.endswith(".weight")][:-1]
        if sizes != self.hidden_layers:
            raise ValueError(f"checkpoint's policy has hidden layers {sizes}, this config builds {self.hidden_layers}: "
                             f"set controller.hidden={sizes}")
        self.policy.load_state_dict(ckpt["policy"])
        self.optimizer.load_state_dict(ckpt["optimizer"])
        self.history = list(ckpt.get("history", []))
        return int(ckpt["epoch"]), int(ckpt["episodes"])

    def fit(self, train: Scenario, tracker: Any = None, val: Scenario | None = None) -> None:
        """Adam on the mean daily cost of shuffled batches of training days (eq. 13)."""
        if self.checkpoint:
            self.load(training.download(self.checkpoint, "best.pt"))
            log.info("DPC: loaded the best checkpoint of run %s; no training", self.checkpoint)
            return
        cfg = self.cfg
        data = to_batch(train, self.building, self.features, self.dtype, self.device)
        val_data = None if val is None else to_batch(val, self.building, self.features, self.dtype, self.device)
        B, bs, epochs = train.n_days, min(int(cfg["batch_days"]), train.n_days), int(cfg["epochs"])
        randomized = any(float(cfg[k]) for k in RANDOMIZE)
        val_building = self.building
        if randomized and val_data is not None:
            val_data, val_building = self.ensemble(val_data, np.random.default_rng([self.seed, VAL_ENSEMBLE_STREAM]))
        if cfg["compile_steps"]:
            # Each training compiles afresh (from torch's on-disk cache when it can), so a process that
            # trains many configurations in turn never reaches dynamo's limit of recompilations.
            torch.compiler.reset()

        def epoch_fn(epoch: int, rng: np.random.Generator) -> list[float]:
            if cfg["lr_schedule"] == "cosine":  # large steps early, fine ones at the end
                for group in self.optimizer.param_groups:
                    group["lr"] = float(cfg["lr"]) * 0.5 * (1 + np.cos(np.pi * epoch / epochs))
            self.policy.train()
            order, costs = rng.permutation(B), []
            for i in range(0, B, bs):
                batch, building = data.days(order[i:i + bs]), self.building
                if randomized:
                    batch, building = self.ensemble(batch, rng)
                daily = self.train_rollout(batch, building)
                self.optimizer.zero_grad()
                daily.mean().backward()
                nn.utils.clip_grad_norm_(self.policy.parameters(), float(cfg["grad_clip"]))
                self.optimizer.step()
                costs.extend(daily.detach().cpu().tolist())
            return costs

        val_fn = None if val_data is None else (lambda: self.evaluate(val_data, val_building))
        training.train(self, epoch_fn, val_fn, cfg, tracker, self.seed, self.progress, "DPC epochs")

    def ensemble(self, batch: Batch, rng: np.random.Generator) -> tuple[Batch, Building]:
        """``batch`` on buildings drawn around the model, one per day (``trainer.randomize_*``), from
        start temperatures off by N(0, randomize_T0_k^2) K: the batch with those starts, and the
        buildings as one :class:`Building` of ``[days, 5]`` tensors."""
        c, n = self.cfg, int(batch.x0.shape[0])
        A, Bs = draw(self.building, float(c["randomize_dynamics"]), float(c["randomize_gains"]), rng, n)
        T0 = phy.temps(self.building, batch.x0.detach().cpu().double().numpy())
        T0 = T0 + float(c["randomize_T0_k"]) * rng.standard_normal(T0.shape)

        def t(a: np.ndarray) -> torch.Tensor:
            return torch.as_tensor(a, dtype=self.dtype, device=self.device)

        return (dataclasses.replace(batch, x0=t(self.building.state_from_temps(T0))),
                dataclasses.replace(self.building, A=t(A), B=tuple(t(row) for row in Bs)))

    def train_rollout(self, batch: Batch, building: Building | None = None) -> torch.Tensor:
        """Daily costs ``[B]`` of ``batch`` under the policy on ``building`` (default: the model),
        differentiable, as training computes them: compiled in pieces of ``trainer.compile_steps``
        steps (eagerly at 0)."""
        chunk = int(self.cfg["compile_steps"]) or None
        # The start state as a leaf that requires grad, like every later piece's: one compiled graph.
        batch = dataclasses.replace(batch, x0=batch.x0.detach().requires_grad_())
        building = self.building if building is None else building
        return rollout(self.policy, batch, building, self.features, steps=self._steps, chunk=chunk)[0]

    @torch.no_grad()
    def evaluate(self, data: Batch, building: Building | None = None) -> float:
        self.policy.eval()
        building = self.building if building is None else building
        return float(rollout(self.policy, data, building, self.features)[0].mean())

    # the controller interface
    def reset(self, scenario: Scenario) -> None:
        self.policy.eval()

    @torch.no_grad()
    def act(self, obs: Observation) -> np.ndarray:
        feats = torch.as_tensor(self.features(obs), dtype=self.dtype, device=self.device)
        return self.policy(feats).cpu().numpy().astype(float)
