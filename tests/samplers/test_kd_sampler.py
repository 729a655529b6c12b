"""Ask order, stale re-evaluation, the best, and the chain modes of the kd-tree sampler."""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.samplers import SamplerConfig, make_sampler, optimize


def _tell_all(sampler, problem, X):
    sampler.tell(X, problem.evaluate_batch(X))


def test_fresh_run_asks_initial_guess_then_n_random_uniform(bowl):
    cfg = SamplerConfig(n_random=20, batch_size=8)
    s = make_sampler("independent", bowl.dim, seed=0, config=cfg)
    s.begin_run(bowl.initial_guess())
    kinds = []
    while len(kinds) < 40:
        X, k = s.ask(s.max_ask())
        if not kinds:
            assert np.array_equal(X[0], bowl.initial_guess())
        _tell_all(s, bowl, X)
        kinds += k
    assert kinds[0] == "initial" and kinds[1:21] == ["random"] * 20
    assert set(kinds[21:]) <= {"greedy", "mutation"}


def test_greedy_branch_mutates_the_frozen_best_with_a_small_step(bowl):
    cfg = SamplerConfig(n_random=15, p_greedy=1.0, batch_size=16)
    s = make_sampler("independent", bowl.dim, seed=1, config=cfg)
    s.begin_run(bowl.initial_guess())
    X, _ = s.ask(16)
    _tell_all(s, bowl, X)
    best = s.best_x
    X, kinds = s.ask(16)
    assert kinds == ["greedy"] * 16
    assert np.all(np.abs(X - best) < 0.06)  # 6 sigma of greedy_sigma = 0.01


def test_stale_sample_is_returned_unchanged_exactly_once(bowl):
    cfg = SamplerConfig(n_random=0, p_greedy=0.0, batch_size=8)
    s = make_sampler("sequential", bowl.dim, seed=2, config=cfg)
    old = np.full(bowl.dim, 0.25)
    s.begin_run(old)
    _tell_all(s, bowl, s.ask(1)[0])
    s.begin_run(np.full(bowl.dim, 0.75))
    assert s.stale.tolist() == [True]
    X, kinds = s.ask(8)
    # The only leaf is stale: chosen once -> re-evaluated as is; chosen again in the same
    # frozen batch -> mutated like any sample.
    assert kinds == ["initial", "reeval"] + ["mutation"] * 6
    assert np.array_equal(X[1], old)
    _tell_all(s, bowl, X)
    X2, kinds2 = s.ask(8)
    assert "reeval" not in kinds2 and not s.stale.any()


def test_every_stale_sample_is_reevaluated_at_most_once(sweep):
    cfg = SamplerConfig(n_random=30, batch_size=16)
    s = make_sampler("sequential", sweep[0].dim, seed=3, config=cfg)
    s.begin_run(sweep[0].initial_guess())
    optimize(sweep[0], s, 300)
    s.begin_run(sweep[1].initial_guess())  # also inserts run 1's last, partial batch
    old = s.tree.samples.copy()
    assert s.stale.all() and len(old) == 300
    reevals = []
    for _ in range(40):
        X, kinds = s.ask(s.max_ask())
        reevals += [tuple(x) for x, k in zip(X, kinds) if k == "reeval"]
        _tell_all(s, sweep[1], X)
    assert len(reevals) > 10 and len(set(reevals)) == len(reevals)
    old_rows = {tuple(x) for x in old}
    assert all(r in old_rows for r in reevals)
    reeval_ids = [i for i, x in enumerate(old) if tuple(x) in set(reevals)]
    assert not s.stale[reeval_ids].any()  # their new weight replaced the old one


def test_best_ignores_stale_weights(make_bowl):
    s = make_sampler("sequential", 4, seed=4, config=SamplerConfig(n_random=10, batch_size=8))
    high, low = make_bowl(scale=1.0), make_bowl(scale=1e-3)
    s.begin_run(high.initial_guess())
    optimize(high, s, 100)
    assert s.best_fitness > 0.01
    s.begin_run(low.initial_guess())
    assert s.best_x is None and s.best_fitness == -np.inf
    result = optimize(low, s, 100)
    assert s.best_fitness <= 1e-3 and s.best_fitness == result.fitness.max()
    assert np.all(result.best_so_far <= 1e-3)
    assert "reeval" in result.kind  # stale samples were there, and steered the search


