"""Connect to Ray: an embedded local instance bound to loopback, or an existing cluster.

Embedded (no address): ``ray.init(num_cpus=workers, include_dashboard=False,
_node_ip_address="127.0.0.1")`` with a short temp dir (Ray's socket paths must stay under 107
bytes). Measured with Ray 2.61: ``_node_ip_address="127.0.0.1"`` alone is NOT enough, because
``ray.init`` maps a loopback address to the machine's routable one
(``services.resolve_ip_for_localhost``) and every service then listens there. Ray's local-only
mode (``RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER=0``, read by ``services.get_node_ip_address``) keeps the
node on 127.0.0.1; we switch it on for the embedded session only (the environment variable for
Ray's child processes, the constant for this process) and restore both afterwards. With it every
Ray socket listens on 127.0.0.1 (checked with ``ss -ltn``).

Which cluster, as Ray's own tools choose it (``resolve_address``): ``--address HOST:PORT`` when
given; else ``RAY_ADDRESS`` when set (``ray job submit`` sets it for its entrypoint); ``auto``
is the cluster ``ray start`` last started on this machine (Ray's own lookup: ``RAY_ADDRESS``,
then Ray's address file); ``local`` or nothing is the embedded session. A ``ray start``
cluster that merely runs on this machine is never joined unasked.

With an address, the GCS port is probed first so an unreachable cluster fails within seconds
with a ``ClusterError`` instead of hanging in ``ray.init``; a cluster of another Ray version
is refused with one line naming both versions (``check_versions``).
"""

from __future__ import annotations

import contextlib
import os
import socket
from typing import Callable, Iterator

from pipeline.errors import ClusterError

PROBE_TIMEOUT_S = 3.0
DEFAULT_TEMP_DIR = "/tmp/ray"


def parse_address(address: str, origin: str = "--address") -> tuple[str, int] | None:
    """(host, port) of ``host:port`` or ``ray://host:port``; None for ``auto``/``local``."""
    if address in ("auto", "local"):
        return None
    hostport = address.split("://", 1)[-1].rstrip("/")
    host, sep, port = hostport.rpartition(":")
    if not sep or not host or not port.isdigit():
        raise ClusterError(f"{origin} {address!r}: expected HOST:PORT (e.g. 127.0.0.1:6379), "
                           "ray://HOST:PORT or auto")
    return host.strip("[]"), int(port)


ADDRESS_ENV = "RAY_ADDRESS"


def resolve_address(address: str | None) -> tuple[str | None, str]:
    """(the cluster address to join or None for the embedded session, where it came from:
    ``--address``, ``RAY_ADDRESS`` or "" for none)."""
    origin = "--address"
    if not address:
        address, origin = os.environ.get(ADDRESS_ENV) or None, ADDRESS_ENV
    if not address or address == "local":
        return None, ""
    if address == "auto":
        try:  # as written (Ray's canonical form would map 127.0.0.1 to a routable address)
            from ray._private.services import get_ray_address_from_environment

            found = get_ray_address_from_environment("auto", None)
            if found and found != "auto":
                parse_address(found, f"{origin} auto")
                return found, origin
            raise ConnectionError("Could not find any running Ray instance.")
        except ClusterError:
            raise
        except Exception as exc:  # ConnectionError: none found
            first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
            raise ClusterError(f"{origin} auto: no single running Ray cluster found on this "
                               f"machine ({first[:200]}); start one with `ray start --head` "
                               "or give HOST:PORT") from None
    parse_address(address, origin)
    return address, origin


def is_loopback(address: str) -> bool:
    """True for a cluster address on this machine's loopback (joined in local-only mode, so the
    driver registers as 127.0.0.1 like a cluster started with --node-ip-address 127.0.0.1)."""
    target = parse_address(address)
    return target is not None and (target[0] in ("localhost", "::1")
                                   or target[0].startswith("127."))


