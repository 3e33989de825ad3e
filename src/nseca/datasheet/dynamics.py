"""The datasheet's dynamics: force bandwidth against amplitude, step time against step size.

* **Small signal**: the ``bode`` experiment (:mod:`nseca.sim.experiments.bode`) with the
  improved controller on the experiments' imperfect plant, on a coarser frequency grid
  (:data:`SMALL_FREQUENCIES`, :data:`LARGE_FREQUENCIES`: a few seconds): its small-signal
  −3 dB bandwidth (±1 N at 10 N, less where the rate bound asks for less) and its
  large-signal one (up to ±11 N at 13.5 N), each at the sweep's amplitude there.
* **Tension-rate limit**: a sine F = B + A·sin(2πf·t) needs the rate 2πf·A at F = B, so
  with the physical bound Ṫ_max(B) (:func:`nseca.actuator.limits.max_tension_rate`: the end
  stiffness along the loading branch times the motor's top cable speed at that tension)
  no controller follows it above f_max(A) = Ṫ_max(B)/(2π·A). The line is drawn for the two
  biases of the Bode sweeps (a cable cannot push: A ≤ B).
* **Step time**: the time-optimal (bang–bang) step from the paper's preload 0.6 N to
  0.6 N + ΔF at a fixed end (:func:`nseca.actuator.limits.min_step_time`: current and
  voltage limits, back-EMF, motor and reducer friction, the pulley friction shortening the
  travel), for step sizes up to the largest tension the actuator renders (the safety
  limit, one third of the mechanism's peak tension, and below the motor's holding
  tension).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from nseca.actuator.limits import max_tension_rate, min_step_time
from nseca.hardware.profile import HardwareProfile
from nseca.mechanism import PulleyFriction, TriangularSpringMechanism
from nseca.sim.experiments import bode
from nseca.sim.experiments.limits import STEP_F0, STEP_F1
from nseca.sim.experiments.setup import ExperimentSetup

__all__ = ["Bandwidth", "StepTimes", "bandwidth_vs_amplitude", "step_times"]

#: The Bode grids of the datasheet [Hz]: coarser than the experiment's (0.1–50 Hz, 13
#: points), around where the improved loop's gain falls.
SMALL_FREQUENCIES = (0.5, 1.0, 2.0, 5.0, 7.0, 10.0, 15.0, 20.0, 30.0, 50.0)
LARGE_FREQUENCIES = (0.5, 1.0, 2.0, 3.0, 5.0, 7.0, 10.0, 15.0)
#: The controller the small-signal sweep runs.
CONTROLLER = "improved"


@dataclass(frozen=True)
class SweepBandwidth:
    """A Bode sweep's −3 dB bandwidth and the amplitude it was measured at."""

    name: str
    bias_n: float
    bandwidth_hz: float
    reached: bool
    note: str
    amplitude_n: float
    frequencies_hz: np.ndarray
    amplitudes_n: np.ndarray
    gain: np.ndarray

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


@dataclass(frozen=True)
class Bandwidth:
    """Bandwidth against amplitude: the two sweeps and the tension-rate lines."""

    controller: str
    small: SweepBandwidth
    large: SweepBandwidth
    #: Ṫ_max [N/s] at the small sweep's and the large sweep's bias
    rate_small_n_s: float
    rate_large_n_s: float
    amplitudes_n: np.ndarray
    #: f_max(A) [Hz] at the small and the large bias (nan where A > bias)
    rate_limit_small_hz: np.ndarray
    rate_limit_large_hz: np.ndarray

    def rate_limit(self, amplitude: float, large: bool = False) -> float:
        """f_max(A) = Ṫ_max(B)/(2π·A) [Hz] at ``amplitude`` [N]."""
        return (self.rate_large_n_s if large else self.rate_small_n_s) / (2 * math.pi
                                                                          * amplitude)

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def _sweep(name: str, sweep: bode.Sweep) -> SweepBandwidth:
    bw = sweep.bandwidth
    f, a = sweep.frequencies_hz, sweep.amplitude_n
    amp = float(np.exp(np.interp(np.log(bw.hz), np.log(f), np.log(a))))
    return SweepBandwidth(name=name, bias_n=sweep.bias_n, bandwidth_hz=bw.hz,
                          reached=bw.reached, note=bw.note, amplitude_n=amp,
                          frequencies_hz=f, amplitudes_n=a, gain=sweep.gain)


def bandwidth_vs_amplitude(setup: ExperimentSetup, profile: HardwareProfile,
                           mech: TriangularSpringMechanism, friction: PulleyFriction | None,
                           rod_friction: float) -> Bandwidth:
    """The Bode sweeps on ``setup`` and the rate lines of the nominal actuator."""
    res = bode.run_bode(setup, CONTROLLER, frequencies=SMALL_FREQUENCIES,
                        large_frequencies=LARGE_FREQUENCIES)
    r_small = max_tension_rate(profile, mech, bode.BIAS, friction, rod_friction)
    r_large = max_tension_rate(profile, mech, bode.LARGE_BIAS, friction, rod_friction)
    amps = np.geomspace(0.05, bode.LARGE_BIAS, 121)
    f_small = np.where(amps <= bode.BIAS, r_small / (2 * math.pi * amps), np.nan)
    f_large = r_large / (2 * math.pi * amps)
    return Bandwidth(controller=CONTROLLER, small=_sweep("small signal", res.small),
                     large=_sweep("large signal", res.large), rate_small_n_s=r_small,
                     rate_large_n_s=r_large, amplitudes_n=amps, rate_limit_small_hz=f_small,
                     rate_limit_large_hz=f_large)


@dataclass(frozen=True)
class StepTimes:
    """Minimum step times [s] from ``f0`` [N] against the step size [N]."""

    f0_n: float
    sizes_n: np.ndarray
    times_s: np.ndarray
    travel_m: np.ndarray
    peak_cable_speed_m_s: np.ndarray
    largest_force_n: float
    #: the paper's Fig. 11 step (0.6 → 20 N) [s]; nan when the actuator cannot render 20 N
    paper_step_time_s: float

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


#: The step sizes [N] of the table (those below the largest force, then the largest).
STEP_SIZES = (1.0, 2.0, 5.0, 10.0, 20.0, 30.0, 50.0, 100.0, 200.0, 500.0)


def step_times(profile: HardwareProfile, mech: TriangularSpringMechanism,
               friction: PulleyFriction | None, rod_friction: float,
               largest_force: float) -> StepTimes:
    """Minimum step times from :data:`STEP_F0` for the step sizes :data:`STEP_SIZES` below
    ``largest_force`` − f0 [N], that largest step and the paper's 19.4 N step."""
    f0 = STEP_F0
    hi = largest_force - f0
    sizes = np.unique(np.array([*(s for s in STEP_SIZES if s < 0.98 * hi), hi,
                                *([STEP_F1 - f0] if largest_force > STEP_F1 else [])]))
    bounds = [min_step_time(profile, mech, f0, f0 + s, friction, rod_friction) for s in sizes]
    times = np.array([b.min_step_time for b in bounds])
    paper = times[np.isclose(sizes, STEP_F1 - f0, rtol=0, atol=1e-12)]
    return StepTimes(f0_n=f0, sizes_n=sizes, times_s=times,
                     travel_m=np.array([b.travel for b in bounds]),
                     peak_cable_speed_m_s=np.array([b.peak_cable_speed for b in bounds]),
                     largest_force_n=float(largest_force),
                     paper_step_time_s=float(paper[0]) if paper.size else math.nan)
