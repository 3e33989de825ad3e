"""The actuator plant: static curve, slack cable, stability estimate and bad inputs."""

from __future__ import annotations

import numpy as np
import pytest

from nseca.actuator import (
    ExternalForce,
    FixedEnd,
    HardwareProfile,
    MassSpringLoad,
    Plant,
    PrescribedEnd,
)
from nseca.actuator import kernels as kn
from nseca.control.position import MotorPositionController, gains_for_bandwidth
from nseca.errors import ParameterError
from nseca.sim.engine import simulate

FRICTIONLESS = HardwareProfile.default().replace(**{"pulley.coulomb_friction": 0.0})


def _hold_controller(plant: Plant, theta: float | np.ndarray, bandwidth: float = 30.0):
    pr = plant.profile
    kp, ki, kd = gains_for_bandwidth(pr.motor_inertia_total, pr.motor.torque_constant,
                                     bandwidth)
    return MotorPositionController(kp, ki, kd, dt=pr.control_period,
                                   current_limit=pr.driver.current_limit, reference=theta)


def test_slow_pull_with_motor_held_reproduces_static_curve():
    # Motor held by its position loop (encoder steps move the cable by 4.7e-8 m, i.e.
    # < 0.01 N), frictionless plant, the end pulled slowly (1.5 mm/s) to 90 % of the
    # stroke (97 %): the end force must follow F_c(Δl) of the mechanism in series with the cable,
    # F = F_c(Δl) with Δl = x − F/k_c, within 0.1 % of the peak tension
    # (docs/conventions.md, "Tolerances"; the guide-rod damping adds c_p·ξ'/C ≈ 0.02 N).
    base = Plant(FRICTIONLESS, friction=None)
    m = base.mechanism
    x_max = 0.97 * m.stroke
    duration = x_max / 1.5e-3
    t = np.linspace(0.0, duration, 201)
    plant = base.with_load(PrescribedEnd((t, x_max * t / duration)))
    log = simulate(plant, _hold_controller(plant, 0.0), duration, initial_tension=0.0)
    f = log["tension"]
    dl = log["x_end"] - f / plant.profile.cable.stiffness
    ok = dl < m.stroke
    expected = m.tension_from_extension(np.clip(dl[ok], 0.0, m.stroke))
    err = np.abs(f[ok] - expected)
    assert err.max() < 1e-3 * m.peak_tension
    assert f.max() > 0.45 * m.peak_tension  # the test covered the stiff part of the curve


def test_slow_pull_with_friction_follows_eq21_loading_branch():
    # With the paper's friction fit and the rod's Coulomb friction, the loading branch is
    # F = compensate(F_c(ξ)) + F_rod/C (Eq. 21 + rod), up to the damping term.
    base = Plant()
    m = base.mechanism
    duration = 10.0
    t = np.linspace(0.0, duration, 101)
    plant = base.with_load(PrescribedEnd((t, 0.02 * t / duration)))
    log = simulate(plant, _hold_controller(plant, 0.0), duration)
    xi = log["xi"]
    f = log["tension"]
    cs = m.cos_alpha(np.clip(xi, 0, m.b)) + m.cos_beta(np.clip(xi, 0, m.b))
    fr = plant.friction  # the true friction: β × the paper fit
    sel = (f > 3.0) & (log["t"] > 1.0)
    c_p = plant.profile.pulley.damping
    f_rod = plant.profile.pulley.coulomb_friction
    spring_side = log["spring_tension"][sel] + (f_rod + c_p * np.abs(
        np.gradient(xi, log["t"]))[sel]) / cs[sel]
    predicted = fr.compensate(spring_side)
    # tolerance 0.02 N: damping estimated from the logged ξ' and ∂ΔT/∂F coupling
    assert np.max(np.abs(predicted - f[sel])) < 0.02
    assert np.all(np.diff(log["d_pulley"]) >= -1e-15)  # friction only dissipates


def test_slack_and_taut_again_without_blow_up():
    # From 5 N, the position loop pays out 20 mm of cable (more than the spring's
    # 4.3 mm extension at 5 N: the cable goes slack), holds, then reels in 25 mm.
    plant = Plant()
    y0 = plant.initial_state(5.0)
    th0 = y0[kn.Y.theta]
    per_mm = plant.profile.reducer.ratio / plant.profile.wheel.radius / 1000.0
    ref = np.full(3001, th0)
    ref[200:] = th0 + 20 * per_mm
    ref[1500:] = th0 - 5 * per_mm
    log = simulate(plant, _hold_controller(plant, ref), 3.0, initial_tension=5.0)
    f = log["tension"]
    assert np.all(np.isfinite(np.column_stack([log[c] for c in log.names])))
    assert f.min() == 0.0 and np.all(f >= 0.0)
    slack = (log["t"] > 1.0) & (log["t"] < 1.5)
    assert np.all(f[slack] == 0.0) and np.all(log["cable_stretch"][slack] < 0)
    # spring back at rest while slack: ξ = b up to the rod friction's hold k(b − ξ) ≤ F_rod
    assert np.all(log["spring_deflection"][slack] <= 0.3 / 4250 * (1 + 1e-6))
    assert f[-1] > 5.0  # taut again, beyond the start
    eb = log.energy_balance()
    assert abs(eb["relative_residual"]) < 1e-3


