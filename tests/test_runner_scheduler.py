"""Lazy submission (``pipeline.runner.scheduler``) and the idle share (``utilization``), on the
real expansion of a manifest with one chain next to many independent runs. A small discrete
event simulation (workers, a FIFO queue like Ray's, run times proportional to the budget) shows
what the order does to the tail; nothing here is timed."""

from __future__ import annotations

import heapq

import pytest

from pipeline.jobs import expand
from pipeline.manifest import load_manifest
from pipeline.runner.plan import plan
from pipeline.runner.scheduler import LazyScheduler
from pipeline.runner.utilization import utilization

MIXED = """
name = "mixed"
[defaults]
samples = 100
random_samples = 10
samplers = ["independent"]
repeats = 6
[states.stand]
clip = "stand"
[states.crouch]
clip = "crouch"
[[transitions]]
from = "stand"
to = "crouch"
[[transitions]]
from = "crouch"
to = "stand"
[[schedules]]
name = "jerk"
vary = "sigma.J"
values = [200, 150, 110, 65]
samplers = ["sequential"]
repeats = 1
transitions = ["stand-crouch"]
"""


@pytest.fixture(scope="module")
def items(tmp_path_factory):
    path = tmp_path_factory.mktemp("mixed") / "m.toml"
    path.write_text(MIXED)
    out = plan(expand(load_manifest(path)), {}, lambda chain, step: None)
    assert sum(it.after is not None for it in out) == 3 and len(out) == 10
    return out


def test_the_chain_goes_first_and_its_successor_takes_the_freed_worker(items):
    s = LazyScheduler(items, cpus=2)
    first = s.take()
    assert items[first[0]].job.schedule == "jerk" and items[first[0]].job.step == 0
    assert len(first) == 2, "a running step with a successor: no run queued behind the workers"
    s.finished(first[1])  # the independent run returns first
    nxt = s.take()
    assert len(nxt) == 1 and items[nxt[0]].after is None
    s.finished(first[0])  # the chain's step 0 returns
    assert s.take() == [first[0] + 1], "its successor, before any independent run"


def test_one_run_queued_while_no_chain_waits(items):
    s = LazyScheduler([it for it in items if it.job.schedule == "single"], cpus=2)
    assert len(s.take()) == 3  # cpus + 1
    assert s.take() == []


def test_every_item_once_successors_after_their_step(items):
    s, seen, done = LazyScheduler(items, cpus=2), [], set()
    while s.pending or s.in_flight:
        for i in s.take():
            assert items[i].after is None or items[i].after in done
            seen.append(i)
        i = min(s.in_flight)
        s.finished(i)
        done.add(i)
    assert sorted(seen) == list(range(len(items)))
    assert s.stats().max_in_flight <= 3 and s.stats().successors == 3


def simulate(items, cpus: int, order) -> float:
    """Idle share of ``cpus`` workers running ``items`` (duration = samples) submitted in the
    order ``order(finished index or None) -> indices`` gives. Like Ray, a task joins the back
    of the ready queue when it is submitted with its input there, or when its input appears."""
    clock, free, running, spans, done = 0.0, cpus, [], [], set()
    ready, waiting = [], []

    def arrive(indices):
        for i in indices:
            (ready if items[i].after is None or items[i].after in done else waiting).append(i)

    arrive(order(None))
    while ready or running:
        while free and ready:
            i = ready.pop(0)
            heapq.heappush(running, (clock + items[i].job.settings.samples, i, clock))
            free -= 1
        end, i, start = heapq.heappop(running)
        clock, free = end, free + 1
        spans.append((start + 1, end + 1))  # +1: utilization ignores zero epochs
        done.add(i)
        unblocked = [w for w in waiting if items[w].after == i]
        waiting = [w for w in waiting if w not in unblocked]
        ready.extend(unblocked)
        arrive(order(i))
    return utilization(spans, cpus).idle_share


def test_lazy_order_removes_the_idle_tail(items):
    eager = simulate(items, 2, lambda i: range(len(items)) if i is None else [])
    s = LazyScheduler(items, cpus=2)

    def lazy(i):
        if i is not None:
            s.finished(i)
        return s.take()

    assert eager > 0.1, "all submitted up front: the chain's steps queue behind the others"
    assert simulate(items, 2, lazy) == pytest.approx(0.0)


def test_utilization_counts_the_tail_as_idle():
    u = utilization([(10.0, 20.0), (10.0, 30.0)], cpus=2)
    assert (u.window_s, u.busy_s, u.idle_share) == (20.0, 30.0, 0.25)
    assert utilization([], cpus=2).idle_share == 0.0
