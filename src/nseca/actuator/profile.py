"""Moved: the hardware profile lives in :mod:`nseca.hardware.profile` (below both the
plant and the controllers, docs/architecture.md, "nseca.hardware"). This module re-exports
its public names so that ``from nseca.actuator.profile import HardwareProfile`` keeps
working; new code imports :mod:`nseca.hardware`."""

from nseca.hardware.profile import (
    G0,
    CableParams,
    ControlRateParams,
    CurrentSensorParams,
    DriverParams,
    EncoderParams,
    HardwareProfile,
    MotorParams,
    PulleyParams,
    ReducerParams,
    RigParams,
    SpringSensorParams,
    TensionSensorParams,
    WheelParams,
    field_range,
)

__all__ = ["G0", "CableParams", "ControlRateParams", "CurrentSensorParams", "DriverParams",
           "EncoderParams", "HardwareProfile", "MotorParams", "PulleyParams", "ReducerParams",
           "RigParams", "SpringSensorParams", "TensionSensorParams", "WheelParams",
           "field_range"]
