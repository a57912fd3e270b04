"""README's "A grid on a Ray cluster": a multirun attached with `address=auto` to a head from `ray start --head`.

The head is a real `ray start --head` on this machine, started and stopped by the fixture.  It is kept apart from
any other Ray on the machine: its own temp dir, ports and home (where `ray get-auth-token --generate` puts the
token that both the head and the driver read), RAY_ADDRESS naming it for `address=auto`, and on teardown only the
processes of its own session are stopped (no `ray stop`, which stops every Ray on the machine).
"""

from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from contextlib import ExitStack, suppress
from pathlib import Path

import mlflow
import pytest

ROOT = Path(__file__).resolve().parents[1]
RAY = str(Path(sys.executable).parent / "ray")


def _free_ports(n: int) -> list[int]:
    with ExitStack() as stack:
        socks = [stack.enter_context(socket.socket()) for _ in range(n)]
        for s in socks:
            s.bind(("127.0.0.1", 0))
        return [s.getsockname()[1] for s in socks]


def _stop(head: subprocess.Popen, temp_dir: str) -> None:
    """SIGTERM to the blocking `ray start` stops the processes it started; any left of them is killed."""
    if head.poll() is None:
        head.terminate()
        try:
            head.wait(timeout=30)
        except subprocess.TimeoutExpired:
            head.kill()
            head.wait(timeout=10)
    for pid in _ours(head.pid, temp_dir):
        with suppress(ProcessLookupError, PermissionError):
            os.kill(pid, signal.SIGKILL)


def _ours(pgid: int, temp_dir: str) -> list[int]:
    """The live processes of the head: in its process group (its own session), or naming its temp dir."""
    pids = []
    for proc in Path("/proc").glob("[0-9]*"):
        with suppress(OSError):
            # /proc/PID/stat: "pid (comm) state ppid pgrp ...", comm may hold spaces.
            state, _ppid, pgrp = (proc / "stat").read_text().rsplit(")", 1)[1].split()[:3]
            if state != "Z" and (int(pgrp) == pgid or temp_dir.encode() in (proc / "cmdline").read_bytes()):
                pids.append(int(proc.name))
    return pids


