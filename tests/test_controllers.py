"""OPT, RBC, replay and the simulator on short days."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from lbcx.building import physics as phy
from lbcx.controllers.constant import Constant
from lbcx.controllers.opt import OPT
from lbcx.controllers.rbc import RBC, grid_search, setpoint_profile
from lbcx.controllers.replay import Replay, write_schedule
from lbcx.inputs import DataError
from lbcx.loop.metrics import daily_kpis
from lbcx.loop.simulate import simulate


class RandomSchedule:
    name = "random"

    def __init__(self, building, seed=0):
        self.rng = np.random.default_rng(seed)
        self.b = building

    def reset(self, scenario):
        pass

    def act(self, obs):
        return self.rng.uniform(self.b.lb, self.b.ub, size=(obs.T.shape[0], 6))


@pytest.fixture(scope="module")
def opt_run(short_tou, building):
    opt = OPT(building, progress=False)
    return opt, simulate(opt, short_tou, building)


def test_opt_converges_and_matches_its_objective(opt_run):
    opt, r = opt_run
    assert all(s["success"] for s in opt.stats)
    # The plan's NLP objective is the simulated cost of the same day on the exact plant.
    assert np.allclose(r.daily_cost, [s["objective"] for s in opt.stats], rtol=1e-7)


def test_parallel_days_match_one_process(opt_run, short_tou, building):
    """Days spread over worker processes give the same trajectories and the same per-day stats order."""
    opt, r = opt_run
    par = OPT(building, progress=False)
    r2 = simulate(par, short_tou, building, workers=2)
    assert np.allclose(r2.u, r.u, atol=1e-9) and np.allclose(r2.cost, r.cost, atol=1e-9)
    assert [s["date"] for s in par.stats] == [s["date"] for s in opt.stats]
    assert r2.scenario is short_tou and r2.controller_time_s > 0


def test_opt_beats_rbc_random_and_idle(opt_run, short_tou, building):
    _, r = opt_run
    rbc = RBC(building, "tou", {"tou": {"setpoints": [["00:00", 24.0], ["10:00", 21.0], ["12:00", 24.0]]}})
    for ctrl in (rbc, RandomSchedule(building), Constant(building, "min_power"), Constant(building, "max_cooling")):
        other = simulate(ctrl, short_tou, building).daily_cost
        assert np.all(r.daily_cost < other - 1e-6), ctrl.name


def test_opt_is_locally_optimal(opt_run, short_tou, building):
    """No feasible perturbation of the plan lowers the cost (first-order check)."""
    _, r = opt_run
    rng = np.random.default_rng(1)
    for _ in range(5):
        du = rng.normal(scale=0.02, size=r.u.shape) * (building.ub - building.lb)
        u2 = np.clip(r.u + du, building.lb, building.ub)

        class Fixed:
            name = "perturbed"

            def reset(self, sc):
                pass

            def act(self, obs, u2=u2):
                return u2[:, obs.t]

        assert np.all(simulate(Fixed(), short_tou, building).daily_cost >= r.daily_cost - 1e-6)


def test_replay_of_opt_reproduces_its_cost(opt_run, short_tou, building, tmp_path):
    _, r = opt_run
    path = tmp_path / "opt.csv"
    write_schedule(path, short_tou, r.u)
    again = simulate(Replay(str(path)), short_tou, building)
    assert np.array_equal(again.u, r.u) and np.array_equal(again.daily_cost, r.daily_cost)  # to the bit


HEADER = "date,step,m_1,m_2,m_3,m_4,m_5,T_supply\n"


def test_replay_errors(tmp_path, short_tou):
    path = tmp_path / "s.csv"
    path.write_text("date,step,m_1,m_2,m_3,m_4,m_5,T\n2020-08-03,0,1,1,1,1,1,12\n")
    with pytest.raises(DataError, match=r"s.csv: column 'T_supply' missing; found date, step, m_1, m_2, m_3, m_4, "
                       r"m_5, T; expected date, step, m_1, m_2, m_3, m_4, m_5, T_supply$"):
        Replay(str(path))
    path.write_text(HEADER + "2020-08-03,120,1,1,1,1,1,12\n")
    with pytest.raises(DataError, match=r"s.csv: no action for date 2020-08-03 at 47 of 48 steps \(first step 121, "
                       r"10:05\)"):
        Replay(str(path)).reset(short_tou)
    path.write_text(HEADER + "2020-08-03,120,1,1,1,1,1,12\n2020-08-03,300,1,1,1,1,1,12\n")
    with pytest.raises(DataError, match=r"s.csv: column 'step' must hold integers 0..287 \(line 3 has 300\)"):
        Replay(str(path))
    path.write_text(HEADER + "2020-08-03,120,1,1,1,1,1,12\n2020-08-03,121,1,1,x,1,1,12\n")
    with pytest.raises(DataError, match=r"s.csv: column 'm_3' has 1 missing or non-numeric values \(first at line 3\)"):
        Replay(str(path))


def _schedule(path, scenario, building, days=None):
    """A schedule of constant mid-box actions for ``scenario`` (or ``days`` of its steps) written to ``path``."""
    days = scenario.days if days is None else days
    u = np.broadcast_to((building.lb + building.ub) / 2, (len(days), scenario.n_steps, 6)).copy()
    write_schedule(path, scenario.subset([scenario.days.index(d) for d in days]), u)
    return pd.read_csv(path)


def test_replay_validate_names_the_first_missing_step_before_any_work(tmp_path, short_tou, building):
    path = tmp_path / "s.csv"
    df = _schedule(path, short_tou, building)
    Replay(str(path), building).validate(short_tou)  # complete: no error
    df.drop(index=[48 + 10, 48 + 11]).to_csv(path, index=False)  # 10:50 and 10:55 of the second day
    rep = Replay(str(path), building)
    with pytest.raises(DataError, match=r"s.csv: no action for date 2020-08-04 at 2 of 48 steps \(first step 130, "
                       r"10:50\)"):
        rep.validate(short_tou)
    with pytest.raises(DataError, match=r"no action for date 2020-08-04 at 2 of 48 steps"):
        rep.reset(short_tou)  # the same check
    _schedule(path, short_tou, building, days=short_tou.days[:1])  # only the first day
    with pytest.raises(DataError, match=r"s.csv: no action for date 2020-08-04 at 48 of 48 steps \(first step 120"):
        Replay(str(path), building).validate(short_tou)


@pytest.mark.parametrize(
    ("col", "value", "box"),
    [("T_supply", 55.0, r"10..16 C \(in F\?\)"), ("m_1", 0.0, r"0.22..2.2 kg/s"), ("m_5", 3.5, r"0.32..3.2 kg/s")],
)
def test_replay_outside_the_action_box_is_refused(tmp_path, short_tou, building, col, value, box):
    path = tmp_path / "s.csv"
    df = _schedule(path, short_tou, building)
    df.loc[[5, 60], col] = value  # 10:25 of the first day, then 11:00 of the second
    df.to_csv(path, index=False)
    Replay(str(path))  # without a building there is no box to check against
    with pytest.raises(DataError, match=rf"s.csv: column '{col}' is {value:g} at line 7 \(date 2020-08-03, step 125\), "
                       rf"outside the action box {box}; 2 of 576 values outside \(controller.allow_clip=true "):
        Replay(str(path), building)


def test_replay_says_how_much_the_plant_clips(opt_run, short_tou, building, tmp_path, caplog):
    path = tmp_path / "sched.csv"
    u = opt_run[1].u.copy()
    u[0, :3, 0] = 50.0  # three steps of m_1 far above 2.2 kg/s
    u[1, 5, 5] = -40.0  # one supply temperature below 10 C
    write_schedule(path, short_tou, u)
    with caplog.at_level("WARNING", logger="lbcx.controllers.replay"):
        Replay(str(path), building, allow_clip=True)
    assert f"{path}: 4 of {u.size} values outside the action box, clipped by the plant: m_1 (3), T_supply (1)" \
        in caplog.text
    caplog.clear()
    write_schedule(path, short_tou, opt_run[1].u)  # OPT's own actions: inside the box
    with caplog.at_level("WARNING", logger="lbcx.controllers.replay"):
        Replay(str(path), building)
    assert "outside the action box" not in caplog.text


def test_simulator_clips_and_conserves(short_tou, building):
    big = Constant(building, [5.0, 5.0, 5.0, 5.0, 5.0, 0.0])
    r = simulate(big, short_tou, building)
    assert np.allclose(r.u[:, :, :5].max(axis=(0, 1)), building.ub[:5])
    assert np.allclose(r.u[:, :, 5], building.lb[5])
    # Conservation: the recorded trajectory is the model's, and the cost is the sum of its terms.
    x1 = phy.step(building, building.state_from_temps(r.T[:, 0]), r.u[:, 0], short_tou.w[:, 0])
    assert np.allclose(building.state_from_temps(r.T[:, 1]), x1)
    assert np.allclose(r.cost, r.energy_cost + r.comfort_cost + r.pc_cost)
    k = daily_kpis(r, building.dt_h)
    assert np.allclose(k["energy_kwh"], r.p_total.sum(1) / 12)
    assert np.allclose(k["cost"], r.daily_cost)


class Broken:
    """Returns what a buggy controller might: ``actions`` for every day."""

    name = "broken"

    def __init__(self, actions):
        self.actions = actions

    def reset(self, scenario):
        pass

    def act(self, obs):
        return self.actions


def test_simulator_refuses_bad_actions(short_tou, building):
    nan = np.tile(building.u_min_power, (2, 1))
    nan[1, 5] = np.nan
    with pytest.raises(ValueError, match=r"controller returned non-finite actions"):
        simulate(Broken(nan), short_tou, building)
    with pytest.raises(ValueError, match=r"controller returned actions of shape \(6,\), expected \(2, 6\)"):
        simulate(Broken(building.u_min_power), short_tou, building)


def test_rbc_rule_and_grid_search(short_tou, building):
    sp = setpoint_profile([["00:00", 27.5], ["10:30", 21.0], ["12:00", 24.0]], short_tou.times)
    assert sp[0] == 27.5 and sp[6] == 21.0 and sp[24] == 24.0  # 10:00, 10:30, 12:00
    best, table = grid_search(building, short_tou, "12:00", progress=False)
    assert len(table) > 10 and table["cost_mean"].min() == pytest.approx(
        simulate(RBC(building, "tou", {"tou": best}), short_tou, building).daily_cost.mean())
    with pytest.raises(ValueError, match=r"controller\.schedules has no entry for program 'pc'"):
        RBC(building, "pc", {"tou": best})


def test_squared_distance_forms_agree(building):
    """outside_sq is the squared band deviation / power excess; the NLP's aux form has the same minimum."""
    import casadi as ca

    from lbcx.solvers.nlp import projection_ops

    v = np.array([15.0, 20.0, 22.0, 24.5, 27.25])
    assert np.allclose(phy.outside_sq(v, 20.0, 24.5), [25.0, 0.0, 0.0, 0.0, 2.75**2])
    assert np.allclose(phy.outside_sq(v, None, 22.0), [0, 0, 0, 2.5**2, 5.25**2])
    assert np.allclose(phy.outside_sq(v, 20.0, 24.5), phy.band_deviation(v, 20.0, 24.5) ** 2)
    ops, aux = projection_ops()
    x = ca.SX.sym("x", 5)
    term = ca.sum1(phy.outside_sq(x, 20.0, 24.5, ops))
    (y, _, lo, hi), = aux
    f = ca.Function("lb", [], [lo, hi])
    lb, ub = (a.full().ravel() for a in f.call([]))
    solver = ca.nlpsol("proj", "ipopt", {"x": y, "p": x, "f": term}, {"ipopt.print_level": 0, "print_time": False})
    sol = solver(x0=np.clip(v, lb, ub) + 0.1, p=v, lbx=lb, ubx=ub)
    assert float(sol["f"]) == pytest.approx(np.sum(phy.outside_sq(v, 20.0, 24.5)), rel=1e-6)


