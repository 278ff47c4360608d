"""Ray nodes on this machine, each started with ``ray start`` and stopped through its own processes only.

A multi-node Ray on one machine, for tests, benchmarks and trying a cluster set-up on a laptop: a head and
worker nodes, every one with its own ports and its own ``--temp-dir``, so they never meet another Ray that
runs here. ``ray stop`` would stop every Ray on the machine; ``stop_node`` kills only the processes whose
command line names the node's temp dir, and their descendants (the node's core workers and agents).

    python -m pifuzz_rllib.distributed.loopback head --record FILE [--num-cpus N] [--port P] [--dashboard-port D]
    python -m pifuzz_rllib.distributed.loopback stop --record FILE

are what deploy/local-head.sh and deploy/stop-head.sh run: the record (JSON) names the head's temp dir and
addresses, so the stop ends that head and nothing else.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import shutil
import socket
import subprocess
import sys
import tempfile
from pathlib import Path

import psutil

from pifuzz_rllib.core.errors import PifuzzError

HOST = "127.0.0.1"
# The ray CLI of this Python's environment, even when that environment's bin/ is not on PATH.
RAY = shutil.which("ray", path=os.path.dirname(sys.executable)) or "ray"


def free_ports(n: int) -> list[int]:
    """``n`` distinct TCP ports free on the loopback right now (held together while they are chosen)."""
    sockets = [socket.socket() for _ in range(n)]
    try:
        for s in sockets:
            s.bind((HOST, 0))
        return [s.getsockname()[1] for s in sockets]
    finally:
        for s in sockets:
            s.close()


def node_processes(temp_dir: str | Path) -> list[psutil.Process]:
    """The processes of the Ray node started with ``--temp-dir temp_dir``: those whose command line names it
    (GCS, raylet, dashboard, monitors), and their descendants (core workers, agents)."""
    mark = os.path.realpath(temp_dir)
    me = psutil.Process()
    spared = {me.pid, *(p.pid for p in me.parents())}  # this process and the shell that runs it name it too
    roots = []
    for p in psutil.process_iter(["cmdline"]):
        try:
            if p.pid not in spared and any(mark in arg for arg in p.info["cmdline"] or []):
                roots.append(p)
        except (psutil.NoSuchProcess, psutil.AccessDenied):
            continue
    found = {p.pid: p for p in roots}
    for p in roots:
        try:
            found.update({c.pid: c for c in p.children(recursive=True) if c.pid not in spared})
        except (psutil.NoSuchProcess, psutil.AccessDenied):
            continue
    return list(found.values())


def stop_node(temp_dir: str | Path, grace: float = 10.0) -> int:
    """SIGTERM the node's processes, then SIGKILL what is left after ``grace`` s; returns how many there were."""
    procs = node_processes(temp_dir)
    for p in procs:
        try:
            p.terminate()
        except psutil.NoSuchProcess:
            pass
    _, alive = psutil.wait_procs(procs, timeout=grace)
    for p in alive:
        try:
            p.kill()
        except psutil.NoSuchProcess:
            pass
    psutil.wait_procs(alive, timeout=grace)
    return len(procs)


@dataclasses.dataclass
class Node:
    """One ``ray start`` node: its temp dir, raylet port and what it offers."""

    temp_dir: Path
    node_manager_port: int
    num_cpus: float
    resources: dict[str, float]
    head: bool = False

    def raylet(self) -> psutil.Process | None:
        """The node's raylet process (None once it is gone)."""
        flag = f"--node_manager_port={self.node_manager_port}"
        for p in node_processes(self.temp_dir):
            try:
                if p.name() == "raylet" and flag in p.cmdline():
                    return p
            except psutil.NoSuchProcess:
                continue
        return None


NODE_PORTS = (
    "node-manager-port",
    "object-manager-port",
    "dashboard-agent-listen-port",
    "dashboard-agent-grpc-port",
    "runtime-env-agent-port",
    "metrics-export-port",
)
HEAD_PORTS = ("port", "dashboard-port", "ray-client-server-port")


