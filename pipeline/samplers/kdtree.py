"""A kd-tree over the unit box [0,1]^D with exactly one evaluated sample per leaf
(docs/design.md#samplers).

The leaves partition the box into axis-aligned boxes. Every node carries the sum of
``w * V**e`` over the leaves below it (w = the leaf sample's weight, V = the leaf's volume), so a
leaf is chosen with probability ``w V^e / total`` by one descent from the root: O(depth).

Node fields live in parallel Python lists rather than numpy arrays because the descents read
one scalar per level, and list indexing is several times cheaper than numpy scalar indexing.
Samples live in a growing numpy array (row = sample id, in insertion order).

Every update recomputes the sums of all ancestors of the changed leaf from their two children,
so a node's sum is a pure function of the current leaf values and the tree's shape: rebuilding
the tree by inserting the same samples in the same order gives bit-identical sums.
"""

from __future__ import annotations

import heapq

import numpy as np

_NONE = -1


class KDTree:
    """The sample tree. ``dim``: D; ``exponent``: e in the selection weight w * V**e (0 or 1)."""

    def __init__(self, dim: int, exponent: int = 1, capacity: int = 256):
        self.dim = int(dim)
        self.exponent = int(exponent)
        self._X = np.empty((max(capacity, 1), self.dim), dtype=np.float64)
        self._w: list[float] = []
        self._leaf_of: list[int] = []  # sample id -> leaf node id
        # node id -> fields; internal nodes have _sample == -1, leaves _left == -1
        self._left: list[int] = []
        self._right: list[int] = []
        self._parent: list[int] = []
        self._dim: list[int] = []
        self._split: list[float] = []
        self._sample: list[int] = []
        self._volume: list[float] = []
        self._sum: list[float] = []

    # ----------------------------------------------------------------------------- queries
    @property
    def n_samples(self) -> int:
        return len(self._w)

    @property
    def total(self) -> float:
        """Sum of w * V**e over all leaves (0.0 for an empty tree)."""
        return self._sum[0] if self._sum else 0.0

    @property
    def samples(self) -> np.ndarray:
        """(N, D) view of the stored samples in insertion order (do not modify)."""
        return self._X[: self.n_samples]

    @property
    def weights(self) -> np.ndarray:
        """(N,) copy of the sample weights in insertion order."""
        return np.asarray(self._w, dtype=np.float64)

    def sample(self, sample_id: int) -> np.ndarray:
        """(D,) copy of one stored sample."""
        return self._X[sample_id].copy()

    def weight(self, sample_id: int) -> float:
        return self._w[sample_id]

    def leaf_of(self, sample_id: int) -> int:
        return self._leaf_of[sample_id]

    def sample_at(self, leaf: int) -> int:
        return self._sample[leaf]

    def node_sum(self, node: int) -> float:
        return self._sum[node]

    def leaf_volume(self, leaf: int) -> float:
        return self._volume[leaf]

    @property
    def n_nodes(self) -> int:
        return len(self._sum)

    def parent(self, node: int) -> int:
        """The parent node id, or -1 for the root."""
        return self._parent[node]

    def children(self, node: int) -> tuple[int, int]:
        """(left, right) node ids, or (-1, -1) for a leaf."""
        return self._left[node], self._right[node]

    def leaves(self) -> list[int]:
        """Ids of all leaf nodes (in node-id order)."""
        return [n for n, s in enumerate(self._sample) if s != _NONE]

    def find_leaf(self, x: np.ndarray) -> int:
        """The leaf whose box holds x ((D,) in [0,1]); -1 for an empty tree."""
        if not self._sum:
            return _NONE
        xs = x.tolist()
        node, left, dim, split = 0, self._left, self._dim, self._split
        while left[node] != _NONE:
            node = left[node] if xs[dim[node]] < split[node] else self._right[node]
        return node

    def leaf_box(self, leaf: int) -> tuple[np.ndarray, np.ndarray]:
        """(lo, hi), each (D,): the leaf's box, found by walking up to the root."""
        lo = np.zeros(self.dim)
        hi = np.ones(self.dim)
        node, parent = leaf, self._parent[leaf]
        while parent != _NONE:
            d, s = self._dim[parent], self._split[parent]
            # Walking upwards meets the deepest (tightest) bound of each side first.
            if self._left[parent] == node:
                hi[d] = min(hi[d], s)
            else:
                lo[d] = max(lo[d], s)
            node, parent = parent, self._parent[parent]
        return lo, hi

    def select(self, u: float) -> int:
        """The leaf chosen by u in [0, 1): leaf i covers a share w_i V_i^e / total of [0, 1).

        Requires ``total > 0``. One descent; a rounding overshoot at the end of a subtree is
        sent to the side that has weight, so a zero-weight leaf is never returned.
        """
        left, right, sums = self._left, self._right, self._sum
        node = 0
        target = u * sums[0]
        while left[node] != _NONE:
            lnode, rnode = left[node], right[node]
            lsum = sums[lnode]
            if (target < lsum or sums[rnode] <= 0.0) and lsum > 0.0:
                node = lnode
            else:
                target -= lsum
                node = rnode
        return node

    # ----------------------------------------------------------------------------- updates
    def insert(self, x: np.ndarray, w: float) -> tuple[int, bool]:
        """Store sample x ((D,) in [0,1]) with weight w >= 0; returns (sample id, is_new).

        If x equals the sample of the leaf that holds it, only that sample's weight is
        overwritten (a re-evaluation). Otherwise that leaf is split between the two samples.
        """
        if not self._sum:
            sid = self._add_sample(x, w)
            self._add_node(_NONE, sid, 1.0)
            self._leaf_of.append(0)
            self._refresh_up(0)
            return sid, True
        leaf, lo, hi = self._descend_with_box(x)
        old = self._sample[leaf]
        if np.array_equal(self._X[old], x):
            self.set_weight(old, w)
            return old, False
        sid = self._add_sample(x, w)
        self._leaf_of.append(_NONE)
        self._split_leaf(leaf, old, sid, lo, hi)
        return sid, True

    def set_weight(self, sample_id: int, w: float) -> None:
        """Overwrite one sample's weight and refresh the sums above its leaf."""
        self._w[sample_id] = float(w)
        self._refresh_up(self._leaf_of[sample_id])

    # ----------------------------------------------------------------------------- internals
    def _add_sample(self, x: np.ndarray, w: float) -> int:
        sid = len(self._w)
        if sid == self._X.shape[0]:
            grown = np.empty((2 * sid, self.dim), dtype=np.float64)
            grown[:sid] = self._X
            self._X = grown
        self._X[sid] = x
        self._w.append(float(w))
        return sid

    def _add_node(self, parent: int, sample_id: int, volume: float) -> int:
        node = len(self._sum)
        self._left.append(_NONE)
        self._right.append(_NONE)
        self._parent.append(parent)
        self._dim.append(_NONE)
        self._split.append(0.0)
        self._sample.append(sample_id)
        self._volume.append(volume)
        self._sum.append(0.0)
        return node

    def _descend_with_box(self, x: np.ndarray) -> tuple[int, np.ndarray, np.ndarray]:
        """The leaf holding x and its box (lo, hi), tracked on the way down."""
        xs = x.tolist()
        lo = np.zeros(self.dim)
        hi = np.ones(self.dim)
        node, left, dim, split = 0, self._left, self._dim, self._split
        while left[node] != _NONE:
            d, s = dim[node], split[node]
            if xs[d] < s:
                hi[d] = s
                node = left[node]
            else:
                lo[d] = s
                node = self._right[node]
        return node, lo, hi

    def _split_leaf(self, leaf: int, old: int, new: int, lo: np.ndarray, hi: np.ndarray) -> None:
        """Turn ``leaf`` into an internal node with one child per sample."""
        x_old, x_new = self._X[old], self._X[new]
        d, s = split_dimension(x_old, x_new, hi - lo)
        low_sid, high_sid = (old, new) if x_old[d] < x_new[d] else (new, old)
        widths = hi - lo
        widths[d] = s - lo[d]
        v_left = float(np.prod(widths))
        widths[d] = hi[d] - s
        v_right = float(np.prod(widths))
        left = self._add_node(leaf, low_sid, v_left)
        right = self._add_node(leaf, high_sid, v_right)
        self._left[leaf], self._right[leaf] = left, right
        self._dim[leaf], self._split[leaf] = d, s
        self._sample[leaf] = _NONE
        self._leaf_of[low_sid], self._leaf_of[high_sid] = left, right
        self._sum[left] = self._leaf_value(left)
        self._refresh_up(right)

    def _leaf_value(self, leaf: int) -> float:
        w = self._w[self._sample[leaf]]
        return w * self._volume[leaf] if self.exponent == 1 else w

    def _refresh_up(self, leaf: int) -> None:
        """Recompute the leaf's value and every ancestor's sum from its children."""
        sums, left, right, parent = self._sum, self._left, self._right, self._parent
        sums[leaf] = self._leaf_value(leaf)
        node = parent[leaf]
        while node != _NONE:
            sums[node] = sums[left[node]] + sums[right[node]]
            node = parent[node]


