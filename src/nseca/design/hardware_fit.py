"""A hardware profile sized for a design: the spring sensor that reads its travel.

A design from :func:`nseca.design.optimize_design` on the default bounds fits the default
hardware (:meth:`DesignBounds.for_hardware`); a design with a larger spring travel b (a
user's envelope, ``nseca design … --envelope b_max=0.08``) needs a longer
spring-displacement sensor. :func:`size_profile` returns the profile with the sensor's
stroke raised to the next :data:`STROKE_STEP` above ``b + offset`` (linear potentiometers
come in 10 mm steps) and says what changed. The safety limits follow from the profile and
the mechanism (:meth:`nseca.control.safety.SafetyLimits.for_profile`): they need no entry.
"""

from __future__ import annotations

import math

from nseca.hardware import HardwareProfile
from nseca.mechanism import TriangularSpringMechanism

#: Stroke increment of the sized spring sensor [m].
STROKE_STEP = 0.01


def fits(profile: HardwareProfile, mechanism: TriangularSpringMechanism) -> bool:
    """Whether ``profile``'s spring sensor reads the mechanism's travel (b + offset ≤ stroke)."""
    return mechanism.b <= profile.spring_sensor.travel


def size_profile(profile: HardwareProfile, mechanism: TriangularSpringMechanism
                 ) -> tuple[HardwareProfile, list[str]]:
    """``profile`` sized for ``mechanism`` and the changes made ([] when it already fits)."""
    if fits(profile, mechanism):
        return profile, []
    ks = profile.spring_sensor
    need = mechanism.b + ks.offset
    stroke = math.ceil(need / STROKE_STEP - 1e-9) * STROKE_STEP
    sized = profile.replace(**{"spring_sensor.stroke": round(stroke, 6)})
    return sized, [f"spring_sensor.stroke {ks.stroke:g} -> {stroke:g} m (b = {mechanism.b:g} m "
                   f"plus the mounting offset {ks.offset:g} m)"]


__all__ = ["STROKE_STEP", "fits", "size_profile"]
