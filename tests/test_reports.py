"""The smoke grid end to end, then the report built from the store alone (slow: 27 runs)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import matplotlib.pyplot as plt
import mlflow
import pandas as pd
import pytest
from omegaconf import OmegaConf

from lbcx.config import CONF_DIR
from lbcx.reports import robustness
from lbcx.reports.facts import TARGET, ControllerFacts, kind_of
from lbcx.reports.figures import figures
from lbcx.reports.paper_tables import missing_runs, table_wall_time, tables
from lbcx.reports.report import report, results
from lbcx.reports.runs import load_condition_runs, load_runs
from lbcx.reports.style import palette

ROOT = Path(__file__).resolve().parents[1]


def test_wall_time_sums_each_controllers_runs_and_spans_the_grid():
    t0 = pd.Timestamp("2026-12-19 10:00")
    runs = pd.DataFrame({"controller": ["opt", "mpc", "mpc"],
                         "start_time": [t0, t0 + pd.Timedelta(60, "s"), t0 + pd.Timedelta(600, "s")],
                         "end_time": [t0 + pd.Timedelta(30, "s"), t0 + pd.Timedelta(150, "s"),
                                      t0 + pd.Timedelta(900, "s")]})
    t = table_wall_time(runs).set_index("controller")
    assert list(t.index) == ["opt", "mpc", "all", "with a run going", "first start to last end"]
    assert t.loc["mpc", "runs"] == 2 and t.loc["mpc", "minutes"] == pytest.approx(390 / 60)
    assert t.loc["mpc", "longest_run_s"] == 300 and t.loc["all", "minutes"] == pytest.approx(420 / 60)
    assert t.loc["with a run going", "minutes"] == pytest.approx(420 / 60)
    assert t.loc["first start to last end", "minutes"] == pytest.approx(15)


def test_wall_time_counts_overlapping_runs_once_and_skips_pauses():
    """Two jobs at once, then a pause of an hour (a grid resumed later): the time with a run going is
    the union of the runs' intervals, 0-100 s and 200-300 s of the first launch and 10 minutes after it."""
    t0 = pd.Timestamp("2026-12-19 10:00")
    sec = [pd.Timedelta(x, "s") for x in (0, 100, 60, 80, 200, 300, 3900, 4500)]
    runs = pd.DataFrame({"controller": ["rlc"] * 4,
                         "start_time": [t0 + sec[0], t0 + sec[2], t0 + sec[4], t0 + sec[6]],
                         "end_time": [t0 + sec[1], t0 + sec[3], t0 + sec[5], t0 + sec[7]]})
    t = table_wall_time(runs).set_index("controller")
    assert t.loc["all", "minutes"] == pytest.approx((100 + 20 + 100 + 600) / 60)
    assert t.loc["with a run going", "minutes"] == pytest.approx((100 + 100 + 600) / 60)
    assert t.loc["first start to last end", "minutes"] == pytest.approx(75)


@pytest.mark.slow
def test_smoke_grid_then_report(store, tmp_path):
    cmd = [sys.executable, str(ROOT / "run.py"), "-m", "+experiment=smoke", "progress=false",
           f"mlflow.tracking_uri={store}", f"hydra.sweep.dir={tmp_path}/sweep", "hydra.launcher.n_jobs=2"]
    out = subprocess.run(cmd, capture_output=True, text=True, cwd=tmp_path, timeout=1200)
    assert out.returncode == 0, out.stderr[-3000:]
    mlflow.set_tracking_uri(store)
    runs = mlflow.search_runs(search_all_experiments=True)
    assert set(runs["status"]) == {"FINISHED"}
    cells = {(r["tags.program"], r["tags.controller"], int(r["tags.lookahead"])) for _, r in runs.iterrows()}
    expected = {(p, c, k) for p in ("tou", "rtp", "pc") for c, ks in
                {"opt": [3], "rbc": [3], "mpc": [3, 6], "mpcc": [3, 6], "mpccl": [3], "dpc": [3], "rlc": [3]}.items()
                for k in ks}
    # Parallel jobs lost nothing, off-grid cells were skipped, DPC ran its two seeds, the others one.
    assert cells == expected and len(runs) == len(expected) + 3
    assert sorted(runs.loc[runs["tags.controller"] == "dpc", "tags.seed"]) == ["0", "0", "0", "1", "1", "1"]
    # Re-launching the grid skips every finished run.
    again = subprocess.run(cmd, capture_output=True, text=True, cwd=tmp_path, timeout=1200)
    assert again.returncode == 0, again.stderr[-3000:]
    assert len(mlflow.search_runs(search_all_experiments=True)) == len(expected) + 3
    # The report: every table and figure, non-empty, numbers equal to the runs' metrics.
    index = report(store, tmp_path / "reports")
    files = {p.name for p in (tmp_path / "reports").iterdir()}
    for name in ("table2_time.md", "rel_error.csv", "best_of_kind.csv", "fig7_rel_error_vs_lookahead.png",
                 "fig8_best_of_kind.png", "fig13_cost_vs_online_time.png", "fig5_6_learning_curves.png",
                 "fig12_pc_daily_cost.png", "fig9_11_hottest_tou_opt.png"):
        assert name in files and (tmp_path / "reports" / name).stat().st_size > 0, name
    rel = pd.read_csv(tmp_path / "reports" / "rel_error.csv")
    by_id = runs.set_index("run_id")
    for _, r in rel.iterrows():  # each cell: the mean over its seeds' runs
        seeds = by_id.loc[r["run_ids"].split(",")]
        assert r["cost_mean"] == pytest.approx(seeds["metrics.test/cost_mean"].mean())
        assert r["rel_error_vs_opt"] == pytest.approx(seeds["metrics.test/rel_error_vs_opt"].mean())
        assert r["seeds"] == (2 if r["controller"] == "dpc" else 1)
    for name in ("comparisons.md", "paper_claims.md", "wins_tou.md"):
        assert name in files
    text = index.read_text()
    assert "Missing runs of the paper grid" in text and "tou/mpc/K=48" in text  # named, not dropped
    reported = load_runs(store)
    total = pd.read_csv(tmp_path / "reports" / "wall_time.csv").set_index("controller").loc["all"]
    assert total["runs"] == len(reported) and total["minutes"] == pytest.approx(
        (reported["end_time"] - reported["start_time"]).dt.total_seconds().sum() / 60)
    # Published with the robustness section from another store: every table and figure of the paper
    # store's runs is still read from the paper store (their daily costs, curves and trajectories).
    other = f"sqlite:///{tmp_path}/robust.db"
    mlflow.set_tracking_uri(other)
    mlflow.search_experiments()  # an empty store
    published = results(store, tmp_path / "results", robust_store=other).read_text()
    assert {p.name for p in (tmp_path / "results").iterdir()} == files
    for name in ("comparisons.csv", "paper_claims.csv", "rel_error.csv"):
        assert (tmp_path / "results" / name).read_text() == (tmp_path / "reports" / name).read_text(), name
    commit = reported["tags.git_commit"].iloc[0][:10]
    n = len(reported)
    assert f"{n} runs at commit `{commit}` ({n})" in published and published.count("## rel_error.md") == 1
    assert "tou/mpc/K=3" not in missing_runs(load_runs(store))


