"""Rig identification: the constants a controller needs, fitted to the logs of the
``identify-rig`` protocol (:mod:`nseca.sim.experiments.identify_rig`) with the nominal
values of the datasheet and the design (paper §4.1, Eq. 14, 17–23; §5.2, Eq. 19–21).

Only what a rig logs is read: ``t``, the current command (``i_ref`` when logged, else
``cmd_current``), the encoder ``meas_motor_angle``, the KSF50 ``meas_spring_deflection``,
the BSLS-1 ``meas_tension`` and the driver's ``meas_motor_current`` (optional; the
simulated plant's true states in a simulated log are never read); ``meta["phase"]`` says
which phase a log is, and a staircase log's ``meta["windows"]`` lists its held levels
``[t_begin, t_end, branch, level]``. Several logs of one phase are pooled. Samples with
a NaN are dropped (and the derivatives whose window holds one). r and k_gear (the wheel
radius and the reducer ratio) are taken as known; everything else comes from the data.

1. **Motor and reducer** (phases ``free-run`` and ``taut-ramps``). Eq. 17 + 23 with the
   plant's friction (:mod:`nseca.motor_kernels`), J·ω̇ = −k_t·i + F·r/k_gear − b·ω −
   τ_c·σ − (1/η − 1)·F·(r/k_gear)·σ, σ = σ(ω/ω_ε) the smooth sign with the nominal ω_ε
   (θ_m positive pays out; a positive current winds in), divided by k_t is linear in
   five unknowns (all ≥ 0):

       i = A·F − G·F·σ − B·ω − C·σ − D·ω̇,
       A = r/(k_gear·k_t), G = A·(1/η − 1), B = b/k_t, C = τ_c/k_t, D = J/k_t,

   with ω and ω̇ from a Savitzky–Golay fit to the encoder angle, F the BSLS-1 reading
   (0 on the slack cable) and i the driver's measured current, smoothed by the same
   filter (the command when no measurement is logged: the driver's current loop lags a
   changing back-EMF by ≈ k_t·ω̇/(R·ω_c), which the command would put into J/k_t).
   Winding in (σ = −1) the slope dI/dF is A + G = r/(k_gear·η·k_t); paying out
   (σ = +1) A − G = (r/k_gear)(2 − 1/η)/k_t: the two directions give k_t = (r/k_gear)/A and
   η = A/(A + G) separately. Fitted by bounded linear least squares
   (:func:`scipy.optimize.lsq_linear`) on the samples where the motor turns
   (|ω| ≥ 3·ω_ε, so that the regularization of the sign hardly matters) and
   away from current steps (the filters' windows); standard errors cluster-robust over
   0.2 s blocks (the samples of a block are not independent). The efficiencies per
   direction are reported with the fitted k_t: η_in = A/(A + G) (driving the load) and
   the back-driven η_out = (A − G)/A; with one k_t for both directions the plant's model
   ties them, η_out = 2 − 1/η_in.
2. **Cable stiffness** (phase ``stick``). While the pulley sticks, ξ is constant, so the
   cable stretch of Eq. 18, e = Δl_mt − Δl(ξ) − (r/k_gear)·θ_m (end fixed), changes with
   θ_m alone and T = k_c·e: k_c = −(dT/dθ_m)/(r/k_gear), by least squares with one
   intercept per stuck segment (absorbing Δl(ξ) and the encoder's zero; the KSF50's noise
   therefore never enters the regressor). A 0.1 s block is stuck while the KSF50 reading
   (51-sample mean) stays within half an ADC step, and so do its neighbours; a segment's
   readings at its start and end agree within a quarter step (no creep).
3. **Pulley-loss split** (phase ``staircase``). At a held level the pulley rests on its
   friction branch: loading F_c = T·(1 − β·k1(T)) − F_rod/(cos α + cos β_ξ), unloading
   F_c = T·(1 + β·k1(T)) + F_rod/(cos α + cos β_ξ), with k1 the reference Eq. 20 shape
   (default the paper's fit, clamped as :class:`~nseca.mechanism.PulleyFriction` does),
   β the dissipative share of it and F_rod the guide rod's Coulomb friction
   (``pulley.coulomb_friction``, fitted); the true spring-side tension is
   F_c = (1 + e)·F_c,nominal(ξ) (Eq. 9–13 with the nominal k, a, b, c), e the spring-rate
   error, and ξ = b − (s − δ) from the KSF50 reading s with an offset δ. (e, β, F_rod, δ)
   are fitted by bounded nonlinear least squares (:func:`scipy.optimize.least_squares`) to
   the pairs; δ is dropped (0) when the pairs cannot separate it from e. A KSF50 gain
   error scales the deflection as e scales the force: for a near-linear mechanism the two
   cannot be told apart, and e carries both.

A quantity the logs cannot determine (a phase missing, too few levels, no motion, a
standard error beyond half its value) is reported as ``"not identifiable from these
logs: <reason>"`` instead of a number; the others are still fitted (a fixed quantity at
its nominal value, said in the note). SI units.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np
from scipy.optimize import least_squares, lsq_linear
from scipy.signal import savgol_coeffs

from nseca.errors import ParameterError
from nseca.hardware import HardwareProfile
from nseca.mechanism import PulleyFriction, TriangularSpringMechanism

__all__ = ["PHASES", "Estimate", "RigIdentification", "identify_rig"]

#: The phases the fits read (:mod:`nseca.sim.experiments.identify_rig`).
PHASES = ("free-run", "taut-ramps", "stick", "staircase")
NOT_IDENTIFIABLE = "not identifiable from these logs"
#: Columns every log needs, and the optional ones.
REQUIRED = ("t", "meas_motor_angle", "meas_tension", "meas_spring_deflection")
#: Savitzky–Golay window [samples] and order of the encoder's derivatives.
SG_WINDOW = 31
SG_ORDER = 3
#: A motor "turns" above this multiple of the friction's regularization speed ω_ε.
MOVING = 3.0
#: Samples dropped after a current step (beyond the SG half-window) [s].
STEP_SETTLE = 0.005
#: Tension [N] below which the cable counts as slack / above which as taut.
SLACK_TENSION = 0.5
TAUT_TENSION = 0.5
#: Cluster length [s] of the cluster-robust standard errors.
CLUSTER = 0.2
#: Fewest samples per direction / tension span [N] that identify k_t and η.
MIN_SAMPLES = 200
MIN_SPAN = 3.0
#: The KSF50 reading (51-sample mean) of a stuck pulley moves by at most this many ADC
#: steps in 0.1 s (stuck: ≈ 0.1–0.3 from the noise; sliding at the stick phase's rates:
#: ≥ 1).
STUCK_STEPS = 0.5
#: A value whose standard error exceeds this fraction of it is not identified.
MAX_RELATIVE_SE = 0.5


class LogLike(Protocol):
    """What the fits need of a log (:class:`~nseca.sim.runlog.RunLog` provides it)."""

    meta: dict[str, Any]

    def __getitem__(self, name: str) -> np.ndarray: ...

    def __contains__(self, name: object) -> bool: ...


@dataclass(frozen=True)
class Estimate:
    """One identified quantity: ``value`` [``unit``] with its standard error ``stderr``
    (None where not identified; then ``reason`` says why), the ``data`` it came from and
    a ``note``."""

    name: str
    unit: str
    value: float | None = None
    stderr: float | None = None
    reason: str | None = None
    data: str = ""
    note: str = ""

    @property
    def identified(self) -> bool:
        return self.value is not None

    @property
    def interval(self) -> tuple[float, float] | None:
        """The ≈ 95 % interval value ± 1.96·stderr, or None."""
        if self.value is None or self.stderr is None:
            return None
        return (self.value - 1.96 * self.stderr, self.value + 1.96 * self.stderr)

    def to_dict(self) -> dict[str, Any]:
        d: dict[str, Any] = {"unit": self.unit, "data": self.data}
        if self.value is None:
            d["value"] = f"{NOT_IDENTIFIABLE}: {self.reason}"
        else:
            d["value"] = self.value
            d["stderr"] = self.stderr
            d["interval_95"] = list(self.interval) if self.interval else None
        if self.note:
            d["note"] = self.note
        return d


def _missing(name: str, unit: str, reason: str, data: str = "") -> Estimate:
    return Estimate(name, unit, reason=reason, data=data)


#: The fields of :class:`RigIdentification`, with their units, in order.
QUANTITIES = {
    "torque_constant": "N·m/A",
    "efficiency": "1",
    "efficiency_winding_in": "1",
    "efficiency_paying_out": "1",
    "coulomb_friction": "N·m",
    "viscous_friction": "N·m·s/rad",
    "inertia": "kg·m²",
    "cable_stiffness": "N/m",
    "spring_rate_error": "1",
    "dissipative_share": "1",
    "rod_friction": "N",
    "sensor_offset": "m",
}


@dataclass(frozen=True)
class RigIdentification:
    """The rig's identified constants (module docstring), each an :class:`Estimate`:
    ``torque_constant`` k_t, ``efficiency`` η (the symmetric one the plant uses),
    ``efficiency_winding_in`` and ``efficiency_paying_out`` (per direction),
    ``coulomb_friction`` τ_c and ``viscous_friction`` b of the motor + reducer,
    ``inertia`` J at the motor shaft (rotor + gearhead + wheel/k_gear²),
    ``cable_stiffness`` k_c, ``spring_rate_error`` e (true k = (1 + e)·k_nominal),
    ``dissipative_share`` β (true pulley friction = β × the reference Eq. 20 fit),
    ``rod_friction`` F_rod and ``sensor_offset`` δ of the KSF50; ``fits``: residuals and
    sample counts per fit; ``phases``: the phases found; ``reference_friction``: the
    Eq. 20 shape β scales."""

    torque_constant: Estimate
    efficiency: Estimate
    efficiency_winding_in: Estimate
    efficiency_paying_out: Estimate
    coulomb_friction: Estimate
    viscous_friction: Estimate
    inertia: Estimate
    cable_stiffness: Estimate
    spring_rate_error: Estimate
    dissipative_share: Estimate
    rod_friction: Estimate
    sensor_offset: Estimate
    fits: dict[str, Any] = field(default_factory=dict)
    phases: tuple[str, ...] = ()
    reference_friction: PulleyFriction | None = None

    def estimates(self) -> dict[str, Estimate]:
        return {name: getattr(self, name) for name in QUANTITIES}

    def values(self) -> dict[str, float]:
        """``{name: value}``, NaN where not identified."""
        return {n: (e.value if e.value is not None else math.nan)
                for n, e in self.estimates().items()}

    @property
    def pulley_friction(self) -> PulleyFriction | None:
        """The identified true pulley friction β × the reference fit,
        PulleyFriction(β·u, v, β·w), or None if β is not identified."""
        b = self.dissipative_share.value
        f = self.reference_friction
        if b is None or f is None:
            return None
        return PulleyFriction(b * f.u, f.v, b * f.w, f.k1_max)

    def profile_changes(self) -> dict[str, float]:
        """The identified values as :meth:`HardwareProfile.replace
        <nseca.hardware.HardwareProfile.replace>` keys (``"motor.torque_constant"``, ...;
        the identified ones only). The inertia is the total J at the motor shaft, not
        split into its parts: it is not among them."""
        keys = {"torque_constant": "motor.torque_constant", "efficiency": "reducer.efficiency",
                "coulomb_friction": "motor.coulomb_friction",
                "viscous_friction": "motor.viscous_friction",
                "cable_stiffness": "cable.stiffness", "rod_friction": "pulley.coulomb_friction",
                "spring_rate_error": "path.spring_rate_error",
                "dissipative_share": "path.dissipative_share",
                "sensor_offset": "path.sensor_offset"}
        return {key: float(e.value) for name, key in keys.items()
                if (e := getattr(self, name)).value is not None}

    def format(self) -> str:
        """One line per quantity: value ± standard error, or why it is not identifiable."""
        lines = []
        for n, e in self.estimates().items():
            unit = "" if e.unit == "1" else f" {e.unit}"
            if e.value is None:
                lines.append(f"  {n:24s} {NOT_IDENTIFIABLE}: {e.reason}")
            else:
                se = "" if e.stderr is None else f" ± {e.stderr:.2g}"
                lines.append(f"  {n:24s} {e.value:.6g}{se}{unit}")
        return "\n".join(lines)

    def to_dict(self) -> dict[str, Any]:
        pf = self.pulley_friction
        return {**{n: e.to_dict() for n, e in self.estimates().items()},
                "pulley_friction": None if pf is None else pf.to_dict(),
                "reference_friction": (None if self.reference_friction is None
                                       else self.reference_friction.to_dict()),
                "phases": list(self.phases), "fits": self.fits}


# --- reading the logs ----------------------------------------------------------------------

@dataclass
class _Log:
    """One log's columns as float arrays (NaN where missing)."""

    index: int
    phase: str
    t: np.ndarray
    i: np.ndarray
    theta: np.ndarray
    tension: np.ndarray
    spring: np.ndarray
    i_meas: np.ndarray | None
    meta: Mapping[str, Any]

    @property
    def dt(self) -> float:
        d = np.diff(self.t[np.isfinite(self.t)])
        return float(np.median(d)) if d.size else math.nan


