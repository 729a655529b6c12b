"""The minimum transition duration (docs/design.md#hard-cut): the cut is searched from min_duration
on, a simulation that ends earlier is a failed sample, the hard cut is x-independent, and the thesis
manifests (min_duration = 0) keep today's fitness bit for bit."""

import math

import numpy as np
import pytest

from pipeline.errors import ConfigError
from pipeline.jobs import all_runs, expand
from pipeline.manifest import load_manifest
from pipeline.motion import ClipState, TransitionSpec, build_problem
from pipeline.paths import manifests_dir

# Fitness (float.hex) and i_max of the thesis cases' first run for x = the initial guess, three
# samples 0.03 around it and one uniform sample (rng 2024), recorded before min_duration existed.
GOLDEN = {
    "case1": [("0x1.0a7ebda1a0edcp-6", 39), ("0x1.2a5b37ed5e057p-7", 40),
              ("0x1.a932661dd9fb6p-6", 45), ("0x1.dde8a8ba33228p-8", 37),
              ("0x1.700c413a24999p-7", 0)],
    "case3": [("0x1.dc6db3c0dfb98p-2", 43), ("0x1.2627a1177701cp-2", 43),
              ("0x1.867724c36f376p-2", 45), ("0x1.bc2ccde4f6c00p-3", 0),
              ("0x1.bc2ccde4f6c00p-3", 0)],
}


def golden_x(problem) -> np.ndarray:
    ig = problem.initial_guess()
    rng = np.random.default_rng(2024)
    near = np.clip(ig + 0.03 * rng.standard_normal((3, problem.dim)), 0, 1)
    return np.vstack([ig, near, rng.random((1, problem.dim))])


def thesis_problem(case: str):
    job = all_runs(expand(load_manifest(manifests_dir() / "thesis" / f"{case}.toml")))[0]
    return build_problem(job.spec)


@pytest.mark.parametrize("case", sorted(GOLDEN))
def test_thesis_fitness_is_bit_identical_to_before_min_duration(case):
    p = thesis_problem(case)
    assert p.spec.min_duration == 0.0
    got = [(float(r.fitness).hex(), r.i_max) for r in p.evaluate_batch(golden_x(p))]
    assert got == GOLDEN[case]


def test_the_hard_cut_is_what_the_thesis_scores_a_cut_at_the_first_frame():
    p = thesis_problem("case1")
    cut_at_0 = [r for r in p.evaluate_batch(golden_x(p)) if r.i_max == 0]
    assert cut_at_0
    h = p.hard_cut()
    assert h.i_max == 0 and h.t_max == 0.0
    for r in cut_at_0:
        assert r.fitness == pytest.approx(h.fitness, rel=1e-12)


@pytest.fixture(scope="module")
def walk_crouch():
    spec = TransitionSpec(source=ClipState("walk", 0.8), target=ClipState("crouch", 0.0))
    return build_problem(spec)


def test_the_cut_is_never_before_min_duration(walk_crouch):
    rng = np.random.default_rng(5)
    X = np.vstack([walk_crouch.initial_guess(), rng.random((15, walk_crouch.dim))])
    results = walk_crouch.evaluate_batch(X)
    ok = [r for r in results if r.ok]
    assert ok and all(r.t_max >= 0.3 - 1e-9 for r in ok)
    thesis = build_problem(TransitionSpec(source=ClipState("walk", 0.8),
                                          target=ClipState("crouch", 0.0), min_duration=0.0))
    assert thesis._core is walk_crouch._core, "min_duration does not rebuild the core"
    early = [r for r in thesis.evaluate_batch(X) if r.ok and r.t_max < 0.3]
    assert early, "without the minimum some of these cut earlier (the issue's hard cuts)"


def test_a_simulation_shorter_than_min_duration_is_a_failed_sample(walk_crouch):
    x = walk_crouch.initial_guess().reshape(5, 34)
    x[:, 0] = 0.1  # five control points of 0.05 s: 0.25 s in all
    r = walk_crouch.evaluate(x.ravel())
    assert r.status == "too_short" and r.fitness == 0.0
    assert "ends at t = 0.250 s, before min_duration = 0.3 s" in r.reason


def test_the_hard_cut_does_not_depend_on_min_duration(walk_crouch):
    spec = TransitionSpec(source=ClipState("walk", 0.8), target=ClipState("crouch", 0.0),
                          min_duration=1.0)
    other = build_problem(spec)
    assert other.hard_cut().fitness == walk_crouch.hard_cut().fitness
    assert math.isfinite(walk_crouch.hard_cut().fitness)


@pytest.mark.parametrize("bad", [-0.1, math.nan, math.inf, True, "0.3"])
def test_min_duration_is_validated(bad):
    with pytest.raises(ConfigError) as info:
        TransitionSpec(source=ClipState("stand"), target=ClipState("crouch"), min_duration=bad)
    assert info.value.field == "min_duration"
