"""MPC (exact, IPOPT) and MPC-C (convex twin, cvxpy) on short days."""

from __future__ import annotations

import cvxpy as cp
import mlflow
import numpy as np
import pytest

from lbcx.app import run
from lbcx.building import physics as phy
from lbcx.config import compose_config
from lbcx.controllers.mpc import MPC
from lbcx.controllers.mpcc import MPCC
from lbcx.controllers.opt import OPT
from lbcx.controllers.rbc import RBC
from lbcx.controllers.receding import RecedingHorizon
from lbcx.inputs import select_days
from lbcx.inputs.programs import PC, TOU
from lbcx.inputs.scenario import make_scenario
from lbcx.loop.simulate import simulate
from lbcx.solvers.convex import build_convex_problem, solve_convex, sparse_values
from lbcx.solvers.horizon import Plan, window

#: The paper's weights: comfort mu = 10, PC nu = 10.
PAPER = phy.Weights(mu=10.0, nu=10.0)


@pytest.fixture(scope="module")
def tou_day(inputs):
    """Two hot August days, 08:00-20:00 (144 steps): pre-cooling before and through the 12:00-18:00 peak."""
    return make_scenario(inputs, TOU(), select_days("2020-08-03", "2020-08-04"), start_step=96, n_steps=144)


def test_full_horizon_mpc_solve_is_opt(short_tou, building):
    """K = the whole (short) day: the first MPC solve is OPT's problem, and re-planning keeps OPT's cost."""
    opt = OPT(building, progress=False)
    r_opt = simulate(opt, short_tou, building)
    mpc = MPC(building, horizon=short_tou.n_steps)
    r_mpc = simulate(mpc, short_tou, building, lookahead=short_tou.n_steps)
    first = [s for s in mpc.stats if s["t"] == 0]
    assert [s["success"] for s in first] == [True, True]
    assert np.allclose([s["objective"] for s in first], r_opt.daily_cost, rtol=2e-4)
    # The same nonconvex NLP, two local solvers: equal to 2e-4 (measured: 2.5e-5 on the second day,
    # where FATROP's closed loop lands 0.006 below IPOPT's day optimum, a nearby local optimum).
    assert np.allclose(r_mpc.daily_cost, r_opt.daily_cost, rtol=2e-4)
    assert mpc.failures == 0


def test_fatrop_and_ipopt_agree_and_a_failed_fatrop_solve_is_retried(tou_day, building):
    """The two MPC solvers plan the same NLP: same closed-loop cost (0.5%), both without failures, warm or
    cold.  With FATROP stopped at its first iterate, IPOPT re-solves each step: no failure, the same cost."""
    day = tou_day.subset([0])
    fat, ipo, retry = MPC(building), MPC(building, solver="ipopt"), MPC(building, fatrop={"max_iter": 0})
    cold = MPC(building, warm_start=False)  # every FATROP solve from minimum power
    costs = [simulate(c, day, building, lookahead=12).daily_cost[0] for c in (fat, ipo, retry, cold)]
    assert fat.failures == ipo.failures == retry.failures == cold.failures == 0
    assert not any(s.get("retried") for s in fat.stats)
    assert sum(bool(s.get("retried")) for s in retry.stats) > day.n_steps // 2
    assert np.allclose(costs, costs[1], rtol=5e-3)


@pytest.mark.parametrize("controller", [MPC, MPCC])
def test_day_plans_do_not_depend_on_the_batch(controller, tou_day, building):
    """FATROP keeps state between calls and Clarabel keeps the scaling of its first problem; each day has
    its own solvers, so a day planned alone or beside another (another call order, another worker
    split) gets the very same closed loop."""
    both = simulate(controller(building), tou_day, building, lookahead=12)
    alone = simulate(controller(building), tou_day.subset([1]), building, lookahead=12)
    assert np.array_equal(both.u[1], alone.u[0]) and both.daily_cost[1] == alone.daily_cost[0]