@pytest.mark.parametrize("program", ["tou", "pc"])
def test_smooth_and_kinked_day_problems_agree(program, inputs, building):
    """OPT's aux-variable NLP (the default) and the plain max(., 0)^2 NLP reach the same day optimum (to 0.05%)."""
    from lbcx.inputs import select_days
    from lbcx.inputs.programs import PC, TOU
    from lbcx.inputs.scenario import make_scenario
    from lbcx.solvers.nlp import build_day_problem

    prog = TOU() if program == "tou" else PC()
    sc = make_scenario(inputs, prog, select_days("2020-08-03", "2020-08-03"), start_step=132, n_steps=60, T0=24.0)
    opt = OPT(building, progress=False)
    u, info = opt.solve_day(sc, 0)
    assert info["success"] and opt.problem(sc).n_aux == 5 + (program == "pc")
    kinked = OPT(building, progress=False)
    kinked.problem = lambda s: build_day_problem(building, s.n_steps, s.limit is not None, s.weights, (), False)
    _, info2 = kinked.solve_day(sc, 0)
    assert kinked.problem(sc).n_aux == 0 and info2["success"]
    # Nonconvex: the two may stop at neighbouring local optima (0.012% apart on this PC window);
    # the smooth form is never the worse one here.
    assert info["objective"] == pytest.approx(info2["objective"], rel=5e-4)
    assert info["objective"] <= info2["objective"] * (1 + 1e-7)
    # Either plan's NLP objective is its true cost on the plant.
    r = simulate(_Fixed(u), sc, building)
    assert r.daily_cost[0] == pytest.approx(info["objective"], rel=1e-7)


