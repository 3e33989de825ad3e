"""The datasheet of one actuator as numbers: :class:`Datasheet`, built by
:func:`build_datasheet` from the checked inputs (:mod:`nseca.datasheet.inputs`).

A datasheet is a list of :class:`Section` objects, each with a short text saying what it
shows, its tables (:class:`Table`: labelled columns with units, rows of values — exactly
what the HTML and the PDF print) and the curves its figure draws. :meth:`Datasheet.to_dict`
holds every table and curve, so every number on the page is in the ``--json`` output.
The computations are in :mod:`~nseca.datasheet.envelope` (force–speed, Eq. 17–18,
22–23), :mod:`nseca.hardware.thermal` (the winding), :mod:`~nseca.datasheet.mechanics`
(stiffness Eq. 15–16, friction band Eq. 19–20, stroke Eq. 14),
:mod:`~nseca.datasheet.dynamics` (bandwidth, step time) and
:mod:`~nseca.datasheet.sensors` (resolutions).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from nseca import __version__
from nseca.actuator.limits import max_cable_speed
from nseca.datasheet import dynamics, envelope, mechanics, sensors
from nseca.datasheet.inputs import ActuatorInputs
from nseca.hardware.limits import RATED_FORCE, SAFETY_FRACTION, max_motor_tension
from nseca.hardware.thermal import ThermalModel

__all__ = ["Column", "Datasheet", "Section", "Table", "build_datasheet"]

#: How long a peak current is held, from ambient [s] (the thermal table's rows).
DURATIONS_S = (1.0, 10.0, 60.0, 300.0)
#: The small force [N] at which the sensors' resolutions are given in N.
SMALL_FORCE = 2.0
#: Forces [N] of the stiffness and friction tables (those below the largest rendered).
TABLE_FORCES = (1.0, 2.0, 5.0, 10.0, 20.0, 30.0, 50.0)
MASS_NOT_GIVEN = "not given in the profile"


@dataclass(frozen=True)
class Column:
    """A table column: its label and unit (empty: none)."""

    label: str
    unit: str = ""

    @property
    def header(self) -> str:
        return f"{self.label} [{self.unit}]" if self.unit else self.label


@dataclass(frozen=True)
class Table:
    """Rows of values under labelled columns; ``kind`` "key" for a table of key numbers
    (quantity, value, unit)."""

    title: str
    columns: tuple[Column, ...]
    rows: tuple[tuple[Any, ...], ...]
    kind: str = "data"
    note: str = ""

    def to_dict(self) -> dict[str, Any]:
        return {"title": self.title, "kind": self.kind, "note": self.note,
                "columns": [{"label": c.label, "unit": c.unit} for c in self.columns],
                "rows": [list(r) for r in self.rows]}


KEY_COLUMNS = (Column("quantity"), Column("value"), Column("unit"))


def key_table(title: str, rows: list[tuple[str, Any, str]], note: str = "") -> Table:
    """A key-number table: (quantity, value, unit) rows."""
    return Table(title, KEY_COLUMNS, tuple(rows), kind="key", note=note)


@dataclass(frozen=True)
class Section:
    """One part of the datasheet: its title, what it shows, its tables and curves."""

    key: str
    title: str
    text: str
    tables: tuple[Table, ...]
    curves: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        return {"key": self.key, "title": self.title, "text": self.text,
                "tables": [t.to_dict() for t in self.tables], "curves": self.curves}


@dataclass(frozen=True)
class Datasheet:
    """The datasheet of one actuator (module docstring)."""

    title: str
    subject: str
    inputs: ActuatorInputs
    sections: tuple[Section, ...]
    #: the computed parts, for the figures
    parts: dict[str, Any] = field(default_factory=dict, repr=False)

    def section(self, key: str) -> Section:
        return next(s for s in self.sections if s.key == key)

    @property
    def headline(self) -> dict[str, float]:
        """The numbers a reader looks for first (also the first table)."""
        return dict(self.parts["headline"])

    def to_dict(self) -> dict[str, Any]:
        inp = self.inputs
        return {"title": self.title, "subject": self.subject, "nseca_version": __version__,
                "design_source": inp.design_source, "profile_source": inp.profile_source,
                "design": inp.design.to_dict(), "profile": inp.profile.to_dict(),
                "headline": self.headline,
                "sections": [s.to_dict() for s in self.sections]}


def _mm(x: float) -> float:
    return 1e3 * x


def build_datasheet(inp: ActuatorInputs) -> Datasheet:
    """Every number of the datasheet of ``inp`` (module docstring); runs the small Bode
    sweeps (a few seconds)."""
    prof, mech, des = inp.profile, inp.mechanism, inp.design
    fric, rod = inp.friction, inp.rod_friction
    peak_tension = mech.peak_tension
    safety = SAFETY_FRACTION * peak_tension
    holding = max_motor_tension(prof)
    largest = min(safety, holding)
    th = ThermalModel.from_profile(prof)
    i_cont, i_peak = th.continuous_current, prof.driver.current_limit
    peak = envelope.envelope_curve(prof, i_peak, "peak")
    cont = envelope.envelope_curve(prof, min(i_cont, i_peak), "continuous",
                                   resistance=th.hot_resistance)
    stiff = mechanics.stiffness_curve(mech, prof.cable.stiffness, inp.scaled_muscle,
                                      des.fit_range.lo, des.fit_range.hi, des.target)
    band = mechanics.friction_band(mech, fric, rod, largest, prof.path.dissipative_share)
    bw = dynamics.bandwidth_vs_amplitude(inp.setup, prof, mech, fric, rod)
    steps = dynamics.step_times(prof, mech, fric, rod, largest)
    large_force = min(RATED_FORCE, largest)
    res = sensors.resolutions(prof, mech, SMALL_FORCE, large_force)
    forces = [f for f in TABLE_FORCES if f < largest]
    held = [(d, th.current_for_duration(d)) for d in DURATIONS_S]
    t_peak = th.hold_time(i_peak)
    headline = {
        "continuous_force_n": cont.stall_force_n, "peak_force_n": peak.stall_force_n,
        "continuous_current_a": i_cont, "peak_current_a": i_peak,
        "peak_current_hold_time_s": t_peak,
        "no_load_cable_speed_m_s": peak.no_load_speed_m_s,
        "max_cable_speed_m_s": max_cable_speed(prof, 0.0),
        "small_signal_bandwidth_hz": bw.small.bandwidth_hz,
        "small_signal_bandwidth_reached": bw.small.reached,
        "min_step_time_s": steps.paper_step_time_s,
        "peak_tension_n": peak_tension, "safety_limit_n": safety,
        "stroke_m": mech.stroke}
    parts = {"headline": headline, "peak": peak, "continuous": cont, "thermal": th,
             "held": held, "stiffness": stiff, "band": band, "bandwidth": bw, "steps": steps,
             "resolutions": res, "largest_force_n": largest}
    m = inp.scaled_muscle
    scale = "" if des.force_scale == 1.0 else f" at force scale S = {des.force_scale:g}"
    subject = (f"{des.muscle}{scale} · mechanism k = {mech.k:.0f} N/m, a = {_mm(mech.a):.1f} "
               f"mm, b = {_mm(mech.b):.1f} mm, c = {_mm(mech.c):.1f} mm · {inp.profile_source}")
    sections = (
        _summary(inp, headline, bw, steps),
        _passive(inp, m),
        _stiffness(stiff, forces, prof.cable.stiffness),
        _envelope(peak, cont, prof),
        _thermal(th, held, prof, t_peak),
        _bandwidth(bw),
        _steps(steps),
        _stroke(inp, band, forces, safety, largest),
        _sensors(res, prof),
        _size(inp),
    )
    return Datasheet(title=f"nseca datasheet: {des.muscle} actuator", subject=subject,
                     inputs=inp, sections=sections, parts=parts)


# -- the sections ----------------------------------------------------------------------------

def _bw_note(b: dynamics.SweepBandwidth) -> str:
    return "" if b.reached else " (lower bound: the gain stays above −3 dB on the grid)"


def _summary(inp: ActuatorInputs, h: dict[str, Any], bw: dynamics.Bandwidth,
             steps: dynamics.StepTimes) -> Section:
    des, mech = inp.design, inp.mechanism
    keys = key_table("Key numbers", [
        ("continuous cable force of the motor (winding at its temperature limit)",
         h["continuous_force_n"], "N"),
        ("peak cable force of the motor (driver current limit)", h["peak_force_n"], "N"),
        ("peak current held from ambient for", h["peak_current_hold_time_s"], "s"),
        ("largest force the actuator renders (safety limit, one third of the hard stop)",
         h["safety_limit_n"], "N"),
        ("no-load cable speed", _mm(h["no_load_cable_speed_m_s"]), "mm/s"),
        (f"small-signal force bandwidth ({bw.controller} controller){_bw_note(bw.small)}",
         h["small_signal_bandwidth_hz"], "Hz"),
        (f"minimum step time {steps.f0_n:g} → {dynamics.STEP_F1:g} N (fixed end)",
         h["min_step_time_s"], "s"),
        ("mechanism peak tension (hard stop)", h["peak_tension_n"], "N"),
        ("cable stroke to the hard stop", _mm(h["stroke_m"]), "mm")])
    design = key_table("The actuator", [
        ("muscle", des.muscle, ""), ("design", des.method, ""),
        ("design source", inp.design_source, ""), ("hardware profile", inp.profile_source, ""),
        ("spring rate k", mech.k, "N/m"), ("pulley spacing a", _mm(mech.a), "mm"),
        ("spring travel b", _mm(mech.b), "mm"), ("offset c", _mm(mech.c), "mm"),
        ("force scale S (the mechanism fits S × the muscle's passive force)",
         des.force_scale, "")])
    return Section("summary", "Summary", "What the actuator can do at a glance: forces and "
                   "speeds at the cable from the motor's current and voltage limits and the "
                   "winding's thermal model, the force loop's small-signal bandwidth on the "
                   "simulated plant and the physical minimum step time.", (keys, design))


def _passive(inp: ActuatorInputs, muscle: Any) -> Section:
    d = inp.design
    t = key_table("Match to the muscle's passive curve", [
        ("RMSE over the fit range", d.rmse, "N"), ("largest error over the fit range",
                                                   d.max_error, "N"),
        ("coefficient of determination R²", d.r_squared, ""),
        ("fit range from", _mm(d.fit_range.lo), "mm"), ("fit range to", _mm(d.fit_range.hi),
                                                        "mm"),
        ("fit range source", d.fit_range.source, ""),
        ("largest passive force over the fit range", d.peak_force, "N"),
        ("muscle rest length (optimal fiber length)", _mm(muscle.params.optimal_fiber_length)
         if d.target == "fiber" else math.nan, "mm")])
    return Section("passive", "Passive force against extension", "The mechanism's cable "
                   "tension against actuator length (Eq. 9–14) beside the muscle's passive "
                   "force (Thelen's curve, at the design's force scale) that it was designed "
                   "to match; the curve ends at the hard stop.", (t,))


def _stiffness(s: mechanics.StiffnessCurve, forces: list[float], k_c: float) -> Section:
    rows = []
    for f in forces:
        km, ks = s.at(f)
        rows.append((f, km, k_c, ks))
    t = Table("Stiffness at a few forces", (Column("force", "N"),
                                            Column("mechanism dF/dx", "N/m"),
                                            Column("cable", "N/m"), Column("in series", "N/m")),
              tuple(rows))
    return Section("stiffness", "Stiffness against force", "The mechanism's tangent "
                   "stiffness dF_c/dΔl (Eq. 15–16) against its tension over the whole spring "
                   "travel, and in series with the cable's stiffness (what the cable end "
                   "sees at a held motor); the muscle's passive stiffness over the fit range "
                   "for comparison. A muscle-like actuator is soft at low force and stiffens "
                   "as it is loaded.", (t,), {"stiffness": s.to_dict()})


def _envelope(peak: envelope.EnvelopeCurve, cont: envelope.EnvelopeCurve,
              prof: Any) -> Section:
    rows = tuple((e.name, e.current_a, e.resistance_ohm, e.stall_force_n,
                  _mm(e.corner_speed_m_s), e.corner_force_n, _mm(e.no_load_speed_m_s),
                  e.no_load_motor_speed_rpm) for e in (peak, cont))
    t = Table("Corners of the envelope", (
        Column("envelope"), Column("current", "A"), Column("winding resistance", "Ω"),
        Column("stall force", "N"), Column("corner speed", "mm/s"),
        Column("force at the corner", "N"), Column("no-load cable speed", "mm/s"),
        Column("no-load motor speed", "rpm")), rows,
        note=f"Supply {prof.driver.supply_voltage:g} V; reducer {prof.reducer.ratio:g}:1 at "
             f"efficiency {prof.reducer.efficiency:g}; wheel radius "
             f"{_mm(prof.wheel.radius):g} mm.")
    return Section("envelope", "Force–speed envelope at the cable", "The largest cable "
                   "force while winding in at each cable speed (Eq. 17–18, 22–23): up to the "
                   "corner the current limit binds (peak: the driver's; continuous: what "
                   "the winding carries indefinitely), beyond it the supply voltage against "
                   "the back-EMF, down to no force at the no-load speed. Motor friction and "
                   "the reducer's efficiency are included; the continuous envelope uses the "
                   "winding's resistance at its temperature limit.", (t,),
                   {"peak": peak.to_dict(), "continuous": cont.to_dict()})


def _thermal(th: ThermalModel, held: list[tuple[float, float]], prof: Any,
             t_peak: float) -> Section:
    i_lim = prof.driver.current_limit
    per_amp = (prof.motor.torque_constant * prof.reducer.ratio * prof.reducer.efficiency
               / prof.wheel.radius)
    tc = prof.motor.coulomb_friction * prof.reducer.ratio * prof.reducer.efficiency \
        / prof.wheel.radius
    rows = [("continuous", th.continuous_current, min(th.continuous_current, i_lim),
             max(0.0, per_amp * min(th.continuous_current, i_lim) - tc),
             "winding" if th.continuous_current <= i_lim else "driver")]
    for d, i in held:
        rows.append((f"{d:g} s from ambient", i, min(i, i_lim), max(0.0, per_amp * min(i, i_lim)
                                                                      - tc),
                     "winding" if i <= i_lim else "driver"))
    currents = Table("Current and stall force against how long they are held", (
        Column("held"), Column("current the winding allows", "A"),
        Column("current available", "A"), Column("cable stall force", "N"),
        Column("limited by")), tuple(rows),
        note=f"Driver current limit {i_lim:g} A, held {t_peak:.4g} s from ambient before the "
             f"winding reaches {th.t_max:g} °C.")
    g = prof.thermal
    params = key_table("The winding's thermal model (profile group 'thermal')", [
        ("winding-to-housing resistance R_th1", g.winding_housing_resistance, "K/W"),
        ("housing-to-ambient resistance R_th2", g.housing_ambient_resistance, "K/W"),
        ("winding time constant τ_w", g.winding_time_constant, "s"),
        ("housing time constant τ_h", g.housing_time_constant, "s"),
        ("maximum winding temperature", g.max_winding_temperature, "°C"),
        ("ambient temperature", g.ambient_temperature, "°C"),
        (f"winding resistance at {g.resistance_temperature:g} °C", prof.motor.resistance, "Ω"),
        ("winding resistance at the temperature limit", th.hot_resistance, "Ω"),
        ("copper's temperature coefficient α", g.copper_coefficient, "1/K")])
    durations = [float(x) for x in np.geomspace(0.3, 3600.0, 41)]
    curve = {"durations_s": durations,
             "currents_a": [th.current_for_duration(d) for d in durations],
             "continuous_current_a": th.continuous_current, "current_limit_a": i_lim,
             "force_per_amp_n": per_amp, "friction_force_n": tc}
    return Section("thermal", "Continuous and peak current: the winding's thermal model",
                   "A current above the continuous one heats the winding to its limit in a "
                   "finite time, from ambient: the two-node (winding, housing) model of "
                   "nseca.hardware.thermal, with the winding's resistance rising 0.39 %/K. "
                   "The defaults are typical of a 24 V motor of this size, not the paper's "
                   "motor's own values: put your motor's datasheet values in the profile.",
                   (currents, params), {"thermal": curve})


def _bandwidth(bw: dynamics.Bandwidth) -> Section:
    rows = []
    for s in (bw.small, bw.large):
        rows.append((s.name, s.bias_n, s.amplitude_n, s.bandwidth_hz,
                     "yes" if s.reached else "no (a lower bound)"))
    sweeps = Table(f"Measured bandwidth (bode experiment, {bw.controller} controller)", (
        Column("sweep"), Column("bias", "N"), Column("amplitude at the bandwidth", "N"),
        Column("−3 dB bandwidth", "Hz"), Column("gain fell below −3 dB on the grid")),
        tuple(rows))
    amps = [a for a in (0.5, 1.0, 2.0, 5.0, 10.0)]
    lines = Table("Tension-rate limit f_max(A) = Ṫ_max(B)/(2π·A)", (
        Column("amplitude A", "N"), Column(f"f_max at B = {bw.small.bias_n:g} N", "Hz"),
        Column(f"f_max at B = {bw.large.bias_n:g} N", "Hz")),
        tuple((a, bw.rate_limit(a) if a <= bw.small.bias_n else None,
               bw.rate_limit(a, large=True)) for a in amps),
        note=f"Ṫ_max = {bw.rate_small_n_s:.4g} N/s at {bw.small.bias_n:g} N and "
             f"{bw.rate_large_n_s:.4g} N/s at {bw.large.bias_n:g} N (fixed end, nominal "
             "actuator); — where A exceeds the bias (a cable cannot push).")
    return Section("bandwidth", "Force bandwidth against amplitude", "Small signals are "
                   "limited by the force loop: the −3 dB bandwidth of the closed loop "
                   "measured by the bode experiment on the simulated plant (drawn within "
                   "the profile's tolerances, with sensor noise). Large signals are limited "
                   "by physics: a sine of amplitude A needs a tension rate 2πf·A, which the "
                   "motor's speed through the actuator's stiffness bounds.", (sweeps, lines),
                   {"bandwidth": bw.to_dict()})


def _steps(st: dynamics.StepTimes) -> Section:
    rows = tuple((s, st.f0_n + s, t, _mm(x), _mm(v)) for s, t, x, v in zip(
        st.sizes_n, st.times_s, st.travel_m, st.peak_cable_speed_m_s, strict=True))
    t = Table(f"Minimum step time from {st.f0_n:g} N (fixed end)", (
        Column("step size", "N"), Column("final force", "N"), Column("minimum step time", "s"),
        Column("cable travel", "mm"), Column("peak cable speed", "mm/s")), rows)
    return Section("step", "Step time against step size", "The physical minimum time of a "
                   "force step at a fixed end: the time-optimal motion of the motor under its "
                   "current and voltage limits, from rest to rest (nseca.actuator.limits). "
                   "No controller steps faster; the step's travel grows with the step "
                   "because the mechanism is soft at low force.", (t,),
                   {"steps": st.to_dict()})


def _stroke(inp: ActuatorInputs, band: mechanics.FrictionBand, forces: list[float],
            safety: float, largest: float) -> Section:
    prof, mech, d = inp.profile, inp.mechanism, inp.design
    ss = prof.spring_sensor
    rated = min(RATED_FORCE, largest)
    stroke = key_table("Stroke", [
        ("spring sensor stroke", _mm(ss.stroke), "mm"),
        ("spring travel the sensor reads (stroke less the mounting offset)", _mm(ss.travel),
         "mm"),
        ("design's spring travel b", _mm(mech.b), "mm"),
        ("cable extension at the hard stop (spring fully compressed)", _mm(mech.stroke), "mm"),
        ("tension at the hard stop", mech.peak_tension, "N"),
        ("design's extension range from", _mm(d.fit_range.lo), "mm"),
        ("design's extension range to", _mm(d.fit_range.hi), "mm"),
        (f"extension at {rated:g} N", _mm(float(mech.extension_from_tension(rated))), "mm"),
        (f"extension at the safety limit {safety:.4g} N",
         _mm(float(mech.extension_from_tension(safety))), "mm"),
        (f"cable stretch at {rated:g} N", _mm(rated / prof.cable.stiffness), "mm")])
    rows = []
    for f in forces:
        up, down = band.at(f)
        rows.append((f, f + up, f - down, up, down, 100 * up / f))
    friction = Table("Friction band around the ideal force", (
        Column("ideal force", "N"), Column("end tension loading", "N"),
        Column("end tension unloading", "N"), Column("above", "N"), Column("below", "N"),
        Column("above", "%")), tuple(rows),
        note=f"Pulley friction: {band.dissipative_share:g} × the paper's Eq. 20 fit "
             f"(profile path.dissipative_share); guide rod {band.rod_friction_n:g} N.")
    return Section("stroke", "Stroke and friction band", "Where the hard stop is, and how "
                   "far the end tension departs from the mechanism's ideal (frictionless) "
                   "force before the pulley slides: above it while loading, below it while "
                   "unloading (Eq. 19–20 as the simulated plant applies them).",
                   (stroke, friction), {"friction_band": band.to_dict()})


def _sensors(r: sensors.Resolutions, prof: Any) -> Section:
    fs, fl = r.small_force_n, r.large_force_n
    cols = (Column("sensor"), Column("one step"), Column("unit"),
            Column(f"in force at {fs:g} N", "N"), Column(f"in force at {fl:g} N", "N"))
    rows = (
        (f"spring deflection (KSF50, {prof.spring_sensor.adc_bits} bit over "
         f"{_mm(prof.spring_sensor.stroke):g} mm)", 1e6 * r.spring_lsb_m, "µm",
         r.spring_lsb_small_n, r.spring_lsb_large_n),
        (f"motor encoder ({prof.encoder.counts_per_rev} counts/rev), as cable", 1e6
         * r.encoder_cable_m, "µm", r.encoder_small_n, r.encoder_large_n),
        (f"motor current ({prof.current_sensor.adc_bits} bit over ±{r.current_range_a:g} A)",
         r.current_lsb_a, "A", r.current_lsb_n, r.current_lsb_n),
        (f"cable tension (BSLS-1, {prof.tension_sensor.adc_bits} bit over "
         f"±{r.tension_range_n:.4g} N)", r.tension_lsb_n, "N", r.tension_lsb_n,
         r.tension_lsb_n))
    t = Table("Sensor resolutions", cols, rows,
              note=f"Spring sensor noise {1e6 * r.spring_noise_m:g} µm RMS; tension sensor "
                   f"precision {r.tension_precision_n:.3g} N (0.03 % of full scale). The "
                   "current's force is at stall, through k_t, the reducer and the wheel.")
    return Section("sensors", "Sensor resolutions", "One step of each sensor as the "
                   "simulated plant quantizes it, and what it means in cable force at a small "
                   "and a large force (the spring sensor through dF/dξ of the mechanism, the "
                   "encoder through the series stiffness).", (t,))


def _size(inp: ActuatorInputs) -> Section:
    mech = inp.mechanism
    t = key_table("Mass and size", [
        ("mechanism width a (pulley spacing)", _mm(mech.a), "mm"),
        ("mechanism height b + c", _mm(mech.b + mech.c), "mm"),
        ("motor, reducer and frame mass", MASS_NOT_GIVEN, ""),
        ("motor and reducer size", MASS_NOT_GIVEN, "")])
    return Section("size", "Mass and size", "The profile describes the parts' electrical and "
                   "mechanical constants, not their mass or outline; the mechanism's size "
                   "follows from the design.", (t,))