def test_mpc_fatrop_drops_second_order_corrections_for_pc_only(building):
    """PC's windows cycled on FATROP's second-order corrections (up to 606 iterations); TOU and RTP keep
    them; the user's ``controller.fatrop`` has the last word."""
    def fatrop_opts(has_limit, user):
        return MPC(building, fatrop=dict(user), compile=False).stage_problem(3, has_limit, PAPER).opts["fatrop"]

    opts = {(lim, user): fatrop_opts(lim, user) for lim in (False, True) for user in ((), (("max_soc", 2),))}
    assert opts[True, ()]["max_soc"] == 0 and "max_soc" not in opts[False, ()]
    assert opts[True, (("max_soc", 2),)]["max_soc"] == 2 and opts[True, ()]["tol"] == 1e-6


def test_mpc_rejects_an_unknown_solver(building):
    with pytest.raises(ValueError, match=r"controller\.solver='qp'"):
        MPC(building, solver="qp")


def test_mpc_improves_with_lookahead_and_mpcc_beats_rbc(tou_day, building):
    """And OPT, the open-loop optimum with the whole day in view, is no worse than any of them, day by day."""
    opt_cost = simulate(OPT(building, progress=False), tou_day, building).daily_cost
    costs = {}
    for K in (3, 12, 48):
        ctrl = MPC(building)
        daily = simulate(ctrl, tou_day, building, lookahead=K).daily_cost
        assert np.all(opt_cost <= daily * (1 + 1e-6))
        costs[K] = daily.mean()
        assert ctrl.failures == 0
    assert costs[12] <= costs[3] * 1.005 and costs[48] <= costs[12] * 1.005
    assert costs[48] < costs[3] * 0.98  # the longer view pre-cools for the peak: a real gain
    rbc = RBC(building, "tou", {"tou": {"setpoints": [["00:00", 27.5], ["06:00", 20.5], ["12:00", 24.0],
                                                       ["18:00", 27.5]], "p_flow": 0.5, "p_temp": 1.0}})
    rbc_cost = simulate(rbc, tou_day, building).daily_cost.mean()
    mpcc = MPCC(building)
    mpcc_daily = simulate(mpcc, tou_day, building, lookahead=48).daily_cost
    assert mpcc.failures == 0
    assert mpcc_daily.mean() < rbc_cost
    assert np.all(opt_cost <= mpcc_daily * (1 + 1e-6)) and opt_cost.mean() < rbc_cost


@pytest.fixture(scope="module")
def short_pc(inputs):
    """Two August days of PC from the 12:30 drop of the limit to 14:30 (24 steps)."""
    return make_scenario(inputs, PC(), select_days("2020-08-03", "2020-08-04"), start_step=150, n_steps=24, T0=24.0)


@pytest.mark.parametrize("program", ["tou", "pc"])
def test_mpcc_problem_is_the_physics_twin(program, short_tou, short_pc, building):
    """The cvxpy problem's objective and dynamics are the twin's; at the linearisation point, the exact model's.

    PC: the window starts at the 12:30 limit drop, and random plans draw more than 15 kW, so the
    penalty on the power (affine in the chiller's and the fan's epigraph variables) binds.
    """
    rng = np.random.default_rng(3)
    K = 6
    sc = short_tou if program == "tou" else short_pc
    x = building.state_from_temps(np.array([23.0, 25.5, 24.0, 26.0, 22.5]))[None].repeat(2, 0)
    u_bar = rng.uniform(building.lb, building.ub, size=(2, 6))
    obs = sc.observe(building, 0 if program == "pc" else 10, x, u_bar, K)
    win = window(obs, 0, K)
    cvx = build_convex_problem(building, K, win.limit is not None, sc.weights)
    cvx.set(cvx.values(win, building))
    u = rng.uniform(building.lb, building.ub, size=(K, 6))
    u[0] = win.u_prev
    xs = [win.x0]
    for k in range(K):
        xs.append(phy.step_linearized(building, xs[-1], u[k], win.w[k], win.u_prev, win.T0))
    xs = np.array(xs)
    # With the plan fixed, the problem is feasible (its dynamics are the twin's) and its minimum over
    # the aux variables (chiller epigraph, comfort violations) is the twin's cost of that plan.
    pinned = [cvx.U == u, cvx.X == xs]  # noqa: SIM300 (cvx.U is a variable, not a constant)
    fixed = cp.Problem(cvx.problem.objective, [*cvx.problem.constraints, *pinned])
    fixed.solve(solver="CLARABEL")
    assert fixed.status == cp.OPTIMAL
    p_total = phy.power_linearized(building, u, win.w, win.u_prev)[2]
    terms = phy.cost_terms(building, xs[:-1], u, win.w, phy.Stage(win.price, win.lo, win.hi, sc.weights, win.limit),
                           p_total=p_total)
    twin = terms["cost"]
    assert fixed.value == pytest.approx(twin.sum(), rel=1e-7)
    assert terms["comfort_cost"].sum() > 1.0  # some zones outside the band: the comfort aux variables bind
    if program == "pc":
        assert terms["pc_cost"].sum() > 1.0
    # Stage 0 is at the linearisation point: exact next state and exact stage cost.
    assert np.allclose(xs[1], phy.step(building, win.x0, u[0], win.w[0]), atol=1e-12)
    exact0 = phy.stage_cost(building, win.x0, u[0], win.w[0],
                            phy.Stage(win.price[0], win.lo[0], win.hi[0], sc.weights,
                                      None if win.limit is None else win.limit[0]))
    assert twin[0] == pytest.approx(exact0, rel=1e-12)