def _target(controller: str) -> str:
    """The class a built-in controller's YAML names (what a run logs as ``controller._target_``)."""
    return OmegaConf.load(CONF_DIR / "controller" / f"{controller}.yaml")._target_


def _fake_run(program: str, controller: str, lookahead: int, key: str, cost: float, rel: float = 0.0,
              artifacts: Path | None = None, seed: int = 0, tags: dict | None = None,
              metrics: dict | None = None) -> str:
    """A FINISHED run as run() logs it: tags, its controller's class (the param ``controller._target_``, from
    the controller's YAML), test metrics and, given a folder, its artifacts."""
    mlflow.set_experiment(f"lbcx-{program}")
    with mlflow.start_run() as r:
        mlflow.set_tags({"controller": controller, "program": program, "lookahead": lookahead, "baseline_key": key,
                         "seed": seed, **(tags or {})})
        mlflow.log_param("controller._target_", _target(controller))
        mlflow.log_metrics({"test/cost_mean": cost, "test/rel_error_vs_opt": rel, **(metrics or {})})
        if artifacts is not None:
            mlflow.log_artifacts(str(artifacts))
    return r.info.run_id


def test_report_keeps_one_setting_per_program_and_names_the_rest(store, tmp_path, capsys):
    mlflow.set_tracking_uri(store)
    grid = [_fake_run("tou", c, k, "greensboro", 800.0 + k) for c, k in (("opt", 12), ("rbc", 12), ("mpc", 3))]
    # A side run on another site, newer, with the OPT baseline run() computes for it first: not the grid's.
    miami = [_fake_run("tou", "opt", 12, "miami", 1400.0), _fake_run("tou", "rbc", 12, "miami", 1500.0)]
    runs = load_runs(store)
    assert set(runs["run_id"]) == set(grid)
    assert runs.attrs["left_out"] == [f"tou: 2 finished run(s) of another building, data or days than the 3 "
                                      f"cells of baseline_key greensboro: {miami[1]}, {miami[0]}"]
    assert miami[0] in report(store, tmp_path / "reports").read_text()
    # Equal cells: the newest setting wins.
    m3 = _fake_run("tou", "mpc", 3, "miami", 1600.0)
    assert set(load_runs(store)["run_id"]) == {*miami, m3}
    with pytest.raises(FileNotFoundError, match=r"--store sqlite:///\S+/typo.db: no such file"):
        load_runs(f"sqlite:///{tmp_path}/typo.db")
    from lbcx.cli.reports import main

    with pytest.raises(SystemExit):  # before any page is written
        main(["report", "--store", store, "--robust-store", f"sqlite:///{tmp_path}/typo.db",
              "--out", str(tmp_path / "r")])
    assert f"--robust-store sqlite:///{tmp_path}/typo.db: no such file" in capsys.readouterr().err
    empty = f"sqlite:///{tmp_path}/empty.db"
    mlflow.set_tracking_uri(empty)
    mlflow.search_experiments()  # a store with no runs
    with pytest.raises(SystemExit):
        main(["tables", "--store", empty, "--out", str(tmp_path / "r")])
    assert f"--store {empty}: no finished lbcx runs to make tables or figures of" in capsys.readouterr().err
    assert not (tmp_path / "r").exists()


def test_default_run_alone_is_reported_with_its_opt_and_nothing_it_has_is_missing(store, tmp_path):
    # `python run.py`: RBC at the default K=12 with the OPT baseline it computes first, also tagged K=12.
    mlflow.set_tracking_uri(store)
    ids = [_fake_run("tou", "opt", 12, "month", 830.0), _fake_run("tou", "rbc", 12, "month", 907.0, rel=0.09)]
    runs = load_runs(store)
    assert set(runs["run_id"]) == set(ids) and runs.attrs["left_out"] == []
    grid = {"opt": [3], "rbc": [3], "mpc": [3, 6]}
    # OPT and RBC do not use K: their runs fill the grid's K=3 cells.
    assert missing_runs(runs, grid) == [f"{p}/{c}/K={k}" for p in ("tou", "rtp", "pc") for c, ks in grid.items()
                                        for k in ks if p != "tou" or c == "mpc"]
    text = report(store, tmp_path / "reports").read_text()
    assert "- tou/mpc/K=3" in text and "- rtp/opt/K=3" in text
    assert "- tou/opt/K=3" not in text and "- tou/rbc/K=3" not in text


def test_k_free_controllers_are_one_cell_per_setting(store, tmp_path):
    mlflow.set_tracking_uri(store)
    month = [_fake_run("tou", c, 12, "month", 830.0 + i) for i, c in enumerate(("opt", "rbc", "mpc"))]
    month_opt3 = _fake_run("tou", "opt", 3, "month", 830.0)  # the same OPT again, launched at another K
    # Two parallel jobs of a short grid that each computed the OPT baseline, at K=3 and K=6: one OPT cell,
    # so this setting has 2 cells (OPT, MPC K=3) against the month's 3 (OPT, RBC, MPC K=12).
    short = [_fake_run("tou", "opt", 3, "short", 230.0), _fake_run("tou", "opt", 6, "short", 230.0),
             _fake_run("tou", "mpc", 3, "short", 233.0, rel=0.01)]
    runs = load_runs(store)
    assert set(runs["run_id"]) == {month_opt3, *month[1:]}  # the newest OPT of the month, once
    assert runs.attrs["left_out"] == [f"tou: 3 finished run(s) of another building, data or days than the 3 "
                                      f"cells of baseline_key month: {short[2]}, {short[1]}, {short[0]}"]


