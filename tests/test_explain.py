"""``validate --explain``: per transition what each default resolved to and why (the defaults
policy, ``pipeline.defaults``), on real clips."""

from __future__ import annotations

import re

from pipeline import defaults as policy
from pipeline.cli import main

MANIFEST = """
name = "explain"
[defaults]
samples = 100
random_samples = 10
[states.stand]
clip = "stand"
at = 1.0
[states.crouch]
clip = "crouch"
[states.walk]
clip = "walk"
at = 0.8
[[transitions]]
from = "stand"
to = "crouch"
[[transitions]]
from = "walk"
to = "crouch"
sigma = { P = 0.1, J = "auto" }
balance = false
min_duration = 0.5
[[transitions]]
from = "crouch"
to = "walk"
[[schedules]]
name = "jerk"
vary = "sigma.J"
values = [200, 20]
transitions = ["stand-crouch"]
"""


def _blocks(text: str) -> dict[str, list[str]]:
    """transition name -> its explain lines (the first says the case and why)."""
    blocks: dict[str, list[str]] = {}
    for line in text.splitlines():
        if m := re.match(r"^  (\S+): ((still|out of motion|into motion) \(.*\))$", line):
            blocks[m.group(1)] = [m.group(2)]
        elif line.startswith("    ") and blocks:
            blocks[list(blocks)[-1]].append(line.strip())
    return blocks


def _speed(why: str, state: str) -> float:
    return float(re.search(rf"{state} (\d+\.\d\d) m/s", why).group(1))


def test_explain_says_what_each_transition_got_and_why(tmp_path, capsys):
    path = tmp_path / "m.toml"
    path.write_text(MANIFEST)
    assert main(["validate", str(path), "--explain", "--no-calibrate"]) == 0
    blocks = _blocks(capsys.readouterr().out)
    assert list(blocks) == ["stand-crouch", "walk-crouch", "crouch-walk"]
    still, out, into = blocks["stand-crouch"], blocks["walk-crouch"], blocks["crouch-walk"]
    assert still[0].startswith("still (stand ") and "<= 0.25 m/s" in still[0]
    assert out[0].startswith("out of motion (walk ")
    assert _speed(out[0], "walk") > policy.MOVING_SPEED >= _speed(out[0], "crouch")
    assert into[0].startswith("into motion (crouch ") and _speed(into[0], "walk") > 1.0
    moving = policy.DEFAULTS[policy.OUT_OF_MOTION].sigmas
    assert "P 0.1 m (set)" in out[1] and f"J {moving.J:g} m/s^3 (auto)" in out[1]
    assert f"S {moving.S:g} m/s (auto)" in out[1] and "V 0.4 m/s (default)" in out[1]
    assert "P 0.2 m (auto)" in still[1] and "S off (auto)" in into[1]
    still_j = policy.DEFAULTS[policy.STILL].sigmas.J
    assert f"J {still_j:g} m/s^3 (auto; schedule jerk: 200, 20)" in still[1]
    assert out[2:4] == ["balance      off (set)", "guess        crossfade (auto)"]
    assert still[2:4] == ["balance      off (auto)", "guess        thesis (auto)"]
    assert into[2] == "balance      on (auto)"
    tails = [policy.format_value("tail", policy.DEFAULTS[c].tail)
             for c in (policy.STILL, policy.OUT_OF_MOTION, policy.INTO_MOTION)]
    assert [b[4] for b in (still, out, into)] == [f"tail         {t} (auto)" for t in tails]
    strengths = [policy.format_value("strength", policy.DEFAULTS[c].strength)
                 for c in (policy.STILL, policy.OUT_OF_MOTION, policy.INTO_MOTION)]
    assert strengths == ["1x", "2x", "2x"]
    assert [b[5] for b in (still, out, into)] == [f"strength     {t} (auto)" for t in strengths]
    assert out[6] == "min_duration 0.5 s (set)"
    assert still[6] == f"min_duration {policy.MIN_DURATION:g} s (default)"
    assert still[7] == (f"sampler      jerk: {policy.SCHEDULE_SAMPLER} (default)")
    assert out[7] == f"sampler      single: {policy.SAMPLER} (default)"
    assert out[8] == f"end          {policy.END} (default)"


def test_without_explain_validate_prints_no_defaults(tmp_path, capsys):
    path = tmp_path / "m.toml"
    path.write_text(MANIFEST)
    assert main(["validate", str(path), "--no-calibrate"]) == 0
    assert not _blocks(capsys.readouterr().out)