def test_mpcc_power_is_affine_so_the_pc_penalty_adds_no_cones(building):
    """The fan's cube becomes cones once per stage, with or without the PC penalty on the power.

    cvxpy writes ``t >= s^3`` as two 3-d second-order cones; before the power was affine in the
    epigraph variables, the penalty repeated them and took the max(., 0)^2 form (an equality per stage).
    """
    K = 6
    dims = {lim: build_convex_problem(building, K, lim, PAPER).problem.get_problem_data("CLARABEL")[0]["dims"]
            for lim in (False, True)}
    for d in dims.values():
        assert d.soc == [3] * (2 * K)
        assert d.zero == (K + 1) * 5  # the initial state and the dynamics, nothing else
    assert dims[True].nonneg - dims[False].nonneg == K  # the penalty: one row per stage (power - z <= limit)


def test_mpcc_dynamics_hold_only_the_physics_nonzeros(building):
    """The compiled dynamics rows hold x_{k+1}'s identity and F's and G's two nonzeros per zone, no zeros.

    A dense F [5, 5] and G [5, 6] put 25 + 30 entries per stage into the constraint matrix, 35 of
    them always 0, which Clarabel factorised at every iteration.
    """
    K = 6
    cvx = build_convex_problem(building, K, False, PAPER)
    data = cvx.problem.get_problem_data("CLARABEL")[0]
    eq = data["A"].tocsr()[: data["dims"].zero]
    assert eq.shape[0] == (K + 1) * 5
    assert eq.nnz == 5 + K * (5 + 10 + 10)
    with pytest.raises(RuntimeError, match=r"F has nonzeros outside physics\.linear_pattern"):
        sparse_values(np.ones((5, 5)), building, "F")


@pytest.mark.parametrize(("program", "terminal"), [("tou", None), ("pc", None), ("tou", "quadratic")])
def test_mpcc_direct_clarabel_path_is_cvxpys_solve(program, terminal, inputs, building):
    """MPC-C's hand-applied parameter map and in-place Clarabel updates give cvxpy's own solution,
    over several windows (the data change between solves) and with parameters in P (the quadratic terminal)."""
    prog = TOU() if program == "tou" else PC()
    sc = make_scenario(inputs, prog, select_days("2020-08-03", "2020-08-04"), start_step=140, n_steps=40, T0=24.0)
    K, rng = 12, np.random.default_rng(5)
    cvx = build_convex_problem(building, K, sc.limit is not None, sc.weights, terminal)
    memory: dict = {}  # one solver, updated in place after the first window
    for t, day in ((0, 0), (7, 1), (33, 0)):
        x = building.state_from_temps(rng.uniform(21.0, 27.0, size=(2, 5)))
        obs = sc.observe(building, t, x, rng.uniform(building.lb, building.ub, size=(2, 6)), K)
        theta, q = (rng.normal(0, 5, 5), rng.uniform(0, 2, 5)) if terminal else (None, None)
        win = window(obs, day, K)
        values = cvx.values(win, building, theta=theta, q=q)
        plan, info = solve_convex(cvx, values, "CLARABEL", {}, warm=True, memory=memory)
        assert info["success"] and len(memory) == 1
        cvx.set(values)
        cvx.problem.solve(solver="CLARABEL")
        # The optimum (the plan itself is not unique: some stages are degenerate).
        assert info["objective"] == pytest.approx(cvx.problem.value, rel=1e-6)
        # The plan read off the primal vector obeys the window's linearised dynamics and the box.
        xs = np.vstack([values["x0"], plan.x])
        F, G, c, *_ = phy.linear_coefficients(building, win.u_prev, win.T0, win.w)
        assert np.allclose(xs[1:], xs[:-1] @ F.T + plan.u @ G.T + c, atol=1e-6)
        assert np.all(plan.u >= values["lbu"] - 1e-6) and np.all(plan.u <= values["ubu"] + 1e-6)


