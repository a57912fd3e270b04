"""The paper's reported numbers (Biagioni et al. 2022, Table 2), printed beside ours.

Seconds; test times are per day (scenario), train times are totals.  Keys are
``(controller, lookahead in 5-minute steps)``; ``None`` for controllers
without a lookahead in the table.
"""

from __future__ import annotations

#: Table 2 test time per day (s): {(controller, K): {program: seconds}}.
TEST_S: dict[tuple[str, int | None], dict[str, float]] = {
    ("opt", None): {"tou": 25.5, "rtp": 15.6, "pc": 34.6},
    ("rbc", None): {"tou": 1.3e-2, "rtp": 1.3e-2, "pc": 1.3e-2},
    ("dpc", None): {"tou": 0.6, "rtp": 0.8, "pc": 0.8},
    ("rlc", None): {"tou": 1.4, "rtp": 1.4, "pc": 1.4},
    ("mpc", 48): {"tou": 434.0, "rtp": 478.2, "pc": 460.5},
    ("mpcc", 48): {"tou": 177.1, "rtp": 175.0, "pc": 230.3},
    ("mpc", 36): {"tou": 312.7, "rtp": 338.9, "pc": 330.8},
    ("mpcc", 36): {"tou": 135.6, "rtp": 134.3, "pc": 177.8},
    ("mpc", 24): {"tou": 190.9, "rtp": 198.7, "pc": 202.5},
    ("mpcc", 24): {"tou": 98.8, "rtp": 97.8, "pc": 125.4},
    ("mpc", 12): {"tou": 90.0, "rtp": 89.0, "pc": 94.4},
    ("mpcc", 12): {"tou": 61.4, "rtp": 61.6, "pc": 74.4},
    ("mpccl", 12): {"tou": 62.3, "rtp": 62.3, "pc": 77.3},
    ("mpc", 6): {"tou": 51.5, "rtp": 51.1, "pc": 51.0},
    ("mpcc", 6): {"tou": 47.7, "rtp": 47.7, "pc": 53.5},
    ("mpccl", 6): {"tou": 48.6, "rtp": 47.8, "pc": 55.0},
    ("mpc", 3): {"tou": 30.7, "rtp": 30.6, "pc": 29.6},
    ("mpcc", 3): {"tou": 40.4, "rtp": 40.5, "pc": 44.4},
    ("mpccl", 3): {"tou": 40.7, "rtp": 40.7, "pc": 44.9},
}

#: Table 2 training time (s, total).
TRAIN_S: dict[tuple[str, int | None], dict[str, float]] = {
    ("dpc", None): {"tou": 3890.5, "rtp": 4166.9, "pc": 3922.3},
    ("rlc", None): {"tou": 14400.0, "rtp": 14400.0, "pc": 14400.0},
    ("mpccl", 12): {"tou": 21365.7, "rtp": 21988.5, "pc": 25224.9},
    ("mpccl", 6): {"tou": 14740.3, "rtp": 14779.9, "pc": 17137.9},
    ("mpccl", 3): {"tou": 11986.7, "rtp": 12037.7, "pc": 13158.6},
}


def paper_test_s(controller: str, lookahead: int | None, program: str) -> float:
    """The paper's test time per day, NaN where the table has none."""
    return _published(TEST_S, controller, lookahead, program)


def paper_train_s(controller: str, lookahead: int | None, program: str) -> float:
    """The paper's training time, NaN where the table has none."""
    return _published(TRAIN_S, controller, lookahead, program)


def _published(table: dict[tuple[str, int | None], dict[str, float]], controller: str, lookahead: int | None,
               program: str) -> float:
    """The table's entry for the controller at ``lookahead``, or its entry without one (the paper gives DPC's and
    RLC's times, and OPT's and RBC's, for no K); NaN for neither."""
    row = table.get((controller, lookahead)) or table.get((controller, None)) or {}
    return row.get(program, float("nan"))
