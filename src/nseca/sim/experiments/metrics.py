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
"""

from __future__ import annotations

import math

import numpy as np

from nseca.errors import ParameterError

BAND = 0.02
#: Samples of the centred moving average :func:`smooth` (±5 ms at 1 kHz, zero phase): the
#: BSLS-1's noise (σ ≈ 0.03 N) inflates peak values such as the overshoot by ≈ 3.5σ over a
#: 2 s record. The step experiment's metrics are raw (it reports the smoothed overshoot
#: beside them); the sine's tracking metrics and the tuning use the smoothed record.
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


def tracking_metrics(t: np.ndarray, reference: np.ndarray, tension: np.ndarray,
                     t_from: float = 0.0, max_lag: float = 0.5) -> dict[str, float]:
    """Peak and RMS tracking error [N] for t ≥ ``t_from`` and the phase lag [s]: the delay
    of ``tension`` behind ``reference`` (positive: the tension lags) maximizing their
    correlation coefficient over the overlapping samples (means removed per overlap),
    refined by a parabola through the three best lags.

    The coefficient is normalized per lag on purpose: a raw cross-correlation sum over a
    shrinking overlap favours lags near zero, which for the 4 s sine hid lags of 0.1 s.
    """
    t = np.asarray(t, dtype=float)
    r = np.asarray(reference, dtype=float)
    y = np.asarray(tension, dtype=float)
    sel = t >= t_from - 1e-12
    e = y[sel] - r[sel]
    dt = float(t[1] - t[0])
    rs, ys = r[sel], y[sel]
    lags = np.arange(-round(max_lag / dt), round(max_lag / dt) + 1)
    c = _lag_coefficients(rs, ys, lags)
    j = int(np.argmax(c))
    frac = 0.0
    if 0 < j < c.size - 1 and np.all(np.isfinite(c[j - 1:j + 2])):
        d = c[j - 1] - 2 * c[j] + c[j + 1]
        frac = 0.5 * (c[j - 1] - c[j + 1]) / d if d != 0 else 0.0
    return {"peak_error_n": float(np.nanmax(np.abs(e))),
            "rms_error_n": float(np.sqrt(np.nanmean(e**2))),
            "phase_lag_s": float((lags[j] + frac) * dt)}


def _lag_coefficients(rs: np.ndarray, ys: np.ndarray, lags: np.ndarray) -> np.ndarray:
    """Correlation coefficient of rs[i] and ys[i + L] over their overlap, per lag L (means
    removed per overlap): sums over each overlap from prefix sums, the cross sums Σ r·y
    from one FFT correlation — the same numbers as a loop over lags, to rounding."""
    from scipy.signal import correlate

    n = rs.size
    full = correlate(ys, rs, mode="full", method="fft")  # index n − 1 + L: Σ r[i]·y[i + L]
    cr = np.concatenate([[0.0], np.cumsum(rs)])
    cy = np.concatenate([[0.0], np.cumsum(ys)])
    cr2 = np.concatenate([[0.0], np.cumsum(rs * rs)])
    cy2 = np.concatenate([[0.0], np.cumsum(ys * ys)])
    out = np.full(lags.size, -math.inf)
    for j, lag in enumerate(int(x) for x in lags):
        m = n - abs(lag)
        if m < 2:
            continue
        (a0, a1), (b0, b1) = ((0, m), (lag, n)) if lag >= 0 else ((-lag, n), (0, m))
        sa, sb = cr[a1] - cr[a0], cy[b1] - cy[b0]
        saa, sbb = cr2[a1] - cr2[a0], cy2[b1] - cy2[b0]
        cov = full[n - 1 + lag] - sa * sb / m
        den = (saa - sa * sa / m) * (sbb - sb * sb / m)
        if den > 0:
            out[j] = cov / math.sqrt(den)
    return out
