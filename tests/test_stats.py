"""Intervals over seeds and days, against hand-computed cases."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from lbcx.reports.stats import fmt, paired_interval, seed_interval, wins


def test_seed_interval_is_students_t():
    # mean 2, s = 1, sem = 1/sqrt(3); t(0.975, 2 dof) = 4.302653: half-width 2.484138
    mean, low, high, n = seed_interval([1.0, 2.0, 3.0])
    assert (mean, n) == (2.0, 3)
    assert low == pytest.approx(2.0 - 2.484138, abs=1e-6) and high == pytest.approx(2.0 + 2.484138, abs=1e-6)
    # One seed: a mean without an interval; NaNs (a failed run) are not counted.
    m1, l1, h1, n1 = seed_interval([0.05, float("nan")])
    assert (m1, n1) == (0.05, 1) and np.isnan(l1) and np.isnan(h1)
    assert fmt(m1, l1, h1) == "0.050" and fmt(mean, low, high, 2) == "2.00 [-0.48, 4.48]"


def test_paired_interval_resamples_days_together():
    rng = np.random.default_rng(1)
    b = rng.uniform(500.0, 1500.0, 31)  # days of very different cost (the weather)
    a = b * 1.05 + rng.normal(0.0, 5.0, 31)  # 5% dearer on every day, a little noise
    rel, low, high = paired_interval(a, b)
    assert rel == pytest.approx(a.mean() / b.mean() - 1)
    assert 0.04 < low < rel < high < 0.06  # paired: the spread of b over days does not widen it
    assert paired_interval(a, b) == (rel, low, high)  # seeded: the same interval every time
    # The same ratio on every day: no spread at all.
    assert paired_interval(b * 1.1, b) == pytest.approx((0.1, 0.1, 0.1))
    with pytest.raises(ValueError, match="two equal 1-d arrays"):
        paired_interval(a[:3], b)


def test_wins_counts_days_strictly_cheaper():
    costs = pd.DataFrame({"opt": [1.0, 2.0, 3.0], "mpc": [1.5, 2.0, 2.5]})
    t = wins(costs)
    assert t.loc["opt", "mpc"] == 1 and t.loc["mpc", "opt"] == 1  # a tie counts for neither
    assert t.loc["opt", "opt"] == 0
