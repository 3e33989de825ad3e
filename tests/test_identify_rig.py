"""Rig identification (issue 12 item 3): the ``identify-rig`` protocol
(nseca.sim.experiments.identify_rig) on synthetic rigs off nominal by datasheet
tolerances, and the fits (nseca.identify.rig) recovering them; NaN samples, missing
phases and too few levels; the script's validation."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from nseca.actuator import Plant
from nseca.errors import ParameterError
from nseca.hardware import HardwareProfile
from nseca.identify.rig import NOT_IDENTIFIABLE, identify_rig
from nseca.io.jsonout import to_jsonable
from nseca.mechanism import PulleyFriction, TriangularSpringMechanism
from nseca.sim.experiments.identify_rig import (
    PHASES,
    SCRIPT_TAIL,
    Nominal,
    RigScript,
    Segment,
    plant_truth,
    run_identify_rig,
    run_phases,
)
from nseca.sim.runlog import RunLog

NOMINAL = HardwareProfile.default()
DESIGN = TriangularSpringMechanism.paper_group7()
NOM = Nominal(NOMINAL, DESIGN)

#: Targets per quantity: (kind, tolerance): "rel" relative to the true value, "abs" absolute.
TARGETS = {
    "torque_constant": ("rel", 0.02),
    "efficiency": ("abs", 0.02),
    "efficiency_winding_in": ("abs", 0.02),
    "efficiency_paying_out": ("abs", 0.03),
    "coulomb_friction": ("rel", 0.10),
    "viscous_friction": ("rel", 0.30),
    "inertia": ("rel", 0.10),
    "cable_stiffness": ("rel", 0.10),
    "dissipative_share": ("abs", 0.05),
    "spring_rate_error": ("abs", 0.01),  # the spring rate (1 + e)·k within 1 %
    "rod_friction": ("abs", 0.05),
    "sensor_offset": ("abs", 2e-5),
}


def off_nominal(sign: float, beta: float, offset: float = 0.0) -> Plant:
    """A rig off the nominal profile by the datasheet tolerances, all at one end of their
    range (``sign`` = +1 or −1): k_t ±10 %, R ∓10 %, J ±20 %, τ_c ∓30 %, b ±30 %,
    η ∓0.05, cable stiffness ∓20 %; the spring rate +15 %, the dissipative share ``beta``,
    a KSF50 zero error ``offset`` [m]."""
    m, r, w = NOMINAL.motor, NOMINAL.reducer, NOMINAL.wheel
    prof = NOMINAL.replace(**{
        "motor.torque_constant": m.torque_constant * (1 + 0.10 * sign),
        "motor.resistance": m.resistance * (1 - 0.10 * sign),
        "motor.rotor_inertia": m.rotor_inertia * (1 + 0.20 * sign),
        "reducer.inertia": r.inertia * (1 + 0.20 * sign),
        "wheel.inertia": w.inertia * (1 + 0.20 * sign),
        "motor.coulomb_friction": m.coulomb_friction * (1 - 0.30 * sign),
        "motor.viscous_friction": m.viscous_friction * (1 + 0.30 * sign),
        "reducer.efficiency": r.efficiency - 0.05 * sign,
        "cable.stiffness": NOMINAL.cable.stiffness * (1 - 0.20 * sign)})
    if hasattr(prof, "path"):  # the twin's cable path (profile.path)
        prof = prof.replace(**{"path.spring_rate_error": 0.15, "path.dissipative_share": beta,
                               "path.sensor_offset": offset, "path.sensor_gain_error": 0.0})
        return Plant(prof, DESIGN, PulleyFriction.paper())
    f = PulleyFriction.paper()
    return Plant(prof, dataclasses.replace(DESIGN, k=DESIGN.k * 1.15),
                 PulleyFriction(beta * f.u, f.v, beta * f.w))


RIGS = {"A: +tolerances, beta 0.15": (1.0, 0.15, 0.0),
        "B: -tolerances, beta 0.6, KSF50 zero +0.2 mm": (-1.0, 0.6, 2e-4)}


@pytest.fixture(scope="module", params=list(RIGS))
def rig(request):
    plant = off_nominal(*RIGS[request.param])
    logs = run_phases(plant, nominal=NOM, seed=3)
    return plant, logs


def _check(ident, truth, skip=()):
    bad = []
    for name, (kind, tol) in TARGETS.items():
        if name in skip:
            continue
        est = getattr(ident, name)
        assert est.identified, (name, est.reason)
        err = est.value - truth[name]
        if kind == "rel":
            err /= truth[name]
        if not abs(err) <= tol:
            bad.append(f"{name}: {est.value:.6g} vs true {truth[name]:.6g} ({kind} error "
                       f"{err:.3g} > {tol})")
        assert est.stderr is not None and est.stderr >= 0
    assert not bad, "\n".join(bad)


def test_recovers_an_off_nominal_rig_within_its_targets(rig):
    plant, logs = rig
    assert [log.meta["phase"] for log in logs] == list(PHASES)
    duration = sum(float(log.t[-1]) for log in logs)
    assert duration <= 60.0
    ident = identify_rig(logs, NOMINAL, DESIGN)
    truth = plant_truth(plant, NOM)
    skip = () if hasattr(plant.profile, "path") else ("sensor_offset",)
    _check(ident, truth, skip)
    # the paper's reducer model ties the two directions: η_out = 2 − 1/η_in
    eta = ident.efficiency_winding_in.value
    assert ident.efficiency_paying_out.value == pytest.approx(2 - 1 / eta, abs=1e-9)
    # the identified pulley friction is β × the reference fit
    pf = ident.pulley_friction
    assert pf.u == pytest.approx(ident.dissipative_share.value * PulleyFriction.paper().u)
    d = to_jsonable(ident)
    json.dumps(d, allow_nan=False)
    assert d["torque_constant"]["value"] == ident.torque_constant.value
    assert d["torque_constant"]["interval_95"][0] < d["torque_constant"]["value"]


def test_the_identified_values_update_a_profile(rig):
    _, logs = rig
    ident = identify_rig(logs, NOMINAL, DESIGN)
    changes = ident.profile_changes()
    assert changes["motor.torque_constant"] == ident.torque_constant.value
    if hasattr(NOMINAL, "path"):
        NOMINAL.replace(**changes)  # every key is a profile key, every value in range
    else:
        NOMINAL.replace(**{k: v for k, v in changes.items() if not k.startswith("path.")})


def _with_nans(log: RunLog, rng: np.random.Generator) -> RunLog:
    """A copy with 2 % of the rows NaN in a random sensor or the command, and one 50 ms
    gap of every sensor."""
    cols = {k: v.copy() for k, v in log.columns.items()}
    n = len(log)
    for name in ("meas_motor_angle", "meas_tension", "meas_spring_deflection",
                 "meas_motor_current", "i_ref"):
        rows = rng.choice(n, size=n // 250, replace=False)
        cols[name][rows] = np.nan
    k = n // 2
    for name in ("meas_motor_angle", "meas_tension", "meas_spring_deflection",
                 "meas_motor_current"):
        cols[name][k:k + 50] = np.nan
    return RunLog(cols, log.meta)


def test_nan_samples_are_dropped(rig):
    plant, logs = rig
    rng = np.random.default_rng(7)
    ident = identify_rig([_with_nans(log, rng) for log in logs], NOMINAL, DESIGN)
    skip = () if hasattr(plant.profile, "path") else ("sensor_offset",)
    _check(ident, plant_truth(plant, NOM), skip)
    assert ident.fits["motor_samples"] < identify_rig(logs, NOMINAL, DESIGN).fits[
        "motor_samples"]


@pytest.fixture(scope="module")
def twin_logs():
    """The protocol on the nominal profile's own plant (logs reused below)."""
    return run_phases(Plant(NOMINAL, DESIGN), nominal=NOM)