def _read(logs: Iterable[LogLike]) -> list[_Log]:
    out = []
    for j, log in enumerate(logs):
        meta = getattr(log, "meta", None)
        if not isinstance(meta, Mapping):
            raise ParameterError(f"logs[{j}]", type(log).__name__,
                                 "a RunLog (columns and meta)", owner="identify_rig")
        phase = meta.get("phase")
        if phase not in PHASES:
            raise ParameterError(f"logs[{j}].meta['phase']", phase,
                                 f"one of {', '.join(PHASES)}", owner="identify_rig")
        for col in REQUIRED:
            if col not in log:
                raise ParameterError(f"logs[{j}] ({phase})", f"no column {col!r}",
                                     f"a log with the columns {', '.join(REQUIRED)} and "
                                     "i_ref or cmd_current", owner="identify_rig")
        if "i_ref" in log:
            i = np.asarray(log["i_ref"], dtype=float)
        elif "cmd_current" in log:
            i = np.asarray(log["cmd_current"], dtype=float)
        else:
            raise ParameterError(f"logs[{j}] ({phase})", "no column 'i_ref' or "
                                 "'cmd_current'", "a log with the current command",
                                 owner="identify_rig")
        out.append(_Log(j, str(phase), np.asarray(log["t"], dtype=float), i,
                        np.asarray(log["meas_motor_angle"], dtype=float),
                        np.asarray(log["meas_tension"], dtype=float),
                        np.asarray(log["meas_spring_deflection"], dtype=float),
                        (np.asarray(log["meas_motor_current"], dtype=float)
                         if "meas_motor_current" in log else None), meta))
    return out


