"""Batch runs: many parameter variants (Monte Carlo over parameter uncertainty) on all
cores or on a Dask cluster.

:func:`run_batch` (from :mod:`nseca.executor`, the one batch runner) maps a picklable
top-level function ``fn(variant, seed)`` over ``variants``: in ``workers`` local processes
(1 runs in-process) or, with ``scheduler`` (an address or a ``distributed.Client``), on a
Dask cluster; it shows a progress bar on a terminal and returns the results in the order of
``variants``. Each variant gets its own seed from ``np.random.SeedSequence(seed).spawn(n)``,
so a result depends only on (seed, index), never on the worker count, the completion order
or the cluster.

:func:`perturbed_profiles` draws hardware-profile variants (relative Gaussian spread on
chosen ``"group.field"`` values) for Monte Carlo studies.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from nseca.errors import ParameterError
from nseca.executor import SchedulerError, VariantError, run_batch, variant_seeds
from nseca.hardware.profile import HardwareProfile

__all__ = ["SchedulerError", "VariantError", "perturbed_profiles", "run_batch",
           "variant_seeds"]


def perturbed_profiles(base: HardwareProfile, spread: Mapping[str, float], n: int, *,
                       seed: int = 0) -> list[HardwareProfile]:
    """``n`` profiles with ``"group.field"`` values multiplied by (1 + σ·N(0, 1)),
    σ = ``spread[key]`` (relative), truncated at ±3σ, integer fields rounded;
    deterministic for ``seed``."""
    if not isinstance(n, int) or n < 1:
        raise ParameterError("n", n, "an integer ≥ 1", owner="perturbed_profiles")
    rng = np.random.default_rng(seed)
    base_values = base.to_dict()
    keys = list(spread)
    for key in keys:
        g, _, f = key.partition(".")
        sigma = spread[key]
        if g not in base_values or f not in base_values[g]:
            raise ParameterError(key, sigma, "a 'group.field' of HardwareProfile",
                                 owner="perturbed_profiles")
        if not (math.isfinite(sigma) and 0 <= sigma < 1 / 3):
            raise ParameterError(key, sigma, "a relative spread in [0, 1/3)",
                                 owner="perturbed_profiles")
    out = []
    for _ in range(n):
        z = np.clip(rng.standard_normal(len(keys)), -3, 3)
        changes = {}
        for key, zi in zip(keys, z, strict=True):
            g, _, f = key.partition(".")
            value = base_values[g][f] * (1 + spread[key] * zi)
            # integer fields (ADC bits, encoder counts, delays, substeps) stay integers
            changes[key] = round(value) if isinstance(base_values[g][f], int) else value
        out.append(base.replace(**changes))
    return out
