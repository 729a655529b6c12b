"""The mutated kd-tree importance sampler and its sequential mode (docs/design.md#samplers, thesis
ch. 10).

One class, three chain behaviours (``mode``), chosen by name in the registry:

- ``sequential``: a new run keeps every sample with its old weight, marks them stale (after an
  optional prune to ``n_keep``), and restarts the initial-guess / ``n_random`` schedule. A stale
  sample steers selection with its old weight until it is chosen; then it is returned unchanged
  once (kind ``reeval``) and its new fitness overwrites the old weight.
- ``independent``: every run starts from an empty tree.
- ``restart-best``: every run starts from an empty tree, but evaluates the previous run's best
  first (kind ``reeval``), then the initial guess.

Ask order within a run: queued firsts (initial guess, ...), ``n_random`` uniform samples, then
per sample: with probability ``p_greedy`` a truncated-normal step of ``greedy_sigma`` around the
best, otherwise a leaf chosen with probability w V^e / sum and its sample mutated per dimension
with ``sigma_i = clip(rel_std * width_i, sigma_min, sigma_max)``, truncated exactly to the box.

Batches: the tree and the greedy centre are frozen for blocks of ``batch_size`` consecutive
samples; told fitness is buffered and inserted (in ask order) once the whole block is told (a
last, partial block at the end of a run is inserted by the next ``begin_run``).
"""

from __future__ import annotations

import numpy as np

from pipeline.samplers import state as st
from pipeline.samplers.base import Sampler
from pipeline.samplers.config import SamplerConfig
from pipeline.samplers.kdtree import KDTree, prune_survivors
from pipeline.samplers.truncnorm import truncnorm_sample

MODES = ("sequential", "independent", "restart-best")


