"""The names of the clip's end treatments, anchors and cut choices (``docs/export.md``, "The end").

Light on purpose (no MuJoCo): the manifest and the CLI check names against these.
"""

from __future__ import annotations

END_TREATMENTS = ("inertialize", "planted", "linear")
DEFAULT_END = "planted"
ANCHORS = ("achieved", "goal")
CUTS = ("search", "fitness")  # where the exported clip is cut (pipeline.export.cut)
DEFAULT_CUT = "search"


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


def check_cut(cut: str) -> str:
    """``cut`` if it names a cut choice, else ValueError listing them."""
    if cut not in CUTS:
        raise ValueError(f"cut must be one of {', '.join(CUTS)}, got {cut!r}")
    return cut
