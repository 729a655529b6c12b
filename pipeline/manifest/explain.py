"""What each transition of a loaded manifest resolved to, and why (``validate --explain``).

Per transition: its case in the defaults policy (``pipeline.defaults``: still, out of motion or
into motion) with the measured speed of each state that decided it, then every setting the
policy has a default for, each marked ``auto`` (the policy chose it for this case),
``default`` (not auto, and the policy's value) or ``set`` (the manifest's own value). Returns lines;
the CLI prints them.
"""

from __future__ import annotations

from pipeline import defaults as policy
from pipeline.manifest.model import Manifest, TransitionDef

def explain_lines(manifest: Manifest, chains) -> list[str]:
    """One block of lines per transition of ``manifest``; ``chains``: its expansion
    (``pipeline.jobs.expand``), for the samplers each transition runs."""
    lines = [f"defaults     per transition (auto: chosen by its motion, {policy.MOVING_SPEED:g} "
             f"m/s mean bone speed; default: the policy's; set: the manifest's)"]
    for tr in manifest.transitions:
        lines.extend(_transition_lines(manifest, tr, _samplers(chains, tr.name)))
    return lines


def _transition_lines(manifest: Manifest, tr: TransitionDef, samplers: str) -> list[str]:
    r, s = tr.resolution, tr.settings
    auto = r.auto if r is not None else frozenset()
    case = policy.DEFAULTS[r.motion.case if r is not None else policy.STILL]
    why = r.motion.why(tr.source, tr.target) if r is not None else "not resolved"
    sigmas = ", ".join(_sigma(n, getattr(s.sigmas, n), auto, getattr(case.sigmas, n))
                       for n in s.sigmas.NAMES)
    return [
        f"  {tr.name}: {why}",
        f"    sigma        {sigmas}",
        f"    balance      {policy.format_value('balance', s.balance)} "
        f"({_origin('balance', auto, s.balance, case.balance)})",
        f"    guess        {policy.format_value('guess', s.guess)} "
        f"({_origin('guess', auto, s.guess, case.guess)})",
        f"    min_duration {s.min_duration:g} s "
        f"({_origin('', auto, s.min_duration, policy.MIN_DURATION)})",
        f"    sampler      {samplers}",
        f"    end          {manifest.export_end} "
        f"({_origin('', auto, manifest.export_end, policy.END)})",
    ]


def _sigma(name: str, value: float, auto: frozenset[str], default: float) -> str:
    """'P 0.05 m (auto)', 'S off (auto)'."""
    text = policy.format_value(f"sigma.{name}", value)
    unit = f" {policy.SIGMA_UNITS[name]}" if text != "off" and policy.SIGMA_UNITS[name] else ""
    return f"{name} {text}{unit} ({_origin('sigma.' + name, auto, value, default)})"


def _origin(setting: str, auto: frozenset[str], value, default) -> str:
    """'auto' when the policy chose ``setting`` for this case, else 'default' or 'set'."""
    if setting in auto:
        return policy.AUTO
    return "default" if value == default else "set"


def _samplers(chains, transition: str) -> str:
    """The samplers a transition's chains run, per schedule: 'cma (default)' or
    'single: cma; jerk: sequential'."""
    by_schedule: dict[str, list[str]] = {}
    for c in chains:
        job = c.runs[0]
        if job.transition == transition:
            names = by_schedule.setdefault(job.schedule, [])
            if job.sampler not in names:
                names.append(job.sampler)
    parts = []
    for schedule, names in by_schedule.items():
        default = policy.SAMPLER if schedule == "single" else policy.SCHEDULE_SAMPLER
        origin = "default" if names == [default] else "set"
        parts.append(f"{schedule}: {', '.join(names)} ({origin})")
    return "; ".join(parts) or "none (no chain runs it)"