def test_padding_past_the_end_of_the_day(short_tou, building):
    x = building.state_from_temps(short_tou.T0)
    obs = short_tou.observe(building, short_tou.n_steps - 2, x, np.tile(building.u_min_power, (2, 1)), 12)
    win = window(obs, 1, 12)
    assert win.n_valid == 2 and win.K == 12
    lb, ub = win.action_bounds(building)
    assert np.allclose(lb[2:], building.u_min_power) and np.allclose(ub[2:], building.u_min_power)
    assert np.all(win.price[2:] == 0) and np.all(win.lo[2:] < 0) and np.all(win.hi[2:] > 50)


def test_mpcc_solves_the_same_window_twice(short_tou, building):
    """A repeat solve on identical data sends Clarabel no update (its binding panics on an empty one)."""
    ctrl = MPCC(building, horizon=12)
    ctrl.reset(short_tou)
    x = building.state_from_temps(short_tou.T0)
    obs = short_tou.observe(building, 5, x, np.tile(building.u_min_power, (2, 1)), 12)
    first, second = ctrl.act(obs), ctrl.act(obs)
    assert ctrl.failures == 0 and np.allclose(first, second, atol=1e-9)


class PaddedMPC(MPC):
    """MPC on the padded K-stage problem to the end of the day (no shrink): the reference."""

    @property
    def shrinks(self):
        return False


class SizesMPC(MPC):
    """MPC that records the stages each solve planned over."""

    planned: list[int]

    def trimmed(self, win, warm):
        win, warm = super().trimmed(win, warm)
        self.planned = [*getattr(self, "planned", []), win.K]
        return win, warm


@pytest.mark.parametrize("solver", ["fatrop", "ipopt"])
def test_mpc_closed_loop_through_the_shrinking_day_end_keeps_its_cost(solver, short_pc, building):
    """``short_pc``'s 24 steps at K=48: every window is padded, and the plans go 24 -> 12 -> 6 -> 3 stages,
    each warm-started from the last plan shifted and cut; no failure, the padded problem's closed-loop cost.
    (To 0.1%: the NLP is nonconvex, and on the first day IPOPT's cold first solve finds a local optimum
    0.0047 above the padded problem's, of 25.1; the plans then differ a little all day.)"""
    ctrl, ref = SizesMPC(building, solver=solver, compile=False), PaddedMPC(building, solver=solver, compile=False)
    cost, ref_cost = (simulate(c, short_pc, building, lookahead=48).daily_cost for c in (ctrl, ref))
    assert ctrl.failures == ref.failures == 0
    assert sorted(set(ctrl.planned)) == [3, 6, 12, 24]
    assert np.allclose(cost, ref_cost, rtol=1e-3)


@pytest.mark.parametrize("solver", ["fatrop", "ipopt"])
def test_mpc_plans_the_day_end_over_a_shorter_horizon_with_the_same_optimum(solver, short_pc, building):
    """10 stages left in the day, K=48: MPC plans over 12 (FATROP from the shifted plan cut to 12 stages,
    IPOPT cold), with the optimum of the padded 48-stage problem; the warm plan's multipliers are cut too."""
    x = building.state_from_temps(np.array([[23.0, 25.5, 24.0, 26.0, 22.5]] * 2))
    obs = short_pc.observe(building, short_pc.n_steps - 10, x, np.tile(building.u_min_power, (2, 1)), 48)
    win = window(obs, 0, 48)
    ctrl, full = MPC(building, solver=solver, compile=False), PaddedMPC(building, solver=solver, compile=False)
    assert ctrl.sizes(48) == [48, 24, 12, 6, 3] and full.sizes(48) == [48]
    for c in (ctrl, full):
        c.reset(short_pc)
    full_plan, cold = full.solve(win, None)  # IPOPT, cold: its plan carries multipliers
    assert cold["success"]
    warm = full_plan if solver == "ipopt" else Plan(full_plan.u, full_plan.x)
    assert warm.head(12).u.shape == (12, 6) and all(v.shape[0] == 12 for v in warm.head(12).extra.values())
    (plan, info), (again, again_info) = ctrl.solve(win, warm), full.solve(win, warm)
    assert info["success"] and again_info["success"] and plan.u.shape == (12, 6) and again.u.shape == (48, 6)
    assert info["objective"] == pytest.approx(again_info["objective"], rel=1e-6)
    assert np.allclose(plan.u[:10], again.u[:10], atol=1e-3)


