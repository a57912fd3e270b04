"""Uncertainty of the comparisons the reports print, with scipy.stats doing the statistics.

* over seeds: a learner's cell is several independent training runs; its error is given as the
  mean and Student's t interval of the mean over the seeds (:func:`seed_interval`);
* over days: two controllers scored on the same test days are compared day by day, the relative
  difference of their mean daily costs with a paired bootstrap interval over the days
  (:func:`paired_interval`, seeded, so a report is reproducible);
* :func:`wins`: on how many of the days each controller costs less than each other one.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pandas as pd
from scipy import stats

#: Level of every interval.
LEVEL = 0.95
#: Bootstrap resamples of :func:`paired_interval`.
RESAMPLES = 2000


def seed_interval(values: Sequence[float], level: float = LEVEL) -> tuple[float, float, float, int]:
    """``(mean, low, high, n)`` of ``values`` (one per seed): Student's t interval of the mean.

    One value has no spread to estimate: its interval is NaN.
    """
    v = np.asarray([x for x in values if np.isfinite(x)], dtype=float)
    n = len(v)
    if n == 0:
        return float("nan"), float("nan"), float("nan"), 0
    mean = float(v.mean())
    if n == 1:
        return mean, float("nan"), float("nan"), 1
    low, high = stats.t.interval(level, n - 1, loc=mean, scale=stats.sem(v))
    return mean, float(low), float(high), n


def _relative(a: np.ndarray, b: np.ndarray, axis: int = -1) -> np.ndarray:
    return np.mean(a, axis=axis) / np.mean(b, axis=axis) - 1.0


def paired_interval(a: Sequence[float], b: Sequence[float], seed: int = 0,
                    level: float = LEVEL) -> tuple[float, float, float]:
    """``(rel, low, high)``: ``mean(a) / mean(b) - 1`` over paired days, with a bootstrap interval.

    The days are resampled together (``paired``), so what varies from day to day for both
    controllers (the weather) does not widen the interval of their difference.
    """
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if a.shape != b.shape or a.ndim != 1:
        raise ValueError(f"paired_interval: two equal 1-d arrays of daily costs, got {a.shape} and {b.shape}")
    rel = float(_relative(a, b))
    if len(a) < 2 or np.allclose(a / b, a[0] / b[0], rtol=0, atol=1e-15):
        return rel, rel, rel  # no spread over days (one day, or the same ratio on every day)
    res = stats.bootstrap((a, b), _relative, paired=True, vectorized=True, n_resamples=RESAMPLES,
                          confidence_level=level, method="percentile", rng=np.random.default_rng(seed))
    return rel, float(res.confidence_interval.low), float(res.confidence_interval.high)


def wins(costs: pd.DataFrame) -> pd.DataFrame:
    """``costs``: one row per day, one column per controller.  Entry ``[i, j]``: the days on which
    ``i`` costs strictly less than ``j``."""
    names = list(costs.columns)
    values = costs.to_numpy(dtype=float)
    table = (values[:, :, None] < values[:, None, :]).sum(axis=0)
    return pd.DataFrame(table, index=pd.Index(names, name="wins"), columns=names)


def fmt(mean: float, low: float, high: float, digits: int = 3) -> str:
    """``mean [low, high]`` (the mean alone when the interval is NaN)."""
    if not np.isfinite(low):
        return f"{mean:.{digits}f}"
    return f"{mean:.{digits}f} [{low:.{digits}f}, {high:.{digits}f}]"
