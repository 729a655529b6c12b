"""``python tests/fault_driver.py ARGS``: ``python -m pipeline ARGS`` that SIGKILLs itself at a
chosen point, for the fault-injection tests (``test_faults.py``). Nothing else changes: the
real CLI, the real embedded Ray, the real store.

``FAULT_KILL`` (environment) names the point; the run directory is the ``--out`` argument:

- ``ray-start``: right after the embedded Ray session started (the directory holds its lock);
- ``replace:N``: at the N-th atomic write into the run directory, its temporary file complete
  but not yet renamed over the target;
- ``write:N``: halfway through the data of the N-th atomic write (half a temporary file);
- ``export``: at the first file the export writes (``clips/``), before it is renamed.
"""

from __future__ import annotations

import os
import signal
import sys
from pathlib import Path


def _die() -> None:
    os.kill(os.getpid(), signal.SIGKILL)


def _inside(path, root: str) -> bool:
    try:
        return os.path.abspath(os.fspath(path)).startswith(root + os.sep)
    except TypeError:  # a file descriptor
        return False


def _install(point: str, root: str) -> None:
    kind, _, n = point.partition(":")
    count = {"n": 0}
    if kind == "ray-start":
        import pipeline.runner.cluster as cluster

        real_init = cluster._init

        def init_then_die(*args, **kwargs):
            real_init(*args, **kwargs)
            _die()

        cluster._init = init_then_die
    elif kind in ("replace", "export"):
        real_replace = os.replace

        def replace(src, dst, *args, **kwargs):
            if _inside(dst, root):
                count["n"] += 1
                if (kind == "replace" and count["n"] == int(n)) or \
                        (kind == "export" and _inside(dst, os.path.join(root, "clips"))):
                    _die()
            return real_replace(src, dst, *args, **kwargs)

        os.replace = replace
    elif kind == "write":
        real_write = os.write

        def write(fd, data):
            try:
                target = os.readlink(f"/proc/self/fd/{fd}")
            except OSError:
                target = ""
            if _inside(target, root):
                count["n"] += 1
                if count["n"] == int(n):
                    real_write(fd, bytes(data[:len(data) // 2]))
                    os.fsync(fd)
                    _die()
            return real_write(fd, data)

        os.write = write
    else:
        raise SystemExit(f"unknown FAULT_KILL point {point!r}")


def main() -> int:
    argv = sys.argv[1:]
    root = os.path.abspath(argv[argv.index("--out") + 1])
    point = os.environ.get("FAULT_KILL", "")
    if point:
        _install(point, root)
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
    from pipeline.cli import main as cli_main

    return cli_main(argv)


if __name__ == "__main__":
    sys.exit(main())
