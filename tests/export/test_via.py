"""Through a still state (``pipeline.export.via``, ``pipeline.clipend.join``): the composite's
frames, its seam, the rule for when it is tried, its pooled unblended metrics, and the export
and report building it the same way on a real (small) run directory."""

from __future__ import annotations

import json
import math
from types import SimpleNamespace

import numpy as np
import pytest

from pipeline.clipend.join import quintic, smooth_seam
from pipeline.clips import heading_of, load_clip
from pipeline.export import export_run
from pipeline.export.run import best_rows, _specs
from pipeline.export.via import (Leg, build_via, candidates, compose, pooled_unblended,
                                 read_metas, rebuild_via, ship_via, state_roles)
from pipeline.quality.kinematics import ClipKinematics
from pipeline.quality.metrics import mean_squared_jerk, squared_jerk
from pipeline.rig import load_rig
from pipeline.store import load_runs

RIG = load_rig("humanoid30")
MODEL = RIG.base_model()

# a "seat": the stand pose with a box of its own behind it (a supported state), a still
# crouch in between, and the walk as the target; 12-sample runs end ok
SEAT_MANIFEST = """
name = "via-test"
seed = 5

[defaults]
samples = 12
random_samples = 4
batch_size = 6
control_points = 5

[states.seat]
clip = "stand"
at = 1.0
[[states.seat.boxes]]
pos = [-0.6, 0.0, 0.2]
size = [0.1, 0.2, 0.2]

[states.mid]
clip = "crouch"
at = 0.5

[states.low]
clip = "walk"
at = 0.8

[[transitions]]
from = "seat"
to = "mid"

[[transitions]]
from = "mid"
to = "low"

[[transitions]]
from = "seat"
to = "low"

[export]
cut = "fitness"  # one clip per run: the composite does not depend on how its legs were cut
"""


def _frames(clip: str, t0: float, n: int) -> np.ndarray:
    c = load_clip(clip, rig="humanoid30")
    return np.array([c.sample(t0 + k / 30.0) for k in range(n)])


def test_compose_stands_the_second_clip_where_the_first_ends():
    first = _frames("walk", 0.0, 10)
    second = _frames("stand", 0.5, 8)
    second[:, :2] += [3.0, -2.0]  # elsewhere in the world
    out, place = compose(first, second)
    assert out.shape == (17, first.shape[1])
    np.testing.assert_array_equal(out[:10], first)
    np.testing.assert_allclose(out[9, :2], first[-1, :2])  # the shared frame once
    np.testing.assert_allclose(out[10:, :2], place.apply(second)[1:, :2])
    np.testing.assert_allclose(out[10:, 7:], second[1:, 7:])  # joint angles untouched
    # the second clip turned to the first's heading at the seam
    assert heading_of(place.apply(second)[0]) == pytest.approx(heading_of(first[-1]), abs=1e-9)
    np.testing.assert_allclose(place.apply(second)[0, :2], first[-1, :2], atol=1e-12)


def test_the_quintic_bases_meet_their_ends():
    b0, b1 = quintic(np.array([0.0])), quintic(np.array([1.0]))
    np.testing.assert_allclose(b0[:, 0], [1, 0, 0, 0, 0, 0], atol=1e-12)
    np.testing.assert_allclose(b1[:, 0], [0, 0, 0, 1, 0, 0], atol=1e-12)
    h = 1e-5  # slopes and curvatures at both ends by finite differences
    d0 = (quintic(np.array([h])) - b0)[:, 0] / h
    d1 = (b1 - quintic(np.array([1 - h])))[:, 0] / h
    np.testing.assert_allclose(d0, [0, 1, 0, 0, 0, 0], atol=1e-3)
    np.testing.assert_allclose(d1, [0, 0, 0, 0, 1, 0], atol=1e-3)


def test_smooth_seam_spreads_an_acceleration_step():
    """A knee that decelerates into the seam and then holds still: the step in acceleration
    is one huge third difference; re-drawn, it is spread, and nothing outside the window moves."""
    base = _frames("stand", 0.5, 31)
    knee = RIG.joint_names.index("LeftLowerLeg_flex")
    t = np.arange(31) / 30.0
    angle = np.where(t <= 0.5, 0.6 * (t - 0.5) ** 2 * 4.0, 0.0)  # arrives at rest, accelerating
    frames = base.copy()
    frames[:, 7 + knee] += angle
    out = smooth_seam(MODEL, frames, 15, fps=30.0, half=0.15)
    h = 5  # 0.15 s at 30 fps
    np.testing.assert_array_equal(out[:15 - h + 1], frames[:15 - h + 1])
    np.testing.assert_array_equal(out[15 + h:], frames[15 + h:])
    jerk_in, jerk_out = (np.diff(q[:, 7 + knee], 3) for q in (frames, out))
    assert np.abs(jerk_out).max() < 0.6 * np.abs(jerk_in).max()  # the step's peak spread ...
    assert np.sum(jerk_out ** 2) < 0.6 * np.sum(jerk_in ** 2)  # ... and its squared sum lower
    # no new step where the window starts and ends: the acceleration there is the frames'
    acc_in, acc_out = (np.diff(q[:, 7 + knee], 2) for q in (frames, out))
    for k in (15 - h - 1, 15 + h - 1):
        assert acc_out[k] == pytest.approx(acc_in[k], abs=0.2 * np.abs(acc_in).max())


