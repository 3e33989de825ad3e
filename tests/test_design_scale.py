"""Force-scaled designs (issue 17): the mechanism fits S·F_PE, the scale is stored in the
design file, and every later stage emulates the muscle at it.

Checked by definition: the scaled target is S times the unscaled one exactly; a design's
reported RMSE is its RMSE against the scaled curve; the automatic scale is the largest
that meets the stated accuracy (3 % of the scaled peak) — a scale 10 % larger misses it;
the passive experiment's reference and the contraction's virtual muscle use the file's S.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from nseca.activation import profile_for
from nseca.design import (
    FitRange,
    auto_force_scale,
    default_fit_range,
    evaluate_fit,
    load_design,
    optimize_design,
    passive_force,
)
from nseca.design.scale import ACCURACY, relative_rmse
from nseca.errors import DomainError, FileFormatError, ParameterError
from nseca.muscle import get_muscle, load_osim
from nseca.sim.experiments.contraction import run_contraction
from nseca.sim.experiments.passive import run_passive
from nseca.sim.experiments.setup import ExperimentSetup, load_setup
from shared_data import OPENSIM_DATA

GAIT = OPENSIM_DATA / "subject01_gait2392_scaled.osim"
#: The gait muscles' fit ranges over their default coordinates, from nseca design --osim
#: GAIT (given here so that the tests need no OpenSim).
SOLEUS_RANGE = FitRange(0.0, 0.02694, "soleus_r over ankle_angle_r (nseca design)")
VASTUS_RANGE = FitRange(0.0, 0.03245, "vas_lat_r over knee_angle_r (nseca design)")


@pytest.fixture(scope="module")
def gait():
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the file's min_control note
        return load_osim(GAIT)


def test_scaled_target_is_s_times_the_passive_curve():
    m = get_muscle("TRIlong")  # pennated: the scale multiplies the force along the tendon
    dl = np.linspace(0.0, 0.03, 31)
    one = passive_force(m, dl)
    assert np.array_equal(passive_force(m, dl, "fiber", 1.0), one)
    assert np.allclose(passive_force(m, dl, "fiber", 0.25), 0.25 * one, rtol=1e-15, atol=0)
    for bad in (0.0, -1.0, math.inf, math.nan, 1001.0, True):
        with pytest.raises(ParameterError, match="force_scale"):
            passive_force(m, dl, "fiber", bad)


def test_a_scaled_design_reports_its_fit_to_the_scaled_curve():
    m = get_muscle("BIClong")
    fr = default_fit_range(m)
    d = optimize_design(m, fr, force_scale=0.5, n_starts=1)
    assert d.force_scale == 0.5
    dl = fr.grid()
    exact = evaluate_fit(d.mechanism, dl, 0.5 * passive_force(m, dl))
    assert d.rmse == pytest.approx(exact.rmse, rel=1e-12)
    assert d.peak_force == pytest.approx(float(d.mechanism.tension_from_extension(fr.hi)))


def test_a_muscle_stronger_than_the_actuator_gets_a_force_scaled_design(gait):
    """vas_lat_r (F0 1871 N): at full scale the 196 N capacity binds and the RMSE is 28 N;
    the automatic scale matches its scaled curve to ≤ 3 % of the scaled peak, and a 10 %
    larger scale does not."""
    m = gait["vas_lat_r"]
    peak = float(passive_force(m, [VASTUS_RANGE.hi])[0])
    full = optimize_design(m, VASTUS_RANGE, n_starts=1)
    assert "capacity" in full.active_constraints and relative_rmse(full, peak) > ACCURACY
    d = auto_force_scale(m, VASTUS_RANGE, n_starts=1)
    assert 0.0 < d.force_scale < 1.0
    assert relative_rmse(d, peak) <= ACCURACY
    assert any("found automatically" in n for n in d.notes)
    above = optimize_design(m, VASTUS_RANGE, n_starts=1, force_scale=1.1 * d.force_scale)
    assert relative_rmse(above, peak) > ACCURACY


def test_no_scale_when_the_curve_shape_is_beyond_the_envelope(gait):
    """soleus_r over its full ankle range (F_PE reaches 0.49·F0): the mechanism's curve
    cannot follow that exponential within a ≤ 50 mm at any scale (3.2 % at best), and the
    error says so and names the best it found."""
    with pytest.raises(DomainError, match=r"soleus_r: no force scale .*the best is 3\.\d+ %"):
        auto_force_scale(gait["soleus_r"], SOLEUS_RANGE, n_starts=1)


def test_force_scale_round_trip_through_the_design_file(tmp_path):
    m = get_muscle("BIClong")
    d = optimize_design(m, default_fit_range(m), force_scale=0.5, n_starts=1)
    path = d.save(tmp_path / "d.toml")
    assert "force_scale = 0.5" in path.read_text()
    back = load_design(path)
    assert back.force_scale == 0.5 and back.mechanism == d.mechanism
    # absent: full scale (files written before issue 17)
    text = path.read_text().replace("force_scale = 0.5\n", "")
    (tmp_path / "old.toml").write_text(text)
    assert load_design(tmp_path / "old.toml").force_scale == 1.0
    (tmp_path / "bad.toml").write_text(path.read_text().replace("force_scale = 0.5",
                                                                "force_scale = -2.0"))
    with pytest.raises(FileFormatError, match=r"design\.force_scale.*-2\.0.*\(0, 1000\]"):
        load_design(tmp_path / "bad.toml")


def test_render_scale_is_the_design_scale_lowered_never_raised():
    s = ExperimentSetup(force_scale=0.5)
    assert s.render_scale(0.2) == 0.2 and s.render_scale(3.0) == 0.5
    with pytest.raises(ParameterError, match="force_scale"):
        ExperimentSetup(force_scale=0.0)


@pytest.fixture(scope="module")
def scaled_setup(tmp_path_factory):
    """BIClong designed at S = 0.25, written, and loaded as an experiment setup."""
    m = get_muscle("BIClong")
    d = optimize_design(m, default_fit_range(m), force_scale=0.25, n_starts=1)
    path = d.save(tmp_path_factory.mktemp("scaled") / "d.toml")
    return load_setup(design=str(path)), d


def test_the_passive_experiment_compares_with_the_scaled_curve(scaled_setup):
    setup, d = scaled_setup
    assert setup.force_scale == 0.25 and setup.mechanism == d.mechanism
    r = run_passive(setup, n_steps=3, hold=0.6)
    dl = np.clip(r.extension_m, 0.0, d.mechanism.stroke)
    assert np.allclose(r.muscle_n, 0.25 * passive_force(get_muscle("BIClong"), dl),
                       rtol=1e-12, atol=1e-12)
    assert r.to_dict()["force_scale"] == 0.25


def test_the_contraction_renders_the_design_scale(scaled_setup):
    """The first second of BIClong's profile on the S = 0.25 design: the virtual muscle is
    rendered at min(S, 50 N / the profile's peak) and says whether that is S."""
    setup, _ = scaled_setup
    prof = profile_for("BIClong")
    keep = prof.time <= 1.0
    fields = {f.name: getattr(prof, f.name) for f in dataclasses.fields(prof)}
    short = dataclasses.replace(prof, **{k: v[keep] for k, v in fields.items()
                                         if isinstance(v, np.ndarray)
                                         and v.shape == prof.time.shape})
    r = run_contraction(setup, "improved", short, preroll=0.2)
    mu = r.to_dict()["muscle"]
    assert mu["design_force_scale"] == 0.25
    # BIClong's whole profile peaks at 144 N at scale 1: 50 N / peak = 0.35 > 0.25, S holds
    assert mu["force_scale"] == 0.25 and mu["scale_agrees_with_mechanism"] is True
    assert mu["rendered_max_isometric_force_n"] == pytest.approx(
        0.25 * get_muscle("BIClong").params.max_isometric_force)
    assert r.metrics["peak_reference_n"] < 0.25 * 150.0


def test_a_fit_that_cannot_compensate_is_reported_not_used(tmp_path):
    """A staircase loading fit whose forward map is not monotonic (a very stiff, short
    spring gave one on nseca's first plant: what ``auto`` gives a muscle with a 2.7 mm
    range) cannot be inverted by Eq. 21: the friction experiment reports why, the paper
    controller runs without compensation (after = before) and the report's figure draws
    the raw fit, instead of raising. The fit is constructed (u = 5, v = 0.5, w = −2: the
    forward slope 3 − 1.5·u·F^v is negative where 0 < k1 < 0.9) and put in the setup's
    identification, so every later stage sees it as if the staircase had produced it."""
    import dataclasses

    from nseca.identify.friction import FrictionFit
    from nseca.report import fig_control
    from nseca.sim.experiments import run_experiment
    from nseca.sim.experiments.identification import IDENTIFICATIONS, REPEATS

    setup = ExperimentSetup(seed=11)
    ident = IDENTIFICATIONS.get(setup)
    good = ident.loading
    bad = FrictionFit(u=5.0, v=0.5, w=-2.0, branch="loading", rmse_n=good.rmse_n,
                      max_residual_n=good.max_residual_n, n_points=good.n_points,
                      command=good.command, measured=good.measured)
    assert "Eq. 21 cannot invert" in bad.compensation_problem()
    IDENTIFICATIONS._items[(setup.key, REPEATS)] = dataclasses.replace(ident, loading=bad)
    try:
        r = run_experiment("friction", setup, "paper")
        d = r.to_dict()
        fig = fig_control.plot_friction(r, tmp_path)  # the figure draws the raw fit
        assert all(Path(f).is_file() for f in fig.files.values())
        assert "Eq. 21 cannot invert" in d["compensation_problem"]
        assert setup.identified_model("paper").friction is None
        assert d["max_error_after_n"] == pytest.approx(d["max_error_before_n"], rel=0.05)
    finally:
        IDENTIFICATIONS._items[(setup.key, REPEATS)] = ident
    assert run_experiment("friction", setup, "paper").to_dict()["compensation_problem"] \
        is None
