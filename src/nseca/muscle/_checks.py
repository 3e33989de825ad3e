"""Validation helpers of the muscle layer: parameters and array inputs."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from nseca.errors import ParameterError
from nseca.errors import finite_real as real  # noqa: F401  (re-exported)


def fmt(x: float) -> str:
    """A bound as text: ``100000``, ``0.001``, ``1e+06``, ``2147483647``, ``inf``
    (``:g``; integers exactly, powers of ten from 1e6 on as ``1e+06``)."""
    x = float(x)
    if math.isfinite(x) and x == int(x) and abs(x) < 1e15:
        power_of_ten = x != 0 and math.log10(abs(x)) == int(math.log10(abs(x)))
        return f"{x:g}" if abs(x) >= 1e6 and power_of_ten else str(int(x))
    return f"{x:g}"


@dataclass(frozen=True)
class PlausibleRange:
    """An interval of plausible values of one quantity, with its unit and why.

    ``lo_open``/``hi_open`` exclude an end. :meth:`allowed` is the text an error shows,
    e.g. ``"in (0, 100000] N"``; a dimensionless quantity has ``unit = ""``.
    """

    lo: float
    hi: float
    unit: str = ""
    reason: str = ""
    lo_open: bool = False
    hi_open: bool = False
    label: str = ""
    """The interval as shown, when the numbers alone would hide it (``"[0, π/2)"``)."""

    def __contains__(self, value: object) -> bool:
        v = float(value)  # type: ignore[arg-type]
        above = v > self.lo if self.lo_open else v >= self.lo
        below = v < self.hi if self.hi_open else v <= self.hi
        return bool(math.isfinite(v) and above and below)

    def interval(self) -> str:
        """``"(0, 100000]"``: the interval in mathematical notation."""
        if self.label:
            return self.label
        return (f"{'(' if self.lo_open else '['}{fmt(self.lo)}, {fmt(self.hi)}"
                f"{')' if self.hi_open else ']'}")

    def allowed(self) -> str:
        """``"in (0, 100000] N"``: what an error says is allowed."""
        return f"in {self.interval()}" + (f" {self.unit}" if self.unit else "")


def array(field: str, value: object, owner: str | None = None) -> tuple[np.ndarray, bool]:
    """``value`` as a float array and whether it was a scalar; NaN/inf raise ParameterError."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError(field, value, "a real number or an array of real numbers",
                             owner=owner) from None
    finite = np.isfinite(arr)
    if not finite.all():
        first = arr[~finite].flat[0] if arr.ndim else arr.item()
        raise ParameterError(field, float(first), "finite (not NaN or ±inf)", owner=owner)
    return arr, arr.ndim == 0


def in_interval(field: str, arr: np.ndarray, lo: float, hi: float, unit: str = "",
                owner: str | None = None) -> None:
    """Raise :class:`ParameterError` naming the first value of ``arr`` outside ``[lo, hi]``."""
    bad = ~((arr >= lo) & (arr <= hi))
    if bad.any():
        first = float(arr[bad].flat[0]) if arr.ndim else float(arr)
        u = f" {unit}" if unit else ""
        raise ParameterError(field, first, f"in [{lo:g}, {hi:g}]{u}", owner=owner)


def positive(field: str, arr: np.ndarray, unit: str = "", owner: str | None = None) -> None:
    """Raise :class:`ParameterError` naming the first value of ``arr`` that is not > 0."""
    bad = ~(arr > 0)
    if bad.any():
        first = float(arr[bad].flat[0]) if arr.ndim else float(arr)
        u = f" {unit}" if unit else ""
        raise ParameterError(field, first, f"> 0{u}", owner=owner)


def activation(value: object, field: str = "activation") -> tuple[np.ndarray, bool]:
    """An activation array in [0, 1] (NaN and values outside raise ParameterError)."""
    arr, scalar = array(field, value)
    in_interval(field, arr, 0.0, 1.0)
    return arr, scalar


def out(arr: np.ndarray, scalar: bool) -> float | np.ndarray:
    """A Python float for scalar input, the array otherwise."""
    return float(arr) if scalar else arr
