"""The names of the clip's end treatments and anchors (``docs/export.md``, "The end").

Light on purpose (no MuJoCo): the manifest and the CLI check names against these.
"""

from __future__ import annotations

END_TREATMENTS = ("inertialize", "planted", "linear")
DEFAULT_END = "planted"
ANCHORS = ("achieved", "goal")


def check_end(end: str) -> str:
    """``end`` if it names a treatment, else ValueError listing them."""
    if end not in END_TREATMENTS:
        raise ValueError(f"end must be one of {', '.join(END_TREATMENTS)}, got {end!r}")
    return end


def check_anchor(anchor: str) -> str:
    """``anchor`` if it names an anchor, else ValueError listing them."""
    if anchor not in ANCHORS:
        raise ValueError(f"anchor must be one of {ANCHORS}, got {anchor!r}")
    return anchor
