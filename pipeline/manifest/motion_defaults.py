"""Resolve a transition's "auto" settings when the manifest is read, through the defaults
policy (``pipeline.defaults``: ``classify`` says whether it moves, ``resolve`` what it gets).

After this, every ``RunSettings`` of a loaded manifest is concrete (no "auto" is left) and knows
whether its transition moves, and every ``TransitionDef`` carries its ``resolution`` (what was
chosen and why, for ``validate --explain``); the resolved manifest, run ids and specs spell out
what ran. A still transition on the thesis's method has exactly the settings it had before
these existed (same ids, seeds, results).
"""

from __future__ import annotations

from dataclasses import replace

from pipeline import defaults as policy
from pipeline.errors import ConfigError, ManifestError
from pipeline.manifest.model import StateDef, TransitionDef


def resolve(tr: TransitionDef, states: dict[str, StateDef], rig: str,
            source: str) -> TransitionDef:
    """``tr`` with its "auto" settings replaced by the policy's, and its ``resolution``."""
    s = tr.settings
    try:
        motion = policy.classify(rig, states[tr.source], states[tr.target])
    except ConfigError as exc:
        name = tr.source if exc.field == "source" else tr.target
        raise ManifestError(f"cannot load clip: {exc.message}", field=f"states.{name}.clip",
                            source=source) from None
    sigmas = {n: policy.AUTO if n in s.auto_sigmas else getattr(s.sigmas, n)
              for n in s.sigmas.NAMES}
    r = policy.resolve(motion, sigmas=sigmas, balance=s.balance, guess=s.guess, tail=s.tail,
                       strength=s.strength)
    settings = replace(s, balance=r.balance, guess=r.guess, tail=r.tail, sigmas=r.sigmas,
                       strength=r.strength, auto_sigmas=frozenset(), moving=motion.moves)
    return replace(tr, settings=settings, resolution=r)