def test_tables_give_k_free_controllers_no_lookahead(store, tmp_path):
    mlflow.set_tracking_uri(store)
    for prog, k in (("tou", 12), ("rtp", 3)):
        _fake_run(prog, "opt", k, prog, 800.0)
        _fake_run(prog, "rbc", k, prog, 900.0, rel=0.1)
        _fake_run(prog, "mpc", 3, prog, 810.0, rel=0.01)
    made = tables(load_runs(store), tmp_path / "t")
    for stem in ("rel_error", "best_of_kind", "table2_time"):
        csv = pd.read_csv(tmp_path / "t" / f"{stem}.csv")
        k_free = csv["controller"].isin(["opt", "rbc"])
        assert csv.loc[k_free, "lookahead"].isna().all() and (csv.loc[~k_free, "lookahead"] == 3).all(), stem
        header, _, *rows = [[c.strip() for c in line.split("|")] for line in
                            (tmp_path / "t" / f"{stem}.md").read_text().splitlines()]
        cells = {(r[header.index("controller")], r[header.index("lookahead")]) for r in rows}
        assert cells == {("mpc", "3"), ("rbc", "-")} | (set() if stem == "best_of_kind" else {("opt", "-")}), stem
    # Table 2 has one row per K-free controller, its programs side by side, whatever K each run was launched at.
    t2 = made["table2_time"]
    assert sorted(t2["controller"]) == ["mpc", "opt", "rbc"]


def _saved_figures(monkeypatch) -> dict[str, object]:
    """The figures the report saves, by file name, kept as they were when saved."""
    from matplotlib.figure import Figure

    saved, savefig = {}, Figure.savefig

    def record(fig, fname, *args, **kwargs):
        savefig(fig, fname, *args, **kwargs)
        saved[Path(fname).name] = fig

    monkeypatch.setattr(Figure, "savefig", record)
    return saved


def _legends_clear_of_data(fig) -> list[str]:
    """Each legend that covers an axes' data area or sticks out of the figure, as 'axes title: labels'."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    renderer = FigureCanvasAgg(fig).get_renderer()  # a closed figure has lost its canvas
    legends = [ax.get_legend() for ax in fig.axes if ax.get_legend() is not None] + list(fig.legends)
    bad = []
    for leg in legends:
        box = leg.get_window_extent(renderer)
        inside = fig.bbox.x0 <= box.x0 and box.x1 <= fig.bbox.x1 and fig.bbox.y0 <= box.y0 and box.y1 <= fig.bbox.y1
        if not inside or any(box.overlaps(ax.bbox) for ax in fig.axes):
            bad.append(", ".join(t.get_text() for t in leg.get_texts()))
    return bad


def test_fig7_shows_and_names_every_controller(store, tmp_path, monkeypatch):
    mlflow.set_tracking_uri(store)
    _fake_run("tou", "opt", 3, "s", 800.0)
    _fake_run("tou", "rbc", 3, "s", 1200.0, rel=0.5)
    for k, rel in ((3, 0.1), (6, 0.05)):  # MPC and MPC-C equal: one line exactly on top of the other
        _fake_run("tou", "mpc", k, "s", 800.0 * (1 + rel), rel=rel)
        _fake_run("tou", "mpcc", k, "s", 800.0 * (1 + rel), rel=rel)
    saved = _saved_figures(monkeypatch)
    figures(load_runs(store), tmp_path / "f")
    fig = saved["fig7_rel_error_vs_lookahead.png"]
    tou = next(ax for ax in fig.axes if ax.get_title() == "TOU")
    leg = tou.get_legend()
    assert leg is not None
    handles = dict(zip([t.get_text() for t in leg.get_texts()], leg.legend_handles, strict=True))
    assert set(handles) == {"opt", "rbc", "mpc", "mpcc"}
    # Lines that coincide stay told apart: another marker or line style each.
    styles = {c: (h.get_marker(), h.get_linestyle()) for c, h in handles.items()}
    assert len(set(styles.values())) == len(styles), styles
    lines = {ln.get_label(): ln for ln in tou.get_lines()}
    assert list(lines["mpc"].get_xdata()) == [3, 6] and list(lines["mpcc"].get_ydata()) == [0.1, 0.05]
    assert set(lines["rbc"].get_ydata()) == {0.5} and set(lines["opt"].get_ydata()) == {0.0}  # K-free: level
    assert _legends_clear_of_data(fig) == []


def test_fig8_stays_readable_when_rbc_is_far_off_on_pc(store, tmp_path, monkeypatch):
    """RBC at +800% on PC beside DPC's +2%: Figure 8's bars on a symmetric log axis, each bar its cell's value."""
    mlflow.set_tracking_uri(store)
    _fake_run("pc", "opt", 3, "s", 100.0)
    _fake_run("pc", "rbc", 3, "s", 900.0, rel=8.0)
    _fake_run("pc", "dpc", 3, "s", 102.0, rel=0.02, tags={"val_days": "7"})
    saved = _saved_figures(monkeypatch)
    figures(load_runs(store), tmp_path / "f")
    ax = saved["fig8_best_of_kind.png"].axes[0]
    assert ax.get_yscale() == "symlog"
    assert sorted(p.get_height() for p in ax.patches if p.get_height() == p.get_height() and p.get_height() > 0) \
        == pytest.approx([0.02, 8.0])
    assert {t.get_text() for t in ax.texts} >= {"+2.0%", "+800.0%"}  # each bar's value written on it


