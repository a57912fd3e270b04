"""Each controller's look in every figure of the reports: its colour and rank from its class's facts
(:class:`lbcx.reports.facts.ControllerFacts`), and the markers and line styles that tell apart lines that
coincide."""

from __future__ import annotations

from collections.abc import Iterable

from lbcx.reports.facts import ControllerFacts

#: Markers and line styles of the controllers that use the lookahead: hollow markers of other shapes and
#: shrinking sizes (nested where points coincide) and other dashes keep lines that coincide (MPC and MPC-C
#: often do) in sight.
MARKERS = ("o", "s", "^", "D", "v", "P")
MARKER_SIZES = (11, 7, 9, 5, 8, 6)
LINESTYLES = ("-", "--", "-.", ":", (0, (5, 1)), (0, (3, 1, 1, 1, 1, 1)))
#: Line styles of the levels of the controllers that do not use the lookahead (no marker).
LEVELS = (":", "--", "-.", (0, (1, 3)))
#: The first of matplotlib's ten colours (C0-C9) given to controllers whose class sets none: the one after
#: the built-in controllers' C0-C8.
NEXT_COLOUR = 9


def palette(names: Iterable[str], facts: ControllerFacts) -> dict[str, str]:
    """Each controller's colour, the same in every figure and panel: its class's ``colour``; the names whose
    class sets none take matplotlib's colours from :data:`NEXT_COLOUR` on, in sorted order (ten colours, so
    the second such name shares OPT's)."""
    names = list(names)
    others = sorted({c for c in names if facts[c].colour is None})
    return {c: facts[c].colour or f"C{(NEXT_COLOUR + others.index(c)) % 10}" for c in names}


def rank(name: str, facts: ControllerFacts) -> tuple[int, str]:
    """The key that sorts controllers as the figures show them: their class's ``order``, then by name."""
    return facts[name].order, name
