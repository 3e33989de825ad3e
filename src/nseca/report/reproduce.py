"""``nseca reproduce``: rebuild the paper's results as a report.

Runs the stages of :mod:`nseca.report.stages` into a temporary folder, writes
``index.html`` (every figure with its caption and CSV data), ``summary.json`` (every
metric, every stage's status) and moves the folder into place only at the end, so an
interrupted run never leaves a half-written report.

The ``ensemble`` stage (:mod:`nseca.report.ensemble_stage`) runs last, in this process
(its plants in ``workers`` processes of their own), after the other stages, with the
setup they built.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from nseca import __version__
from nseca.errors import SEED_MAX, ParameterError
from nseca.io.atomic import StagedDirectory, atomic_write, beside
from nseca.io.jsonout import to_jsonable
from nseca.io.outguard import check_output, output_lock
from nseca.report.html import build_index
from nseca.report.pipeline import Context, Stage, StageResult, run_stages


@dataclass
class ReproduceResult:
    """Outcome of a reproduction: where it went, every stage, the paper table."""

    out: Path
    stages: list[StageResult]
    table: list[dict[str, Any]]
    seconds: float
    settings: dict[str, Any] = field(default_factory=dict)
    summary: dict[str, Any] = field(default_factory=dict)

    #: When a stage failed and an earlier report was at the requested path, the new report
    #: was kept beside it (``out``) and ``kept_beside`` names the requested path.
    kept_beside: Path | None = None

    @property
    def failed(self) -> list[str]:
        """The stages that failed (a skipped stage did not fail)."""
        return [s.name for s in self.stages if s.status == "failed"]

    def to_dict(self) -> dict[str, Any]:
        return {
            "nseca_version": __version__,
            "out": str(self.out),
            "seconds": self.seconds,
            "settings": self.settings,
            "failed_stages": self.failed,
            "paper_table": self.table,
            "stages": {s.name: s.to_dict() for s in self.stages},
        }


def _relative(summary: Any, root: Path) -> Any:
    """Make the file paths in a summary relative to the report folder."""
    if isinstance(summary, dict):
        return {k: _relative(v, root) for k, v in summary.items()}
    if isinstance(summary, list):
        return [_relative(v, root) for v in summary]
    if isinstance(summary, str) and summary.startswith(str(root)):
        return str(Path(summary).relative_to(root))
    return summary


#: Stages run in the second worker when two are used (the rest, in order, in the first):
#: the virtual-muscle experiments and the passive test, which need no result of the
#: others. Each worker identifies the plant's friction itself (deterministic per seed), so
#: the numbers are those of a serial run.
SECOND_LANE = ("datasheet", "passive", "contraction", "isometric", "quick-release")
#: Stages run in this process after the others when two workers are used: the ensemble
#: runs its plants in processes of its own (a pool's worker cannot start any).
AFTER_LANES = ("ensemble",)
#: What a lane hands back to this process for the stages after the lanes (the setup and
#: what it is built from, so they are not computed again).
HANDED_BACK = ("muscle", "design_optimized", "setup", "sweep", "activation")


def _lanes(names: Sequence[str], workers: int) -> list[list[str]]:
    if workers < 2:
        return [list(names)]
    second = [n for n in names if n in SECOND_LANE]
    first = [n for n in names if n not in SECOND_LANE]
    return [lane for lane in (first, second) if lane]


#: The worker's queue of finished stages (set by :func:`_init_worker`).
_STAGE_QUEUE: Any = None


def _run_lane(names: list[str], ctx_args: dict[str, Any], outdir: Path
              ) -> tuple[list[StageResult], dict[str, Any]]:
    """Worker: run the named built-in stages, reporting each as it finishes; their
    results and the :data:`HANDED_BACK` values the stages left in the context."""
    from nseca.report.stages import STAGES

    by_name = {s.name: s for s in STAGES}
    ctx = Context(**ctx_args)
    results = run_stages([by_name[n] for n in names], ctx, outdir, on_done=_STAGE_QUEUE.put)
    return results, {k: ctx.shared[k] for k in HANDED_BACK if k in ctx.shared}


def _init_worker(stage_queue: Any) -> None:
    """Workers leave Ctrl-C to the parent, which stops them (no traceback from a child),
    report finished stages on ``stage_queue``, and show a warning as a one-line note, as
    the command itself does."""
    import signal

    from nseca.io.notes import show_warnings_as_notes

    global _STAGE_QUEUE
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _STAGE_QUEUE = stage_queue
    show_warnings_as_notes("reproduce")


def _run_parallel(names: list[str], ctx_args: dict[str, Any], outdir: Path, workers: int,
                  on_stage: Callable[[StageResult], None] | None,
                  shared: dict[str, Any] | None = None) -> list[StageResult]:
    """The built-in stages in up to two processes; results in ``names``' order. The
    lanes' :data:`HANDED_BACK` values go into ``shared`` (the first lane's first).

    On Ctrl-C (or any error) in the parent the worker processes are terminated at once.
    """
    import multiprocessing as mp
    import queue as queue_mod
    import signal

    lanes = _lanes(names, workers)
    ctx = mp.get_context("spawn")
    q = ctx.Queue()
    # Children inherit a blocked SIGINT through fork and exec, so a Ctrl-C while they
    # boot cannot interrupt them mid-import (their initializer then ignores it: the parent
    # stops them). The parent *blocks* it only while it launches them, never ignores it:
    # a Ctrl-C that arrives in that window stays pending and is raised here as soon as the
    # mask is restored, inside the try that terminates the pool — on a loaded machine the
    # window is long enough for a Ctrl-C to land in it, and an ignored one was lost.
    mask = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        pool = ctx.Pool(len(lanes), initializer=_init_worker, initargs=(q,))
    except BaseException:
        signal.pthread_sigmask(signal.SIG_SETMASK, mask)
        raise
    try:
        signal.pthread_sigmask(signal.SIG_SETMASK, mask)  # a pending Ctrl-C is raised here
        jobs = [pool.apply_async(_run_lane, (lane, ctx_args, outdir)) for lane in lanes]
        pending = len(names)
        while pending and not all(j.ready() for j in jobs):
            try:
                res = q.get(timeout=0.2)
            except queue_mod.Empty:
                continue
            pending -= 1
            if on_stage is not None:
                on_stage(res)
        done = [j.get() for j in jobs]
        results = [r for rs, _ in done for r in rs]
        if shared is not None:
            for _, handed in reversed(done):
                shared.update(handed)
        while pending:  # stages that finished after the last look at the queue
            res = q.get()
            pending -= 1
            if on_stage is not None:
                on_stage(res)
        pool.close()
    finally:
        pool.terminate()
        pool.join()
        q.close()
    order = {n: i for i, n in enumerate(names)}
    return sorted(results, key=lambda r: order[r.name])


def check_inputs(*, muscle: str, osim: str | Path | None, profile: str | Path | None,
                 seed: int, force_scale: float | str = 1.0, ensemble: int = 0,
                 ensemble_seed: int | None = None):
    """Everything a reproduction needs, checked before the first stage.

    The seed; the model file and the muscle in it (or the built-in library); the hardware
    profile file; for a muscle of a model nseca does not ship, the ``opensim`` package
    (the muscle's motion and its activation come from OpenSim: the fit range's sweep and
    Static Optimization). Raises the error of the first problem found; its field is the
    argument's name (``muscle``, ``seed``, ``osim``, ``profile``, ``force_scale``: a
    number in (0, 1000] or "auto"; ``ensemble``: a number of plants ≥ 0;
    ``ensemble_seed``: None or a seed). Returns the muscle,
    which the stages then use (the model file is read, and its notes shown, once).
    """
    from nseca.muscle import find_muscle
    from nseca.muscle.osim import BUILTIN_MODELS

    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed <= SEED_MAX:
        raise ParameterError("seed", seed, f"an integer in [0, {SEED_MAX}]")
    if isinstance(ensemble, bool) or not isinstance(ensemble, int) or ensemble < 0:
        raise ParameterError("ensemble", ensemble, "an integer ≥ 0 (drawn plants; 0 skips "
                             "the ensemble stage)")
    if ensemble_seed is not None and (isinstance(ensemble_seed, bool)
                                      or not isinstance(ensemble_seed, int)
                                      or not 0 <= ensemble_seed <= SEED_MAX):
        raise ParameterError("ensemble_seed", ensemble_seed,
                             f"None or an integer in [0, {SEED_MAX}]")
    if force_scale != "auto":
        from nseca.design.target import check_force_scale

        check_force_scale(force_scale)
    m = find_muscle(muscle, osim)
    if profile is not None:
        from nseca.hardware import HardwareProfile

        HardwareProfile.resolve(profile)
    if osim is not None and str(osim) not in BUILTIN_MODELS:
        from nseca.activation.opensim_so import opensim_available

        if not opensim_available():
            raise ParameterError(
                "osim", str(osim), "a built-in model (" + ", ".join(BUILTIN_MODELS) + ") "
                "unless the opensim package is installed (pip install 'nseca[opensim]'): a "
                "muscle of a user's model gets its motion and activation from OpenSim")
    return m


def reproduce(
    out: str | Path = "nseca-report",
    *,
    muscle: str = "BIClong",
    osim: str | Path | None = None,
    profile: str | Path | None = None,
    seed: int = 0,
    stages: Sequence[Stage] | None = None,
    on_stage: Callable[[StageResult], None] | None = None,
    workers: int = 2,
    force: bool = False,
    force_scale: float | str = 1.0,
    ensemble: int = 16,
    ensemble_seed: int | None = None,
) -> ReproduceResult:
    """Run every stage and write the report to ``out`` (replaced whole at the end).

    Before any stage: the inputs are checked (:func:`check_inputs`), ``out`` must be new or
    a report nseca wrote (:func:`nseca.io.outguard.check_output`; ``force`` allows any
    folder but the protected ones), and no other run may be writing ``out`` (a lock). The
    report is built in a temporary folder beside ``out``; if a stage failed and ``out``
    holds an earlier report, the new one is kept beside it (``out.failed-<time>``,
    :attr:`ReproduceResult.out`) and the earlier one is left as it was.

    The built-in stages run in ``workers`` processes (1 or 2: the machine nseca targets
    has two cores); custom ``stages`` always run in this process, in order.

    ``force_scale``: the design's force scale S (the mechanism matches S·F_PE and every
    experiment emulates the muscle S times as strong), or ``"auto"``: the largest S the
    hardware matches to 3 % (:func:`nseca.design.scale.auto_force_scale`).

    ``ensemble``: the drawn plants of the ``ensemble`` stage (0 skips it: the table then
    has no nominal and p95 columns); ``ensemble_seed``: the seed of their draws (None:
    ``seed``). Each drawn plant costs a few seconds per controller.
    """
    if isinstance(workers, bool) or not isinstance(workers, int) or not 1 <= workers <= 2:
        raise ParameterError("workers", workers, "1 or 2")
    resolved = check_inputs(muscle=muscle, osim=osim, profile=profile, seed=seed,
                            force_scale=force_scale, ensemble=ensemble,
                            ensemble_seed=ensemble_seed)
    out = check_output(out, flag="out", kind="dir", force=force)
    with output_lock(out, flag="--out"):
        return _reproduce(out, muscle=muscle, osim=osim, profile=profile, seed=seed,
                          stages=stages, on_stage=on_stage, workers=workers,
                          resolved=resolved, force_scale=force_scale, ensemble=ensemble,
                          ensemble_seed=ensemble_seed)


def _reproduce(out: Path, *, muscle: str, osim: str | Path | None,
               profile: str | Path | None, seed: int, stages: Sequence[Stage] | None,
               on_stage: Callable[[StageResult], None] | None,
               workers: int, resolved: Any, force_scale: float | str = 1.0,
               ensemble: int = 0, ensemble_seed: int | None = None) -> ReproduceResult:
    from nseca.report.stages import STAGES, paper_table

    builtin = stages is None
    stages = list(STAGES if stages is None else stages)
    ctx_args = {"muscle": muscle, "osim": Path(osim) if osim else None,
                "profile": Path(profile) if profile else None, "seed": seed,
                "shared": {"muscle": resolved}, "force_scale": force_scale,
                "ensemble": ensemble, "ensemble_seed": ensemble_seed, "workers": workers}
    ctx = Context(**ctx_args)
    settings = {"muscle": muscle, "osim": str(osim) if osim else None,
                "profile": str(profile) if profile else None, "seed": seed,
                "workers": workers if builtin else 1, "force_scale": force_scale,
                "ensemble": ensemble,
                "ensemble_seed": seed if ensemble_seed is None else ensemble_seed}
    t0 = time.perf_counter()
    staged = StagedDirectory(out)
    tmp = staged.path
    try:
        if builtin and workers > 1:
            after = [s for s in stages if s.name in AFTER_LANES]
            results = _run_parallel([s.name for s in stages if s.name not in AFTER_LANES],
                                    ctx_args, tmp, workers, on_stage, ctx.shared)
            results += run_stages(after, ctx, tmp, on_done=on_stage)
        else:
            results = run_stages(stages, ctx, tmp, on_done=on_stage)
        table = paper_table(results)
        seconds = time.perf_counter() - t0
        result = ReproduceResult(tmp, results, table, seconds, settings)
        summary = _relative(to_jsonable(result.to_dict()), tmp)
        kept = bool(result.failed) and out.exists()  # never replace a report with a failed one
        dest = beside(out, "failed") if kept else out
        summary["out"] = str(dest)
        with atomic_write(tmp / "summary.json") as fh:
            json.dump(summary, fh, indent=2, allow_nan=False)
        page = build_index(
            results, table, tmp,
            title=f"nseca {__version__} — reproduction of the NSECA paper ({muscle})",
            header_notes=[
                "Every number below was computed by this run on the simulated, imperfect "
                "plant: the paper-calibrated twin (docs/twin.md; pulley friction = β × the "
                "paper's fit, the rest of its loss non-dissipative, plus unmodelled "
                "guide-rod friction), drawn within its datasheet tolerances, noisy quantized "
                "sensors; the controllers know only nominal and identified values. See "
                "summary.json for every metric and each figure's CSV for its data.",
            ],
        )
        with atomic_write(tmp / "index.html") as fh:
            fh.write(page)
        result.kept_beside = out if kept else None
        result.out = staged.commit(dest)
    except BaseException:
        staged.discard()
        raise
    result.summary = summary
    return result