@pytest.fixture
def ray_head(tmp_path):
    """A one-node cluster with 2 CPUs, as README's `ray start --head` from `tmp_path/work`: (address, env, cwd)."""
    work = tmp_path / "work"
    home = tmp_path / "home"
    work.mkdir()
    home.mkdir()
    # Ray's temp dir holds unix sockets, whose paths must stay short: not under pytest's tmp_path.
    temp_dir = tempfile.mkdtemp(prefix="lbcx-ray-", dir="/tmp")
    env = {k: v for k, v in os.environ.items() if not k.startswith("RAY_")}
    env.update(HOME=str(home), RAY_USAGE_STATS_ENABLED="0")
    # The user's caches and settings (matplotlib's font list, for one) stay where they are.
    env.setdefault("XDG_CACHE_HOME", str(Path.home() / ".cache"))
    env.setdefault("XDG_CONFIG_HOME", str(Path.home() / ".config"))
    gen = subprocess.run([RAY, "get-auth-token", "--generate"], env=env, capture_output=True, text=True, timeout=60)
    assert gen.returncode == 0 and (home / ".ray" / "auth_token").is_file(), gen.stderr[-2000:]

    gcs, client, dashboard, agent = _free_ports(4)
    log = (tmp_path / "head.log").open("w")
    head = subprocess.Popen(
        [RAY, "start", "--head", f"--port={gcs}", "--num-cpus=2", "--include-dashboard=false",
         f"--temp-dir={temp_dir}", f"--ray-client-server-port={client}", f"--dashboard-port={dashboard}",
         f"--dashboard-agent-listen-port={agent}", "--block"],
        cwd=work, env=env, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
    try:
        # `ray start` writes the head's address here once the node is up.
        address_file = Path(temp_dir) / "ray_current_cluster"
        deadline = time.monotonic() + 90
        while not address_file.is_file() and head.poll() is None and time.monotonic() < deadline:
            time.sleep(0.5)
        assert address_file.is_file(), (tmp_path / "head.log").read_text()[-3000:]
        address = address_file.read_text().strip()
        yield address, {**env, "RAY_ADDRESS": address}, work
    finally:
        _stop(head, temp_dir)
        log.close()
        time.sleep(1)
        assert not _ours(head.pid, temp_dir), "processes of the test's Ray head outlived it"
        shutil.rmtree(temp_dir, ignore_errors=True)


@pytest.mark.slow
def test_multirun_attaches_to_a_running_cluster(ray_head, tmp_path):
    """README's command, `hydra/launcher=ray hydra.launcher.ray.init.address=auto`, runs a 2-job grid on the head,
    into the store the launching shell names with MLFLOW_TRACKING_URI (a path relative to where it was launched,
    not to the folder the tasks run in)."""
    address, env, work = ray_head
    launch = tmp_path / "launch"
    launch.mkdir()
    store = f"sqlite:///{launch}/store/mlflow.db"
    cmd = [sys.executable, str(ROOT / "run.py"), "-m", "hydra/launcher=ray", "hydra.launcher.ray.init.address=auto",
           "controller=rbc,constant", "days.test.limit=1", "days.start_step=120", "days.n_steps=12", "progress=false",
           "baseline=false", f"hydra.sweep.dir={tmp_path}/sweep"]
    out = subprocess.run(cmd, capture_output=True, text=True, cwd=launch, timeout=240,
                         env={**env, "MLFLOW_TRACKING_URI": "sqlite:///store/mlflow.db"})
    log = out.stdout + out.stderr
    assert out.returncode == 0, log[-3000:]
    assert f"Connecting to existing Ray cluster at address: {address}" in log  # not a Ray of its own
    mlflow.set_tracking_uri(store)
    runs = mlflow.search_runs(experiment_names=["lbcx-tou"])
    assert sorted(runs["tags.controller"]) == ["constant", "rbc"] and set(runs["status"]) == {"FINISHED"}
    assert runs["metrics.test/cost_mean"].notna().all() and (runs["metrics.test/cost_mean"] > 0).all()
    assert len(list((tmp_path / "sweep").glob("[01]-*"))) == 2  # each job's Hydra output dir
    assert not (work / "runs").exists() and not (work / "store").exists()  # only where the launch pointed


@pytest.mark.slow
def test_rlc_env_runners_spread_over_the_nodes_of_a_cluster(tmp_path):
    """`trainer.ray_address` attaches RLC to a running cluster (two 1-CPU nodes on this machine, Ray's own
    test cluster): its two env runners sample on different nodes, and the same PPO iteration runs there."""
    from ray.cluster_utils import Cluster

    from lbcx.config import compose_config
    from lbcx.experiment.assembly import build

    cluster = Cluster(initialize_head=True, head_node_args={"num_cpus": 1, "include_dashboard": False})
    try:
        cluster.add_node(num_cpus=1)
        cluster.wait_for_nodes()
        exp = build(compose_config([
            "controller=rlc", "lookahead=3", "days.train.limit=2", "days.val.limit=1", "days.start_step=120",
            "days.n_steps=24", "controller.hidden=[16]", "trainer.train_batch_size=96", "trainer.minibatch_size=48",
            "trainer.num_epochs=1", "trainer.iterations=1", "trainer.num_env_runners=2",
            "trainer.num_envs_per_env_runner=2", f"trainer.ray_address={cluster.address}", "progress=false"]))
        rlc = exp.controller()
        rlc._ray()
        algo = rlc.algorithm_config(exp.scenario("train")).build_algo()
        try:
            import ray

            nodes = algo.env_runner_group.foreach_env_runner(lambda r: ray.get_runtime_context().get_node_id(),
                                                             local_env_runner=False)
            assert len(nodes) == 2 and len(set(nodes)) == 2
            assert algo.train()["num_env_steps_sampled_lifetime"] == 96
        finally:
            algo.stop()
    finally:
        import ray

        ray.shutdown()
        cluster.shutdown()
