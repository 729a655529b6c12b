"""Atomic file writes and their digests (the run directory's only way of writing files).

Every file is written to a temporary file in the same folder, synced, then ``os.replace``d over
the target, so a crash, Ctrl-C or a full disk never leaves a half file under the real name
(only, after a SIGKILL, a ``.NAME.XXXX.tmp`` that the next writer removes). Each write returns
the (size, CRC-32) of what it wrote; ``file_digest`` computes the same for a file on disk.
A refused write (disk full, permission denied, read-only file system) is a ``MachineError``
that names the path and the cause.
"""

from __future__ import annotations

import io
import os
import tempfile
import zipfile
import zlib
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from pipeline.errors import MachineError, StoreError, machine_error

TMP_SUFFIX = ".tmp"
# what reading a damaged .npy/.npz or Parquet file raises
READ_ERRORS = (OSError, ValueError, EOFError, KeyError, zipfile.BadZipFile, pa.ArrowException)

def atomic_write_bytes(path: Path, data: bytes) -> tuple[int, int]:
    """Write ``data`` to ``path`` via a temporary file in the same folder and ``os.replace``;
    returns (size in bytes, CRC-32) of what was written.

    An OSError (disk full, permission denied, read-only file system) becomes a MachineError
    naming ``path``; the temporary file is removed and ``path`` keeps its old content.
    """
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=TMP_SUFFIX, dir=path.parent)
    except OSError as exc:
        raise machine_error(exc, path) from None
    try:
        try:
            view = memoryview(data)
            while view:  # os.write may write less than asked
                view = view[os.write(fd, view):]
            os.fsync(fd)
        finally:
            os.close(fd)
        # mkstemp makes 0600 files; results are meant to be shared (umask still applies)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
    except BaseException as exc:
        Path(tmp).unlink(missing_ok=True)
        if isinstance(exc, OSError) and not isinstance(exc, MachineError):
            raise machine_error(exc, path) from None
        raise
    return len(data), zlib.crc32(data)


def atomic_write_table(path: Path, table: pa.Table) -> tuple[int, int]:
    sink = io.BytesIO()
    pq.write_table(table, sink, compression="zstd")
    return atomic_write_bytes(path, sink.getvalue())


def atomic_save_arrays(path: Path, arrays: dict[str, np.ndarray]) -> tuple[int, int]:
    """``numpy.savez`` of plain arrays (refuses object arrays, so loading needs no pickle)."""
    sink = io.BytesIO()
    for k, v in arrays.items():
        if np.asarray(v).dtype == object:
            raise StoreError(f"checkpoint array {k!r} has dtype object; expected plain arrays")
    np.savez(sink, **{k: np.asarray(v) for k, v in arrays.items()})
    return atomic_write_bytes(path, sink.getvalue())


def atomic_save_npy(path: Path, array: np.ndarray) -> tuple[int, int]:
    sink = io.BytesIO()
    np.save(sink, np.asarray(array), allow_pickle=False)
    return atomic_write_bytes(path, sink.getvalue())


def load_arrays(path: Path) -> dict[str, np.ndarray]:
    with np.load(path, allow_pickle=False) as z:
        return {k: z[k] for k in z.files}


def is_temp_name(name: str) -> bool:
    """A temporary file ``atomic_write_bytes`` left behind (its writer was killed)."""
    return name.startswith(".") and name.endswith(TMP_SUFFIX)


def file_digest(path: Path) -> tuple[int, int]:
    """(size in bytes, CRC-32) of a file, as ``atomic_write_bytes`` returns them."""
    crc, size = 0, 0
    with open(path, "rb") as fh:
        while chunk := fh.read(1 << 20):
            crc, size = zlib.crc32(chunk, crc), size + len(chunk)
    return size, crc
