"""Re-measure saved best vectors of ``opt_moving.py`` with the report's metrics (issue 13).

    python benchmarks/requality.py DIR [the opt_moving.py options that describe the spec]

Prints, per ``DIR/best-*.npy``: fitness, cut time, fall, end-pose error before the end
treatment, foot sliding and penetration of the exported clip against the crossfade's.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from opt_moving import build_spec, make_parser, quality  # noqa: E402


def main() -> None:
    from pipeline.motion import build_problem
    from pipeline.motion.falls import rollout_fall

    folder = Path(sys.argv[1])
    spec = build_spec(make_parser().parse_args(sys.argv[2:]))
    p = build_problem(spec)
    for path in sorted(folder.glob("best-*.npy")):
        x = np.load(path)
        ro = p.simulate(x[None])[0]
        r = p.score(ro)
        out = {"file": path.name, "f": round(r.fitness, 5), "t_cut": round(r.t_max, 3),
               "fell": rollout_fall(p, ro, r.i_max).fell}
        out.update({k: (round(v, 5) if isinstance(v, float) else v)
                    for k, v in quality(spec, x).items()})
        print(json.dumps(out))


if __name__ == "__main__":
    main()
