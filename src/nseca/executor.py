"""The one batch runner: a function over many inputs, in this process, in local worker
processes or on a Dask cluster (dask.distributed), with the same numbers every way.

:func:`run_batch` maps a picklable top-level function ``fn(variant, seed)`` over
``variants`` and returns the results in the order of ``variants``. Variant ``i`` gets the
seed ``variant_seeds(seed, n)[i]`` (a child of ``np.random.SeedSequence(seed)``), so a
result depends only on (seed, index): never on the worker count, the completion order or
where it ran. Where it runs:

- ``scheduler`` given (an address such as ``"tcp://10.0.0.5:8786"``, or a
  ``distributed.Client``): one task per variant on that Dask cluster (``workers`` is the
  cluster's business then). Needs the ``dask`` extra (``pip install 'nseca[dask]'``).
- otherwise ``workers`` local processes (a :class:`~concurrent.futures.ProcessPoolExecutor`,
  forked where the OS can), or this process for ``workers=1``.

Every variant runs with one BLAS thread (threadpoolctl): OpenBLAS rounds differently with
two threads than with one, and a Dask worker starts with one (its nanny sets
``OPENBLAS_NUM_THREADS=1``), so this is what makes a cluster's numbers equal a laptop's.
Either way a progress bar shows on a terminal, and a variant that raises stops the batch
with a :class:`VariantError` naming its index and seed. The layer sits at the bottom of
nseca (it imports only :mod:`nseca.errors`), so every layer can run its batches on it:
``sim.batch`` (Monte Carlo over the hardware profile, ensembles) and ``design.batch``
(every muscle of a model). docs/scale-out.md tells how to start a cluster.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import multiprocessing as mp
import os
import re
import sys
import uuid
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any, TypeVar

import numpy as np

from nseca.errors import NsecaError, ParameterError

V = TypeVar("V")
R = TypeVar("R")

#: What to install for ``scheduler``: the optional extra that brings dask.distributed.
DASK_EXTRA = "nseca[dask]"

#: Seconds to wait for a Dask scheduler to answer before giving up.
CONNECT_TIMEOUT = 10.0
#: What a scheduler address looks like: ``[PROTOCOL://]HOST:PORT`` (``tcp://10.0.0.5:8786``).
ADDRESS = re.compile(r"^(?:[a-z][a-z0-9+.-]*://)?[^\s:/]+(?:\.[^\s:/]+)*:\d{1,5}$|"
                     r"^(?:[a-z][a-z0-9+.-]*://)?\[[0-9a-fA-F:]+\]:\d{1,5}$")


def variant_seeds(seed: int, n: int) -> list[int]:
    """Independent 63-bit seeds for ``n`` variants from one master ``seed``."""
    return [int(s.generate_state(1, dtype=np.uint64)[0] >> np.uint64(1))
            for s in np.random.SeedSequence(seed).spawn(n)]


class VariantError(NsecaError):
    """A variant of a batch failed; the message names its index, seed and the error.
    (Raised in the worker with the message only: nseca's own errors do not all survive
    pickling, a message does.)"""


class SchedulerError(NsecaError):
    """A Dask scheduler cannot be used: dask.distributed is not installed, or nothing
    answers at the address in time; the message names the address and what to do."""


#: The process that pinned its BLAS to one thread (a worker; see :func:`_pin_blas`).
_PINNED_PID: int | None = None


def _pin_blas() -> None:
    """One BLAS thread for the rest of this worker process (once per process)."""
    global _PINNED_PID
    if os.getpid() != _PINNED_PID:
        from threadpoolctl import threadpool_limits

        threadpool_limits(1, user_api="blas")
        _PINNED_PID = os.getpid()


def _one_blas_thread() -> contextlib.AbstractContextManager:
    """One BLAS thread while a batch runs in the caller's process, restored after."""
    from threadpoolctl import threadpool_limits

    return threadpool_limits(1, user_api="blas")


def _call(fn: Callable[[Any, int], Any], index: int, variant: Any, seed: int) -> Any:
    try:
        return fn(variant, seed)
    except Exception as exc:
        raise VariantError(_failed(index, seed, exc)) from None


def _failed(index: int, seed: int, exc: BaseException) -> str:
    return f"variant {index} (seed {seed}): {type(exc).__name__}: {exc}"


@dataclass(frozen=True)
class _Task:
    """One variant's call, opaque to Dask (a bare tuple argument whose first item is
    callable would be read as a task of the graph)."""

    fn: Callable[[Any, int], Any]
    index: int
    variant: Any
    seed: int

    def run(self) -> Any:
        _pin_blas()  # a worker started without its nanny has the machine's thread count
        return _call(self.fn, self.index, self.variant, self.seed)


def _run_task(task: _Task) -> Any:
    return task.run()


