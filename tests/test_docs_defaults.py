"""The default numbers the docs state agree with the defaults policy (``pipeline.defaults``):
README, docs/manifest.md, docs/moving.md, docs/design.md, docs/export.md, docs/samplers.md and
docs/tutorial.md.

Each statement below is a pattern in one document (matched on its text with every run of
whitespace, and the ``#`` of wrapped TOML comments, read as one space) whose groups must equal
the policy's values, everywhere it occurs, and occur at least once: a changed default fails
here until the docs say the new number, and a reworded statement fails until its pattern
follows. ``docs/manifest.md`` carries the per-case table ``defaults_table()`` verbatim.
"""

from __future__ import annotations

import math
import re

import pytest

from pipeline import defaults as policy
from pipeline.paths import project_root

STILL, OUT, CYCLE, INTO, SUPPORTED = (policy.DEFAULTS[c] for c in (
    policy.STILL, policy.OUT_OF_MOTION, policy.OUT_OF_PLACE_CYCLE, policy.INTO_MOTION,
    policy.OUT_OF_SUPPORT))
NUM = r"([\d.]+)"


def _guess(case=OUT) -> tuple:
    g = case.guess
    return g.delay, g.blend, g.lead, g.torque


def _no_slip(case) -> str:
    """The docs' words for a foot-slip goal that is off ("no foot-slip goal")."""
    return "no foot-slip goal" if math.isinf(case.sigmas.S) else f"sigma_S {case.sigmas.S:g}"


STATEMENTS = {
    "docs/manifest.md": [
        (r"\*moves\* faster than ([\d.]+) m/s when", (policy.MOVING_SPEED,)),
        (r"`min_duration` \(s, default ([\d.]+)\)", (policy.MIN_DURATION,)),
        (r"`min_duration` is ([\d.]+) s", (policy.MIN_DURATION,)),
        (rf"min_duration = {NUM} # s, the shortest transition", (policy.MIN_DURATION,)),
        (rf"samples = {NUM} # evaluations per run", (policy.SAMPLES,)),
        (rf"random_samples = {NUM} # uniform random samples", (policy.RANDOM_SAMPLES,)),
        (rf"batch_size = {NUM} # samples asked", (policy.BATCH_SIZE,)),
        (rf"control_points = {NUM} # K", (policy.CONTROL_POINTS,)),
        (rf"velocity_window = {NUM} # s, dt_v", (policy.VELOCITY_WINDOW,)),
        (rf"head_penalty = {NUM} # m_h", (policy.HEAD_PENALTY,)),
        (rf"chest_penalty = {NUM} # m_c", (policy.CHEST_PENALTY,)),
        (rf"# metres per footstep \(default {NUM}\)", (policy.FOOTSTEP,)),
        (r"covers runs the sampler `([\w-]+)`", (policy.SAMPLER,)),
        (r"a schedule without `samplers` runs `([\w-]+)`", (policy.SCHEDULE_SAMPLER,)),
        (r"covers runs `([\w-]+)` when `defaults.samplers` is not set", (policy.SAMPLER,)),
        (r"no schedule covers runs \(default: ([\w-]+)\)", (policy.SAMPLER,)),
        (r"`\[export\] end` is `(\w+)`", (policy.END,)),
        (r'end = "(\w+)" # default;', (policy.END,)),
        (rf"the crossfade guess with its defaults \(delay {NUM}, blend {NUM}, lead {NUM}, "
         rf"torque {NUM};", _guess()),
        (rf'Like J and P it defaults to `"auto"` \("Defaults"\): {NUM} m/s for a transition '
         r"out of a moving state into a still one", (OUT.sigmas.S,)),
    ],
    "docs/moving.md": [
        (r"`min_duration` \(s, default ([\d.]+)\)", (policy.MIN_DURATION,)),
        (r"state moves faster than ([\d.]+) m/s:", (policy.MOVING_SPEED,)),
        (rf"A moving transition gets the layer on, the crossfade guess \({NUM}, {NUM}, {NUM}, "
         rf"{NUM}\), sigma_J = {NUM} m/s\^3, sigma_P = {NUM} m and the foot-slip goal at "
         rf"sigma_S = {NUM} m/s \(sigma_P {NUM} and (no foot-slip goal) when the target state "
         r"moves", _guess() + (OUT.sigmas.J, OUT.sigmas.P, OUT.sigmas.S, INTO.sigmas.P,
                               _no_slip(INTO))),
        (rf"a still one the thesis's method \(no layer, the thesis's guess, sigma_J = {NUM}, "
         rf"sigma_P = {NUM}, (no foot-slip goal)\)", (STILL.sigmas.J, STILL.sigmas.P,
                                                      _no_slip(STILL))),
        (rf"root goal sigma_R is {NUM} m still and into motion, (off) out of motion",
         (STILL.sigmas.R, policy.format_value("sigma.R", OUT.sigmas.R))),
        (rf"Defaults `step_d = {NUM} rad/m, step_v = {NUM} rad/\(m/s\), ankle_d = {NUM} rad/m, "
         rf"ankle_v = {NUM} rad/\(m/s\), torso = {NUM}, limit = {NUM} rad`",
         tuple(getattr(OUT.balance, n) for n in ("step_d", "step_v", "ankle_d", "ankle_v",
                                                 "torso", "limit"))),
        (rf"use delay {NUM}, blend {NUM}, lead {NUM}, torque {NUM}", _guess()),
    ],
    "docs/design.md": [
        (r"`min_duration` \(default ([\d.]+) s", (policy.MIN_DURATION,)),
        (rf"The defaults \(P = R = {NUM} m, V = {NUM} m/s, J = {NUM} m/s\^3, D = {NUM}\)",
         (STILL.sigmas.P if STILL.sigmas.P == STILL.sigmas.R else None, STILL.sigmas.V,
          STILL.sigmas.J, STILL.sigmas.D)),
        (rf"crouch \(sigma_J = {NUM}\) scores", (STILL.sigmas.J,)),
        (rf"exceeds {NUM} m/s, and a transition moves", (policy.MOVING_SPEED,)),
        (rf"the source playing on for {NUM} s, then a {NUM} s blend into the target \(control "
         rf"points {NUM} s ahead", _guess()[:3]),
        (rf"sigma_J = {NUM} m/s\^3, and, out of motion into a still target, sigma_P = {NUM} m "
         rf"and the foot-slip goal at sigma_S = {NUM} m/s. Into a moving target, sigma_P stays "
         rf"{NUM} m", (OUT.sigmas.J, OUT.sigmas.P, OUT.sigmas.S, INTO.sigmas.P)),
        (rf"no layer, the thesis's guess, sigma_J = {NUM}, sigma_P = {NUM}, no foot slip",
         (STILL.sigmas.J, STILL.sigmas.P)),
        (r"The \*\*default sampler\*\* of a transition that no schedule covers is `([\w-]+)`",
         (policy.SAMPLER,)),
        (r"- `(\w+)` \(default\):", (policy.END,)),
    ],
    "docs/export.md": [
        (r'`\[export\] end` \(default `"(\w+)"`', (policy.END,)),
        (r"- `(\w+)` \(default;", (policy.END,)),
    ],
    "docs/samplers.md": [
        (r"- `([\w-]+)` \(step [\d.]+, IPOP restarts\)[^`]*`independent`[^`]*`independent`'s "
         r"[^`]*It is the default sampler of unscheduled transitions", (policy.SAMPLER,)),
        (r"`batch_size` in `\[defaults\]` or per transition, default ([\d.]+);",
         (policy.BATCH_SIZE,)),
    ],
    "docs/tutorial.md": [
        (r"([\d,]+) samples per run, the `([\w-]+)` sampler", (policy.SAMPLES, policy.SAMPLER)),
    ],
    "README.md": [
        (rf"sigmas: P={NUM} m, R={NUM} m, V={NUM} m/s, J={NUM} m/s\^3, D={NUM}\b",
         tuple(getattr(STILL.sigmas, n) for n in "PRVJD")),
        (r"balance layer (on|off), initial guess (thesis|crossfade), tracked tail ([\w. ]+?), "
         r"strength ([\d.]+x)\s",
         (policy.format_value("balance", STILL.balance),
          policy.format_value("guess", STILL.guess), policy.format_value("tail", STILL.tail),
          policy.format_value("strength", STILL.strength))),
        (r"`min_duration` \(([\d.]+) s by default", (policy.MIN_DURATION,)),
        (r"So \*\*`([\w-]+)` is the default sampler\*\*", (policy.SAMPLER,)),
        (r"The default end, \*\*`(\w+)`\*\*", (policy.END,)),
        (r"the default sampler `([\w-]+)`, the `(\w+)` end", (policy.SAMPLER, policy.END)),
        (r"\(root or feet faster than ([\d.]+) m/s around its time\)", (policy.MOVING_SPEED,)),
        (rf"calibrated on stand -> crouch \(sigma_J = {NUM}\)", (STILL.sigmas.J,)),
        (rf"sigma_J = {NUM} and, into a still target, a tighter pose goal, sigma_P = {NUM} m, "
         rf"and the foot-slip goal at sigma_S = {NUM} m/s",
         (OUT.sigmas.J, OUT.sigmas.P, OUT.sigmas.S)),
        (rf"So it is on, at {NUM} m/s, for transitions out of motion", (OUT.sigmas.S,)),
    ],
}


