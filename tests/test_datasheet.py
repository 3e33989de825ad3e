"""``nseca datasheet`` (issue 15, item 3): the numbers against their closed forms, the CLI on
the default design and on an optimized BIClong design, the HTML in headless Chromium
(every image loads, nothing wider than the window at 1280 and 900 px, each section with
its key-number table; screenshots kept under tmp_path), the PDF's pages rendered by
pdftoppm and checked not blank, and the output rules (never over a user's folder, bad
input: one line, exit 2, nothing written).

The two datasheets are built once per module, in this process (the compiled kernels are
shared). Tolerances: closed forms 1e-12 relative (the same arithmetic in another order);
the friction band's roots 1e-9 N.
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import re
import shutil
import subprocess
from pathlib import Path

import matplotlib.image as mpimg
import numpy as np
import pytest

from browser import page_facts, screenshot
from nseca.actuator.limits import max_tension_rate, physical_limits
from nseca.cli import main
from nseca.datasheet import envelope, resolve_inputs, write_datasheet
from nseca.datasheet.render import fmt
from nseca.hardware import HardwareProfile
from nseca.hardware.limits import max_motor_tension
from nseca.hardware.thermal import ThermalModel
from nseca.mechanism import TriangularSpringMechanism

PROFILE = HardwareProfile.default()


def _run(argv: list[str]) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(argv)
    return code, out.getvalue(), err.getvalue()


@pytest.fixture(scope="module")
def default_sheet(tmp_path_factory):
    out = tmp_path_factory.mktemp("default") / "sheet"
    code, stdout, err = _run(["datasheet", "--out", str(out), "--json"])
    assert code == 0, err
    return out, json.loads(stdout)


@pytest.fixture(scope="module")
def optimized_sheet(tmp_path_factory):
    base = tmp_path_factory.mktemp("optimized")
    design = base / "d.toml"
    code, _, err = _run(["design", "BIClong", "--method", "optimize", "--out", str(design)])
    assert code == 0, err
    out = base / "sheet"
    code, stdout, err = _run(["datasheet", "--design", str(design), "--out", str(out),
                              "--json"])
    assert code == 0, err
    return out, json.loads(stdout)


# -- closed forms ------------------------------------------------------------------------

def test_envelope_corners_in_closed_form():
    p = PROFILE
    m, n, eta, r = p.motor, p.reducer.ratio, p.reducer.efficiency, p.wheel.radius
    i = p.driver.current_limit
    e = envelope.envelope_curve(p, i, "peak")
    assert e.stall_force_n == pytest.approx((m.torque_constant * i - m.coulomb_friction)
                                            * n * eta / r, rel=1e-12)
    assert e.stall_force_n == pytest.approx(max_motor_tension(p), rel=1e-12)
    assert e.no_load_speed_m_s == pytest.approx(p.no_load_speed * r / n, rel=1e-12)
    assert e.corner_speed_m_s == pytest.approx(
        (p.driver.supply_voltage - m.resistance * i) / m.torque_constant * r / n, rel=1e-12)
    assert e.forces_n[0] == pytest.approx(e.stall_force_n, rel=1e-12)
    assert e.forces_n[-1] == pytest.approx(0.0, abs=1e-9)
    # without motor friction: k_t·i·ratio·η/r and V/k_b
    ideal = p.replace(**{"motor.coulomb_friction": 0.0, "motor.viscous_friction": 0.0})
    e0 = envelope.envelope_curve(ideal, i, "peak")
    assert e0.stall_force_n == pytest.approx(m.torque_constant * i * n * eta / r, rel=1e-12)
    assert e0.no_load_speed_m_s == pytest.approx(
        p.driver.supply_voltage / m.torque_constant * r / n, rel=1e-12)
    # piecewise linear: flat force at the current limit up to the corner (no viscous)
    below = e0.speeds_m_s <= e0.corner_speed_m_s
    np.testing.assert_allclose(e0.forces_n[below], e0.stall_force_n, rtol=1e-12)


def test_continuous_envelope_uses_the_thermal_current_and_a_hot_winding():
    th = ThermalModel.from_profile(PROFILE)
    m = PROFILE.motor
    c = envelope.envelope_curve(PROFILE, th.continuous_current, "continuous",
                                resistance=th.hot_resistance)
    fpt = PROFILE.reducer.ratio * PROFILE.reducer.efficiency / PROFILE.wheel.radius
    assert c.stall_force_n == pytest.approx(
        (m.torque_constant * th.continuous_current - m.coulomb_friction) * fpt, rel=1e-12)
    w0 = ((PROFILE.driver.supply_voltage - th.hot_resistance * m.coulomb_friction
           / m.torque_constant)
          / (m.torque_constant + th.hot_resistance * m.viscous_friction / m.torque_constant))
    assert c.no_load_speed_m_s == pytest.approx(w0 * PROFILE.wheel.radius
                                                / PROFILE.reducer.ratio, rel=1e-12)
    assert c.resistance_ohm == pytest.approx(m.resistance * (1 + 0.00393 * 100), rel=1e-12)


@pytest.fixture(scope="module")
def sheet_parts():
    from nseca.datasheet import build_datasheet

    return build_datasheet(resolve_inputs())


def test_friction_band_solves_the_plants_stick_condition(sheet_parts):
    ds = sheet_parts
    inp, b = ds.inputs, ds.parts["band"]
    fr, rod, mech = inp.friction, inp.rod_friction, inp.mechanism
    xi = mech.xi_from_tension(b.ideal_n)
    s = mech.cos_alpha(xi) + mech.cos_beta(xi)
    k_load = fr.effective_k1(b.loading_n)
    k_unload = fr.effective_k1(b.unloading_n)
    np.testing.assert_allclose(b.loading_n * (1 - k_load), b.ideal_n + rod / s, atol=1e-9)
    np.testing.assert_allclose(b.unloading_n * (1 + k_unload), b.ideal_n - rod / s,
                               atol=1e-9)
    assert np.all(b.above_n > 0) and np.all(b.below_n > 0)


def test_stiffness_sensors_and_steps_follow_the_models(sheet_parts):
    ds = sheet_parts
    inp, st = ds.inputs, ds.parts["stiffness"]
    kc = PROFILE.cable.stiffness
    np.testing.assert_allclose(st.series_n_m, 1 / (1 / st.mechanism_n_m + 1 / kc), rtol=1e-12)
    assert st.forces_n[-1] == pytest.approx(inp.mechanism.peak_tension, rel=1e-12)
    r = ds.parts["resolutions"]
    ss = PROFILE.spring_sensor
    assert r.spring_lsb_m == pytest.approx(ss.stroke / (2**ss.adc_bits - 1), rel=1e-12)
    assert r.encoder_cable_m == pytest.approx(
        2 * math.pi / PROFILE.encoder.counts_per_rev * PROFILE.wheel.radius
        / PROFILE.reducer.ratio, rel=1e-12)
    ts = PROFILE.tension_sensor
    assert r.tension_lsb_n == pytest.approx(2 * ts.range / (2**ts.adc_bits - 1), rel=1e-12)
    assert r.spring_lsb_large_n > r.spring_lsb_small_n  # the mechanism stiffens
    lim = physical_limits(PROFILE, inp.mechanism, friction=inp.friction,
                          coulomb=inp.rod_friction)
    steps = ds.parts["steps"]
    assert steps.paper_step_time_s == pytest.approx(lim.min_step_time, rel=1e-12)
    assert np.all(np.diff(steps.times_s) > 0)
    assert steps.sizes_n[-1] == pytest.approx(ds.headline["safety_limit_n"] - 0.6, rel=1e-12)
    bw = ds.parts["bandwidth"]
    rate = max_tension_rate(PROFILE, inp.mechanism, bw.small.bias_n, inp.friction,
                            inp.rod_friction)
    assert bw.rate_small_n_s == pytest.approx(rate, rel=1e-12)
    assert bw.rate_limit(2.0) == pytest.approx(rate / (2 * math.pi * 2.0), rel=1e-12)


# -- the command and its files ---------------------------------------------------------------

def _numbers(obj, out: set[str]) -> set[str]:
    """Every number of a JSON document, as the page formats it."""
    if isinstance(obj, dict):
        for v in obj.values():
            _numbers(v, out)
    elif isinstance(obj, list):
        for v in obj:
            _numbers(v, out)
    elif isinstance(obj, (int, float)) and not isinstance(obj, bool):
        out.add(fmt(obj))
        out.add(fmt(float(obj)))
    elif obj is None:
        out.add(fmt(None))
    return out


def _check_sheet(out: Path, doc: dict) -> None:
    html = (out / "datasheet.html").read_text(encoding="utf-8")
    assert (out / "datasheet.pdf").stat().st_size > 10_000
    assert doc["files"] == {"html": str(out / "datasheet.html"),
                            "pdf": str(out / "datasheet.pdf")}
    from nseca.report.page_check import PAGE_CHECK_SCRIPT

    assert PAGE_CHECK_SCRIPT in html and html.index(PAGE_CHECK_SCRIPT) < html.index("</body>")
    # every figure on the page is a file beside it, with its data
    for src in re.findall(r"<img src='([^']+)'", html):
        assert (out / src).is_file() and (out / src).with_suffix(".csv").is_file()
    assert len(re.findall(r"<img ", html)) == 7
    # every number in a table cell is in the JSON, and every caption
    numbers = _numbers(doc, set())
    cells = re.findall(r"<td class=num>([^<]*)</td>", html)
    assert len(cells) > 80
    missing = [c for c in cells if c not in numbers]
    assert not missing, missing[:10]
    captions = {f["caption"] for f in doc["figures"].values()}
    import html as html_mod

    for cap in re.findall(r"<figcaption>(.*?)(?: Data: <a|</figcaption>)", html):
        assert html_mod.unescape(cap) in captions
    # no raw keys or JSON on the page
    body = html.split("<body>")[1].split("<script>")[0]
    text = re.sub(r"<[^>]+>", " ", body)
    assert "{" not in text and "_n_" not in text and "headline" not in text
    # headers carry units
    for unit in ("[N]", "[N/m]", "[A]", "[mm/s]", "[Hz]", "[s]"):
        assert f"{unit}</th>" in html


def test_default_design_datasheet(default_sheet):
    out, doc = default_sheet
    _check_sheet(out, doc)
    h = doc["headline"]
    assert doc["design"]["k"] == 4250.0 and doc["design"]["b"] == 0.03  # L9 group 7
    assert doc["design"]["muscle"] == "BIClong"
    assert h["peak_force_n"] == pytest.approx(max_motor_tension(PROFILE), rel=1e-12)
    th = ThermalModel.from_profile(PROFILE)
    assert h["continuous_current_a"] == pytest.approx(th.continuous_current, rel=1e-12)
    assert h["no_load_cable_speed_m_s"] == pytest.approx(
        PROFILE.no_load_speed * PROFILE.wheel.radius / PROFILE.reducer.ratio, rel=1e-12)
    assert 1.0 < h["small_signal_bandwidth_hz"] <= 50.0
    assert 0.3 < h["min_step_time_s"] < 0.65  # below the paper's 0.65 s
    assert h["peak_tension_n"] == pytest.approx(
        TriangularSpringMechanism.paper_group7().peak_tension, rel=1e-12)
    assert "not given in the profile" in (out / "datasheet.html").read_text(encoding="utf-8")


def test_optimized_design_datasheet(optimized_sheet, default_sheet):
    out, doc = optimized_sheet
    _check_sheet(out, doc)
    assert doc["design"]["method"] == "optimize"
    assert doc["design"]["k"] != default_sheet[1]["design"]["k"]
    assert doc["headline"]["peak_force_n"] == default_sheet[1]["headline"]["peak_force_n"]


@pytest.mark.parametrize("size", ["1280,1000", "900,1000"])
def test_page_in_headless_chromium(default_sheet, optimized_sheet, size, tmp_path):
    for name, (out, _) in (("default", default_sheet), ("optimized", optimized_sheet)):
        page = out / "datasheet.html"
        facts = page_facts(page, size)
        assert int(facts["images-total"]) == 7
        assert facts["images-loaded"] == facts["images-total"]
        assert facts["overflow"] == "0", facts.get("overflow-what")
        assert int(facts["sections"]) == 10
        assert facts["sections-with-keys"] == facts["sections"]
        width = size.split(",")[0]
        shot = screenshot(page, tmp_path / f"{name}_{width}.png", f"{width},6000")
        assert shot.stat().st_size > 10_000


def test_pdf_pages_are_not_blank(default_sheet, optimized_sheet, tmp_path):
    pdftoppm = shutil.which("pdftoppm")
    assert pdftoppm is not None, "pdftoppm not found: scripts/ensure_browser.sh installs it"
    for name, (out, _) in (("default", default_sheet), ("optimized", optimized_sheet)):
        prefix = tmp_path / name
        subprocess.run([pdftoppm, "-r", "50", "-png", str(out / "datasheet.pdf"),
                        str(prefix)], check=True, timeout=120)
        pages = sorted(tmp_path.glob(f"{name}*.png"))
        assert len(pages) >= 4
        for png in pages:
            img = mpimg.imread(png)[..., :3]
            ink = float(np.mean(np.any(img < 0.95, axis=-1)))
            assert ink > 0.01, f"{png.name}: {ink:.2%} non-white"


def test_write_datasheet_api(tmp_path, sheet_parts):
    # the API the report calls: the design object, a profile object, a new folder
    from nseca.datasheet import write_files

    paths = write_files(sheet_parts, tmp_path / "api")
    assert paths["html"] == tmp_path / "api" / "datasheet.html" and paths["pdf"].is_file()
    assert callable(write_datasheet)
    import inspect

    sig = inspect.signature(write_datasheet)
    assert list(sig.parameters) == ["design", "profile", "out_dir", "osim"]
    assert sig.parameters["osim"].kind is inspect.Parameter.KEYWORD_ONLY


# -- output rules --------------------------------------------------------------------------

def test_refuses_a_users_folder_and_bad_input_without_writing(tmp_path):
    user = tmp_path / "mine"
    user.mkdir()
    (user / "notes.txt").write_text("mine")
    code, out, err = _run(["datasheet", "--out", str(user)])
    assert code == 2 and out == "" and len(err.strip().splitlines()) == 1
    assert "--out" in err and "--force" in err
    assert sorted(p.name for p in user.iterdir()) == ["notes.txt"]
    bad = tmp_path / "bad.toml"
    bad.write_text("[mechanism]\nk = 'x'\n")
    target = tmp_path / "sheet"
    for argv, words in (
            (["--design", str(bad)], ("--design", "mechanism.k", "'x'")),
            (["--design", str(tmp_path / "missing.toml")], ("--design", "missing.toml")),
            (["--profile", str(bad)], ("--profile", "mechanism")),
            (["--osim", "arm26"], ("--osim", "--design"))):
        code, out, err = _run(["datasheet", *argv, "--out", str(target)])
        assert code == 2 and len(err.strip().splitlines()) == 1, err
        assert all(w in err for w in words), err
        assert not target.exists()
    prof = tmp_path / "p.toml"
    prof.write_text("[thermal]\nwinding_time_constant = -1\n")
    code, _, err = _run(["datasheet", "--profile", str(prof), "--out", str(target)])
    assert code == 2 and "thermal.winding_time_constant" in err and "-1" in err
    assert not target.exists()
