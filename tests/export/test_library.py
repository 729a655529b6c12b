"""The graph as one library: ``clips/library.glb`` (rig once, every state and transition as a
named animation, keyframes identical to the single files) and ``clips/graph.json``; checked by
an independent reader (pygltflib), the Khronos validator and three.js GLTFLoader in Node."""

from __future__ import annotations

import json

import numpy as np
import pygltflib
import pytest

from pipeline.export.library import RECORD_KEYS, animation_name, read_graph
from pipeline.quality.record import VERDICTS

NAMES = ["state:stand", "state:crouch", "stand->crouch", "turn"]  # "turn" keeps its own name


@pytest.fixture(scope="module")
def library(exported):
    summary, _ = exported
    assert summary.library is not None and summary.library.name == "library.glb"
    return summary.library


@pytest.fixture(scope="module")
def graph(exported, library):
    return read_graph(exported[0].run_dir)


def _anim_arrays(path, name=None) -> list[np.ndarray]:
    g = pygltflib.GLTF2().load(str(path))
    anim = g.animations[0] if name is None else next(a for a in g.animations if a.name == name)
    blob = g.binary_blob()
    out = []
    for s in anim.samplers:
        for index in (s.input, s.output):
            acc, width = g.accessors[index], {"SCALAR": 1, "VEC3": 3, "VEC4": 4}
            view = g.bufferViews[acc.bufferView]
            n = acc.count * width[acc.type]
            out.append(np.frombuffer(blob, np.float32, n, view.byteOffset + (acc.byteOffset or 0)))
    return out


def test_rig_once_and_every_clip_named(library):
    g = pygltflib.GLTF2().load(str(library))
    assert [a.name for a in g.animations] == NAMES
    assert len(g.skins) == 1 and len(g.meshes) == 1
    assert sum(n.mesh is not None for n in g.nodes) == 1


def test_transition_keyframes_equal_the_single_files(exported, library):
    for e in exported[0].exported:
        parts = e.transition.split("-")  # "turn" has a name of its own: no from-to parts
        name = animation_name(e.transition, *parts) if len(parts) == 2 else e.transition
        single, inlib = _anim_arrays(e.files["transition.glb"]), _anim_arrays(library, name)
        assert len(single) == len(inlib) == 2 * 16
        for a, b in zip(single, inlib):
            np.testing.assert_array_equal(a, b)


def test_graph_json(exported, graph):
    run_dir = exported[0].run_dir
    assert graph["schema"] == 1 and graph["library"] == "library.glb" and graph["missing"] == []
    assert set(graph["states"]) == {"stand", "crouch"}
    assert graph["states"]["crouch"]["time"] == 0.5 and graph["states"]["stand"]["clip"] == "stand"
    assert graph["states"]["stand"]["duration"] == pytest.approx(4.0)
    by_name = {t["name"]: t for t in graph["transitions"]}
    assert set(by_name) == {"stand-crouch", "turn"}
    for name, t in by_name.items():
        side = json.loads((run_dir / "clips" / name / "transition.json").read_text())
        assert (run_dir / "clips" / t["file"]).is_file()
        default = f"{t['from']}-{t['to']}"  # a transition with a name of its own keeps it
        assert t["animation"] == (f"{t['from']}->{t['to']}" if name == default else name)
        assert t["duration"] == pytest.approx(side["clip"]["duration"], abs=1e-6)
        assert (t["leave_time"], t["enter_time"]) == (side["source"]["leave_time"],
                                                       side["target"]["enter_time"])
        assert t["fitness"] == side["fitness"]
        # via: null in the graph, absent from the sidecar, unless through a still state
        assert {k: t[k] for k in RECORD_KEYS} == {k: side.get(k) for k in RECORD_KEYS}


def test_export_alone_writes_every_verdict_its_checks_and_the_shipped_clip(graph):
    """No report has run: graph.json already says which clip ships and why."""
    for t in graph["transitions"]:
        assert t["verdict"] in VERDICTS and t["shipped"] in ("physics", "crossfade")
        assert t["shipped"] == ("physics" if t["verdict"] in ("physics better", "mixed")
                                else "crossfade")
        assert set(t["metrics"]) >= {"unblended", "exported", "crossfade"}
        for m in t["metrics"].values():
            assert {"foot_sliding", "ground_penetration", "self_penetration",
                    "seam_out"} <= set(m)
        names = {c["name"] for c in t["checks"]}
        assert {"foot sliding", "ground penetration", "jump into target", "falls",
                "jerk added by the end"} <= names
        for c in t["checks"]:
            assert set(c) == {"name", "value", "limit", "ok"}
            if c["value"] is not None and c["limit"] is not None:
                assert c["ok"] == (c["value"] <= c["limit"])
        assert (t["verdict"] == "physics better") == all(c["ok"] for c in t["checks"])


def test_library_validates(library, validator):
    (report,) = validator([library])
    assert report["issues"]["numErrors"] == 0 and report["issues"]["numWarnings"] == 0


def test_three_js_lists_every_animation_with_its_duration(exported, library, graph,
                                                          three_loader):
    singles = [e.files["transition.glb"] for e in exported[0].exported]
    reports = three_loader([library, *singles])
    lib = reports[0]
    assert lib["skinned_meshes"] == 1 and "Hips" in lib["bones"]
    got = {a["name"]: a for a in lib["animations"]}
    assert list(got) == NAMES and all(a["valid"] and a["tracks"] == 16 for a in got.values())
    for name, st in graph["states"].items():
        assert got[st["animation"]]["duration"] == pytest.approx(st["duration"], abs=1e-5)
    for t in graph["transitions"]:
        assert got[t["animation"]]["duration"] == pytest.approx(t["duration"], abs=1e-5)
    for single, e in zip(reports[1:], exported[0].exported):
        (anim,) = single["animations"]
        assert anim["name"] == e.transition and anim["valid"]
