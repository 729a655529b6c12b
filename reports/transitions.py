"""Per transition: pick its best run, rebuild the best clip and the crossfade, measure both.

The best run of a transition is the one the export chose when ``clips/<transition>/*.json``
names a ``run_id``; otherwise the ok run with the highest ``best_fitness`` (over every schedule
step and sampler, as the export does). The best clip is rebuilt from ``best/<run_id>.npy`` and
the run's ``spec_json`` exactly as the export builds it (a transition the export shipped
through a still state, ``pipeline.export.via``, as that composite): ``clip_of_rollout`` with the end
treatment of the run's manifest (``[export] end``: "planted" by default, the thesis's linear
blend in the thesis manifests), and measured by the export's own function
(``pipeline.quality.motion``): the clip as exported ("physics"), the crossfade of the same
frame count, and the simulated motion before any end treatment ("unblended").
"""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd

from pipeline.quality.motion import CONTEXT_S, Motion, measure, measure_motion  # noqa: F401

FPS = 30.0


def best_runs(runs: pd.DataFrame, exports: dict[str, list[str]], root: Path
              ) -> dict[str, dict | None]:
    """transition -> its best run's row as a dict (None without an ok run), manifest order."""
    out: dict[str, dict | None] = {}
    ok = runs[(runs["status"] == "ok") & (runs["best_path"] != "")]
    for transition in dict.fromkeys(runs["transition"].astype(str)):
        g = ok[ok["transition"] == transition]
        if g.empty:
            out[transition] = None
            continue
        chosen = _exported_run_id(root / "clips" / transition, exports.get(transition, []))
        pick = g[g["run_id"] == chosen] if chosen else g.iloc[0:0]
        if pick.empty:
            pick = g.sort_values(["best_fitness", "run_order"], ascending=[False, True])
        out[transition] = pick.iloc[0].to_dict()
    return out


def no_transition_reason(runs: pd.DataFrame, transition: str) -> str:
    """Why ``transition`` has no clip when its runs ran but found no transition: the reason of
    its best ``no_transition`` run ("" when it has none; ``pipeline.motion.run_status``)."""
    from pipeline.export.run import best_no_transition

    row = best_no_transition(runs[runs["transition"] == transition])
    return str(row["reason"]) if row else ""


def exported_record(root: Path, transition: str, row: dict | None) -> dict:
    """The export's sidecar of ``transition`` (its quality record: verdict, shipped, metrics,
    checks; ``pipeline.quality.record``) when it was written for ``row``'s run, or for a
    transition without an ok run (``row`` None) one that ships its crossfade; else {}."""
    try:
        meta = json.loads((root / "clips" / transition / "transition.json").read_text())
    except (OSError, ValueError):
        return {}
    if not isinstance(meta, dict) or "shipped" not in meta:
        return {}  # not exported, or by a version that recorded no verdict
    if row is None:
        return meta if meta.get("status") == "no_transition" else {}
    return meta if meta.get("run_id") == row.get("run_id") else {}


def _exported_run_id(folder: Path, files: list[str]) -> str:
    for name in files:
        if name.endswith(".json"):
            try:
                meta = json.loads((folder / name).read_text())
            except (OSError, ValueError):
                continue
            if isinstance(meta, dict) and isinstance(meta.get("run_id"), str):
                return meta["run_id"]
    return ""


def build_motion(root: Path, row: dict, *, fps: float = FPS, context_s: float = CONTEXT_S,
                 end: str | None = None) -> Motion:
    """Rebuild the best clip of ``row`` exactly as the export does and measure it with its
    crossfade (``pipeline.quality.motion.measure_motion``).

    end: the end treatment (None: the run directory's manifest's, as the export uses)."""
    from pipeline.export.choice import rebuild_run
    from pipeline.export.run import export_cut, export_end

    # exactly the exported clip: the same end treatment and cut (the export's own, when it
    # was written for this run with this end), clamped to the joint limits
    again = None
    if end is None or end == export_end(root):
        record = exported_record(root, str(row.get("transition", "")), row)
        if record.get("via") and context_s == CONTEXT_S:  # shipped through a still state
            from pipeline.export.via import rebuild_via

            return rebuild_via(root, row, record["via"], fps=fps, end=export_end(root),
                               cut=export_cut(root))
        chosen_cut = record.get("cut") or {}
        again = chosen_cut if chosen_cut.get("i_max") is not None else None
    end = end or export_end(root)
    problem, rollout, _, chosen = rebuild_run(root, "transition", row, {}, fps=fps, end=end,
                                              cut=export_cut(root), again=again)
    if context_s == CONTEXT_S:
        return chosen.motion
    return measure_motion(problem, rollout, chosen.result, chosen.clip, end=end,
                          context_s=context_s)


def rebuild_task(task: tuple[Path, dict]) -> tuple[Motion | None, str]:
    """``build_motion(root, row)`` in a worker process (``pipeline.parallel.map_ordered``):
    the motion and "", or None and why it could not be rebuilt (a missing clip file, an old
    run directory ...: the card says so, the page goes on)."""
    try:
        return build_motion(*task), ""
    except Exception as exc:  # noqa: BLE001 - any failure is one card's, shown on it
        return None, describe_failure(exc)


def describe_failure(exc: BaseException) -> str:
    """One line for the page when a motion cannot be rebuilt."""
    text = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
    return f"{type(exc).__name__}: {text}"[:300]
