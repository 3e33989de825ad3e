"""The virtual-muscle experiments on the imperfect plant: contraction (Fig. 14–15),
isometric (force–length) and quick release (force–velocity); bad inputs."""

from __future__ import annotations

import numpy as np
import pytest

from nseca.activation import ActivationProfile, default_profile
from nseca.emulation import VirtualMuscle, VirtualMuscleController
from nseca.errors import DomainError, FileFormatError, ParameterError
from nseca.interface import Controller
from nseca.report.experiment_figures import figures_for, write_experiment_figure
from nseca.sim.experiments.contraction import PAPER, run_contraction
from nseca.sim.experiments.isometric import run_isometric
from nseca.sim.experiments.quick_release import run_quick_release
from nseca.sim.experiments.setup import IMPROVED_GAINS, ExperimentSetup
from shared_data import OPENSIM_DATA


@pytest.fixture(scope="module")
def setup():
    return ExperimentSetup()


@pytest.fixture(scope="module")
def contraction(setup):
    return {c: run_contraction(setup, c) for c in ("paper", "improved")}


def test_contraction_rmse(contraction):
    """Fig. 15 on the imperfect plant (paper friction + unmodelled rod friction, noisy
    sensors, spring rate 5 % off, friction identified on the plant), in the default mode:
    the virtual muscle from its SENSORS only (issue 6: "from its measured length and
    velocity"; the improved controller estimates the end with the current-based end
    observer). The improved controller's RMSE against the Hill model (at the true length
    and velocity, the profile's activation) is ≤ 1 N (issue 6's target; measured 0.34 N);
    the paper controller's is reported beside it, and neither as a ratio to the paper's
    3.3483 N (not like-for-like: the paper's reference has no force–velocity, its own
    force scale and the motion at full speed)."""
    imp, pap = contraction["improved"], contraction["paper"]
    assert imp.length_source == pap.length_source == "sensors"
    assert imp.end_observer is not None and pap.end_observer is None
    assert imp.metrics["rmse_n"] <= 1.0
    assert imp.fault["fault"] == "ok"
    for r in (imp, pap):
        d = r.to_dict()
        assert d["paper"] == PAPER and not d["like_for_like_with_paper"]
        assert "rmse_ratio_to_paper" not in d
        assert d["max_error_n"] >= d["rmse_n"] > 0
        # the default scales: 50 N peak and a motion slow enough for the motor
        assert d["peak_reference_n"] == pytest.approx(50.0, abs=0.5)
        assert d["feasibility"]["cable_speed_required"] <= d["feasibility"]["cable_speed_limit"]
        # the reference is the Hill model at the rig's true state (recomputed here)
        vm = VirtualMuscle("BIClong", force_scale=d["force_scale"], time_scale=d["time_scale"])
        sel = r.log.t >= r.preroll_s
        want = vm.forces(r.log["x_end"][sel], r.log["v_end"][sel], r.activation).total
        np.testing.assert_allclose(r.hill_total_n, want, rtol=1e-12)
        # the metrics are their definitions on these arrays: RMSE against the reference,
        # against the same at v = 0, and the force–velocity part between the two
        iso = vm.isometric_force(r.log["x_end"][sel], r.activation)
        meas = r.measured_n
        m = r.metrics
        assert m["rmse_n"] == pytest.approx(np.sqrt(np.mean((meas - want) ** 2)), rel=1e-12)
        assert m["rmse_vs_isometric_reference_n"] == pytest.approx(
            np.sqrt(np.mean((meas - iso) ** 2)), rel=1e-12)
        assert m["reference_force_velocity_rms_n"] == pytest.approx(
            np.sqrt(np.mean((want - iso) ** 2)), rel=1e-12)
        # the reference states its force scale, time scale and force–velocity
        ref = d["reference"]
        assert ref["force_velocity"] is True and d["paper_reference"]["force_velocity"] is False
        assert ref["force_scale"] == d["force_scale"] and ref["time_scale"] == d["time_scale"]
        assert ref["motion_duration_s"] == pytest.approx(d["time_scale"]
                                                         * d["profile"]["duration_s"])