class _Fixed:
    name = "fixed"

    def __init__(self, u):
        self.u = u

    def reset(self, sc):
        pass

    def act(self, obs):
        return self.u[None, obs.t]


def _hot_pc_window(inputs):
    """One PC day from 12:30 (the 15 kW event), 24 steps, outdoor air 30 C and no heat gains."""
    from dataclasses import replace

    from lbcx.inputs import select_days
    from lbcx.inputs.programs import PC
    from lbcx.inputs.scenario import make_scenario

    sc = make_scenario(inputs, PC(), select_days("2020-08-03", "2020-08-03"), start_step=150, n_steps=24)
    w = np.zeros_like(sc.w)
    w[..., 0] = 30.0
    return replace(sc, w=w)


def test_daily_kpis_by_hand(inputs, building):
    """Each KPI of metrics.daily_kpis against numbers worked out from Table 1 and the model's constants."""
    sc = _hot_pc_window(inputs)
    assert np.all(sc.limit == 15.0)
    # Full cooling: 4 x 2.2 + 3.2 = 12 kg/s at 10 C.  Chiller 12 (30 - 10) / 3 = 80 kW, fan
    # 0.0076 * 12^3 + 4.8865 = 18.0193 kW: 98.0193 kW for 2 h.
    k = daily_kpis(simulate(Constant(building, "max_cooling"), sc, building), building.dt_h).iloc[0]
    assert k["peak_kw"] == pytest.approx(98.0193, abs=1e-9)
    assert k["energy_kwh"] == pytest.approx(196.0386, abs=1e-9)
    assert k["limit_excess_kwh"] == pytest.approx((98.0193 - 15.0) * 2, abs=1e-9)
    assert k["pc_cost"] == pytest.approx(24 * 10.0 * (98.0193 - 15.0) ** 2, rel=1e-12)
    assert k["energy_cost"] == pytest.approx(196.0386 * 1.0, abs=1e-9)  # price 1 all day
    # Minimum power: 1.2 kg/s at 16 C.  Chiller 1.2 * 14 / 3 = 5.6 kW, fan 0.0076 * 1.2^3 + 4.8865.
    r = simulate(Constant(building, "min_power"), sc, building)
    k = daily_kpis(r, building.dt_h).iloc[0]
    assert k["peak_kw"] == pytest.approx(10.4996328, abs=1e-9)
    assert k["energy_kwh"] == pytest.approx(20.9992656, abs=1e-9)
    assert k["limit_excess_kwh"] == 0.0 and k["pc_cost"] == 0.0
    # Kelvin-hours outside the band, summed zone by zone and step by step here.
    kh = sum(max(sc.band_lo[t] - T, 0.0) + max(T - sc.band_hi[t], 0.0)
             for t in range(24) for T in r.T[0, t]) / 12
    assert kh > 1.0  # 26 C start above the occupied band's 24.5 C
    assert k["discomfort_kh"] == pytest.approx(kh, rel=1e-12)


