"""Manifest validation (the happy path, scaling, the resolved form, every bad input) and the
expansion into chains and runs (counts, ids, seeds, specs)."""

from __future__ import annotations

import math
import shutil
import textwrap
from pathlib import Path

import pytest

from pipeline.errors import ManifestError
from pipeline.jobs import expand
from pipeline.manifest import dumps_toml, fingerprint, load_manifest, to_dict
from pipeline.motion.spec import Sigmas
from pipeline.paths import manifests_dir

BASE = """
name = "t"
seed = 3
[defaults]
samples = 100
random_samples = 10
sigma = { J = 50, R = "off" }
[states.stand]
clip = "stand"
at = 1.0
[states.crouch]
clip = "crouch"
[[transitions]]
from = "stand"
to = "crouch"
footsteps = 1
[[schedules]]
name = "jerk"
vary = "sigma.J"
values = [200, 20]
samplers = ["sequential", "independent"]
repeats = 2
"""


def write(tmp_path: Path, text: str, name: str = "m.toml") -> Path:
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


def load(tmp_path: Path, text: str, **kw):
    return load_manifest(write(tmp_path, text), **kw)


def error(tmp_path: Path, text: str) -> ManifestError:
    with pytest.raises(ManifestError) as info:
        load(tmp_path, text)
    return info.value


def test_base_manifest_resolves_defaults(tmp_path):
    m = load(tmp_path, BASE)
    (tr,) = m.transitions
    assert tr.name == "stand-crouch" and tr.root_offset == (0.4, 0.0)
    assert tr.settings.samples == 100 and tr.settings.sigmas.J == 50.0
    assert math.isinf(tr.settings.sigmas.R) and tr.settings.sigmas.P == Sigmas().P
    assert m.schedules[0].transitions == ("stand-crouch",)


def test_pairs_all_fills_in_the_graph_after_explicit_pairs(tmp_path):
    text = BASE.replace('[[schedules]]', '[[transitions]]\npairs = "all"\n\n[[schedules]]')
    text = text.replace('[states.crouch]', '[states.walk]\nclip = "walk"\n[states.crouch]')
    m = load(tmp_path, text)
    names = [t.name for t in m.transitions]
    assert len(names) == 6 and names[0] == "stand-crouch"
    assert m.transition("stand-crouch").root_offset == (0.4, 0.0)  # explicit one kept
    assert m.transition("walk-stand").root_offset == (0.0, 0.0)


@pytest.mark.parametrize("old, new, field, words", [
    ("samples = 100", "sampels = 100", "defaults.sampels", "did you mean 'samples'"),
    ("samples = 100", 'samples = "many"', "defaults.samples", "expected an integer >= 1"),
    ("samples = 100", "samples = 5", "defaults.random_samples", "must be >= random_samples"),
    ("samples = 100", "samples = 100\nrepeats = 0", "defaults.repeats", "an integer >= 1"),
    ("samples = 100", "samples = 100\nmin_duration = -0.1", "defaults.min_duration",
     "seconds >= 0"),
    ("samples = 100", 'samples = 100\nmin_duration = "long"', "defaults.min_duration",
     "expected a number"),
    ("samples = 100", "samples = 100\nmin_duration = 2.5", "defaults.min_duration",
     "shorter than the longest trajectory 5 control points can make"),
    ("samples = 100", "samples = 100\nmin_duration = 0.5\ncontrol_points = 1",
     "defaults.min_duration", "(0.5 s each = 0.5 s)"),
    ("samples = 100", "samples = 100\nbalance = 1", "defaults.balance",
     "expected \"auto\", true, false or a table of gains"),
    ("samples = 100", "samples = 100\nbalance = { torsoo = 1 }", "defaults.balance.torsoo",
     "did you mean 'torso'"),
    ("samples = 100", "samples = 100\nbalance = { torso = -1 }", "defaults.balance.torso",
     "finite number >= 0"),
    ("samples = 100", 'samples = 100\nguess = "crosfade"', "defaults.guess",
     "did you mean 'crossfade'"),
    ("samples = 100", "samples = 100\nguess = { blend = 0 }", "defaults.guess.blend",
     "blend must be > 0 s"),
    ('sigma = { J = 50, R = "off" }', "sigma = { P = 0.0 }", "defaults.sigma.P", "a number > 0"),
    ('sigma = { J = 50, R = "off" }', "sigma = { P = -1 }", "defaults.sigma.P", "a number > 0"),
    ('sigma = { J = 50, R = "off" }', "sigma = { Q = 1 }", "defaults.sigma.Q", "unknown key"),
    ('sigma = { J = 50, R = "off" }', "sigma = 0.3", "defaults.sigma", "expected a table"),
])
def test_bad_defaults(tmp_path, old, new, field, words):
    exc = error(tmp_path, BASE.replace(old, new, 1))
    assert exc.field == field and words in str(exc), str(exc)
    assert str(exc).startswith(str(tmp_path / "m.toml")), "the message names the file"


