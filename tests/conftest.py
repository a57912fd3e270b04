"""Shared fixtures: the mirrored upstream data (LBCX_DATA_DIR) and short scenarios.

The published files are looked for as lbcx always does (``LBCX_DATA_DIR``, the ``data/`` cache,
``LBCX_DATA_URL`` or the network), with the ``shared/`` folder beside the checkout as the default
``LBCX_DATA_DIR``.  They are fetched once before any test: without them the session stops in one
line that says what to set, instead of failing every test that loads them.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
_default = ROOT.parent / "shared" / "data" / "nrel-lbc"
if not os.environ.get("LBCX_DATA_DIR") and _default.is_dir():
    os.environ["LBCX_DATA_DIR"] = str(_default)
os.environ.setdefault("MPLBACKEND", "Agg")


def pytest_configure(config):
    from lbcx.inputs.fetch import DataError, fetch_all

    try:
        fetch_all()
    except DataError as err:
        pytest.exit(f"lbcx tests need the paper's published data files: {err}", returncode=3)


@pytest.fixture
def store(tmp_path):
    """A fresh MLflow store for one test: sqlite in its ``tmp_path``."""
    return f"sqlite:///{tmp_path}/mlflow.db"


@pytest.fixture(scope="session")
def inputs():
    from lbcx.inputs import load_inputs

    return load_inputs()


@pytest.fixture(scope="session")
def building(inputs):
    return inputs.building


@pytest.fixture(scope="session")
def model():
    from lbcx.inputs.fetch import fetch, load_model

    return load_model(fetch("models.p"))


@pytest.fixture(scope="session")
def short_tou(inputs):
    """Two August days, 10:00-14:00 (48 steps): crosses the TOU peak at 12:00."""
    from lbcx.inputs import select_days
    from lbcx.inputs.programs import TOU
    from lbcx.inputs.scenario import make_scenario

    return make_scenario(inputs, TOU(), select_days("2020-08-03", "2020-08-04"), start_step=120, n_steps=48,
                         T0=24.0)
