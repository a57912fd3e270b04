"""The few operations that differ between numpy, torch and casadi.

The physics in :mod:`lbcx.building.physics` is written with plain arithmetic
on per-zone columns, so the same function builds a numpy array, a batched and
differentiable torch tensor, or a casadi expression graph.  Only column
access, stacking and ``max(., 0)`` need a backend-specific spelling, and they
live here.  Layout conventions: numpy/torch arrays carry the feature on the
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
    """Backend operations used by the physics."""

    name: str
    col: Callable[[Any, int], Any]
    stack: Callable[[Sequence[Any]], Any]
    relu: Callable[[Any], Any]


NUMPY = Ops(
    name="numpy",
    col=lambda a, i: a[..., i],
    stack=lambda xs: np.stack(xs, axis=-1),
    relu=lambda a: np.maximum(a, 0.0),
)


def _torch_ops() -> Ops:
    import torch

    return Ops(
        name="torch",
        col=lambda a, i: a[..., i],
        stack=lambda xs: torch.stack(list(xs), dim=-1),
        relu=torch.relu,
    )


def _casadi_ops() -> Ops:
    import casadi as ca

    return Ops(
        name="casadi",
        col=lambda a, i: a[i],
        stack=lambda xs: ca.vertcat(*xs),
        relu=lambda a: ca.fmax(a, 0.0),
    )


def _cvxpy_ops() -> Ops:
    # Per-stage use: vectors are one stage's 1-D expressions, so a column is a scalar
    # expression and ``*`` stays scalar multiplication.
    import cvxpy as cp

    return Ops(
        name="cvxpy",
        col=lambda a, i: a[i],
        stack=lambda xs: cp.hstack(list(xs)),
        relu=cp.pos,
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
