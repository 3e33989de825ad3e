"""The bounds a designer sets on a mechanism (k, a, b, c) and its use.

:class:`DesignBounds` holds, in SI:

- box bounds ``k_min ≤ k ≤ k_max`` [N/m], ``a_min ≤ a ≤ a_max``, ``b_min ≤ b ≤ b_max``,
  ``c_min ≤ c ≤ c_max`` [m] (``c`` is fixed when ``c_min == c_max``, the paper's choice:
  c = 0.01 m). ``a_min`` is the **minimum pulley spacing** (the paper's a ≥ 0.01 m);
- the **size envelope**: the mechanism's rest-state bounding box, ``a ≤ a_max`` (width: the
  horizontal offset of the spring pulley B_c from A_c and C_c) and ``b + c ≤ height_max``
  (height: the vertical span from C_c to the unloaded B_c). Pulley radii (3 mm) and the
  spring's solid length are not included; ``height_max = inf`` means no height limit
  beyond ``b_max + c_max``;
- ``max_deflection`` [m]: the spring's allowed compression; the deflection needed over the
  fit range, ``b − ξ(hi)``, must not exceed it (inf: only the geometric limit b);
- ``capacity`` [N]: the actuator's tension capacity; the peak tension over the fit range,
  ``F_c(hi)``, must not exceed it. Default 196.1 N = 20 kgf, the measuring range of the
  BSLS-1 tension sensor the paper validates with (the motor's rated 27.28 mN·m × 100 through
  the 3 mm winding wheel would allow ≈ 900 N before losses, so the sensor binds first).

Plausibility (:data:`RANGES`, reasons in ``docs/plausibility.md``): k in [10, 1e6] N/m,
every length (a, b, c, height_max, max_deflection) in [1 mm, 0.5 m], capacity in
(0, 1e5] N; height_max, max_deflection and capacity may be inf (no constraint). A value
outside raises :class:`~nseca.errors.ParameterError` stating the range.

- the **hardware** the design must run on (:meth:`DesignBounds.for_hardware` sets them from
  a hardware profile): ``sensor_travel`` [m], the spring travel the spring-displacement
  sensor reads (its stroke minus its mounting offset): b ≤ sensor_travel, since the
  controller reads the spring through it; ``min_peak_tension`` [N], the tension at full
  spring compression F_c(0) = k·b·√(a²+c²)/c must reach it so the actuator renders its
  rated output force (50 N) within the safety limit (one third of F_c(0),
  :meth:`nseca.control.safety.SafetyLimits.for_profile`) with a 20 % margin: 180 N; and
  the capacity lowered to the
  tension the motor holds at the driver's current limit when that is smaller.

Also required of every design, not a bound: its stroke Δl(0) covers the fit range.

Presets: :meth:`DesignBounds.realistic` (the default: k ≤ 20 000 N/m, a, b ≤ 0.05 m,
c = 0.01 m) and :meth:`DesignBounds.table1` (the box spanned by Table 1's levels).
:func:`parse_envelope` reads the CLI's ``--envelope`` text.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from nseca.errors import ParameterError
from nseca.mechanism import TriangularSpringMechanism
from nseca.muscle._checks import PlausibleRange

#: 20 kgf [N]: the BSLS-1 tension sensor's range, the default tension capacity.
DEFAULT_CAPACITY = 20.0 * 9.80665

_OWNER = "DesignBounds"
_UNITS = {"k": "N/m", "a": "m", "b": "m", "c": "m"}
_R = PlausibleRange

#: Plausible spring rates [N/m] of a mechanism (bounds k_min, k_max; design files).
SPRING_RATE_RANGE = _R(
    10.0, 1e6, "N/m",
    "from soft extension springs (10 N/m: 1 N over 10 cm) to stiff die springs (1e6 N/m = "
    "1 kN/mm); the paper's Table 1 uses 3750–4250 N/m, the realistic box 100–20 000 N/m")
#: Plausible lengths [m] of a mechanism and of its envelope (a, b, c, height_max, sizes).
LENGTH_RANGE = _R(
    1e-3, 0.5, "m",
    "a bench-top mechanism: the paper's is a few cm (a, b ≤ 0.03 m, c = 0.01 m, pulleys "
    "3 mm in radius); below 1 mm no pulley fits, above 0.5 m it is no longer a muscle-sized "
    "actuator (and a 1 km envelope is a unit mistake)")
#: Plausible spring deflection limit [m] (inf: only the geometric limit b).
DEFLECTION_RANGE = _R(
    1e-3, 0.5, "m", "the spring compresses at most b ≤ 0.5 m; inf: no limit beyond b")
#: Plausible tension capacity [N] (inf: no capacity constraint).
CAPACITY_RANGE = _R(
    0.0, 1e5, "N",
    "no larger than the largest muscle force accepted (F0 ≤ 1e5 N); the default is the "
    "BSLS-1 sensor's 196.1 N; inf: no capacity constraint", lo_open=True)

#: Plausible minimum peak tension [N] (0: no constraint).
PEAK_TENSION_RANGE = _R(
    0.0, 1e5, "N", "0 (no constraint) up to the largest muscle force accepted; the default "
    "hardware asks 180 N: 1.2 × 3 × the actuator's rated 50 N")

#: The plausibility range of every :class:`DesignBounds` field.
RANGES: dict[str, PlausibleRange] = {
    "k_min": SPRING_RATE_RANGE, "k_max": SPRING_RATE_RANGE,
    "a_min": LENGTH_RANGE, "a_max": LENGTH_RANGE, "b_min": LENGTH_RANGE,
    "b_max": LENGTH_RANGE, "c_min": LENGTH_RANGE, "c_max": LENGTH_RANGE,
    "height_max": LENGTH_RANGE, "max_deflection": DEFLECTION_RANGE,
    "capacity": CAPACITY_RANGE, "sensor_travel": LENGTH_RANGE,
    "min_peak_tension": PEAK_TENSION_RANGE,
}
#: Fields whose value may be inf ("no constraint").
INF_ALLOWED = ("height_max", "max_deflection", "capacity", "sensor_travel")


@dataclass(frozen=True)
class DesignBounds:
    """Bounds and constraints of a mechanism design (see the module docstring); SI.

    Every field has a plausibility range (:data:`RANGES`): k in [10, 1e6] N/m; a, b, c and
    height_max in [0.001, 0.5] m; max_deflection in [0.001, 0.5] m; capacity in (0, 1e5] N;
    height_max, max_deflection and capacity may also be inf (no constraint).
    """

    k_min: float = 100.0
    k_max: float = 20000.0
    a_min: float = 0.01
    a_max: float = 0.05
    b_min: float = 0.005
    b_max: float = 0.05
    c_min: float = 0.01
    c_max: float = 0.01
    height_max: float = math.inf
    max_deflection: float = math.inf
    capacity: float = DEFAULT_CAPACITY
    sensor_travel: float = math.inf
    min_peak_tension: float = 0.0

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            rng = RANGES[f.name]
            inf_ok = f.name in INF_ALLOWED
            allowed = rng.allowed() + (" or inf (no constraint)" if inf_ok else "")
            if isinstance(value, bool) or not isinstance(value, (int, float, np.number)):
                raise ParameterError(f.name, value, f"a number {allowed}", _OWNER)
            value = float(value)
            object.__setattr__(self, f.name, value)
            if not (value in rng or (inf_ok and value == math.inf)):
                raise ParameterError(f.name, value, allowed, _OWNER)
        for p in "kabc":
            lo, hi = getattr(self, f"{p}_min"), getattr(self, f"{p}_max")
            if hi < lo:
                raise ParameterError(f"{p}_max", hi, f">= {p}_min = {lo!r} {_UNITS[p]}", _OWNER)
        if self.b_min > self.sensor_travel:
            raise ParameterError("sensor_travel", self.sensor_travel,
                                 f">= b_min = {self.b_min!r} m (the spring sensor must read "
                                 "the spring's travel b)", _OWNER)
        if self.b_min + self.c_min > self.height_max:
            raise ParameterError("height_max", self.height_max,
                                 f">= b_min + c_min = {self.b_min + self.c_min!r} m "
                                 "(no mechanism fits the envelope)", _OWNER)

    # -- presets ----------------------------------------------------------------------

    @classmethod
    def realistic(cls, **changes: float) -> DesignBounds:
        """The default: k ∈ [100, 20 000] N/m, a ∈ [0.01, 0.05] m, b ∈ [0.005, 0.05] m,
        c = 0.01 m, capacity 196.1 N."""
        return dataclasses.replace(cls(), **changes)

    @classmethod
    def table1(cls, **changes: float) -> DesignBounds:
        """Table 1's box: k ∈ [3750, 4250] N/m, a ∈ [0.01, 0.02] m, b ∈ [0.02, 0.03] m,
        c = 0.01 m."""
        base = cls(k_min=3750.0, k_max=4250.0, a_min=0.01, a_max=0.02, b_min=0.02,
                   b_max=0.03, c_min=0.01, c_max=0.01)
        return dataclasses.replace(base, **changes)

    def for_hardware(self, profile: Any, rated_force: float | None = None) -> DesignBounds:
        """These bounds with a hardware profile's limits (module docstring): b ≤ the spring
        sensor's stroke − offset, F_c(0) ≥ 1.2·3·``rated_force`` (default
        :data:`nseca.hardware.limits.RATED_FORCE`, 50 N) and the capacity at most the
        tension the motor holds (:func:`nseca.hardware.limits.max_motor_tension`)."""
        from nseca.hardware.limits import (
            RATED_FORCE,
            SAFETY_FRACTION,
            SAFETY_MARGIN,
            max_motor_tension,
        )

        f = RATED_FORCE if rated_force is None else float(rated_force)
        return self.replace(
            sensor_travel=min(self.sensor_travel, profile.spring_sensor.travel),
            min_peak_tension=max(self.min_peak_tension, SAFETY_MARGIN * f / SAFETY_FRACTION),
            capacity=min(self.capacity, max_motor_tension(profile)))

    def replace(self, **changes: float) -> DesignBounds:
        """A copy with ``changes`` applied (validated)."""
        return dataclasses.replace(self, **changes)

    # -- use --------------------------------------------------------------------------

    @property
    def c_fixed(self) -> bool:
        return self.c_min == self.c_max

    @property
    def variables(self) -> tuple[str, ...]:
        """The parameters the optimizer varies: k, a, b and, if not fixed, c."""
        return ("k", "a", "b") if self.c_fixed else ("k", "a", "b", "c")

    def box(self, name: str) -> tuple[float, float]:
        """The interval the optimizer searches for ``name`` (b: also ≤ sensor_travel)."""
        lo, hi = getattr(self, f"{name}_min"), getattr(self, f"{name}_max")
        if name == "b":
            hi = min(hi, self.sensor_travel)
        return lo, hi

    def max_stroke(self) -> tuple[float, TriangularSpringMechanism]:
        """The largest stroke any mechanism within the bounds reaches, and that mechanism.

        The stroke Δl(0) = √(a²+b²) + √(a²+(b+c)²) − a − √(a²+c²) does not depend on k,
        decreases with a (∂/∂a = a/R₁(b) + a/R₂(b) − 1 − a/√(a²+c²) < 0) and increases with
        b and with c, and at a fixed height b + c a larger b wins. So it is at a = a_min,
        b = min(b_max, height_max − c); c is scanned over its interval (all of it when c
        is fixed) to cover the height trade-off exactly at its ends.
        """
        b_max = self.box("b")[1]
        cs = np.unique(np.concatenate([np.linspace(self.c_min, self.c_max, 65),
                                       [min(self.c_max, max(self.c_min,
                                                            self.height_max - b_max))]]))
        best: tuple[float, TriangularSpringMechanism] | None = None
        for c in cs:
            b = min(b_max, self.height_max - c)
            if b < self.b_min * (1.0 - 1e-12):  # (tolerance: height_max − c rounds)
                continue
            b = max(b, self.b_min)
            mech = TriangularSpringMechanism(self.k_min, self.a_min, b, float(c))
            if best is None or mech.stroke > best[0]:
                best = (mech.stroke, mech)
        assert best is not None  # guaranteed by b_min + c_min <= height_max
        return best

    def to_dict(self) -> dict[str, float]:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> DesignBounds:
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(d) - names)
        if unknown:
            raise ParameterError(unknown[0], d[unknown[0]], f"one of {', '.join(sorted(names))}",
                                 _OWNER)
        return cls(**d)


PRESETS = {"realistic": DesignBounds.realistic, "table1": DesignBounds.table1}


def parse_envelope(text: str | None) -> DesignBounds:
    """Parse ``--envelope``: ``[PRESET][,KEY=VALUE...]``, e.g. ``table1`` or
    ``k_max=20000,a_max=0.05,height_max=0.06`` or ``table1,capacity=100`` (SI units).

    PRESET is ``realistic`` (the default) or ``table1``; KEY is a field of
    :class:`DesignBounds`; ``c=VALUE`` fixes c (sets c_min = c_max). ParameterError names a
    malformed item.
    """
    keys = sorted(f.name for f in dataclasses.fields(DesignBounds))
    allowed = (f"'[realistic|table1][,KEY=VALUE...]' with KEY one of {', '.join(keys)} "
               "or c (SI units)")
    if text is None or not text.strip():
        return DesignBounds.realistic()
    items = [s.strip() for s in text.split(",")]
    preset = "realistic"
    if items and "=" not in items[0]:
        preset = items.pop(0)
        if preset not in PRESETS:
            raise ParameterError("envelope", preset, allowed)
    changes: dict[str, float] = {}
    for item in items:
        key, sep, value = (s.strip() for s in item.partition("="))
        if not sep or (key not in keys and key != "c"):
            raise ParameterError("envelope", item, allowed)
        try:
            number = float(value)
        except ValueError:
            raise ParameterError(f"envelope {key}", value, "a number (SI units)") from None
        if key == "c":
            changes["c_min"] = changes["c_max"] = number
        else:
            changes[key] = number
    return PRESETS[preset](**changes)
