"""What a run logs: the contract (lbcx/tracking/contract.py), README's list of it, and a run of each kind."""

from __future__ import annotations

import re
from pathlib import Path

import mlflow
import pytest

from lbcx.app import run
from lbcx.config import compose_config
from lbcx.tracking import contract

ROOT = Path(__file__).resolve().parents[1]
SHORT = ["days.test.limit=1", "days.train.limit=1", "days.val.limit=1", "days.start_step=120", "days.n_steps=24",
         "progress=false", "lookahead=3"]
EVERY_NAME = {n for kind in (contract.EVERY_RUN, contract.TRAINS, contract.LEARNS, contract.SOLVES,
                             contract.WHERE_THEY_APPLY) for n in (*kind.tags, *kind.metrics, *kind.artifacts)}


def readme_section() -> str:
    text = (ROOT / "README.md").read_text()
    start = text.index("**What a run logs**")
    return text[start:text.index("\n\n", start)]  # the paragraph


def test_readme_lists_the_contract_and_nothing_else():
    section = readme_section()
    named = set(re.findall(r"`([^`]+)`", section))
    assert EVERY_NAME - named == set()  # every name the contract holds is in README's list ...
    listed = {n for n in named if re.fullmatch(r"(test|train|val|model)/\w+", n)}
    assert listed - EVERY_NAME == set()  # ... and every metric README lists is in the contract


@pytest.mark.parametrize("controller,extra,kinds", [
    ("constant", [], ()),
    ("opt", [], ("solves",)),
    ("rbc", [], ("trains",)),
    ("dpc", ["trainer.epochs=1", "controller.hidden=[16]", "trainer.compile_steps=0"],
     ("trains", "learns")),
])
def test_a_run_of_each_kind_logs_what_the_contract_says(controller, extra, kinds, store, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    row = run(compose_config([*SHORT, f"controller={controller}", *extra, f"mlflow.tracking_uri={store}"])).iloc[-1]
    mlflow.set_tracking_uri(store)
    logged = contract.expected(*(k in kinds for k in ("trains", "learns", "solves")))
    assert contract.missing(row["run_id"], logged) == []
    for absent in {"trains", "learns", "solves"} - set(kinds):  # what the other kinds add, this run lacks
        more = contract.expected(*(k in kinds or k == absent for k in ("trains", "learns", "solves")))
        assert contract.missing(row["run_id"], more) != []