def test_contraction_end_estimate_vs_true_state(setup, contraction):
    """The improved controller's length and velocity from the sensors (end observer) vs
    the rig's true end: length RMS error ≤ 0.15 mm (measured ≈ 49 µm with the KSF50
    zeroed, mostly its 0.1 % bow through Δl(ξ), which shifts the length but cancels in the
    tension) plus the KSF50 zero error's image |δ|·max(cos α + cos β), and velocity RMS
    error ≤ 0.6 mm/s (measured ≈ 0.36 mm/s, < 2 % of the 22 mm/s peak; the Hill
    force–velocity slope turns it into ≈ 0.1–0.4 N).

    The twin's KSF50 reads δ + (1 + g)·(b − ξ) (docs/twin.md); no estimator knows the
    drawn plant's δ, so the end estimate evaluates Δl at ξ − δ: a bias of
    ≈ δ·(cos α + cos β) (dΔl/dξ = −(cos α + cos β) ≈ 1.7–1.8 here), ≈ 0.33 mm for the
    drawn δ = 0.19 mm (measured RMS 0.295 mm; 49 µm with δ = 0)."""
    m = contraction["improved"].metrics
    r = contraction["improved"]
    delta = setup.plant().profile.path.sensor_offset
    xi = r.log["xi"][r.log.t >= r.preroll_s]
    cos_sum = np.asarray(setup.mechanism.cos_alpha(xi)) + np.asarray(setup.mechanism.cos_beta(xi))
    # RMS(e + bias) ≤ RMS(e) + max|bias| (Minkowski), |bias| ≤ |δ|·max(cos α + cos β)
    assert m["length_estimate_rmse_m"] <= 1.5e-4 + abs(delta) * np.max(cos_sum)
    assert m["velocity_estimate_rmse_m_s"] <= 6e-4
    # the tension the force controller works with, against the true cable tension
    assert m["estimate_rmse_n"] <= 1.0


def test_contraction_length_sources(setup, contraction):
    """The variants beside the default: told the planned length trajectory (the paper's
    Fig. 7a Δl_mt,ref) the improved render stays ≤ 1 N (measured 0.48 N); from Eq. 18 on
    encoder and KSF50 alone (no current) it is stable (measured 5.8 N, reported as the
    report's variant, not required here: while the pulley sticks an unknown end motion
    changes the tension invisibly — the unobservability that the current path of the end
    observer removes)."""
    told = run_contraction(setup, "improved", length_source="reference")
    assert told.fault["fault"] == "ok" and told.end_observer is None
    assert told.metrics["rmse_n"] <= 1.0
    eq18 = run_contraction(setup, "improved", end_observer=False)
    assert eq18.fault["fault"] == "ok" and eq18.end_observer is None
    assert np.isfinite(eq18.metrics["rmse_n"])
    assert eq18.metrics["length_estimate_rmse_m"] < 1e-3


def test_contraction_depends_on_motor_model(setup, contraction):
    """Documented limit of the current path: the nominal motor Coulomb friction carries
    τ_c·k_gear/r ≈ 40 N of tension, so a controller model with τ_c 10 % off renders
    differently (measured ≈ 3.6 N, the report's variant; not required here); the run
    stays stable (no fault) and the model it was given is the one changed."""
    from dataclasses import replace

    model = setup.identified_model("improved")
    off = replace(model, motor_coulomb=1.1 * model.motor_coulomb)
    r = run_contraction(setup, "improved", model=off)
    assert r.fault["fault"] == "ok"
    assert np.isfinite(r.metrics["rmse_n"])
    assert off.motor_coulomb == pytest.approx(1.1 * model.motor_coulomb)


def test_figures_written(contraction, tmp_path):
    paths = write_experiment_figure(contraction["improved"], tmp_path)
    names = {p.name for p in paths}
    assert {"contraction_improved.png", "contraction_improved.svg",
            "contraction_improved.csv", "contraction_improved.json"} <= names
    assert all(p.stat().st_size > 0 for p in paths)


@pytest.fixture(scope="module")
def isometric(setup):
    return {c: run_isometric(setup, c) for c in ("paper", "improved")}


def test_isometric(isometric, tmp_path):
    """Fixed lengths 0.8–1.3·l_opt × activations 0.25–1: the measured forces follow the
    Hill force–length curves (correlation > 0.999); improved RMSE ≤ 0.3 N (measured
    ≈ 0.1 N: sensor noise averaged over 0.2 s, the stick band's residual), the paper
    controller's reported beside it; both are their definition on the held points."""
    imp, pap = isometric["improved"], isometric["paper"]
    assert imp.metrics["rmse_n"] <= 0.3
    for r in (imp, pap):
        e = r.measured_n - r.reference_n
        assert r.metrics["rmse_n"] == pytest.approx(np.sqrt(np.mean(e**2)), rel=1e-12)
        assert r.metrics["max_error_n"] == pytest.approx(np.max(np.abs(e)), rel=1e-12)
    c = np.corrcoef(imp.measured_n.ravel(), imp.reference_n.ravel())[0, 1]
    assert c > 0.999
    assert np.all(np.diff(imp.measured_n, axis=1) > 0)  # more activation, more force
    files = figures_for(imp, tmp_path)
    assert files[0].files["png"].stat().st_size > 0


@pytest.fixture(scope="module")
def quick_release(setup):
    return {c: run_quick_release(setup, c) for c in ("paper", "improved")}


