"""Golden files: the thesis's samplers (``sequential``, ``independent``) give the same rows as the
day they were pinned, on a synthetic sweep and on the real stand -> crouch physics.

Regenerate (only when a change of the faithful method is intended, and say so in the commit):
``python tests/samplers/test_golden.py``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pipeline.motion import build_problem
from pipeline.motion.spec import ClipState, Sigmas, TransitionSpec
from pipeline.samplers import SamplerConfig, make_sampler, optimize
from pipeline.samplers.landscapes import landscape_schedule

GOLDEN = Path(__file__).with_name("golden")
THESIS_SAMPLERS = ("sequential", "independent")


def _chain(name: str, problems, *, seed: int, budget: int, config: SamplerConfig) -> dict:
    s = make_sampler(name, problems[0].dim, seed=seed, config=config)
    out = {}
    for step, problem in enumerate(problems):
        s.begin_run(problem.initial_guess())
        r = optimize(problem, s, budget, batch_size=8)
        out[f"fitness_{step}"] = r.fitness
        out[f"kind_{step}"] = r.kind.astype(str)
        out[f"best_x_{step}"] = r.best_x
    return out


def synthetic_rows(name: str) -> dict:
    return _chain(name, landscape_schedule(10, 3, seed=4), seed=11, budget=300,
                  config=SamplerConfig(n_random=40, batch_size=16))


def physics_rows(name: str) -> dict:
    """Two steps of thesis case 3 (root goal off, sigma_J 200 then 110), 48 samples each."""
    spec = TransitionSpec(ClipState("stand", 1.0), ClipState("crouch", 0.0),
                          root_offset=(0.4, 0.0), control_points=2, min_duration=0.0,
                          sigmas=Sigmas(R=float("inf"), J=200.0))
    base = build_problem(spec, capacity=8)
    problems = [base, base.with_sigmas(Sigmas(R=float("inf"), J=110.0))]
    return _chain(name, problems, seed=5, budget=48,
                  config=SamplerConfig(n_random=16, batch_size=8))


CASES = {"synthetic": synthetic_rows, "physics": physics_rows}


@pytest.mark.parametrize("case", sorted(CASES))
@pytest.mark.parametrize("name", THESIS_SAMPLERS)
def test_thesis_samplers_match_their_golden_rows(name, case):
    with np.load(GOLDEN / f"{case}-{name}.npz", allow_pickle=False) as golden:
        rows = CASES[case](name)
        assert sorted(golden.files) == sorted(rows)
        for key, value in rows.items():
            _assert_golden(golden[key], value, key)


def _assert_golden(expected: np.ndarray, got: np.ndarray, key: str) -> None:
    """Exact for kinds and shapes; floats to 1e-12 relative.

    numpy's vectorised math (exp, sums) picks its kernels by processor, so the same code and seed
    differ in the last bit or two (relative 1e-16..4e-15) between an Intel and an AMD machine. A
    change of the method moves results far more than that; bit-identity across worker counts on
    one machine is checked by the runner's tests.
    """
    assert expected.shape == got.shape and expected.dtype.kind == got.dtype.kind, key
    if expected.dtype.kind == "f":
        np.testing.assert_allclose(got, expected, rtol=1e-12, atol=0.0, err_msg=key)
    else:
        assert np.array_equal(expected, got), key


if __name__ == "__main__":
    GOLDEN.mkdir(exist_ok=True)
    for case_name, make in CASES.items():
        for sampler in THESIS_SAMPLERS:
            np.savez(GOLDEN / f"{case_name}-{sampler}.npz", **make(sampler))
            print("wrote", case_name, sampler)
