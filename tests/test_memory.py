"""The peak resident memory a training run logs (train/peak_rss_gb)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from lbcx.resources.memory import peak_rss_gb, reset_peak


@pytest.mark.skipif(not Path("/proc/self/clear_refs").exists(), reason="needs Linux's /proc")
def test_the_peak_counts_from_its_reset():
    reset_peak()
    base = peak_rss_gb()
    block = np.ones(40_000_000)  # 0.32 GB (1e9 bytes), touched
    grown = peak_rss_gb()
    del block
    assert grown - base == pytest.approx(0.32, abs=0.05)
    assert peak_rss_gb() == pytest.approx(grown, abs=0.01)  # a peak, not the current size
    reset_peak()
    assert peak_rss_gb() < grown - 0.25  # the next job's peak starts afresh
