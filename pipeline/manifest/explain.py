"""What each transition of a loaded manifest resolved to, and why (``validate --explain``).

Per transition: its case in the defaults policy (``pipeline.defaults``: still, out of motion or
into motion) with the measured speed of each state that decided it, then every setting the
policy has a default for, each marked ``auto`` (the policy chose it for this case),
``default`` (not auto, and the policy's value) or ``set`` (the manifest's own value).
Returns lines; the CLI prints them.
"""

from __future__ import annotations

from pipeline import defaults as policy
from pipeline.manifest.model import Manifest, TransitionDef

def explain_lines(manifest: Manifest, chains) -> list[str]:
    """One block of lines per transition of ``manifest``; ``chains``: its expansion
    (``pipeline.jobs.expand``), for the samplers each transition runs."""
    lines = [f"defaults     per transition (a state moves above {policy.MOVING_SPEED:g} m/s; "
             f"auto: chosen for the case; default: the policy's; set: the manifest's)"]
    for tr in manifest.transitions:
        lines.extend(_transition_lines(manifest, tr, _samplers(chains, tr.name)))
    return lines


def _transition_lines(manifest: Manifest, tr: TransitionDef, samplers: str) -> list[str]:
    r, s = tr.resolution, tr.settings
    auto = r.auto if r is not None else frozenset()
    case = policy.DEFAULTS[r.motion.case if r is not None else policy.STILL]
    why = r.motion.why(tr.source, tr.target) if r is not None else "not resolved"
    varied = {sc.vary: sc for sc in manifest.schedules if tr.name in sc.transitions}

    def origin(setting: str, value, default) -> str:
        note = _origin(setting, auto, value, default)
        if setting in varied:
            sc = varied[setting]
            note += f"; schedule {sc.name}: " + ", ".join(f"{v:g}" for v in sc.values)
        return note

    values = {n: getattr(s.sigmas, n) for n in s.sigmas.NAMES}
    sigmas = ", ".join(f"{_sigma(n, v)} ({origin('sigma.' + n, v, getattr(case.sigmas, n))})"
                       for n, v in values.items())
    return [
        f"  {tr.name}: {why}",
        f"    sigma        {sigmas}",
        f"    balance      {policy.format_value('balance', s.balance)} "
        f"({origin('balance', s.balance, case.balance)})",
        f"    guess        {policy.format_value('guess', s.guess)} "
        f"({origin('guess', s.guess, case.guess)})",
        f"    tail         {policy.format_value('tail', s.tail)} "
        f"({origin('tail', s.tail, case.tail)})",
        f"    strength     {policy.format_value('strength', s.strength)} "
        f"({origin('strength', s.strength, case.strength)})",
        f"    min_duration {s.min_duration:g} s "
        f"({origin('min_duration', s.min_duration, policy.MIN_DURATION)})",
        f"    sampler      {samplers}",
        f"    end          {manifest.export_end} "
        f"({origin('end', manifest.export_end, policy.END)})",
        f"    cut          {manifest.export_cut} "
        f"({origin('cut', manifest.export_cut, policy.CUT)})",
    ]


def _sigma(name: str, value: float) -> str:
    """'P 0.05 m', 'S off'."""
    text = policy.format_value(f"sigma.{name}", value)
    unit = policy.SIGMA_UNITS[name] if text != "off" else ""
    return f"{name} {text}" + (f" {unit}" if unit else "")


def _origin(setting: str, auto: frozenset[str], value, default) -> str:
    """'auto' when the policy chose ``setting`` for this case; 'set' when the manifest gave a
    setting that may be "auto" (or one that differs from the policy's value); else 'default'."""
    if setting in auto:
        return policy.AUTO
    if setting in policy.AUTO_SETTINGS:
        return "set"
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