def _by_phase(logs, *phases):
    return [log for log in logs if log.meta["phase"] in phases]


def test_a_missing_phase_is_not_identifiable(twin_logs):
    no_taut = identify_rig(_by_phase(twin_logs, "free-run", "stick", "staircase"),
                           NOMINAL, DESIGN)
    for name in ("torque_constant", "efficiency", "efficiency_winding_in",
                 "efficiency_paying_out"):
        est = getattr(no_taut, name)
        assert not est.identified and "taut-ramps" in est.reason
        assert est.to_dict()["value"].startswith(f"{NOT_IDENTIFIABLE}: no taut-ramps log")
    # the free run still gives the friction and J (in torque units with the nominal k_t)
    assert no_taut.coulomb_friction.identified and "nominal k_t" in no_taut.inertia.note
    assert no_taut.coulomb_friction.value == pytest.approx(
        NOMINAL.motor.coulomb_friction, rel=0.02)
    assert no_taut.cable_stiffness.identified and no_taut.dissipative_share.identified

    no_free = identify_rig(_by_phase(twin_logs, "taut-ramps", "stick", "staircase"),
                           NOMINAL, DESIGN)
    assert not no_free.inertia.identified and "free-run" in no_free.inertia.reason
    assert no_free.torque_constant.value == pytest.approx(
        NOMINAL.motor.torque_constant, rel=0.02)

    only_motor = identify_rig(_by_phase(twin_logs, "free-run", "taut-ramps"), NOMINAL, DESIGN)
    assert "no stick log" in only_motor.cable_stiffness.reason
    for name in ("spring_rate_error", "dissipative_share", "rod_friction", "sensor_offset"):
        assert "no staircase log" in getattr(only_motor, name).reason
    d = only_motor.to_dict()
    assert d["dissipative_share"]["value"].startswith(NOT_IDENTIFIABLE)
    assert d["pulley_friction"] is None
    json.dumps(to_jsonable(d), allow_nan=False)
    assert math.isnan(only_motor.values()["cable_stiffness"])
    assert "cable.stiffness" not in only_motor.profile_changes()


