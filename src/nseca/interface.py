"""The one seam between a controller and an actuator (docs/architecture.md,
"The controller–actuator seam").

A controller sees an actuator only through :class:`Actuator`: read the latest sensor
sample, send a motor command, read the time. The simulated plant implements it, and a
hardware backend (serial link to the motor driver and sensor board) implements the same
interface. A controller never reads plant state that a real sensor would not give it.

Units are SI. Sign conventions follow docs/conventions.md, "Signs": tension positive, a
cable cannot push; actuator length grows when the cable is pulled out.

The same two records as the compiled kernels see them (flat float64 vectors,
:mod:`nseca.layout`): :data:`MEASUREMENT` (the fields of :class:`SensorSample`, in order;
its sensor part :data:`SENSOR_CHANNELS`) and :data:`COMMAND` (:class:`MotorCommand`: the
first slots of every compiled controller's output vector).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

from nseca.layout import Layout


@dataclass(frozen=True, slots=True)
class SensorSample:
    """One sample of every sensor, as the controller receives it.

    Attributes
    ----------
    t:
        Time stamp of the sample [s].
    spring_deflection:
        Displacement-sensor (KSF50) reading of the spring's compression ``b − ξ`` [m]
        (0 when the mechanism is unloaded). NaN when the sensor gives no valid reading.
    motor_angle:
        Motor-shaft encoder angle θ_m [rad] (before the reducer), quantized.
    motor_current:
        Driver's measured armature current i [A].
    tension:
        Tension-sensor (BSLS-1) reading of the cable tension [N]. Used for validation and
        friction identification only, never inside the force loop. NaN when absent.
    """

    t: float
    spring_deflection: float
    motor_angle: float
    motor_current: float
    tension: float = math.nan


@dataclass(frozen=True, slots=True)
class MotorCommand:
    """A command to the motor driver.

    Attributes
    ----------
    current:
        Armature current reference for the driver's current loop [A]; the driver clamps it
        to its limit.
    enabled:
        False puts the driver in its released state (zero current, motor free), the
        "release" safe state.
    """

    current: float
    enabled: bool = True


#: The sensors of a sample, in order (the plant's sensor history and delays use it too).
SENSOR_CHANNELS = Layout("SensorChannels", ["spring_deflection", "motor_angle",
                                            "motor_current", "tension"])
#: A :class:`SensorSample` as a compiled controller's ``meas`` vector.
MEASUREMENT = Layout("Measurement", ["t", SENSOR_CHANNELS])
#: A :class:`MotorCommand` as the first slots of a compiled controller's ``out`` vector
#: (``enabled``: 1.0 or 0.0).
COMMAND = Layout("Command", ["current", "enabled"])


@runtime_checkable
class Actuator(Protocol):
    """What a controller may touch: sensors in, a motor command out, the clock."""

    def read(self) -> SensorSample:
        """Latest sensor sample."""
        ...

    def command(self, cmd: MotorCommand) -> None:
        """Send a motor command; it holds until the next one."""
        ...

    def time(self) -> float:
        """Current time [s]."""
        ...


@runtime_checkable
class Controller(Protocol):
    """A discrete controller: one call per control period, sensors in, command out.

    Attributes
    ----------
    dt:
        The control period [s] the controller was built for (its PID steps, its per-tick
        table). Every controller of nseca has it, and a runner refuses a controller whose
        ``dt`` is not the plant's control period (:func:`nseca.control.rates.check_rates`,
        called by :func:`nseca.sim.engine.simulate`), naming both periods. It is not part
        of the ``isinstance`` check, so a wrapper that forwards to another controller
        (checked through its ``controller`` attribute) or a controller that declares no
        period still runs; the latter is not checked.
    """

    def reset(self, sample: SensorSample) -> None:
        """Initialise internal state from a first sample (bumpless start)."""
        ...

    def step(self, sample: SensorSample) -> MotorCommand:
        """Compute the command for this control period from the latest sample."""
        ...
