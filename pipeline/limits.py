"""Upper bounds the front door enforces (manifests, clip files, meshes): what can really run.

Every bound is far above what the thesis's experiments use (K = 5, 4,000 samples, 15 repeats,
5 schedule values) and low enough that whatever passes them validates in seconds and runs in a
time a progress bar can show. Why each one is where it is:

- ``MAX_CONTROL_POINTS``: each control point adds up to 0.5 s of simulated time (the initial
  guess 0.25 s), so K bounds every evaluation's cost: at K = 100,000 one evaluation would
  simulate 25,000 s (6 million physics steps), which is why such a run showed 0 evaluations
  after a minute. K = 20 is up to 10 s (2,400 steps): still a fraction of a second.
- ``MAX_SAMPLES``: a chained sampler carries every sample of its run to the next step
  (samples x D float64), and a run's curve is one Parquet file: 100,000 samples at K = 20 is
  a 544 MB sampler state, the most a worker should hold.
- ``MAX_RUNS`` / ``MAX_EVALUATIONS``: the whole manifest's expansion (``validate`` and ``run``
  hash every run's id: 20,000 runs take about 4 s of CPU, 100,000 took 18 s) and its total work
  (10^9 evaluations is years on one core).
- ``MAX_CLIP_*``: a clip is read whole and resampled per node and frame in memory.
- ``MAX_MESH_*``: a mesh is split into parts and each part's convex hull is computed when
  the scene is built (at validation and in every worker).

The limits are listed in ``docs/manifest.md`` (Limits); an error always names the limit.
"""

from __future__ import annotations

MAX_SAMPLES = 100_000            # evaluations per run
MAX_BATCH_SIZE = 1_024           # samples asked from one frozen sampler tree
MAX_CONTROL_POINTS = 20          # K (D = 34 K = 680; simulated window <= 10 s)
MAX_REPEATS = 1_000              # repeats of a schedule (or of the unscheduled transitions)
MAX_SCHEDULE_VALUES = 100        # steps of one schedule (values = [...])
MAX_STATES = 1_000               # named states (each clip is loaded at validation)
MAX_TRANSITIONS = 1_000          # transitions after pairs = "all" is expanded
MAX_RUNS = 20_000                # runs of the whole manifest (after --scale)
MAX_EVALUATIONS = 1_000_000_000  # evaluations of the whole manifest (after --scale)
MAX_SEED = 2**63 - 1             # the manifest seed (stored as int64)
MAX_MANIFEST_BYTES = 10 * 2**20  # a manifest file

MAX_CLIP_BYTES = 100 * 2**20     # a clip file (BVH, glTF/GLB with its buffers, TOML)
MAX_CLIP_SECONDS = 600.0         # a clip's length
MAX_CLIP_FRAMES = 36_000         # a clip's frames (600 s at 60 Hz)
MAX_CLIP_NODE_FRAMES = 4_000_000  # glTF: frames x nodes sampled in memory

MAX_MESH_BYTES = 64 * 2**20      # a mesh file
MAX_MESH_FACES = 200_000         # triangles of one mesh


def over(value: float, limit: float, what: str) -> str:
    """The message for ``value`` above ``limit``: '123 is above the limit of 100 (what)'."""
    text = f"{value:,}" if isinstance(value, int) else f"{value:g}"
    if len(text) > 40:
        text = text[:37] + "..."
    lim = f"{limit:,}" if isinstance(limit, int) else f"{limit:g}"
    return f"{text} is above the limit of {lim} {what}"
