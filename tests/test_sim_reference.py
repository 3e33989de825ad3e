"""The engine against a high-accuracy reference on the same equations: scipy solve_ivp
(Radau, rtol 1e-10) with the command held piecewise constant per control period, and
the observed convergence order as the RK4 step is halved."""

from __future__ import annotations

import math

import numpy as np

from nseca.actuator import HardwareProfile, Plant
from nseca.actuator import kernels as kn
from nseca.control.position import MotorPositionController, gains_for_bandwidth
from nseca.sim.engine import simulate
from nseca.sim.reference import CurrentReplay, replay_reference, simulate_reference

COLS = ("theta", "omega", "current", "xi")


def _scenario(plant, n_ticks, tension=0.6, step=150.0):
    """A closed-loop position step run (1 kHz) whose current commands are then replayed.
    ``step`` [rad]: 150 rad (4.5 mm of cable) hits the current and voltage limits; 2 rad
    stays linear (no kinks of the right-hand side)."""
    pr = plant.profile
    kp, ki, kd = gains_for_bandwidth(pr.motor_inertia_total, pr.motor.torque_constant, 30.0)
    th0 = plant.initial_state(tension)[kn.Y.theta]
    ref = np.full(n_ticks + 1, th0)
    ref[10:] = th0 - step
    ctl = MotorPositionController(kp, ki, kd, dt=pr.control_period,
                                  current_limit=pr.driver.current_limit, reference=ref)
    log = simulate(plant, ctl, n_ticks * pr.control_period, initial_tension=tension)
    return log, plant.initial_state(tension)


def _errors(plant, i_ref, y0, ref_states, substeps):
    dt = plant.profile.control_period
    log = simulate(plant, CurrentReplay(i_ref, dt), (len(i_ref) - 1) * dt,
                   initial_state=y0, substeps=substeps)
    out = {}
    for c in COLS:
        idx = kn.PLANT_STATE.names.index(c)
        out[c] = np.max(np.abs(log[c] - ref_states[:, idx]))
    tref = np.array([kn.tension_of(y, plant.params, 0.0) for y in ref_states])
    out["tension"] = np.max(np.abs(log["tension"] - tref))
    return out


def test_engine_converges_to_radau_with_order_four_on_smooth_plant():
    # Frictionless plant (no stick–slip kinks), a small step (no current/voltage clamp),
    # ideal sensors: the replayed commands make the runs comparable; RK4 must show order
    # ≈ 4 as h is halved (h = 0.25, 0.125, 0.0625 ms; the default is 1/3 ms). Reference
    # error (rtol 1e-10) is far below the smallest engine error.
    pr = HardwareProfile.default().replace(**{"pulley.coulomb_friction": 0.0})
    plant = Plant(pr, friction=None).ideal_sensors()
    log, y0 = _scenario(plant, 60, step=2.0)
    assert np.max(np.abs(log["voltage"])) < 0.9 * pr.driver.supply_voltage
    ref = replay_reference(plant, log["i_ref"], pr.control_period, y0, rtol=1e-10)
    errs = [_errors(plant, log["i_ref"], y0, ref, n) for n in (4, 8, 16)]
    for c in ("theta", "omega", "tension"):
        e = [x[c] for x in errs]
        orders = [math.log2(e[0] / e[1]), math.log2(e[1] / e[2])]
        assert min(orders) > 3.5, (c, e)  # observed order (theory 4)


def test_engine_matches_radau_on_full_plant_within_tolerance():
    # Full plant (paper friction fit + rod Coulomb) and a large step that saturates the
    # current and the supply voltage: stick–slip and the clamps are kinks of the
    # right-hand side, so the order drops (≈ 2–3 observed), but at the default step the
    # tension agrees within 2e-3 N (0.01 % of the 20 N scale) and converges.
    plant = Plant().ideal_sensors()
    log, y0 = _scenario(plant, 60)
    ref = replay_reference(plant, log["i_ref"], plant.profile.control_period, y0)
    e3 = _errors(plant, log["i_ref"], y0, ref, 3)  # the default step, 1/3 ms
    e6 = _errors(plant, log["i_ref"], y0, ref, 6)
    assert e3["tension"] < 2e-3
    assert e6["tension"] < e3["tension"] / 4  # ≥ 2nd order observed


def test_closed_loop_reference_tracks_engine():
    # The same controller in the loop, plant by Radau, for 0.3 s: a 6 mm cable step that
    # saturates the supply voltage and drives the pulley through stick–slip (full plant,
    # ideal sensors so the loops see the same numbers). Tension within 2e-3 N (0.01 % of
    # the 20 N scale) at the default step, and it converges as the step is halved.
    plant = Plant().ideal_sensors()
    pr = plant.profile
    kp, ki, kd = gains_for_bandwidth(pr.motor_inertia_total, pr.motor.torque_constant, 30.0)
    th0 = plant.initial_state(0.6)[kn.Y.theta]
    ref = np.full(301, th0)
    ref[20:] = th0 - 6e-3 * pr.reducer.ratio / pr.wheel.radius
    ctl = MotorPositionController(kp, ki, kd, dt=pr.control_period, current_limit=3.0,
                                  reference=ref)
    b = simulate_reference(plant, ctl, 0.3, initial_tension=0.6)
    assert b.meta["integrator"].startswith("solve_ivp Radau")
    errs = []
    for n in (3, 6):
        a = simulate(plant, ctl, 0.3, initial_tension=0.6, substeps=n)
        errs.append(np.max(np.abs(a["tension"] - b["tension"])))
    assert np.max(np.abs(a["voltage"])) == pr.driver.supply_voltage  # the clamp was hit
    assert a["tension"].max() > 8.0
    assert errs[0] < 2e-3
    assert errs[1] < errs[0] / 4  # ≥ 2nd order through the kinks (≈ 3.8 observed)
