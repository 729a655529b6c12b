"""Which Ray cluster a run joins, as Ray's own tools choose it (``--address``, ``RAY_ADDRESS``,
``auto``, ``local``), and the one-line refusals: an unreachable cluster named with where its
address came from, and a node whose package, MuJoCo or Ray version differs from the driver's."""

from __future__ import annotations

import pytest

from pipeline.cli import main
from pipeline.runner.cluster import ADDRESS_ENV, resolve_address, version_mismatch

DRIVER = {"package": "0.1.0", "mujoco": "4.1.0", "ray": "2.61.0"}


def test_the_address_comes_from_the_option_then_ray_address_else_embedded(monkeypatch):
    monkeypatch.delenv(ADDRESS_ENV, raising=False)
    assert resolve_address(None) == (None, "")
    assert resolve_address("local") == (None, "")
    assert resolve_address("10.1.2.3:6379") == ("10.1.2.3:6379", "--address")
    monkeypatch.setenv(ADDRESS_ENV, "127.0.0.1:9")
    assert resolve_address(None) == ("127.0.0.1:9", ADDRESS_ENV)
    assert resolve_address("10.1.2.3:6379") == ("10.1.2.3:6379", "--address")  # the option wins
    # auto: Ray's own lookup, which takes RAY_ADDRESS first (`ray job submit` sets it)
    assert resolve_address("auto") == ("127.0.0.1:9", "--address")
    monkeypatch.setenv(ADDRESS_ENV, "")
    assert resolve_address(None) == (None, "")


def test_an_unreachable_ray_address_is_one_line_and_writes_nothing(
        tmp_path, tiny_manifest, capsys, monkeypatch):
    import ray

    if ray.is_initialized():
        pytest.skip("a Ray session is already open in this process")
    monkeypatch.setenv(ADDRESS_ENV, "127.0.0.1:9")
    out = tmp_path / "out"
    assert main(["run", str(tiny_manifest), "--out", str(out), "--no-estimate"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "cannot reach a Ray cluster at 127.0.0.1:9 (RAY_ADDRESS)" in err
    assert not out.exists()


def test_a_malformed_ray_address_names_the_variable(monkeypatch, tmp_path, tiny_manifest,
                                                    capsys):
    monkeypatch.setenv(ADDRESS_ENV, "nonsense")
    assert main(["run", str(tiny_manifest), "--out", str(tmp_path / "o"), "--no-estimate"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "'nonsense'" in err and "HOST:PORT" in err
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("node, said", [
    ({**DRIVER, "package": "0.0.9"}, "node 10.0.0.2 has package 0.0.9, this driver package 0.1.0"),
    ({**DRIVER, "mujoco": ""}, "node 10.0.0.2 has no mujoco, this driver mujoco 4.1.0"),
    ({**DRIVER, "ray": "2.60.0"}, "node 10.0.0.2 has ray 2.60.0, this driver ray 2.61.0"),
])
def test_a_node_of_other_versions_is_named(node, said):
    message = version_mismatch(DRIVER, {"10.0.0.1": dict(DRIVER), "10.0.0.2": node})
    assert message.startswith(said) and "same package, MuJoCo and Ray versions" in message


def test_nodes_of_the_driver_s_versions_pass():
    assert version_mismatch(DRIVER, {"10.0.0.1": dict(DRIVER), "10.0.0.2": dict(DRIVER)}) == ""


@pytest.mark.slow  # starts a cluster: about half a minute
def test_a_cluster_without_mujoco_is_refused_in_one_line_with_nothing_written(
        tmp_path, tiny_manifest, capsys):
    """A real ``ray start --head`` cluster whose processes import a MuJoCo that fails (a
    broken ``mujoco`` package first on their PYTHONPATH)."""
    import ray
    from test_runner_headloss import start_head, stop_head

    if ray.is_initialized():
        pytest.skip("a Ray session is already open in this process")
    broken = tmp_path / "broken" / "mujoco"
    broken.mkdir(parents=True)
    (broken / "__init__.py").write_text("raise ImportError('this node has no MuJoCo')\n")
    address, proc, temp = start_head(PYTHONPATH=str(broken.parent))
    out = tmp_path / "out"
    try:
        code = main(["run", str(tiny_manifest), "--out", str(out), "--address", address,
                     "--no-estimate"])
    finally:
        stop_head(proc, temp)
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1, err
    assert "node 127.0.0.1 has no mujoco, this driver mujoco" in err
    assert not out.exists()