def test_rtp_is_charged_in_the_closed_loop_and_opt_plans_on_it(inputs, building):
    """RTP days are charged the realised price (not the DAP the controllers see), and OPT, the
    hindsight optimum, plans on what is charged: its objective is the simulated cost."""
    from lbcx.inputs import select_days
    from lbcx.inputs.programs import RTP
    from lbcx.inputs.scenario import make_scenario

    days = select_days("2020-08-03", "2020-08-04")
    sc = make_scenario(inputs, RTP(), days, start_step=120, n_steps=48, T0=24.0)
    r = simulate(Constant(building, "min_power"), sc, building)
    steps = [pd.date_range(d, periods=288, freq="5min")[120:168] for d in days]
    rtp = np.stack([inputs.prices.loc[s, "RTP"].to_numpy() for s in steps])
    dap = np.stack([inputs.prices.loc[s, "DAP"].to_numpy() for s in steps])
    assert np.allclose(r.energy_cost.sum(1), (rtp * r.p_total).sum(1) / 12, rtol=1e-12)
    assert np.allclose(r.energy_cost.sum(1), [130.443, 133.626], atol=5e-4)  # DAP: [149.765, 162.405]
    assert np.all(np.abs((dap * r.p_total).sum(1) / 12 - r.energy_cost.sum(1)) > 15.0)
    opt = OPT(building, progress=False)
    ro = simulate(opt, sc, building)
    assert np.allclose([s["objective"] for s in opt.stats], ro.daily_cost, rtol=1e-9)
