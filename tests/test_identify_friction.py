"""Friction identification (Eq. 19–20): recovery of known parameters, CSV reading, CLI."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from nseca.cli import main
from nseca.errors import FileFormatError, ParameterError
from nseca.identify.friction import (
    compensation_errors,
    fit_friction,
    fit_unloading_friction,
    read_pairs_csv,
    trimmed_mean,
)
from nseca.mechanism import PulleyFriction

LEVELS = np.arange(2.0, 27.0, 2.0)


def synthetic(u: float, v: float, w: float, noise: float = 0.0, seed: int = 0):
    """(command F_c, measured F_c1): the forward model of Eq. 19–20 (unclamped region)."""
    f1 = LEVELS * 1.2
    fc = f1 * (1.0 - (u * f1**v + w))
    rng = np.random.default_rng(seed)
    return fc, f1 + noise * rng.standard_normal(f1.size)


def test_recovers_the_papers_parameters_within_2_percent():
    # noise-free synthetic data of the paper's fit, 13 levels over 2.4–31 N; tolerance 2 %
    # (the brief's requirement); an exact forward model should give ~1e-8.
    cmd, meas = synthetic(-0.4077, -0.603, 0.247)
    fit = fit_friction(cmd, meas)
    for got, want in ((fit.u, -0.4077), (fit.v, -0.603), (fit.w, 0.247)):
        assert abs(got - want) <= 0.02 * abs(want)
    assert fit.rmse_n < 1e-6


@settings(deadline=None, max_examples=15)
@given(u=st.floats(-0.8, -0.1), v=st.floats(-1.2, -0.3), w=st.floats(0.1, 0.4))
def test_recovers_random_parameters_with_sensor_noise(u, v, w):
    # BSLS-1-like noise (0.03 N, averaged): 2 % on u, v, w needs a well-conditioned set;
    # the forward-model residual must then be at the noise level (< 0.03 N RMS).
    cmd, meas = synthetic(u, v, w, noise=0.003)
    fit = fit_friction(cmd, meas)
    assert fit.rmse_n < 0.01
    pred = meas * (1 - (fit.u * meas**fit.v + fit.w))
    assert np.max(np.abs(pred - cmd)) < 0.02


def test_unloading_fit_recovers_its_form():
    f1 = LEVELS
    fc = f1 * (1.0 + (-0.3 * f1**-0.5 + 0.2))
    fit = fit_unloading_friction(fc, f1)
    assert fit.branch == "unloading"
    assert abs(fit.u + 0.3) < 0.006 and abs(fit.v + 0.5) < 0.01 and abs(fit.w - 0.2) < 0.004


def test_compensation_errors_of_exact_data_vanish():
    pf = PulleyFriction.paper()
    meas = LEVELS
    cmd = np.asarray(pf.spring_side_tension(meas))
    e = compensation_errors(pf, cmd, meas)
    # exact inverse of Eq. 21 (PulleyFriction.compensate): ≤ 1e-9 N
    assert e["max_error_after_n"] < 1e-9
    # before: the paper's fit loses 4.4–4.7 N at 26 N (closed form 26·k1(26))
    assert e["max_error_before_n"] == pytest.approx(26 * float(pf.k1(26.0)), rel=1e-12)


def test_trimmed_mean_drops_extremes():
    a = np.array([[1.0, 10.0], [2.0, 20.0], [3.0, 30.0], [100.0, -50.0]])
    np.testing.assert_allclose(trimmed_mean(a), [2.5, 15.0])
    with pytest.raises(ParameterError, match="repeats"):
        trimmed_mean(np.ones((2, 3)))


def test_bad_pairs_name_the_field():
    with pytest.raises(ParameterError, match="command"):
        fit_friction([1.0, 2.0], [1.0, 2.0])
    with pytest.raises(ParameterError, match=r"measured\[1\] = -1\.0"):
        fit_friction([1.0, 2.0, 3.0], [1.0, -1.0, 3.0])


def write(tmp_path, text: str):
    p = tmp_path / "pairs.csv"
    p.write_text(text)
    return p


def test_csv_reader_accepts_header_comments_blank_lines(tmp_path):
    cmd, meas = synthetic(-0.4077, -0.603, 0.247)
    text = "# run 1\ncommand,measured\n\n" + "\n".join(f"{c},{m}" for c, m in zip(cmd, meas,
                                                                                    strict=True))
    c, m = read_pairs_csv(write(tmp_path, text))
    np.testing.assert_array_equal(c, cmd)
    np.testing.assert_array_equal(m, meas)


@pytest.mark.parametrize("text, where, what", [
    ("1,2,3\n2,3,4\n3,4,5\n", "line 1", "2 columns"),
    ("a,b\n1,2\nx,3\n4,5\n", "line 3", "non-numeric"),
    ("1,2\n2,-3\n3,4\n", "line 2, column measured", "[0.001, 100000] N"),
    ("1,2\n2,3\n", "<data>", ">= 4"),
    ("5,5\n5,5\n5,5\n5,5\n", "column command", "no variation"),
])
def test_csv_reader_errors_name_line_and_problem(tmp_path, text, where, what):
    with pytest.raises(FileFormatError) as exc:
        read_pairs_csv(write(tmp_path, text))
    assert where in str(exc.value) and what in str(exc.value)
    assert "pairs.csv" in str(exc.value)


def test_csv_reader_missing_file(tmp_path):
    with pytest.raises(FileFormatError, match="cannot read"):
        read_pairs_csv(tmp_path / "nope.csv")


def test_cli_identify_friction_json(tmp_path, capsys):
    cmd, meas = synthetic(-0.4077, -0.603, 0.247)
    p = write(tmp_path, "\n".join(f"{c},{m}" for c, m in zip(cmd, meas, strict=True)))
    assert main(["identify", "friction", str(p), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["u"] == pytest.approx(-0.4077, rel=0.02)
    assert d["max_error_after_n"] < 1e-6


def test_cli_identify_friction_malformed_csv_is_a_clean_error(tmp_path, capsys):
    p = write(tmp_path, "1,2\nfoo,bar,baz\n")
    assert main(["identify", "friction", str(p)]) == 2
    err = capsys.readouterr().err
    assert "nseca identify: error:" in err and "line 2" in err


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_fit_runs_least_squares_iterations_unchanged(sign):
    """The fit's direct call of scipy's trf (without least_squares' wrappers) gives
    least_squares' result bit for bit: x, cost, status, evaluations, message — from each
    of the fit's starts, on noisy Eq. 20 data of both branches."""
    import warnings

    from scipy.optimize import least_squares

    from nseca.identify import friction as fr

    rng = np.random.default_rng(7)
    m = np.arange(2.0, 27.0, 2.0)
    for trial in range(3):
        u, v, w = fr.PAPER_START
        c = m * (1.0 - sign * (u * m**v + w)) + rng.normal(0.0, 0.05 * (trial + 1), m.size)

        def resid(x, c=c):
            return m * (1.0 - sign * (x[0] * np.power(m, x[1]) + x[2])) - c

        def jac(x):
            mv = m * np.power(m, x[1])
            return np.column_stack([-sign * mv, -sign * x[0] * mv * np.log(m), -sign * m])

        x0 = fr.PAPER_START
        for start in (x0, (x0[0], -1.0, x0[2]), (-x0[0], 0.5, 0.0), (0.0, -0.5, 0.1)):
            s = np.asarray(start, dtype=float)
            with np.errstate(all="ignore"), warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)
                a = fr._least_squares_trf(resid, jac, s, fr._LOWER, fr._UPPER)
                b = least_squares(resid, s, jac=jac, method="trf",
                                  bounds=(fr._LOWER, fr._UPPER), x_scale="jac",
                                  xtol=1e-14, ftol=1e-14, gtol=1e-14, max_nfev=5000)
            assert np.array_equal(a.x, b.x) and a.cost == b.cost
            assert (a.status, a.nfev, a.njev, a.message) == (b.status, b.nfev, b.njev,
                                                             b.message)
    assert fr._TRF is not None  # the fast path is the one tested


@pytest.mark.parametrize("seed", range(6))
def test_projected_start_fits_as_well_as_the_four_starts(seed, monkeypatch):
    # variable projection (exact (u, w) for each v of a grid, the best v refined) gives
    # the trust-region fit its one start; on noisy data of random branches it ends at a
    # cost no worse than the former four starts (to 1e-9 relative)
    import nseca.identify.friction as fr

    rng = np.random.default_rng(seed)
    u, v, w = rng.uniform(-0.8, 0.8), rng.uniform(-2.0, 0.5), rng.uniform(-0.1, 0.25)
    f1 = LEVELS * rng.uniform(1.0, 1.3)
    sign = 1.0 if seed % 2 == 0 else -1.0
    fc = f1 * (1.0 - sign * (u * f1**v + w)) + rng.normal(0.0, 0.01, f1.size)
    fit = fit_friction if sign > 0 else fit_unloading_friction
    new = fit(fc, f1)
    monkeypatch.setattr(fr, "_projected_start", lambda c, m, s: None)
    old = fit(fc, f1)
    assert new.rmse_n <= old.rmse_n * (1 + 1e-9) + 1e-12
