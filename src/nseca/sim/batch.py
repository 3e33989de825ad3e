"""Batch runs: many parameter variants (Monte Carlo over parameter uncertainty) on all
cores.

:func:`run_batch` maps a picklable top-level function ``fn(variant, seed)`` over
``variants`` with a :class:`~concurrent.futures.ProcessPoolExecutor` (``workers``
processes; 1 runs in-process), shows a progress bar on a terminal, and returns the
results in the order of ``variants``. Each variant gets its own seed from
``np.random.SeedSequence(seed).spawn(n)``, so a result depends only on (seed, index),
never on the worker count or the completion order.

:func:`perturbed_profiles` draws hardware-profile variants (relative Gaussian spread on
chosen ``"group.field"`` values) for Monte Carlo studies.
"""

from __future__ import annotations

import concurrent.futures as cf
import math
import multiprocessing as mp
import os
import sys
from collections.abc import Callable, Mapping, Sequence
from typing import Any, TypeVar

import numpy as np

from nseca.errors import NsecaError, ParameterError
from nseca.hardware.profile import HardwareProfile

V = TypeVar("V")
R = TypeVar("R")


def variant_seeds(seed: int, n: int) -> list[int]:
    """Independent 63-bit seeds for ``n`` variants from one master ``seed``."""
    return [int(s.generate_state(1, dtype=np.uint64)[0] >> np.uint64(1))
            for s in np.random.SeedSequence(seed).spawn(n)]


class VariantError(NsecaError):
    """A variant of a batch failed; the message names its index, seed and the error.
    (Raised in the parent process: nseca's own errors do not all survive pickling.)"""


def _call(fn: Callable[[Any, int], Any], index: int, variant: Any, seed: int) -> Any:
    try:
        return fn(variant, seed)
    except Exception as exc:
        raise VariantError(f"variant {index} (seed {seed}): {type(exc).__name__}: {exc}") \
            from None


def run_batch(fn: Callable[[V, int], R], variants: Sequence[V], *, workers: int | None = 2,
              seed: int = 0, progress: bool = True, desc: str = "batch") -> list[R]:
    """Run ``fn(variant, variant_seed)`` for every variant; results in input order.

    ``workers``: processes (None: all cores; 1: in this process). ``fn`` and the variants
    must be picklable (top-level function, plain data or frozen dataclasses).
    """
    items = list(variants)
    if workers is None:
        workers = os.cpu_count() or 1
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ParameterError("workers", workers, "an integer ≥ 1 or None", owner="run_batch")
    seeds = variant_seeds(seed, len(items))
    results: list[Any] = [None] * len(items)
    bar = _bar(len(items), desc, progress)
    try:
        if workers == 1 or len(items) <= 1:
            for i, (v, s) in enumerate(zip(items, seeds, strict=True)):
                results[i] = _call(fn, i, v, s)
                bar.update(1)
        else:
            ctx = mp.get_context("fork") if "fork" in mp.get_all_start_methods() else None
            with cf.ProcessPoolExecutor(max_workers=min(workers, len(items)),
                                        mp_context=ctx) as pool:
                futures = {pool.submit(_call, fn, i, v, s): i
                           for i, (v, s) in enumerate(zip(items, seeds, strict=True))}
                for fut in cf.as_completed(futures):
                    results[futures[fut]] = fut.result()
                    bar.update(1)
    finally:
        bar.close()
    return results


class _NoBar:
    def update(self, n: int) -> None:
        pass

    def close(self) -> None:
        pass


def _bar(total: int, desc: str, enabled: bool) -> Any:
    if not enabled or not sys.stderr.isatty():
        return _NoBar()
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, file=sys.stderr, leave=False)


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