def test_quick_release_force_velocity(quick_release, tmp_path):
    """After each release the actuator shortens (v < 0) at a force below its isometric
    force, and faster for a smaller load (the Hill curve: F/F_iso = f_v(v) < 1 for v < 0);
    improved RMSE against s_F·F0·(f_l·f_v + f_PE) at the measured plateau ≤ 2 N (measured
    ≈ 1 N; the loop's ringing around the plateau and the stick band)."""
    imp = quick_release["improved"]
    assert np.all(imp.velocity_m_s < 0)
    assert np.all(imp.force_n < imp.isometric_n)
    assert np.corrcoef(imp.force_n, imp.velocity_m_s)[0, 1] > 0.8
    assert imp.metrics["rmse_n"] <= 2.0
    for r in quick_release.values():
        assert np.isfinite(r.metrics["rmse_n"]) and np.isfinite(r.metrics["velocity_rmse_m_s"])
    files = figures_for(imp, tmp_path)
    assert files[0].files["csv"].stat().st_size > 0


def test_results_carry_their_declared_metrics(contraction, isometric, quick_release):
    from nseca.sim.experiments import REGISTRY

    for r in (*contraction.values(), *isometric.values(), *quick_release.values()):
        assert list(r.metrics) == list(REGISTRY.for_result(r).metric_names)


# -- bad inputs: each a clear error before anything runs ------------------------------

@pytest.fixture
def no_run(monkeypatch):
    def boom(*a, **k):
        raise AssertionError("simulate() ran on bad input")
    import nseca.sim.engine as engine_mod

    monkeypatch.setattr(engine_mod, "simulate", boom)  # the run goes through setup.run


def test_activation_file_wrong_columns(tmp_path, no_run):
    p = tmp_path / "bad.csv"
    p.write_text("time_s,activaton\n0,0.1\n1,0.2\n")
    with pytest.raises(FileFormatError, match="activaton"):
        run_contraction(None, "paper", p)


def test_activation_out_of_range(tmp_path, no_run):
    p = tmp_path / "bad.csv"
    p.write_text("time_s,activation,fiber_length_m\n0,0.1,0.12\n1,1.2,0.12\n")
    with pytest.raises(FileFormatError, match=r"activation.*1\.2"):
        run_contraction(None, "paper", p)
    with pytest.raises(ParameterError, match="activation"):
        ActivationProfile(time=[0, 1], activation=[0.1, -0.2], muscle="BIClong")


def test_length_beyond_stroke(no_run):
    """A fiber 60 mm beyond l_opt needs the cable end 60 mm out: beyond the mechanism's
    48.7 mm stroke."""
    d = default_profile()
    bad = ActivationProfile(time=d.time, activation=d.activation, muscle="BIClong",
                            fiber_length=0.1157 + np.linspace(0.0, 0.06, d.n_samples))
    with pytest.raises(DomainError, match="stroke"):
        run_contraction(None, "paper", bad, time_scale=10.0)


def test_motion_too_fast(no_run):
    """The default profile at real speed needs ≈ 66 mm/s of cable, the motor reels 33."""
    with pytest.raises(DomainError, match=r"mm/s.*time_scale"):
        run_contraction(None, "paper", time_scale=1.0)


def test_controller_inputs():
    setup = ExperimentSetup()
    model = setup.nominal_model()
    vm = VirtualMuscle("BIClong", force_scale=0.1)
    ctl = VirtualMuscleController(vm, np.full(10, 0.3), model=model, gains=IMPROVED_GAINS,
                                  dt=setup.dt)
    assert isinstance(ctl, Controller)
    u = np.linspace(0.0, 1.0, 10)
    via_emg = VirtualMuscleController(vm, emg=u, model=model, gains=IMPROVED_GAINS,
                                      dt=setup.dt)
    np.testing.assert_allclose(via_emg.activation, vm.activation_from_emg(u), rtol=0, atol=0)
    with pytest.raises(ParameterError, match=r"activation\[2\]"):
        VirtualMuscleController(vm, [0.1, 0.2, 1.5], model=model, gains=IMPROVED_GAINS,
                                dt=setup.dt)
    with pytest.raises(ParameterError, match="length_source"):
        run_contraction(setup, "paper", length_source="magic")
    with pytest.raises(ParameterError, match="end_observer"):
        run_contraction(setup, "paper", end_observer="kalman")


def test_sto_without_lengths(no_run):
    """OpenSim's own Static Optimization activation file has activations only: the
    contraction needs the length trajectory, and says so."""
    sto = OPENSIM_DATA / "std_Thelen2003Muscle_arm26_StaticOptimization_activation.sto"
    with pytest.raises(DomainError, match="fiber_length"):
        run_contraction(None, "paper", sto)
