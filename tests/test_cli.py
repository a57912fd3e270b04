"""The command-line entry points of lbcx/cli/: ``--help``, and bad input ending in one line and exit status 2.

Each command's bad input runs as ``python -m lbcx.cli.NAME`` in a temporary folder (what its ``__main__``
block does with the error is the behaviour); ``--help`` of an argparse command runs in-process.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

from lbcx.cli import entry
from lbcx.config import ConfigError
from lbcx.inputs.fetch import DataError

ROOT = Path(__file__).resolve().parents[1]
NO_PROGRAM = "In 'config': Could not find 'program/nope' Available options in 'program': pc rtp tou"


def cli(name: str, *args: str, cwd: Path) -> subprocess.CompletedProcess:
    """``python -m lbcx.cli.<name> <args>`` in ``cwd``, on this checkout, tracebacks off."""
    env = {k: v for k, v in os.environ.items() if k != "HYDRA_FULL_ERROR"}
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(ROOT), os.environ.get("PYTHONPATH")) if p)
    env["MPLBACKEND"] = "Agg"
    return subprocess.run([sys.executable, "-m", f"lbcx.cli.{name}", *args], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=120)


def one_error(proc: subprocess.CompletedProcess) -> str:
    """The one line a command ended in: exit status 2, nothing on stdout, one ``error:`` line on stderr."""
    assert proc.returncode == 2, proc.stderr
    assert proc.stdout == ""
    lines = proc.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), proc.stderr
    return lines[0]


def help_text(main, capsys) -> str:
    with pytest.raises(SystemExit) as exit_:
        main(["--help"])
    assert exit_.value.code == 0
    return capsys.readouterr().out


def trajectories(tmp_path: Path) -> pd.DataFrame:
    """Two days of 48 five-minute steps from 10:00 (2020-08-03 and -04) in identify's columns."""
    stamps = pd.date_range("2020-08-03 10:00", periods=48, freq="5min").append(
        pd.date_range("2020-08-04 10:00", periods=48, freq="5min"))
    return pd.DataFrame({"timestamp": stamps.strftime("%Y-%m-%d %H:%M:%S"),
                         **{f"T_{z}": 24.0 for z in range(1, 6)}, **{f"m_{z}": 0.5 for z in range(1, 6)},
                         "T_supply": 13.0, "T_oa": 30.0, **{f"Q_solar_{z}": 1.0 for z in range(1, 6)}})


def test_bench_help_names_the_command_and_a_bad_program_stops_it_before_any_section(tmp_path, capsys):
    from lbcx.cli import bench

    text = help_text(bench.main, capsys)
    assert text.startswith("usage: ") and "python -m lbcx.cli.bench" in text
    assert "Benchmarks, printed beside the paper's numbers (Table 2)." in text
    with pytest.raises(SystemExit) as exit_:
        bench.main(["opt", "nope"])
    assert exit_.value.code == 2
    assert capsys.readouterr().err.splitlines()[-1].endswith(
        "error: unknown section(s) ['nope']; expected any of ['opt', 'sim', 'mpc', 'dpc', 'parallel', 'mpccl', "
        "'rlc', 'identify', 'energyplus']")
    # stdout empty: not even the reference workload ran
    assert one_error(cli("bench", "opt", "--programs", "tou", "nope", cwd=tmp_path)) == f"error: {NO_PROGRAM}"


def test_check_data_help_and_a_misspelt_override(tmp_path):
    shown = cli("check_data", "--help", cwd=tmp_path)
    assert shown.returncode == 0 and shown.stderr == ""
    assert shown.stdout.startswith("Is the comfort problem binding?")
    assert "python -m lbcx.cli.check_data [override ...]" in shown.stdout
    assert one_error(cli("check_data", "lookahed=3", cwd=tmp_path)) == (
        "error: Could not override 'lookahed'. To append to your config use +lookahed=3 "
        "(Key 'lookahed' not in 'LbcxConfig')")


def test_identify_on_a_table_with_a_gap_names_the_gap_in_one_line(tmp_path):
    trajectories(tmp_path).drop(index=10).to_csv(tmp_path / "bms.csv", index=False)  # 2020-08-03 10:50 missing
    assert one_error(cli("identify", "bms.csv", cwd=tmp_path)) == (
        "error: bms.csv: day 2020-08-03 has a gap in its 5-minute steps at 2020-08-03 10:55:00")
    assert not (tmp_path / "runs").exists()  # no model file, no figure


def test_identify_help_a_missing_prior_and_an_empty_table(tmp_path, capsys):
    from lbcx.cli import identify

    assert "python -m lbcx.cli.identify DATA" in help_text(identify.main, capsys)
    good, empty = tmp_path / "bms.csv", tmp_path / "empty.csv"
    trajectories(tmp_path).to_csv(good, index=False)
    empty.write_text("")
    with pytest.raises(DataError, match=r"^--prior /no/such/model\.p: file not found"):
        identify.main([str(good), "--prior", "/no/such/model.p"])
    with pytest.raises(DataError, match=rf"^{re.escape(str(empty))}: not a readable csv table \(EmptyDataError: "):
        identify.main([str(empty)])


def test_tune_rbc_checks_every_program_before_writing_anything(tmp_path, capsys):
    from lbcx.cli import tune_rbc

    assert "python -m lbcx.cli.tune_rbc [program ...]" in help_text(tune_rbc.main, capsys)
    assert one_error(cli("tune_rbc", "tou", "nope", "--out", "grid", cwd=tmp_path)) == f"error: {NO_PROGRAM}"
    assert not (tmp_path / "grid").exists()


def test_ui_refuses_a_store_that_is_not_there_instead_of_creating_it(tmp_path, capsys):
    from lbcx.cli import ui

    assert "Serve an lbcx store in MLflow's UI" in help_text(ui.main, capsys)
    store = f"sqlite:///{tmp_path}/typo.db"
    assert one_error(cli("ui", "--store", store, "--no-serve", cwd=tmp_path)) == (
        f"error: --store {store}: no such file (a new, empty store would report nothing)")
    assert not (tmp_path / "typo.db").exists()


def test_reports_help_and_a_store_that_is_not_there(tmp_path, capsys):
    from lbcx.cli import reports

    assert "python -m lbcx.cli.reports [tables] [figures]" in help_text(reports.main, capsys)
    store = f"sqlite:///{tmp_path}/typo.db"
    proc = cli("reports", "--store", store, cwd=tmp_path)  # argparse's error: usage, then the one error line
    assert proc.returncode == 2 and proc.stdout == "" and "Traceback" not in proc.stderr
    assert proc.stderr.splitlines()[-1] == (
        f"reports.py: error: --store {store}: no such file (a new, empty store would report nothing)")


def test_entry_ends_the_projects_errors_in_one_line_and_status_2(monkeypatch, capsys):
    def fails(err: Exception) -> None:
        raise err

    monkeypatch.delenv("HYDRA_FULL_ERROR", raising=False)
    for err in (ConfigError("lookahead=0: must be\n  in 1..288"), DataError("x.csv: column 'T_1' missing")):
        with pytest.raises(SystemExit) as exit_:
            entry(fails, err)
        assert exit_.value.code == 2
        assert capsys.readouterr().err == f"error: {' '.join(str(err).split())}\n"
    with pytest.raises(KeyError):  # not the project's own: its traceback
        entry(fails, KeyError("x"))
    monkeypatch.setenv("HYDRA_FULL_ERROR", "1")
    with pytest.raises(DataError, match=r"^x\.csv: column 'T_1' missing$"):
        entry(fails, DataError("x.csv: column 'T_1' missing"))
