"""kd-tree invariants, the tie-safe split, selection frequencies and pruning
(docs/design.md#samplers)."""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.samplers.kdtree import KDTree, prune_survivors, split_dimension


def _random_tree(n: int, dim: int, exponent: int, seed: int = 0) -> KDTree:
    rng = np.random.default_rng(seed)
    tree = KDTree(dim, exponent, capacity=4)  # small capacity: exercises the array growth
    for _ in range(n):
        tree.insert(rng.random(dim), rng.exponential())
    return tree


def _leaf_sum_below(tree: KDTree, node: int) -> float:
    left, right = tree.children(node)
    if left == -1:
        return tree.node_sum(node)
    return _leaf_sum_below(tree, left) + _leaf_sum_below(tree, right)


@pytest.mark.parametrize("exponent", [0, 1])
def test_invariants_on_a_random_tree(exponent):
    tree = _random_tree(500, 5, exponent)
    leaves = tree.leaves()
    assert len(leaves) == tree.n_samples == 500
    for sid in range(tree.n_samples):  # every stored sample is found in its own leaf
        leaf = tree.find_leaf(tree.sample(sid))
        assert leaf == tree.leaf_of(sid) and tree.sample_at(leaf) == sid
        lo, hi = tree.leaf_box(leaf)
        assert np.all(lo <= tree.sample(sid)) and np.all(tree.sample(sid) <= hi)
    volumes = np.array([tree.leaf_volume(leaf) for leaf in leaves])
    assert volumes.sum() == pytest.approx(1.0, rel=1e-12)
    for leaf in leaves:  # the stored volume is the box's
        lo, hi = tree.leaf_box(leaf)
        assert tree.leaf_volume(leaf) == pytest.approx(np.prod(hi - lo), rel=1e-12)
    for node in range(tree.n_nodes):  # subtree sums equal the sum of their leaves
        assert tree.node_sum(node) == pytest.approx(_leaf_sum_below(tree, node), rel=1e-12)


def test_leaf_values_are_w_times_volume_to_the_e():
    for exponent in (0, 1):
        tree = _random_tree(50, 3, exponent, seed=3)
        for leaf in tree.leaves():
            w = tree.weight(tree.sample_at(leaf))
            expected = w * tree.leaf_volume(leaf) ** exponent
            assert tree.node_sum(leaf) == pytest.approx(expected, rel=1e-15)


def test_equal_sample_overwrites_weight_without_splitting():
    tree = KDTree(3)
    x = np.array([0.2, 0.4, 0.6])
    tree.insert(x, 1.0)
    tree.insert(np.array([0.9, 0.1, 0.1]), 2.0)
    sid, is_new = tree.insert(x.copy(), 5.0)
    assert not is_new and tree.n_samples == 2 and tree.weight(sid) == 5.0
    assert tree.total == pytest.approx(sum(tree.weight(tree.sample_at(l)) * tree.leaf_volume(l)
                                           for l in tree.leaves()))


def test_tie_safe_split_uses_a_dimension_where_samples_differ():
    # Same coordinate in the widest dimension 0: the split must go to dimension 1.
    d, s = split_dimension(np.array([0.5, 0.2]), np.array([0.5, 0.8]), np.array([1.0, 0.5]))
    assert d == 1 and 0.2 < s <= 0.8
    # Adjacent floats: the midpoint rounds onto the smaller one; it must move to the larger.
    a = 0.3
    b = np.nextafter(a, 1.0)
    d, s = split_dimension(np.array([a]), np.array([b]), np.array([1.0]))
    assert a < s <= b
    tree = KDTree(1)
    tree.insert(np.array([a]), 1.0)
    tree.insert(np.array([b]), 1.0)
    assert tree.find_leaf(np.array([a])) != tree.find_leaf(np.array([b]))


def test_many_samples_sharing_coordinates_stay_findable():
    rng = np.random.default_rng(1)
    tree = KDTree(4)
    grid = rng.choice([0.0, 0.25, 0.5, 1.0], size=(300, 4))  # many exact ties, box edges
    unique = np.unique(grid, axis=0)
    for x in grid:
        tree.insert(x, 1.0)
    assert tree.n_samples == len(unique)
    for sid in range(tree.n_samples):
        assert tree.find_leaf(tree.sample(sid)) == tree.leaf_of(sid)


@pytest.mark.parametrize("exponent", [0, 1])
def test_selection_frequencies_match_weights(exponent):
    tree = _random_tree(40, 3, exponent, seed=7)
    leaves = tree.leaves()
    expected = np.array([tree.node_sum(leaf) for leaf in leaves]) / tree.total
    rng = np.random.default_rng(11)
    n = 100_000
    counts = dict.fromkeys(leaves, 0)
    for u in rng.random(n):
        counts[tree.select(float(u))] += 1
    freq = np.array([counts[leaf] for leaf in leaves]) / n
    assert np.max(np.abs(freq - expected)) < 0.01
    assert sum(counts.values()) == n


def test_select_never_returns_a_zero_weight_leaf():
    tree = KDTree(2)
    for x, w in [([0.1, 0.1], 0.0), ([0.9, 0.9], 1.0), ([0.1, 0.9], 0.0), ([0.9, 0.1], 0.0)]:
        tree.insert(np.array(x), w)
    for u in (0.0, 0.5, np.nextafter(1.0, 0.0)):
        assert tree.weight(tree.sample_at(tree.select(u))) == 1.0


def test_prune_keeps_n_samples_and_the_fittest():
    tree = _random_tree(200, 4, 1, seed=5)
    keep = prune_survivors(tree, 50)
    assert len(keep) == 50 and len(set(keep.tolist())) == 50
    assert np.all(np.diff(keep) > 0)
    best = int(np.argmax(tree.weights))
    assert best in keep.tolist()
    assert len(prune_survivors(tree, 500)) == 200


def test_prune_merges_the_smallest_pair_first():
    tree = KDTree(1)
    # Sibling pairs: (0.1, 0.3) with w*V = 1*0.2 + 0.01*0.3 and (0.7, 0.9) with 5*0.3 + 1*0.2.
    for x, w in [(0.1, 1.0), (0.9, 1.0), (0.3, 0.01), (0.7, 5.0)]:
        tree.insert(np.array([x]), w)
    assert prune_survivors(tree, 3).tolist() == [0, 1, 3]  # (0.1, 0.3) merged, 0.1 kept
    assert prune_survivors(tree, 2).tolist() == [0, 3]  # then (0.7, 0.9), keeping 0.7
