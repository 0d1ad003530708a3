"""`dlo-drake reproduce --backend ray` on a local Ray instance and on a Ray head node reached
through RAY_ADDRESS: the same rows as the process pool, the head node always stopped after.

The head node is the test's own: `ray start --head --block` on the loopback address with a free
port and a temporary directory, in a session of its own, stopped by signalling that process
(never `ray stop`, which stops every Ray process of the user on the machine)."""

import json
import os
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest

from dlo_drake.studies.pool import comparable

pytest.importorskip("ray", reason="Ray is not installed (pip install 'dlo-drake[test]')")

ROOT = Path(__file__).parents[2]
STUDY = "concavity"  # The smallest study: 8 runs (4 scenarios, 2 controllers).
RUN_TIMEOUT_S = 180.0  # One `reproduce` of the study (a Ray instance starts in it).
HEAD_START_TIMEOUT_S = 60.0  # Until the head node's GCS accepts connections.
HEAD_STOP_TIMEOUT_S = 45.0  # Ray drains a node for up to 30 s on SIGTERM; then it is killed.
CPUS = 2


def reproduce(out: Path, backend: str, ray_address: str | None = None) -> tuple[list[dict], str]:
    """Run the study with 2 workers (limits skipped) on `backend`: its rows without the
    wall-time fields, and the backend its sweep records."""
    env = {key: value for key, value in os.environ.items() if key != "RAY_ADDRESS"}
    env["RAY_USAGE_STATS_ENABLED"] = "0"
    if ray_address is not None:
        env["RAY_ADDRESS"] = ray_address
    result = subprocess.run(
        [
            sys.executable,
            "-m",
            "dlo_drake.cli",
            "reproduce",
            "--study",
            STUDY,
            "--workers",
            str(CPUS),
            "--no-limits",
            "--quiet",
            "--backend",
            backend,
            "--out",
            str(out),
        ],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=RUN_TIMEOUT_S,
    )
    assert result.returncode == 0, result.stderr[-3000:]
    rows = json.loads((out / f"{STUDY}.json").read_text())
    backend_used = json.loads((out / f"{STUDY}_meta.json").read_text())["sweep"]["backend"]
    return [comparable(row) for row in rows], backend_used


@pytest.fixture(scope="module")
def pool_rows(tmp_path_factory):
    """The study's rows on the local process pool (2 workers)."""
    rows, backend = reproduce(tmp_path_factory.mktemp("pool"), "local")
    assert backend.startswith("local (process pool")
    assert len(rows) == 8 and all(row["outcome"] != "error" for row in rows)
    return rows


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def session_processes(session_id: int) -> list[int]:
    """The live (not zombie) processes of a session, by pid."""
    pids = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[3]) == session_id and fields[0] != "Z":
            pids.append(int(entry.name))
    return pids


@pytest.fixture
def ray_head():
    """A Ray head node on 127.0.0.1 (2 CPUs, no dashboard); its address. Stopped after, within
    HEAD_STOP_TIMEOUT_S: SIGTERM to `ray start --block` (which stops its processes, workers
    included), then SIGKILL to whatever of its session is still alive, and the test fails."""
    port = free_port()
    env = dict(os.environ, RAY_USAGE_STATS_ENABLED="0")
    env.pop("RAY_ADDRESS", None)
    with tempfile.TemporaryDirectory(prefix="ray") as temp_dir:
        head = subprocess.Popen(
            [
                Path(sys.executable).with_name("ray"),
                "start",
                "--head",
                "--block",
                "--node-ip-address",
                "127.0.0.1",
                "--port",
                str(port),
                "--num-cpus",
                str(CPUS),
                "--include-dashboard=false",
                "--disable-usage-stats",
                "--temp-dir",
                temp_dir,
                "--dashboard-agent-listen-port",
                str(free_port()),
            ],
            env=env,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            text=True,
            start_new_session=True,  # Its own session: what is left of it is found and killed.
        )
        try:
            deadline = time.monotonic() + HEAD_START_TIMEOUT_S
            while True:
                assert head.poll() is None, f"ray start exited: {head.stderr.read()[-3000:]}"
                try:
                    socket.create_connection(("127.0.0.1", port), timeout=1.0).close()
                    break
                except OSError:
                    assert time.monotonic() < deadline, "the Ray head node did not start"
                    time.sleep(0.1)
            yield f"127.0.0.1:{port}"
        finally:
            head.send_signal(signal.SIGTERM)
            deadline = time.monotonic() + HEAD_STOP_TIMEOUT_S
            while session_processes(head.pid) and time.monotonic() < deadline:
                time.sleep(0.1)
            left = session_processes(head.pid)
            for pid in left:
                os.kill(pid, signal.SIGKILL)
            head.wait(5.0)
            assert not left, f"the Ray head node's processes {left} had to be killed"


def test_a_local_ray_instance_gives_the_pool_s_rows(pool_rows, tmp_path):
    """`reproduce --backend ray` without RAY_ADDRESS starts a local 2-CPU Ray instance and
    writes exactly the process pool's rows (wall-time fields aside), in order."""
    rows, backend = reproduce(tmp_path, "ray")
    assert backend == f"ray (a local Ray instance, {CPUS} CPUs)"
    assert rows == pool_rows


def test_a_head_node_at_ray_address_gives_the_pool_s_rows(pool_rows, ray_head, tmp_path):
    """With RAY_ADDRESS set to a head node on the loopback address, `reproduce --backend ray`
    runs the study on that cluster and writes exactly the process pool's rows."""
    rows, backend = reproduce(tmp_path, "ray", ray_address=ray_head)
    assert backend == f"ray ({ray_head})"
    assert rows == pool_rows
