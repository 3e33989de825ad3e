"""The calibrated twin (docs/twin.md): the loss split, the sheath, the drawn plant, the
controllers' nominal knowledge, and the shipped calibration record."""

from __future__ import annotations

import math

import numpy as np
import pytest

from nseca.actuator import Plant
from nseca.actuator import kernels as kn
from nseca.hardware import HardwareProfile
from nseca.hardware.profile import VARIANTS
from nseca.mechanism import PulleyFriction
from nseca.sim.experiments.identification import IDENTIFICATIONS, LEVELS
from nseca.sim.experiments.setup import ExperimentSetup


def test_plant_applies_the_path_split():
    prof = HardwareProfile.default().replace(**{"path.dissipative_share": 0.25,
                                                "path.spring_rate_error": 0.1})
    plant = Plant(prof)
    assert plant.mechanism.k == pytest.approx(1.1 * plant.design.k, rel=1e-15)
    fr, ref = plant.friction, PulleyFriction.paper()
    assert plant.reference_friction == ref
    t = np.linspace(0.5, 40.0, 50)
    np.testing.assert_allclose(fr.effective_k1(t), 0.25 * np.asarray(ref.effective_k1(t)),
                               rtol=1e-14, atol=1e-15)
    # a copy with another load keeps what it was built from (no double application)
    assert plant.with_load(plant.load).mechanism.k == plant.mechanism.k


def test_sheath_is_capstan_friction_on_the_motor_side():
    # the motor equation J·ω' = −k_t·i + τ_L − τ_fric − τ_loss at i = 0: the loss beyond
    # the reducer's is τ_L·(e^(μΣθ) − 1)·σ winding in (ω < 0) and τ_L·(1 − e^(−μΣθ))·σ
    # paying out (ω > 0), σ the plant's smooth sign
    mu, angle = 0.2, math.pi
    prof = HardwareProfile.default().replace(**{"path.sheath_friction": mu,
                                                "path.sheath_angle": angle})
    plant, bare = Plant(prof), Plant(HardwareProfile.default())
    tension = 15.0
    for omega in (-300.0, 300.0):
        out = []
        for pl in (plant, bare):
            y = pl.initial_state(tension)
            y[kn.Y.omega], y[kn.Y.current] = omega, 0.0
            dy = np.zeros_like(y)
            kn.rhs(y, pl.params, 0.0, 0.0, 0.0, 0.0, dy)
            out.append(dy[kn.Y.omega] * pl.params[kn.P.inertia])
        p = plant.params
        s = omega / p[kn.P.friction_speed] / math.sqrt(1 + (omega / p[kn.P.friction_speed]) ** 2)
        tau_load = tension * p[kn.P.rn]
        factor = math.expm1(mu * angle) if omega < 0 else -math.expm1(-mu * angle)
        assert out[1] - out[0] == pytest.approx(tau_load * factor * s, rel=1e-9)


def test_the_drawn_plant_stays_within_the_tolerances_and_the_seed_fixes_it():
    nom = HardwareProfile.default()
    tol = nom.tolerance
    a, b, c = nom.drawn(1), nom.drawn(1), nom.drawn(2)
    assert a == b and a != c
    for seed in range(20):
        d = nom.drawn(seed)
        for value, ref, t in ((d.motor.torque_constant, nom.motor.torque_constant,
                               tol.torque_constant),
                              (d.motor.resistance, nom.motor.resistance, tol.resistance),
                              (d.motor.rotor_inertia, nom.motor.rotor_inertia,
                               tol.rotor_inertia),
                              (d.motor.coulomb_friction, nom.motor.coulomb_friction,
                               tol.motor_friction),
                              (d.cable.stiffness, nom.cable.stiffness, tol.cable_stiffness)):
            assert abs(value / ref - 1) <= t + 1e-12
        assert abs((1 + d.path.spring_rate_error) / (1 + nom.path.spring_rate_error) - 1) \
            <= tol.spring_rate + 1e-12
        assert abs(d.path.sensor_offset - nom.path.sensor_offset) <= tol.sensor_offset + 1e-15


