"""``clips/graph.json``: read it, write it.

Kept apart from ``library.py`` (which builds the file with the GLB writer) so that the report
can read it without importing the exporter. Written atomically, as JSON with no NaN.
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
