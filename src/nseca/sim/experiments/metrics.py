"""Metrics of the force experiments (SI units: s, N), vectorized over the log.

Definitions (all times measured from the command instant ``t_cmd``):

* **rise time** — 10 % → 90 % of the step f0 → f1 (first crossings);
* **time to target** — first time the tension reaches the command's 2 % band
  (|T − f1| ≤ 0.02·f1), the paper's "reaches 20 N";
* **settling time** — the first sample from which the tension stays inside that band
  to the end of the run (NaN if it is outside at the last sample);
* **overshoot** — max(0, max T − f1) after the command [N] (the paper's 0.166 N);
* **steady-state error** — mean of T − f1 over the last ``tail`` seconds [N];
* **overshoot vs final** — max(0, max T − T_final)/(T_final − f0) [%], T_final that mean:
  the classical overshoot of the response itself (used when the controller's model is
  deliberately wrong and it settles off the command).
"""

from __future__ import annotations

import math

import numpy as np

BAND = 0.02
#: Samples of the centred moving average applied to the tension-sensor record before the
#: metrics (±5 ms at 1 kHz, zero phase): the BSLS-1's noise (σ ≈ 0.03 N) would otherwise
#: inflate peak values such as the overshoot by ≈ 3.5σ over a 2 s record.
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
    t = np.asarray(t, dtype=float)
    y = np.asarray(tension, dtype=float)
    after = t >= t_cmd - 1e-12
    ta, ya = t[after] - t_cmd, y[after]
    step = f1 - f0
    nan = math.nan
    k10 = _first(ya >= f0 + 0.1 * step)
    k90 = _first(ya >= f0 + 0.9 * step)
    rise = ta[k90] - ta[k10] if k10 is not None and k90 is not None else nan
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
    return {"rise_time_s": float(rise), "time_to_target_s": float(reach),
            "settling_time_s": float(settle),
            "overshoot_n": float(max(0.0, np.nanmax(ya) - f1)),
            "steady_state_error_n": float(np.nanmean(ya[sel]) - f1),
            "peak_n": float(np.nanmax(ya)),
            "overshoot_vs_final_pct": float(100 * max(0.0, np.nanmax(ya) - final)
                                            / abs(final - f0))}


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
    n = rs.size
    lags = np.arange(-round(max_lag / dt), round(max_lag / dt) + 1)

    def coefficient(lag: int) -> float:
        a, b = (rs[:n - lag], ys[lag:]) if lag >= 0 else (rs[-lag:], ys[:n + lag])
        a, b = a - a.mean(), b - b.mean()
        den = math.sqrt(float(np.dot(a, a) * np.dot(b, b)))
        return float(np.dot(a, b)) / den if den > 0 else -math.inf

    c = np.array([coefficient(int(L)) for L in lags])
    j = int(np.argmax(c))
    frac = 0.0
    if 0 < j < c.size - 1 and np.all(np.isfinite(c[j - 1:j + 2])):
        d = c[j - 1] - 2 * c[j] + c[j + 1]
        frac = 0.5 * (c[j - 1] - c[j + 1]) / d if d != 0 else 0.0
    return {"peak_error_n": float(np.nanmax(np.abs(e))),
            "rms_error_n": float(np.sqrt(np.nanmean(e**2))),
            "phase_lag_s": float((lags[j] + frac) * dt)}