def test_too_few_levels_and_no_motion(twin_logs):
    stair = _by_phase(twin_logs, "staircase")[0]
    few = RunLog(stair.columns, {**stair.meta, "windows": stair.meta["windows"][:3]})
    ident = identify_rig([few], NOMINAL, DESIGN)
    assert not ident.dissipative_share.identified
    assert "too few held levels" in ident.dissipative_share.reason
    free = _by_phase(twin_logs, "free-run")[0]
    still = RunLog({k: v[:250] for k, v in free.columns.items()}, free.meta)  # before breakaway
    ident = identify_rig([still], NOMINAL, DESIGN)
    for name in ("inertia", "coulomb_friction", "viscous_friction"):
        est = getattr(ident, name)
        assert not est.identified and "hardly turned" in est.reason, (name, est.reason)
    stick = _by_phase(twin_logs, "stick")[0]
    flat = RunLog({**stick.columns, "meas_motor_angle": np.zeros(len(stick))}, stick.meta)
    assert not identify_rig([flat], NOMINAL, DESIGN).cable_stiffness.identified


def test_the_reference_shape_scales_the_share(twin_logs):
    stair = _by_phase(twin_logs, "staircase")
    f = PulleyFriction.paper()
    one = identify_rig(stair, NOMINAL, DESIGN).dissipative_share.value
    half = identify_rig(stair, NOMINAL, DESIGN,
                        reference_friction=PulleyFriction(2 * f.u, f.v, 2 * f.w)
                        ).dissipative_share.value
    assert half == pytest.approx(one / 2, rel=0.02)


def test_bad_logs_name_the_log_and_the_field(twin_logs):
    log = twin_logs[0]
    with pytest.raises(ParameterError, match=r"logs\[1\].meta\['phase'\]"):
        identify_rig([log, RunLog(log.columns, {})], NOMINAL, DESIGN)
    cols = {k: v for k, v in log.columns.items() if k != "meas_tension"}
    with pytest.raises(ParameterError, match="meas_tension"):
        identify_rig([RunLog(cols, log.meta)], NOMINAL, DESIGN)
    with pytest.raises(ParameterError, match="profile_nominal"):
        identify_rig([log], None, DESIGN)


def test_the_experiment_on_a_setup():
    from nseca.sim.experiments.registry import PROTOCOLS, REGISTRY
    from nseca.sim.experiments.setup import ExperimentSetup

    assert "identify-rig" in PROTOCOLS and "identify-rig" not in REGISTRY
    res = PROTOCOLS.run("identify-rig", ExperimentSetup(seed=1))
    assert res.duration_s <= 60.0 and res.wall_time_s > 0
    assert list(res.metrics) == list(PROTOCOLS["identify-rig"].metric_names)
    d = to_jsonable(res)
    json.dumps(d, allow_nan=False)
    assert set(d["phase_durations_s"]) == set(PHASES)
    errors = res.errors()
    assert abs(errors["torque_constant"]) < 0.02 * res.truth["torque_constant"]
    assert abs(errors["dissipative_share"]) < 0.05
    assert abs(errors["spring_rate_error"]) < 0.01
    assert "simulated truth" in res.format()