def test_a_seam_too_near_an_end_is_left_alone():
    frames = _frames("stand", 0.5, 6)
    np.testing.assert_array_equal(smooth_seam(MODEL, frames, 1, fps=30.0), frames)


def test_candidates_only_leave_or_enter_a_supported_state():
    better = {("seat", "stand"), ("stand", "walk"), ("seat", "crouch"), ("crouch", "walk"),
              ("idle", "walk")}
    still = {"stand", "crouch", "idle"}
    assert candidates("seat", "walk", better, {"seat"}, still) == ["crouch", "stand"]
    # neither end supported: never through a still state
    assert candidates("idle", "walk", better, set(), still) == []
    # a leg that does not ship physics better rules its state out
    assert candidates("seat", "walk", better - {("crouch", "walk")}, {"seat"}, still) == ["stand"]
    # a moving state is never one to pass
    assert candidates("seat", "walk", better, {"seat"}, {"crouch"}) == ["crouch"]


def test_pooled_unblended_averages_both_simulations_samples():
    a, b = _frames("walk", 0.0, 12), _frames("crouch", 0.0, 9)

    def part(q, **m):
        metrics = SimpleNamespace(ground_penetration=m.get("pen", 0.0),
                                  self_penetration=m.get("self", math.nan),
                                  end_pose_error=m.get("end", 0.0), seam_in=m.get("seam", 0.0))
        return SimpleNamespace(unblended=q, metrics={"unblended": metrics})

    pooled = pooled_unblended(RIG, 30.0, [part(a, pen=0.002, seam=0.3), part(b, pen=0.001,
                                                                           end=0.05)])
    ja = squared_jerk(ClipKinematics.of(RIG, a).body_pos, 30.0)
    jb = squared_jerk(ClipKinematics.of(RIG, b).body_pos, 30.0)
    assert pooled.jerk == pytest.approx(np.concatenate([ja.ravel(), jb.ravel()]).mean())
    # between the two clips' own means, weighted by their samples (no seam sample)
    lo, hi = sorted([mean_squared_jerk(ClipKinematics.of(RIG, q).body_pos, 30.0) for q in (a, b)])
    assert lo <= pooled.jerk <= hi
    assert pooled.ground_penetration == 0.002 and pooled.end_pose_error == 0.05
    assert pooled.seam_in == 0.3 and math.isnan(pooled.seam_out)
    assert math.isnan(pooled.self_penetration)


@pytest.fixture(scope="module")
def seat_run(tmp_path_factory, build_run_dir):
    root = tmp_path_factory.mktemp("via-run")
    (root / "m.toml").write_text(SEAT_MANIFEST)
    run_dir = build_run_dir(root / "m.toml", root / "run")
    summary = export_run(run_dir, workers=1)
    return run_dir, summary


def test_the_seat_is_supported_and_the_crouch_is_still(seat_run):
    run_dir, _ = seat_run
    assert state_roles(run_dir) == ({"seat"}, {"mid"})


def test_the_composite_plays_both_exported_clips(seat_run):
    """The composite of the exported seat -> mid and mid -> low clips: the first as written,
    then the second placed on its last frame (up to the seam's re-drawn frames), measured
    against seat -> low's crossfade; the report rebuilds the same frames from the record."""
    run_dir, summary = seat_run
    metas = read_metas(summary.exported)
    assert set(metas) == {"seat-mid", "mid-low", "seat-low"}
    rows, _ = best_rows(load_runs(run_dir))
    specs, end = _specs(run_dir)
    legs = tuple(Leg(n, next(r for r in rows[n] if r["run_id"] == metas[n]["run_id"]),
                     metas[n]["cut"]) for n in ("seat-mid", "mid-low"))
    from pipeline.motion import build_problem

    row = next(r for r in rows["seat-low"] if r["run_id"] == metas["seat-low"]["run_id"])
    problem = build_problem(specs[row["run_id"]])
    via = build_via(run_dir, "seat-low", problem, "mid", legs, fps=30.0, end=end,
                    cut="fitness", specs=specs)
    n1, n2 = (metas[n]["clip"]["frames"] for n in ("seat-mid", "mid-low"))
    assert via.clip.n_frames == n1 + n2 - 1
    head = load_clip(str(run_dir / "clips" / "seat-mid" / "transition.bvh"), rig="humanoid30")
    k = n1 - 1 - round(0.15 * 30)  # before the seam's window the first clip as exported
    np.testing.assert_allclose(via.clip.qpos[:k, 7:], head.qpos[:k, 7:], atol=1e-4)
    m = via.motion
    assert len(m.crossfade) == len(m.physics) == via.clip.n_frames
    assert m.metrics["physics"].end_pose_error == pytest.approx(0.0, abs=1e-9)
    assert {c.name for c in m.checks} >= {"jerk added by the end", "falls"}
    record = via.describe("mixed")
    assert record["state"] == "mid" and [g["transition"] for g in record["legs"]] == \
        ["seat-mid", "mid-low"]
    again = rebuild_via(run_dir, row, json.loads(json.dumps(record)), fps=30.0, end=end,
                        cut="fitness")
    np.testing.assert_array_equal(again.physics, m.physics)


