"""The physics: hand-computed steps, backend agreement, the convex twin."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
import torch

from lbcx.building import get_ops
from lbcx.building import physics as phy

X = np.array([0.5, -1.0, 1.5, -0.2, 0.3])
U = np.array([0.5, 1.0, 1.5, 2.0, 2.5, 13.0])
W = np.array([30.0, 1.0, 2.0, 3.0, 4.0, 5.0])
#: The paper's weights: comfort mu = 10, PC nu = 10.
PAPER = phy.Weights(mu=10.0, nu=10.0)


def test_model_matches_source_md(model, building):
    # Values printed in SOURCE.md of the mirror.
    assert np.allclose(model["mean_output"], 25.604)
    assert list(model["u_neighbor"]) == [4, 4, 3, 2, 2]
    assert np.allclose(model["hvac_parameters"], [1 / 3, 0.0076, 4.8865], atol=1e-4)
    assert building.dt_h == pytest.approx(1 / 12)
    assert building.u_min == (0.22, 0.22, 0.22, 0.22, 0.32, 10.0)
    assert building.u_max == (2.2, 2.2, 2.2, 2.2, 3.2, 16.0)


def test_step_by_hand(model, building):
    A, B, mean, nbr = model["A"], model["B"], model["mean_output"], model["u_neighbor"]
    T = X + mean
    expected = np.empty(5)
    for z in range(5):
        expected[z] = (A[z] * X[z] + B[0, z] * (W[0] - T[z]) + B[1, z] * U[z] * (U[5] - T[z])
                       + B[2, z] * (T[nbr[z]] - T[z]) + B[3, z] * W[1 + z])
    got = phy.step(building, X, U, W)
    assert np.allclose(got, expected, rtol=0, atol=1e-14)
    # Zone 1 spelled out in numbers: A=0.9961, B[:,0] = (0.0027886, 0.01273, 0.0080364, 0.015767),
    # T_1 = 26.104, T_5 = 25.904.
    z1 = (0.9961 * 0.5 + 0.0027886 * (30 - 26.104) + 0.01273 * 0.5 * (13 - 26.104)
          + 0.0080364 * (25.904 - 26.104) + 0.015767 * 1.0)
    assert got[0] == pytest.approx(z1, abs=1e-12)


def test_power_and_cost_by_hand(building):
    assert U[:5].sum() == 7.5  # kg/s
    p_ch, p_fan, p = phy.power(building, U, W)
    # 1/COP = 1/3, k1 = 0.0076, k2 = 4.8865 (SOURCE.md): 7.5 (30 - 13) / 3 and 0.0076 * 7.5^3 + 4.8865.
    assert p_ch == pytest.approx(42.5, abs=1e-12)
    assert p_fan == pytest.approx(8.09275, abs=1e-12)
    assert p == pytest.approx(50.59275, abs=1e-12)
    # Supply air warmer than outdoor air: no chiller power.
    w_cold = W.copy()
    w_cold[0] = 12.0
    assert phy.power(building, U, w_cold)[0] == 0.0
    # Stage cost: T = X + 25.604 = [26.104, 24.604, 27.104, 25.404, 25.904] against band [20, 24.5].
    T = X + 25.604
    over = np.maximum(T - 24.5, 0)
    terms = phy.cost_terms(building, X, U, W, phy.Stage(10.0, 20.0, 24.5, PAPER, limit=15.0))
    assert terms["energy_cost"] == pytest.approx(10.0 * p / 12)
    assert terms["comfort_cost"] == pytest.approx(10.0 * (over**2).sum())
    assert terms["pc_cost"] == pytest.approx(10.0 * (p - 15.0) ** 2)
    assert terms["cost"] == pytest.approx(terms["energy_cost"] + terms["comfort_cost"] + terms["pc_cost"])
    # Below the band counts too; inside the band costs nothing.
    lo_terms = phy.cost_terms(building, X, U, W, phy.Stage(1.0, 26.5, 28.0, PAPER))
    assert lo_terms["comfort_cost"] == pytest.approx(10.0 * (np.maximum(26.5 - T, 0) ** 2).sum())
    assert phy.cost_terms(building, X, U, W, phy.Stage(1.0, 16.0, 28.0, PAPER))["comfort_cost"] == 0.0
    assert "pc_cost" not in lo_terms
    # The PC weight nu and the comfort weight mu are separate numbers (both 10 in the paper).
    w73 = phy.Weights(mu=7.0, nu=3.0)
    t = phy.cost_terms(building, X, U, W, phy.Stage(10.0, 20.0, 24.5, w73, limit=15.0))
    assert t["energy_cost"] == pytest.approx(10.0 * 50.59275 / 12, abs=1e-12)
    assert t["comfort_cost"] == pytest.approx(7.0 * (over**2).sum(), rel=1e-12)
    assert t["pc_cost"] == pytest.approx(3.0 * (50.59275 - 15.0) ** 2, rel=1e-12)
    # Under the limit the penalty is 0 (one-sided; the power never drops below the fan's k2 > 0).
    assert phy.cost_terms(building, X, U, W, phy.Stage(10.0, 20.0, 24.5, w73, limit=60.0))["pc_cost"] == 0.0


def _casadi_eval(building, f):
    xs, us, ws = ca.SX.sym("x", 5), ca.SX.sym("u", 6), ca.SX.sym("w", 6)
    fn = ca.Function("f", [xs, us, ws], [f(xs, us, ws, get_ops("casadi"))])
    return np.array(fn(X, U, W)).ravel()


def _torch_eval(f):
    t = [torch.tensor(a, dtype=torch.float64)[None] for a in (X, U, W)]
    return f(*t, get_ops("torch")).detach().numpy().ravel()


@pytest.mark.parametrize("w_oa", [30.0, 14.0, 12.0])  # 12 C: below the 13 C supply air, no chiller power
def test_backends_agree(building, w_oa):
    W[0] = w_oa

    def step(x, u, w, ops):
        return phy.step(building, x, u, w, ops)

    def cost(x, u, w, ops):
        return phy.stage_cost(building, x, u, w, phy.Stage(10.0, 20.0, 24.5, PAPER, 15.0), ops)

    try:
        for f in (step, cost):
            ref = np.atleast_1d(f(X, U, W, get_ops("numpy")))
            assert np.allclose(_torch_eval(f), ref, rtol=0, atol=1e-9)
            assert np.allclose(_casadi_eval(building, f), ref, rtol=0, atol=1e-9)
    finally:
        W[0] = 30.0


def test_torch_is_batched_and_differentiable(building):
    x = torch.tensor(np.tile(X, (3, 1)), requires_grad=True)
    u = torch.tensor(np.tile(U, (3, 1)), requires_grad=True)
    w = torch.tensor(np.tile(W, (3, 1)))
    c = phy.stage_cost(building, phy.step(building, x, u, w, get_ops("torch")), u, w,
                       phy.Stage(1.0, 20.0, 24.5, PAPER), get_ops("torch"))
    assert c.shape == (3,)
    c.sum().backward()
    assert torch.isfinite(u.grad).all() and u.grad.abs().sum() > 0


def test_convex_twin_equals_exact_at_linearisation_point(building):
    T_bar = X * np.array(building.C) + np.array(building.mean_output)
    assert np.allclose(phy.step_linearized(building, X, U, W, U, T_bar), phy.step(building, X, U, W), atol=1e-13)
    assert np.allclose(phy.power_linearized(building, U, W, U), phy.power(building, U, W), atol=1e-12)
    # First order: the error of a small perturbation is second order.
    du = np.array([0.01, -0.01, 0.02, 0.0, 0.01, 0.05])
    exact = phy.step(building, X, U + du, W)
    lin = phy.step_linearized(building, X, U + du, W, U, T_bar)
    assert np.abs(exact - lin).max() < 1e-4
    # Away from the point the twin differs (it is not the exact model).
    far = U + np.array([1.0, 1.0, 0.5, 0.0, 0.5, -2.0])
    assert np.abs(phy.step(building, X, far, W) - phy.step_linearized(building, X, far, W, U, T_bar)).max() > 1e-3


def test_linear_coefficients_are_the_twin(building):
    """The affine coefficients a convex solver plans with reproduce the twin exactly (numpy and batched torch)."""
    rng = np.random.default_rng(5)
    K = 7
    w = np.c_[rng.uniform(15, 35, (K, 1)), rng.uniform(0, 4, (K, 5))]
    u_bar, T_bar = rng.uniform(building.lb, building.ub), rng.uniform(19, 29, 5)
    F, G, c, g, h = phy.linear_coefficients(building, u_bar, T_bar, w)
    assert F.shape == (5, 5) and G.shape == (5, 6) and c.shape == (K, 5) and g.shape == (K, 6) and h.shape == (K,)
    for _ in range(3):
        x, u = rng.normal(size=5), rng.uniform(building.lb, building.ub)
        assert np.allclose(x @ F.T + u @ G.T + c, phy.step_linearized(building, x, u, w, u_bar, T_bar), atol=1e-12)
        assert np.allclose(g @ u + h, phy.chiller_load_linearized(building, u, w, u_bar), atol=1e-12)
    tw = torch.as_tensor(np.stack([w, w + 1.0]))
    tub = torch.as_tensor(np.stack([u_bar, u_bar]), dtype=torch.float64).requires_grad_(True)
    ttb = torch.as_tensor(np.stack([T_bar, T_bar - 1.0]))
    out = phy.linear_coefficients(building, tub, ttb, tw, get_ops("torch"))
    ref = phy.linear_coefficients(building, u_bar, T_bar - 1.0, w + 1.0)
    for a, r in zip(out, ref, strict=True):
        assert np.allclose(a[1].detach().numpy(), r, atol=1e-12)
    sum(o.sum() for o in out).backward()
    assert tub.grad is not None and torch.isfinite(tub.grad).all()


def test_linear_pattern_is_each_zone_its_neighbour_its_flow_and_the_supply(building):
    """F and G are zero off the pattern at every operating point (also the box's corners), nonzero on it."""
    (fr, fc), (gr, gc) = phy.linear_pattern(building)
    zones = list(range(5))
    assert {*zip(fr, fc, strict=True)} == {(z, z) for z in zones} | {(z, building.neighbor[z]) for z in zones}
    assert {*zip(gr, gc, strict=True)} == {(z, z) for z in zones} | {(z, 5) for z in zones}
    rng = np.random.default_rng(11)
    points = [(building.lb, np.full(5, 18.0)), (building.ub, np.full(5, 30.0)),
              (building.u_min_power, np.full(5, 22.0))]
    points += [(rng.uniform(building.lb, building.ub), rng.uniform(15, 35, 5)) for _ in range(20)]
    for u_bar, T_bar in points:
        w = np.c_[rng.uniform(15, 35, (2, 1)), rng.uniform(0, 4, (2, 5))]
        F, G, *_ = phy.linear_coefficients(building, u_bar, T_bar, w)
        on_F, on_G = np.zeros((5, 5), bool), np.zeros((5, 6), bool)
        on_F[fr, fc], on_G[gr, gc] = True, True
        assert np.all(F[~on_F] == 0.0) and np.all(G[~on_G] == 0.0)
        assert np.all(F[on_F] != 0.0) and np.all(G[on_G] != 0.0)


def test_building_rejects_bad_bounds(model):
    with pytest.raises(ValueError, match="u_min > u_max for T_supply"):
        phy.Building.from_model(model, u_min=[0.22] * 4 + [0.32, 17.0])
    with pytest.raises(ValueError, match=r"building.neighbor indices must be zone indices 0..4"):
        phy.Building.from_model(model, neighbor=[4, 4, 3, 2, 5])
    with pytest.raises(ValueError, match=r"building.T_init must have 5 entries, got 4"):
        phy.Building.from_model(model, T_init=[26.0] * 4)
    with pytest.raises(ValueError, match=r"building.comfort_penalty=-1.0: must be >= 0"):
        phy.Building.from_model(model, comfort_penalty=-1.0)


def test_plant_step_is_the_step_and_the_stage_cost(building):
    """The one closed-loop step: the next state of step(), the cost terms of cost_terms(), the power."""
    stage = phy.Stage(np.array([10.0]), 20.0, 24.5, PAPER, limit=np.array([15.0]))
    x1, terms = phy.plant_step(building, X[None], U[None], W[None], stage)
    assert np.array_equal(x1, phy.step(building, X[None], U[None], W[None]))
    assert terms["p_total"][0] == pytest.approx(50.59275, abs=1e-12)
    assert terms["p_chiller"][0] == pytest.approx(42.5, abs=1e-12)
    ref = phy.cost_terms(building, X[None], U[None], W[None], stage)
    assert {k: float(v[0]) for k, v in ref.items()} == {k: float(terms[k][0]) for k in ref}
    assert terms["pc_cost"][0] == pytest.approx(10.0 * (50.59275 - 15.0) ** 2)
