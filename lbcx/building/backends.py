"""The few operations that differ between numpy, torch and casadi.

The physics in :mod:`lbcx.building.physics` is written with plain arithmetic
on zone vectors, so the same function builds a numpy array, a batched and
differentiable torch tensor, a casadi expression graph or (for the convex
twin's cost) a cvxpy expression.  Only feature slicing, products with
constant vectors, sums over zones and ``max(., 0)`` need a backend-specific
spelling, and they live here.  Layout conventions: numpy/torch arrays carry the feature on the
last axis (``[..., 5]`` states, ``[..., 6]`` actions/exogenous inputs); casadi
symbols are column vectors (``5x1``, ``6x1``).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np


@dataclass(frozen=True)
class Ops:
    """Backend operations used by the physics (feature axis = last axis, or casadi's rows)."""

    name: str
    col: Callable[[Any, int], Any]  # one feature, axis dropped: a[..., i]
    cols: Callable[[Any, int, int], Any]  # a feature range, axis kept: a[..., i:j]
    take: Callable[[Any, Sequence[int]], Any]  # features by index: a[..., idx]
    sum: Callable[[Any], Any]  # sum over the feature axis (dropped)
    scale: Callable[[Any, Sequence[float]], Any]  # elementwise times a constant feature vector
    shift: Callable[[Any, Sequence[float]], Any]  # elementwise plus a constant feature vector
    relu: Callable[[Any], Any]
    expand: Callable[[Any], Any]  # per-batch values -> broadcastable over features: a[..., None]
    asarray: Callable[[Any, Any], Any] = lambda like, v: np.asarray(v, dtype=float)  # a constant like ``like``
    #: Squared distance of ``v`` outside ``[lo, hi]`` (``None``: that side unbounded).  ``None`` here
    #: means the plain ``max(., 0)`` form of :func:`lbcx.building.physics.outside_sq`; an optimiser
    #: may supply an exact smooth reformulation instead (see :mod:`lbcx.controllers.opt`).
    sqdist: Callable[[Any, Any, Any], Any] | None = None


NUMPY = Ops(
    name="numpy",
    col=lambda a, i: a[..., i],
    cols=lambda a, i, j: a[..., i:j],
    take=lambda a, idx: a[..., list(idx)],
    sum=lambda a: np.sum(a, axis=-1),
    scale=lambda a, c: a * np.asarray(c),
    shift=lambda a, c: a + np.asarray(c),
    relu=lambda a: np.maximum(a, 0.0),
    expand=lambda a: np.asarray(a)[..., None],
)


def _torch_ops() -> Ops:
    import torch

    # The building's constants as tensors, made once per dtype and device.  Under torch.compile they are
    # constants of the graph instead: no cache to read, and none for the compiled code to guard on.
    made: dict[tuple[Any, ...], Any] = {}

    def cached(key: tuple[Any, ...], make: Callable[[], Any]) -> Any:
        if torch.compiler.is_compiling():
            return make()
        if key not in made:
            made[key] = make()
        return made[key]

    def const(a: Any, c: Sequence[float]) -> Any:
        def make() -> Any:
            return torch.as_tensor(c, dtype=a.dtype, device=a.device)

        if not isinstance(c, tuple):  # not one of the building's (immutable) constants
            return make()
        return cached((c, a.dtype, a.device), make)

    def take(a: Any, idx: Sequence[int]) -> Any:
        # The same indexing as with the list, its tensor made once.
        key = tuple(idx)
        return a[..., cached((key, "index", a.device), lambda: torch.as_tensor(key, dtype=torch.long, device=a.device))]

    return Ops(
        name="torch",
        col=lambda a, i: a[..., i],
        cols=lambda a, i, j: a[..., i:j],
        take=take,
        sum=lambda a: a.sum(dim=-1),
        scale=lambda a, c: a * const(a, c),
        shift=lambda a, c: a + const(a, c),
        relu=torch.relu,
        expand=lambda a: a[..., None],
        asarray=const,
    )


def _casadi_ops() -> Ops:
    import casadi as ca

    return Ops(
        name="casadi",
        col=lambda a, i: a[i],
        cols=lambda a, i, j: a[i:j],
        take=lambda a, idx: a[list(idx)],
        sum=ca.sum1,
        scale=lambda a, c: a * ca.DM(list(c)),
        shift=lambda a, c: a + ca.DM(list(c)),
        relu=lambda a: ca.fmax(a, 0.0),
        expand=lambda a: a,
    )


def _cvxpy_ops() -> Ops:
    # Per-stage use: one stage's 1-D expressions (MPC-C), so the feature axis is the only axis.
    import cvxpy as cp

    return Ops(
        name="cvxpy",
        col=lambda a, i: a[i],
        cols=lambda a, i, j: a[i:j],
        take=lambda a, idx: a[list(idx)],
        sum=cp.sum,
        scale=lambda a, c: cp.multiply(np.asarray(c), a),
        shift=lambda a, c: a + np.asarray(c),
        # max(a, 0) is a itself when cvxpy knows a >= 0 (an epigraph variable): affine stays affine.
        relu=lambda a: a if a.is_nonneg() else cp.pos(a),
        expand=lambda a: a,
    )


_LAZY: dict[str, Callable[[], Ops]] = {"torch": _torch_ops, "casadi": _casadi_ops, "cvxpy": _cvxpy_ops}
_CACHE: dict[str, Ops] = {"numpy": NUMPY}


def get_ops(name: str) -> Ops:
    """Return the :class:`Ops` of backend ``name`` (numpy, torch or casadi).

    torch, casadi and cvxpy are imported on first use so that numpy-only users
    pay nothing for them.
    """
    if name not in _CACHE:
        if name not in _LAZY:
            raise ValueError(f"unknown backend {name!r}; expected one of numpy, torch, casadi, cvxpy")
        _CACHE[name] = _LAZY[name]()
    return _CACHE[name]
