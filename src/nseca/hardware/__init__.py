"""nseca.hardware layer (docs/architecture.md, "nseca.hardware"): the datasheet of one
actuator build — :class:`HardwareProfile`, every nominal value of the parts with its
unit, range and reason, and its TOML file — and the motor's limits that follow from it
alone (:mod:`nseca.hardware.limits`).

It sits below both sides of the controller–actuator seam: the plant (``actuator``) is
built from a profile, a controller (``control``, ``emulation``) copies a profile's
nominal values into its own model, and neither imports the other to do so.
"""

from nseca.hardware.limits import max_cable_speed, max_motor_speed
from nseca.hardware.profile import HardwareProfile

__all__ = ["HardwareProfile", "max_cable_speed", "max_motor_speed"]