def test_fig12_draws_opt_rbc_and_each_kinds_best_lookahead_per_test_day(store, tmp_path, monkeypatch):
    """MPC at K=3 and K=6 (the better): Figure 12 draws OPT, RBC, MPC-6 and DPC-3, one line each over the test
    days, on a log axis, and the days' outdoor temperature below."""
    monkeypatch.chdir(tmp_path)  # the fake runs' artifacts (mlruns/) land here
    mlflow.set_tracking_uri(store)
    dates, temps = ["2017-08-01", "2017-08-02", "2017-08-03"], [24.0, 29.0, 23.0]
    for c, k, costs, tags in (("opt", 3, [100, 300, 90], {}), ("rbc", 3, [400, 9000, 300], {}),
                              ("mpc", 3, [200, 900, 150], {}), ("mpc", 6, [150, 600, 120], {}),
                              ("dpc", 3, [110, 2000, 95], {"val_days": "7"})):
        folder = tmp_path / f"{c}{k}"
        folder.mkdir()
        pd.DataFrame({"date": dates, "cost": costs, "mean_T_oa": temps}).to_csv(folder / "daily.csv", index=False)
        _fake_run("pc", c, k, "s", sum(costs) / 3, rel=sum(costs) / 490 - 1,
                  artifacts=folder, tags=tags)
    saved = _saved_figures(monkeypatch)
    figures(load_runs(store), tmp_path / "f")
    top, bottom = saved["fig12_pc_daily_cost.png"].axes
    assert top.get_yscale() == "log"
    by_colour = {ln.get_color(): list(ln.get_ydata()) for ln in top.get_lines() if len(ln.get_ydata())}
    leg = bottom.get_legend()
    lines = {t.get_text(): by_colour[h.get_color()] for t, h in zip(leg.get_texts(), leg.legend_handles, strict=True)}
    assert lines == {"opt": [100, 300, 90], "rbc": [400, 9000, 300], "mpc-6": [150, 600, 120],
                     "dpc-3": [110, 2000, 95]}
    assert list(bottom.get_lines()[0].get_ydata()) == temps
    assert _legends_clear_of_data(saved["fig12_pc_daily_cost.png"]) == []


def test_learning_curves_colour_each_learner_alike_in_every_panel(store, tmp_path, monkeypatch):
    """TOU has RLC, MPC-CL and DPC, PC only MPC-CL and DPC: each learner keeps one colour across the panels
    (seaborn alone colours by order of appearance: each panel's first learner would take the same colour)."""
    mlflow.set_tracking_uri(store)
    for prog, learners in (("tou", ("rlc", "mpccl", "dpc")), ("pc", ("dpc", "mpccl"))):
        _fake_run(prog, "opt", 3, "s", 800.0)
        for c in learners:
            rid = _fake_run(prog, c, 3, "s", 900.0, rel=0.1, tags={"val_days": "7"})
            with mlflow.start_run(run_id=rid):
                for step, (cost, wall) in enumerate(((2000.0, 1.0), (1000.0, 2.0)), start=1):
                    mlflow.log_metrics({"val/cost_mean": cost, "train/wall_s": wall}, step=step)
    saved = _saved_figures(monkeypatch)
    figures(load_runs(store), tmp_path / "f")
    fig = saved["fig5_6_learning_curves.png"]
    colours: dict[str, set] = {}
    for ax in fig.axes:
        if ax.get_legend() is None:
            continue
        for text, handle in zip(ax.get_legend().get_texts(), ax.get_legend().legend_handles, strict=True):
            colours.setdefault(text.get_text(), set()).add(handle.get_color())
    assert set(colours) == {"rlc", "mpccl", "dpc"}
    assert all(len(c) == 1 for c in colours.values()), colours
    assert len({next(iter(c)) for c in colours.values()}) == 3


def test_fig7_stays_readable_when_one_controller_is_far_off(store, tmp_path, monkeypatch):
    """Two RLC seeds at +200% and +230% beside DPC's +2% and +3%: each seed a dot beside its cell's mean, no
    t band (over two seeds it spans the figure), and a symmetric log axis so DPC is not flattened onto 0."""
    mlflow.set_tracking_uri(store)
    _fake_run("tou", "opt", 3, "s", 800.0)
    for seed, (rlc, dpc) in enumerate(((2.0, 0.02), (2.3, 0.03))):
        _fake_run("tou", "rlc", 3, "s", 800.0 * (1 + rlc), rel=rlc, seed=seed)
        _fake_run("tou", "dpc", 3, "s", 800.0 * (1 + dpc), rel=dpc, seed=seed)
    saved = _saved_figures(monkeypatch)
    figures(load_runs(store), tmp_path / "f")
    tou = next(ax for ax in saved["fig7_rel_error_vs_lookahead.png"].axes if ax.get_title() == "TOU")
    assert tou.get_yscale() == "symlog"
    dots = sorted(tuple(xy) for c in tou.collections for xy in c.get_offsets())
    assert [x for x, _ in dots] == [3] * 4 and [y for _, y in dots] == pytest.approx([0.02, 0.03, 2.0, 2.3])
    lines = {ln.get_label(): ln for ln in tou.get_lines()}
    assert list(lines["rlc"].get_ydata()) == pytest.approx([2.15]) and list(lines["dpc"].get_ydata()) == [0.025]
    rtp = next(ax for ax in saved["fig7_rel_error_vs_lookahead.png"].axes if ax.get_title() == "RTP")
    assert rtp.get_yscale() == "linear"


def _day_artifacts(folder: Path, limit: bool) -> Path:
    """daily.csv and trajectories.parquet of two 12-step days, the second the hotter."""
    folder.mkdir(parents=True)
    rows = []
    for date, t_oa in (("2020-08-01", 28.0), ("2020-08-02", 33.0)):
        for step in range(12):
            row = {"date": date, "step": step, "T_supply": 12.0, "band_lo": 20.0, "band_hi": 24.5,
                   "p_chiller": 20.0 + step, "p_fan": 5.0, "p_total": 25.0 + step, "T_oa": t_oa}
            row |= {f"T_{z}": 22.0 + 0.1 * z + 0.05 * step for z in range(1, 6)}
            row |= {f"m_{z}": 0.5 * z for z in range(1, 6)}
            rows.append(row | ({"limit": 40.0} if limit else {}))
    pd.DataFrame(rows).to_parquet(folder / "trajectories.parquet", index=False)
    pd.DataFrame({"date": ["2020-08-01", "2020-08-02"], "mean_T_oa": [28.0, 33.0], "cost": [10.0, 12.0]}).to_csv(
        folder / "daily.csv", index=False)
    return folder


