"""Fault injection between the sensors and the controller (for safety tests and demos).

:class:`SensorFault` wraps any :class:`~nseca.interface.Controller` and alters the
:class:`~nseca.interface.SensorSample` it receives from time ``at`` on — what a broken
wire or a seized potentiometer does on hardware: ``"unplugged"`` (the reading is NaN),
``"stuck"`` (the reading freezes at its last value) or ``"offset"`` (a constant is added).
It runs the wrapped controller's own ``step`` (the hardware path), so a compiled
controller behaves bit-identically to its compiled run until the fault.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

from nseca.errors import ParameterError
from nseca.interface import MotorCommand, SensorSample

MODES = ("unplugged", "stuck", "offset")
SENSORS = ("spring_deflection", "motor_angle", "motor_current", "tension")


class SensorFault:
    """A controller wrapper injecting a sensor fault (module docstring)."""

    def __init__(self, controller: Any, sensor: str = "spring_deflection",
                 mode: str = "unplugged", at: float = 0.0, value: float = 0.0) -> None:
        if sensor not in SENSORS:
            raise ParameterError("sensor", sensor, f"one of {', '.join(SENSORS)}",
                                 owner="SensorFault")
        if mode not in MODES:
            raise ParameterError("mode", mode, f"one of {', '.join(MODES)}", owner="SensorFault")
        if not math.isfinite(at) or at < 0:
            raise ParameterError("at", at, "a time ≥ 0 s", owner="SensorFault")
        self.controller = controller
        self.sensor = sensor
        self.mode = mode
        self.at = float(at)
        self.value = float(value)
        self._held: float | None = None
        names = getattr(controller, "output_names", None)
        if names is None:
            names = getattr(controller, "diagnostic_names", ())
        self.diagnostic_names = tuple(names)

    def _alter(self, s: SensorSample) -> SensorSample:
        if s.t < self.at - 1e-12:
            self._held = getattr(s, self.sensor)
            return s
        if self.mode == "unplugged":
            v = math.nan
        elif self.mode == "stuck":
            if self._held is None:
                self._held = getattr(s, self.sensor)
            v = self._held
        else:
            v = getattr(s, self.sensor) + self.value
        return dataclasses.replace(s, **{self.sensor: v})

    def reset(self, sample: SensorSample) -> None:
        self._held = None
        self.controller.reset(self._alter(sample))

    def step(self, sample: SensorSample) -> MotorCommand:
        return self.controller.step(self._alter(sample))

    def last_diagnostics(self) -> tuple[float, ...]:
        get = getattr(self.controller, "last_diagnostics", None)
        return tuple(get()) if get is not None else ()
