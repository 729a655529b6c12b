"""The verdict tally of an exported graph: how many transitions ship physics, and what missed.

Read from ``clips/graph.json`` (``docs/export.md``), which the export writes with each
transition's verdict and checks, so this needs no report. ``misses`` counts, per check, the
transitions whose exported physics clip misses it (transitions without a physics clip have no
checks); ``failed`` counts the transitions of the manifest without an exported clip at all (no
run finished, or the export failed: ``graph.json``'s ``missing``), so the five counts add up to
``transitions``.
"""

from __future__ import annotations

from pathlib import Path

from pipeline.quality.record import NO_TRANSITION
from pipeline.quality.verdict import CROSSFADE_BETTER, MIXED, PHYSICS_BETTER

COUNTS = {"physics_better": PHYSICS_BETTER, "mixed": MIXED,
          "crossfade_better": CROSSFADE_BETTER, "no_transition": NO_TRANSITION}


def tally(graph: dict) -> dict:
    """{transitions, physics_better, mixed, crossfade_better, no_transition, failed, misses}
    of a ``graph.json`` dict."""
    shipped = graph.get("transitions", [])
    out: dict = {"transitions": len(shipped) + len(graph.get("missing", []))}
    for key, verdict in COUNTS.items():
        out[key] = sum(t.get("verdict") == verdict for t in shipped)
    out["failed"] = len(graph.get("missing", []))
    misses: dict[str, int] = {}
    for t in shipped:
        for c in t.get("checks") or []:
            if not c["ok"]:
                misses[c["name"]] = misses.get(c["name"], 0) + 1
    out["misses"] = dict(sorted(misses.items(), key=lambda kv: (-kv[1], kv[0])))
    return out


def graph_tally(run_dir: str | Path) -> dict:
    """``tally`` of a run directory's ``clips/graph.json`` (ValueError when not exported)."""
    from pipeline.export.graphfile import read_graph

    graph = read_graph(run_dir)
    if graph is None:
        raise ValueError(f"{run_dir}: no clips/graph.json (export the run directory first)")
    return tally(graph)


def describe(t: dict) -> list[str]:
    """The tally as lines for the terminal."""
    n = t["transitions"]
    lines = [f"verdicts of {n} transitions: physics better {t['physics_better']}, mixed "
             f"{t['mixed']}, crossfade better {t['crossfade_better']}, no transition "
             f"{t['no_transition']}" + (f", failed {t['failed']}" if t["failed"] else "")]
    if t["misses"]:
        lines.append("missed (clips per check): " + ", ".join(
            f"{name} {count}" for name, count in t["misses"].items()))
    return lines
