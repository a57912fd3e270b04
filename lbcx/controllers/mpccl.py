"""MPC-CL: convex MPC with a learned terminal cost (paper sections 3.4, 4.1; eq. 11).

MPC-C's K-step problem plus a terminal cost on the state it leaves at the end
of the horizon, ``theta_j . x_{t+K}`` (or, with ``form: quadratic``, plus
``sum(q_j x_{t+K}^2)``, ``q_j >= 0``), one ``theta_j`` per time window ``j``
of the horizon's end (24 hourly windows by default).  The terminal cost tells
a short-sighted planner what the state it leaves is worth later: for TOU,
that a cool building at 12:00 saves peak-price power.

Training (eq. 11): whole training days in closed loop, the problem as a
cvxpylayers layer choosing each action (all days of a batch in one layer
call), the exact torch plant stepping, the realised cost accumulated, then
back-propagation through every solve and the plant -- including the
linearisation point, which moves with the trajectory -- into ``theta``.
In training the layer's plan is held for ``replan_every`` steps (default 4):
the plant runs that plan's next actions, and the layer is solved a quarter as
often (the choice: docs/decisions.md).
``tbptt`` (default 96 steps, 8 h) cuts the day into chunks with an update
after each, at a random offset per batch: three times more updates per solve,
at the price of gradients that stop at chunk boundaries (``tbptt: null`` is
eq. 11 exactly, one update per batch of whole days).  Chunks must span the
pre-cooling and the peak hours it pays off in; shorter chunks cut that link
and do not learn.  The layer's derivative is diffcp's ``lpgd`` mode (two
tilted re-solves per call; see :meth:`MPCCL.derivative_args`): its ``lsqr``
default is inaccurate on this problem, and ``dense`` (exact too) costs far
more.

At test time the learned ``theta`` goes into the plain cvxpy problem of
MPC-C (the fast path), which is the same problem.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np
import torch

from lbcx.building import physics as phy
from lbcx.building.backends import get_ops
from lbcx.building.physics import N_ZONES
from lbcx.controllers.mpcc import MPCC
from lbcx.inputs.scenario import Scenario
from lbcx.learning import training
from lbcx.learning.trainers import MPCCLTrainer
from lbcx.solvers.convex import build_convex_problem, solve_convex, sparse_values
from lbcx.solvers.horizon import Plan, Window, padded, window

log = logging.getLogger(__name__)

def terminal_window(hour: float, K: int, windows: int) -> int:
    """Window ``j`` of the horizon's end ``t + K`` (clipped to the end of the day)."""
    end = min(hour + K / 12.0, 24.0 - 1e-9)
    return min(int(end * windows / 24.0), windows - 1)


@dataclass
class Horizons:
    """A scenario's padded horizons at every step, as tensors for the layer and the plant."""

    x0: torch.Tensor  # [B, 5]
    w: torch.Tensor  # [B, N, 6] realised exogenous inputs
    stages: phy.Stage  # charged price and limit [B, N], band [N], weights
    hw: torch.Tensor  # [N, B, K, 6] forecast windows
    hprice: torch.Tensor  # [N, B, K] forecast price (>= 0)
    hlo: torch.Tensor  # [N, K]
    hhi: torch.Tensor
    hlimit: torch.Tensor | None  # [N, B, K]
    lbu: torch.Tensor  # [N, K, 6]
    ubu: torch.Tensor
    j: list[int]  # terminal window per step

    def days(self, idx: np.ndarray) -> Horizons:
        i = torch.as_tensor(idx)
        pick = {"x0": self.x0[i], "w": self.w[i], "hw": self.hw[:, i], "hprice": self.hprice[:, i],
                "stages": self.stages.days(i),
                "hlimit": None if self.hlimit is None else self.hlimit[:, i]}
        return Horizons(**{**self.__dict__, **pick})


def horizons(scenario: Scenario, building: phy.Building, K: int, windows: int) -> Horizons:
    """Tabulate what each step's problem sees, from the same observations the controller gets."""
    B, N = scenario.n_days, scenario.n_steps
    x, u = np.zeros((B, N_ZONES)), np.tile(building.u_min_power, (B, 1))
    rows = []
    for t in range(N):
        obs = scenario.observe(building, t, x, u, K)
        p = padded(obs, K)
        lbu, ubu = window(obs, 0, K, p).action_bounds(building)  # the same for every day
        rows.append((p, lbu, ubu, terminal_window(obs.hour, K, windows)))

    def t64(a: Any) -> torch.Tensor:
        return torch.as_tensor(np.asarray(a), dtype=torch.float64)

    return Horizons(
        x0=t64(building.state_from_temps(scenario.T0)), w=t64(scenario.w), stages=scenario.stages.map(t64),
        hw=t64([r[0]["w"] for r in rows]), hprice=t64([np.maximum(r[0]["price"], 0.0) for r in rows]),
        hlo=t64([r[0]["lo"] for r in rows]), hhi=t64([r[0]["hi"] for r in rows]),
        hlimit=None if scenario.limit is None else t64([r[0]["limit"] for r in rows]),
        lbu=t64([r[1] for r in rows]), ubu=t64([r[2] for r in rows]), j=[r[3] for r in rows],
    )


