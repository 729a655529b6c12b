"""``clips/graph.json``: read it, write it, record the report's verdicts in it.

Kept apart from ``library.py`` (which builds the file with the GLB writer) so that the report
can record its verdicts without importing the exporter. Written atomically, as JSON with no NaN.
"""

from __future__ import annotations

import json
from pathlib import Path

GRAPH = "graph.json"


def read_graph(run_dir: str | Path) -> dict | None:
    """``clips/graph.json`` of a run directory, or None when there is none."""
    path = Path(run_dir) / "clips" / GRAPH
    return json.loads(path.read_text()) if path.is_file() else None


def write_graph(run_dir: Path, graph: dict) -> None:
    from pipeline.store import atomic_write_bytes

    text = json.dumps(graph, indent=2, allow_nan=False) + "\n"
    atomic_write_bytes(run_dir / "clips" / GRAPH, text.encode())


def set_verdicts(run_dir: str | Path, verdicts: dict[str, str | None]) -> bool:
    """Record the report's verdicts (transition name -> verdict) in ``graph.json``; False when
    the run has no graph.json yet (not exported)."""
    graph = read_graph(run_dir)
    if graph is None:
        return False
    for t in graph["transitions"]:
        if t["name"] in verdicts:
            t["verdict"] = verdicts[t["name"]] or None
    write_graph(Path(run_dir), graph)
    return True