@pytest.mark.parametrize("program", ["tou", "pc"])
def test_mpcc_plans_the_day_end_over_a_shorter_horizon_with_the_same_optimum(program, short_tou, short_pc, building):
    """10 steps before the end of the day, MPC-C (K=48) plans over 12 stages: the padded K=48 problem's optimum.

    PC: the 10 stages lie under the 15 kW limit, and the padding's open limit must not bind either.
    Both solved to 1e-9 (the default 1e-7 leaves the plan's supply temperature loose by 4e-4: the
    optimum is flat along it).
    """
    sc = short_tou if program == "tou" else short_pc
    tight = {"tol_gap_abs": 1e-9, "tol_gap_rel": 1e-9, "tol_feas": 1e-9}
    ctrl = MPCC(building, solver_options=tight)
    ctrl.reset(sc)
    assert ctrl.sizes(48) == [48, 24, 12, 6, 3] and ctrl.sizes(36) == [36, 18, 9, 4] and ctrl.sizes(5) == [5]
    x = building.state_from_temps(np.array([[23.0, 25.5, 24.0, 26.0, 22.5]] * 2))
    obs = sc.observe(building, sc.n_steps - 10, x, np.tile(building.u_min_power, (2, 1)), 48)
    win = window(obs, 0, 48)
    assert (win.limit is not None) == (program == "pc")
    plan, info = ctrl.solve(win, None)
    assert info["success"] and plan.u.shape == (12, 6)
    full = build_convex_problem(building, 48, win.limit is not None, sc.weights)
    full_plan, full_info = solve_convex(full, full.values(win, building), "CLARABEL", tight, False, {})
    assert full_info["success"] and full_plan.u.shape == (48, 6)
    assert info["objective"] == pytest.approx(full_info["objective"], rel=1e-7)
    assert np.allclose(plan.u[:10], full_plan.u[:10], atol=1e-5)
    with pytest.raises(ValueError, match="head"):
        win.head(9)


class Failing(RecedingHorizon):
    """Solves once, then always fails: exercises the fallback."""

    def solve(self, win, warm):
        if warm is None and win.n_valid == win.K and not self.stats:
            u = np.tile(self.building.ub, (win.K, 1))
            return Plan(u, np.zeros((win.K, 5))), {"success": True}
        return None, {"success": False, "status": "boom"}


def test_failed_solves_are_counted_and_fall_back(short_tou, building):
    ctrl = Failing(building, horizon=4)
    r = simulate(ctrl, short_tou.subset([0]), building, lookahead=4)
    assert ctrl.failures == short_tou.n_steps - 1
    # Day 0: the first plan's next actions (max cooling) for 3 more steps, then the shifted plan repeats its last.
    assert np.allclose(r.u[0, :4], building.ub)


