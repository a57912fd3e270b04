"""Threads per job: torch's and the BLAS/OpenMP pools follow the cores a job was given.

Two jobs that each run as many threads as the machine has cores share the cores badly: OpenMP's
threads spin while waiting for a thread the other job holds, and a DPC epoch can take many times
its time alone (docs/decisions.md).  So each job sizes its pools to its own share.
"""

from __future__ import annotations

import os

#: ``OMP_NUM_THREADS`` as the launcher left it, before :func:`use_threads` set it for this job's children.
_LAUNCHER_THREADS = os.environ.get("OMP_NUM_THREADS", "")
#: The threads :func:`use_threads` gave this job (None: not called yet).
_job_threads: int | None = None


def cores_given() -> int:
    """The cores this process was given: ``OMP_NUM_THREADS`` where a launcher set it (joblib's loky
    workers: the machine's cores over ``n_jobs``; Ray tasks: their ``num_cpus``), else the CPUs it
    may run on (its affinity mask: ``taskset``, a container's cpuset).  Read as the process started,
    so a job's own ``threads`` never becomes the next job's share in the same process."""
    if _LAUNCHER_THREADS.isdigit() and int(_LAUNCHER_THREADS) > 0:
        return int(_LAUNCHER_THREADS)
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1


def use_threads(threads: int | None) -> int:
    """Size this process's torch and BLAS/OpenMP pools to ``threads`` (None: :func:`cores_given`), and
    tell the processes it starts (``workers``, RLlib's env runners) through ``OMP_NUM_THREADS``."""
    import threadpoolctl
    import torch

    global _job_threads
    n = threads or cores_given()
    torch.set_num_threads(n)
    threadpoolctl.threadpool_limits(n)
    os.environ["OMP_NUM_THREADS"] = str(n)
    _job_threads = n
    return n


def per_worker(workers: int) -> int:
    """Threads for each of ``workers`` processes sharing this job's threads (its cores)."""
    return max(1, (_job_threads or cores_given()) // max(1, workers))