@dataclass
class MPCCL(MPCC):
    """MPC-C plus a learned, time-windowed terminal cost."""

    learner = True
    order, colour = 6, "C6"

    #: The trainer settings this learner reads (checked before any work starts).
    trainer_schema: ClassVar[type] = MPCCLTrainer

    #: K of training (the experiment's lookahead); ``horizon`` overrides it like for MPC-C.
    lookahead: int = 12
    windows: int = 24
    form: str = "linear"
    trainer: Mapping[str, Any] = field(default_factory=dict)
    #: A run id: load its best checkpoint and skip training.
    checkpoint: str | None = None
    seed: int = 0
    progress: bool = True
    name: str = "mpccl"
    history: list[dict[str, float]] = field(default_factory=list, init=False, repr=False)

    def __post_init__(self) -> None:
        if self.form not in ("linear", "quadratic"):
            raise ValueError(f"controller.form={self.form!r}: expected linear or quadratic")
        if self.windows < 1:
            raise ValueError(f"controller.windows={self.windows}: must be >= 1")
        self.cfg = training.trainer_config(self.trainer, MPCCLTrainer)
        if int(self.cfg["replan_every"]) < 1:
            raise ValueError(f"trainer.replan_every={self.cfg['replan_every']}: must be >= 1")
        torch.manual_seed(self.seed)
        self.theta = torch.zeros(self.windows, N_ZONES, dtype=torch.float64, requires_grad=True)
        # q = softplus(q_raw) >= 0 keeps the quadratic form convex; starts near 0.
        self.q_raw = torch.full((self.windows, N_ZONES), -6.0, dtype=torch.float64, requires_grad=True)
        params = [self.theta] + ([self.q_raw] if self.form == "quadratic" else [])
        self.optimizer = torch.optim.Adam(params, lr=float(self.cfg["lr"]))
        self._layers: dict[tuple, Any] = {}

    # --- the planner, as MPC-C with the terminal cost of the horizon's end window
    @property
    def terminal_form(self) -> str:  # type: ignore[override]
        return self.form

    def terminal(self, j: int) -> tuple[np.ndarray, np.ndarray | None]:
        theta = self.theta[j].detach().numpy()
        q = torch.nn.functional.softplus(self.q_raw[j]).detach().numpy() if self.form == "quadratic" else None
        return theta, q

    def solve(self, win: Window, warm: Plan | None) -> tuple[Plan | None, dict[str, Any]]:
        cvx = self.convex_problem(win)
        theta, q = self.terminal(terminal_window(win.hour, win.K, self.windows))
        values = cvx.values(win, self.building, theta=theta, q=q)
        return solve_convex(cvx, values, self.solver, self.solver_options, warm is not None,
                            memory=self.day_memory(win))

    # --- training through the layer
    def layer(self, K: int, has_limit: bool, weights: phy.Weights) -> tuple[Any, list[str]]:
        key = (K, has_limit, weights)
        if key not in self._layers:
            from cvxpylayers.torch import CvxpyLayer

            cvx = build_convex_problem(self.building, K, has_limit, weights, terminal=self.form)
            names = list(cvx.params)
            # diffcp solves the batch and differentiates it; layer_solver is its cone solver.
            layer = CvxpyLayer(cvx.problem, parameters=[cvx.params[n] for n in names], variables=[cvx.U],
                               solver="DIFFCP", solver_args={"solve_method": self.cfg["layer_solver"]})
            self._layers[key] = (layer, names)
        return self._layers[key]

    def derivative_args(self) -> dict[str, Any]:
        """diffcp's derivative settings (only applied, and only accepted, when a gradient is taken).

        ``lpgd`` (default) differentiates by two extra solves of the problem with its
        objective tilted by ``+-tau`` times the incoming gradient: far cheaper per layer
        call than ``dense``, which factors a dense matrix of the whole KKT system, and it
        agrees with finite differences as well.
        """
        mode = str(self.cfg["derivative"])
        if not mode.startswith("lpgd"):
            return {"mode": mode}
        return {"mode": mode, "derivative_kwargs": {"tau": float(self.cfg["lpgd_tau"]), "rho": 0.0}}

    def rollout(self, h: Horizons, chunk_done: Any = None, offset: int = 0, replan_every: int = 1) -> torch.Tensor:
        """Daily realised costs ``[B]`` of the closed loop through the layer and the exact torch plant.

        ``chunk_done(partial_cost)`` is called every ``tbptt`` steps, the first after
        ``tbptt - offset`` (then the state is detached).  A random ``offset`` per batch moves
        the cuts around the clock, so no time of day always loses the gradient of what follows it.
        ``replan_every`` > 1 solves the layer every that many steps and applies the plan's next
        actions in between (a new plan at every cut too, whose graph the update frees).
        """
        b, ops = self.building, get_ops("torch")
        K = h.hw.shape[2]
        layer, names = self.layer(K, h.hlimit is not None, h.stages.weights)
        lb, ub = (torch.as_tensor(v, dtype=torch.float64) for v in (b.lb, b.ub))
        x = h.x0
        u_prev = torch.as_tensor(b.u_min_power, dtype=torch.float64).expand(x.shape[0], -1)
        total = torch.zeros(x.shape[0], dtype=torch.float64)
        chunk = torch.zeros_like(total)
        tbptt = self.cfg["tbptt"]
        args = self.derivative_args() if torch.is_grad_enabled() else {}
        held = 0  # steps since the plan U was solved
        for t in range(h.w.shape[1]):
            T = phy.temps(b, x, ops)
            if held == 0:
                F, G, c, g, hh = phy.linear_coefficients(b, u_prev, T, h.hw[t], ops)
                vals = {"x0": x, "F": sparse_values(F, b, "F"), "G": sparse_values(G, b, "G"), "c": c, "g": g,
                        "h": hh, "price": h.hprice[t], "lo": h.hlo[t],
                        "hi": h.hhi[t], "lbu": h.lbu[t], "ubu": h.ubu[t], "theta": self.theta[h.j[t]],
                        "limit": None if h.hlimit is None else h.hlimit[t],
                        "q": torch.nn.functional.softplus(self.q_raw[h.j[t]])}
                (U,) = layer(*[vals[n] for n in names], solver_args=args)
            u = torch.maximum(torch.minimum(U[:, held], ub), lb)
            held = (held + 1) % replan_every
            x_next, terms = phy.plant_step(b, x, u, h.w[:, t], h.stages.at(t), ops, T=T)
            chunk = chunk + terms["cost"]
            x, u_prev = x_next, u
            if chunk_done is not None and tbptt and (t + 1 + offset) % int(tbptt) == 0:
                chunk_done(chunk)
                total, chunk = total + chunk.detach(), torch.zeros_like(total)
                x, u_prev, held = x.detach(), u_prev.detach(), 0
        if chunk_done is not None and (not tbptt or (h.w.shape[1] + offset) % int(tbptt)):
            chunk_done(chunk)
        return total + (chunk.detach() if chunk_done is not None else chunk)

    def fit(self, train: Scenario, tracker: Any = None, val: Scenario | None = None) -> None:
        """Adam on the realised mean daily cost (eq. 11), batches of days drawn without replacement."""
        if self.checkpoint:
            self.load(training.download(self.checkpoint, "best.pt"))
            log.info("MPC-CL: loaded the best checkpoint of run %s; no training", self.checkpoint)
            return
        K = self.horizon or self.lookahead
        replan = min(int(self.cfg["replan_every"]), K)  # a plan is K steps long
        data = horizons(train, self.building, K, self.windows)
        val_data = None if val is None else horizons(val, self.building, K, self.windows)
        B, bs = train.n_days, min(int(self.cfg["batch_days"]), train.n_days)

        def update(partial: torch.Tensor) -> None:
            self.optimizer.zero_grad()
            partial.mean().backward()
            self.optimizer.step()

        def epoch_fn(epoch: int, rng: np.random.Generator) -> list[float]:
            order, costs = rng.permutation(B), []
            for i in range(0, B, bs):
                offset = int(rng.integers(int(self.cfg["tbptt"]))) if self.cfg["tbptt"] else 0
                costs.extend(self.rollout(data.days(order[i:i + bs]), update, offset, replan).tolist())
            return costs

        def val_fn() -> float:
            with torch.no_grad():
                return float(self.rollout(val_data).mean())

        training.train(self, epoch_fn, val_fn if val_data is not None else None, self.cfg, tracker, self.seed,
                       self.progress, "MPC-CL epochs")

    def state(self, epoch: int, episodes: int) -> dict[str, Any]:
        return {"theta": self.theta.detach().clone(), "q_raw": self.q_raw.detach().clone(),
                "optimizer": self.optimizer.state_dict(), "epoch": epoch, "episodes": episodes,
                "history": self.history, "windows": self.windows, "form": self.form}

    def load(self, ckpt: Mapping[str, Any]) -> tuple[int, int]:
        if ckpt.get("windows") != self.windows or ckpt.get("form") != self.form:
            raise ValueError(f"checkpoint has windows={ckpt.get('windows')}, form={ckpt.get('form')}; this "
                             f"controller has windows={self.windows}, form={self.form}")
        with torch.no_grad():
            self.theta.copy_(ckpt["theta"])
            self.q_raw.copy_(ckpt["q_raw"])
        self.optimizer.load_state_dict(ckpt["optimizer"])
        self.history = list(ckpt.get("history", []))
        return int(ckpt["epoch"]), int(ckpt["episodes"])
