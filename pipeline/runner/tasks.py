"""The Ray task that runs one run on a worker (imports Ray; used only by the driver)."""

from __future__ import annotations

import ray

from pipeline.runner.worker import execute_run

# A dead worker is retried (runs are deterministic, so a retry returns the same rows); a run's
# own exceptions never reach Ray: execute_run records them as a failed outcome.
run_task = ray.remote(num_returns=2, max_retries=3, num_cpus=1)(execute_run)