@pytest.mark.parametrize("old, new, field, words", [
    ('to = "crouch"', 'to = "crouhc"', "transitions[0].to", "did you mean 'crouch'"),
    ('to = "crouch"', 'to = "stand"', "transitions[0].to", "allow_same"),
    ('clip = "crouch"', 'clip = "nope.bvh"', "states.crouch.clip", "clip file not found"),
    ('clip = "crouch"', 'clip = "crouchy"', "states.crouch.clip", "did you mean 'crouch'"),
    ("at = 1.0", "at = 99.0", "states.stand.at", "outside the clip"),
    ("values = [200, 20]", "values = []", "schedules[0].values", "non-empty array"),
    ('values = [200, 20]', 'values = [200, "x"]', "schedules[0].values", "expected a number"),
    ("values = [200, 20]", "values = [200, 0]", "schedules[0].values", "> 0"),
    ('vary = "sigma.J"', 'vary = "sigma.Q"', "schedules[0].vary", "unknown parameter"),
    ('vary = "sigma.J"', 'vary = "hedaing"', "schedules[0].vary", "did you mean 'heading'"),
    ("repeats = 2", "repeats = 0", "schedules[0].repeats", "expected an integer >= 1"),
    ('"independent"]', '"independant"]', "schedules[0].samplers", "did you mean 'independent'"),
    ("footsteps = 1", "footsteps = true", "transitions[0].footsteps", "expected a number"),
    ("seed = 3", "seed = 3\nnmae = 'x'", "nmae", "did you mean 'name'"),
    ("at = 1.0", 'at = 1.0\nbone_map = "robot-expresive"', "states.stand.bone_map",
     "did you mean 'robot-expressive'"),
    ("at = 1.0", "at = 1.0\nbone_map = 3", "states.stand.bone_map", "expected a table"),
])
def test_bad_input(tmp_path, old, new, field, words):
    assert old in BASE
    exc = error(tmp_path, BASE.replace(old, new, 1))
    assert exc.field == field, str(exc)
    assert words in str(exc)


def test_same_state_allowed_with_a_reason(tmp_path):
    text = BASE.replace('to = "crouch"', 'to = "stand"\nallow_same = "idle variation"')
    m = load(tmp_path, text)
    assert m.transitions[0].allow_same == "idle variation"


def test_toml_syntax_error_and_missing_file(tmp_path):
    exc = error(tmp_path, BASE + "\n[[[oops")
    assert "not valid TOML" in str(exc) and str(tmp_path) in str(exc)
    with pytest.raises(ManifestError, match="no such manifest"):
        load_manifest(tmp_path / "absent.toml")


def test_scale_rounds_and_keeps_at_least_one(tmp_path):
    m = load(tmp_path, BASE, scale=0.1)
    s = m.transitions[0].settings
    assert (s.samples, s.random_samples, m.schedules[0].repeats) == (10, 1, 1)
    with pytest.raises(ManifestError, match="scale"):
        load(tmp_path, BASE, scale=0)


def test_resolved_toml_is_a_valid_equivalent_manifest(tmp_path):
    m = load(tmp_path, BASE)
    again = write(tmp_path, dumps_toml(to_dict(m)), "resolved.toml")
    m2 = load_manifest(again)
    assert to_dict(m2) == to_dict(m)
    assert fingerprint(m2, "1") == fingerprint(m, "1") != fingerprint(m, "2")


def test_fingerprint_follows_file_content_not_location(tmp_path):
    clip = manifests_dir() / "clips" / "crouch.toml"
    for sub in ("a", "b"):
        (tmp_path / sub).mkdir()
        shutil.copy(clip, tmp_path / sub / "c.toml")
    text = BASE.replace('clip = "crouch"', 'clip = "c.toml"')
    fa = fingerprint(load_manifest(write(tmp_path / "a", text)), "1")
    fb = fingerprint(load_manifest(write(tmp_path / "b", text)), "1")
    assert fa == fb
    (tmp_path / "b" / "c.toml").write_text(clip.read_text().replace("crouch", "crouch2", 1))
    assert fingerprint(load_manifest(tmp_path / "b" / "m.toml"), "1") != fa


@pytest.mark.parametrize("rel", ["quickstart.toml", "graph.toml", "bench-scaling.toml",
                                 "studio-graph.toml", "moving.toml"]
                         + [f"thesis/case{i}.toml" for i in range(1, 7)])
def test_ready_manifests_validate(rel):
    m = load_manifest(manifests_dir() / rel)
    assert m.transitions
    small = load_manifest(manifests_dir() / rel, scale=0.1)
    assert all(t.settings.samples >= 1 for t in small.transitions)


def test_studio_graph_is_every_pair_of_eight_states_with_the_default_sampler():
    from pipeline.defaults import SAMPLER as DEFAULT_SAMPLER

    m = load_manifest(manifests_dir() / "studio-graph.toml")
    assert len(m.states) >= 8 and len(m.transitions) == len(m.states) * (len(m.states) - 1)
    chains = expand(m)
    assert {c.runs[0].sampler for c in chains} == {DEFAULT_SAMPLER}
    assert {r.settings.samples for c in chains for r in c.runs} == {4000}
    files = {st.clip.split("#")[0] for st in m.states if "/" in st.clip}
    assert {Path(f).name for f in files} == {"RobotExpressive.glb", "cmu_walk.bvh"}
    assert all(Path(f).is_file() for f in files), "the example clips, found from the manifest"
    moving = m.transitions[[t.name for t in m.transitions].index("walk-cmu_walk")]
    assert moving.root_offset == (0.4, 0.0)
