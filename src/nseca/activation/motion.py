"""Joint motions that drive Static Optimization: smooth moves of one coordinate.

The paper's §5.4 motion is the elbow going 0° → 90° → 0° in 4 s (isotonic). The shape
of each move is a smooth point-to-point profile with zero velocity at both ends:

- minimum jerk (Flash & Hogan 1985): ``p(s) = 10 s³ − 15 s⁴ + 6 s⁵``, zero velocity and
  acceleration at both ends;
- raised cosine: ``p(s) = (1 − cos(π s)) / 2``, zero velocity at both ends;

with ``s = t / T`` the normalized time of the move of length ``T``. With ``round_trip``
the motion goes to the end angle in the first half of the duration and back in the second.
Angles are in degrees (as in OpenSim motion files); time in s.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

import numpy as np

from nseca.errors import ParameterError

__all__ = ["SHAPES", "JointMotion", "shape_profile"]

#: Names of the supported move shapes.
SHAPES: tuple[str, ...] = ("minimum_jerk", "raised_cosine")


def shape_profile(s: np.ndarray, shape: str = "minimum_jerk") -> tuple[np.ndarray, np.ndarray]:
    """Normalized move ``p(s)`` and its derivative ``dp/ds`` for ``s ∈ [0, 1]``.

    ``p(0) = 0``, ``p(1) = 1``, ``dp/ds = 0`` at both ends. ``s`` outside [0, 1] is clipped
    (the joint rests before and after the move).
    """
    s = np.clip(np.asarray(s, dtype=float), 0.0, 1.0)
    if shape == "minimum_jerk":
        p = s**3 * (10.0 - 15.0 * s + 6.0 * s**2)
        dp = 30.0 * s**2 * (1.0 - s) ** 2
    elif shape == "raised_cosine":
        p = 0.5 * (1.0 - np.cos(math.pi * s))
        dp = 0.5 * math.pi * np.sin(math.pi * s)
    else:
        raise ParameterError("shape", shape, f"one of {SHAPES}", owner="JointMotion")
    return p, dp


@dataclass(frozen=True)
class JointMotion:
    """A smooth move of one coordinate, sampled at a fixed rate.

    Attributes:
        coordinate: the OpenSim coordinate's name (e.g. ``r_elbow_flex``).
        start_deg, end_deg: start and end angle [deg].
        duration_s: total duration [s] (both halves together with ``round_trip``).
        round_trip: go to ``end_deg`` and back to ``start_deg``.
        shape: ``"minimum_jerk"`` or ``"raised_cosine"``.
        rate_hz: sampling rate [Hz]; the samples include both ends.
    """

    coordinate: str
    start_deg: float
    end_deg: float
    duration_s: float
    round_trip: bool = False
    shape: str = "minimum_jerk"
    rate_hz: float = 50.0

    def __post_init__(self) -> None:
        own = "JointMotion"
        if not isinstance(self.coordinate, str) or not self.coordinate.strip():
            raise ParameterError("coordinate", self.coordinate, "a coordinate name", owner=own)
        for name in ("start_deg", "end_deg"):
            v = getattr(self, name)
            if not isinstance(v, numbers.Real) or not math.isfinite(v) or abs(v) > 3600:
                raise ParameterError(name, v, "a finite angle within ±3600 deg", owner=own)
        if self.start_deg == self.end_deg:
            raise ParameterError("end_deg", self.end_deg,
                                 f"different from start_deg = {self.start_deg}", owner=own)
        d = self.duration_s
        if not isinstance(d, numbers.Real) or not math.isfinite(d) or not 0.05 <= d <= 600:
            raise ParameterError("duration_s", d, "in [0.05, 600] s", owner=own)
        if self.shape not in SHAPES:
            raise ParameterError("shape", self.shape, f"one of {SHAPES}", owner=own)
        r = self.rate_hz
        if not isinstance(r, numbers.Real) or not math.isfinite(r) or not 1 <= r <= 10000:
            raise ParameterError("rate_hz", r, "in [1, 10000] Hz", owner=own)
        n = self.n_samples
        if not 11 <= n <= 200_001:
            raise ParameterError("rate_hz", r, f"giving 11 to 200001 samples over "
                                 f"{d} s (gives {n})", owner=own)

    @property
    def n_samples(self) -> int:
        """Number of samples, both ends included."""
        return round(self.duration_s * self.rate_hz) + 1

    def sample(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(time [s], angle [deg], angular velocity [deg/s])`` at the sampling rate."""
        t = np.linspace(0.0, self.duration_s, self.n_samples)
        amp = self.end_deg - self.start_deg
        if self.round_trip:
            half = 0.5 * self.duration_s
            out = t <= half
            s = np.where(out, t / half, (t - half) / half)
            p, dp = shape_profile(s, self.shape)
            q = self.start_deg + amp * np.where(out, p, 1.0 - p)
            qd = amp / half * np.where(out, dp, -dp)
        else:
            p, dp = shape_profile(t / self.duration_s, self.shape)
            q = self.start_deg + amp * p
            qd = amp / self.duration_s * dp
        return t, q, qd

    def to_dict(self) -> dict:
        return {"coordinate": self.coordinate, "start_deg": self.start_deg,
                "end_deg": self.end_deg, "duration_s": self.duration_s,
                "round_trip": self.round_trip, "shape": self.shape, "rate_hz": self.rate_hz}