class KDTreeSampler(Sampler):
    """Mutated kd-tree importance sampling; ``mode`` is one of ``MODES`` (also its name)."""

    def __init__(self, mode: str, dim: int, rng: np.random.Generator, config: SamplerConfig):
        if mode not in MODES:
            raise ValueError(f"mode must be one of {MODES}, got {mode!r}")
        super().__init__(mode, dim, rng, config)
        self._reset_tree()
        self._queue: list[tuple[np.ndarray, str]] = []  # samples asked first in a run
        self._n_random_done = 0
        self._buf_X: list[np.ndarray] = []  # told, waiting for the next block to be inserted
        self._buf_f: list[float] = []
        self._frozen_best: np.ndarray | None = None  # greedy centre, frozen per block

    @property
    def tree(self) -> KDTree:
        """The sample tree (read-only use: tests and diagnostics)."""
        return self._tree

    @property
    def stale(self) -> np.ndarray:
        """(N,) bool per stored sample (tree sample id order): weight from an earlier run."""
        return np.asarray(self._stale, dtype=bool)

    # ----------------------------------------------------------------------------- run control
    def _reset_tree(self) -> None:
        self._tree = KDTree(self.dim, self.config.exponent)
        self._stale: list[bool] = []
        self._pending: list[bool] = []  # stale sample asked for re-evaluation, not yet inserted
        self._order: list[int] = []  # insertion sequence number per sample
        self._next_order = 0

    def _end_run(self) -> None:
        self._prev_best = self.best_x
        self._flush()

    def _begin_run(self, x0: np.ndarray) -> None:
        self._queue = []
        if self.name == "sequential":
            self._carry_over()
        else:
            self._reset_tree()
            if self.name == "restart-best" and self._prev_best is not None:
                self._queue.append((self._prev_best, "reeval"))
        self._queue.append((x0, "initial"))
        self._mark_queued_as_pending()
        self._n_random_done = 0
        self._frozen_best = None

    def _carry_over(self) -> None:
        """Sequential mode: prune (optional), rebuild, and mark every sample stale."""
        n_keep = self.config.n_keep
        if n_keep is not None and self._tree.n_samples > n_keep:
            keep = prune_survivors(self._tree, n_keep)
            X, w = self._tree.samples[keep].copy(), self._tree.weights[keep]
            order = [self._order[i] for i in keep]
            next_order = self._next_order
            self._reset_tree()
            for x, wi, o in zip(X, w, order):
                self._insert(x, wi, order=o)
            self._next_order = next_order
        # Without pruning the tree is kept: rebuilding it in insertion order gives the same tree.
        n = self._tree.n_samples
        self._stale, self._pending = [True] * n, [False] * n

    def _mark_queued_as_pending(self) -> None:
        """A queued first sample equal to a stale one is its re-evaluation: do not ask it twice."""
        for x, _ in self._queue:
            leaf = self._tree.find_leaf(x)
            if leaf >= 0:
                sid = self._tree.sample_at(leaf)
                if self._stale[sid] and np.array_equal(self._tree.samples[sid], x):
                    self._pending[sid] = True

    # ----------------------------------------------------------------------------- blocks
    def _next_block_length(self) -> int:
        return self.config.batch_size

    def _start_block(self) -> int:
        return self.config.batch_size

    def _tell(self, X: np.ndarray, f: np.ndarray, kinds: list[str]) -> None:
        self._buf_X.extend(X.copy())  # the caller may reuse its array before the flush
        self._buf_f.extend(f.tolist())
        if self._told == self._block_end:  # the batch is complete: the tree takes it in
            self._flush()
            self._frozen_best = self.best_x

    def _flush(self) -> None:
        """Insert the buffered told samples, in ask order."""
        for x, w in zip(self._buf_X, self._buf_f):
            self._insert(x, w)
        self._buf_X, self._buf_f = [], []

    def _insert(self, x: np.ndarray, w: float, order: int | None = None) -> None:
        sid, is_new = self._tree.insert(x, w)
        if is_new:
            self._stale.append(False)
            self._pending.append(False)
            self._order.append(self._next_order if order is None else order)
            self._next_order = self._order[-1] + 1
        else:  # a re-evaluation (or a repeated vector): the new goal's weight replaces the old
            self._stale[sid] = False
            self._pending[sid] = False

    # ----------------------------------------------------------------------------- asking
    def _ask_one(self) -> tuple[np.ndarray, str]:
        cfg, rng = self.config, self._rng
        if self._queue:
            x, kind = self._queue.pop(0)
            return x.copy(), kind
        if self._n_random_done < cfg.n_random:
            self._n_random_done += 1
            return rng.random(self.dim), "random"
        greedy = rng.random() < cfg.p_greedy
        if greedy and self._frozen_best is not None:
            sigma = np.full(self.dim, cfg.greedy_sigma)
            return truncnorm_sample(rng, self._frozen_best, sigma), "greedy"
        if self._tree.total <= 0.0:  # nothing has weight yet: nothing to importance-sample
            return rng.random(self.dim), "random"
        return self._mutate_chosen_leaf()

    def _mutate_chosen_leaf(self) -> tuple[np.ndarray, str]:
        tree, cfg = self._tree, self.config
        leaf = tree.select(self._rng.random())
        sid = tree.sample_at(leaf)
        if self._stale[sid] and not self._pending[sid]:
            self._pending[sid] = True
            return tree.sample(sid), "reeval"
        lo, hi = tree.leaf_box(leaf)
        sigma = np.minimum(np.maximum(cfg.rel_std * (hi - lo), cfg.sigma_min), cfg.sigma_max)
        return truncnorm_sample(self._rng, tree.samples[sid], sigma), "mutation"

    # ----------------------------------------------------------------------------- checkpoints
    def state_arrays(self) -> dict[str, np.ndarray]:
        arrays = self._base_state()
        tree = self._tree
        arrays.update(
            samples=tree.samples.copy(),
            weights=tree.weights,
            stale=np.asarray(self._stale, dtype=bool),
            reeval_pending=np.asarray(self._pending, dtype=bool),
            insertion_order=np.asarray(self._order, dtype=np.int64),
            next_order=np.array(self._next_order),
            n_random_done=np.array(self._n_random_done),
            queue_X=np.asarray([q[0] for q in self._queue]).reshape(-1, self.dim),
            queue_kinds=st.kinds_array([q[1] for q in self._queue]),
            told_buffer_X=np.asarray(self._buf_X, dtype=np.float64).reshape(-1, self.dim),
            told_buffer_f=np.asarray(self._buf_f, dtype=np.float64),
            frozen_best_x=st.vector_or_empty(self._frozen_best),
        )
        return arrays

    @classmethod
    def from_arrays(cls, arrays: dict[str, np.ndarray], config: SamplerConfig) -> "KDTreeSampler":
        """Rebuild a sampler saved by ``state_arrays`` (the tree by re-insertion in order)."""
        dim = st.get_int(arrays, "dim")
        self = cls(st.get_str(arrays, "name"), dim, np.random.default_rng(0), config)
        self._load_base(arrays)
        order = st.require(arrays, "insertion_order").astype(np.int64)
        if np.any(np.diff(order) <= 0):
            raise ValueError("sampler checkpoint: insertion_order must be strictly increasing")
        X = st.require(arrays, "samples").reshape(-1, dim)
        for x, w, o in zip(X, st.require(arrays, "weights"), order.tolist()):
            self._insert(np.array(x, dtype=np.float64), float(w), order=o)
        self._stale = st.require(arrays, "stale").astype(bool).tolist()
        self._pending = st.require(arrays, "reeval_pending").astype(bool).tolist()
        self._next_order = st.get_int(arrays, "next_order")
        self._n_random_done = st.get_int(arrays, "n_random_done")
        qX = st.require(arrays, "queue_X").reshape(-1, dim)
        self._queue = [(x.copy(), str(k)) for x, k in zip(qX, st.require(arrays, "queue_kinds"))]
        self._buf_X = list(st.require(arrays, "told_buffer_X").reshape(-1, dim).copy())
        self._buf_f = st.require(arrays, "told_buffer_f").astype(np.float64).tolist()
        self._frozen_best = st.vector_or_none(st.require(arrays, "frozen_best_x"))
        return self
