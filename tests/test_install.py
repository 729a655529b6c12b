"""A real install: the wheel built from this checkout, installed into a fresh virtual
environment, runs from an empty folder with no checkout in sight.

The wheel is built from a copy of the package's sources (so the build writes nothing into the
checkout) with ``pip wheel --no-deps``. The fresh venv sees the libraries of the environment
running the tests (``--system-site-packages`` plus a ``.pth`` naming this environment's
site-packages, for a test environment that is itself a venv) but not the checkout: every
command runs in an empty temporary folder without ``PYTHONPATH``, and the package it imports
must be the installed one, reading the rig and the built-in clips from ``pipeline/data/``.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import pytest

from pipeline.paths import checkout_root

# what the build needs: pyproject.toml, setup.py, MANIFEST.in, README.md, the two packages and
# the data folders setup.py copies in (tests, docs, tools and benchmarks stay out)
NOT_BUILT = shutil.ignore_patterns(".git", "tests", "docs", "tools", "benchmarks", "runs",
                                   "build", "dist", "*.egg-info", "__pycache__", ".venv",
                                   "venv", "node_modules", ".pytest_cache")
TINY = """
name = "tiny"
seed = 3
[defaults]
samples = 12
random_samples = 4
batch_size = 6
control_points = 5
[states.stand]
clip = "stand"
at = 1.0
[states.crouch]
clip = "crouch"
at = 0.5
[[transitions]]
from = "stand"
to = "crouch"
"""


def _run(cmd: list[str], cwd: Path, timeout: float = 300) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items()
           if k not in ("PYTHONPATH", "TRANSITION_PIPELINE_HOME", "PYTHONHOME")}
    done = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True,
                          timeout=timeout, check=False)
    assert done.returncode == 0, f"{' '.join(cmd)} exited {done.returncode}:\n" \
                                 f"{done.stdout[-2000:]}\n{done.stderr[-3000:]}"
    return done


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("build")
    shutil.copytree(checkout_root(), root / "src", ignore=NOT_BUILT)
    _run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "-w", str(root / "dist"),
          str(root / "src")], cwd=root)
    (found,) = (root / "dist").glob("transition_pipeline-*.whl")
    return found


@pytest.fixture(scope="module")
def venv_python(wheel, tmp_path_factory) -> Path:
    venv = tmp_path_factory.mktemp("venv") / "venv"
    _run([sys.executable, "-m", "venv", "--without-pip", "--system-site-packages", str(venv)],
         cwd=venv.parent)
    python = venv / "bin" / "python"
    site = Path(_run([str(python), "-c", "import sysconfig; print(sysconfig.get_paths()"
                      "['purelib'])"], cwd=venv).stdout.strip())
    outer = sorted({sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"]})
    (site / "_test_environment.pth").write_text("\n".join(outer) + "\n")  # the test env's libs
    _run([sys.executable, "-m", "pip", "--python", str(python), "install", "-q", "--no-deps",
          "--no-index", str(wheel)], cwd=venv.parent)
    return python


@pytest.fixture()
def empty(tmp_path) -> Path:
    folder = tmp_path / "empty"
    folder.mkdir()
    return folder


def test_the_wheel_carries_the_rig_the_clips_and_the_example_manifests(wheel):
    names = set(zipfile.ZipFile(wheel).namelist())
    for rel in ("rigs/humanoid30/bones.toml", "rigs/humanoid30/humanoid30.xml",
                "manifests/clips/stand.toml", "manifests/clips/crouch.toml",
                "manifests/clips/walk.toml", "manifests/quickstart.toml",
                "manifests/studio-graph.toml", "manifests/thesis/case3.toml",
                "examples/clips/cmu_walk.bvh", "examples/clips/RobotExpressive.glb",
                "examples/clips/README.md"):
        assert f"pipeline/data/{rel}" in names, rel
    assert not any(n.startswith(("tests/", "rigs/", "manifests/")) for n in names)


def test_the_installed_package_reads_its_own_data(venv_python, empty):
    out = _run([str(venv_python), "-c", "import pipeline, pipeline.paths as p; "
                "print(pipeline.__file__); print(p.rigs_dir())"], cwd=empty).stdout.split()
    venv = venv_python.parent.parent
    assert all(Path(line).is_relative_to(venv) for line in out), out


def test_evaluate_from_an_empty_folder_prints_what_the_checkout_prints(venv_python, empty,
                                                                      capsys):
    from pipeline.cli import main

    args = ["evaluate", "--from", "stand", "--to", "crouch"]
    out = _run([str(venv_python), "-m", "pipeline", *args], cwd=empty).stdout
    assert "transition stand@1s -> crouch@0s on humanoid30" in out
    assert "initial guess fitness f = " in out
    capsys.readouterr()
    assert main(args) == 0
    assert out == capsys.readouterr().out  # the same rig, clips and numbers


def test_the_packaged_quickstart_validates_and_a_tiny_run_exports(venv_python, empty):
    _run([str(venv_python), "-m", "pipeline", "examples", "."], cwd=empty)
    out = _run([str(venv_python), "-m", "pipeline", "validate", "manifests/quickstart.toml",
                "--scale", "0.05", "--no-calibrate"], cwd=empty).stdout
    assert "stand" in out and "crouch" in out
    (empty / "tiny.toml").write_text(TINY)
    _run([str(venv_python), "-m", "pipeline", "run", "tiny.toml", "--out", "run", "--workers",
          "1", "--no-estimate", "--no-report"], cwd=empty)
    assert (empty / "run" / "runs.parquet").is_file()
    assert (empty / "run" / "clips" / "stand-crouch" / "transition.glb").is_file()


def test_examples_copies_manifests_that_run_as_the_packaged_ones_and_refuses_to_overwrite(
        tmp_path, capsys):
    from pipeline.cli import main
    from pipeline.jobs import expand
    from pipeline.manifest import load_manifest
    from pipeline.paths import manifests_dir

    assert main(["examples", str(tmp_path)]) == 0
    for name in ("quickstart.toml", "studio-graph.toml"):  # built-in clips; examples/clips files
        copied = expand(load_manifest(tmp_path / "manifests" / name, scale=0.05))
        packaged = expand(load_manifest(manifests_dir() / name, scale=0.05))
        assert [c.chain_id for c in copied] == [c.chain_id for c in packaged]
    before = sum(1 for p in tmp_path.rglob("*") if p.is_file())
    (tmp_path / "manifests" / "quickstart.toml").write_text("# mine\n")
    capsys.readouterr()
    assert main(["examples", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "exists" in err and "choose a folder" in err
    assert (tmp_path / "manifests" / "quickstart.toml").read_text() == "# mine\n"
    assert before == sum(1 for p in tmp_path.rglob("*") if p.is_file())
