"""The benchmark's own bookkeeping (its timings are not tested: they live in `make bench`)."""

from __future__ import annotations

from dataclasses import replace

import pytest

from lbcx.bench import mpc, mpccl, suite
from lbcx.cli import bench


def test_bench_mpc_repeats_report_the_median_and_range_of_the_runs(monkeypatch):
    # The runs' controller times are replaced by known ones (5, 1, 2 s for the one day):
    # median 2 (the mean would be 2.67), range 1-5.
    times = iter([5.0, 1.0, 2.0])
    real = mpc.simulate

    def timed(ctrl, sc, *args, **kwargs):
        r = real(ctrl, sc, *args, **kwargs)
        return r if "lookahead" not in kwargs else replace(r, controller_time_s=next(times))  # not OPT's run

    monkeypatch.setattr(mpc, "simulate", timed)
    rows = mpc.bench_mpc(["tou"], days=1, lookaheads=[3], names=("mpcc",), repeats=3)
    assert len(rows) == 1
    row = rows[0]
    assert (row["s_per_day"], row["s_per_day_min"], row["s_per_day_max"]) == (2.0, 1.0, 5.0)
    assert row["failures"] == 0 and row["iterations_median"] > 0
    assert row["target_s"] != row["target_s"]  # NaN: no target at K=3


def test_bench_rejects_zero_repeats(capsys):
    with pytest.raises(SystemExit):
        bench.main(["mpc", "--repeats", "0"])
    assert "--repeats 0: expected at least 1" in capsys.readouterr().err


def test_bench_learner_sections_get_the_seeds_from_first_seed_on(monkeypatch):
    got = {}
    monkeypatch.setattr(suite, "reference_s", lambda: 0.0)
    for name in ("dpc", "mpccl", "rlc"):
        monkeypatch.setattr(suite, f"bench_{name}", lambda *a, _n=name, seeds, **k: got.update({_n: list(seeds)}) or [])
    bench.main(["dpc", "mpccl", "rlc", "--seeds", "2", "--first-seed", "1"])
    assert got == {"dpc": [1, 2], "mpccl": [1, 2], "rlc": [1, 2]}
    with pytest.raises(SystemExit):
        bench.main(["rlc", "--first-seed", "-1"])


def test_bench_keeps_the_last_checkpoint_of_a_training():
    from lbcx.learning import training

    class Counter:
        def __init__(self):
            self.history = []

        def state(self, epoch, episodes):
            return {"epoch": epoch, "episodes": episodes}

        def load(self, ckpt):
            return ckpt["epoch"], ckpt["episodes"]

    keeper = mpccl.LastCheckpoint()
    vals = iter([3.0, 1.0, 2.0])  # epoch 1 validates best; the last is epoch 2
    training.train(Counter(), lambda e, rng: [1.0], lambda: next(vals), {"epochs": 3, "val_every": 1,
                   "checkpoint_every": 1}, keeper, progress=False)
    assert keeper.last == {"epoch": 2, "episodes": 3}