def test_run_identify_rig_on_a_plant_defaults_to_its_own_profile():
    res = run_identify_rig(Plant(NOMINAL, DESIGN), seed=2)
    assert res.identification.phases == PHASES
    assert res.truth["cable_stiffness"] == NOMINAL.cable.stiffness
    with pytest.raises(ParameterError, match="setup_or_plant"):
        run_identify_rig(42)
    with pytest.raises(ParameterError, match="phases"):
        run_phases(Plant(NOMINAL, DESIGN), phases=("warm-up",))


def test_segments_are_validated():
    with pytest.raises(ParameterError, match="kind"):
        Segment("jump")
    with pytest.raises(ParameterError, match="trigger"):
        Segment("ramp", rate=1.0, trigger="moon", timeout=1.0)
    with pytest.raises(ParameterError, match="timeout"):
        Segment("ramp", rate=1.0)  # no trigger, no end
    with pytest.raises(ParameterError, match="timeout"):
        Segment("hold")
    with pytest.raises(ParameterError, match="segments"):
        RigScript([], 1e-3, current_max=1.0, tension_max=10.0)
    with pytest.raises(ParameterError, match="window"):
        RigScript([Segment("end")], 1e-3, current_max=1.0, tension_max=10.0, window=0)


def test_the_script_runs_its_segments_and_its_guard():
    from nseca.sim.engine import simulate

    plant = Plant(NOMINAL, DESIGN)
    script = RigScript([Segment("set", value=0.02), Segment("hold", timeout=0.05),
                        Segment("ramp", rate=0.5, trigger="tension_above", threshold=5.0,
                                timeout=1.0),
                        Segment("mark"), Segment("set", value=0.0),
                        Segment("fraction", value=0.0), Segment("end")],
                       1e-3, current_max=0.5, tension_max=50.0)
    log = simulate(plant, script, 0.6, initial_tension=1.0)
    i = np.asarray(log["cmd_current"])
    assert i[0] == pytest.approx(0.02) and i[40] == pytest.approx(0.02)
    t = np.asarray(log["meas_tension"])
    done = int(np.flatnonzero(np.asarray(log["ctrl_done"]) > 0.5)[0])
    assert t[done] >= 5.0 and t[done - 2] < 5.0
    # mark → set 0 → fraction 0: back to the marked current, then held
    assert i[done + 5] == pytest.approx(i[done], abs=1e-12) and i[done] > 0.02
    guard = RigScript([Segment("set", value=0.2), Segment("hold", timeout=10.0)], 1e-3,
                      current_max=0.5, tension_max=3.0)
    log = simulate(plant, guard, 0.5, initial_tension=1.0)
    assert np.asarray(log["cmd_current"])[-1] == 0.0  # the tension guard stopped it


def test_a_run_ends_its_tail_after_the_script_and_is_the_full_runs_prefix():
    # the engine ends a run end_delay ticks after the script's done output, on both loops;
    # the rows it keeps are those of a run that went on to its duration, to the bit
    from nseca.sim.engine import simulate

    plant = Plant(NOMINAL, DESIGN)

    def script() -> RigScript:
        return RigScript([Segment("ramp", rate=0.5, trigger="tension_above", threshold=4.0,
                                  timeout=2.0), Segment("end")],
                         1e-3, current_max=0.5, tension_max=50.0)

    full_script = script()
    full_script.end_output = None
    full = simulate(plant, full_script, 2.1, initial_tension=1.0, seed=4)
    done = int(np.flatnonzero(np.asarray(full["ctrl_done"]) > 0.5)[0])
    assert 100 < done < 1500
    for compiled in (True, False):
        log = simulate(plant, script(), 2.1, initial_tension=1.0, seed=4, compiled=compiled)
        assert len(log) == done + round(SCRIPT_TAIL / 1e-3) + 1 < len(full)
        for col in ("cmd_current", "meas_tension", "theta", "tension"):
            np.testing.assert_array_equal(np.asarray(log[col]),
                                          np.asarray(full[col])[:len(log)])
    bad = script()
    bad.end_output = "speed_x"
    with pytest.raises(ParameterError, match="end_output"):
        simulate(plant, bad, 0.1, initial_tension=1.0)
    bad.end_output, bad.end_delay = "done", -1
    with pytest.raises(ParameterError, match="end_delay"):
        simulate(plant, bad, 0.1, initial_tension=1.0)