def probe(address: str, timeout: float = PROBE_TIMEOUT_S, *, origin: str = "") -> None:
    """Raise ClusterError unless a TCP connection to the address's port opens in ``timeout``."""
    target = parse_address(address)
    if target is None:
        return
    try:
        with socket.create_connection(target, timeout=timeout):
            pass
    except OSError as exc:
        where = f" ({origin})" if origin and origin != "--address" else ""
        raise ClusterError(f"cannot reach a Ray cluster at {address}{where}: "
                           f"{exc.strerror or exc} (is `ray start --head` running there?)"
                           ) from None


def _temp_dir() -> str:
    path = os.environ.get("PIPELINE_RAY_TMPDIR", DEFAULT_TEMP_DIR)
    if len(path) > 40:
        raise ClusterError(f"Ray temp dir {path!r} is too long for Ray's socket paths "
                           "(keep it under 40 characters)")
    return path


LOCAL_ONLY_ENV = "RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER"

# An embedded session has no dashboard to read metrics or event statistics, so Ray's processes
# need not collect them, and on one node the raylet's housekeeping (resource reports to the GCS,
# GC, disk and memory checks, idle-worker reaping) can run every second instead of every 100-250
# ms. Measured idle on 2 cores: metrics and event stats off take Ray's background CPU from 5.6% to
# 4.7% of one core; the slower housekeeping halves the raylet's share (0.67% -> 0.33%). On 2
# cores that is CPU the workers get back. (Passed as a copy: ray.init adds keys to its dict.)
EMBEDDED_SYSTEM_CONFIG = {
    "enable_metrics_collection": False, "event_stats": False,
    "raylet_report_resources_period_milliseconds": 1000,
    "raylet_check_gc_period_milliseconds": 1000, "local_fs_monitor_interval_ms": 1000,
    "kill_idle_workers_interval_ms": 1000, "memory_monitor_refresh_ms": 1000,
}


@contextlib.contextmanager
def _loopback_only() -> Iterator[None]:
    """Ray's local-only mode (node address 127.0.0.1) for the duration of the block."""
    from ray._private import ray_constants

    old_env, old_const = os.environ.get(LOCAL_ONLY_ENV), ray_constants.ENABLE_RAY_CLUSTER
    os.environ[LOCAL_ONLY_ENV] = "0"
    ray_constants.ENABLE_RAY_CLUSTER = False
    try:
        yield
    finally:
        ray_constants.ENABLE_RAY_CLUSTER = old_const
        if old_env is None:
            os.environ.pop(LOCAL_ONLY_ENV, None)
        else:
            os.environ[LOCAL_ONLY_ENV] = old_env


def _init(address: str | None, workers: int | None, origin: str = "") -> None:
    import ray

    common = {"log_to_driver": False, "configure_logging": False}
    try:
        if address:
            probe(address, origin=origin)
            ray.init(address=address, **common)
            try:
                check_nodes()
            except BaseException:
                ray.shutdown()
                raise
        else:
            # address="local": always a new instance; without it ray.init joins any cluster
            # a `ray start` on this machine announced (another user's, or a test's)
            ray.init(address="local", num_cpus=workers or os.cpu_count() or 1,
                     include_dashboard=False,
                     _node_ip_address="127.0.0.1", _temp_dir=_temp_dir(),
                     _system_config=dict(EMBEDDED_SYSTEM_CONFIG), **common)
            _stop_log_monitor()
    except ClusterError:
        raise
    except Exception as exc:  # Ray raises ConnectionError, RuntimeError, ValueError ...
        text = " ".join(str(exc).split())[:400] or type(exc).__name__
        raise ClusterError(f"cannot start or join Ray ({address or 'embedded'}): {text}"
                           ) from None


def _stop_log_monitor() -> None:
    """Stop the embedded node's log monitor. It polls every worker's log file ten times a second
    to forward new lines to drivers; with ``log_to_driver=False`` nobody reads them (the files
    stay in the session's log folder), and its 1% of a core is taken from the workers on a
    2-core machine. ``ray.init`` has no switch for it (only ``ray start --include-log-monitor``),
    so it is stopped through the node object; a Ray without that method keeps it running."""
    import ray

    try:
        ray._private.worker._global_node.kill_log_monitor(check_alive=False)
    except Exception:  # another Ray version: the monitor costs CPU but nothing breaks
        pass