def split_dimension(x_old: np.ndarray, x_new: np.ndarray, widths: np.ndarray) -> tuple[int, float]:
    """(d, s): split the widest side among the dimensions where the two samples differ.

    Ties go to the lowest dimension index. s is the midpoint, moved onto the larger coordinate
    when rounding puts it onto the smaller one, so that ``smaller < s <= larger`` always holds
    and each sample is found again on its own side (left: x[d] < s, right: x[d] >= s).
    """
    candidates = np.where(x_old != x_new, widths, -1.0)
    d = int(np.argmax(candidates))
    a, b = float(x_old[d]), float(x_new[d])
    small, large = (a, b) if a < b else (b, a)
    s = 0.5 * (a + b)
    if not small < s <= large:
        s = large
    return d, s


def prune_survivors(tree: KDTree, n_keep: int) -> np.ndarray:
    """Sample ids (ascending) left after merging sibling leaf pairs down to ``n_keep`` leaves.

    Repeatedly merges the pair of sibling leaves with the smallest summed w * V into their
    parent, which keeps the fitter sample (the earlier one on a tie) and the union box. The
    pruning always uses w * V (e = 1), whatever the tree's selection exponent.
    """
    n_leaves = tree.n_samples
    if n_keep >= n_leaves:
        return np.arange(n_leaves)
    # per node: (weight, volume, sample id) of the leaf it is or has become by merging
    rep = {leaf: (tree.weight(tree.sample_at(leaf)), tree.leaf_volume(leaf), tree.sample_at(leaf))
           for leaf in tree.leaves()}
    heap: list[tuple[float, int]] = []
    for node in range(tree.n_nodes):
        _push_if_mergeable(tree, node, rep, heap)
    while n_leaves > n_keep:
        _, node = heapq.heappop(heap)
        left, right = tree.children(node)
        (wl, vl, sl), (wr, vr, sr) = rep.pop(left), rep.pop(right)
        keep = (wl, sl) if (wl > wr or (wl == wr and sl < sr)) else (wr, sr)
        rep[node] = (keep[0], vl + vr, keep[1])
        n_leaves -= 1
        parent = tree.parent(node)
        if parent != _NONE:
            _push_if_mergeable(tree, parent, rep, heap)
    return np.sort(np.fromiter((r[2] for r in rep.values()), dtype=np.int64))


def _push_if_mergeable(tree: KDTree, node: int, rep: dict, heap: list) -> None:
    left, right = tree.children(node)
    if left != _NONE and left in rep and right in rep:
        key = rep[left][0] * rep[left][1] + rep[right][0] * rep[right][1]
        heapq.heappush(heap, (key, node))
