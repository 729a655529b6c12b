"""One exception hierarchy for the whole tool.

Every error a user can cause (a bad manifest, clip file, argument or rig) is a ``PipelineError``
and also subclasses the matching builtin, so ``except ValueError`` keeps working for callers
that do not know this package. The message names the file, the field or line, and what was
expected; the CLI prints it on one line and exits 2.
"""

from __future__ import annotations


class PipelineError(Exception):
    """Base of every error this package raises on purpose."""


class ConfigError(PipelineError, ValueError):
    """A value given to the tool is invalid (a sigma <= 0, K < 1, an unknown name, ...).

    ``field`` names the offending parameter or key path, e.g. ``sigma.P``.
    """

    def __init__(self, message: str, *, field: str | None = None, source: str | None = None):
        self.field = field
        self.source = source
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


class StoreError(PipelineError, FileExistsError):
    """A run directory holds another manifest's run, or is otherwise unusable."""


class ValidationError(PipelineError, RuntimeError):
    """An exported file failed an external validator."""


def suggest(name: str, valid: list[str] | tuple[str, ...]) -> str:
    """A ' (did you mean X?)' hint for an unknown name, or '' when nothing is close."""
    import difflib

    close = difflib.get_close_matches(name, list(valid), n=1, cutoff=0.6)
    return f" (did you mean {close[0]!r}?)" if close else ""
