"""Sensors as a controller sees them (kernels.sense / measure_tick), each property
checked numerically against the profile's datasheet values: KSF50 stroke, 0.1 %
linearity, 12-bit ADC and the reading's zero and gain errors (the twin's δ, g: it reads
δ + (1 + g)·(b − ξ)); motor encoder counts; current ADC range; BSLS-1 ±20 kg range,
0.03 % precision and 16-bit converter; seeded noise; per-sensor sample delays."""

from __future__ import annotations

import math

import numpy as np
import pytest

from nseca.actuator import HardwareProfile, Plant
from nseca.actuator import kernels as kn
from nseca.control.position import MotorPositionController, gains_for_bandwidth
from nseca.interface import MEASUREMENT
from nseca.sim.engine import simulate

M = MEASUREMENT.index


def _sense(plant: Plant, clean, noise=(0.0, 0.0, 0.0)) -> np.ndarray:
    meas = MEASUREMENT.zeros()
    kn.sense(0.0, np.asarray(clean, dtype=float), plant.sensor_params,
             np.asarray(noise, dtype=float), meas)
    return meas


def _quiet(**changes) -> Plant:
    base = {"spring_sensor.noise": 0.0, "current_sensor.noise": 0.0,
            "tension_sensor.precision": 0.0}
    base.update(changes)
    return Plant(HardwareProfile.default().replace(**base))


def _ksf50_ideal(path) -> tuple[float, float]:
    """The KSF50's zero error δ and gain 1 + g of a profile's ``path`` group: without
    bow, noise and ADC it reads δ + (1 + g)·(b − ξ)."""
    return path.sensor_offset, 1.0 + path.sensor_gain_error


def test_ksf50_linearity_is_0p1_percent_of_full_scale():
    # Noise off, 32-bit ADC (no visible quantization), no zero or gain error (δ = g = 0:
    # the twin's δ is a separate property, test_ksf50_reads_its_zero_and_gain_errors):
    # the reading error over the whole track is the bow, largest at mid-track, equal to
    # linearity·stroke = 50 µm.
    plant = _quiet(**{"spring_sensor.adc_bits": 32, "path.sensor_offset": 0.0,
                      "path.sensor_gain_error": 0.0})
    ks = plant.profile.spring_sensor
    d = np.linspace(-ks.offset, ks.stroke - ks.offset, 2001)
    err = np.array([_sense(plant, (x, 0.0, 0.0, 0.0))[M.spring_deflection] - x for x in d])
    lsb = ks.stroke / (2**32 - 1)
    assert np.max(np.abs(err)) == pytest.approx(ks.linearity * ks.stroke, abs=lsb)
    mid = np.argmin(np.abs(d + ks.offset - ks.stroke / 2))
    assert err[mid] == pytest.approx(ks.linearity * ks.stroke, abs=lsb)
    assert abs(err[0]) <= lsb and abs(err[-1]) <= lsb  # the bow is 0 at the track ends


def test_ksf50_adc_levels_and_stroke_limits():
    # the default (twin) profile: the reading is δ + (1 + g)·x, rounded to an ADC level
    plant = _quiet(**{"spring_sensor.linearity": 0.0})
    ks = plant.profile.spring_sensor
    zero, gain = _ksf50_ideal(plant.profile.path)
    assert zero != 0.0  # the twin's KSF50 zero error is in the reading
    lsb = ks.stroke / (2**ks.adc_bits - 1)  # 12 bits over 50 mm: 12.2 µm
    rng = np.random.default_rng(0)
    # deflections whose wiper stays on the track (no saturation)
    lo, hi = (-ks.offset - zero) / gain, (ks.stroke - ks.offset - zero) / gain
    for x in rng.uniform(max(lo, -ks.offset), min(hi, ks.stroke - ks.offset), 300):
        r = _sense(plant, (x, 0.0, 0.0, 0.0))[M.spring_deflection]
        level = (r + ks.offset) / lsb
        assert abs(level - round(level)) < 1e-6  # a 12-bit level
        assert abs(r - (zero + gain * x)) <= lsb / 2 + 1e-12  # rounding to the nearest level
    # beyond the track ends the wiper saturates: [−offset, stroke − offset]
    assert _sense(plant, (ks.stroke, 0, 0, 0))[M.spring_deflection] == pytest.approx(
        ks.stroke - ks.offset)
    assert _sense(plant, (-0.01, 0, 0, 0))[M.spring_deflection] == pytest.approx(-ks.offset)