def test_controllers_get_nominal_values_never_the_drawn_plants():
    setup = ExperimentSetup()
    true = setup.plant().profile
    model = setup.nominal_model()
    nom = setup.profile
    assert true != nom
    assert model.torque_constant == nom.motor.torque_constant != true.motor.torque_constant
    assert model.motor_coulomb == nom.motor.coulomb_friction
    assert model.cable_stiffness == nom.cable.stiffness != true.cable.stiffness
    assert model.mechanism.k == setup.mechanism.k != setup.plant().mechanism.k
    assert ExperimentSetup(plant_seed=None).plant().profile == nom


def test_the_stick_band_is_the_dissipative_share():
    # Held staircase, uncompensated paper loop: at a level F_c the loading branch ends at
    # T_load = F_c·(1 + ΔT) and the unloading branch at T_unload ≈ F_c·(1 − ΔT') with
    # ΔT ∝ β·k1: the band's width beyond the guide rod's (a plant with β = 0 has only the
    # rod's constant 0.3 N) must scale with β. The twin against the dissipative variant
    # (β = 1): the ratio of the widths beyond the rod's is β within 25 % (creep during
    # the hold and the sliding speed's damping are not exactly proportional).
    def width(profile):
        ident = IDENTIFICATIONS.get(ExperimentSetup(profile=profile, plant_seed=None), 3)
        lo = np.asarray(ident.before.unloading)
        hi = np.asarray(ident.before.loading)[:-1]
        sel = np.asarray(LEVELS[:-1]) >= 10.0
        return float(np.mean((hi - lo)[sel]))

    twin = HardwareProfile.default()
    full = twin.replace(**{"path.dissipative_share": 1.0})
    rod = twin.replace(**{"path.dissipative_share": 0.0})
    w0 = width(rod)
    ratio = (width(twin) - w0) / (width(full) - w0)
    beta = twin.path.dissipative_share
    assert ratio == pytest.approx(beta, rel=0.25, abs=0.03)


def test_the_variants_are_named_and_resolve():
    assert set(VARIANTS) == {"twin", "dissipative"}
    assert HardwareProfile.resolve("dissipative").path.dissipative_share == 1.0
    assert HardwareProfile.resolve(None) == HardwareProfile.default()
    with pytest.raises(Exception, match="dissipative"):
        HardwareProfile.variant("nope")


def test_the_shipped_record_is_the_default_profiles():
    prof = HardwareProfile.default()
    rec = prof.calibration
    assert rec is not None and rec["parameters"]
    for key, entry in rec["parameters"].items():
        group, _, name = key.partition(".")
        assert getattr(getattr(prof, group), name) == entry["value"], key
        assert entry["low"] <= entry["value"] <= entry["high"], key
    assert {r["name"] for r in rec["residuals"]} >= {"step.first_reach_s",
                                                     "sine.peak_error_n"}


def test_the_record_was_made_with_the_shipped_targets():
    from nseca.calibrate import load_targets

    rec = HardwareProfile.default().calibration
    shipped = [t.to_dict() for t in load_targets("paper").targets]
    recorded = [{k: r[k] for k in ("name", "value", "scale", "kind", "source")}
                for r in rec["residuals"]]
    assert recorded == shipped


def test_the_default_twin_meets_the_papers_numbers():
    # issue 12's acceptance on the default (calibrated) twin, paper controller: the
    # shipped record's residuals are these same runs (ten staircase repeats)
    from nseca.calibrate import evaluate

    names = ("friction.max_error_before_n", "friction.max_error_after_n",
             "step.first_reach_s", "step.settling_time_s", "step.overshoot_n",
             "sine.peak_error_n")
    m = evaluate(ExperimentSetup(), names, 10)
    assert m["friction.max_error_before_n"] == pytest.approx(4.4629, rel=0.15)
    assert m["friction.max_error_after_n"] <= 0.5
    assert m["step.first_reach_s"] == pytest.approx(0.65, rel=0.15)
    assert m["step.settling_time_s"] == pytest.approx(0.7, rel=0.2)
    assert m["step.overshoot_n"] <= 0.3
    assert m["sine.peak_error_n"] <= 1.5
    # the shipped record is this run (a stale record after a change of the plant or the
    # protocols would differ by far more; 5 %: room for a compiler's rounding to move a
    # noise crossing by a few samples, not for another twin)
    rec = {r["name"]: r["model"] for r in HardwareProfile.default().calibration["residuals"]}
    for n in names:
        assert m[n] == pytest.approx(rec[n], rel=0.05, abs=0.02), n
