"""Error types shared by every layer.

Every user-facing value is validated where it enters; a failure raises a subclass of
:class:`NsecaError` whose message names the field, the value and what is allowed.
"""

from __future__ import annotations

import math
import numbers

import numpy as np

#: Largest random seed nseca accepts: seeds are NumPy SeedSequence entropy, 32 bits is plenty.
SEED_MAX = 2**32 - 1


class NsecaError(Exception):
    """Base class of every error nseca raises on purpose."""


class ParameterError(NsecaError, ValueError):
    """A parameter value is outside its allowed range.

    The message names the field, the offending value and the allowed range.
    """

    def __init__(self, field: str, value: object, allowed: str, owner: str | None = None):
        self.field = field
        self.value = value
        self.allowed = allowed
        self.owner = owner
        where = f"{owner}.{field}" if owner else field
        super().__init__(f"{where} = {value!r} is not allowed: must be {allowed}")

    def __reduce__(self):  # picklable across process pools (batch runs)
        return (type(self), (self.field, self.value, self.allowed, self.owner))


class FileFormatError(NsecaError, ValueError):
    """A file is malformed or unsupported; the message names the file and the element."""

    def __init__(self, path: object, element: str, problem: str):
        self.path = path
        self.element = element
        self.problem = problem
        super().__init__(f"{path}: {element}: {problem}")

    def __reduce__(self):  # picklable across process pools (batch runs)
        return (type(self), (self.path, self.element, self.problem))


class DomainError(NsecaError, ValueError):
    """An input is outside the domain of a model function (e.g. beyond the stroke)."""


class ConvergenceError(NsecaError, RuntimeError):
    """A solver did not converge; the message names the state where it failed."""


def finite_real(owner: str | None, field: str, value: object, allowed: str) -> float:
    """``value`` as a finite float, or :class:`ParameterError` naming ``owner.field``.

    Booleans, strings and other non-numbers are rejected (``True`` is not a spring rate).
    """
    if isinstance(value, bool | np.bool_) or not isinstance(value, numbers.Real):
        raise ParameterError(field, value, f"a finite real number ({allowed})", owner=owner)
    out = float(value)
    if not math.isfinite(out):
        raise ParameterError(field, value, f"finite ({allowed})", owner=owner)
    return out
