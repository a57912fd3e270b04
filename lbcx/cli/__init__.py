"""Command-line tools above the library: ``python -m lbcx.cli.NAME`` (``make`` targets call them).

* ``bench``: benchmarks beside the paper's Table 2 (``make bench``);
* ``reports``: the paper's tables and figures from the MLflow store (``make report``);
* ``identify``: a building's ROM from its operating data (``make identify``);
* ``tune_rbc``: grid-search the RBC schedules on the training days (``make rbc-search``);
* ``check_data``: whether the comfort problem binds on the generated inputs;
* ``ui``: MLflow's UI on a store (``make ui``).

Each is a thin entry point: its ``__main__`` block calls :func:`entry` with its ``main``, so the
project's own errors (a bad key, value or file) end the command in one line and exit status 2, as
``run.py`` does; ``HYDRA_FULL_ERROR=1`` shows the traceback instead.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable
from typing import Any


def entry(main: Callable[..., Any], *args: Any) -> None:
    """Run a command's ``main``; the project's own errors become one line on stderr and exit status 2."""
    from lbcx.config import ConfigError
    from lbcx.inputs.fetch import DataError

    try:
        main(*args)
    except (ConfigError, DataError) as err:
        if os.environ.get("HYDRA_FULL_ERROR") == "1":
            raise
        print(f"error: {err}", file=sys.stderr)
        sys.exit(2)
