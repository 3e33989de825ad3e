"""Experiment ``bode``: closed-loop force frequency response (tension sensor / command).

Two sweeps at a fixed end over :data:`FREQUENCIES` (0.1–50 Hz), each frequency a run of
its own (:data:`SETTLE_PERIODS` and ≥ 0.5 s to settle, then whole periods covering
≥ 0.5 s and at least :data:`MEASURE_PERIODS`):

* **small signal** — a sine of amplitude A(f) = min(1 N, 0.4·Ḟ_max/(2πf)) around a 10 N
  bias (Ḟ_max the profile's tension-rate bound at the bias,
  :func:`nseca.actuator.limits.max_tension_rate`, so the motor's speed limit is not what
  is measured). ±1 N is within the pulley's stick band at 10 N (± ≈ 17 %): where the
  pulley sticks the spring stays still (``spring_deflection_pp_m``, per frequency, the
  true deflection's peak to peak with its drift removed; ``spring_still_frequencies_hz``
  below :data:`STILL_SPRING` = 10 µm) and the sweep measures the motor loop through the
  cable's stiffness, not the spring's;
* **large signal** — amplitude A(f) = min(11 N, 0.8·Ḟ_max/(2πf)) around 13.5 N (the sine
  experiment's 2.5–24.5 N range at low frequencies; the command's peak rate 80 % of the
  tension-rate bound where that is less): the spring and the pulley slide.

At each frequency the gain and phase come from the least-squares fundamental at f
(:func:`nseca.sim.experiments.metrics.fit_fundamental`, over the measured whole periods)
of the tension sensor and of the command. ``fundamental_fraction`` is the share of the
true cable tension's variance at f (the simulation's tension, so that sensor noise does
not count): below :data:`LINEAR_FRACTION` the response is not a linear gain (a stick-slip
limit cycle, a saturation) and the frequency is listed in ``nonlinear_frequencies_hz``.

``bandwidth_hz`` (:func:`bandwidth`) is a number always: the lowest frequency where the
gain falls below 1/√2 (−3 dB), interpolated linearly in dB over log f; when the gain
never falls below it on the grid it is the grid's highest frequency with
``bandwidth_reached`` false (``bandwidth_note`` "> 50 Hz"): a lower bound. Numeric
consumers can keep it as such: a statistic of such values over an ensemble (median, a
low percentile: "higher is better") is a lower bound of the true one, and exact where
it falls below the grid's end.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from nseca.actuator.limits import max_tension_rate
from nseca.control.model import ControllerModel
from nseca.sim.engine import simulate
from nseca.sim.experiments.metrics import fit_fundamental
from nseca.sim.experiments.setup import ExperimentSetup, check_controller
from nseca.sim.experiments.spec import Experiment, Metric, PaperRef, Row
from nseca.sim.runlog import RunLog

FREQUENCIES = (0.1, 0.2, 0.5, 1.0, 2.0, 3.0, 5.0, 7.0, 10.0, 15.0, 20.0, 30.0, 50.0)
BIAS = 10.0
SETTLE_PERIODS, MEASURE_PERIODS = 2, 3
#: shortest settling and measured windows [s]
MIN_WINDOW = 0.5
#: the small-signal sweep: amplitude cap [N], share of the tension-rate bound
SMALL_AMPLITUDE, SMALL_RATE_SHARE = 1.0, 0.4
#: the large-signal sweep: bias [N], amplitude cap [N], share of the tension-rate bound
LARGE_BIAS, LARGE_AMPLITUDE, LARGE_RATE_SHARE = 13.5, 11.0, 0.8
#: a fundamental share of the true tension's variance below this: not a linear gain
LINEAR_FRACTION = 0.9
LEVEL = 1 / math.sqrt(2)
#: a spring deflection peak to peak below this [m]: the spring stays still
STILL_SPRING = 10e-6


@dataclass(frozen=True)
class Bandwidth:
    """The −3 dB bandwidth of a gain curve (:func:`bandwidth`): ``hz`` a number always;
    ``reached`` false when the gain stays above the level over the grid (``hz`` is then
    the grid's highest frequency, a lower bound); ``note`` says which."""

    hz: float
    reached: bool
    note: str

    def to_dict(self) -> dict[str, Any]:
        return {"bandwidth_hz": self.hz, "bandwidth_reached": self.reached,
                "bandwidth_note": self.note}


def bandwidth(freqs: Any, gain: Any, level: float = LEVEL) -> Bandwidth:
    """The lowest frequency where ``gain`` (linear) falls below ``level``, interpolated
    linearly in dB over log f between the grid points on either side.

    Never crossing: ``Bandwidth(f_max, False, "> f_max Hz")``, a lower bound. Below the
    level at the first grid point already: ``Bandwidth(f_min, True, "≤ f_min Hz")``, an
    upper bound."""
    f = np.asarray(freqs, dtype=float)
    g = np.asarray(gain, dtype=float)
    below = np.flatnonzero(g < level)
    if below.size == 0:
        return Bandwidth(float(f[-1]), False, f"> {f[-1]:g} Hz (gain never below −3 dB on "
                         "the grid: a lower bound)")
    j = int(below[0])
    if j == 0:
        return Bandwidth(float(f[0]), True, f"≤ {f[0]:g} Hz (below −3 dB at the lowest "
                         "frequency: an upper bound)")
    lf = np.log(f[j - 1:j + 1])
    db = 20 * np.log10(np.maximum(g[j - 1:j + 1], 1e-300))
    x = lf[0] + (20 * math.log10(level) - db[0]) * (lf[1] - lf[0]) / (db[1] - db[0])
    hz = float(np.exp(x))
    return Bandwidth(hz, True, f"{hz:.3g} Hz")


@dataclass(frozen=True)
class Sweep:
    """One sweep of the ``bode`` experiment (module docstring), per frequency."""

    name: str
    bias_n: float
    frequencies_hz: np.ndarray
    amplitude_n: np.ndarray
    gain: np.ndarray
    phase_deg: np.ndarray
    #: the share of the true tension's variance at the commanded frequency
    fundamental_fraction: np.ndarray
    #: peak to peak of the true spring deflection over the measured periods, its straight
    #: line (a drift) removed [m]
    spring_deflection_pp_m: np.ndarray

    @property
    def bandwidth(self) -> Bandwidth:
        return bandwidth(self.frequencies_hz, self.gain)

    @property
    def linear(self) -> np.ndarray:
        return self.fundamental_fraction >= LINEAR_FRACTION

    @property
    def peak_gain_db(self) -> float:
        return float(20 * np.log10(max(float(np.max(self.gain)), 1e-12)))

    def to_dict(self) -> dict[str, Any]:
        return {**self.bandwidth.to_dict(), "peak_gain_db": self.peak_gain_db,
                "bias_n": self.bias_n, "frequencies_hz": self.frequencies_hz,
                "amplitude_n": self.amplitude_n, "gain": self.gain,
                "gain_db": 20 * np.log10(np.maximum(self.gain, 1e-12)),
                "phase_deg": self.phase_deg, "fundamental_fraction": self.fundamental_fraction,
                "linear": self.linear,
                "nonlinear_frequencies_hz": self.frequencies_hz[~self.linear],
                "spring_deflection_pp_m": self.spring_deflection_pp_m,
                "spring_still_frequencies_hz":
                    self.frequencies_hz[self.spring_deflection_pp_m < STILL_SPRING]}


@dataclass(frozen=True)
class BodeResult:
    """Result of the ``bode`` experiment: the small- and the large-signal sweep."""

    controller: str
    small: Sweep
    large: Sweep
    logs: tuple[RunLog, ...] = field(repr=False, default=())

    # the small-signal sweep's, as before the large one was added
    @property
    def frequencies_hz(self) -> np.ndarray:
        return self.small.frequencies_hz

    @property
    def gain(self) -> np.ndarray:
        return self.small.gain

    @property
    def phase_deg(self) -> np.ndarray:
        return self.small.phase_deg

    @property
    def amplitude_n(self) -> np.ndarray:
        return self.small.amplitude_n

    @property
    def bandwidth_hz(self) -> float:
        return self.small.bandwidth.hz

    @property
    def metrics(self) -> dict[str, Any]:
        s, lg = self.small, self.large
        return {"bandwidth_hz": s.bandwidth.hz, "bandwidth_reached": s.bandwidth.reached,
                "peak_gain_db": s.peak_gain_db,
                "fundamental_fraction_min": float(np.min(s.fundamental_fraction)),
                "large_signal_bandwidth_hz": lg.bandwidth.hz,
                "large_signal_bandwidth_reached": lg.bandwidth.reached,
                "large_signal_peak_gain_db": lg.peak_gain_db,
                "large_signal_fundamental_fraction_min":
                    float(np.min(lg.fundamental_fraction))}

    def to_dict(self) -> dict[str, Any]:
        s = self.small.to_dict()
        return {"experiment": "bode", "controller": self.controller, **self.metrics,
                "bandwidth_note": s["bandwidth_note"],
                "large_signal_bandwidth_note": self.large.bandwidth.note,
                # the small sweep's per-frequency data at the top level, as before
                **{k: s[k] for k in ("frequencies_hz", "amplitude_n", "gain", "gain_db",
                                     "phase_deg", "bias_n")},
                "small_signal": s, "large_signal": self.large.to_dict(),
                "linear_fraction_threshold": LINEAR_FRACTION,
                "metric_source": "tension sensor (BSLS-1) for gain and phase; the true "
                                 "tension for the fundamental fraction"}


def sweep_amplitudes(setup: ExperimentSetup, frequencies: tuple[float, ...], bias: float,
                     cap: float, share: float) -> np.ndarray:
    """min(``cap``, ``share``·Ḟ_max(bias)/(2πf)) [N] per frequency, Ḟ_max planned with the
    nominal values (a user's plan), not the drawn plant's."""
    rate = max_tension_rate(setup.profile, setup.mechanism, bias, setup.true_friction,
                            setup.profile.pulley.coulomb_friction)
    f = np.asarray(frequencies, dtype=float)
    return np.minimum(cap, share * rate / (2 * np.pi * f))


def _detrended_pp(t: np.ndarray, y: np.ndarray) -> float:
    """Peak to peak of ``y`` after removing its least-squares straight line (a slow drift
    of the operating point is not the motion at the commanded frequency)."""
    c = np.polyfit(t - t[0], y, 1)
    return float(np.ptp(y - np.polyval(c, t - t[0])))


def _sweep(setup: ExperimentSetup, controller: str, model: ControllerModel, name: str,
           frequencies: tuple[float, ...], bias: float, amps: np.ndarray, keep_logs: bool,
           logs: list[RunLog], options: dict[str, Any]) -> Sweep:
    plant = setup.plant()
    gains, phases, fracs, pps = [], [], [], []
    for f, amp in zip(frequencies, amps, strict=True):
        period = 1.0 / f
        n_settle = max(SETTLE_PERIODS, math.ceil(MIN_WINDOW * f - 1e-9))
        n_meas = max(MEASURE_PERIODS, math.ceil(MIN_WINDOW * f - 1e-9))
        duration = (n_settle + n_meas) * period
        t = np.arange(round(duration / setup.dt) + 1) * setup.dt
        cmd = bias + amp * np.sin(2 * np.pi * f * t)
        ctl = setup.controller(controller, cmd, model=model, **options)
        log = simulate(plant, ctl, float(t[-1]), initial_tension=bias, seed=int(setup.seed),
                       meta={"experiment": "bode", "config": controller, "sweep": name,
                             "frequency_hz": f})
        k = round(n_meas * period / setup.dt)
        sel = slice(t.size - 1 - k, t.size - 1)
        w = 2 * np.pi * f
        fy = fit_fundamental(t[sel], np.asarray(log["meas_tension"])[sel], w)
        fc = fit_fundamental(t[sel], cmd[sel], w)
        g = complex(fy.a, -fy.b) / complex(fc.a, -fc.b)
        gains.append(abs(g))
        phases.append(math.atan2(g.imag, g.real))
        fracs.append(fit_fundamental(t[sel], np.asarray(log["tension"])[sel], w).fraction)
        pps.append(_detrended_pp(t[sel], np.asarray(log["spring_deflection"])[sel]))
        if keep_logs:
            logs.append(log)
    return Sweep(name=name, bias_n=float(bias),
                 frequencies_hz=np.array(frequencies, dtype=float),
                 amplitude_n=np.asarray(amps, dtype=float), gain=np.array(gains),
                 phase_deg=np.degrees(np.unwrap(phases)), fundamental_fraction=np.array(fracs),
                 spring_deflection_pp_m=np.array(pps))


def run_bode(setup: ExperimentSetup | None = None, controller: str = "paper", *,
             frequencies: tuple[float, ...] = FREQUENCIES,
             large_frequencies: tuple[float, ...] | None = None,
             model: ControllerModel | None = None, keep_logs: bool = False,
             **controller_options: Any) -> BodeResult:
    """The ``bode`` experiment (module docstring); ``large_frequencies``: the large-signal
    sweep's grid (default: ``frequencies``)."""
    setup = ExperimentSetup() if setup is None else setup
    check_controller(controller)
    model = setup.identified_model(controller) if model is None else model
    large_frequencies = frequencies if large_frequencies is None else large_frequencies
    logs: list[RunLog] = []
    small = _sweep(setup, controller, model, "small", frequencies, BIAS,
                   sweep_amplitudes(setup, frequencies, BIAS, SMALL_AMPLITUDE,
                                    SMALL_RATE_SHARE), keep_logs, logs, controller_options)
    large = _sweep(setup, controller, model, "large", large_frequencies, LARGE_BIAS,
                   sweep_amplitudes(setup, large_frequencies, LARGE_BIAS, LARGE_AMPLITUDE,
                                    LARGE_RATE_SHARE), keep_logs, logs, controller_options)
    return BodeResult(controller=controller, small=small, large=large, logs=tuple(logs))


def _hz(values: Any) -> str:
    return ", ".join(f"{x:g}" for x in values) + " Hz" if len(values) else "none"


def _notes(runs):
    notes = []
    for ctl in ("paper", "improved"):
        d = runs.get(ctl)
        if d is None:
            continue
        s, lg = d["small_signal"], d["large_signal"]
        notes.append(
            f"bode, {ctl}: bandwidth {s['bandwidth_note']} (small signal, ±"
            f"{SMALL_AMPLITUDE:g} N at {BIAS:g} N), {lg['bandwidth_note']} (large signal, "
            f"up to ±{LARGE_AMPLITUDE:g} N at {LARGE_BIAS:g} N); the spring stays still "
            f"(< {1e6 * STILL_SPRING:g} µm peak to peak: the motor loop through the cable) "
            f"at {_hz(s['spring_still_frequencies_hz'])} (small), "
            f"{_hz(lg['spring_still_frequencies_hz'])} (large); not a linear gain (the "
            f"fundamental < {100 * LINEAR_FRACTION:g} % of the tension's variance) at "
            f"{_hz(s['nonlinear_frequencies_hz'])} (small), "
            f"{_hz(lg['nonlinear_frequencies_hz'])} (large)")
    return notes


EXPERIMENT = Experiment(
    name="bode", title="Closed-loop force frequency response", runner=run_bode,
    result=BodeResult, paper=PaperRef(
        "§5.2 (bandwidth)", answers="§5.2's bandwidth remark",
        summary=(
            "The paper measured no frequency response: from the 4 s sine of Fig. 12 it "
            "argues that the force bandwidth meets the needs of an assist exoskeleton for "
            "a slowly moving elderly wearer, and names the position loop's lag as the "
            "limit.")),
    metrics=(
        Metric("bandwidth_hz", "Hz", f"small-signal sweep (≤ ±{SMALL_AMPLITUDE:g} N at "
               f"{BIAS:g} N): lowest frequency where the gain falls below −3 dB; the grid's "
               "highest frequency (a lower bound) when it never does", better="higher",
               label="Bandwidth, small signal (−3 dB)"),
        Metric("bandwidth_reached", "", "1 if the small-signal gain falls below −3 dB on the "
               "grid, 0 if bandwidth_hz is only a lower bound", better="none",
               label="Small-signal gain fell below −3 dB"),
        Metric("peak_gain_db", "dB", "largest small-signal gain over the grid (including "
               "frequencies where the response is not a linear gain)", better="none",
               label="Peak gain, small signal"),
        Metric("fundamental_fraction_min", "", "smallest share of the true tension's "
               "variance at the commanded frequency over the small-signal grid (1: a "
               f"linear gain; < {LINEAR_FRACTION:g}: flagged)", better="higher",
               label="Min fundamental share, small signal"),
        Metric("large_signal_bandwidth_hz", "Hz", f"the same for the large-signal sweep "
               f"(≤ ±{LARGE_AMPLITUDE:g} N at {LARGE_BIAS:g} N, the command's rate "
               f"{100 * LARGE_RATE_SHARE:g} % of the tension-rate bound)", better="higher",
               label="Bandwidth, large signal (−3 dB)"),
        Metric("large_signal_bandwidth_reached", "", "1 if the large-signal gain falls below "
               "−3 dB on the grid", better="none",
               label="Large-signal gain fell below −3 dB"),
        Metric("large_signal_peak_gain_db", "dB", "largest large-signal gain over the grid",
               better="none",
               label="Peak gain, large signal"),
        Metric("large_signal_fundamental_fraction_min", "", "smallest fundamental share "
               "over the large-signal grid", better="higher",
               label="Min fundamental share, large signal"),
    ),
    rows=(Row("bandwidth_hz"), Row("large_signal_bandwidth_hz"), Row("peak_gain_db"),
          Row("large_signal_peak_gain_db")),
    notes=_notes)
