"""Peak resident memory of this process over a stretch of work (``train/peak_rss_gb``).

On Linux the kernel's high-water mark (``VmHWM``) is reset by writing 5 to
``/proc/self/clear_refs``, so a job's peak counts from the start of its own
training, not from an earlier job of the same worker process.  Elsewhere the
process's lifetime peak (``getrusage``) is what there is.  Child processes
(RLlib's env runners, the simulator's day workers) are not counted.
"""

from __future__ import annotations

import contextlib
import resource
import sys
from pathlib import Path

_STATUS = Path("/proc/self/status")
_CLEAR_REFS = Path("/proc/self/clear_refs")


def reset_peak() -> None:
    """Start the peak from the current resident memory (where the platform allows)."""
    with contextlib.suppress(OSError):
        _CLEAR_REFS.write_text("5")


def peak_rss_gb() -> float:
    """The peak resident memory since :func:`reset_peak` (or since the process started), GB."""
    try:
        for line in _STATUS.read_text().splitlines():
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 2**20  # kB
    except OSError:
        pass
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return peak / 2**30 if sys.platform == "darwin" else peak / 2**20  # bytes on macOS, kB elsewhere