def test_hottest_day_legends_leave_the_data_clear_and_name_every_line(store, tmp_path, monkeypatch):
    mlflow.set_tracking_uri(store)
    mlflow.create_experiment("lbcx-pc", artifact_location=(tmp_path / "artifacts").as_uri())
    _fake_run("pc", "opt", 3, "s", 10.0, artifacts=_day_artifacts(tmp_path / "opt", limit=True))
    _fake_run("pc", "mpc", 3, "s", 11.0, rel=0.1, artifacts=_day_artifacts(tmp_path / "mpc", limit=True))
    saved = _saved_figures(monkeypatch)
    written = figures(load_runs(store), tmp_path / "f")
    assert {"fig9_11_hottest_pc_opt.png", "fig9_11_hottest_pc_mpc.png"} <= set(written)
    for name in ("fig9_11_hottest_pc_opt.png", "fig9_11_hottest_pc_mpc.png"):
        fig = saved[name]
        assert "2020-08-02" in fig.get_suptitle(), name
        assert _legends_clear_of_data(fig) == [], name
        labels = {t.get_text() for ax in fig.axes if ax.get_legend() for t in ax.get_legend().get_texts()}
        assert labels >= {*(f"T_{z}" for z in range(1, 6)), "comfort band", *(f"m_{z}" for z in range(1, 6)),
                          "T_supply", "p_chiller", "p_fan", "p_total", "limit"}, name


def _daily(folder: Path, costs, temps=30.0) -> Path:
    folder.mkdir(parents=True)
    dates = [f"2020-08-{d + 1:02d}" for d in range(len(costs))]
    pd.DataFrame({"date": dates, "cost": costs, "mean_T_oa": temps}).to_csv(folder / "daily.csv", index=False)
    return folder


def test_tables_carry_intervals_over_seeds_and_paired_days(store, tmp_path, monkeypatch):
    """Three DPC seeds: mean and Student's t interval of their errors; DPC against OPT and MPC paired on
    the same days; wins per day; the paper's DPC-3 claim checked from the store alone."""
    monkeypatch.chdir(tmp_path)  # the fake runs' artifacts (mlruns/) land here
    mlflow.set_tracking_uri(store)
    opt = [800.0, 900.0, 1000.0, 1100.0, 1200.0]
    _fake_run("tou", "opt", 12, "k", 1000.0, 0.0, _daily(tmp_path / "opt", opt))
    _fake_run("tou", "mpc", 3, "k", 1100.0, 0.1, _daily(tmp_path / "mpc", [c * 1.1 for c in opt]))
    for seed, rel in enumerate((0.01, 0.02, 0.03)):  # every day dearer than OPT by the seed's error
        days = _daily(tmp_path / f"dpc{seed}", [c * (1 + rel) for c in opt])
        _fake_run("tou", "dpc", 3, "k", 1000.0 * (1 + rel), rel, days, seed=seed,
                  tags={"val_days": "2020-07-25..2020-07-31 (7)"}, metrics={"val/cost_mean": 1.0})
    # A learner run made before the validation split (validated, no val_days tag) is left out.
    old = _fake_run("tou", "dpc", 3, "k", 5.0, -0.5, seed=0, metrics={"val/cost_mean": 1.0})
    # Read while MLflow points at another store: each run's days come from its own, and the URI stays.
    elsewhere = f"sqlite:///{tmp_path}/elsewhere.db"
    mlflow.set_tracking_uri(elsewhere)
    runs = load_runs(store)
    assert old not in set(runs["run_id"]) and "chose their checkpoint on the test days" in runs.attrs["left_out"][0]
    made = tables(runs, tmp_path / "out")
    assert mlflow.get_tracking_uri() == elsewhere
    dpc = made["rel_error"].set_index("controller").loc["dpc"]
    # mean 0.02, s = 0.01, t(0.975, 2) = 4.302653: half-width 0.0248414
    assert dpc["seeds"] == 3 and dpc["rel_error_vs_opt"] == pytest.approx(0.02)
    assert (dpc["rel_low"], dpc["rel_high"]) == pytest.approx((0.02 - 0.0248414, 0.02 + 0.0248414), abs=1e-6)
    assert dpc["rel_error (95% CI over seeds)"] == "0.0200 [-0.0048, 0.0448]"
    assert dpc["rel_by_seed"] == "0.01,0.02,0.03"  # in seed order, though the newest run (seed 2) comes first
    client = mlflow.MlflowClient(store)
    tou = client.get_experiment_by_name("lbcx-tou").experiment_id
    seeds = {r.info.run_id: r.data.tags["seed"] for r in client.search_runs([tou])}
    assert [seeds[i] for i in dpc["run_ids"].split(",")] == ["0", "1", "2"]  # the same order
    assert seeds[dpc["run_id"]] == "2"  # the newest seed's run
    cmp = made["comparisons"].set_index(["controller", "against"])
    # The same ratio on every day: the paired interval has no width.
    assert tuple(cmp.loc[("dpc", "opt"), ["rel_diff", "low", "high"]]) == pytest.approx((0.02, 0.02, 0.02))
    assert cmp.loc[("dpc", "mpc-3"), "rel_diff"] == pytest.approx(1.02 / 1.1 - 1)
    assert cmp.loc[("dpc", "opt"), "days"] == 5
    w = made["wins_tou"].set_index("wins")
    assert w.loc["opt", "dpc-3"] == 5 and w.loc["dpc-3", "mpc-3"] == 5 and w.loc["mpc-3", "opt"] == 0
    claims = made["paper_claims"].set_index("claim")["this store"]
    assert claims["DPC-3 is within a few percent (5%) of OPT on TOU."] == "reproduced"
    assert claims["MPC's error falls as its lookahead grows (Figure 7)."] == "not enough runs"
    assert "0.0200 [-0.0048, 0.0448]" in (tmp_path / "out" / "rel_error.md").read_text()