def test_ksf50_reads_its_zero_and_gain_errors():
    # δ = 0.3 mm, g = 1 %: without bow and noise, the reading over the track is
    # δ + (1 + g)·(b − ξ) within the 12-bit ADC's half step; the errors are the
    # profile's, not the mounting offset's (that one is subtracted back).
    zero, g = 3e-4, 0.01
    plant = _quiet(**{"spring_sensor.linearity": 0.0, "path.sensor_offset": zero,
                      "path.sensor_gain_error": g})
    ks = plant.profile.spring_sensor
    assert _ksf50_ideal(plant.profile.path) == (zero, 1.0 + g)
    lsb = ks.stroke / (2**ks.adc_bits - 1)
    # deflections whose wiper offset + δ + (1 + g)·x stays on [0, stroke]
    d = np.linspace((-ks.offset - zero) / (1 + g), (ks.stroke - ks.offset - zero) / (1 + g),
                    1001)
    r = np.array([_sense(plant, (x, 0.0, 0.0, 0.0))[M.spring_deflection] for x in d])
    expected = zero + (1.0 + g) * d
    assert np.max(np.abs(r - expected)) <= lsb / 2 + 1e-12
    # the errors are visible: far above the half step (δ = 25 LSB; g·x up to 40 LSB)
    assert np.max(np.abs(r - d)) > 10 * lsb
    assert abs(_sense(plant, (0.0, 0, 0, 0))[M.spring_deflection] - zero) <= lsb / 2 + 1e-12
    # a slack spring (b − ξ = 0) on the default twin reads its δ, not 0
    twin = _quiet(**{"spring_sensor.linearity": 0.0})
    delta = twin.profile.path.sensor_offset
    assert abs(_sense(twin, (0.0, 0, 0, 0))[M.spring_deflection] - delta) <= lsb / 2 + 1e-12


def test_encoder_whole_counts_floor():
    plant = _quiet()
    cpr = plant.profile.encoder.counts_per_rev
    step = 2 * math.pi / cpr
    for theta in np.linspace(-500.0, 500.0, 1001):
        r = _sense(plant, (0.0, theta, 0.0, 0.0))[M.motor_angle]
        assert abs(r / step - round(r / step)) < 1e-6
        assert r <= theta + 1e-12 and theta - r < step  # floor to whole counts


def test_current_sensor_range_and_adc():
    plant = _quiet()
    cs = plant.profile.current_sensor
    lsb = 2 * cs.range / (2**cs.adc_bits - 1)
    for i in np.linspace(-5.0, 5.0, 101):
        r = _sense(plant, (0.0, 0.0, i, 0.0))[M.motor_current]
        assert abs(r - i) <= lsb / 2 + 1e-12
        assert abs(r / lsb - round(r / lsb)) < 1e-6
    # beyond ±range the reading clips (to the ADC level nearest the range)
    assert abs(_sense(plant, (0, 0, 50.0, 0))[M.motor_current] - cs.range) <= lsb / 2
    assert abs(_sense(plant, (0, 0, -50.0, 0))[M.motor_current] + cs.range) <= lsb / 2


def test_bsls1_range_and_converter():
    plant = _quiet()
    ts = plant.profile.tension_sensor
    assert ts.range == pytest.approx(196.133)  # ±20 kg
    lsb = 2 * ts.range / (2**ts.adc_bits - 1)  # 16 bits: 6 mN
    for f in np.linspace(0.0, 190.0, 77):
        r = _sense(plant, (0, 0, 0, f))[M.tension]
        assert abs(r - f) <= lsb / 2 + 1e-12
    # over range: no reading
    assert math.isnan(_sense(plant, (0, 0, 0, 1.01 * ts.range))[M.tension])


