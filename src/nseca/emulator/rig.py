"""The emulated rig: the simulated plant stepped one RK4 substep at a time.

:class:`Rig` wraps :class:`nseca.actuator.stepper.PlantStepper` — the true (imperfect)
plant the simulated experiments use, with its sensors' noise, quantization, ranges and
delays — so that the emulator can apply a motor command at the plant-step boundary after
it arrives rather than once per control period (docs/emulator.md, "Timing"): a board's
driver applies a command as it comes; the emulator's latency is quantized to the plant
step h = dt/n_sub (≈ 333 µs for the default 3 substeps of 1 ms).

Per control period k:

1. :meth:`Rig.sense` — the sensor sample of tick k as the board's drivers give it
   (docs/protocol.md, "Byte order, types and sizes", ``SAMPLE``): spring compression b − ξ
   [m], encoder counts, motor current [A], tension [N];
2. :meth:`Rig.integrate_substep` for j = 0 … n_sub − 1 — one RK4 step of h with the
   driver's current reference at that moment (:meth:`Rig.actuate`);
3. :meth:`Rig.end_period` — tick k + 1.

The n_sub substeps of one period equal one :func:`~nseca.actuator.stepper.plant_integrate`
bit for bit (same kernel, same load rows; tests/test_emulator.py checks it). A seized
rotor (:meth:`Rig.seize`) is held at its angle with ω = 0 after every substep.

**The run's start.** A fresh rig holds its static start — the cable at
``initial_tension``, the motor at rest, the end at its load's start (as a rig whose stage
preloads the cable and holds it) — until :meth:`Rig.start_motion`, which the emulator
calls at a run's first armed motor command: from then on the plant evolves, the way the
simulation's run starts from the same static state at t = 0. (Left free, a released
motor unwinds under a contraction's 28 N preload during the handshake, and the run would
start elsewhere than the simulation's.) A rig whose load moves the cable end (a
:class:`~nseca.actuator.PrescribedEnd`: the contraction's stage playing the muscle's
length) starts the motion at that same tick, and reports the end's position
(:meth:`Rig.end_position`, the rig's load-side sensor: docs/protocol.md,
``SAMPLE.end_m``).
"""

from __future__ import annotations

import math

import numpy as np

from nseca.actuator import kernels as kn
from nseca.actuator.loads import FixedEnd
from nseca.actuator.plant import Plant
from nseca.actuator.stepper import PlantStepper, plant_actuate
from nseca.interface import MEASUREMENT, SENSOR_CHANNELS

M = MEASUREMENT.index
C = SENSOR_CHANNELS.index
Y = kn.Y

#: Default cable tension of a fresh rig [N]: the step experiment's preload.
INITIAL_TENSION = 0.6


class Rig:
    """One run of the emulated rig: the plant at rest at ``initial_tension`` [N], sensor
    noise drawn from ``seed``; its arrays sized for ``duration_hint`` s (extended, at the
    cost of one slow period, when a run goes on longer)."""

    def __init__(self, plant: Plant, *, initial_tension: float = INITIAL_TENSION,
                 seed: int = 0, duration_hint: float = 60.0) -> None:
        self.plant = plant
        self.stepper = PlantStepper(plant, initial_tension=initial_tension, seed=seed,
                                    duration_hint=duration_hint, load_start=None)
        #: whether the load moves the end (then the rig has a load-side position sensor)
        self.moving_end = not isinstance(plant.load, FixedEnd)
        self.counts_per_rev = int(plant.profile.encoder.counts_per_rev)
        self._count_scale = self.counts_per_rev / (2.0 * math.pi)
        self._seized_theta = math.nan
        self._last_counts = 0

    # ---- timing ------------------------------------------------------------------------
    @property
    def n_sub(self) -> int:
        """RK4 substeps per control period."""
        return self.stepper.n_sub

    @property
    def h(self) -> float:
        """The plant step [s]: dt / n_sub."""
        return self.stepper.h

    @property
    def dt(self) -> float:
        """The control period [s]."""
        return self.stepper.dt

    @property
    def k(self) -> int:
        """The control tick of this run."""
        return self.stepper.k

    # ---- one period ----------------------------------------------------------------------
    def sense(self) -> tuple[float, int, float, float]:
        """The sample of the current tick: (spring compression [m], encoder counts, motor
        current [A], tension [N]); NaN for a reading the sensor does not give. The
        sampled motor angle is already quantized to whole counts."""
        m = self.stepper.measure()
        theta = m[M.motor_angle]
        if theta == theta:
            self._last_counts = round(theta * self._count_scale)
        return (float(m[M.spring_deflection]), self._last_counts,
                float(m[M.motor_current]), float(m[M.tension]))

    def actuate(self, current: float, enabled: bool) -> float:
        """The driver's current reference [A] for a command: clamped to the plant's
        driver limit, 0 when released (:func:`~nseca.actuator.stepper.plant_actuate`)."""
        return float(plant_actuate(self.stepper.p, float(current), 1.0 if enabled else 0.0))

    def integrate_substep(self, j: int, iref: float, enabled: bool) -> None:
        """Advance the plant by RK4 substep ``j`` (0 ≤ j < n_sub) of the current period
        with the driver at ``iref`` [A] (released if not ``enabled``); nothing before
        :meth:`start_motion` (the static start is held)."""
        if not self.motion_started:  # held at the static start until the run begins
            return
        st = self.stepper
        kn.rk4_steps(st.y, st.p, iref, st.traj, 2 * st.n_sub * st.k + 2 * j, st.h, 1,
                     st.work, 1.0 if enabled else 0.0)
        if self._seized_theta == self._seized_theta:
            st.y[Y.theta] = self._seized_theta
            st.y[Y.omega] = 0.0

    def end_period(self) -> None:
        """The period's n_sub substeps are done: the plant is at tick k + 1."""
        self.stepper.k += 1

    def start_motion(self, k: int | None = None) -> None:
        """Begin the load's trajectory at tick ``k`` of this rig — that of the sample the
        run's first armed command answers, the host's t = 0 (default: the current tick);
        a no-op once started."""
        if self.stepper.load_start is None:
            self.stepper.start_load(None if k is None else max(0, min(int(k), self.k)))

    @property
    def motion_started(self) -> bool:
        return self.stepper.load_start is not None

    def end_position(self) -> float:
        """The load-side sensor's reading of the cable end [m] at the current tick (the
        true position; NaN for a rig at a fixed end, which has no such sensor)."""
        return float(self.stepper.x_end()) if self.moving_end else math.nan

    def seize(self) -> None:
        """Lock the rotor where it is now: ω = 0 and θ held after every later substep."""
        self._seized_theta = float(self.stepper.y[Y.theta])
        self.stepper.y[Y.omega] = 0.0

    @property
    def seized(self) -> bool:
        """Whether the rotor is locked."""
        return self._seized_theta == self._seized_theta

    # ---- the truth, for the emulator's log ---------------------------------------------------
    @property
    def state(self) -> np.ndarray:
        """The true plant state now (:data:`~nseca.actuator.kernels.PLANT_STATE`)."""
        return self.stepper.y

    def true_readings(self) -> np.ndarray:
        """The noise-free, undelayed sensor quantities of the current tick
        (:data:`~nseca.interface.SENSOR_CHANNELS`; valid after :meth:`sense`)."""
        return self.stepper.hist[self.stepper.k]