def test_claims_check_rlc_and_the_best_of_each_kind(store, tmp_path, monkeypatch):
    """Every kind on TOU, each dearer than OPT by its own ratio on every day: RLC-3 at +6% is within the
    paper's 10% and below MPC-3 and MPC-C-3; DPC is the best kind; RTP has no runs: not enough runs."""
    monkeypatch.chdir(tmp_path)
    mlflow.set_tracking_uri(store)
    opt = [800.0, 900.0, 1000.0, 1100.0, 1200.0]
    _fake_run("tou", "opt", 3, "k", 1000.0, 0.0, _daily(tmp_path / "opt", opt))
    ratios = {("mpc", 3): 0.10, ("mpc", 48): 0.04, ("mpcc", 3): 0.08, ("mpccl", 12): 0.05, ("dpc", 3): 0.02,
              ("rlc", 3): 0.06}
    for (c, k), rel in ratios.items():
        _fake_run("tou", c, k, "k", 1000.0 * (1 + rel), rel, _daily(tmp_path / f"{c}{k}", [x * (1 + rel) for x in opt]),
                  tags={"val_days": "2020-07-25..2020-07-31 (7)"} if c in ("mpccl", "dpc", "rlc") else None)
    claims = tables(load_runs(store), tmp_path / "out")["paper_claims"].set_index("claim")
    verdict = claims["this store"]
    assert verdict["RLC-3 is near OPT on TOU (within 10%; the paper: +10.1%)."] == "reproduced"
    rlc = "RLC, the one controller without a model, beats MPC and MPC-C at the short lookahead (K=3)."
    assert verdict[rlc] == "reproduced"
    assert "TOU RLC-3 vs MPC-3 -0.036" in claims.loc[rlc, "evidence (95% intervals)"]  # 1.06 / 1.10 - 1
    tou = "DPC is the best of its kind on TOU (Figure 8)."
    assert verdict[tou] == "reproduced"
    assert claims.loc[tou, "evidence (95% intervals)"].startswith(
        "TOU best of each kind: dpc-3 +2.0%, mpc-48 +4.0%, mpccl-12 +5.0%, rlc-3 +6.0%, mpcc-3 +8.0%")
    assert verdict["DPC and MPC are the two best kinds on RTP (Figure 8)."] == "not enough runs"


def test_runs_under_a_robustness_condition_stay_out_of_the_paper_tables(store, tmp_path, monkeypatch):
    """A noisy-forecast MPC run shares the paper cell's baseline key; the tables keep the perfect one."""
    monkeypatch.chdir(tmp_path)
    mlflow.set_tracking_uri(store)
    _fake_run("tou", "opt", 12, "k", 800.0)
    paper = _fake_run("tou", "mpc", 3, "k", 850.0, 0.0625)
    noisy = _fake_run("tou", "mpc", 3, "k", 900.0, 0.125)  # newer: it would win the cell
    mlflow.MlflowClient().log_param(noisy, "forecast.name", "noisy")
    mlflow.MlflowClient().log_param(paper, "forecast.name", "perfect")
    runs = load_runs(store)
    assert paper in set(runs["run_id"]) and noisy not in set(runs["run_id"])
    assert "under a robustness condition" in runs.attrs["left_out"][0] and noisy in runs.attrs["left_out"][0]


def _condition_run(tmp_path: Path, condition: str, controller: str, lookahead: int, key: str, costs, opt,
                   params: dict) -> str:
    """A FINISHED run under ``condition``: daily costs ``costs`` (hottest last), its error vs ``opt``."""
    folder = tmp_path / f"{condition}-{controller}-{len(list(tmp_path.iterdir()))}"
    days = _daily(folder, costs, temps=[26.0, 27.0, 28.0, 29.0, 33.0])
    run = _fake_run("tou", controller, lookahead, key, sum(costs) / len(costs), sum(costs) / sum(opt) - 1, days,
                    tags={"condition": condition})
    for name, value in params.items():
        mlflow.MlflowClient().log_param(run, name, value)
    return run


def test_robustness_section_regret_ranking_and_findings(store, tmp_path, monkeypatch):
    """MPC-48 beats RBC with perfect information (1% against 10% regret) but not under a noisy forecast
    (20%); under plant mismatch (its own OPT, another baseline key) it stays ahead.  The section's
    numbers, the swap, and the findings in words, from the store alone."""
    monkeypatch.chdir(tmp_path)
    mlflow.set_tracking_uri(store)
    opt = [800.0, 900.0, 1000.0, 1100.0, 1200.0]
    conditions = {"perfect": ("k", {}, 1.01),
                  "noise_mid": ("k", {"forecast.name": "noisy", "forecast.temp_k": "1.0"}, 1.2),
                  "mismatch_mid": ("m", {"plant.name": "perturbed", "plant.dynamics": "0.05"}, 1.02)}
    for cond, (key, params, mpc) in conditions.items():
        if cond != "noise_mid":  # a forecast changes no baseline: noise_mid's regret is against perfect's OPT
            _condition_run(tmp_path, cond, "opt", 12, key, opt, opt, params)
        _condition_run(tmp_path, cond, "rbc", 12, key, [c * 1.1 for c in opt], opt, params)
        hot = 1.05 if cond == "perfect" else mpc  # on the hottest day only, perfect information costs MPC 5%
        _condition_run(tmp_path, cond, "mpc", 48, key, [c * mpc for c in opt[:4]] + [opt[4] * hot], opt, params)
        if cond == "perfect":  # the paper's setting alone has no robustness section
            assert robustness.section(load_condition_runs(store), tmp_path / "alone") == []
    # A noisy run under the default tag is not the perfect condition's: left out, named.
    stray = _condition_run(tmp_path, "perfect", "rbc", 12, "k", opt, opt, {"forecast.name": "noisy"})
    runs = load_condition_runs(store)
    assert stray not in set(runs["run_id"]) and stray in runs.attrs["left_out"][0]
    families = runs.drop_duplicates("condition").set_index("condition")[["family", "severity"]]
    assert families.to_dict("index") == {"perfect": {"family": "perfect", "severity": 0.0},
                                         "noise_mid": {"family": "forecast", "severity": 1.0},
                                         "mismatch_mid": {"family": "plant", "severity": 0.05}}
    assert set(load_runs(store)["tags.condition"]) == {"perfect"}  # the paper's tables keep perfect information

    index = report(store, tmp_path / "out")
    regret = pd.read_csv(tmp_path / "out" / "robustness_regret.csv").set_index(["condition", "cell"])["regret"]
    assert regret[("noise_mid", "mpc-48")] == pytest.approx(0.2)
    assert regret[("mismatch_mid", "mpc-48")] == pytest.approx(0.02)  # against the perturbed plant's OPT
    assert regret[("perfect", "mpc-48")] == pytest.approx((3800 * 1.01 + 1200 * 1.05) / 5000 - 1)
    assert regret[(robustness.HOTTEST, "mpc-48")] == pytest.approx(0.05)  # 2020-08-05 alone
    forecast = pd.read_csv(tmp_path / "out" / "robustness_forecast.csv")
    assert list(forecast.columns) == ["program", "cell", "perfect", "noise_mid"]
    assert list(forecast["cell"]) == ["rbc", "mpc-48"] and forecast["noise_mid"].iloc[1] == "0.2000 [0.2000, 0.2000]"
    swaps = pd.read_csv(tmp_path / "out" / "robustness_ranking.csv")
    assert swaps[["condition", "ahead", "behind", "rank_perfect", "rank", "supported"]].values.tolist() == [
        ["noise_mid", "mpc-48", "rbc", 1, 2, True]]
    found = (tmp_path / "out" / "robustness_findings.md").read_text()
    assert "TOU, forecast error (noise_mid): rbc degrades least (regret +0.0 points on average), mpc-48 most" in found
    assert "TOU under noise_mid: rbc overtakes mpc-48 (mpc-48 rank 1 -> 2" in found
    text = index.read_text()
    assert "# Robustness" in text and "![fig_robust_forecast.png]" in text and "![fig_robust_plant.png]" in text