def test_restart_best_evaluates_the_previous_best_first(bowl):
    s = make_sampler("restart-best", bowl.dim, seed=5, config=SamplerConfig(n_random=10))
    s.begin_run(bowl.initial_guess())
    optimize(bowl, s, 200)
    prev_best = s.best_x
    s.begin_run(bowl.initial_guess())
    assert s.tree.n_samples == 0
    X, kinds = s.ask(3)
    assert kinds == ["reeval", "initial", "random"]
    assert np.array_equal(X[0], prev_best) and np.array_equal(X[1], bowl.initial_guess())


def test_independent_forgets_everything(bowl):
    s = make_sampler("independent", bowl.dim, seed=6, config=SamplerConfig(n_random=10))
    s.begin_run(bowl.initial_guess())
    optimize(bowl, s, 100)
    s.begin_run(bowl.initial_guess())
    assert s.tree.n_samples == 0 and s.n_evaluated == 0 and s.best_x is None
    assert s.ask(2)[1] == ["initial", "random"]


def test_sequential_prunes_to_n_keep(sweep):
    s = make_sampler("sequential", sweep[0].dim, seed=7,
                     config=SamplerConfig(n_random=20, n_keep=50))
    s.begin_run(sweep[0].initial_guess())
    optimize(sweep[0], s, 300)
    top = s.best_x  # (the last partial batch is only in the tree after the flush)
    s.begin_run(sweep[1].initial_guess())
    tree = s.tree
    assert tree.n_samples == 50 and s.stale.all()
    assert any(np.array_equal(tree.sample(i), top) for i in range(50))  # the fittest survives
    for sid in range(tree.n_samples):
        assert tree.find_leaf(tree.sample(sid)) == tree.leaf_of(sid)
    optimize(sweep[1], s, 200)  # and the run goes on normally


@pytest.mark.parametrize("exponent", [0, 1])
def test_kd_sampler_improves_on_random_search(bowl, exponent):
    cfg = SamplerConfig(n_random=50, exponent=exponent)
    kd = make_sampler("independent", bowl.dim, seed=8, config=cfg)
    rnd = make_sampler("random", bowl.dim, seed=8, config=cfg)
    for s in (kd, rnd):
        s.begin_run(np.full(bowl.dim, 0.9))
        optimize(bowl, s, 600)
    assert kd.best_fitness > 0.9 > rnd.best_fitness


def test_ask_and_tell_are_checked(bowl):
    s = make_sampler("sequential", bowl.dim, seed=9, config=SamplerConfig(batch_size=4))
    with pytest.raises(RuntimeError, match="begin_run"):
        s.ask(1)
    with pytest.raises(ValueError, match="initial_guess"):
        s.begin_run(np.full(bowl.dim, 1.5))
    s.begin_run(bowl.initial_guess())
    X, _ = s.ask(4)
    assert s.max_ask() == 0
    with pytest.raises(ValueError, match="max_ask"):
        s.ask(1)
    with pytest.raises(ValueError, match="ask order"):
        s.tell(X[::-1], [0.1] * 4)
    with pytest.raises(ValueError, match="fitness"):
        s.tell(X, [0.1, -1.0, 0.1, 0.1])
    s.tell(X[:2], [0.1, 0.2])
    s.tell(X[2:], [0.3, 0.0])
    assert s.n_evaluated == 4 and s.best_fitness == 0.3 and s.max_ask() == 4


def test_an_initial_guess_equal_to_a_stale_sample_is_not_asked_again(bowl):
    cfg = SamplerConfig(n_random=0, p_greedy=0.0, batch_size=6)
    s = make_sampler("sequential", bowl.dim, seed=10, config=cfg)
    s.begin_run(bowl.initial_guess())
    _tell_all(s, bowl, s.ask(1)[0])
    s.begin_run(bowl.initial_guess())  # the same guess: its evaluation is the re-evaluation
    X, kinds = s.ask(6)
    assert kinds == ["initial"] + ["mutation"] * 5
    _tell_all(s, bowl, X)
    assert not s.stale.any() and s.tree.n_samples == 6
