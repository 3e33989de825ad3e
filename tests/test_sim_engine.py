"""The fixed-step engine: energy balance, determinism, Python vs compiled controllers,
sensors as a controller sees them, RunLog CSV round trip."""

from __future__ import annotations

import math

import numba as nb
import numpy as np
import pytest

from nseca.actuator import HardwareProfile, MassSpringLoad, Plant, PrescribedEnd
from nseca.actuator import kernels as kn
from nseca.control.pid import CompiledController
from nseca.control.position import MotorPositionController, gains_for_bandwidth
from nseca.errors import DomainError, FileFormatError, ParameterError
from nseca.interface import COMMAND, MEASUREMENT, SENSOR_CHANNELS, MotorCommand, SensorSample
from nseca.sim.engine import simulate
from nseca.sim.runlog import RunLog

CMD = COMMAND.index


def _position_ctl(plant, ref, bandwidth=30.0):
    pr = plant.profile
    kp, ki, kd = gains_for_bandwidth(pr.motor_inertia_total, pr.motor.torque_constant,
                                     bandwidth)
    return MotorPositionController(kp, ki, kd, dt=pr.control_period,
                                   current_limit=pr.driver.current_limit, reference=ref)


def _steps(plant, n, tension=0.6):
    th0 = plant.initial_state(tension)[kn.Y.theta]
    per_mm = plant.profile.reducer.ratio / plant.profile.wheel.radius / 1000.0
    ref = np.full(n + 1, th0)
    ref[100:] = th0 - 9 * per_mm
    ref[n // 2:] = th0 - 3 * per_mm
    return ref


class PyPosition:
    """A plain-Python position PD controller (the Controller protocol, no kernel)."""

    def __init__(self, ref, kp, kd, dt):
        self.ref, self.kp, self.kd, self.dt = ref, kp, kd, dt
        self.prev = 0.0
        self.diagnostic_names = ("err",)
        self._err = 0.0

    def reset(self, sample: SensorSample) -> None:
        self.prev = sample.motor_angle

    def step(self, sample: SensorSample) -> MotorCommand:
        k = min(round(sample.t / self.dt), len(self.ref) - 1)
        self._err = self.ref[k] - sample.motor_angle
        d = (sample.motor_angle - self.prev) / self.dt
        self.prev = sample.motor_angle
        return MotorCommand(max(-3.0, min(3.0, -(self.kp * self._err - self.kd * d))))

    def last_diagnostics(self):
        return (self._err,)


def test_energy_balance_closes_in_closed_loop():
    # Closed loop (position steps), the end moving (sine, so work flows both ways), full
    # friction: input = output + dissipation + Δstored within 0.1 % of the input
    # (docs/conventions.md, "Tolerances"); the residual is pure integration error and
    # shrinks as h⁴ (checked at 2× substeps).
    t = np.linspace(0.0, 3.0, 301)
    x = 0.004 * np.sin(2 * np.pi * 0.7 * t)
    plant = Plant(load=PrescribedEnd((t, x)))
    ctl = _position_ctl(plant, _steps(plant, 3000, 2.0))
    res = []
    for n in (3, 6):  # the default (3) and twice as fine
        eb = simulate(plant, ctl, 3.0, initial_tension=2.0, substeps=n).energy_balance()
        assert abs(eb["relative_residual"]) < 1e-3
        assert eb["output"] != 0.0 and eb["dissipated"] > 0
        res.append(abs(eb["residual"]))
    assert res[1] < res[0] / 8  # ≥ 3rd order observed (RK4: 4th)


def test_energy_balance_with_mass_spring_load():
    plant = Plant(load=MassSpringLoad(mass=0.3, stiffness=800.0, damping=2.0,
                                      rest_position=0.0, force=(np.array([0, 1, 2.0]),
                                                                np.array([0, 15.0, 0]))))
    log = simulate(plant, _position_ctl(plant, _steps(plant, 2000, 0.0)), 2.0)
    eb = log.energy_balance()
    assert abs(eb["relative_residual"]) < 1e-3


def test_python_and_compiled_paths_agree_bit_for_bit():
    plant = Plant()
    ref = _steps(plant, 500)
    ctl = _position_ctl(plant, ref)
    a = simulate(plant, ctl, 0.5, initial_tension=0.6, seed=7)
    b = simulate(plant, ctl, 0.5, initial_tension=0.6, seed=7, compiled=False)
    for name in a.names:
        if name != "t":
            np.testing.assert_array_equal(a[name], b[name], err_msg=name)
    assert a.meta["compiled"] and not b.meta["compiled"]


def test_plain_python_controller_runs_and_logs_diagnostics():
    plant = Plant()
    ref = _steps(plant, 500)
    pr = plant.profile
    kp, _, kd = gains_for_bandwidth(pr.motor_inertia_total, pr.motor.torque_constant, 30.0)
    log = simulate(plant, PyPosition(ref, kp, kd, 1e-3), 0.5, initial_tension=0.6)
    assert "ctrl_err" in log
    assert log["tension"].max() > 5.0  # it pulled: 9 mm of cable → ≈ 10 N
    assert abs(log["theta"][-1] - ref[-1]) < 1.0


def test_deterministic_per_seed_and_noise_depends_on_seed():
    plant = Plant()
    ctl = _position_ctl(plant, _steps(plant, 300))
    a = simulate(plant, ctl, 0.3, seed=1)
    b = simulate(plant, ctl, 0.3, seed=1)
    c = simulate(plant, ctl, 0.3, seed=2)
    np.testing.assert_array_equal(a["meas_spring_deflection"], b["meas_spring_deflection"])
    assert not np.array_equal(a["meas_motor_current"], c["meas_motor_current"])


def test_sensors_quantize_saturate_and_delay():
    pr = HardwareProfile.default().replace(**{"spring_sensor.delay": 3,
                                              "spring_sensor.noise": 0.0,
                                              "tension_sensor.range": 10.0})
    plant = Plant(pr)
    ctl = _position_ctl(plant, _steps(plant, 1000))
    log = simulate(plant, ctl, 1.0, initial_tension=0.6)
    ks = pr.spring_sensor
    lsb = ks.stroke / (2**ks.adc_bits - 1)
    wiper = log["meas_spring_deflection"] + ks.offset
    # 12-bit levels of the 50 mm track
    np.testing.assert_allclose(wiper / lsb, np.round(wiper / lsb), atol=1e-6)
    # delayed by 3 ticks: compare with the true deflection 3 rows earlier as the KSF50
    # reads it, δ + (1 + g)·(b − ξ) (the twin's zero and gain errors), within the bow
    # (0.1 % FS) and half an LSB
    zero, gain = pr.path.sensor_offset, 1.0 + pr.path.sensor_gain_error
    err = log["meas_spring_deflection"][3:] - (zero + gain * log["spring_deflection"][:-3])
    assert np.max(np.abs(err)) <= ks.linearity * ks.stroke + lsb / 2 + 1e-12
    # encoder: whole counts
    step = 2 * math.pi / pr.encoder.counts_per_rev
    q = log["meas_motor_angle"] / step
    np.testing.assert_allclose(q, np.round(q), atol=1e-6)
    # BSLS-1 over its (here 10 N) range reads NaN; in range within 5σ of the noise
    over = np.abs(log["tension"]) > 10.0 + 0.2
    assert over.any() and np.all(np.isnan(log["meas_tension"][over]))
    ok = np.abs(log["tension"]) < 9.8
    sigma = 0.5 * pr.tension_sensor.precision * 10.0
    assert np.max(np.abs(log["meas_tension"][ok] - log["tension"][ok])) < 5 * sigma + 1e-3


def test_ksf50_saturates_at_track_end():
    # a stroke too short for the spring is refused outright ...
    with pytest.raises(ParameterError, match="stroke"):
        Plant(HardwareProfile.default().replace(**{"spring_sensor.stroke": 0.02}))
    # ... and readings beyond the track clip: ξ > b (captive spring stretched) → wiper
    # below its 0 end saturates at −offset
    plant = Plant(HardwareProfile.default().replace(**{"spring_sensor.offset": 0.0}))
    y = plant.initial_state(0.0)
    y[kn.Y.xi] = plant.mechanism.b + 0.001
    meas = MEASUREMENT.zeros()
    clean = SENSOR_CHANNELS.zeros()
    kn.true_readings(y, plant.params, 0.0, clean)
    kn.sense(0.0, clean, plant.sensor_params, kn.SENSOR_NOISE.zeros(), meas)
    assert meas[MEASUREMENT.index.spring_deflection] == 0.0


def test_runlog_csv_round_trip_is_lossless(tmp_path):
    plant = Plant()
    log = simulate(plant, _position_ctl(plant, _steps(plant, 200)), 0.2, meta={"note": "x"})
    path = tmp_path / "run.csv"
    log.to_csv(path)
    back = RunLog.from_csv(path)
    assert back.names == log.names
    for name in log.names:
        np.testing.assert_array_equal(back[name], log[name])  # NaN-aware, exact
    assert back.meta["note"] == "x" and back.meta["dt"] == log.meta["dt"]
    bad = tmp_path / "bad.csv"
    bad.write_text("hello\n")
    with pytest.raises(FileFormatError, match="line 1"):
        RunLog.from_csv(bad)


def test_runlog_round_trip_of_awkward_values(tmp_path):
    # Every float class a run log can hold comes back bit for bit: NaN, ±inf, −0.0,
    # subnormals, the extremes, 17-digit values; metadata (nested, NaN, None) too.
    rng = np.random.default_rng(0)
    special = np.array([np.nan, np.inf, -np.inf, -0.0, 0.0, 5e-324, -2.2250738585072014e-308,
                        1.7976931348623157e308, 0.1, 1 / 3, 2.0**-1074 * 3])
    cols = {"t": np.arange(special.size, dtype=float), "x": special,
            "y": rng.standard_normal(special.size) * 10.0 ** rng.integers(-300, 300,
                                                                           special.size)}
    meta = {"dt": 1e-3, "nested": {"a": [1, 2.5, None], "b": "é, ü"}, "bad": float("nan")}
    path = tmp_path / "awkward.csv"
    RunLog(cols, meta).to_csv(path)
    back = RunLog.from_csv(path)
    for name, v in cols.items():
        np.testing.assert_array_equal(back[name], v)
        assert np.array_equal(np.signbit(back[name]), np.signbit(v))  # −0.0 kept
    assert back.meta["nested"] == meta["nested"] and math.isnan(back.meta["bad"])
    # NumPy metadata reads back as numbers; a key the header cannot hold is refused
    # before the file is written
    RunLog(cols, {"n": np.int64(5), "v": np.arange(3.0)}).to_csv(path)
    assert RunLog.from_csv(path).meta == {"n": 5, "v": [0.0, 1.0, 2.0]}
    with pytest.raises(ParameterError, match="meta key"):
        RunLog(cols, {"a: b": 1}).to_csv(tmp_path / "never.csv")
    assert not (tmp_path / "never.csv").exists()


def test_bad_run_inputs():
    plant = Plant()
    ctl = _position_ctl(plant, 0.0)
    with pytest.raises(ParameterError, match="duration"):
        simulate(plant, ctl, -1.0)
    with pytest.raises(ParameterError, match="controller"):
        simulate(plant, object(), 1.0)

    class NaNCtl(PyPosition):
        def step(self, sample):
            return MotorCommand(math.nan)

    with pytest.raises(DomainError, match="non-finite"):
        simulate(plant, NaNCtl(np.zeros(2), 1, 0, 1e-3), 0.01)


@nb.njit
def _inf_kernel(t, k, meas, state, params, table, out):
    out[CMD.current] = np.inf if k == 5 else 0.1
    out[CMD.enabled] = 1.0


@nb.njit
def _noop_reset(t, k, meas, state, params, table):
    pass


@pytest.mark.parametrize("compiled", [True, False])
def test_infinite_command_stops_both_paths(compiled):
    # ±inf is not clamped to the current limit silently: both loops stop at tick 5
    ctl = CompiledController(_inf_kernel, _noop_reset, np.zeros(1), 1, 1e-3)
    with pytest.raises(DomainError, match=r"non-finite current inf A at t = 0\.005"):
        simulate(Plant(), ctl, 0.01, compiled=compiled)