def test_robustness_figure_colours_each_kind_alike_and_tells_its_variants_apart():
    """Thirteen cells of five kinds (a commissioning grid's sensors figure): every variant of a kind takes
    the kind's colour of the paper's figures (mpc@identified is MPC's), and no two cells share colour,
    marker and line style.  Colouring by the cells' order gave MPC-48 and MPC-CL@identified one look."""
    cells = {"mpc": 48, "mpc@identified": 48, "mpc@oracle": 48, "mpc@adaptive": 48, "mpcc": 48, "mpccl": 12,
             "mpccl@identified": 12, "dpc": 3, "dpc+dr": 3, "dpc@identified": 3, "dpc@oracle": 3, "rlc": 3,
             "rlc@identified": 3}
    rows = [{"family": fam, "severity": sev, "condition": cond, "program": "tou", "controller": c,
             "cell": f"{c}-{k}", "regret": 0.05, "low": 0.04, "high": 0.06}
            for fam, sev, cond in (("perfect", 0.0, "perfect"), ("sensors", 0.05, "mismatch_mid + sensors 0.2 K"))
            for c, k in cells.items()]
    facts = ControllerFacts.of_runs(pd.DataFrame({"controller": list(cells)}).assign(
        **{TARGET: lambda d: [_target(kind_of(c)) for c in d["controller"]]}))
    fig = robustness.fig_regret(pd.DataFrame(rows), "sensors", facts)
    ax = fig.axes[0]
    looks = {}
    for handle, text in zip(*ax.get_legend_handles_labels(), strict=True):
        line = handle.lines[0]
        looks[text] = (line.get_color(), line.get_marker(), str(line.get_linestyle()))
    assert set(looks) == {f"{c}-{k}" for c, k in cells.items()}
    assert len(set(looks.values())) == len(cells), looks
    colours = palette(["mpc", "mpcc", "mpccl", "dpc", "rlc"], facts)
    assert colours == {"mpc": "C4", "mpcc": "C5", "mpccl": "C6", "dpc": "C7", "rlc": "C8"}  # their classes'
    for cell, (colour, _, _) in looks.items():
        assert colour == colours[kind_of(cell.rsplit("-", 1)[0])], cell
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert labels.index("mpc@oracle-48") < labels.index("mpcc-48") < labels.index("mpccl@identified-12")
    assert labels.index("dpc-3") < labels.index("dpc+dr-3")  # the plain cell first: the solid line
    assert looks["dpc-3"][1:] == ("o", "-")
    plt.close(fig)


def test_report_of_a_store_of_robustness_runs_alone_misses_no_paper_grid(store, tmp_path, monkeypatch):
    """A store with runs under a plant-mismatch condition only (as a commissioning grid writes): the report
    says its runs are robustness runs, lists no paper grid as missing, and scores the condition."""
    monkeypatch.chdir(tmp_path)
    mlflow.set_tracking_uri(store)
    opt = [800.0, 900.0, 1000.0, 1100.0, 1200.0]
    params = {"plant.name": "perturbed", "plant.dynamics": "0.05", "plant.seed": "0"}
    _condition_run(tmp_path, "mismatch_mid", "opt", 12, "m0", opt, opt, params)
    _condition_run(tmp_path, "mismatch_mid", "mpc", 48, "m0", [c * 1.3 for c in opt], opt, params)
    text = report(store, tmp_path / "out").read_text()
    assert "No runs of the paper grid here: only runs under robustness conditions" in text
    assert "No finished runs" not in text and "Missing runs of the paper grid" not in text
    regret = pd.read_csv(tmp_path / "out" / "robustness_regret.csv").set_index(["condition", "cell"])["regret"]
    assert regret[("mismatch_mid", "mpc-48")] == pytest.approx(0.3)
    # Published from that store given as --robust-store alone: no paper store is read or named, and the
    # provenance is the robustness store's.
    from lbcx.cli.reports import DEFAULT_STORE, main

    main(["results", "--robust-store", store, "--out", str(tmp_path / "pub")])
    text = (tmp_path / "pub" / "index.md").read_text()
    assert f"from the robustness store `{store}` alone: 2 runs at commit `unknown` (2)" in text
    assert "No store of the paper grid given: the robustness section alone." in text
    assert DEFAULT_STORE not in text and "Store: `" not in text and "No finished runs" not in text
    assert not (tmp_path / "runs").exists()  # the default store was not made
    assert pd.read_csv(tmp_path / "pub" / "robustness_regret.csv").equals(
        pd.read_csv(tmp_path / "out" / "robustness_regret.csv"))
    with pytest.raises(SystemExit):
        main(["tables", "--robust-store", store, "--out", str(tmp_path / "t")])
    assert not (tmp_path / "t").exists()