@pytest.mark.parametrize("controller", ["mpc", "mpcc"])
def test_end_to_end_through_the_app(store, controller, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    cfg = compose_config([f"controller={controller}", "lookahead=6", "days.test.limit=2", "days.start_step=120",
                          "days.n_steps=24", "baseline=false", "progress=false", f"mlflow.tracking_uri={store}",
                          "workers=2"])
    table = run(cfg)
    assert list(table["controller"]) == [controller]
    mlflow.set_tracking_uri(store)
    r = mlflow.search_runs(experiment_names=["lbcx-tou"]).iloc[0]
    assert r["status"] == "FINISHED" and r["metrics.test/solver_failures"] == 0
    assert r["metrics.test/solves"] == 2 * 24 and r["metrics.test/solve_s_median"] > 0
    arts = {a.path for a in mlflow.MlflowClient().list_artifacts(r["run_id"])}
    assert "solver_stats.csv" in arts


def test_mpc_survives_failing_every_solve(short_tou, building):
    """No solve converges (IPOPT, max_iter 0): every step is counted and falls back to minimum power, no
    crash (a fallback plan has no multipliers, so the next solve starts cold from its actions)."""
    ctrl = MPC(building, horizon=4, solver="ipopt", ipopt={"max_iter": 0})
    r = simulate(ctrl, short_tou.subset([0]), building, lookahead=4)
    assert ctrl.failures == short_tou.n_steps
    assert np.allclose(r.u[0], building.u_min_power)


def test_compiled_mpc_plans_exactly_as_casadis_virtual_machine(short_tou, building):
    """MPC's FATROP functions as compiled C (the default) give the very same closed loop as CasADi's VM."""
    compiled = simulate(MPC(building), short_tou, building, lookahead=6)
    vm = simulate(MPC(building, compile=False), short_tou, building, lookahead=6)
    assert np.array_equal(compiled.u, vm.u) and np.array_equal(compiled.daily_cost, vm.daily_cost)
    prob = MPC(building).stage_problem(6, False, phy.Weights(10.0, 0.0))
    assert prob.functions and all("External" in str(f) for f in prob.functions.values())


def test_mpc_on_a_new_model_plans_on_it_without_compiling(short_tou, building, monkeypatch):
    """with_model (an adaptive refit) plans on the new model as an MPC built on it does, on CasADi's VM:
    a refit every night must not cost a C compile per horizon."""
    from lbcx.plants.rom import Perturbed
    from lbcx.solvers import nlp

    other = Perturbed(dynamics=0.1, gains=0.2, seed=1).building(building)
    from dataclasses import asdict

    monkeypatch.setattr(nlp, "compile_functions", lambda *a: pytest.fail("compiled on a refit"))
    settings = {"warm_start": False, "fatrop": {"tol": 1e-7}, "name": "mine"}
    refit = MPC(building, **settings).with_model(other)
    assert refit.building is other and not refit.compile
    assert asdict(refit) | {"building": None} == asdict(MPC(other, compile=False, **settings)) | {"building": None}
    got = simulate(refit, short_tou, other, lookahead=6)
    ref = simulate(MPC(other, compile=False, **settings), short_tou, other, lookahead=6)
    assert np.array_equal(got.u, ref.u) and np.array_equal(got.daily_cost, ref.daily_cost)


def test_compiled_library_is_cached_and_a_missing_compiler_falls_back(tmp_path, monkeypatch, caplog):
    """The library is built once per source (a second call loads it without compiling); with no compiler or
    a failing one the functions stay on CasADi's VM, with one warning, and still evaluate the same."""
    import casadi as ca

    from lbcx.solvers import compiled

    monkeypatch.setenv("LBCX_CACHE_DIR", str(tmp_path))
    x = ca.SX.sym("x", 2)
    fns = {"sq": ca.Function("sq", [x], [ca.sumsqr(x) + x[0] * x[1]])}
    first = compiled.compile_functions(fns, "t")
    (lib,) = (tmp_path / "compiled").glob("t-*.so")
    assert float(first["sq"]([1.0, 2.0])) == float(fns["sq"]([1.0, 2.0])) == 7.0
    monkeypatch.setattr(compiled, "_build", lambda *a: pytest.fail("compiled again"))
    again = compiled.compile_functions(fns, "t")
    assert float(again["sq"]([3.0, 1.0])) == 13.0 and list((tmp_path / "compiled").glob("t-*.so")) == [lib]
    monkeypatch.undo()
    blocked = tmp_path / "a-file"
    blocked.write_text("")
    for cc, cache, message in (("no-such-compiler-lbcx", tmp_path, "no C compiler"),
                               ("false", tmp_path, "failed"),  # the compiler exits 1
                               ("cc", blocked, "failed")):  # no cache folder can be made
        monkeypatch.setenv("CC", cc)
        monkeypatch.setenv("LBCX_CACHE_DIR", str(cache))
        fns2 = {"sq2": ca.Function("sq2", [x], [ca.sumsqr(x) * 2])}  # another source: not in the cache
        caplog.clear()
        out = compiled.compile_functions(fns2, "t")
        assert out is fns2 and message in caplog.text and "virtual machine" in caplog.text
