"""Validation helpers of the muscle layer: parameters and array inputs."""

from __future__ import annotations

import numpy as np

from nseca.errors import ParameterError
from nseca.errors import finite_real as real  # noqa: F401  (re-exported)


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
