"""Manifest -> chains of runs, with stable ids and seeds (docs/manifest.md).

Expansion: transitions x schedules x samplers x repeats -> chains; a chain is the list of runs
over its schedule's values. A transition no schedule covers gets one single-step chain per
default sampler and repeat in the pseudo-schedule ``single``, and its retries after them
(``pipeline.retries``: the repeats it runs only where its clip is not physics better, marked
``retry``). Chains of ``sequential``, ``cma``
and ``restart-best`` pass the sampler state from step to step; other samplers' steps are
independent runs.

Ids: ``chain_id`` hashes the chain's whole resolved definition (every step's spec, budgets,
sampler, repeat, manifest seed) and the package version; ``run_id`` hashes the chain id, the step
and the step's spec. File paths enter the hashes as content hashes (``manifest.resolved.identity``),
so ids survive moving the checkout. Seeds: ``SeedSequence([manifest seed, run id])``.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
from dataclasses import dataclass

import numpy as np

import pipeline
from pipeline.manifest.model import CHAINED_SAMPLERS, SINGLE, Manifest, RunSettings, ScheduleDef
from pipeline.manifest.resolved import canonical_json, identity, settings_dict
from pipeline.manifest.specs import step_specs
from pipeline.motion.balance import BalanceGains
from pipeline.motion.guesses import CrossfadeGuess
from pipeline.motion.tail import TrackedTail
from pipeline.motion.spec import (
    Box, ClipState, Environment, MeshProp, Sigmas, TransitionSpec,
)


@dataclass(frozen=True)
class RunJob:
    """One run: ``settings.samples`` evaluations of ``spec`` by ``sampler``.

    order: position in the expansion (stable; the store sorts by it). value: the schedule's
    value at this step (NaN in ``single``). previous: the run id whose sampler state this run
    continues ("" for the first step and for unchained samplers). seed: 63-bit int. retry: a
    retry (``pipeline.retries``): run only where the transition's earlier runs do not ship
    physics better; not part of any id (a retry is the repeat it would be).
    """

    order: int
    run_id: str
    chain_id: str
    transition: str
    source: str
    target: str
    schedule: str
    vary: str
    step: int
    n_steps: int
    value: float
    sampler: str
    repeat: int
    seed: int
    spec: TransitionSpec
    settings: RunSettings
    previous: str
    sampler_options: tuple[tuple[str, float], ...] = ()
    warm_from: str = ""  # step 0 of a warm re-tuned chain: the run whose last state it starts from
    retry: bool = False


@dataclass(frozen=True)
class Chain:
    """The runs of one (transition, schedule, sampler, repeat), in step order."""

    chain_id: str
    runs: tuple[RunJob, ...]
    chained: bool  # True: step k+1 starts from step k's sampler state

    @property
    def evaluations(self) -> int:
        return sum(r.settings.samples for r in self.runs)

    @property
    def retry(self) -> bool:
        """A retry chain (``pipeline.retries``)."""
        return bool(self.runs) and self.runs[0].retry


def expand(manifest: Manifest, version: str | None = None) -> list[Chain]:
    """All chains of ``manifest`` in a stable order (transition, schedule, sampler, repeat),
    then the unscheduled transitions' retries in the same order (``pipeline.retries``), so
    retries never renumber a first run."""
    from pipeline.retries import retries_for

    version = pipeline.__version__ if version is None else version
    chains: list[Chain] = []
    later: list[tuple] = []
    for tr in manifest.transitions:
        covering = [s for s in manifest.schedules if tr.name in s.transitions]
        plans = [(s, s.samplers, s.repeats) for s in covering] or \
            [(None, manifest.samplers, manifest.repeats)]
        for schedule, samplers, repeats in plans:
            specs = step_specs(manifest, tr, schedule)
            extra = retries_for(manifest.retries, tr.settings.samples,
                                scheduled=schedule is not None)
            for sampler in samplers:
                for repeat in range(repeats):
                    chains.append(_chain(manifest, tr, schedule, specs, sampler, repeat,
                                         version, sum(len(c.runs) for c in chains)))
                later += [(tr, schedule, specs, sampler, r)
                          for r in range(repeats, repeats + extra)]
    for tr, schedule, specs, sampler, repeat in later:
        chains.append(_as_retry(_chain(manifest, tr, schedule, specs, sampler, repeat, version,
                                       sum(len(c.runs) for c in chains))))
    return chains


def _as_retry(chain: Chain) -> Chain:
    return dataclasses.replace(chain, runs=tuple(dataclasses.replace(r, retry=True)
                                                 for r in chain.runs))


def _chain(manifest, tr, schedule: ScheduleDef | None, specs, sampler: str, repeat: int,
           version: str, order0: int) -> Chain:
    chained = sampler in CHAINED_SAMPLERS and len(specs) > 1
    name = schedule.name if schedule else SINGLE
    values = schedule.values if schedule else (math.nan,)
    chain_id = _hash({"version": version, "seed": manifest.seed, "transition": tr.name,
                      "schedule": name, "vary": schedule.vary if schedule else "",
                      "sampler": sampler, "repeat": repeat, "options": manifest.sampler_options,
                      "settings": settings_dict(tr.settings),
                      "specs": [identity(spec_dict(s)) for s in specs]})
    runs, previous = [], ""
    for step, (spec, value) in enumerate(zip(specs, values)):
        run_id = _hash({"chain": chain_id, "step": step, "spec": identity(spec_dict(spec))})
        runs.append(RunJob(
            order=order0 + step, run_id=run_id, chain_id=chain_id, transition=tr.name,
            source=tr.source, target=tr.target, schedule=name,
            vary=schedule.vary if schedule else "", step=step, n_steps=len(specs),
            value=float(value), sampler=sampler, repeat=repeat,
            seed=derive_seed(manifest.seed, run_id), spec=spec, settings=tr.settings,
            previous=previous if chained else "", sampler_options=manifest.sampler_options))
        previous = run_id
    return Chain(chain_id, tuple(runs), chained)


def with_warm_start(chain: Chain, source_run_id: str, manifest_seed: int) -> Chain:
    """``chain`` re-tuned warm: step 0 starts from the sampler state ``source_run_id`` ended
    with (``pipeline.runner.warmstart``). The start is part of the result, so it is part of the
    ids: chain id = hash(the cold chain's id, the source run id); run ids and seeds follow."""
    chain_id = _hash({"chain": chain.chain_id, "warm_from": source_run_id})
    runs, previous = [], ""
    for job in chain.runs:
        run_id = _hash({"chain": chain_id, "step": job.step, "spec": identity(spec_dict(job.spec))})
        runs.append(dataclasses.replace(
            job, run_id=run_id, chain_id=chain_id, seed=derive_seed(manifest_seed, run_id),
            previous=previous if chain.chained else "",
            warm_from=source_run_id if job.step == 0 else ""))
        previous = run_id
    return Chain(chain_id, tuple(runs), chain.chained)


def _hash(value) -> str:
    return hashlib.sha256(canonical_json(value).encode()).hexdigest()[:16]


def derive_seed(manifest_seed: int, run_id: str) -> int:
    """A 63-bit seed from ``SeedSequence([manifest_seed, run id as an integer])``."""
    ss = np.random.SeedSequence([manifest_seed, int(run_id, 16)])
    return int(ss.generate_state(1, np.uint64)[0] >> np.uint64(1))


def all_runs(chains: list[Chain]) -> list[RunJob]:
    return [r for c in chains for r in c.runs]


def spec_dict(spec: TransitionSpec) -> dict:
    """A spec as plain nested data (tuples become lists)."""
    d = json.loads(json.dumps(dataclasses.asdict(spec), default=list, allow_nan=True))
    for name in Sigmas.OPTIONAL:  # an optional goal that is off is not part of the identity
        if d["sigmas"].get(name) == math.inf:
            del d["sigmas"][name]
    for name in ("balance", "guess", "tail"):  # nor is an optional layer that is off
        if d.get(name) is None:
            d.pop(name, None)
    if d.get("strength") == 1.0:  # nor the rig's own strength
        del d["strength"]
    for key, cls in (("balance", BalanceGains), ("tail", TrackedTail)):
        for name in cls.OPTIONAL:  # nor an option of a layer that is off (0)
            if d.get(key) and d[key].get(name) == 0:
                del d[key][name]
    return d


def spec_to_json(spec: TransitionSpec) -> str:
    """A spec as JSON (infinite sigmas written as the string "inf")."""
    return canonical_json(spec_dict(spec))


def spec_from_json(text: str) -> TransitionSpec:
    """The inverse of ``spec_to_json``."""
    d = json.loads(text)
    env = d["environment"]
    return TransitionSpec(
        source=_clip_state(d["source"]), target=_clip_state(d["target"]), rig=d["rig"],
        root_offset=tuple(d["root_offset"]), heading=d["heading"],
        sigmas=Sigmas(**{k: float(v) for k, v in d["sigmas"].items()}),
        control_points=d["control_points"],
        environment=Environment(
            boxes=tuple(Box(tuple(b["pos"]), tuple(b["size"]), b["yaw"]) for b in env["boxes"]),
            meshes=tuple(MeshProp(m["path"], tuple(m["pos"]), m["yaw"], m["scale"])
                         for m in env["meshes"])),
        velocity_window=d["velocity_window"], head_penalty=d["head_penalty"],
        chest_penalty=d["chest_penalty"],
        # a spec recorded before min_duration existed was cut over every frame
        min_duration=d.get("min_duration", 0.0),
        balance=BalanceGains(**d["balance"]) if d.get("balance") else None,
        guess=CrossfadeGuess(**d["guess"]) if d.get("guess") else None,
        tail=TrackedTail(**d["tail"]) if d.get("tail") else None,
        strength=d.get("strength", 1.0))


def _clip_state(d: dict) -> ClipState:
    return ClipState(d["clip"], d["at"], tuple(tuple(p) for p in d["bone_map"]))


@dataclass(frozen=True)
class ExpansionSummary:
    """Counts of what a manifest expands to (``validate`` prints it): the first runs, and
    the retries apart (at most: only those the clips ask for run, ``pipeline.retries``)."""

    transitions: int
    chains: int
    runs: int
    evaluations: int
    by_schedule: tuple[tuple[str, int, int, int], ...]  # (schedule, chains, runs, evaluations)
    retry_runs: int = 0
    retry_evaluations: int = 0


def summarize(chains: list[Chain]) -> ExpansionSummary:
    retries = [c for c in chains if c.retry]
    chains = [c for c in chains if not c.retry]
    groups: dict[str, list[Chain]] = {}
    for c in chains:
        groups.setdefault(c.runs[0].schedule, []).append(c)
    rows = tuple((name, len(cs), sum(len(c.runs) for c in cs), sum(c.evaluations for c in cs))
                 for name, cs in groups.items())
    return ExpansionSummary(
        transitions=len({c.runs[0].transition for c in chains}), chains=len(chains),
        runs=sum(len(c.runs) for c in chains), evaluations=sum(c.evaluations for c in chains),
        by_schedule=rows, retry_runs=sum(len(c.runs) for c in retries),
        retry_evaluations=sum(c.evaluations for c in retries))
