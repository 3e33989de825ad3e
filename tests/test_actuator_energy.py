"""Energy bookkeeping of the plant, checked independently of the engine's own books.

The engine integrates the power terms (u_a·i, −F·v_end, R·i², frictions) as extra
states and ``stored`` comes from the kernels. Here the stored energy is recomputed in
NumPy from the profile and the mechanism's closed forms (Eq. 14), so that

* pointwise, the continuous-time identity P_in = P_out + ΣP_loss + dE/dt must hold
  with dE/dt taken as the directional derivative of that independent E along the
  kernel's state derivative (Eq. 17, 18, 22, 23 and the pulley balance): a sign error
  in the back-EMF, the motor torque, the cable kinematics or the pulley force would
  break it;
* over closed-loop runs, input − output − losses − ΔE_independent closes within 0.1 %
  of the input (docs/conventions.md, "Tolerances"), and the work on the load agrees with
  the trapezoid of the logged −F·v_end.
"""

from __future__ import annotations

import numpy as np
import pytest

from nseca.actuator import MassSpringLoad, Plant, PrescribedEnd
from nseca.actuator import kernels as kn
from nseca.control.position import MotorPositionController, gains_for_bandwidth
from nseca.sim.engine import simulate

LOSSES = ("d_copper", "d_motor", "d_gear", "d_pulley")


def stored_energy_np(plant: Plant, theta, omega, current, xi, x_end):
    """½L i² + ½J ω² + ½k_c e₊² + ½k(b − ξ)² + ½k_stop ξ₋² [J] from the profile and
    Eq. 14 (written out here, not the kernels' copy); arrays or scalars."""
    pr, m = plant.profile, plant.mechanism
    a, b, c = m.a, m.b, m.c
    dl = np.hypot(a, b) + np.hypot(a, b + c) - np.hypot(a, xi) - np.hypot(a, xi + c)
    e = x_end - dl - pr.wheel.radius / pr.reducer.ratio * theta  # Eq. 18, elastic cable
    return (0.5 * pr.motor.inductance * current**2 + 0.5 * pr.motor_inertia_total * omega**2
            + 0.5 * pr.cable.stiffness * np.maximum(e, 0.0)**2 + 0.5 * m.k * (b - xi)**2
            + 0.5 * pr.pulley.stop_stiffness * np.maximum(-xi, 0.0)**2)


@pytest.mark.parametrize("load", [None, MassSpringLoad(mass=0.2, stiffness=300.0,
                                                       damping=1.0, force=5.0)])
def test_pointwise_power_balance_with_independent_stored_energy(load):
    plant = Plant(load=load)
    p = plant.params
    rng = np.random.default_rng(3)
    worst = 0.0
    for _ in range(400):
        y = plant.initial_state(rng.uniform(0.0, 60.0))
        y[kn.Y.omega] = rng.normal(0.0, 300.0)
        y[kn.Y.current] += rng.normal(0.0, 1.0)
        y[kn.Y.drv_int] += rng.normal(0.0, 1e-3)
        y[kn.Y.xi] += rng.normal(0.0, 3e-4)  # off the static balance: the pulley slides
        if load is not None:
            y[kn.Y.v_end] = rng.normal(0.0, 0.05)
        if rng.random() < 0.2:  # some states with a slack cable
            y[kn.Y.theta] += 300.0
        x_end, v_end = rng.normal(0.0, 1e-3), rng.normal(0.0, 0.02)
        dy = np.zeros(kn.PLANT_STATE.size)
        enabled = 1.0 if rng.random() < 0.8 else 0.0  # some with the bridge released
        kn.rhs(y, p, rng.uniform(-3.0, 3.0), x_end, v_end, 0.0, dy, enabled)
        if load is not None:  # dynamic load: the end is a state
            x_end, v_end = y[kn.Y.x_end], y[kn.Y.v_end]

        def energy(s, y=y, dy=dy, x_end=x_end, v_end=v_end):
            z = y + s * dy
            return stored_energy_np(plant, z[kn.Y.theta], z[kn.Y.omega], z[kn.Y.current],
                                    z[kn.Y.xi], x_end + s * v_end)

        h = 1e-7
        de = (energy(h) - energy(-h)) / (2 * h)
        losses = [dy[kn.PLANT_STATE.names.index(c)] for c in LOSSES]
        assert min(losses) >= 0.0  # every loss only dissipates (second law)
        resid = dy[kn.Y.e_in] - dy[kn.Y.w_out] - sum(losses) - de
        scale = abs(dy[kn.Y.e_in]) + abs(dy[kn.Y.w_out]) + sum(losses) + abs(de)
        worst = max(worst, abs(resid) / scale)
    # central difference error O(h²·E''') and rounding: ≈ 1e-8 observed; 1e-6 leaves
    # room while any wrong sign or factor gives O(1)
    assert worst < 1e-6