def test_ship_via_ships_the_composite_only_where_it_wins(seat_run):
    """With the legs marked physics better, seat -> low ships through mid exactly when the
    composite's own verdict is physics better; unmarked, it is never tried."""
    run_dir, summary = seat_run
    metas = read_metas(summary.exported)
    rows, _ = best_rows(load_runs(run_dir))
    specs, end = _specs(run_dir)
    written = []

    def write(name, row, problem, clip, clamped, extra):
        written.append((name, extra))
        return name

    plain = {n: {**m, "verdict": "mixed"} for n, m in metas.items()}
    assert ship_via(run_dir, plain, rows, specs, fps=30.0, end=end, cut="fitness",
                    write=write) == {}
    marked = {n: {**m, "verdict": "physics better" if n != "seat-low" else "mixed",
                  "shipped": "physics"} for n, m in metas.items()}
    done = ship_via(run_dir, marked, rows, specs, fps=30.0, end=end, cut="fitness", write=write)
    legs = tuple(Leg(n, next(r for r in rows[n] if r["run_id"] == metas[n]["run_id"]),
                     metas[n]["cut"]) for n in ("seat-mid", "mid-low"))
    from pipeline.motion import build_problem

    row = next(r for r in rows["seat-low"] if r["run_id"] == metas["seat-low"]["run_id"])
    verdict = build_via(run_dir, "seat-low", build_problem(specs[row["run_id"]]), "mid", legs,
                        fps=30.0, end=end, cut="fitness", specs=specs).motion.verdict
    assert ("seat-low" in done) == (verdict == "physics better")
    for name, extra in written:
        assert extra["verdict"] == "physics better" and extra["via"]["state"] == "mid"
        assert extra["via"]["direct"] == "mixed"


def test_export_via_false_is_read_written_and_checked(tmp_path):
    """``[export] via = false`` keeps every transition's own clip: read, written to the
    resolved manifest (the default left out), read back; anything but a boolean is refused."""
    import pipeline
    from pipeline.errors import ConfigError
    from pipeline.manifest import fingerprint, load_manifest
    from pipeline.runner import resolved_text

    text = SEAT_MANIFEST.replace('name = "via-test"', 'name = "via-off"')
    on = tmp_path / "on.toml"
    on.write_text(text)
    off = tmp_path / "off.toml"
    off.write_text(text.replace("[export]\n", "[export]\nvia = false\n"))
    m_on, m_off = load_manifest(on), load_manifest(off)
    assert m_on.export_via is True and m_off.export_via is False
    r_on = resolved_text(m_on, fingerprint(m_on, pipeline.__version__))
    r_off = resolved_text(m_off, fingerprint(m_off, pipeline.__version__))
    assert "\nvia = " not in r_on and "\nvia = false" in r_off
    again = tmp_path / "again.toml"
    again.write_text(r_off)
    assert load_manifest(again).export_via is False
    off.write_text(text.replace("[export]\n", '[export]\nvia = "no"\n'))
    with pytest.raises(ConfigError, match=r"export\.via: expected true or false"):
        load_manifest(off)


def test_the_retry_gate_leaves_out_only_what_ships_through_a_state(seat_run, tmp_path):
    """The retries' gate asks the same question the export does: a transition goes on to a
    retry when nothing it ships is physics better, through a still state included."""
    import shutil

    from pipeline.export.choice import retry_gate
    from pipeline.export.via import choose_via

    run_dir, summary = seat_run
    copy = tmp_path / "run"
    shutil.copytree(run_dir, copy, ignore=shutil.ignore_patterns("clips", "judged.json"))
    metas = read_metas(summary.exported)
    failing = sorted(n for n, m in metas.items() if m["verdict"] != "physics better")
    rows, _ = best_rows(load_runs(copy))
    specs, end = _specs(copy)
    rescued = set(choose_via(copy, metas, rows, specs, fps=30.0, end=end, cut="fitness"))
    assert sorted(retry_gate(copy, workers=1)(sorted(metas))) == \
        [n for n in failing if n not in rescued]
    assert (copy / "judged.json").is_file()
