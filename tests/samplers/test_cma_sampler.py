"""The CMA-ES peer: its own RNG only, the unit box, populations as blocks, warm starts."""

from __future__ import annotations

import numpy as np

from pipeline.samplers import SamplerConfig, load_sampler, make_sampler, optimize


def _global_state():
    kind, keys, pos, has_gauss, cached = np.random.get_state()
    return kind, keys.copy(), pos, has_gauss, cached


def _same_state(a, b):
    return a[0] == b[0] and np.array_equal(a[1], b[1]) and a[2:] == b[2:]


def test_cma_leaves_numpys_global_rng_untouched(sweep):
    np.random.seed(1234)
    before = _global_state()
    s = make_sampler("cma", sweep[0].dim, seed=5)
    for problem in sweep:
        s.begin_run(problem.initial_guess())
        optimize(problem, s, 120)
    load_sampler(s.state_arrays())
    assert _same_state(before, _global_state())


def test_global_rng_does_not_change_cma_runs(sweep):
    def run():
        s = make_sampler("cma", sweep[0].dim, seed=6)
        s.begin_run(sweep[0].initial_guess())
        return optimize(sweep[0], s, 100).fitness

    np.random.seed(1)
    a = run()
    np.random.seed(2)
    np.random.random(17)
    assert np.array_equal(a, run())


def test_cma_blocks_are_populations(sweep):
    cfg = SamplerConfig(cma_popsize=7)
    s = make_sampler("cma", sweep[0].dim, seed=7, config=cfg)
    s.begin_run(sweep[0].initial_guess())
    assert s.max_ask() == 8  # the initial guess plus the first population
    X, kinds = s.ask(8)
    assert kinds == ["initial"] + ["mutation"] * 7
    assert np.all((X >= 0) & (X <= 1)) and s.max_ask() == 0
    s.tell(X, sweep[0].evaluate_batch(X))
    assert s.max_ask() == 7


def test_cma_warm_starts_from_the_previous_xfavorite(sweep):
    cfg = SamplerConfig(cma_warm_sigma0=0.05)
    s = make_sampler("cma", sweep[0].dim, seed=8, config=cfg)
    s.begin_run(sweep[0].initial_guess())
    optimize(sweep[0], s, 300)
    xfav = s.xfavorite
    s.begin_run(sweep[1].initial_guess())
    X, kinds = s.ask(s.max_ask())
    assert kinds[0] == "initial" and np.array_equal(X[0], sweep[1].initial_guess())
    centre = X[1:].mean(axis=0)  # the new population is centred near xfavorite
    assert np.linalg.norm(centre - xfav) < np.linalg.norm(centre - sweep[1].initial_guess())
    assert np.max(np.abs(X[1:] - xfav)) < 0.3  # and uses the warm step size
