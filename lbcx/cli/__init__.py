"""Command-line tools above the library: ``python -m lbcx.cli.NAME`` (``make`` targets call them).

* ``bench``: benchmarks beside the paper's Table 2 (``make bench``);
* ``reports``: the paper's tables and figures from the MLflow store (``make report``);
* ``identify``: a building's ROM from its operating data (``make identify``);
* ``tune_rbc``: grid-search the RBC schedules on the training days (``make rbc-search``);
* ``check_data``: whether the comfort problem binds on the generated inputs;
* ``ui``: MLflow's UI on a store (``make ui``).

Each is a thin entry point: its ``__main__`` block calls :func:`entry` with its ``main``, so the
project's own errors (a bad key, value or file) end the command in one line and exit status 2, as
``run.py`` does; ``HYDRA_FULL_ERROR=1`` shows the traceback instead.  A command composes its config
with :func:`compose`, whose errors for a bad override are the project's own.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from omegaconf import DictConfig


def one_line(text: str) -> str:
    """``text``'s non-blank lines, stripped, joined by spaces."""
    return " ".join(line.strip() for line in text.splitlines() if line.strip())


def compose(overrides: Sequence[str] = ()) -> DictConfig:
    """:func:`lbcx.config.compose_config`, where Hydra's error for a bad override (an option a config group
    does not have, an unknown key, a value of the wrong type, a malformed override) is a ConfigError
    of one line: Hydra's message without its search path, then its cause's first line."""
    from hydra.errors import HydraException

    from lbcx.config import ConfigError, compose_config

    try:
        return compose_config(list(overrides))
    except HydraException as err:
        msg = one_line(str(err).split("Config search path:")[0])
        if err.__cause__ is not None:
            msg += f" ({one_line(str(err.__cause__)).split(' full_key:')[0]})"
        raise ConfigError(msg) from err


def entry(main: Callable[..., Any], *args: Any) -> None:
    """Run a command's ``main``; the project's own errors become one line on stderr and exit status 2."""
    from lbcx.config import ConfigError
    from lbcx.inputs.fetch import DataError

    try:
        main(*args)
    except (ConfigError, DataError) as err:
        if os.environ.get("HYDRA_FULL_ERROR") == "1":
            raise
        print(f"error: {one_line(str(err))}", file=sys.stderr)
        sys.exit(2)
