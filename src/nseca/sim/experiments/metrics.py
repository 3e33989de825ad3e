"""Metrics of the force experiments (SI units: s, N), vectorized over the log.

Definitions (all times measured from the command instant ``t_cmd``; a step f0 → f1
rising or falling, "past" meaning beyond f1 in the step's direction, so T ≥ f1 for a
rising and T ≤ f1 for a falling step). They apply to the record as given: the step
experiment passes the raw tension-sensor record (the paper's Fig. 11 is a raw record).

* **rise time** — 10 % → 90 % of the step f0 → f1 (first crossings);
* **first reach** — the first sample at which the tension reaches the command (T ≥ f1
  rising, T ≤ f1 falling), NaN if it never does: the paper's "reaches 20 N". On a raw
  record it is the first sample the noise carries past f1; a response that creeps up to
  the command without overshoot reaches it late (or never, if it settles just below), so
  read it beside the time to target;
* **time to target** — first time the tension enters the command's 2 % band
  (|T − f1| ≤ 0.02·|f1|);
* **settling time** — the first sample from which the tension stays inside that band
  to the end of the run (NaN if it is outside at the last sample);
* **overshoot** — the largest excursion past f1 after the command, ≥ 0 [N] (rising:
  max(0, max T − f1), the paper's 0.166 N);
* **peak** — the extreme tension after the command in the step's direction (rising: the
  largest, falling: the smallest) [N];
* **steady-state error** — mean of T − f1 over the last ``tail`` seconds [N];
* **overshoot vs final** — the largest excursion past T_final over |T_final − f0| [%],
  T_final that mean: the classical overshoot of the response itself (used when the
  controller's model is deliberately wrong and it settles off the command).

Tracking (the sine, :func:`tracking_metrics`) is measured on the raw record too: peak and
RMS error; the phase lag of the fundamental (a least-squares sine fit at the command's
frequency over whole periods, :func:`fit_fundamental`); the lags at the command's mid
value on the rising and on the falling half (:func:`half_lag`), where a friction
hysteresis shows; a smoothed peak only beside the raw one, named ``*_smoothed_*``
(docs/metrics.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from nseca.errors import ParameterError

BAND = 0.02
#: Samples of the centred moving average :func:`smooth` (±5 ms at 1 kHz, zero phase): the
#: BSLS-1's noise (σ ≈ 0.03 N) inflates peak values such as the overshoot by ≈ 3.5σ over a
#: 2 s record. The step and sine experiments' metrics are raw (each reports a smoothed
#: peak beside them, named ``*_smoothed_*``); the tuning uses the smoothed record.
SMOOTH_SAMPLES = 11


def smooth(y: np.ndarray, n: int = SMOOTH_SAMPLES) -> np.ndarray:
    """Centred moving average of ``n`` (odd) samples, shrinking at the ends; NaN-aware."""
    y = np.asarray(y, dtype=float)
    if n <= 1 or y.size < n:
        return y.copy()
    h = n // 2
    ok = np.isfinite(y)
    v = np.where(ok, y, 0.0)
    c = np.concatenate([[0.0], np.cumsum(v)])
    w = np.concatenate([[0], np.cumsum(ok)])
    idx = np.arange(y.size)
    lo = np.clip(idx - h, 0, y.size)
    hi = np.clip(idx + h + 1, 0, y.size)
    cnt = w[hi] - w[lo]
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(cnt > 0, (c[hi] - c[lo]) / np.maximum(cnt, 1), np.nan)


def _first(mask: np.ndarray) -> int | None:
    idx = np.flatnonzero(mask)
    return int(idx[0]) if idx.size else None


def step_metrics(t: np.ndarray, tension: np.ndarray, t_cmd: float, f0: float, f1: float,
                 band: float = BAND, tail: float = 0.3) -> dict[str, float]:
    """Step-response metrics (module docstring) of ``tension`` [N] sampled at ``t`` [s]."""
    if not (math.isfinite(f0) and math.isfinite(f1) and f1 != f0):
        raise ParameterError("f1", f1, f"finite and ≠ f0 = {f0} N (a step)",
                             owner="step_metrics")
    t = np.asarray(t, dtype=float)
    y = np.asarray(tension, dtype=float)
    after = t >= t_cmd - 1e-12
    ta, ya = t[after] - t_cmd, y[after]
    if ya.size == 0:
        raise ParameterError("t_cmd", t_cmd, f"≤ the last sample time {t[-1]} s",
                             owner="step_metrics")
    step = f1 - f0
    sign = 1.0 if step > 0 else -1.0
    past = sign * (ya - f1)  # > 0: beyond the command in the step's direction
    nan = math.nan
    k10 = _first(sign * (ya - f0) >= 0.1 * abs(step))
    k90 = _first(sign * (ya - f0) >= 0.9 * abs(step))
    rise = ta[k90] - ta[k10] if k10 is not None and k90 is not None else nan
    kf = _first(past >= 0.0)
    first_reach = ta[kf] if kf is not None else nan
    tol = band * abs(f1)
    inside = np.abs(ya - f1) <= tol
    kin = _first(inside)
    reach = ta[kin] if kin is not None else nan
    outside = np.flatnonzero(~inside)
    if outside.size == 0:
        settle = 0.0
    elif outside[-1] == ya.size - 1:
        settle = nan
    else:
        settle = float(ta[outside[-1] + 1])
    sel = ta >= ta[-1] - tail
    final = float(np.nanmean(ya[sel]))
    peak = float(np.nanmax(ya) if sign > 0 else np.nanmin(ya))
    return {"rise_time_s": float(rise), "time_to_target_s": float(reach),
            "first_reach_s": float(first_reach),
            "settling_time_s": float(settle),
            "overshoot_n": _nonnegative(np.nanmax(past)) if np.any(np.isfinite(past))
            else nan,
            "steady_state_error_n": float(final - f1),
            "peak_n": peak,
            "overshoot_vs_final_pct": (_nonnegative(100 * sign * (peak - final)
                                                    / abs(final - f0))
                                       if final != f0 else nan)}


def _nonnegative(x: float) -> float:
    """max(0, x), NaN kept (max(0.0, nan) would give 0: an unmeasured overshoot)."""
    return math.nan if x != x else max(0.0, float(x))


@dataclass(frozen=True)
class SineFit:
    """The least-squares fit y ≈ c0 + a·cos ωt + b·sin ωt = c0 + A·cos(ωt − φ) over whole
    periods (:func:`fit_fundamental`): A = √(a² + b²), φ = atan2(b, a); ``fraction`` is
    the share of y's variance about its mean carried by the fundamental, (A²/2)/var(y) —
    1 for a pure sinusoid at ω, less for harmonics, noise or a limit cycle at another
    frequency (a coherence-like linearity check)."""

    omega: float
    offset: float
    a: float
    b: float
    fraction: float

    @property
    def amplitude(self) -> float:
        return float(math.hypot(self.a, self.b))

    @property
    def phase(self) -> float:
        return float(math.atan2(self.b, self.a))


def whole_periods(t: np.ndarray, period: float, t_from: float = 0.0,
                  last: bool = True) -> np.ndarray:
    """Boolean mask of the largest whole number of periods of samples at or after
    ``t_from`` (``last``: the latest such periods, ending at the last sample; else the
    earliest, starting at ``t_from``); empty if not one period fits. On a uniform grid of
    step dt the window holds round(k·period/dt) samples, its last one excluded (a period's
    samples, each phase once)."""
    t = np.asarray(t, dtype=float)
    mask = np.zeros(t.size, dtype=bool)
    if t.size < 2:
        return mask
    dt = float(t[1] - t[0])
    idx = np.flatnonzero(t >= t_from - 1e-9 * dt)
    if idx.size < 2:
        return mask
    per = period / dt
    k = math.floor((idx.size - 1) / per + 1e-9)
    if k < 1:
        return mask
    n = round(k * per)
    if last:
        mask[idx[-1] - n:idx[-1]] = True
    else:
        mask[idx[0]:idx[0] + n] = True
    return mask


def fit_fundamental(t: np.ndarray, y: np.ndarray, omega: float) -> SineFit:
    """:class:`SineFit` of ``y`` at ``omega`` [rad/s] over the samples given (pass whole
    periods, :func:`whole_periods`, for an unbiased fraction); NaN samples dropped."""
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    ok = np.isfinite(y)
    t, y = t[ok], y[ok]
    if y.size < 3:
        return SineFit(omega, math.nan, math.nan, math.nan, math.nan)
    basis = np.column_stack([np.ones(t.size), np.cos(omega * t), np.sin(omega * t)])
    (c0, a, b), *_ = np.linalg.lstsq(basis, y, rcond=None)
    var = float(np.var(y))
    frac = (0.5 * (a * a + b * b) / var) if var > 0 else math.nan
    return SineFit(float(omega), float(c0), float(a), float(b), float(frac))


def wrap_lag(lag: float, period: float) -> float:
    """``lag`` wrapped into (−period/2, period/2]."""
    w = lag - period * math.floor(lag / period + 0.5)
    return float(period / 2 if w == -period / 2 else w)


def fundamental_lag(t: np.ndarray, reference: np.ndarray, tension: np.ndarray,
                    period: float) -> float:
    """Delay [s] of ``tension``'s fundamental behind ``reference``'s at 2π/``period``
    (positive: the tension lags): (φ_tension − φ_reference)/ω of their
    :func:`fit_fundamental` over the samples given, wrapped into (−T/2, T/2]."""
    w = 2 * math.pi / period
    fy = fit_fundamental(t, tension, w)
    fr = fit_fundamental(t, reference, w)
    return wrap_lag((fy.phase - fr.phase) / w, period)


def _crossings(t: np.ndarray, y: np.ndarray, level: float, rising: bool) -> np.ndarray:
    """Times [s] where ``y`` crosses ``level`` upwards (``rising``) or downwards, linearly
    interpolated between the samples on either side."""
    y0, y1 = y[:-1], y[1:]
    hit = (y0 < level) & (y1 >= level) if rising else (y0 >= level) & (y1 < level)
    i = np.flatnonzero(hit)
    return t[i] + (level - y0[i]) / (y1[i] - y0[i]) * (t[i + 1] - t[i])


def half_lag(t: np.ndarray, reference: np.ndarray, tension: np.ndarray, period: float,
             rising: bool = True, t_from: float = 0.0) -> float:
    """Mean delay [s] of ``tension`` behind ``reference`` at the reference's mid value
    m = (max + min)/2 (over t ≥ ``t_from``) on the rising (``rising``) or falling half:
    for each crossing t_c of m by the reference in that direction at t ≥ ``t_from``, the
    tension's crossing of m in the same direction within (t_c − T/4, t_c + T/4] minus t_c
    (the midpoint of its first and last crossing there, when noise makes several; the
    window keeps out the noise's crossings at the other half's crossing, T/2 away),
    averaged over the reference's crossings; NaN if the tension never crosses there (a lag
    beyond a quarter period)."""
    t = np.asarray(t, dtype=float)
    r = np.asarray(reference, dtype=float)
    y = np.asarray(tension, dtype=float)
    sel = t >= t_from - 1e-12
    mid = 0.5 * (float(np.nanmax(r[sel])) + float(np.nanmin(r[sel])))
    tc = _crossings(t, r, mid, rising)
    tc = tc[tc >= t_from - 1e-12]
    ty = _crossings(t, y, mid, rising)
    lags = []
    for c in tc:
        near = ty[(ty > c - period / 4) & (ty <= c + period / 4)]
        lags.append(0.5 * (near[0] + near[-1]) - c if near.size else math.nan)
    return float(np.mean(lags)) if lags else math.nan


def tracking_metrics(t: np.ndarray, reference: np.ndarray, tension: np.ndarray,
                     t_from: float = 0.0, period: float | None = None,
                     smooth_samples: int = SMOOTH_SAMPLES) -> dict[str, float]:
    """Tracking metrics of ``tension`` [N] against ``reference`` [N] for t ≥ ``t_from``:

    * ``peak_error_n``, ``rms_error_n`` — largest |T − F| and RMS of T − F on the record
      as given (raw: the sine experiment passes the tension sensor's record);
    * ``peak_error_smoothed_n`` — the same peak after :func:`smooth` (``smooth_samples``,
      zero phase), beside the raw one: how much of the raw peak is sensor noise;

    and, for a sinusoidal reference of ``period`` [s] (given):

    * ``phase_lag_s`` — :func:`fundamental_lag` over the latest whole periods at or after
      ``t_from`` (:func:`whole_periods`);
    * ``fundamental_gain`` — the tension's fundamental amplitude over the reference's;
    * ``rising_half_lag_s``, ``falling_half_lag_s`` — :func:`half_lag` at the reference's
      mid value: a hysteresis (the tension lagging more while it rises than while it
      falls) shows as their difference, which the fundamental's lag averages out.
    """
    t = np.asarray(t, dtype=float)
    r = np.asarray(reference, dtype=float)
    y = np.asarray(tension, dtype=float)
    sel = t >= t_from - 1e-12
    e = y[sel] - r[sel]
    es = smooth(y, smooth_samples)[sel] - r[sel]
    out = {"peak_error_n": float(np.nanmax(np.abs(e))),
           "rms_error_n": float(np.sqrt(np.nanmean(e**2))),
           "peak_error_smoothed_n": float(np.nanmax(np.abs(es)))}
    if period is None:
        return out
    win = whole_periods(t, period, t_from)
    if not np.any(win):
        raise ParameterError("t_from", t_from, f"at least one period ({period} s) before "
                             f"the last sample ({t[-1]} s)", owner="tracking_metrics")
    w = 2 * math.pi / period
    fy, fr = fit_fundamental(t[win], y[win], w), fit_fundamental(t[win], r[win], w)
    out["phase_lag_s"] = wrap_lag((fy.phase - fr.phase) / w, period)
    out["fundamental_gain"] = (fy.amplitude / fr.amplitude if fr.amplitude > 0
                               else math.nan)
    out["rising_half_lag_s"] = half_lag(t, r, y, period, True, t_from)
    out["falling_half_lag_s"] = half_lag(t, r, y, period, False, t_from)
    return out
