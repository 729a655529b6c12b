"""``docs/tutorial.md`` runs as written: its manifest and every command of its ``bash`` blocks,
in order, in an empty folder holding only a copy of ``examples/clips/`` (real clip files, real
Ray, real export and report, at ``--scale 0.05`` as the page says)."""

from __future__ import annotations

import json
import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

from pipeline.cli import main

REPO = Path(__file__).resolve().parents[1]
TUTORIAL = REPO / "docs" / "tutorial.md"
BLOCK = re.compile(r"^```(\w+)\n(.*?)^```", re.S | re.M)


def blocks(kind: str) -> list[str]:
    return [body for lang, body in BLOCK.findall(TUTORIAL.read_text()) if lang == kind]


def commands() -> list[list[str]]:
    """Every command line of the tutorial's bash blocks, split as a shell would."""
    lines = [ln.strip() for body in blocks("bash") for ln in body.splitlines()]
    return [shlex.split(ln) for ln in lines if ln and not ln.startswith("#")]


def manifests() -> dict[str, str]:
    """The tutorial's TOML blocks by the path their first line names (``# my-graph/x.toml``)."""
    out = {}
    for body in blocks("toml"):
        first = body.splitlines()[0]
        assert first.startswith("# ") and first.endswith(".toml"), first
        out[first[2:].strip()] = body
    return out


def test_the_tutorial_says_what_this_test_runs():
    cmds = commands()
    assert all(c[:3] == ["python", "-m", "pipeline"] or c[:2] == ["python", "-c"] for c in cmds)
    names = [c[3] for c in cmds if c[:3] == ["python", "-m", "pipeline"]]
    assert names == ["clip-info", "clip-info", "validate", "run"]
    run = next(c for c in cmds if c[3:4] == ["run"])
    assert run[run.index("--scale") + 1] == "0.05"
    assert "--explain" in next(c for c in cmds if c[3:4] == ["validate"])
    assert list(manifests()) == ["my-graph/graph.toml"]


def _numbers_out(line: str) -> str:
    """A line with its numbers replaced (measured speeds and tuned values may move; the
    structure, the case and what is on or off may not)."""
    return re.sub(r"\d+(\.\d+)?", "#", line.rstrip())


def _pipeline(args: list[str], capsys) -> str:
    assert main(args) == 0, f"python -m pipeline {shlex.join(args)}: {capsys.readouterr()}"
    return capsys.readouterr().out


def test_the_tutorial_runs_as_written(tmp_path, monkeypatch, capsys):
    shutil.copytree(REPO / "examples" / "clips", tmp_path / "examples" / "clips")
    for rel, text in manifests().items():
        (tmp_path / rel).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / rel).write_text(text)
    monkeypatch.chdir(tmp_path)
    out = {}
    for cmd in commands():
        if cmd[:2] == ["python", "-c"]:
            done = subprocess.run([sys.executable, "-c", cmd[2]], capture_output=True, text=True,
                                  cwd=tmp_path, timeout=60)
            assert done.returncode == 0, done.stderr
            out["python -c"] = done.stdout
        else:
            out.setdefault(cmd[3], []).append(_pipeline(cmd[3:], capsys))
    walk, idle = out["clip-info"]
    assert "15/15 rig bones (cmu map)" in walk and "unmapped    -" in walk
    assert "15/15 rig bones" in idle and "[Idle]" in idle and "unmapped    -" in idle
    assert "valid" in out["validate"][0].split()
    shown = [_numbers_out(ln) for ln in out["validate"][0].splitlines()]
    for line in blocks("text")[0].splitlines():  # the excerpt the page shows, numbers aside
        assert _numbers_out(line) in shown, line
    run = tmp_path / "my-graph" / "run"
    assert (run / "report" / "index.html").is_file()
    graph = json.loads((run / "clips" / "graph.json").read_text())
    assert sorted(graph["states"]) == ["idle", "walk"]
    # every transition is either in the library or listed as missing, with its reason
    done = {t["name"] for t in graph["transitions"]} | {m["name"] for m in graph["missing"]}
    assert done == {"walk-idle", "idle-walk"}
    assert "state:walk" in out["python -c"] and "state:idle" in out["python -c"]
    assert (run / "clips" / "library.glb").stat().st_size > 0