def _position_ctl(plant, ref):
    pr = plant.profile
    kp, ki, kd = gains_for_bandwidth(pr.motor_inertia_total, pr.motor.torque_constant, 30.0)
    return MotorPositionController(kp, ki, kd, dt=pr.control_period,
                                   current_limit=pr.driver.current_limit, reference=ref)


def test_closed_loop_balance_with_independent_stored_energy_and_work():
    # Position steps (9 mm then 3 mm of cable) against an end moving as a sine: energy
    # flows both ways. Stored energy recomputed from the logged state (NumPy, Eq. 14).
    t = np.linspace(0.0, 3.0, 301)
    plant = Plant(load=PrescribedEnd((t, 0.004 * np.sin(2 * np.pi * 0.7 * t))))
    pr = plant.profile
    th0 = plant.initial_state(2.0)[kn.Y.theta]
    per_mm = pr.reducer.ratio / pr.wheel.radius / 1000.0
    ref = np.full(3001, th0)
    ref[100:] = th0 - 9 * per_mm
    ref[1500:] = th0 - 3 * per_mm
    log = simulate(plant, _position_ctl(plant, ref), 3.0, initial_tension=2.0)
    e = stored_energy_np(plant, log["theta"], log["omega"], log["current"], log["xi"],
                         log["x_end"])
    np.testing.assert_allclose(log["stored"], e, rtol=1e-12, atol=1e-15)  # same formula
    e_in = log["e_in"][-1] - log["e_in"][0]
    out = log["w_out"][-1] - log["w_out"][0]
    loss = sum(log[c][-1] - log[c][0] for c in LOSSES)
    assert e_in > 0.5 and out < 0 and loss > 0  # a real flow, the load did work too
    # 0.1 % of the input (docs/conventions.md, "Tolerances")
    assert abs(e_in - out - loss - (e[-1] - e[0])) < 1e-3 * e_in
    # work on the load: trapezoid of the logged −F·v_end (smooth, 1 kHz samples of a
    # 0.7 Hz motion; tension rate ≤ 40 N/s → O(dt²) error ≈ 1e-6 J): 1e-4 relative
    p_out = -log["tension"] * log["v_end"]
    trap = float(np.sum(0.5 * (p_out[1:] + p_out[:-1]) * np.diff(log.t)))
    assert trap == pytest.approx(out, rel=1e-4)
    for c in LOSSES:  # losses never decrease
        assert np.all(np.diff(log[c]) >= -1e-15), c


def test_fast_excursion_to_slack_and_back_closes_the_balance():
    # The end snaps 20 mm inward in 10 ms (C² quintic, peak 3.75 m/s) from 30 N: the cable
    # goes slack (spring springs back), then 0.4 s later it is pulled out again. Energy
    # mostly comes from the load here, so the balance is judged against the flow
    # (input + work by the load): 0.15 % at the default step (0.10 % with nseca's first
    # plant; the twin's spring is 15 % stiffer, its snap-back faster), converging as h
    # shrinks.
    def s(x):
        u = np.clip(x, 0.0, 1.0)
        return u**3 * (10 - 15 * u + 6 * u * u)

    def ds(x):
        u = np.clip(x, 0.0, 1.0)
        return 30 * u * u * (1 - u) ** 2

    T = 0.01
    plant = Plant(load=PrescribedEnd(
        lambda t: -0.02 * (s((t - 0.1) / T) - s((t - 0.5) / T)),
        velocity=lambda t: -0.02 * (ds((t - 0.1) / T) - ds((t - 0.5) / T)) / T))
    th0 = plant.initial_state(30.0)[kn.Y.theta]
    res = []
    for n in (3, 6):
        log = simulate(plant, _position_ctl(plant, th0), 1.0, initial_tension=30.0, substeps=n)
        f = log["tension"]
        assert np.all(np.isfinite(np.column_stack([log[c] for c in log.names])))
        assert np.all(f >= 0.0) and np.any(f == 0.0)  # went slack, never pushed
        assert f[-1] > 30.0  # taut again (on the friction's loading branch)
        eb = log.energy_balance()
        assert eb["flow"] == abs(eb["input"]) + abs(eb["output"])
        assert eb["input"] < 0.01 * eb["flow"]  # the load drove this run
        assert abs(eb["relative_to_flow"]) < 1.5e-3
        res.append(abs(eb["residual"]))
    assert res[1] < res[0] / 4  # converges (≥ 2nd order observed through the kinks)
