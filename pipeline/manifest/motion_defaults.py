"""Resolve a transition's "auto" settings (balance, guess, sigma.J) when the manifest is read.

``pipeline.motion.moving`` decides per transition whether it moves (its source or target
state's bones move faster than 0.25 m/s on average) and what that means: moving transitions
get the balance layer, the crossfade guess, sigma_J = 1000 and sigma_P = 0.05 (0.2 into a
moving target); still ones the thesis's method.
After this, every ``RunSettings`` of a loaded manifest is concrete (no "auto" is left) and knows
whether its transition moves, so the resolved manifest, run ids and specs spell out what ran; a
still transition on the thesis's method has exactly the settings it had before these existed
(same ids, seeds, results).
"""

from __future__ import annotations

from dataclasses import replace

from pipeline.errors import ManifestError, PipelineError
from pipeline.manifest.model import AUTO, StateDef, TransitionDef


def resolve(tr: TransitionDef, states: dict[str, StateDef], rig: str,
            source: str) -> TransitionDef:
    """``tr`` with its "auto" settings replaced by the motion's defaults."""
    s = tr.settings
    from pipeline.motion.moving import MOVING_SPEED, choose, state_speed

    moves = []
    for name in (tr.source, tr.target):
        st = states[name]
        try:
            speed = state_speed(rig, st.clip, st.at, st.bone_map, s.velocity_window)
        except PipelineError as exc:
            raise ManifestError(f"cannot load clip: {exc}", field=f"states.{name}.clip",
                                source=source) from None
        moves.append(speed > MOVING_SPEED)
    d, moving = choose(*moves), any(moves)
    settings = replace(s, balance=d.balance if s.balance == AUTO else s.balance,
                       guess=d.guess if s.guess == AUTO else s.guess,
                       sigmas=_sigmas(s, d), auto_sigmas=frozenset(), moving=moving)
    return replace(tr, settings=settings)


def _sigmas(s, d):
    """The settings' sigmas with the "auto" ones (J, P, S) replaced by the motion's defaults."""
    sigmas = s.sigmas
    for n in sorted(s.auto_sigmas):
        sigmas = sigmas.with_value(n, getattr(d, f"sigma_{n}"))
    return sigmas
