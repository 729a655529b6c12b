"""One writer per run directory: ``RUN_DIR/.lock``, held with ``flock`` by the process writing.

The lock file holds its owner as JSON (pid, host, start time, command), so a second driver
refuses at once with an error naming the first. The kernel releases a ``flock`` when its
process dies, however it dies (SIGKILL included): a lock file whose lock nobody holds is stale,
and the next writer takes it over and says so. Within one process the lock is re-entrant
(``run`` holds it across the runs, the export and the report).

Limits: ``flock`` is per host on most network file systems before NFSv4; two machines writing
one shared run directory are not a supported setup anyway (only the driver writes it).
"""

from __future__ import annotations

import fcntl
import json
import os
import socket
import sys
import time
from pathlib import Path
from typing import Callable

from pipeline.errors import PipelineError, StoreError, machine_error

LOCK_NAME = ".lock"
_HELD: dict[str, "_Held"] = {}  # resolved run directory -> this process's hold on it


class LockedError(StoreError):
    """Another process is writing the run directory."""


class _Held:
    def __init__(self, fd: int, created_dir: bool):
        self.fd, self.created_dir, self.count = fd, created_dir, 1


def describe_owner(owner: dict) -> str:
    """'pid 123 on host h since 2026-01-01 12:00:00 (python -m pipeline run x.toml)'."""
    text = f"pid {owner.get('pid', '?')} on host {owner.get('host', '?')}"
    if owner.get("started"):
        text += f" since {owner['started']}"
    if owner.get("command"):
        text += f" ({owner['command']})"
    return text


def read_owner(root: str | Path) -> dict | None:
    """The owner recorded in ``root/.lock`` if some process holds the lock now, else None."""
    path = Path(root) / LOCK_NAME
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return None
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
        except BlockingIOError:
            return _owner(fd) or {}
        fcntl.flock(fd, fcntl.LOCK_UN)
        return None
    finally:
        os.close(fd)


def _owner(fd: int) -> dict:
    try:
        data = json.loads(os.pread(fd, 4096, 0).decode() or "{}")
    except (OSError, ValueError):
        return {}
    return data if isinstance(data, dict) else {}


def _me() -> dict:
    return {"pid": os.getpid(), "host": socket.gethostname(),
            "started": time.strftime("%Y-%m-%d %H:%M:%S"),
            "command": " ".join(["python -m pipeline", *sys.argv[1:]])[:300]}


class RunDirLock:
    """``with RunDirLock(run_dir, notify=print):`` holds the directory's lock for the block.

    Creates the directory if needed (and removes it again on release if it is then empty, so
    a refused or failed start leaves nothing behind). Raises ``LockedError`` naming the owner
    when another process holds the lock; ``notify`` hears of a stale lock taken over.
    """

    def __init__(self, root: str | Path, *, notify: Callable[[str], None] | None = None):
        self.root = Path(root)
        self.notify = notify
        self._key = ""

    def __enter__(self) -> "RunDirLock":
        self.acquire()
        return self

    def __exit__(self, *exc) -> None:
        self.release()

    def acquire(self) -> None:
        self._key = str(self.root.resolve())
        held = _HELD.get(self._key)
        if held is not None:
            held.count += 1
            return
        created = not self.root.exists()
        try:
            self.root.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise machine_error(exc, self.root, "create the directory") from None
        try:
            fd = self._lock_file()
        except OSError as exc:
            if created:
                _rmdir_if_empty(self.root)
            if isinstance(exc, PipelineError):
                raise
            raise machine_error(exc, self.root / LOCK_NAME, "lock the run directory") from None
        _HELD[self._key] = _Held(fd, created)

    def _lock_file(self) -> int:
        path = self.root / LOCK_NAME
        while True:
            fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                owner = _owner(fd)
                os.close(fd)
                raise LockedError(
                    f"{self.root} is being written by another driver: {describe_owner(owner)}; "
                    "wait for it to finish (or stop it) and run again") from None
            if _same_file(fd, path):  # not a file its last owner unlinked as we opened it
                break
            os.close(fd)
        try:
            old = _owner(fd)
            if old and self.notify is not None:
                self.notify(f"took over the lock of {self.root} from {describe_owner(old)}: "
                            "that process is gone")
            data = json.dumps(_me()).encode()
            os.ftruncate(fd, 0)
            os.pwrite(fd, data, 0)
            os.fsync(fd)
        except BaseException:
            os.close(fd)
            raise
        return fd

    def release(self) -> None:
        held = _HELD.get(self._key)
        if held is None:
            return
        held.count -= 1
        if held.count > 0:
            return
        del _HELD[self._key]
        path = self.root / LOCK_NAME
        try:
            if _same_file(held.fd, path):
                path.unlink()
        except OSError:  # a read-only or vanished directory: the kernel still drops the lock
            pass
        os.close(held.fd)
        if held.created_dir:
            _rmdir_if_empty(self.root)


def _same_file(fd: int, path: Path) -> bool:
    try:
        a, b = os.fstat(fd), os.stat(path)
    except OSError:
        return False
    return (a.st_dev, a.st_ino) == (b.st_dev, b.st_ino)


def _rmdir_if_empty(path: Path) -> None:
    try:
        path.rmdir()
    except OSError:  # not empty (or gone): keep it
        pass
