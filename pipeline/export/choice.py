"""Which of a transition's runs ships, and which transitions need a retry (``pipeline.retries``).

A transition with one ok run ships that run's clip. With several (repeats, retries) each
run's best trajectory is simulated again and cut as the export cuts it (``cut.choose_cut``),
in the order of their fitness (best first, then run order), and the first whose clip is
*physics better* ships; when none is, the best by verdict (mixed before crossfade better),
then by fitness. So a retry that finds a better clip ships it, and a run of higher fitness
whose clip loses does not hide one that wins.

``retry_gate(run_dir)`` is the gate ``run_manifest`` asks between its phases: the
transitions whose runs so far ship nothing physics better (no ok run counts as none), where
a transition out of or into a seat the export will ship physics better through a still state
(``via.choose_via``, on what the others ship so far) ships physics better.

Judging a run means searching its cut (tens of clips built and measured), so each judgement
is kept in the run directory's ``judged.json`` (run id -> verdict and the cut chosen, valid
for one package version, end treatment, cut mode and frame rate): the export after a run, a
resume's gate and a second export rebuild only the clip that ships, exactly as the search
built it (the same cut, arrival and bound: ``choose_cut(at=...)``).
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

JUDGED = "judged.json"


@dataclass(frozen=True)
class Chosen:
    """The run that ships: its row, problem, rollout, replayed result and ``CutChoice``;
    ``judged``: run id -> judgement of every run judged afresh on the way."""

    row: dict
    problem: object
    rollout: object
    result: object
    cut: object
    judged: dict


def ranked_rows(group) -> list[dict]:
    """A transition's ok runs (rows with a best vector and a fitness), best fitness first,
    then run order."""
    ok = group[(group.status == "ok") & (group.best_path != "") & group.best_fitness.notna()]
    return [r.to_dict() for _, r in ok.sort_values(["best_fitness", "run_order"],
                                                   ascending=[False, True]).iterrows()]


def judged_key(*, end: str, cut: str, fps: float) -> dict:
    """What a kept judgement is valid for."""
    import pipeline

    return {"version": pipeline.__version__, "end": end, "cut": cut, "fps": float(fps)}


def read_judged(run_dir: Path, key: dict) -> dict[str, dict]:
    """The run directory's kept judgements for ``key`` ({} if none, another key, unreadable)."""
    try:
        data = json.loads((Path(run_dir) / JUDGED).read_text())
    except (OSError, ValueError):
        return {}
    if not isinstance(data, dict) or data.get("key") != key or \
            not isinstance(data.get("runs"), dict):
        return {}
    return data["runs"]


def write_judged(run_dir: Path, key: dict, runs: dict[str, dict]) -> None:
    """Keep ``runs`` (run id -> judgement) for ``key``, with those already kept."""
    from pipeline.atomic import atomic_write_bytes

    merged = {**read_judged(run_dir, key), **runs}
    text = json.dumps({"key": key, "runs": merged}, indent=1, sort_keys=True)
    atomic_write_bytes(Path(run_dir) / JUDGED, text.encode())


def choose_run(run_dir: Path, name: str, rows: list[dict], specs: dict, *, fps: float,
               end: str, cut: str, judged: dict[str, dict] | None = None) -> Chosen:
    """The run of ``rows`` (``ranked_rows``, at least one) whose clip ships (module
    docstring); ``specs``: run id -> spec from the resolved manifest (the row's
    ``spec_json`` otherwise); ``judged``: kept judgements (``read_judged``) to reuse."""
    from pipeline.quality.verdict import PHYSICS_BETTER, SEVERITY

    judged = judged or {}
    fresh: dict[str, dict] = {}
    built: dict[str, tuple] = {}
    best, best_rank = None, None
    for order, row in enumerate(rows):
        rid = row["run_id"]
        if rid in judged:
            verdict = judged[rid]["verdict"]
        else:
            built[rid] = rebuild_run(run_dir, name, row, specs, fps=fps, end=end, cut=cut)
            chosen = built[rid][-1]
            verdict = chosen.motion.verdict
            fresh[rid] = {"verdict": verdict, "cut": chosen.describe()}
        rank = (-SEVERITY[verdict], order)
        if best_rank is None or rank < best_rank:
            best, best_rank = row, rank
        if verdict == PHYSICS_BETTER:
            break
    rid = best["run_id"]
    if rid not in built:  # judged before: rebuild the clip it chose, as it chose it
        built[rid] = rebuild_run(run_dir, name, best, specs, fps=fps, end=end, cut=cut,
                            again=judged[rid]["cut"])
    return Chosen(best, *built[rid], judged=fresh)


