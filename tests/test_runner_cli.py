"""``validate`` and ``run`` on bad input: exit 2, nothing written (no Ray session needed)."""

from __future__ import annotations

import time

import pytest

from pipeline.cli import main
from pipeline.paths import manifests_dir
from pipeline.runner.cluster import parse_address
from pipeline.errors import ClusterError


@pytest.fixture
def bad_manifest(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text('name = "bad"\n[states.a]\nclip = "stand"\n[[transitions]]\nfrom = "a"\n'
                    'to = "b"\n')
    return path


def test_validate_ok_and_prints_counts(capsys):
    assert main(["validate", str(manifests_dir() / "quickstart.toml"), "--scale", "0.1"]) == 0
    out = capsys.readouterr().out
    for words in ("transitions  1", "chains       2", "runs         6", "evaluations  1,200",
                  "CPU estimate", "valid"):
        assert words in out


def test_validate_bad_manifest_exit_2(bad_manifest, capsys):
    assert main(["validate", str(bad_manifest)]) == 2
    err = capsys.readouterr().err
    assert "bad.toml: transitions[0].to: unknown state 'b'" in err


def test_run_bad_manifest_writes_nothing(bad_manifest, tmp_path):
    out = tmp_path / "out"
    assert main(["run", str(bad_manifest), "--out", str(out)]) == 2
    assert not out.exists()


def test_run_refuses_a_run_directory_whose_manifest_was_edited_by_hand(tmp_path, tiny_manifest,
                                                                      capsys):
    from pipeline.store import RunStore

    out = tmp_path / "out"
    RunStore(out).prepare("another-fingerprint", "", {})  # an empty manifest.resolved.toml
    before = sorted(p.name for p in out.iterdir())
    assert main(["run", str(tiny_manifest), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "manifest.resolved.toml: cannot tell this library's rig" in err and "--force" in err
    assert sorted(p.name for p in out.iterdir()) == before


def test_run_refuses_a_folder_that_is_not_a_run_directory(tmp_path, tiny_manifest, capsys):
    out = tmp_path / "out"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    assert main(["run", str(tiny_manifest), "--out", str(out)]) == 2
    assert "files that are not a run directory" in capsys.readouterr().err
    assert [p.name for p in out.iterdir()] == ["notes.txt"]


def test_unreachable_address_fails_within_seconds(tmp_path, tiny_manifest, capsys):
    import ray

    if ray.is_initialized():
        pytest.skip("a Ray session is already open in this process")
    out = tmp_path / "out"
    t0 = time.perf_counter()
    assert main(["run", str(tiny_manifest), "--out", str(out), "--address", "127.0.0.1:9"]) == 2
    assert time.perf_counter() - t0 < 10
    assert "cannot reach a Ray cluster at 127.0.0.1:9" in capsys.readouterr().err
    assert not out.exists()


@pytest.mark.parametrize("address", ["nonsense", "host:", ":80"])
def test_malformed_address(address):
    with pytest.raises(ClusterError, match="HOST:PORT"):
        parse_address(address)
