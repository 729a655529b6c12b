"""The cluster's nodes as the driver sees them during a run: which were lost, which joined.

``NodeWatch.poll()`` asks Ray's GCS for the node table (``ray.nodes()``) at most every
``every_s`` seconds and returns what changed since the last look: a node that was alive and is
not any more was lost (its raylet died or the machine went away: Ray re-runs the tasks it held,
and any finished result only it stored, on the other nodes), a node seen for the first time
joined (it gets work: the scheduler's in-flight limit follows the cluster's CPUs). Plain data
out; the driver reports it (progress line, run summary, ``cluster.json`` for the report).
"""

from __future__ import annotations

import socket
import time
from dataclasses import dataclass, field

import ray

from pipeline.errors import ClusterLostError

WATCH_S = 2.0
HEAD_TIMEOUT_S = 3.0  # s: a head that does not accept a connection in this time is lost


@dataclass(frozen=True)
class NodeChange:
    """What changed: ``lost``/``joined`` node addresses, and the alive nodes' CPUs now."""

    lost: tuple[str, ...] = ()
    joined: tuple[str, ...] = ()
    cpus: int = 0

    def describe(self) -> str:
        parts = [f"node {ip} lost: its runs run again on the other nodes" for ip in self.lost]
        parts += [f"node {ip} joined" for ip in self.joined]
        return "; ".join(parts) + f" ({self.cpus} CPUs now)"


@dataclass
class NodeWatch:
    every_s: float = WATCH_S
    alive: dict[str, str] = field(default_factory=dict)  # node id -> address
    lost: list[str] = field(default_factory=list)
    joined: list[str] = field(default_factory=list)
    _next: float = 0.0

    gcs: tuple[str, int] | None = None  # the head's GCS (host, port)

    def __post_init__(self) -> None:
        self.alive = {k: ip for k, (ip, _) in _alive_nodes().items()}
        self._next = time.monotonic() + self.every_s
        host, _, port = str(ray.get_runtime_context().gcs_address).rpartition(":")
        self.gcs = (host, int(port)) if port.isdigit() else None

    def poll(self, *, force: bool = False) -> NodeChange | None:
        """What changed since the last poll (None when nothing did, or it is not yet time).
        Raises ClusterLostError when the head's GCS no longer accepts connections (Ray itself
        would end this process after a minute of trying)."""
        if not force and time.monotonic() < self._next:
            return None
        self._next = time.monotonic() + self.every_s
        self._check_head()
        nodes = _alive_nodes()
        lost = tuple(ip for k, ip in self.alive.items() if k not in nodes)
        joined = tuple(ip for k, (ip, _) in nodes.items() if k not in self.alive)
        self.alive = {k: ip for k, (ip, _) in nodes.items()}
        if not lost and not joined:
            return None
        self.lost += lost
        self.joined += joined
        return NodeChange(lost, joined, int(sum(c for _, c in nodes.values())))


    def _check_head(self) -> None:
        if self.gcs is None:
            return
        try:
            socket.create_connection(self.gcs, timeout=HEAD_TIMEOUT_S).close()
        except OSError as exc:
            raise ClusterLostError(
                f"lost the Ray cluster: its head (GCS at {self.gcs[0]}:{self.gcs[1]}) does not "
                f"answer ({exc.strerror or exc}); every finished run is on disk: run the same "
                "command against a running cluster to resume") from None


def _alive_nodes() -> dict[str, tuple[str, float]]:
    """node id -> (address, CPUs) of the nodes the GCS lists as alive."""
    return {n["NodeID"]: (n["NodeManagerAddress"], float(n.get("Resources", {}).get("CPU", 0)))
            for n in ray.nodes() if n.get("Alive")}


CLUSTER_FILE = "cluster.json"


def record_session(root, *, nodes_lost: list[str], nodes_joined: list[str],
                   runs_rerun: int) -> None:
    """Append this driver session's cluster events to ``root/cluster.json`` (``sessions``: one
    entry per session in which nodes were lost or joined or runs ran again; read by the
    report's run health)."""
    import json
    from datetime import datetime, timezone
    from pathlib import Path

    from pipeline.atomic import atomic_write_bytes

    path = Path(root) / CLUSTER_FILE
    sessions = read_sessions(path)
    sessions.append({"ended_at": datetime.now(timezone.utc).isoformat(timespec="seconds"),
                     "nodes_lost": nodes_lost, "nodes_joined": nodes_joined,
                     "runs_rerun": runs_rerun})
    atomic_write_bytes(path, json.dumps({"sessions": sessions}, indent=2).encode())


def read_sessions(path) -> list[dict]:
    """``cluster.json``'s sessions ([] when there is none or it cannot be read)."""
    import json

    try:
        sessions = json.loads(open(path, encoding="utf-8").read()).get("sessions", [])
    except (OSError, ValueError, AttributeError):
        return []
    return [s for s in sessions if isinstance(s, dict)]
