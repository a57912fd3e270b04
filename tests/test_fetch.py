"""Finding the published files: LBCX_DATA_DIR, the data/ cache, a mirror, and the one-line stop without them."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from lbcx.inputs.fetch import REGISTRY, DataError, fetch

ROOT = Path(__file__).resolve().parents[1]


def test_files_found_through_data_dir_are_cached_for_later_commands(tmp_path, monkeypatch):
    given = tmp_path / "given"
    given.mkdir()
    shutil.copy(fetch("real_time_price.csv"), given / "real_time_price.csv")  # wherever this checkout found it
    cache = tmp_path / "cache"
    monkeypatch.setenv("LBCX_CACHE_DIR", str(cache))
    monkeypatch.setenv("LBCX_DATA_DIR", str(given))
    src = fetch("real_time_price.csv")  # from LBCX_DATA_DIR
    assert src == given / "real_time_price.csv"
    assert (cache / "real_time_price.csv").read_bytes() == src.read_bytes()
    monkeypatch.delenv("LBCX_DATA_DIR")
    monkeypatch.setenv("LBCX_DATA_URL", "http://127.0.0.1:9/")  # a download would fail
    assert fetch("real_time_price.csv") == cache / "real_time_price.csv"
    (cache / "real_time_price.csv").write_text("DAP,RTP\n")  # a corrupted cache copy is refused
    with pytest.raises(DataError, match=r"real_time_price.csv: sha256 .* does not match"):
        fetch("real_time_price.csv")


def test_the_suite_without_data_stops_in_one_line(tmp_path):
    """No data reachable: pytest exits at once with one line naming what to set, no test run."""
    empty = tmp_path / "empty"
    empty.mkdir()
    env = {**os.environ, "LBCX_DATA_DIR": str(empty), "LBCX_CACHE_DIR": str(tmp_path / "cache"),
           "LBCX_DATA_URL": "http://127.0.0.1:9/"}
    proc = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
                           str(ROOT / "tests" / "test_building.py")],
                          capture_output=True, text=True, env=env, cwd=ROOT, timeout=120)
    out = proc.stdout + proc.stderr
    assert proc.returncode == 3, out
    lines = [ln for ln in out.splitlines() if "LBCX_DATA_DIR" in ln]
    assert len(lines) == 1 and "set LBCX_DATA_DIR to a folder holding models.p" in lines[0], out
    assert "Traceback" not in out and not re.search(r"\d+ (passed|failed|error)", out), out  # no test ran


@pytest.mark.slow
def test_a_clone_elsewhere_with_its_data_cached_needs_no_variable(tmp_path):
    """README's promise: once the first command has cached the data in the clone's data/, the tests need
    neither LBCX_DATA_DIR nor ../shared nor the network.  A clone of this checkout where no ../shared
    is beside it, its data/ filled, runs the data tests without the variable."""
    if not (ROOT / ".git").exists():
        pytest.skip("not a git checkout: nothing to clone")
    clone = tmp_path / "elsewhere" / "lbcx"
    subprocess.run(["git", "clone", "-q", str(ROOT), str(clone)], check=True, timeout=120)
    (clone / "data").mkdir(exist_ok=True)
    for name in REGISTRY:
        shutil.copy(fetch(name), clone / "data" / name)
    env = {k: v for k, v in os.environ.items() if k not in ("LBCX_DATA_DIR", "LBCX_CACHE_DIR", "PYTHONPATH")}
    env["LBCX_DATA_URL"] = "http://127.0.0.1:9/"  # nothing listens there: no download either
    where = subprocess.run([sys.executable, "-c", "import lbcx; print(lbcx.__file__)"], cwd=clone, env=env,
                           capture_output=True, text=True, check=True).stdout
    assert Path(where.strip()).is_relative_to(clone)  # the clone's code, not this checkout's
    proc = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "tests/test_data.py",
                           "tests/test_fetch.py", "-k", "not clone_elsewhere"],
                          cwd=clone, env=env, capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stdout[-4000:] + proc.stderr[-2000:]
