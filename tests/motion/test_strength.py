"""The servos' strength (``TransitionSpec.strength``, manifest ``strength``): the bound of the
optimized torque limits as a multiple of the rig's torque_max, "auto" per case
(``pipeline.defaults``), left out of a run's identity at the rig's own (1)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from pipeline import defaults as policy
from pipeline.errors import ConfigError
from pipeline.jobs import expand, spec_dict, spec_from_json, spec_to_json
from pipeline.manifest import dumps_toml, to_dict
from pipeline.motion import build_problem
from pipeline.motion.spec import ClipState, Sigmas, TransitionSpec
from pipeline.rig import load_rig
from test_manifest import error, load
from test_manifest_settings import _with_walk

WALK_CROUCH = TransitionSpec(ClipState("walk", 0.8), ClipState("crouch"),
                             sigmas=Sigmas(J=1000.0), control_points=2)


def test_the_rigs_own_strength_is_left_out_of_the_identity():
    plain = spec_dict(WALK_CROUCH)
    assert "strength" not in plain, "runs from before the setting keep their ids"
    strong = dataclasses.replace(WALK_CROUCH, strength=2.0)
    assert spec_dict(strong)["strength"] == 2.0
    assert spec_from_json(spec_to_json(strong)) == strong
    assert spec_from_json(spec_to_json(WALK_CROUCH)).strength == 1.0


@pytest.mark.parametrize("bad", [0, 0.1, 11.0, float("inf"), float("nan"), True, "2"])
def test_a_strength_outside_its_range_is_refused(bad):
    with pytest.raises(ConfigError) as info:
        dataclasses.replace(WALK_CROUCH, strength=bad)
    assert info.value.field == "strength" and "torque_max" in str(info.value)


def test_the_problem_bounds_its_torque_limits_by_the_strength():
    rig = load_rig("humanoid30")
    for strength in (1.0, 2.0):
        p = build_problem(dataclasses.replace(WALK_CROUCH, strength=strength))
        assert p.space.torque_max == pytest.approx(strength * rig.torque_max)
        top = p.schedule(np.ones(p.dim)).limits  # every limit at its bound
        assert top.max() == pytest.approx(strength * rig.torque_max)
        assert p.schedule(np.ones(p.dim)).limits.min() > 0


def test_stronger_servos_carry_the_body_differently():
    """The bound reaches the physics: the same controls at the bound simulate another motion."""
    weak = build_problem(WALK_CROUCH)
    strong = build_problem(dataclasses.replace(WALK_CROUCH, strength=2.0))
    x = weak.initial_guess()
    a, b = weak.simulate(x[None])[0], strong.simulate(x[None])[0]
    n = min(len(a.qpos), len(b.qpos))
    assert np.abs(a.qpos[:n, 2] - b.qpos[:n, 2]).max() > 1e-3


def _manifest(extra: str = "", pair: str = "") -> str:
    text = _with_walk().replace("random_samples = 10", "random_samples = 10" + extra)
    return text + f'[[transitions]]\nfrom = "walk"\nto = "crouch"\n{pair}'


def test_auto_strength_follows_the_case_and_a_set_one_wins(tmp_path):
    m = load(tmp_path, _manifest())
    specs = {c.runs[0].transition: c.runs[0].spec for c in expand(m, "1")}
    moving = policy.DEFAULTS[policy.OUT_OF_MOTION].strength
    assert (specs["stand-crouch"].strength, specs["walk-crouch"].strength) == (1.0, moving)
    d = {t["name"]: t for t in to_dict(m)["transitions"]}
    assert "strength" not in d["stand-crouch"] and d["walk-crouch"]["strength"] == moving
    again = load(tmp_path, dumps_toml(to_dict(m)))
    assert [c.runs[0].spec for c in expand(again, "1")] == [c.runs[0].spec for c in expand(m, "1")]
    set_ = load(tmp_path, _manifest("\nstrength = 1.5", 'strength = "auto"\n'))
    specs = {c.runs[0].transition: c.runs[0].spec for c in expand(set_, "1")}
    assert (specs["stand-crouch"].strength, specs["walk-crouch"].strength) == (1.5, moving)


@pytest.mark.parametrize("value", ["0", "true", '"strong"', "20"])
def test_a_bad_strength_names_the_field(tmp_path, value):
    exc = error(tmp_path, _manifest(f"\nstrength = {value}"))
    assert "defaults.strength" in str(exc) and '"auto"' in str(exc)


def test_evaluate_says_the_strength_and_takes_one(capsys):
    from pipeline.cli import main

    assert main(["evaluate", "--from", "stand", "--to", "crouch"]) == 0
    assert "strength 1x" in capsys.readouterr().out
    assert main(["evaluate", "--from", "stand", "--to", "crouch", "--strength", "1.5"]) == 0
    assert "strength 1.5x" in capsys.readouterr().out
    assert main(["evaluate", "--from", "stand", "--to", "crouch", "--strength", "0"]) == 2
    assert "--strength: expected a number from 0.25" in capsys.readouterr().err
