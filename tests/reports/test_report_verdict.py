"""Which clip to ship: the shipping targets (docs/design.md#shipping-verdict) on hand-made metrics
(pipeline.quality.verdict)."""

import math

import pytest

from pipeline.quality.metrics import ClipMetrics
from pipeline.quality.verdict import (CROSSFADE_BETTER, MIXED, PHYSICS_BETTER, checks, ratio,
                                      verdict)


def metrics(slide=0.1, pen=0.001, end=0.0, seam_in=0.1, seam_out=0.1, jerk=1000.0):
    return ClipMetrics(slide, pen, end, seam_in, seam_out, jerk)


CROSS = metrics(slide=0.38, pen=0.064, seam_out=0.56, jerk=1.25)
UNBLENDED = metrics(slide=0.12, pen=0.002, end=0.17, seam_out=math.nan, jerk=8000.0)


def test_every_target_met_ships_physics():
    phys = metrics(slide=0.10, pen=0.002, seam_out=0.3, jerk=9000.0)
    assert all(c.ok for c in checks(phys, CROSS, UNBLENDED))
    assert verdict(phys, CROSS, UNBLENDED) == PHYSICS_BETTER


@pytest.mark.parametrize("change, missed", [
    ({"slide": 0.13}, "foot sliding"),  # > 0.38 / 3
    ({"pen": 0.006}, "ground penetration"),
    ({"seam_out": 0.6}, "jump into target"),
    ({"end": 0.01}, "end-pose error"),
    ({"jerk": 9700.0}, "jerk added by the end"),  # > 1.2 x 8000
])
def test_one_missed_target_is_mixed(change, missed):
    phys = metrics(**{"slide": 0.10, "pen": 0.002, "seam_out": 0.3, "jerk": 9000.0, **change})
    failed = [c.name for c in checks(phys, CROSS, UNBLENDED) if not c.ok]
    assert failed == [missed]
    assert verdict(phys, CROSS, UNBLENDED) == MIXED


def test_floors_where_the_crossfade_hardly_slides_or_jumps():
    cross = metrics(slide=0.006, seam_out=0.05)
    phys = metrics(slide=0.019, seam_out=0.19, pen=0.0)
    assert all(c.ok for c in checks(phys, cross))  # <= 0.02 m/s and <= 0.2 m/s are enough


def test_crossfade_better_when_physics_wins_nothing():
    phys = metrics(slide=0.5, pen=0.07, seam_out=0.9)
    assert verdict(phys, CROSS, UNBLENDED) == CROSSFADE_BETTER


def test_a_hard_cut_never_ships():
    phys = metrics(slide=math.nan, pen=0.0, seam_out=0.1, jerk=math.nan)
    assert verdict(phys, CROSS, n_frames=1) == CROSSFADE_BETTER
    assert any(c.name.startswith("hard cut") and not c.ok
               for c in checks(phys, CROSS, n_frames=1))


def test_ratio():
    assert ratio(1.0, 4.0) == 0.25
    assert math.isnan(ratio(1.0, 0.0)) and math.isnan(ratio(math.nan, 1.0))


def test_the_overview_table_sorts_worst_first():
    from reports.sections import TransitionView, overview_table

    row = {"best_fitness": 0.1, "source": "a", "target": "b"}
    good = metrics(slide=0.10, pen=0.002, seam_out=0.3, jerk=9000.0)
    views = [TransitionView("good", row, metrics={"physics": good, "crossfade": CROSS,
                                                  "unblended": UNBLENDED}, n_frames=20),
             TransitionView("cut", row, metrics={"physics": good, "crossfade": CROSS},
                            n_frames=1),
             TransitionView("mixed", row, metrics={"physics": metrics(slide=0.2), "crossfade":
                                                   CROSS}, n_frames=20)]
    html = overview_table(views)
    order = [html.index(f'data-transition="{n}"') for n in ("cut", "mixed", "good")]
    assert order == sorted(order)
    assert 'data-verdict="crossfade better"' in html and 'data-verdict="physics better"' in html