def rebuild_run(run_dir: Path, name: str, row: dict, specs: dict, *, fps: float, end: str,
                cut: str, again: dict | None = None) -> tuple:
    """(problem, rollout, result, CutChoice) of one run: its cut searched, or (``again``: a
    cut as ``CutChoice.describe`` records it, a kept judgement's or an exported sidecar's)
    that cut rebuilt. The report rebuilds the exported clips with it too."""
    from pipeline.export.cut import choose_cut
    from pipeline.jobs import spec_from_json
    from pipeline.motion import build_problem

    problem = build_problem(specs.get(row.get("run_id")) or spec_from_json(row["spec_json"]))
    x = np.load(Path(run_dir) / row["best_path"], allow_pickle=False)
    rollout = problem.simulate(np.asarray(x, dtype=float)[None])[0]
    result = problem.score(rollout)
    if again is None:
        return problem, rollout, result, choose_cut(problem, rollout, result, fps=fps,
                                                    name=name, end=end, cut=cut)
    chosen = choose_cut(problem, rollout, result, fps=fps, name=name, end=end, cut=cut,
                        at=int(again["i_max"]), arrival=float(again.get("arrival_s") or 0.0),
                        windup=again.get("windup_rad"))
    return problem, rollout, result, dataclasses.replace(chosen, tried=int(again.get("tried", 1)))


def _needs_retry(task: tuple) -> tuple[bool, dict, dict | None]:
    """One transition's gate in a worker process: (no ok run or none physics better, the
    judgements made, what ships as ``via.choose_via`` reads an export's sidecar: its states,
    verdict, run id and cut; None without an ok run)."""
    from pipeline.quality.record import shipped_for
    from pipeline.quality.verdict import PHYSICS_BETTER

    run_dir, name, rows, end, cut, judged = task
    if not rows:
        return True, {}, None
    chosen = choose_run(run_dir, name, rows, {}, fps=GATE_FPS, end=end, cut=cut,
                        judged=judged)
    verdict = chosen.cut.motion.verdict
    ships = {"source": {"state": str(chosen.row["source"])},
             "target": {"state": str(chosen.row["target"])}, "verdict": verdict,
             "shipped": shipped_for(verdict), "run_id": chosen.row["run_id"],
             "cut": chosen.cut.describe()}
    return verdict != PHYSICS_BETTER, chosen.judged, ships


GATE_FPS = 30.0  # Hz: the export's default frame rate, so its judgements serve the export


def _rescued(run_dir: Path, tasks: list[tuple], done: list, key: dict) -> set[str]:
    """The gated transitions the export will ship physics better through a still state
    (``via.choose_via`` on what each ships so far), unless the manifest turned that off."""
    from pipeline.export.via import choose_via, via_enabled

    if not via_enabled(run_dir):
        return set()
    metas = {t[1]: out[2] for t, (out, error) in zip(tasks, done)
             if error is None and out[2] is not None}
    rows = {t[1]: t[2] for t in tasks}
    return set(choose_via(run_dir, metas, rows, {}, fps=GATE_FPS, end=key["end"],
                          cut=key["cut"]))


def retry_gate(run_dir: str | Path, *, workers: int | None = None):
    """The gate for ``run_manifest(retry_gate=...)`` on ``run_dir``: called with transition
    names, it returns those that need a retry (their runs' best clip, as the export would
    cut it at 30 fps, is not physics better), judged side by side in ``workers`` processes
    (``pipeline.parallel``; None: one per core) and kept in ``judged.json``."""
    run_dir = Path(run_dir)

    def gate(transitions: list[str]) -> list[str]:
        from pipeline.export.run import export_cut, export_end
        from pipeline.parallel import map_ordered
        from pipeline.store import load_runs

        runs = load_runs(run_dir)
        key = judged_key(end=export_end(run_dir), cut=export_cut(run_dir), fps=GATE_FPS)
        judged = read_judged(run_dir, key)
        tasks = []
        for name in transitions:
            rows = ranked_rows(runs[runs.transition == name])
            tasks.append((run_dir, name, rows, key["end"], key["cut"],
                          {r["run_id"]: judged[r["run_id"]] for r in rows
                           if r["run_id"] in judged}))
        done = map_ordered(_needs_retry, tasks, workers=workers)
        write_judged(run_dir, key, {rid: j for out, error in done if error is None
                                    for rid, j in out[1].items()})
        # a transition that cannot be judged (a clip file gone ...) is not retried, nor one
        # the export will ship physics better through a still state (via.py)
        failing = [t[1] for t, (out, error) in zip(tasks, done) if error is None and out[0]]
        rescued = _rescued(run_dir, tasks, done, key) if failing else set()
        return [n for n in failing if n not in rescued]

    return gate