def _moving_mean(x: np.ndarray, n: int) -> np.ndarray:
    """Centered n-sample mean (NaN near the ends and where the window holds a NaN)."""
    k = np.ones(n) / n
    out = np.convolve(x, k, mode="same")
    h = n // 2
    out[:h] = np.nan
    out[len(x) - h:] = np.nan
    return out


def _derivatives(theta: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """(ω, ω̇) from a Savitzky–Golay fit to θ (NaN near the ends and NaN samples)."""
    w = SG_WINDOW if theta.size >= SG_WINDOW else (theta.size // 2) * 2 - 1
    if w < SG_ORDER + 2:
        nan = np.full(theta.shape, np.nan)
        return nan, nan.copy()
    c1 = savgol_coeffs(w, SG_ORDER, deriv=1, delta=dt, use="conv")
    c2 = savgol_coeffs(w, SG_ORDER, deriv=2, delta=dt, use="conv")
    om = np.convolve(theta, c1, mode="same")
    acc = np.convolve(theta, c2, mode="same")
    h = w // 2
    for a in (om, acc):
        a[:h] = np.nan
        a[theta.size - h:] = np.nan
    return om, acc


def _smooth(x: np.ndarray) -> np.ndarray:
    """The Savitzky–Golay smoothing of ``x`` (window and order of :func:`_derivatives`)."""
    w = SG_WINDOW if x.size >= SG_WINDOW else (x.size // 2) * 2 - 1
    if w < SG_ORDER + 2:
        return np.full(x.shape, np.nan)
    out = np.convolve(x, savgol_coeffs(w, SG_ORDER, use="conv"), mode="same")
    out[: w // 2] = np.nan
    out[x.size - w // 2:] = np.nan
    return out


def _near_steps(i: np.ndarray, dt: float) -> np.ndarray:
    """Samples within the SG half-window + STEP_SETTLE of a current step (a jump of more
    than 1 mA in one tick: the ramps change by ≤ 0.2 mA)."""
    jump = np.zeros(i.size, dtype=bool)
    d = np.abs(np.diff(i))
    jump[1:] = ~(d <= 1e-3)  # NaN counts as a step
    h = SG_WINDOW // 2 + max(1, round(STEP_SETTLE / dt))
    k = np.ones(2 * h + 1)
    return np.convolve(jump.astype(float), k, mode="same") > 0


def _sigma(z: np.ndarray) -> np.ndarray:
    """The plant's smooth sign z/√(1 + z²) (:data:`nseca.motor_kernels.ALGEBRAIC`)."""
    return z / np.sqrt(1.0 + z * z)


def _clusters(t: np.ndarray, index: int) -> np.ndarray:
    return index * 1_000_000 + np.floor(t / CLUSTER).astype(np.int64)


def _robust_cov(x: np.ndarray, r: np.ndarray, groups: np.ndarray) -> np.ndarray:
    """Cluster-robust covariance (X'X)⁻¹ (Σ_g X_g' r_g r_g' X_g) (X'X)⁻¹ · G/(G − 1)."""
    xtx_inv = np.linalg.pinv(x.T @ x)
    _, inv = np.unique(groups, return_inverse=True)
    g = int(inv.max()) + 1
    s = np.zeros((g, x.shape[1]))
    np.add.at(s, inv, x * r[:, None])
    meat = s.T @ s
    return xtx_inv @ meat @ xtx_inv * (g / max(g - 1, 1))


def _delta(fun: Any, p: np.ndarray, cov: np.ndarray) -> tuple[float, float]:
    """fun(p) and its standard error by the delta method (numerical gradient)."""
    v = float(fun(p))
    grad = np.zeros(p.size)
    for k in range(p.size):
        h = 1e-6 * max(abs(p[k]), 1e-12)
        q1, q2 = p.copy(), p.copy()
        q1[k] += h
        q2[k] -= h
        grad[k] = (fun(q1) - fun(q2)) / (2 * h)
    var = float(grad @ cov @ grad)
    return v, math.sqrt(max(var, 0.0))


def _checked(est: Estimate) -> Estimate:
    """``est``, or not identifiable if its standard error exceeds MAX_RELATIVE_SE of it."""
    if est.value is None or est.stderr is None:
        return est
    if not (math.isfinite(est.value) and math.isfinite(est.stderr)):
        return _missing(est.name, est.unit, "the fit gave no finite value", est.data)
    if est.stderr > MAX_RELATIVE_SE * abs(est.value):
        return _missing(est.name, est.unit,
                        f"the data leave it undetermined ({est.value:.4g} ± "
                        f"{est.stderr:.2g} {est.unit}, standard error > "
                        f"{MAX_RELATIVE_SE:.0%} of the value)", est.data)
    return est


# --- 1. motor and reducer ----------------------------------------------------------------

def _motor_samples(logs: list[_Log], profile: HardwareProfile) -> dict[str, np.ndarray]:
    """The regression's samples of the free-run and taut-ramps logs (module docstring)."""
    w_eps = profile.motor.friction_speed
    cols: dict[str, list[np.ndarray]] = {k: [] for k in
                                         ("i", "f", "om", "acc", "t", "group", "taut")}
    for lg in logs:
        if lg.phase not in ("free-run", "taut-ramps"):
            continue
        dt = lg.dt
        if not (math.isfinite(dt) and dt > 0):
            continue
        om, acc = _derivatives(lg.theta, dt)
        ok = np.isfinite(om) & np.isfinite(acc) & np.isfinite(lg.i) & np.isfinite(lg.t)
        ok &= np.abs(om) >= MOVING * w_eps
        ok &= ~_near_steps(lg.i, dt)
        # the current the motor had: the driver's measurement (smoothed like θ), not the
        # command — the driver's current loop lags a changing back-EMF by k_t·ω̇/(R·ω_c),
        # which would add ≈ 55 % to J/k_t; without a measurement, the command
        cur = lg.i if lg.i_meas is None else _smooth(lg.i_meas)
        ok &= np.isfinite(cur)
        ten = lg.tension
        taut = lg.phase == "taut-ramps"
        with np.errstate(invalid="ignore"):
            ok &= (ten >= TAUT_TENSION) if taut else (np.abs(ten) < SLACK_TENSION)
        f = np.where(ok, ten, 0.0) if taut else np.zeros(ten.size)
        for k, v in (("i", cur), ("f", f), ("om", om), ("acc", acc), ("t", lg.t)):
            cols[k].append(v[ok])
        cols["group"].append(_clusters(lg.t[ok], lg.index))
        cols["taut"].append(np.full(int(ok.sum()), taut))
    return {k: (np.concatenate(v) if v else np.zeros(0)) for k, v in cols.items()}


def _fit_motor(logs: list[_Log], profile: HardwareProfile) -> tuple[dict[str, Estimate],
                                                                     dict[str, Any]]:
    rn = profile.wheel.radius / profile.reducer.ratio
    kt_nom = profile.motor.torque_constant
    w_eps = profile.motor.friction_speed
    s = _motor_samples(logs, profile)
    names = ("A", "G", "B", "C", "D")
    n_free = int(np.sum(~s["taut"])) if s["taut"].size else 0
    sig = _sigma(s["om"] / w_eps)
    taut = s["taut"].astype(bool)
    win = taut & (sig < -0.9)
    wout = taut & (sig > 0.9)

    def span(sel: np.ndarray) -> float:
        return float(np.ptp(s["f"][sel])) if np.any(sel) else 0.0

    data_motor = (f"free-run: {n_free} samples; taut-ramps: {int(win.sum())} winding in "
                  f"({span(win):.3g} N span), {int(wout.sum())} paying out "
                  f"({span(wout):.3g} N span)")
    reasons: dict[str, str] = {}
    if not any(lg.phase == "taut-ramps" for lg in logs):
        reasons["A"] = reasons["G"] = "no taut-ramps log (the tension against the current " \
                                      "in both directions)"
    else:
        for sel, what in ((win, "winding in"), (wout, "paying out")):
            if int(sel.sum()) < MIN_SAMPLES or span(sel) < MIN_SPAN:
                reasons.setdefault("A", f"too little taut motion {what} ({int(sel.sum())} "
                                        f"samples over {span(sel):.3g} N; need "
                                        f">= {MIN_SAMPLES} over >= {MIN_SPAN:g} N)")
                reasons["G"] = reasons["A"]
    moving_free = ~taut
    if not any(lg.phase == "free-run" for lg in logs):
        reasons["D"] = "no free-run log (the accelerations of the slack motor)"
        if "A" in reasons:
            reasons["B"] = reasons["C"] = "no free-run log and no usable taut-ramps"
    else:
        speeds = np.abs(s["om"][moving_free])
        if speeds.size < MIN_SAMPLES:
            reasons.setdefault("D", f"the slack motor hardly turned ({speeds.size} samples "
                                    f"above {MOVING * w_eps:g} rad/s)")
            if "A" in reasons:
                reasons["B"] = reasons["C"] = reasons["D"]
        else:
            if float(np.std(speeds)) < 50.0:
                reasons["B"] = ("the free-run speeds hardly vary (std "
                                f"{float(np.std(speeds)):.3g} rad/s): b and τ_c cannot be "
                                "told apart")
            if int(np.sum(np.abs(s["acc"][moving_free]) > 100.0)) < 100:
                reasons.setdefault("D", "no accelerations above 100 rad/s² in the free run")
    # nominal values (current units) of the quantities held fixed
    nominal = {"A": rn / kt_nom,
               "G": rn / kt_nom * (1.0 / profile.reducer.efficiency - 1.0),
               "B": profile.motor.viscous_friction / kt_nom,
               "C": profile.motor.coulomb_friction / kt_nom,
               "D": profile.motor_inertia_total / kt_nom}
    # without usable taut data (no A, G) the free run alone is fitted
    use = ~taut if "A" in reasons else np.ones(taut.size, dtype=bool)
    x_all = np.column_stack([s["f"], -s["f"] * sig, -s["om"], -sig, -s["acc"]])[use]
    y = s["i"][use]
    groups = s["group"][use]
    free = [k for k, nm in enumerate(names) if nm not in reasons]
    fits: dict[str, Any] = {"motor_samples": int(y.size), "motor_data": data_motor}
    p = np.array([nominal[nm] for nm in names])
    cov = np.zeros((5, 5))
    if free and y.size > len(free) + 2:
        fixed = [k for k in range(5) if k not in free]
        yy = y - x_all[:, fixed] @ p[fixed] if fixed else y
        xf = x_all[:, free]
        scale = np.sqrt(np.mean(xf**2, axis=0))
        scale[scale == 0] = 1.0
        res = lsq_linear(xf / scale, yy, bounds=(0.0, np.inf), method="bvls")
        p[free] = res.x / scale
        r = yy - xf @ p[free]
        cf = _robust_cov(xf, r, groups)
        for a, ka in enumerate(free):
            for b, kb in enumerate(free):
                cov[ka, kb] = cf[a, b]
        fits["motor_rmse_a"] = float(np.sqrt(np.mean(r**2)))
        fits["motor_fixed"] = {names[k]: float(p[k]) for k in fixed}
    else:
        for nm in names:
            reasons.setdefault(nm, "no samples where the motor turns")
    est: dict[str, Estimate] = {}
    data_in = f"taut-ramps: {int(win.sum())} samples winding in, {int(wout.sum())} paying out"

    def put(name: str, unit: str, needs: tuple[str, ...], fun: Any, data: str,
            note: str = "") -> None:
        missing = [reasons[nm] for nm in needs if nm in reasons]
        if missing:
            est[name] = _missing(name, unit, missing[0], data)
            return
        v, se = _delta(fun, p, cov)
        est[name] = _checked(Estimate(name, unit, v, se, data=data, note=note))

    kt_note = ("" if "A" not in reasons else
               f"in torque units with the nominal k_t = {kt_nom:g} N·m/A (k_t is not "
               "identifiable from these logs)")

    def kt_of(q: np.ndarray) -> float:
        return kt_nom if "A" in reasons else rn / q[0]

    put("torque_constant", "N·m/A", ("A",), lambda q: rn / q[0], data_in,
        "k_t = (r/k_gear)/A: from the slopes of both directions")
    put("efficiency", "1", ("A", "G"), lambda q: q[0] / (q[0] + q[1]), data_in,
        "the plant's symmetric η: winding in k_t·i = F·r/(k_gear·η) + τ_c + b|ω|, paying "
        "out k_t·i = F·(r/k_gear)(2 − 1/η) − τ_c − bω")
    put("efficiency_winding_in", "1", ("A", "G"), lambda q: q[0] / (q[0] + q[1]), data_in,
        "driving the load, with the fitted k_t")
    put("efficiency_paying_out", "1", ("A", "G"), lambda q: (q[0] - q[1]) / q[0], data_in,
        "back-driven, with the fitted k_t (the plant's model: 2 − 1/η)")
    data_free = f"free-run: {n_free} samples" + ("" if "A" in reasons else f"; {data_in}")
    put("coulomb_friction", "N·m", ("C",), lambda q: q[3] * kt_of(q), data_free, kt_note)
    put("viscous_friction", "N·m·s/rad", ("B",), lambda q: q[2] * kt_of(q), data_free,
        kt_note)
    put("inertia", "kg·m²", ("D",), lambda q: q[4] * kt_of(q), data_free,
        kt_note or "J at the motor shaft: rotor + gearhead + wheel/k_gear²")
    fits["motor_current_units"] = {nm: float(p[k]) for k, nm in enumerate(names)}
    return est, fits


# --- 2. cable stiffness --------------------------------------------------------------------

def _fit_cable(logs: list[_Log], profile: HardwareProfile) -> tuple[Estimate, dict[str, Any]]:
    rn = profile.wheel.radius / profile.reducer.ratio
    ks = profile.spring_sensor
    lsb = ks.stroke / (2**ks.adc_bits - 1)
    stick = [lg for lg in logs if lg.phase == "stick"]
    name, unit = "cable_stiffness", "N/m"
    if not stick:
        return _missing(name, unit, "no stick log (the pulley held while the motor "
                                    "moves)"), {}
    th_all, t_all, grp, seg_id = [], [], [], []
    n_seg = 0
    for lg in stick:
        dt = lg.dt
        if not (math.isfinite(dt) and dt > 0):
            continue
        sm = _moving_mean(lg.spring, 51)
        ok = np.isfinite(sm) & np.isfinite(lg.theta) & np.isfinite(lg.tension)
        with np.errstate(invalid="ignore"):
            ok &= lg.tension >= TAUT_TENSION
        block = max(1, round(0.1 / dt))
        nb = lg.t.size // block
        stuck = np.zeros(nb, dtype=bool)
        med = np.full(nb, np.nan)
        for b in range(nb):
            sl = slice(b * block, (b + 1) * block)
            okb = ok[sl]
            if okb.sum() < 0.8 * block:
                continue
            smb = sm[sl][okb]
            med[b] = float(np.median(smb))
            stuck[b] = float(np.ptp(smb)) <= STUCK_STEPS * lsb
        # a block whose neighbours stick too (the pulley starts and stops sliding within a
        # block); runs of them at one spring reading form a segment
        stuck[1:-1] &= stuck[:-2] & stuck[2:]
        stuck[[0, -1]] = False
        b = 0
        while b < nb:
            if not stuck[b]:
                b += 1
                continue
            e = b
            while e + 1 < nb and stuck[e + 1] and abs(med[e + 1] - med[b]) <= STUCK_STEPS * lsb:
                e += 1
            sl = slice(b * block, (e + 1) * block)
            sel = ok[sl]
            th = lg.theta[sl][sel]
            ten = lg.tension[sl][sel]
            # no creep either: the reading's mean at the start and the end of the segment
            # agree within a quarter ADC step (the sensor's noise dithers its steps; a
            # micrometre of pulley motion is k_c·(cos α + cos β)·1 µm ≈ 0.06 N of tension)
            sp = lg.spring[sl][sel]
            q = max(1, sp.size // 5)
            creep = abs(float(np.mean(sp[-q:]) - np.mean(sp[:q])))
            if th.size >= 50 and np.ptp(th) >= 0.02 and np.ptp(ten) >= 0.05 \
                    and creep <= 0.25 * lsb:
                th_all.append(th)
                t_all.append(ten)
                grp.append(_clusters(lg.t[sl][sel], lg.index))
                seg_id.append(np.full(th.size, n_seg))
                n_seg += 1
            b = e + 1
    if n_seg == 0:
        return _missing(name, unit, "the pulley never stuck while the motor moved (the "
                                    "KSF50 reading changed in every stick segment)"), {}
    th = np.concatenate(th_all)
    ten = np.concatenate(t_all)
    sid = np.concatenate(seg_id)
    groups = np.concatenate(grp)
    # demean per segment (one intercept each): T − T̄_seg = −k_c·rn·(θ − θ̄_seg)
    thd, td = th.copy(), ten.copy()
    for k in range(n_seg):
        m = sid == k
        thd[m] -= thd[m].mean()
        td[m] -= td[m].mean()
    x = -rn * thd[:, None]
    kc = float((x[:, 0] @ td) / (x[:, 0] @ x[:, 0]))
    r = td - x[:, 0] * kc
    cov = _robust_cov(x, r, groups)
    se = math.sqrt(max(float(cov[0, 0]), 0.0))
    data = f"stick: {n_seg} stuck segments, {th.size} samples, tension span " \
           f"{float(np.ptp(ten)):.3g} N"
    est = Estimate(name, unit, kc, se, data=data,
                   note="Eq. 18 with ξ held while the pulley sticks: dT = −k_c·(r/k_gear)·dθ_m")
    if kc <= 0:
        return _missing(name, unit, f"the tension did not rise as the cable was wound in "
                                    f"(slope {kc:.3g} N/m)", data), {}
    per_segment = []
    for k in range(n_seg):  # each segment's own k_c: a check of the cable's linearity
        m = sid == k
        per_segment.append(float((thd[m] @ td[m]) / (-rn * (thd[m] @ thd[m]))))
    return _checked(est), {"cable_segments": n_seg,
                           "cable_rmse_n": float(np.sqrt(np.mean(r**2))),
                           "cable_stiffness_per_segment": per_segment,
                           "cable_segment_tension_n": [float(np.mean(ten[sid == k]))
                                                       for k in range(n_seg)]}


# --- 3. pulley-loss split ------------------------------------------------------------------

def _pairs(logs: list[_Log]) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[str]]:
    """(tension, KSF50 reading, branch sign (+1 loading, −1 unloading), problems) of the
    staircase logs' held levels."""
    tt, ss, bb, problems = [], [], [], []
    for lg in logs:
        if lg.phase != "staircase":
            continue
        windows = lg.meta.get("windows")
        if not isinstance(windows, (list, tuple)):
            problems.append(f"log {lg.index} has no 'windows' metadata")
            continue
        for w in windows:
            try:
                t0, t1, branch = float(w[0]), float(w[1]), str(w[2])
            except (TypeError, ValueError, IndexError):
                problems.append(f"log {lg.index}: a window {w!r} is not [t0, t1, branch, ...]")
                continue
            if branch not in ("loading", "unloading"):
                problems.append(f"log {lg.index}: branch {branch!r}")
                continue
            sel = (lg.t >= t0 - 1e-9) & (lg.t <= t1 + 1e-9)
            sel &= np.isfinite(lg.tension) & np.isfinite(lg.spring)
            if sel.sum() < 10:
                continue
            tt.append(float(np.mean(lg.tension[sel])))
            ss.append(float(np.mean(lg.spring[sel])))
            bb.append(1.0 if branch == "loading" else -1.0)
    return np.array(tt), np.array(ss), np.array(bb), problems


def _fit_split(logs: list[_Log], mech: TriangularSpringMechanism,
               ref: PulleyFriction) -> tuple[dict[str, Estimate], dict[str, Any]]:
    names = {"spring_rate_error": "1", "dissipative_share": "1", "rod_friction": "N",
             "sensor_offset": "m"}
    if not any(lg.phase == "staircase" for lg in logs):
        why = "no staircase log (held loading and unloading levels)"
        return {n: _missing(n, u, why) for n, u in names.items()}, {}
    ten, s, sign, problems = _pairs(logs)
    n_l, n_u = int(np.sum(sign > 0)), int(np.sum(sign < 0))
    data = f"staircase: {n_l} loading and {n_u} unloading levels"
    if n_l < 2 or n_u < 2 or ten.size < 5:
        why = (f"too few held levels ({n_l} loading, {n_u} unloading; need >= 2 of each "
               "and >= 5 in all)" + (f"; {'; '.join(problems)}" if problems else ""))
        return {n: _missing(n, u, why, data) for n, u in names.items()}, {}
    ok = ten > 0
    ten, s, sign = ten[ok], s[ok], sign[ok]
    k1 = np.asarray(ref.effective_k1(ten), dtype=float)
    b = mech.b

    def model(p: np.ndarray, with_offset: bool) -> np.ndarray:
        e, beta, frod = p[0], p[1], p[2]
        delta = p[3] if with_offset else 0.0
        xi = np.clip(b - (s - delta), 0.0, b)
        cs = np.asarray(mech.cos_alpha(xi) + mech.cos_beta(xi), dtype=float)
        fc = np.asarray(mech.tension(xi), dtype=float)
        return (1.0 + e) * fc - ten + sign * (beta * ten * k1 + frod / cs)

    def fit(with_offset: bool) -> Any:
        x0 = np.array([0.0, 0.5, 0.3, 0.0][: 4 if with_offset else 3])
        lo = [-0.5, 0.0, 0.0, -5e-3][: x0.size]
        hi = [0.5, 3.0, 20.0, 5e-3][: x0.size]
        return least_squares(lambda p: model(p, with_offset), x0, bounds=(lo, hi),
                             x_scale=np.array([0.01, 0.1, 0.1, 1e-4][: x0.size]),
                             xtol=1e-12, ftol=1e-12, gtol=1e-12)

    def covariance(res: Any) -> np.ndarray:
        dof = max(res.fun.size - res.x.size, 1)
        s2 = float(res.fun @ res.fun) / dof
        return np.linalg.pinv(res.jac.T @ res.jac) * s2

    offset_reason = None
    res = fit(True)
    cov = covariance(res)
    sd = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    corr = cov[0, 3] / (sd[0] * sd[3]) if sd[0] > 0 and sd[3] > 0 else 1.0
    if ten.size < 6 or abs(corr) > 0.995 or sd[3] > 1e-3:
        offset_reason = (f"the pairs cannot separate it from the spring-rate error "
                         f"(correlation {corr:.3f}, standard error {sd[3]:.2g} m); "
                         "fitted with δ = 0")
        res = fit(False)
        cov = covariance(res)
        sd = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    if np.max(k1) - np.min(k1) < 0.02:
        why = ("the reference Eq. 20 shape hardly varies over the held levels "
               f"({float(np.min(ten)):.3g}–{float(np.max(ten)):.3g} N): β and F_rod cannot "
               "be told apart")
        out = {n: _missing(n, u, why, data) for n, u in names.items()}
        return out, {}
    out: dict[str, Estimate] = {}
    note = {"spring_rate_error": "true k = (1 + e)·k_nominal (a KSF50 gain error is in it "
                                 "too: for a near-linear mechanism the two are one)",
            "dissipative_share": "true pulley friction = β × the reference Eq. 20 fit",
            "rod_friction": "the guide rod's Coulomb friction (pulley.coulomb_friction), "
                            "fitted",
            "sensor_offset": "KSF50 offset δ: reading = (b − ξ) + δ"}
    for k, (n, u) in enumerate(names.items()):
        if n == "sensor_offset" and offset_reason:
            out[n] = _missing(n, u, offset_reason, data)
            continue
        est = Estimate(n, u, float(res.x[k]), float(sd[k]), data=data, note=note[n])
        out[n] = est if n in ("spring_rate_error", "sensor_offset") else _checked(est)
    fits = {"split_pairs": int(ten.size), "split_rmse_n": float(np.sqrt(np.mean(res.fun**2))),
            "split_max_residual_n": float(np.max(np.abs(res.fun))),
            "pairs": {"tension_n": ten.tolist(), "spring_reading_m": s.tolist(),
                      "branch": ["loading" if x > 0 else "unloading" for x in sign]}}
    return out, fits


# --- the whole identification ----------------------------------------------------------

def identify_rig(logs: Sequence[LogLike] | Iterable[LogLike], profile_nominal: HardwareProfile,
                 mechanism_nominal: TriangularSpringMechanism, *,
                 reference_friction: PulleyFriction | None = None) -> RigIdentification:
    """Identify the rig from the protocol's logs (module docstring) with the nominal
    ``profile_nominal`` (r, k_gear, the KSF50's ADC, ω_ε; nominal values of what cannot
    be identified) and ``mechanism_nominal`` (k, a, b, c of Eq. 9–14); β is relative to
    ``reference_friction`` (default the paper's Eq. 20 fit,
    :meth:`PulleyFriction.paper`). A log without a known ``meta["phase"]`` or without a
    needed column is a :class:`~nseca.errors.ParameterError`; what the logs cannot
    determine is reported in the result (:class:`Estimate`)."""
    if not isinstance(profile_nominal, HardwareProfile):
        raise ParameterError("profile_nominal", profile_nominal, "a HardwareProfile",
                             owner="identify_rig")
    if not isinstance(mechanism_nominal, TriangularSpringMechanism):
        raise ParameterError("mechanism_nominal", mechanism_nominal,
                             "a TriangularSpringMechanism", owner="identify_rig")
    ref = PulleyFriction.paper() if reference_friction is None else reference_friction
    if not isinstance(ref, PulleyFriction):
        raise ParameterError("reference_friction", reference_friction, "a PulleyFriction",
                             owner="identify_rig")
    data = _read(logs)
    motor, fits = _fit_motor(data, profile_nominal)
    cable, fits_c = _fit_cable(data, profile_nominal)
    split, fits_s = _fit_split(data, mechanism_nominal, ref)
    fits.update(fits_c)
    fits.update(fits_s)
    return RigIdentification(**motor, cable_stiffness=cable, **split, fits=fits,
                             phases=tuple(sorted({d.phase for d in data},
                                                 key=PHASES.index)),
                             reference_friction=ref)
