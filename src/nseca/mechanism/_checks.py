"""Validation helpers shared by the mechanism layer (parameters and function domains)."""

from __future__ import annotations

import numbers
from collections.abc import Mapping

import numpy as np

from nseca.errors import DomainError, ParameterError
from nseca.errors import finite_real as real_parameter  # noqa: F401  (re-exported)


def fields_from_dict(
    owner: str, d: object, required: tuple[str, ...], optional: tuple[str, ...] = ()
) -> dict[str, object]:
    """The named fields of a mapping; missing or unknown keys raise :class:`ParameterError`."""
    if not isinstance(d, Mapping):
        raise ParameterError("<dict>", d, f"a mapping with keys {list(required)}", owner=owner)
    missing = [name for name in required if name not in d]
    if missing:
        raise ParameterError(
            missing[0], "<missing>", f"present (required keys: {list(required)})", owner=owner
        )
    known = set(required) | set(optional)
    unknown = sorted(str(key) for key in d if key not in known)
    if unknown:
        raise ParameterError(
            unknown[0], d[unknown[0]], f"one of the known keys {sorted(known)}", owner=owner
        )
    return {name: d[name] for name in (*required, *optional) if name in d}


def as_array(where: str, name: str, value: object) -> tuple[np.ndarray, bool]:
    """``value`` as a float array, and whether it was a scalar (0-d) input.

    Non-numeric input raises :class:`DomainError` naming the argument.
    """
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise DomainError(f"{where}: {name} = {value!r} is not a real number or array") from exc
    return arr, arr.ndim == 0


#: Values above an interval's upper end by at most this relative amount are rounding, not
#: user error (e.g. ``extension(1e-18)`` may exceed ``stroke`` by an ulp): they are clipped.
UPPER_SLACK = 16 * float(np.finfo(float).eps)


def check_interval(
    where: str, name: str, arr: np.ndarray, lo: float, hi: float, unit: str
) -> np.ndarray:
    """``arr`` if every element lies in the closed ``[lo, hi]``, else :class:`DomainError`.

    The message names the first offending value (NaN included) and the interval. Elements
    in ``(hi, hi·(1 + UPPER_SLACK)]`` are accepted and clipped to ``hi``.
    """
    top = hi + abs(hi) * UPPER_SLACK
    bad = ~((arr >= lo) & (arr <= top))
    if np.any(bad):
        first = float(arr[bad].flat[0]) if arr.ndim else float(arr)
        raise DomainError(
            f"{where}: {name} = {first!r} {unit} is outside the allowed interval "
            f"[{lo!r}, {hi!r}] {unit}"
        )
    if np.any(arr > hi):
        arr = np.minimum(arr, hi)
    return arr


def out(arr: np.ndarray, scalar: bool) -> float | np.ndarray:
    """A float for scalar input, the array otherwise."""
    return float(arr) if scalar else arr


def real_scalar(value: object) -> float | None:
    """``value`` as a float if it is a plain real scalar (int, float, NumPy real scalar,
    not bool), else None (the caller then takes the array path)."""
    if type(value) is float:
        return value  # the hot path
    if isinstance(value, numbers.Real) and not isinstance(value, bool | np.bool_):
        return float(value)
    return None


def check_scalar(where: str, name: str, x: float, lo: float, hi: float, unit: str) -> float:
    """Scalar twin of :func:`check_interval`."""
    if lo <= x <= hi:
        return x
    if hi < x <= hi + abs(hi) * UPPER_SLACK:
        return hi
    raise DomainError(
        f"{where}: {name} = {x!r} {unit} is outside the allowed interval [{lo!r}, {hi!r}] {unit}"
    )
