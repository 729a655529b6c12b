"""Driver loop: submit work items as Ray tasks, collect outcomes, write them to the store.

Runs are submitted lazily (``scheduler.LazyScheduler``): about as many in flight as the cluster
has CPUs, a chain's next step the moment its previous step returns, then the costliest remaining
chain. Step k+1 takes step k's state object reference as its argument, so the state never passes
through the driver's hands except to be checkpointed. A freed worker gets its next run before
the driver writes the finished one. Only the driver writes files (``RunStore``), one finished
run at a time. Ctrl-C (or a ``KeyboardInterrupt`` raised by the progress callback) cancels what
is still pending and returns; every file already written is complete, so re-running resumes.
The files the runs read travel with the tasks (``runner.shipping``), so no node needs them.
Every tick the driver also looks at the cluster's nodes (``runner.nodes``): a lost node's runs
are re-run by Ray and counted, a joined node's CPUs get work, and a lost head ends the run
with a ``ClusterLostError`` (the directory stays resumable).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import ray
from ray.util.scheduling_strategies import NodeAffinitySchedulingStrategy

from pipeline.errors import ClusterLostError
from pipeline.jobs import Chain, RunJob
from pipeline.motion.run_status import COMPLETED, RUN_NO_TRANSITION
from pipeline.runner.nodes import NodeWatch, record_session
from pipeline.runner.plan import WorkItem, plan
from pipeline.runner.progress import ProgressFn, ProgressTracker
from pipeline.runner.records import curve_columns, failed_outcome, run_row
from pipeline.runner.scheduler import LazyScheduler
from pipeline.runner.shipping import collect
from pipeline.runner.tasks import ProgressBoard, run_task
from pipeline.runner.worker import DEFAULT_FACTORY, RunOutcome
from pipeline.store import RunStore

TICK_S = 0.5


@dataclass
class RunSummary:
    """How a ``run_chains`` call ended. ``failures``: (run_id, transition, reason) of failed
    runs; ``no_transition``: the same for runs that ran but found no transition (not failures:
    ``pipeline.motion.run_status``)."""

    runs_total: int
    runs_skipped: int = 0
    runs_done: int = 0
    runs_failed: int = 0
    evaluations: int = 0
    wall_s: float = 0.0
    interrupted: bool = False
    failures: list[tuple[str, str, str]] = field(default_factory=list)
    no_transition: list[tuple[str, str, str]] = field(default_factory=list)  # ran, found none
    # (started_at, finished_at) epoch seconds of every run this session (``utilization``)
    spans: list[tuple[float, float]] = field(default_factory=list)
    cluster_cpus: int = 0
    max_in_flight: int = 0
    nodes_lost: list[str] = field(default_factory=list)  # addresses of nodes lost meanwhile
    nodes_joined: list[str] = field(default_factory=list)
    runs_rerun: int = 0  # runs Ray ran again after their worker or node was lost


class _Submitted:
    def __init__(self, index: int, item: WorkItem, out_ref, state_ref):
        self.index, self.item, self.out_ref, self.state_ref = index, item, out_ref, state_ref


class _Submitter:
    """Submits the scheduler's picks as Ray tasks; ``pending`` maps out refs to submissions.
    A submission is kept until its successor has been submitted (which needs its state ref)."""

    def __init__(self, items: list[WorkItem], cpus: int, factory: str, board, shipment=None):
        self.items, self.factory, self.board, self.shipment = items, factory, board, shipment
        self.scheduler = LazyScheduler(items, cpus)
        self.pending: dict = {}  # out_ref -> _Submitted, still running
        self._held: dict[int, _Submitted] = {}  # returned, successor not yet submitted

    def top_up(self) -> None:
        for i in self.scheduler.take():
            item = self.items[i]
            prev = self._held.pop(item.after).state_ref if item.after is not None else item.state
            out_ref, state_ref = run_task.remote(item.job, prev, self.factory, self.board,
                                                 self.shipment)
            self.pending[out_ref] = _Submitted(i, item, out_ref, state_ref)

    def returned(self, ref) -> _Submitted:
        """The submission of a ready ``ref``; its slot goes to the next run."""
        sub = self.pending.pop(ref)
        if self.scheduler.has_successor(sub.index):
            self._held[sub.index] = sub
        self.scheduler.finished(sub.index)
        return sub


class _BoardReader:
    """Reads a ``ProgressBoard`` without waiting: one read in flight, its answer taken when
    ready. ``in_flight(running)`` sums the latest counts of the runs still running."""

    def __init__(self):
        # on the driver's own node: a worker node lost must not take the board with it
        here = NodeAffinitySchedulingStrategy(ray.get_runtime_context().get_node_id(), soft=True)
        self.board = ProgressBoard.options(scheduling_strategy=here).remote()
        self._ref, self._latest = None, {}

    def in_flight(self, running: set[str]) -> int:
        try:
            if self._ref is not None and ray.wait([self._ref], timeout=0)[0]:
                self._latest, self._ref = ray.get(self._ref), None
            if self._ref is None:
                self._ref = self.board.read.remote()
        except ray.exceptions.RayError:  # the board is lost: progress moves per run again
            self._latest, self._ref = {}, None
        return sum(n for run_id, n in self._latest.items() if run_id in running)

    def close(self) -> None:
        ray.kill(self.board)


def _collect(sub: _Submitted) -> tuple[RunOutcome, dict | None]:
    try:
        out = ray.get(sub.out_ref)
    except ray.exceptions.RayError as exc:
        return failed_outcome(sub.item.job, f"task lost: {type(exc).__name__}: "
                                            f"{str(exc).splitlines()[0][:300]}"), None
    state = ray.get(sub.state_ref) if out.status in COMPLETED else None
    return out, state


def _record(store: RunStore, job: RunJob, out: RunOutcome, state: dict | None, *,
            cluster_cpus: int, keep_checkpoints: bool) -> None:
    best_path = ckpt = ""
    stale = None  # the previous step's checkpoint, superseded by this step's
    if out.status in COMPLETED:
        store.write_curves(job.schedule, job.sampler, job.run_id, curve_columns(job, out))
        if out.best_x is not None:
            best_path = store.write_best(job.run_id, out.best_x)
        if state is not None:
            ckpt = store.write_checkpoint(job.chain_id, job.step, state)
            if not keep_checkpoints and job.step > 0:
                stale = job.step - 1
    # the row reaches runs.parquet before the checkpoint it supersedes is deleted, so a resume
    # always finds either this row or that checkpoint; other rows are written every few seconds
    # (runs.parquet is rewritten whole: once per short run would cost the driver real CPU)
    store.record_run(run_row(job, out, best_path=best_path, checkpoint_path=ckpt,
                             cluster_cpus=cluster_cpus), defer=stale is None)
    if stale is not None:
        store.remove_checkpoint(job.chain_id, stale)


def _describe(job: RunJob, out: RunOutcome) -> str:
    what = f"{job.transition} {job.schedule}[{job.step}] {job.sampler} #{job.repeat}"
    if out.status == RUN_NO_TRANSITION:
        return f"{what}: no transition: {out.reason}"
    if out.status != "ok":
        return f"{what}: failed: {out.reason}"
    return f"{what}: best {out.best.get('fitness', float('nan')):.4g}"


def run_chains(chains: list[Chain], store: RunStore, *, cluster_cpus: int,
               factory: str = DEFAULT_FACTORY, progress_fn: ProgressFn | None = None,
               keep_checkpoints: bool = False,
               warm_states: dict[str, dict] | None = None) -> RunSummary:
    """Run every unfinished run of ``chains`` on the connected Ray cluster into ``store``
    (``warm_states``: see ``plan.plan``)."""
    t0 = time.perf_counter()
    all_runs = [r for c in chains for r in c.runs]
    items = plan(chains, store.finished(), store.read_checkpoint, warm_states=warm_states)
    todo = {it.job.run_id for it in items}
    summary = RunSummary(len(all_runs), runs_skipped=len(all_runs) - len(items))
    tracker = ProgressTracker(len(all_runs), sum(r.settings.samples for r in all_runs),
                              runs_done=summary.runs_skipped,
                              evals_done=sum(r.settings.samples for r in all_runs
                                             if r.run_id not in todo))
    # the board exists only when somebody watches: a run without a progress_fn pays nothing
    reader = _BoardReader() if progress_fn is not None and items else None
    # the files the runs read (rig, clips, meshes), loaded here once and fetched once per node
    shipment = ray.put(collect(it.job for it in items)) if items else None
    sub = _Submitter(items, cluster_cpus, factory, reader and reader.board, shipment)

    watch = NodeWatch()

    def report(last: str = "", event: str = "") -> None:
        if progress_fn is not None:
            running = {s.item.job.run_id for s in sub.pending.values()}
            progress_fn(tracker.snapshot(last, in_flight=reader.in_flight(running)
                                         if reader else 0, event=event))

    failing = False
    try:
        report()
        sub.top_up()
        while sub.pending:
            ready, _ = ray.wait(list(sub.pending), num_returns=1, timeout=TICK_S)
            returned = [sub.returned(ref) for ref in ready]
            sub.top_up()  # freed workers get their next run before the driver writes files
            for s in returned:
                job, (out, state) = s.item.job, _collect(s)
                _record(store, job, out, state, cluster_cpus=cluster_cpus,
                        keep_checkpoints=keep_checkpoints)
                _count(summary, tracker, job, out)
                report(_describe(job, out))
            change = watch.poll()
            if change is not None:  # the scheduler fills the CPUs the cluster has now
                sub.scheduler.cpus = max(change.cpus, 1)
                tracker.nodes_lost += len(change.lost)
                report(event=change.describe())
            elif not ready:
                report()
    except KeyboardInterrupt:
        summary.interrupted = True
        _cancel(sub.pending)
    except ClusterLostError:  # nothing to cancel or release: the cluster is gone
        failing, reader = True, None
        raise
    except BaseException:  # a refused write (disk full ...): stop, keep what is complete
        failing = True
        _cancel(sub.pending)
        raise
    finally:
        summary.nodes_lost, summary.nodes_joined = list(watch.lost), list(watch.joined)
        _close(store, reader, failing, summary)
    summary.wall_s = time.perf_counter() - t0
    summary.cluster_cpus = cluster_cpus
    summary.max_in_flight = sub.scheduler.stats().max_in_flight
    return summary


def _count(summary: RunSummary, tracker: ProgressTracker, job: RunJob, out: RunOutcome) -> None:
    failed = out.status not in COMPLETED
    summary.runs_done += 1
    summary.runs_failed += int(failed)
    summary.evaluations += out.evaluations
    summary.runs_rerun += int(out.attempt > 0)
    tracker.runs_rerun += int(out.attempt > 0)
    if out.started_at and out.finished_at:
        summary.spans.append((out.started_at, out.finished_at))
    if failed:
        summary.failures.append((job.run_id, job.transition, out.reason))
    elif out.status == RUN_NO_TRANSITION:
        summary.no_transition.append((job.run_id, job.transition, out.reason))
    tracker.finished(job.settings.samples, out.evaluations, failed)


def _close(store: RunStore, reader: "_BoardReader | None", failing: bool,
           summary: RunSummary) -> None:
    """Write the deferred rows (and, when nodes came or went or runs ran again, the session's
    entry in ``cluster.json``) and drop the board. When the run is already failing (e.g. the
    disk is full), a failing flush must not hide the first error: those rows' runs are
    simply run again on resume."""
    try:
        store.flush()
        if summary.nodes_lost or summary.nodes_joined or summary.runs_rerun:
            record_session(store.root, nodes_lost=summary.nodes_lost,
                           nodes_joined=summary.nodes_joined, runs_rerun=summary.runs_rerun)
    except OSError:
        if not failing:
            raise
    finally:
        if reader is not None:
            try:
                reader.close()
            except Exception:  # Ray is going down with the error: nothing to release
                pass


def _cancel(pending: dict) -> None:
    """Cancel the tasks still running, each once (its two return refs are one task) and none
    that has already returned: Ray 2.x aborts the driver when a cancellation races with the
    task's own reply ("Check failed: it != submissible_tasks_.end()", ray-project/ray#54798),
    which cancelling a task twice, or one that is finishing, invites."""
    refs = list(pending)
    if not refs:
        return
    try:
        _, running = ray.wait(refs, num_returns=len(refs), timeout=0)
    except Exception:  # Ray is going down: nothing to cancel
        return
    for ref in running:
        try:
            ray.cancel(ref, force=True)
        except Exception:  # already finished or lost: nothing to cancel
            pass
