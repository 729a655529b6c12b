"""The Ray side of a run: the task that runs it on a worker, and the board where running runs
post their evaluation counts (imports Ray; used only by the driver)."""

from __future__ import annotations

import ray

from pipeline import shipped
from pipeline.runner.worker import DEFAULT_FACTORY, execute_run


def execute_run_task(job, prev_state, factory: str = DEFAULT_FACTORY, board=None,
                     shipment=None):
    """``execute_run`` telling ``board`` (a ``ProgressBoard`` handle, or None) how far it is,
    with the files' contents the driver shipped (``pipeline.shipped.Shipment``, or None)
    installed first, so the node reads none of the manifest's files."""
    shipped.install(shipment)
    tell = None if board is None else (lambda done: board.tell.remote(job.run_id, done))
    out, state = execute_run(job, prev_state, factory, progress_fn=tell)
    out.attempt = _attempt()
    return out, state


def _attempt() -> int:
    """This task's attempt number (0 the first time; Ray counts a retry after a lost worker or
    node, and a re-run that rebuilds a lost result). Read from Ray's core worker: a Ray without
    that call reports 0."""
    try:
        return int(ray._private.worker.global_worker.core_worker
                   .get_current_task_attempt_number())
    except Exception:
        return 0


# A dead worker is retried (runs are deterministic, so a retry returns the same rows); a run's
# own exceptions never reach Ray: execute_run records them as a failed outcome.
run_task = ray.remote(num_returns=2, max_retries=3, num_cpus=1)(execute_run_task)


@ray.remote(num_cpus=0)
class ProgressBoard:
    """Evaluations made so far by each running run (run id -> count), posted by the workers
    after every sampler batch (fire and forget) and read by the driver on its ticks, so the
    progress display moves within long runs, not only when one finishes. A retried run posts
    again from its first batch. Needs no CPU of its own: it takes none from the runs."""

    def __init__(self):
        self._done: dict[str, int] = {}

    def tell(self, run_id: str, done: int) -> None:
        self._done[run_id] = done

    def read(self) -> dict[str, int]:
        return dict(self._done)
