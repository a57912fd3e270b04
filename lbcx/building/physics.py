"""The building, written once: bilinear dynamics, HVAC power and stage cost.

Every controller and the simulator call these functions; none re-derives the
physics.  The reduced-order model (ROM) is the one published with the paper
(``models.p``, see ``../shared/data/nrel-lbc/SOURCE.md``):

* state ``x`` with zone temperatures ``T_z = C_z x_z + mean_output_z``;
* ``x_z(t+1) = A_z x_z(t) + B[0,z] (T_oa - T_z) + B[1,z] m_z (T_s - T_z)
  + B[2,z] (T_nbr(z) - T_z) + B[3,z] Q_z``;
* ``P = (1/COP) sum(m) max(T_oa - T_s, 0) + k1 sum(m)^3 + k2`` in kW;
* stage cost (paper eq. 3-4, plus the PC penalty of section 5.1.1)
  ``c_t = lambda_t P_t tau + mu sum_z dev(T_z(t))^2 + nu max(P_t - limit_t, 0)^2``,
  where ``dev`` is the distance of ``T_z`` outside the comfort band; a :class:`Stage` holds
  ``lambda_t``, the band, ``limit_t`` and the :class:`Weights` ``mu``, ``nu``.

Arrays: actions ``u = [m_1..m_5, T_supply]`` and exogenous inputs
``w = [T_oa, Q_1..Q_5]`` (kW) on the last axis.  Each function takes an
:class:`~lbcx.building.backends.Ops` to stay backend-agnostic.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any

import numpy as np

from lbcx.building.backends import NUMPY, Ops

N_ZONES = 5
N_ACTIONS = N_ZONES + 1
N_EXO = N_ZONES + 1
ACTION_NAMES = ("m_1", "m_2", "m_3", "m_4", "m_5", "T_supply")
EXO_NAMES = ("T_oa", "Q_solar_1", "Q_solar_2", "Q_solar_3", "Q_solar_4", "Q_solar_5")
#: The parts of a stage cost (:func:`cost_terms`); ``pc_cost`` only under a power limit.
COST_TERMS = ("energy_cost", "comfort_cost", "pc_cost", "cost")


def _width(v: Any) -> int:
    """Entries of a parameter vector: its last axis (an ensemble's coefficients are ``[n, 5]`` arrays)."""
    shape = np.shape(v)
    return int(shape[-1]) if shape else 0


def _floats(a: Any) -> tuple[float, ...]:
    return tuple(float(v) for v in np.asarray(a, dtype=float).ravel())


@dataclass(frozen=True)
class Building:
    """Parameters of the five-zone ROM and its HVAC box (paper Table 1).

    Stored as tuples of Python floats: they multiply numpy arrays, torch
    tensors and casadi symbols alike without dtype surprises, and keep the
    dataclass hashable so solvers can be cached per building.  A training
    ensemble (:func:`lbcx.plants.rom.draw`) holds ``A`` and the rows of ``B`` as
    ``[n, 5]`` tensors instead, one building per day of a batch: the same
    functions then step ``n`` different buildings at once.
    """

    A: tuple[float, ...]
    B: tuple[tuple[float, ...], ...]  # 4 feature rows x 5 zones
    C: tuple[float, ...]
    mean_output: tuple[float, ...]
    neighbor: tuple[int, ...]
    inv_cop: float
    k1: float
    k2: float
    dt_h: float = 1.0 / 12.0
    u_min: tuple[float, ...] = (0.22, 0.22, 0.22, 0.22, 0.32, 10.0)
    u_max: tuple[float, ...] = (2.2, 2.2, 2.2, 2.2, 3.2, 16.0)
    comfort_penalty: float = 10.0
    T_init: tuple[float, ...] = field(default=(26.0,) * N_ZONES)

    def __post_init__(self) -> None:
        for name, value, n in (("A", self.A, 5), ("C", self.C, 5), ("mean_output", self.mean_output, 5),
                               ("neighbor", self.neighbor, 5), ("u_min", self.u_min, 6),
                               ("u_max", self.u_max, 6), ("T_init", self.T_init, 5)):
            if _width(value) != n:
                raise ValueError(f"building.{name} must have {n} entries, got {_width(value)}")
        if len(self.B) != 4 or any(_width(r) != N_ZONES for r in self.B):
            raise ValueError("building.B must be 4x5 (feature rows x zones)")
        bad = [ACTION_NAMES[i] for i in range(N_ACTIONS) if self.u_min[i] > self.u_max[i]]
        if bad:
            raise ValueError(f"building bounds: u_min > u_max for {', '.join(bad)}")
        if any(not 0 <= n < N_ZONES for n in self.neighbor):
            raise ValueError("building.neighbor indices must be zone indices 0..4")
        if not self.comfort_penalty >= 0:  # a negative weight rewards discomfort (and unbounds OPT)
            raise ValueError(f"building.comfort_penalty={self.comfort_penalty}: must be >= 0")

    @classmethod
    def from_model(cls, model: dict, **overrides: Any) -> Building:
        """Build from the upstream ``models.p`` dict (already validated)."""
        inv_cop, k1, k2 = _floats(model["hvac_parameters"])
        B = np.asarray(model["B"], dtype=float)
        kw: dict[str, Any] = dict(
            A=_floats(model["A"]),
            B=tuple(_floats(row) for row in B),
            C=_floats(model["C"]),
            mean_output=_floats(model["mean_output"]),
            neighbor=tuple(int(v) for v in np.asarray(model["u_neighbor"]).ravel()),
            inv_cop=inv_cop,
            k1=k1,
            k2=k2,
            dt_h=float(model["delta_t"]),
        )
        for key, value in overrides.items():
            kw[key] = value if np.isscalar(value) else _floats(value)
        return cls(**kw)

    # Convenience arrays (numpy) for simulators and solvers.
    @property
    def lb(self) -> np.ndarray:
        return np.array(self.u_min)

    @property
    def ub(self) -> np.ndarray:
        return np.array(self.u_max)

    @property
    def u_min_power(self) -> np.ndarray:
        """Minimum-power action: minimum flows, warmest supply air."""
        return np.array((*self.u_min[:N_ZONES], self.u_max[N_ZONES]))

    def state_from_temps(self, T: np.ndarray) -> np.ndarray:
        return (np.asarray(T, dtype=float) - np.array(self.mean_output)) / np.array(self.C)


def temps(b: Building, x: Any, ops: Ops = NUMPY) -> Any:
    """Zone temperatures ``T = C x + mean_output``, shaped like ``x``."""
    return ops.shift(ops.scale(x, b.C), b.mean_output)


def _update(b: Building, x: Any, w: Any, T: Any, cooling: Any, ops: Ops) -> Any:
    """``x' = A x + B^T features`` for all zones at once, with the cooling feature given by the caller."""
    t_oa = ops.cols(w, 0, 1)
    return (ops.scale(x, b.A)
            + ops.scale(t_oa - T, b.B[0])
            + ops.scale(cooling, b.B[1])
            + ops.scale(ops.take(T, b.neighbor) - T, b.B[2])
            + ops.scale(ops.cols(w, 1, 1 + N_ZONES), b.B[3]))


def step(b: Building, x: Any, u: Any, w: Any, ops: Ops = NUMPY, T: Any = None) -> Any:
    """Exact bilinear ROM: the next state from state, action and exogenous input (``T``: the zone
    temperatures of ``x`` when the caller has them)."""
    T = temps(b, x, ops) if T is None else T
    cooling = ops.cols(u, 0, N_ZONES) * (ops.cols(u, N_ZONES, N_ACTIONS) - T)
    return _update(b, x, w, T, cooling, ops)


def total_flow(u: Any, ops: Ops = NUMPY) -> Any:
    """``sum(m)``, the supply air flow of all zones (kg/s)."""
    return ops.sum(ops.cols(u, 0, N_ZONES))


def fan_power(b: Building, m: Any) -> Any:
    """Fan power ``k1 m^3 + k2`` in kW of the total flow ``m = total_flow(u)`` (paper eq. 2), the same
    in the exact model and the twin.  It takes the flow, not the action, because :func:`power`
    needs the flow for the chiller too (a casadi graph would otherwise hold the sum twice)."""
    return b.k1 * m**3 + b.k2


def power(b: Building, u: Any, w: Any, ops: Ops = NUMPY) -> tuple[Any, Any, Any]:
    """HVAC power in kW: ``(P_chiller, P_fan, P_total)``.

    The chiller term keeps the upstream ``max(T_oa - T_supply, 0)``: supply air
    warmer than outdoor air costs no chiller power.
    """
    m = total_flow(u, ops)
    p_ch = b.inv_cop * m * ops.relu(ops.col(w, 0) - ops.col(u, N_ZONES))
    p_fan = fan_power(b, m)
    return p_ch, p_fan, p_ch + p_fan


def band_deviation(T: Any, lo: Any, hi: Any, ops: Ops = NUMPY) -> Any:
    """Distance outside ``[lo, hi]``: ``max(lo - T, 0) + max(T - hi, 0)`` (paper eq. 4, unsquared)."""
    return ops.relu(lo - T) + ops.relu(T - hi)


def outside_sq(v: Any, lo: Any, hi: Any, ops: Ops = NUMPY) -> Any:
    """Squared distance of ``v`` outside ``[lo, hi]``; ``lo``/``hi`` ``None`` leave that side open.

    The comfort term (``T`` outside the band) and the PC penalty (``P`` above the
    limit) are both of this form.  It is ``min_{lo <= y <= hi} (v - y)^2``, which
    lets a nonlinear solver replace the kinked ``max(., 0)^2`` by a smooth
    square and one bounded variable ``y`` (``ops.sqdist``), exactly.
    """
    if ops.sqdist is not None:
        return ops.sqdist(v, lo, hi)
    if lo is not None and hi is not None:
        return band_deviation(v, lo, hi, ops) ** 2
    return ops.relu(lo - v) ** 2 if lo is not None else ops.relu(v - hi) ** 2


@dataclass(frozen=True)
class Weights:
    """The two penalty weights of the stage cost: comfort ``mu`` (per K^2) and PC power ``nu`` (per kW^2).

    ``mu`` is the building's (``building.comfort_penalty``), ``nu`` the program's; they travel
    together from the scenario to every solver and loop, and key the solvers' caches (hashable).
    """

    mu: float
    nu: float


@dataclass(frozen=True)
class Stage:
    """What a step's cost needs besides state, action and weather: price, comfort band, power limit, weights.

    Fields are numbers, numpy arrays, torch tensors or solver symbols alike.  A whole day's record
    (``price``/``limit`` ``[B, N]``, ``lo``/``hi`` ``[N]``) gives step ``t``'s with :meth:`at`.
    ``limit=None`` means no power limit (TOU, RTP).
    """

    price: Any
    lo: Any
    hi: Any
    weights: Weights
    limit: Any = None

    def at(self, t: int | slice) -> Stage:
        """Step ``t`` of a day's record: ``price[:, t]``, ``lo[t]``, ``hi[t]``, ``limit[:, t]`` (a
        slice of steps gives those steps' record)."""
        return Stage(self.price[:, t], self.lo[t], self.hi[t], self.weights,
                     None if self.limit is None else self.limit[:, t])

    def days(self, idx: Any) -> Stage:
        """The record of days ``idx`` (the first axis of ``price`` and ``limit``)."""
        return Stage(self.price[idx], self.lo, self.hi, self.weights, None if self.limit is None else self.limit[idx])

    def map(self, fn: Any) -> Stage:
        """The record with ``fn`` applied to each array (e.g. to make torch tensors of it)."""
        return Stage(fn(self.price), fn(self.lo), fn(self.hi), self.weights,
                     None if self.limit is None else fn(self.limit))


def cost_terms(b: Building, x: Any, u: Any, w: Any, stage: Stage, ops: Ops = NUMPY,
               p_total: Any = None, T: Any = None) -> dict[str, Any]:
    """Stage cost of step t and its parts (paper eq. 3-4 and the PC penalty), from the model's state.

    ``x`` is the state at the start of the step (the comfort term charges
    ``T(t)``, as in eq. 3 and the loss of eq. 11); ``u`` the applied action.
    ``p_total`` lets the convex twin pass its own power; by default the exact power is used.  ``T``: the
    zone temperatures of ``x`` when the caller has them.  The charge itself is :func:`charged`.
    """
    if p_total is None:
        p_total = power(b, u, w, ops)[2]
    T = temps(b, x, ops) if T is None else T
    return charged(b.dt_h, T, p_total, stage, ops)


def charged(dt_h: float, T: Any, p_total: Any, stage: Stage, ops: Ops = NUMPY) -> dict[str, Any]:
    """What a step costs: energy at the stage's price for ``p_total`` kW over ``dt_h`` hours, the comfort
    penalty on the zone temperatures ``T`` outside the band, the PC penalty on power above the limit, and
    their sum (``cost``).  Written once for every model and plant (the closed loop charges a plant's
    metered power with it)."""
    energy = stage.price * p_total * dt_h
    lo, hi = stage.lo, stage.hi
    if not isinstance(lo, (int, float)):
        lo, hi = ops.expand(lo), ops.expand(hi)  # one band value per batch entry: broadcast over zones
    comfort = stage.weights.mu * ops.sum(outside_sq(T, lo, hi, ops))
    terms = {"energy_cost": energy, "comfort_cost": comfort}
    if stage.limit is not None:
        terms["pc_cost"] = stage.weights.nu * outside_sq(p_total, None, stage.limit, ops)
    terms["cost"] = energy + comfort if stage.limit is None else energy + comfort + terms["pc_cost"]
    return terms


def stage_cost(b: Building, x: Any, u: Any, w: Any, stage: Stage, ops: Ops = NUMPY) -> Any:
    """Total stage cost ``c(x_t, u_t, w_t)``; see :func:`cost_terms`."""
    return cost_terms(b, x, u, w, stage, ops)["cost"]


def plant_step(b: Building, x: Any, u: Any, w: Any, stage: Stage, ops: Ops = NUMPY,
               T: Any = None) -> tuple[Any, dict[str, Any]]:
    """Apply ``u`` to the model for one step: the next state, and the step's power and cost terms.

    The one step of every rollout on a model: the Gymnasium environment and the
    learners' differentiable rollouts (numpy or torch, batched over days on the
    first axis); the ROM plant (:class:`lbcx.plants.rom.RomPlant`) steps the same
    :func:`step` and :func:`power`, and the closed loop charges them with :func:`charged`.
    The terms are :func:`cost_terms`' plus ``p_chiller``, ``p_fan`` and ``p_total`` (kW).  The zone
    temperatures are computed once (or taken from ``T``) for the dynamics and the comfort cost alike.
    """
    T = temps(b, x, ops) if T is None else T
    p_ch, p_fan, p_tot = power(b, u, w, ops)
    terms = cost_terms(b, x, u, w, stage, ops, p_total=p_tot, T=T)
    return step(b, x, u, w, ops, T=T), {"p_chiller": p_ch, "p_fan": p_fan, "p_total": p_tot, **terms}


# --- the convex twin (paper section 3.3) ------------------------------------

def step_linearized(b: Building, x: Any, u: Any, w: Any, u_bar: Any, T_bar: Any, ops: Ops = NUMPY) -> Any:
    """Dynamics with ``m_z (T_s - T_z)`` linearised around ``(u_bar, T_bar)``.

    First-order Taylor expansion of the bilinear cooling term around the
    operating point (previous action ``u_bar``, current temperatures
    ``T_bar``); the rest of the model is already affine.  Equals
    :func:`step` at ``u = u_bar, T = T_bar``.
    """
    T = temps(b, x, ops)
    m, t_s = ops.cols(u, 0, N_ZONES), ops.cols(u, N_ZONES, N_ACTIONS)
    m_bar, ts_bar = ops.cols(u_bar, 0, N_ZONES), ops.cols(u_bar, N_ZONES, N_ACTIONS)
    cooling = (ts_bar - T_bar) * m + m_bar * (t_s - ts_bar) - m_bar * (T - T_bar)
    return _update(b, x, w, T, cooling, ops)


def chiller_load_linearized(b: Building, u: Any, w: Any, u_bar: Any, ops: Ops = NUMPY) -> Any:
    """The bilinear chiller load ``sum(m) (T_oa - T_s)`` linearised around ``u_bar`` (before max(., 0))."""
    m = total_flow(u, ops)
    m_bar = total_flow(u_bar, ops)
    ts_bar = ops.col(u_bar, N_ZONES)
    return m * (ops.col(w, 0) - ts_bar) - m_bar * (ops.col(u, N_ZONES) - ts_bar)


def power_linearized(b: Building, u: Any, w: Any, u_bar: Any, ops: Ops = NUMPY,
                     load: Any = None, fan: Any = None) -> tuple[Any, Any, Any]:
    """Power with the bilinear ``sum(m) (T_oa - T_s)`` linearised around ``u_bar``.

    ``P_ch = (1/COP) max(m (T_oa - Ts_bar) - m_bar (T_s - Ts_bar), 0)`` is
    convex (max of an affine function); the fan term ``k1 m^3 + k2`` is already
    convex for ``m >= 0`` and stays exact.  Equals :func:`power` at ``u_bar``
    (because ``m_bar >= 0``).  ``load`` passes the linearised chiller load in a
    solver's own form (the affine coefficients of :func:`linear_coefficients`);
    by default it is :func:`chiller_load_linearized`.  ``fan`` likewise passes
    the fan power in a solver's own form (an epigraph variable of
    :func:`fan_power`); by default it is :func:`fan_power`.
    """
    if load is None:
        load = chiller_load_linearized(b, u, w, u_bar, ops)
    p_ch = b.inv_cop * ops.relu(load)
    p_fan = fan_power(b, total_flow(u, ops)) if fan is None else fan
    return p_ch, p_fan, p_ch + p_fan


def linear_coefficients(b: Building, u_bar: Any, T_bar: Any, w: Any,
                        ops: Ops = NUMPY) -> tuple[Any, Any, Any, Any, Any]:
    """Affine coefficients of the convex twin around ``(u_bar, T_bar)`` over stages ``w [..., K, 6]``.

    ``x' = F x + G u + c_k`` (:func:`step_linearized`) and chiller load
    ``g_k . u + h_k`` (:func:`chiller_load_linearized`).  Both are affine in
    ``(x, u)``, so evaluating them at the origin and the unit vectors gives
    their coefficients exactly: a convex solver then plans on the very same
    twin, written once here, with the coefficients as its (DPP) parameters.
    numpy or torch (differentiable in ``u_bar``, ``T_bar``, ``w``; leading batch axes allowed).
    Returns ``F [..., 5, 5], G [..., 5, 6], c [..., K, 5], g [..., K, 6], h [..., K]``.
    """
    n = N_ZONES + N_ACTIONS
    basis = np.vstack([np.zeros(n), np.eye(n)])  # [12, 11]: the origin and the unit vectors
    lead = len(getattr(w, "shape", ())) - 1  # batch axes + the stage axis of w
    pts = ops.asarray(w, basis.reshape((n + 1,) + (1,) * lead + (n,)))
    xs, us = pts[..., :N_ZONES], pts[..., N_ZONES:]
    ub, tb = u_bar[..., None, :], T_bar[..., None, :]  # broadcast over the stage axis
    nxt = step_linearized(b, xs, us, w, ub, tb, ops)  # [12, ..., K, 5]
    c = nxt[0]
    F = _swap(nxt[1:1 + N_ZONES, ..., 0, :] - c[..., 0, :])  # [..., 5 (out), 5 (in)]
    G = _swap(nxt[1 + N_ZONES:, ..., 0, :] - c[..., 0, :])
    load = chiller_load_linearized(b, us, w, ub, ops) + 0 * ops.col(w, 0)  # broadcast to [12, ..., K]
    h = load[0]
    g = _swap(load[1 + N_ZONES:] - h)  # [..., K, 6]
    return F, G, c, g, h


@lru_cache(maxsize=8)
def linear_pattern(b: Building) -> tuple[tuple[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]:
    """Where :func:`linear_coefficients`' ``F`` and ``G`` can be nonzero: ``(rows, cols)`` of each.

    A zone's next state depends on its own and its neighbour's temperature, its
    own flow and the supply temperature, so ``F`` and ``G`` have two nonzeros
    per row of their 25 and 30 entries.  A solver that is told so builds a far
    sparser problem (MPC-C's KKT system).  The pattern is read off the physics
    itself rather than restated: an entry whose input does not reach its output
    is computed from bitwise the same numbers at the origin and at the unit
    vector, so it is exactly 0.0 at every operating point; the union over a few
    random points catches every entry that is not.  The points do not come from
    the action box: a flow pinned at 0 there would hide its zone's supply entry.
    """
    rng = np.random.default_rng(0)
    lo = np.r_[np.full(N_ZONES, 0.1), 5.0]  # flows (kg/s), supply temperature (C)
    hi = np.r_[np.full(N_ZONES, 5.0), 20.0]
    nz_F = np.zeros((N_ZONES, N_ZONES), dtype=bool)
    nz_G = np.zeros((N_ZONES, N_ACTIONS), dtype=bool)
    for _ in range(3):
        F, G, *_ = linear_coefficients(b, rng.uniform(lo, hi), rng.uniform(18.0, 30.0, N_ZONES),
                                       rng.uniform(0.0, 40.0, (1, N_EXO)))
        nz_F |= F != 0.0
        nz_G |= G != 0.0
    return np.nonzero(nz_F), np.nonzero(nz_G)


def _swap(a: Any) -> Any:
    """Move the leading (basis) axis last: ``[j, ..., i] -> [..., i, j]``."""
    nd = len(a.shape)
    order = (*range(1, nd), 0)
    return a.permute(*order) if hasattr(a, "permute") else np.transpose(a, order)
