"""nseca.actuator layer (docs/architecture.md, "nseca.actuator"): the physical plant —
motor, driver, reducer, winding wheel, cable, quasi-static pulley–spring mechanism with
friction, loads, sensors — and its hardware profile and physical limits."""

from nseca.actuator.loads import (
    ExternalForce,
    FixedEnd,
    ForceProfile,
    Load,
    MassSpringLoad,
    PrescribedEnd,
)
from nseca.actuator.plant import Plant, PlantMode
from nseca.actuator.stepper import SimulatedActuator
from nseca.hardware.profile import HardwareProfile

__all__ = [
    "ExternalForce",
    "FixedEnd",
    "ForceProfile",
    "HardwareProfile",
    "Load",
    "MassSpringLoad",
    "Plant",
    "PlantMode",
    "PrescribedEnd",
    "SimulatedActuator",
]