class LoopbackCluster:
    """A head and worker nodes on 127.0.0.1, each a ``ray start`` of its own; ``stop()`` ends exactly them.

    ``env``: the environment of every ``ray start`` (e.g. ``RAY_AUTH_MODE``); the nodes' processes inherit it.
    """

    def __init__(self, root: str | Path | None = None, env: dict[str, str] | None = None):
        # Unix socket paths are short (about 100 bytes): the temp dirs go under a short root.
        self.root = Path(tempfile.mkdtemp(prefix="pifuzz-ray-", dir=root))
        self.env = {**os.environ, "RAY_USAGE_STATS_ENABLED": "0", **(env or {})}
        self.nodes: list[Node] = []
        self.gcs_port: int | None = None
        self.dashboard_port: int | None = None

    @property
    def address(self) -> str:
        """The GCS address drivers join (``pifuzz ... --address``)."""
        return f"{HOST}:{self.gcs_port}"

    @property
    def dashboard(self) -> str:
        """The dashboard and job server (``ray job submit --address``)."""
        return f"http://{HOST}:{self.dashboard_port}"

    def start_head(
        self,
        num_cpus: float,
        resources: dict[str, float] | None = None,
        object_store_mb: int = 200,
        port: int | None = None,
        dashboard_port: int | None = None,
        **flags,
    ) -> Node:
        """Start the head, with its dashboard and job server; ports not given are free ones; ``flags``: more
        ``ray start`` options."""
        given = {k: v for k, v in (("port", port), ("dashboard-port", dashboard_port)) if v}
        args = ["--head", "--dashboard-host=127.0.0.1"]
        return self._start(args, num_cpus, resources or {}, object_store_mb, flags, given)

    def add_node(self, num_cpus: float, resources: dict[str, float] | None = None, object_store_mb: int = 100) -> Node:
        """Start a worker node that joins the head."""
        if self.gcs_port is None:
            raise PifuzzError("start the head first")
        return self._start([f"--address={self.address}"], num_cpus, resources or {}, object_store_mb, {})

    def _start(self, args, num_cpus, resources, object_store_mb, flags, head_ports=None) -> Node:
        """``head_ports``: None for a worker node, else the head's ports given (the others are free ones)."""
        head = head_ports is not None
        temp_dir = Path(tempfile.mkdtemp(prefix="n", dir=self.root))
        # Every port of its own, chosen at once: defaults such as the agent's 52365 would collide with
        # another Ray here.
        names = NODE_PORTS + (HEAD_PORTS if head else ())
        ports = {**dict(zip(names, free_ports(len(names)))), **(head_ports or {})}
        if head:
            self.gcs_port, self.dashboard_port = ports["port"], ports["dashboard-port"]
        node = Node(temp_dir, ports["node-manager-port"], num_cpus, resources, head)
        cmd = [
            RAY,
            "start",
            *args,
            "--node-ip-address=127.0.0.1",
            f"--num-cpus={num_cpus:g}",
            f"--resources={json.dumps(resources)}",
            f"--object-store-memory={object_store_mb * 1024**2}",
            f"--temp-dir={temp_dir}",
            "--disable-usage-stats",
            *(f"--{k}={v}" for k, v in ports.items()),
            *(f"--{k.replace('_', '-')}={v}" for k, v in flags.items()),
        ]
        self.nodes.append(node)  # before it starts: stop() ends a half-started node too
        done = subprocess.run(cmd, env=self.env, capture_output=True, text=True)
        if done.returncode != 0:
            tail = (done.stderr or done.stdout).strip().splitlines()[-1:] or ["no output"]
            raise PifuzzError(f"ray start failed ({' '.join(args[:1])}): {tail[0]}")
        return node

    def kill_raylet(self, node: Node) -> None:
        """SIGKILL the node's raylet, as when its machine is lost; its workers die with it."""
        raylet = node.raylet()
        if raylet is None:
            raise PifuzzError(f"no raylet runs for the node in {node.temp_dir}")
        raylet.kill()
        raylet.wait(10)

    def stop(self, grace: float = 10.0) -> None:
        """Stop every node of this cluster, worker nodes first, by their own processes (see ``stop_node``)."""
        for node in reversed(self.nodes):
            stop_node(node.temp_dir, grace)
        self.nodes.clear()

    def __enter__(self) -> LoopbackCluster:
        return self

    def __exit__(self, *exc) -> None:
        self.stop()


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m pifuzz_rllib.distributed.loopback", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True)
    h = sub.add_parser("head", help="start a head on 127.0.0.1 and record it")
    h.add_argument("--record", required=True, help="JSON file naming the head (its temp dir and addresses)")
    h.add_argument("--num-cpus", type=float, default=os.cpu_count())
    h.add_argument("--port", type=int, help="GCS port (default: a free one)")
    h.add_argument("--dashboard-port", type=int, help="dashboard and job server port (default: a free one)")
    h.add_argument("--root", help="folder for the head's temp dir (default: the system's temporary folder)")
    s = sub.add_parser("stop", help="stop the head a record names, by its own processes")
    s.add_argument("--record", required=True)
    args = p.parse_args(argv)
    record = Path(args.record)
    try:
        if args.command == "head":
            if record.exists():
                raise PifuzzError(f"{record}: a recorded head may still run; stop it first (deploy/stop-head.sh)")
            cluster = LoopbackCluster(root=args.root)
            try:
                node = cluster.start_head(args.num_cpus, port=args.port, dashboard_port=args.dashboard_port)
            except BaseException:
                cluster.stop()
                raise
            record.parent.mkdir(parents=True, exist_ok=True)
            info = {"temp_dir": str(node.temp_dir), "address": cluster.address, "dashboard": cluster.dashboard}
            record.write_text(json.dumps(info))
            print(f"Ray head at {cluster.address}, dashboard and job server at {cluster.dashboard} -> {record}")
        else:
            if not record.is_file():
                raise PifuzzError(f"{record}: no head recorded (was it started with deploy/local-head.sh?)")
            temp_dir = json.loads(record.read_text())["temp_dir"]
            print(f"stopped {stop_node(temp_dir)} processes of the head in {temp_dir}")
            record.unlink()
    except PifuzzError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
