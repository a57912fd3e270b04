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
    """The peak resident memory since :func:`reset_peak` (or since the process started), GB (1e9 bytes)."""
    try:
        for line in _STATUS.read_text().splitlines():
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) * 1024 / 1e9  # kB
    except OSError:
        pass
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return peak / 1e9 if sys.platform == "darwin" else peak * 1024 / 1e9  # bytes on macOS, kB elsewhere