def run_batch(fn: Callable[[V, int], R], variants: Sequence[V], *, workers: int | None = 2,
              seed: int = 0, progress: bool = True, desc: str = "batch",
              scheduler: Any = None, connect_timeout: float | None = None) -> list[R]:
    """Run ``fn(variant, variant_seed)`` for every variant; results in input order.

    ``workers``: local processes (None: all cores; 1: in this process); ignored with
    ``scheduler``, the address of a Dask scheduler (``"tcp://HOST:8786"``) or a
    ``distributed.Client`` (used as it is and left open; a client opened from an address
    is closed at the end). ``connect_timeout`` [s]: how long to wait for that address
    (default :data:`CONNECT_TIMEOUT`).
    ``fn`` and the variants must be picklable (a top-level function, plain data or frozen
    dataclasses); on a cluster, ``fn``'s module must be importable on the workers.
    ``progress``: a bar named ``desc`` on a terminal.

    Raises :class:`VariantError` (the first variant seen failing, by index and seed) and,
    for a scheduler that cannot be used, :class:`SchedulerError`.
    """
    items = list(variants)
    if workers is None:
        workers = os.cpu_count() or 1
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ParameterError("workers", workers, "an integer ≥ 1 or None", owner="run_batch")
    if isinstance(scheduler, str) and not scheduler.strip():
        raise ParameterError("scheduler", scheduler, "a Dask scheduler address such as "
                             "tcp://HOST:8786", owner="run_batch")
    seeds = variant_seeds(seed, len(items))
    bar = _bar(len(items), desc, progress)
    try:
        if scheduler is not None:
            timeout = CONNECT_TIMEOUT if connect_timeout is None else connect_timeout
            return _run_dask(fn, items, seeds, scheduler, bar, desc, timeout)
        return _run_local(fn, items, seeds, workers, bar)
    finally:
        bar.close()


def _run_local(fn: Callable[[Any, int], Any], items: list, seeds: list[int], workers: int,
               bar: Any) -> list:
    results: list[Any] = [None] * len(items)
    if workers == 1 or len(items) <= 1:
        with _one_blas_thread():
            for i, (v, s) in enumerate(zip(items, seeds, strict=True)):
                results[i] = _call(fn, i, v, s)
                bar.update(1)
        return results
    ctx = mp.get_context("fork") if "fork" in mp.get_all_start_methods() else None
    with cf.ProcessPoolExecutor(max_workers=min(workers, len(items)), mp_context=ctx,
                                initializer=_pin_blas) as pool:
        futures = {pool.submit(_call, fn, i, v, s): i
                   for i, (v, s) in enumerate(zip(items, seeds, strict=True))}
        try:
            for fut in cf.as_completed(futures):
                results[futures[fut]] = fut.result()
                bar.update(1)
        except BaseException:
            pool.shutdown(wait=True, cancel_futures=True)  # no work after the failure
            raise
    return results


def _run_dask(fn: Callable[[Any, int], Any], items: list, seeds: list[int], scheduler: Any,
              bar: Any, desc: str, timeout: float) -> list:
    """One task per variant on the cluster, keyed by index; results in input order."""
    if not items:
        return []
    with dask_client(scheduler, timeout) as client:
        from distributed import as_completed

        run = uuid.uuid4().hex[:8]  # a batch's keys never collide with another's
        keys = [f"{desc}-{run}-{i}" for i in range(len(items))]
        tasks = [_Task(fn, i, v, s) for i, (v, s) in enumerate(zip(items, seeds, strict=True))]
        futures = client.map(_run_task, tasks, key=keys, retries=0)
        index = {f.key: i for i, f in enumerate(futures)}
        results: list[Any] = [None] * len(items)
        try:
            for fut in as_completed(futures, loop=client.loop):
                i = index[fut.key]
                try:
                    results[i] = fut.result()
                except VariantError:
                    raise
                except Exception as exc:  # lost worker, unpicklable fn, missing module…
                    raise VariantError(_failed(i, seeds[i], exc)) from None
                bar.update(1)
        finally:
            client.cancel(futures)  # release the results (and stop the rest on a failure)
        return results


@contextlib.contextmanager
def dask_client(scheduler: Any, timeout: float = CONNECT_TIMEOUT) -> Iterator[Any]:
    """A ``distributed.Client`` for ``scheduler``: the client itself when one is given
    (left open), else a new one connected to the address (closed on exit).

    Raises :class:`SchedulerError` naming the address when dask.distributed is not
    installed or nothing answers there within ``timeout`` seconds.
    """
    if not isinstance(scheduler, str):
        yield scheduler
        return
    if not ADDRESS.match(scheduler):
        raise SchedulerError(f"{scheduler!r} is not a Dask scheduler address: give "
                             "[PROTOCOL://]HOST:PORT, e.g. tcp://127.0.0.1:8786 (what "
                             "`dask scheduler` prints)")
    try:
        from distributed import Client
    except ImportError:
        raise SchedulerError(f"the Dask scheduler {scheduler} needs dask.distributed, which "
                             f"is not installed: pip install '{DASK_EXTRA}'") from None
    try:
        client = Client(scheduler, timeout=timeout, set_as_default=False)
    except Exception as exc:  # refused, timed out, a malformed address
        detail = " ".join(str(exc).split()) or type(exc).__name__
        raise SchedulerError(f"cannot reach the Dask scheduler at {scheduler} within "
                             f"{timeout:g} s ({detail}); start one with `dask scheduler` and "
                             f"workers with `dask worker {scheduler}`") from None
    try:
        yield client
    finally:
        client.close()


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
