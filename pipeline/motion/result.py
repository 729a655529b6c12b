"""The outcome of evaluating one trajectory parameter vector (docs/design.md#goals)."""

from __future__ import annotations

from dataclasses import asdict, dataclass

# Status values: "ok", or why the sample was discarded with fitness 0.
STATUS_OK = "ok"
STATUS_DIVERGED = "diverged"  # NaN/inf state, or MuJoCo's bad-qacc warning
STATUS_INVALID = "invalid"  # an x outside the unit box or of the wrong shape
STATUS_SHORT = "too_short"  # the simulation ends before the spec's min_duration


@dataclass(frozen=True)
class EvalResult:
    """Total fitness f (eq. 8.14) in [0, 1] and the parts it was made of.

    mu_P: mean weighted squared joint position error at i_max (m^2), eq. 8.4
    mu_R: squared root position error at i_max (m^2), eq. 8.5
    mu_V: mean weighted squared body velocity error at i_max ((m/s)^2)
    mu_J: mean squared jerk over the cut trajectory (units: see ``goals.py``), eq. 8.10
    mu_D: vital collision error (head + chest multipliers), eq. 8.11
    mu_S: foot slip of the optional foot-slip goal ((m/s)^2; NaN when that goal is off)
    f_E: pose fitness at the cut, eq. 8.8
    i_max: index of the cut frame (0 = first simulated goal frame)
    t_max: time of the cut frame since the leave time (s)
    status / reason: "ok" and "", or why the sample was discarded with fitness 0
    """

    fitness: float
    f_E: float = 0.0
    mu_P: float = float("nan")
    mu_R: float = float("nan")
    mu_V: float = float("nan")
    mu_J: float = float("nan")
    mu_D: float = float("nan")
    i_max: int = -1
    t_max: float = float("nan")
    status: str = STATUS_OK
    reason: str = ""
    mu_S: float = float("nan")

    @property
    def ok(self) -> bool:
        return self.status == STATUS_OK

    def parts(self) -> dict[str, float | int | str]:
        """All fields as a flat dict (for Parquet rows and reports)."""
        return asdict(self)

    @classmethod
    def failed(cls, status: str, reason: str) -> "EvalResult":
        return cls(fitness=0.0, status=status, reason=reason)