def test_seeded_noise_has_the_profile_sigma():
    # Noise draws N(0, 1) per sensor and tick; the reading error's standard deviation is
    # √(σ² + LSB²/12) (noise + uniform rounding). 20 000 samples: ±2 % (3σ of the
    # estimate of a standard deviation is 3/√(2n) = 1.5 %).
    # The KSF50's reading is centred on δ + (1 + g)·x (the twin's zero and gain errors).
    plant = Plant(HardwareProfile.default().replace(**{"spring_sensor.linearity": 0.0}))
    pr = plant.profile
    zero, gain = _ksf50_ideal(pr.path)
    n = 20000
    z = np.random.default_rng(42).standard_normal((n, 3))
    ks, cs, ts = pr.spring_sensor, pr.current_sensor, pr.tension_sensor
    clean = (0.01, 0.0, 0.5, 20.0)
    r = np.array([_sense(plant, clean, z[k]) for k in range(n)])
    ks_lsb = ks.stroke / (2**ks.adc_bits - 1)
    cs_lsb = 2 * cs.range / (2**cs.adc_bits - 1)
    ts_lsb = 2 * ts.range / (2**ts.adc_bits - 1)
    sigma_ts = 0.5 * ts.precision * ts.range  # 0.03 % FS read as the 2σ band: 29 mN
    for col, sig, lsb, x in ((M.spring_deflection, ks.noise, ks_lsb, zero + gain * clean[0]),
                             (M.motor_current, cs.noise, cs_lsb, clean[2]),
                             (M.tension, sigma_ts, ts_lsb, clean[3])):
        assert np.std(r[:, col] - x) == pytest.approx(math.hypot(sig, lsb / math.sqrt(12)),
                                                      rel=0.02), col
        assert abs(np.mean(r[:, col] - x)) < 4 * sig / math.sqrt(n) + lsb / 2
    # the 2σ band of the BSLS-1 reading is its 0.03 % of full scale
    assert 2 * sigma_ts == pytest.approx(0.0003 * 196.133, rel=1e-4)


def test_each_sensor_delays_by_its_sample_count():
    # Exact (noise-free, unquantized) sensors with delays (2, 3, 1, 4) ticks: the reading
    # at tick k is the true value at tick k − d (held at tick 0 before the start).
    delays = {"spring_sensor.delay": 2, "encoder.delay": 3, "current_sensor.delay": 1,
              "tension_sensor.delay": 4}
    plant = Plant().ideal_sensors()
    plant = Plant(plant.profile.replace(**delays), plant.mechanism, plant.friction)
    for name in ("encoder_cpr", "spring_lsb", "current_lsb", "tension_lsb"):
        plant.sensor_params[kn.SENSOR_PARAMS.offset(name)] = 0.0  # exact, as ideal_sensors
    pr = plant.profile
    kp, ki, kd = gains_for_bandwidth(pr.motor_inertia_total, pr.motor.torque_constant, 30.0)
    th0 = plant.initial_state(0.6)[kn.Y.theta]
    ctl = MotorPositionController(kp, ki, kd, dt=1e-3, current_limit=3.0,
                                  reference=th0 - 200.0)
    log = simulate(plant, ctl, 0.2, initial_tension=0.6)
    for meas, true, d in (("meas_spring_deflection", "spring_deflection", 2),
                          ("meas_motor_angle", "theta", 3),
                          ("meas_motor_current", "current", 1),
                          ("meas_tension", "tension", 4)):
        np.testing.assert_allclose(log[meas][d:], log[true][:-d], rtol=0, atol=1e-12,
                                   err_msg=meas)
        np.testing.assert_allclose(log[meas][:d], log[true][0], rtol=0, atol=1e-12)
        assert np.ptp(log[true]) > 0  # the signal moved, so the shift is visible


def test_noise_is_reproducible_per_seed():
    plant = Plant()
    ctl = MotorPositionController(0.2, 0.0, 0.0, dt=1e-3, current_limit=3.0,
                                  reference=plant.initial_state(1.0)[kn.Y.theta])
    a = simulate(plant, ctl, 0.05, initial_tension=1.0, seed=5)
    b = simulate(plant, ctl, 0.05, initial_tension=1.0, seed=5)
    c = simulate(plant, ctl, 0.05, initial_tension=1.0, seed=6)
    for col in ("meas_spring_deflection", "meas_motor_current", "meas_tension"):
        np.testing.assert_array_equal(a[col], b[col])
        assert not np.array_equal(a[col], c[col])