def test_robustness_pools_the_buildings_of_a_level_and_keeps_variants_apart(store, tmp_path, monkeypatch):
    """mismatch_mid on two buildings (plant seeds 0 and 1, each with its own OPT): MPC-48's regret is 2%
    on one and 6% on the other, so 4% pooled over the building-days, with the t interval over the two
    buildings; DPC trained with domain randomisation and DPC on an identified model are cells of their own;
    runs with noisy sensors a condition of their own, and published pages say where they came from."""
    from lbcx.reports.stats import seed_interval

    monkeypatch.chdir(tmp_path)
    mlflow.set_tracking_uri(store)
    opt = [800.0, 900.0, 1000.0, 1100.0, 1200.0]
    for cond, params in {"perfect": {}, "mismatch_mid": {"plant.name": "perturbed", "plant.dynamics": "0.05"}}.items():
        for plant_seed in ([None] if cond == "perfect" else [0, 1]):
            key = "k" if plant_seed is None else f"m{plant_seed}"
            own = params | ({} if plant_seed is None else {"plant.seed": str(plant_seed)})
            mpc = 1.0 if plant_seed is None else (1.02, 1.06)[plant_seed]
            _condition_run(tmp_path, cond, "opt", 12, key, opt, opt, own)
            _condition_run(tmp_path, cond, "mpc", 48, key, [c * mpc for c in opt], opt, own)
            _condition_run(tmp_path, cond, "dpc", 3, key, [c * 1.5 for c in opt], opt, own)
            _condition_run(tmp_path, cond, "dpc", 3, key, [c * 1.1 for c in opt], opt,
                           own | {"trainer.randomize_dynamics": "0.1"})
            _condition_run(tmp_path, cond, "dpc", 3, key, [c * 1.2 for c in opt], opt,
                           own | {"model.name": "identified"})
    _condition_run(tmp_path, "mismatch_mid", "mpcc", 48, "m0", [c * 1.03 for c in opt], opt,
                   {"plant.name": "perturbed", "plant.dynamics": "0.05", "plant.seed": "0"})  # one building only
    noisy = {"plant.name": "perturbed", "plant.dynamics": "0.05", "plant.seed": "0", "plant.sensor_k": "0.2"}
    _condition_run(tmp_path, "mismatch_mid", "opt", 12, "n0", opt, opt, noisy)
    _condition_run(tmp_path, "mismatch_mid", "mpc", 48, "n0", [c * 1.08 for c in opt], opt,
                   noisy | {"model.name": "oracle"})
    _condition_run(tmp_path, "perfect", "mpc", 48, "n0", opt, opt, noisy)  # not tagged with its condition
    runs = load_condition_runs(store)
    assert sorted(runs.loc[runs["condition"] == "mismatch_mid", "plant_seed"].unique()) == [0, 1]
    assert set(runs["controller"]) == {"opt", "mpc", "mpcc", "dpc", "dpc+dr", "dpc@identified", "mpc@oracle"}
    report(store, tmp_path / "out")
    regret = pd.read_csv(tmp_path / "out" / "robustness_regret.csv").set_index(["condition", "cell"])
    mpc = regret.loc[("mismatch_mid", "mpc-48")]
    assert mpc["buildings"] == 2 and mpc["days"] == 10 and mpc["regret"] == pytest.approx(0.04)
    mean, low, high, _ = seed_interval(pd.Series([0.02, 0.06]))
    assert (mpc["building_mean"], mpc["building_low"], mpc["building_high"]) == pytest.approx((mean, low, high))
    assert regret.loc[("mismatch_mid", "dpc+dr-3"), "regret"] == pytest.approx(0.1)
    assert regret.loc[("mismatch_mid", "dpc@identified-3"), "regret"] == pytest.approx(0.2)
    assert regret.loc[("mismatch_mid", "dpc-3"), "regret"] == pytest.approx(0.5)
    assert regret.loc[("perfect", "mpc-48"), "buildings"] == 1
    mpcc = regret.loc[("mismatch_mid", "mpcc-48")]  # run on one of the level's two buildings: its count is 1
    assert mpcc["buildings"] == 1 and mpcc["days"] == 5 and mpcc["regret"] == pytest.approx(0.03)
    # Noisy sensors are a condition of their own, against their own OPT, and leave the others as they were.
    noisy_mpc = regret.loc[("mismatch_mid + sensors 0.2 K", "mpc@oracle-48")]
    assert noisy_mpc["regret"] == pytest.approx(0.08) and noisy_mpc["buildings"] == 1
    assert noisy_mpc["family"] == "sensors" and noisy_mpc["severity"] == 0.05
    assert len(runs.attrs["left_out"]) == 1 and "give them +condition" in runs.attrs["left_out"][0]
    sensors = pd.read_csv(tmp_path / "out" / "robustness_sensors.csv")
    assert list(sensors.columns) == ["program", "cell", "perfect", "mismatch_mid + sensors 0.2 K"]
    assert "nan" not in (tmp_path / "out" / "robustness_regret.md").read_text()
    # Published: the stores and their runs' provenance named, nothing left of an earlier report.
    (tmp_path / "pub").mkdir()
    (tmp_path / "pub" / "fig9_11_hottest_tou_rlc.png").write_bytes(b"stale")
    text = results(store, tmp_path / "pub", robust_store=store).read_text()
    assert not (tmp_path / "pub" / "fig9_11_hottest_tou_rlc.png").exists()
    paper = len(load_runs(store))
    assert f"from the store `{store}`: {paper} runs at commit `unknown` ({paper})" in text
    assert f"robustness section from the store `{store}`: {len(runs)} runs at commit `unknown` ({len(runs)})" in text
    # make results reads each store once: the runs it has loaded are the ones the report is written from.
    import lbcx.reports.report as pages
    from lbcx.cli.reports import main

    calls = []

    def counted(owner, name):
        call = getattr(owner, name)
        monkeypatch.setattr(owner, name, lambda *a, **k: (calls.append(name), call(*a, **k))[1])

    for name in ("load_runs", "load_condition_runs"):
        counted(pages, name)
    counted(mlflow, "search_runs")  # each store's runs searched once
    main(["results", "--store", store, "--robust-store", store, "--out", str(tmp_path / "pub")])
    assert sorted(calls) == ["load_condition_runs", "load_runs", "search_runs", "search_runs"]
