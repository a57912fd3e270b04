"""Threads per job: torch's and the BLAS/OpenMP pools follow the cores a job was given.

Two jobs that each run as many threads as the machine has cores share the cores badly: OpenMP's
threads spin while waiting for a thread the other job holds, and a DPC epoch can take many times
its time alone (docs/decisions.md).  So each job sizes its pools to its own share: a launcher's
(joblib, Ray) says it through ``OMP_NUM_THREADS``; plain ``run.py`` processes started side by side,
as from two terminals, find each other through :func:`registered`'s lock files and split the cores,
and a job sized automatically takes its new share (:func:`rebalance`) as others start and end.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import IO

#: ``OMP_NUM_THREADS`` as the launcher left it, before :func:`use_threads` set it for this job's children.
_LAUNCHER_THREADS = os.environ.get("OMP_NUM_THREADS", "")
#: The threads :func:`use_threads` gave this job (None: not called yet).
_job_threads: int | None = None
#: Whether this job's threads follow its share (``threads`` left at null), see :func:`rebalance`.
_auto = False


#: Where this user's running ``run.py`` jobs each hold a locked file (:func:`registered`).
JOBS_DIR = Path(tempfile.gettempdir()) / f"lbcx-jobs-{os.getuid()}"
_registration: IO[str] | None = None


@contextlib.contextmanager
def registered() -> Iterator[None]:
    """Count this process among the running jobs while the block runs: a file in :data:`JOBS_DIR` it
    holds locked (the lock goes with the process, however it ends; a launcher's worker, which runs
    one job after another, counts only while it runs one)."""
    global _registration
    if _registration is not None:  # a job inside a job (a multirun's basic launcher): counted once
        yield
        return
    JOBS_DIR.mkdir(parents=True, exist_ok=True)
    path = JOBS_DIR / str(os.getpid())
    f = open(path, "w")  # noqa: SIM115  held open while the job runs
    fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
    _registration = f
    try:
        yield
    finally:
        _registration = None
        path.unlink(missing_ok=True)
        f.close()


def running_jobs() -> int:
    """The registered jobs still running (at least 1); files of jobs that have exited are removed."""
    n = 0
    for path in JOBS_DIR.glob("*") if JOBS_DIR.is_dir() else ():
        try:
            with open(path) as f:
                fcntl.flock(f, fcntl.LOCK_SH | fcntl.LOCK_NB)  # acquired: nobody holds it any more
            path.unlink(missing_ok=True)
        except BlockingIOError:
            n += 1
        except OSError:  # removed meanwhile
            continue
    return max(n, 1)


def cores_given() -> int:
    """The cores this process was given: ``OMP_NUM_THREADS`` where a launcher set it (joblib's loky
    workers: the machine's cores over ``n_jobs``; Ray tasks: their ``num_cpus``), else the CPUs it
    may run on (its affinity mask: ``taskset``, a container's cpuset) over the registered jobs
    running now (:func:`running_jobs`).  The launcher's share is read as the process started, so a
    job's own ``threads`` never becomes the next job's share in the same process."""
    if _LAUNCHER_THREADS.isdigit() and int(_LAUNCHER_THREADS) > 0:
        return int(_LAUNCHER_THREADS)
    cpus = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1
    return max(1, cpus // running_jobs())


def use_threads(threads: int | None) -> int:
    """Size this process's torch and BLAS/OpenMP pools to ``threads`` (None: :func:`cores_given`), and
    tell the processes it starts (``workers``, RLlib's env runners) through ``OMP_NUM_THREADS``."""
    global _auto
    n = threads or cores_given()
    _size_pools(n)
    _auto = threads is None
    return n


def _size_pools(n: int) -> None:
    import threadpoolctl
    import torch

    global _job_threads
    torch.set_num_threads(n)
    threadpoolctl.threadpool_limits(n)
    os.environ["OMP_NUM_THREADS"] = str(n)
    _job_threads = n


def rebalance() -> int:
    """Resize the pools of a job sized automatically to its share now (:func:`cores_given`): a run
    that started alone drops to its half when a second plain run starts, and takes the cores back
    when it ends.  Called between epochs; a job given ``threads`` keeps them."""
    if not _auto:
        return _job_threads or cores_given()
    n = cores_given()
    if n != _job_threads:
        _size_pools(n)
    return n


def per_worker(workers: int) -> int:
    """Threads for each of ``workers`` processes sharing this job's threads (its cores)."""
    return max(1, (_job_threads or cores_given()) // max(1, workers))