@contextlib.contextmanager
def ray_session(address: str | None = None, workers: int | None = None, *,
                notify: Callable[[str], None] | None = None) -> Iterator[int]:
    """Initialise Ray (unless it already is) and yield the cluster's CPU count.

    ``address``: see ``resolve_address``; ``notify`` hears which cluster was joined.
    Shuts Ray down on exit only if this call started it.
    """
    import ray

    if ray.is_initialized():
        yield int(ray.cluster_resources().get("CPU", 0))
        return
    address, origin = resolve_address(address)
    with contextlib.ExitStack() as stack:
        if not address or is_loopback(address):
            stack.enter_context(_loopback_only())
        _init(address, workers, origin)
        stack.callback(ray.shutdown)
        cpus = int(ray.cluster_resources().get("CPU", 0))
        if address and notify is not None:
            nodes = sum(1 for n in ray.nodes() if n.get("Alive"))
            notify(f"joined the Ray cluster at {address} ({origin}): {cpus} CPUs on {nodes} "
                   "node(s), every node with this driver's package, MuJoCo and Ray versions")
        yield cpus


NODE_CHECK_TIMEOUT_S = 60.0


def node_versions() -> dict[str, str]:
    """This process's package, MuJoCo and Ray versions ("" for what it cannot import)."""
    import importlib

    import pipeline

    out = {"package": pipeline.__version__}
    for mod in ("mujoco", "ray"):
        try:
            out[mod] = importlib.import_module(mod).__version__
        except Exception:  # not installed, or broken: "" (the check names it)
            out[mod] = ""
    return out


def version_mismatch(driver: dict[str, str], nodes: dict[str, dict[str, str]]) -> str:
    """One line naming the first node whose versions differ from the driver's ('' if none)."""
    for ip, seen in sorted(nodes.items()):
        for name in ("package", "mujoco", "ray"):
            if seen.get(name) != driver.get(name):
                has = f"{name} {seen.get(name)}" if seen.get(name) else f"no {name}"
                return (f"node {ip} has {has}, this driver {name} {driver.get(name)}: every "
                        "node needs the same package, MuJoCo and Ray versions")
    return ""


def check_nodes(timeout: float = NODE_CHECK_TIMEOUT_S) -> None:
    """Raise ClusterError unless every alive node of the joined cluster imports the package
    and has the driver's package, MuJoCo and Ray versions (one CPU-less task per node)."""
    import ray
    from ray.util.scheduling_strategies import NodeAffinitySchedulingStrategy

    probe_task = ray.remote(num_cpus=0, max_retries=0)(node_versions)
    nodes = {n["NodeID"]: n["NodeManagerAddress"] for n in ray.nodes() if n.get("Alive")}
    refs = {ip: probe_task.options(scheduling_strategy=NodeAffinitySchedulingStrategy(
        node, soft=False)).remote() for node, ip in nodes.items()}
    seen = {}
    for ip, ref in refs.items():
        try:
            seen[ip] = ray.get(ref, timeout=timeout)
        except ray.exceptions.GetTimeoutError:
            raise ClusterError(f"node {ip} did not answer within {timeout:.0f} s") from None
        except ray.exceptions.RayError as exc:
            raise ClusterError(f"node {ip} cannot run the package: {_cause(exc)}") from None
    problem = version_mismatch(node_versions(), seen)
    if problem:
        raise ClusterError(problem)


def _cause(exc: Exception) -> str:
    """The root of a Ray task error on one line, without Ray's terminal colours."""
    import re

    cause = getattr(exc, "cause", None) or exc
    text = re.sub(r"\x1b\[[0-9;]*m", "", str(cause))
    lines = [ln.strip() for ln in text.splitlines() if ln.strip()]
    first = next((ln for ln in lines if "Error" in ln or "error" in ln), lines[0] if lines else "")
    return f"{type(cause).__name__}: {first[:300]}" if first else type(cause).__name__