def _text(path: str) -> str:
    """The document with whitespace runs (and TOML comment continuations) as one space."""
    text = (project_root() / path).read_text(encoding="utf-8")
    return " ".join(re.sub(r"\n\s*# ", "\n", text).split())


def _same(found: str, expected) -> bool:
    if isinstance(expected, str):
        return found == expected
    try:
        return expected is not None and float(found.rstrip(".").replace(",", "")) == float(
            expected)
    except ValueError:
        return False


@pytest.mark.parametrize("path, pattern, expected", [
    (path, pattern, expected) for path, rows in STATEMENTS.items() for pattern, expected in rows
])
def test_the_docs_state_the_policys_numbers(path, pattern, expected):
    matches = list(re.finditer(pattern, _text(path)))
    assert matches, f"{path} no longer says {pattern!r}: update the statement or this test"
    for m in matches:
        assert len(m.groups()) == len(expected)
        wrong = [(g, e) for g, e in zip(m.groups(), expected) if not _same(g, e)]
        assert not wrong, f"{path}: {m.group(0)!r} states {wrong} (found, policy)"


def test_the_manifest_reference_carries_the_policys_table():
    text = (project_root() / "docs/manifest.md").read_text(encoding="utf-8")
    assert policy.defaults_table() in text, (
        "docs/manifest.md, Defaults: paste pipeline.defaults.defaults_table()")


def test_evaluate_help_states_what_auto_gives():
    from pipeline.cli import build_parser

    parser = build_parser()
    sub = next(a for a in parser._subparsers._group_actions if a.choices).choices["evaluate"]
    text = " ".join(sub.format_help().split())
    for name in policy.AUTO_SIGMAS:
        assert policy.auto_text(f"sigma.{name}") in text
    assert f"default {policy.MIN_DURATION:g};" in text
