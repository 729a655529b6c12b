"""One exception hierarchy for the whole tool.

Every error a user can cause (a bad manifest, clip file, argument or rig) is a ``PipelineError``
and also subclasses the matching builtin, so ``except ValueError`` keeps working for callers
that do not know this package. The message names the file, the field or line, and what was
expected; the CLI prints it on one line and exits with its ``exit_code`` (2 for bad input, 1
for the machine's faults: a full disk, a refused permission, a damaged run directory).
"""

from __future__ import annotations


class PipelineError(Exception):
    """Base of every error this package raises on purpose. ``exit_code``: what the CLI exits
    with (2: the input is wrong; 1: the machine or the files on it failed)."""

    exit_code = 2


class ConfigError(PipelineError, ValueError):
    """A value given to the tool is invalid (a sigma <= 0, K < 1, an unknown name, ...).

    ``field`` names the offending parameter or key path, e.g. ``sigma.P``.
    """

    def __init__(self, message: str, *, field: str | None = None, source: str | None = None):
        self.field = field
        self.source = source
        self.message = message  # without the source and field prefix
        prefix = ""
        if source:
            prefix += f"{source}: "
        if field:
            prefix += f"{field}: "
        super().__init__(prefix + message)


class ManifestError(ConfigError):
    """A manifest is invalid; ``source`` is the manifest file, ``field`` the key path."""


class RigError(ConfigError):
    """A rig folder is missing, unknown or inconsistent."""


class ClipError(ConfigError):
    """A clip (built-in, BVH or glTF) cannot be read or sampled as asked."""


class BoneMapError(ClipError):
    """A bone map names bones the clip file lacks, or maps too little of the rig."""


class ClusterError(PipelineError, ConnectionError):
    """A Ray cluster could not be reached or started."""


class ClusterLostError(ClusterError):
    """The Ray cluster went away mid-run (its head, the GCS, stopped answering): the machine's
    fault, not the input's. Every finished run is on disk; the same command resumes."""

    exit_code = 1


class StoreError(PipelineError, FileExistsError):
    """A run directory holds another manifest's run, or is otherwise unusable."""


class StoreDamagedError(StoreError):
    """A run directory's file cannot be read (truncated, corrupt): ``check`` lists them, and
    re-running the manifest repairs them."""

    exit_code = 1


class MachineError(PipelineError, OSError):
    """The machine refused a write or read: disk full, permission denied, read-only file
    system. The message names the path and the cause; nothing was left half-written."""

    exit_code = 1


def machine_error(exc: OSError, path, doing: str = "write") -> MachineError:
    """``MachineError('PATH: cannot write: No space left on device')`` for an OSError."""
    cause = exc.strerror or str(exc) or type(exc).__name__
    err = MachineError(f"{path}: cannot {doing}: {cause}")
    err.errno = exc.errno
    return err


class ValidationError(PipelineError, RuntimeError):
    """An exported file failed an external validator."""


def suggest(name: str, valid: list[str] | tuple[str, ...]) -> str:
    """A ' (did you mean X?)' hint for an unknown name, or '' when nothing is close."""
    import difflib

    close = difflib.get_close_matches(name, list(valid), n=1, cutoff=0.6)
    return f" (did you mean {close[0]!r}?)" if close else ""
