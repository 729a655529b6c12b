"""Retries: a transition whose clip does not ship physics better runs again with another seed
(``docs/manifest.md``, "Retries").

One seed per transition decides a lot: on the studio graph, 12 of 56 verdicts differed
between two seeds of the same defaults. So after every transition's first run, those whose
best clip is not *physics better* (``pipeline.quality.verdict``, measured on the exported
clip) run again as the next repeat (its own seed, the same budget), up to ``retries`` times,
and the export ships the best clip of all the transition's runs (by verdict, then fitness).
Measured on the studio graph at the shipped defaults: one retry of the 20 transitions not
physics better turned 7 of them physics better and 2 of the 3 crossfade better ones mixed,
for 20 x 4000 more evaluations (+40 % run time).

``[defaults] retries``: a whole number 0 .. ``MAX_RETRIES``, or ``"auto"`` (the default):
``AUTO_RETRIES`` for an unscheduled transition of at least ``AUTO_MIN_SAMPLES`` samples per
run, none otherwise (a quick look's few hundred samples say little about a seed, and a sweep's
steps are variants, not attempts). A retry is the repeat it would be with ``repeats`` one
higher: the same run id and seed, so a later ``repeats`` keeps it.

The retries run after every first run has finished: which transitions need one is decided
by a *gate* the caller gives ``run_manifest`` (``pipeline.export.choice.retry_gate``: the
verdicts of the runs so far, a clip the export ships through a still state counted as the
export counts it, ``pipeline.export.via``); the decision is a function of the finished runs, so a resume
decides the same.
"""

from __future__ import annotations

AUTO = "auto"
AUTO_RETRIES = 1
AUTO_MIN_SAMPLES = 1000
MAX_RETRIES = 3


def retries_for(retries: int | None, samples: int, *, scheduled: bool) -> int:
    """How many retries a transition may run: ``retries`` (None: ``"auto"``) for a
    transition of ``samples`` samples per run, none for a scheduled (swept) one."""
    if scheduled:
        return 0
    if retries is None:
        return AUTO_RETRIES if samples >= AUTO_MIN_SAMPLES else 0
    return int(retries)


def check_retries(value, error) -> int | None:
    """``[defaults] retries`` checked: None for ``"auto"``, else a whole number in
    0 .. ``MAX_RETRIES``; ``error(message)`` builds the exception raised otherwise."""
    if value == AUTO:
        return None
    if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value <= MAX_RETRIES:
        raise error(f'expected "auto" or a whole number 0 to {MAX_RETRIES}, got {value!r}')
    return value
