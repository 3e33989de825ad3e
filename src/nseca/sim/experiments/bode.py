"""Experiment ``bode``: closed-loop force frequency response (tension sensor / command).

At each frequency f a sine of amplitude A(f) = min(1 N, 0.4·Ḟ_max/(2πf)) around a 10 N
bias (Ḟ_max the profile's tension-rate bound at that bias, so the motor's speed limit is
not what is measured) is commanded at a fixed end; after two settling periods, the gain
and phase at f are taken from a single-frequency DFT of the tension sensor over whole
periods. ``bandwidth_hz`` is the lowest frequency where the gain falls below 1/√2
(−3 dB), interpolated in log f; None if it stays above over the grid (the result then
says "> f_max").
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from nseca.actuator.limits import max_tension_rate
from nseca.control.model import ControllerModel
from nseca.sim.engine import simulate
from nseca.sim.experiments.setup import ExperimentSetup, check_controller
from nseca.sim.experiments.spec import Experiment, Metric, PaperRef, Row
from nseca.sim.runlog import RunLog

FREQUENCIES = (0.1, 0.2, 0.5, 1.0, 2.0, 3.0, 5.0, 7.0, 10.0, 15.0, 20.0)
BIAS = 10.0
SETTLE_PERIODS, MEASURE_PERIODS = 2, 3


def _dft(t: np.ndarray, y: np.ndarray, f: float) -> complex:
    w = 2 * np.pi * f
    return complex(2.0 * np.mean(y * np.exp(-1j * w * t)))


def bandwidth(freqs: np.ndarray, gain: np.ndarray, level: float = 1 / math.sqrt(2)
              ) -> float | None:
    """Lowest frequency where ``gain`` crosses below ``level`` (log-f interpolation)."""
    below = np.flatnonzero(gain < level)
    if below.size == 0:
        return None
    j = int(below[0])
    if j == 0:
        return float(freqs[0])
    lf = np.log(freqs[j - 1:j + 1])
    g = gain[j - 1:j + 1]
    x = lf[0] + (level - g[0]) * (lf[1] - lf[0]) / (g[1] - g[0])
    return float(np.exp(x))


@dataclass(frozen=True)
class BodeResult:
    """Result of the ``bode`` experiment."""

    controller: str
    frequencies_hz: np.ndarray
    amplitude_n: np.ndarray
    gain: np.ndarray
    phase_deg: np.ndarray
    bandwidth_hz: float | None
    logs: tuple[RunLog, ...] = field(repr=False, default=())

    @property
    def peak_gain_db(self) -> float:
        """Largest gain over the grid [dB] (a resonance or, for the paper's Eq. 21
        estimate, the stick band's effect: the estimate is blind while the pulley sticks)."""
        return float(20 * np.log10(max(float(np.max(self.gain)), 1e-12)))

    @property
    def metrics(self) -> dict[str, Any]:
        return {"bandwidth_hz": self.bandwidth_hz, "peak_gain_db": self.peak_gain_db}

    def to_dict(self) -> dict[str, Any]:
        return {"experiment": "bode", "controller": self.controller,
                "bandwidth_hz": self.bandwidth_hz, "peak_gain_db": self.peak_gain_db,
                "bandwidth_note": (None if self.bandwidth_hz is not None else
                                   f"> {float(self.frequencies_hz[-1]):g} Hz (gain never "
                                   "below −3 dB on the grid)"),
                "frequencies_hz": self.frequencies_hz, "amplitude_n": self.amplitude_n,
                "gain": self.gain, "gain_db": 20 * np.log10(np.maximum(self.gain, 1e-12)),
                "phase_deg": self.phase_deg, "bias_n": BIAS}


def run_bode(setup: ExperimentSetup | None = None, controller: str = "paper", *,
             frequencies: tuple[float, ...] = FREQUENCIES,
             model: ControllerModel | None = None, keep_logs: bool = False,
             **controller_options: Any) -> BodeResult:
    """The ``bode`` experiment (module docstring)."""
    setup = ExperimentSetup() if setup is None else setup
    check_controller(controller)
    model = setup.identified_model(controller) if model is None else model
    # the sweep's amplitudes are planned with the nominal values (a user's plan), not the
    # drawn plant's
    rate = max_tension_rate(setup.profile, setup.mechanism, BIAS, setup.true_friction,
                            setup.profile.pulley.coulomb_friction)
    plant = setup.plant()
    gains, phases, amps, logs = [], [], [], []
    for f in frequencies:
        amp = min(1.0, 0.4 * rate / (2 * np.pi * f))
        period = 1.0 / f
        duration = max(1.0, (SETTLE_PERIODS + MEASURE_PERIODS) * period)
        t = np.arange(round(duration / setup.dt) + 1) * setup.dt
        cmd = BIAS + amp * np.sin(2 * np.pi * f * t)
        ctl = setup.controller(controller, cmd, model=model, **controller_options)
        log = simulate(plant, ctl, float(t[-1]), initial_tension=BIAS, seed=int(setup.seed))
        n_meas = round(MEASURE_PERIODS * period / setup.dt)
        sel = slice(t.size - 1 - n_meas, t.size - 1)
        y = np.asarray(log["meas_tension"])[sel] - BIAS
        g = _dft(t[sel], y, f) / _dft(t[sel], cmd[sel] - BIAS, f)
        gains.append(abs(g))
        phases.append(math.degrees(math.atan2(g.imag, g.real)))
        amps.append(amp)
        if keep_logs:
            logs.append(log)
    fr = np.array(frequencies, dtype=float)
    ga = np.array(gains)
    return BodeResult(controller=controller, frequencies_hz=fr, amplitude_n=np.array(amps),
                      gain=ga, phase_deg=np.unwrap(np.radians(phases)) * 180 / np.pi,
                      bandwidth_hz=bandwidth(fr, ga), logs=tuple(logs))


EXPERIMENT = Experiment(
    name="bode", title="Closed-loop force frequency response", runner=run_bode,
    result=BodeResult, paper=PaperRef("§5.2 (bandwidth)", answers="§5.2's bandwidth remark"),
    metrics=(
        Metric("bandwidth_hz", "Hz", "lowest frequency where the gain falls below −3 dB (None: "
               "above the grid)"),
        Metric("peak_gain_db", "dB", "largest gain over the frequency grid"),
    ),
    rows=(Row("bandwidth_hz"), Row("peak_gain_db")))
