"""Batch mode: many variants over two processes, deterministic per variant seed."""

from __future__ import annotations

import numpy as np
import pytest

from nseca.actuator import HardwareProfile, Plant
from nseca.actuator import kernels as kn
from nseca.control.position import MotorPositionController, gains_for_bandwidth
from nseca.errors import ParameterError
from nseca.sim.batch import VariantError, perturbed_profiles, run_batch, variant_seeds
from nseca.sim.engine import simulate


def _job(profile: HardwareProfile, seed: int) -> tuple[float, float]:
    plant = Plant(profile)
    kp, ki, kd = gains_for_bandwidth(profile.motor_inertia_total,
                                     profile.motor.torque_constant, 30.0)
    th0 = plant.initial_state(0.6)[kn.Y.theta]
    ctl = MotorPositionController(kp, ki, kd, dt=1e-3, current_limit=3.0,
                                  reference=th0 - 200.0)
    log = simulate(plant, ctl, 0.3, initial_tension=0.6, seed=seed)
    return float(log["tension"][-1]), float(log["meas_spring_deflection"][-1])


def _fail(v: int, seed: int) -> int:
    if v == 2:
        raise ParameterError("x", v, "not 2")
    return v


def test_batch_is_deterministic_and_order_preserving():
    profiles = perturbed_profiles(HardwareProfile.default(),
                                  {"motor.resistance": 0.1, "cable.stiffness": 0.1}, 4, seed=5)
    assert len({p.motor.resistance for p in profiles}) == 4
    two = run_batch(_job, profiles, workers=2, seed=11, progress=False)
    one = run_batch(_job, profiles, workers=1, seed=11, progress=False)
    assert two == one  # same per-variant seeds whatever the worker count
    # the spread in cable stiffness shows up in the result; the noise seed differs per variant
    assert len({r[0] for r in one}) == 4
    assert variant_seeds(11, 4) == variant_seeds(11, 4)
    assert len(set(variant_seeds(11, 4))) == 4


def test_batch_errors_name_the_variant():
    with pytest.raises(VariantError, match="variant 2"):
        run_batch(_fail, [0, 1, 2, 3], workers=2, progress=False)
    with pytest.raises(ParameterError, match="workers"):
        run_batch(_fail, [0], workers=0)
    with pytest.raises(ParameterError, match=r"motor\.nothing"):
        perturbed_profiles(HardwareProfile.default(), {"motor.nothing": 0.1}, 2)
    assert np.isfinite(run_batch(_fail, [5], workers=1)[0])


def test_perturbed_integer_fields_stay_integers():
    # a spread on encoder counts (4000 ± 10 %) gives whole counts, not a ParameterError
    profs = perturbed_profiles(HardwareProfile.default(), {"encoder.counts_per_rev": 0.1}, 20,
                               seed=3)
    counts = [p.encoder.counts_per_rev for p in profs]
    assert all(isinstance(c, int) for c in counts) and len(set(counts)) > 10
    assert min(counts) >= 2800 and max(counts) <= 5200  # ±3σ cut