def test_fastest_mode_estimate_bounds_the_jacobian():
    # The stability check uses analytic upper estimates of |λ|; the finite-difference
    # Jacobian's eigenvalues at sampled states must not exceed them.
    plant = Plant(load=MassSpringLoad(mass=0.2, stiffness=500.0))
    p = plant.params
    bound = plant.fastest_modes()[0].rate
    rng = np.random.default_rng(0)
    worst = 0.0
    for tension in (0.0, 0.5, 5.0, 20.0, 100.0, 170.0):
        for omega, dxi in ((0.0, 0.0), (3.0, 0.0), (300.0, 0.0), (0.0, 2e-4), (0.0, -2e-4)):
            y = plant.initial_state(tension)
            y[kn.Y.omega] = omega
            y[kn.Y.current] += rng.normal(0, 0.1)
            y[kn.Y.xi] += dxi  # off the stick band: the pulley slides (relaxation mode)
            f0 = np.zeros(kn.PLANT_STATE.size)
            kn.rhs(y, p, 0.1, 0.0, 0.0, 0.0, f0)
            jac = np.zeros((7, 7))
            for j in range(7):
                h = 1e-7 * max(1.0, abs(y[j]))
                yp = y.copy()
                yp[j] += h
                fp = np.zeros(kn.PLANT_STATE.size)
                kn.rhs(yp, p, 0.1, 0.0, 0.0, 0.0, fp)
                jac[:, j] = (fp[:7] - f0[:7]) / h
            worst = max(worst, np.abs(np.linalg.eigvals(jac)).max())
    assert worst <= bound
    assert worst > 0.3 * bound  # and the estimate is not absurdly loose


def test_step_too_large_is_rejected_before_running():
    plant = Plant()
    with pytest.raises(ParameterError) as exc:
        simulate(plant, _hold_controller(plant, 0.0), 0.01, substeps=1)
    msg = str(exc.value)
    assert "dt_plant" in msg and "0.001" in msg and "limiting plant mode" in msg


def test_trajectory_leaving_the_stroke_is_rejected():
    t = np.linspace(0, 1, 11)
    plant = Plant(load=PrescribedEnd((t, 0.3 * t)))  # 0.3 m > rig.end_travel_max 0.1 m
    with pytest.raises(ParameterError) as exc:
        simulate(plant, _hold_controller(plant, 0.0), 1.0)
    assert "load.trajectory" in str(exc.value) and "0.3" in str(exc.value)


def test_trajectory_leaving_the_stroke_is_rejected_by_the_actuator_too():
    # The hardware-style loop (SimulatedActuator) refuses it on construction as well.
    from nseca.actuator import SimulatedActuator

    t = np.linspace(0, 2, 21)
    plant = Plant(load=PrescribedEnd((t, -0.06 * t)))  # reaches −0.12 m < −0.1 m
    with pytest.raises(ParameterError, match=r"load\.trajectory.*-0\.12"):
        SimulatedActuator(plant, duration_hint=2.0)
    SimulatedActuator(plant, duration_hint=1.0)  # within travel for its first second


def test_trajectory_too_short_is_rejected():
    t = np.linspace(0, 0.5, 11)
    plant = Plant(load=PrescribedEnd((t, 0.01 * t)))
    with pytest.raises(ParameterError, match=r"trajectory\.t"):
        simulate(plant, _hold_controller(plant, 0.0), 1.0)


@pytest.mark.parametrize(("kwargs", "field"), [
    ({"mass": 0.0}, "mass"), ({"mass": 1.0, "stiffness": -1.0}, "stiffness"),
    ({"mass": 1.0, "force": "x"}, "force"),
    ({"mass": 1.0, "rest_position": "0.1"}, "rest_position"),
    ({"mass": 1.0, "start_position": float("nan")}, "start_position"),
])
def test_bad_loads(kwargs, field):
    with pytest.raises(ParameterError, match=field):
        MassSpringLoad(**kwargs)


def test_bad_fixed_end():
    for bad in ("0.1", float("inf"), True):
        with pytest.raises(ParameterError, match=r"FixedEnd\.position"):
            FixedEnd(bad)


def test_bad_plant_inputs():
    with pytest.raises(ParameterError, match="friction"):
        Plant(friction="none")
    with pytest.raises(ParameterError, match="tension"):
        Plant().initial_state(1e4)
    with pytest.raises(ParameterError, match="resistance"):
        Plant(HardwareProfile.default().replace(**{"motor.resistance": 0.0}))


def test_external_force_load_hangs_at_equilibrium():
    # A 10 N external pull on a 50 g end with damping, motor held: the end settles where
    # the tension equals 10 N.
    plant = Plant(FRICTIONLESS, friction=None, load=ExternalForce(force=10.0, damping=5.0))
    log = simulate(plant, _hold_controller(plant, 0.0), 2.0)
    assert log["tension"][-1] == pytest.approx(10.0, abs=0.02)  # damping·v ≈ 0 at rest
    fixed = Plant(load=FixedEnd(0.01))
    assert fixed.load.initial_position() == 0.01


def test_callable_and_sampled_trajectories_agree():
    # The same arm motion given as a callable (with its analytic velocity) and as samples
    # (cubic spline): the runs agree to the spline's interpolation error (≈ 1e-9 m → 1e-4 N).
    def x(t):
        return 0.003 * np.sin(2 * np.pi * t)

    def v(t):
        return 0.006 * np.pi * np.cos(2 * np.pi * t)

    t = np.linspace(0.0, 1.0, 401)
    a = Plant(load=PrescribedEnd(x, velocity=v))
    b = Plant(load=PrescribedEnd((t, x(t))))
    la = simulate(a, _hold_controller(a, 0.0), 1.0, initial_tension=2.0)
    lb = simulate(b, _hold_controller(b, 0.0), 1.0, initial_tension=2.0)
    assert np.max(np.abs(la["tension"] - lb["tension"])) < 1e-3
    assert np.max(np.abs(la["x_end"] - x(la["t"]))) < 1e-15
    assert abs(la.energy_balance()["output"]) > 0  # the moving end exchanged work
