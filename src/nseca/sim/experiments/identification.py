"""Friction identification on a setup's plant (paper §5.2, Eq. 19–20), and its cache.

Steps 1–2 of the ``friction`` experiment (:mod:`nseca.sim.experiments.friction`): the
``paper`` force loop with *no* friction model runs an up-and-down staircase of tension
commands (:func:`run_staircase`, the tension sensor averaged per level, repeats combined
by the trimmed mean) and triangles of the spring-side tension at two rates
(:func:`run_sliding_ramp`); Eq. 20 is fitted to each branch (:class:`Identification`;
the ramps' part alone, :class:`SlidingIdentification`, is all the ``improved``
controller needs and is computed without the staircase when nothing else asks for it).

Every controller built on a setup compensates with the friction identified on *that*
setup's plant (:meth:`ExperimentSetup.identified_model
<nseca.sim.experiments.setup.ExperimentSetup.identified_model>`), so the identification
is computed once per setup and kept in :data:`IDENTIFICATIONS`
(:class:`IdentificationCache`).

This module sits below :mod:`.setup`: it knows a setup only through the
:class:`PlantSetup` protocol, so ``setup`` imports it and not the other way round.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from nseca.actuator import Plant
from nseca.control.force import ForceController, ForceGains
from nseca.control.model import ControllerModel
from nseca.control.reference import build_table, isometric_length_reference
from nseca.control.safety import SafetyLimits
from nseca.identify.damping import DampingFit, damping_lever, fit_pulley_damping
from nseca.identify.friction import (
    TENSION_RANGE,
    FrictionFit,
    fit_friction,
    fit_unloading_friction,
    trimmed_mean,
)
from nseca.mechanism import PulleyFriction, UnloadingFriction
from nseca.sim.runlog import RunLog

LEVELS = tuple(float(x) for x in range(2, 27, 2))
REPEATS = 10
HOLD = 1.2
WINDOW = 0.3
PRELOAD = 0.6
T_START = 0.5
RAMP_RATE = 20.0  # N/s: near the operating sliding speeds (the pulley damping adds a
#: speed-dependent part that a slow ramp would miss)
#: Fraction of the motor's cable speed the sliding ramp may ask for (:func:`sliding_rate`).
RAMP_SPEED_USE = 0.6
#: Seconds the sliding ramp holds 1 N at its end (the loop's lag behind the ramp).
RAMP_TAIL = 0.5
#: The second sliding ramp's rate, as a fraction of the first's: the two rates separate
#: the pulley's viscous damping from the static branches (:mod:`nseca.identify.damping`).
SLOW_RAMP = 0.5


def sliding_rate(profile: Any, model: ControllerModel, levels: tuple[float, ...] = LEVELS
                 ) -> float:
    """The sliding ramp's tension rate [N/s]: :data:`RAMP_RATE`, lowered where the spring
    is so soft that the motor could not follow it. Ramping the tension at r N/s needs a
    cable speed r/K(F) (K the mechanism's tangent stiffness, from the controller's model);
    the rate keeps that within :data:`RAMP_SPEED_USE` of the motor's cable speed at every
    level (group 7 needs 17 mm/s of 33 mm/s at 20 N/s; a soft force-scaled design, K
    ≈ 0.4 N/mm at 2 N, would need 50 mm/s and never reach the top levels)."""
    from nseca.hardware.limits import max_cable_speed

    mech = model.mechanism
    f = np.array([lv for lv in levels if lv < mech.peak_tension])
    k = np.asarray(mech.tangent_stiffness(mech.xi_from_tension(f)), dtype=float)
    v = np.array([max_cable_speed(profile, float(x)) for x in f])
    return float(min(RAMP_RATE, RAMP_SPEED_USE * float(np.min(v * k))))


class PlantSetup(Protocol):
    """What the identification needs of a setup
    (:class:`~nseca.sim.experiments.setup.ExperimentSetup` provides it)."""

    seed: int
    profile: Any  # the nominal hardware profile (what a protocol is planned with)

    @property
    def dt(self) -> float: ...

    @property
    def key(self) -> str: ...

    def plant(self) -> Plant: ...

    def run(self, plant: Plant, controller: Any, duration: float, **options: Any
            ) -> RunLog: ...  # simulated, or on the setup's device

    def nominal_model(self) -> ControllerModel: ...

    def safety(self, **changes: Any) -> SafetyLimits: ...

    @property
    def paper_gains(self) -> ForceGains: ...


def staircase(levels: tuple[float, ...] = LEVELS, hold: float = HOLD, dt: float = 1e-3,
              preload: float = PRELOAD, t_start: float = T_START
              ) -> tuple[np.ndarray, np.ndarray, list[tuple[float, float, str]]]:
    """Command per tick for the up-and-down staircase; returns (t, F, windows) with
    windows = (t_begin, t_end, branch) of each level's measurement, up then down."""
    seq = [(f, "loading") for f in levels] + [(f, "unloading") for f in levels[-2::-1]]
    n = round((t_start + hold * len(seq)) / dt) + 1
    t = np.arange(n) * dt
    f = np.full(n, preload)
    windows = []
    for j, (level, branch) in enumerate(seq):
        t0 = t_start + j * hold
        f[t >= t0 - 1e-12] = level
        windows.append((t0 + hold - WINDOW, t0 + hold, branch))
    return t, f, windows


def _measure(log: RunLog, windows: list[tuple[float, float, str]], column: str) -> np.ndarray:
    t = log.t
    x = np.asarray(log[column])
    return np.array([np.nanmean(x[(t >= a - 1e-9) & (t < b - 1e-9)]) for a, b, _ in windows])


@dataclass(frozen=True)
class StaircaseData:
    """Trimmed-mean tension-sensor readings per level and branch [N]."""

    levels: tuple[float, ...]
    loading: np.ndarray
    unloading: np.ndarray  # levels[:-1], approached from above
    repeats: np.ndarray = field(repr=False)
    logs: tuple[RunLog, ...] = field(repr=False, default=())

    def to_dict(self) -> dict[str, Any]:
        return {"levels_n": list(self.levels), "loading_measured_n": self.loading,
                "unloading_measured_n": self.unloading}


def run_staircase(setup: PlantSetup, make_controller: Any, repeats: int = REPEATS,
                  keep_logs: int = 1) -> StaircaseData:
    """Run the staircase ``repeats`` times (seeds setup.seed + j) with the controller
    ``make_controller(force_per_tick)``; trimmed mean per level."""
    t, f, windows = staircase(dt=setup.dt)
    plant = setup.plant()
    reps = []
    logs = []
    for j in range(repeats):
        ctl = make_controller(f)
        log = setup.run(plant, ctl, float(t[-1]), initial_tension=PRELOAD,
                        seed=int(setup.seed) + j, meta={"phase": "friction-staircase"})
        reps.append(_measure(log, windows, "meas_tension"))
        if j < keep_logs:
            logs.append(log)
    reps_a = np.array(reps)
    tm = trimmed_mean(reps_a, axis=0) if repeats >= 3 else reps_a.mean(axis=0)
    n_up = len(LEVELS)
    unloading = tm[n_up:][::-1]  # levels 2 .. 24 approached from above
    return StaircaseData(levels=LEVELS, loading=tm[:n_up], unloading=unloading,
                         repeats=reps_a, logs=tuple(logs))


def run_sliding_ramp(setup: PlantSetup, model: ControllerModel, repeats: int = 3,
                     rate: float | None = None, seed_offset: int = 100
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Triangle of the spring-side tension (1 N → top → 1 N at ``rate`` N/s) with the
    uncompensated ``paper`` loop; per level of LEVELS, the trimmed mean (over repeats) of
    the tension sensor while the pulley slides: (levels, loading T, unloading T) [N].
    ``rate`` defaults to :func:`sliding_rate` (20 N/s unless the spring is too soft); the
    repeats run with seeds setup.seed + ``seed_offset`` + j."""
    plant = setup.plant()
    rate = sliding_rate(setup.profile, model) if rate is None else rate  # nominal: a plan
    dt = setup.dt
    top = LEVELS[-1] + 1.0 + 0.3 * rate  # the loop lags the ramp by ≈ rate·0.1 s
    t_up = (top - 1.0) / rate
    # after the ramp down, 1 N is held for RAMP_TAIL so the lagging loop passes 2 N
    n = round((T_START + 2 * t_up + RAMP_TAIL) / dt) + 1
    t = np.arange(n) * dt
    tau = np.clip(t - T_START, 0.0, None)
    f = np.where(tau <= t_up, 1.0 + rate * tau, top - rate * (tau - t_up))
    f = np.clip(f, 1.0, top)
    table = build_table(model, f, isometric_length_reference(n), dt, feedforward=False)
    up, down = [], []
    for j in range(repeats):
        ctl = ForceController(model, table, setup.paper_gains, dt=dt, observer=False,
                              safety=setup.safety(), name="paper-uncompensated")
        log = setup.run(plant, ctl, float(t[-1]), initial_tension=1.0,
                        seed=int(setup.seed) + seed_offset + j, meta={"phase": "sliding-ramp"})
        est = np.asarray(log["ctrl_force_est"])
        ten = np.asarray(log["meas_tension"])
        rising = (tau > 0.0) & (tau <= t_up)
        falling = tau > t_up + 4.0 / rate  # past the stick band after the reversal
        u_j, d_j = [], []
        for level in LEVELS:
            near = np.abs(est - level) < 0.25
            sel = near & rising
            u_j.append(np.nanmean(ten[sel]) if np.any(sel) else np.nan)
            sel = near & falling
            d_j.append(np.nanmean(ten[sel]) if np.any(sel) else np.nan)
        up.append(u_j)
        down.append(d_j)
    up_a, down_a = np.array(up), np.array(down)
    agg = (lambda a: trimmed_mean(a, axis=0)) if repeats >= 3 else (lambda a: a.mean(axis=0))
    return np.array(LEVELS), agg(up_a), agg(down_a)


@dataclass(frozen=True)
class SlidingIdentification:
    """The static sliding branches of the ramps at two rates (``sliding_loading``,
    ``sliding_unloading``) and the pulley's viscous damping the two rates separate
    (``damping``): all the ``improved`` controller's friction model needs (its stick-band
    observer; creep is tracked by its cable-stretch propagation). Six ramps, ≈ 33 s of
    plant time — a tenth of the paper's staircase, which it does not need."""

    sliding_loading: FrictionFit
    sliding_unloading: FrictionFit
    damping: DampingFit | None = None

    @property
    def pulley_damping(self) -> float:
        """The identified pulley damping c_p [N·s/m] (0 without a two-rate fit)."""
        return 0.0 if self.damping is None else float(self.damping.pulley_damping)

    def model_friction(self, controller: str = "improved"
                       ) -> tuple[PulleyFriction | None, UnloadingFriction | None]:
        """(loading, unloading) friction of the ``improved`` controller: both sliding
        branches (a fit that cannot compensate: None, see
        :meth:`Identification.model_friction`). The ``paper`` controller's comes from the
        staircase, which this part does not hold (ParameterError)."""
        if controller != "improved":
            from nseca.errors import ParameterError

            raise ParameterError("controller", controller, "improved (the paper controller "
                                 "needs the staircase: Identification)",
                                 owner="SlidingIdentification")
        return _safe(self.sliding_loading), _safe(self.sliding_unloading)

    def to_dict(self) -> dict[str, Any]:
        return {"sliding_loading": self.sliding_loading.to_dict(),
                "sliding_unloading": self.sliding_unloading.to_dict(),
                "damping": None if self.damping is None else self.damping.to_dict()}


def _safe(fit: FrictionFit) -> PulleyFriction | UnloadingFriction | None:
    try:
        return fit.friction
    except Exception:  # an unphysical fit: fall back (mirror image / none)
        return None


@dataclass(frozen=True)
class Identification:
    """The friction identified on a setup's plant (module docstring):
    the paper's staircase fits (``loading``, ``unloading``: each level held, so they
    include the pulley's creep during the hold) and the sliding part
    (:class:`SlidingIdentification`: ``sliding_loading``, ``sliding_unloading``,
    ``damping``)."""

    loading: FrictionFit
    unloading: FrictionFit
    sliding_loading: FrictionFit
    sliding_unloading: FrictionFit
    before: StaircaseData
    damping: DampingFit | None = None

    @property
    def sliding(self) -> SlidingIdentification:
        """The sliding part (what the ``improved`` controller uses)."""
        return SlidingIdentification(self.sliding_loading, self.sliding_unloading,
                                     self.damping)

    @property
    def pulley_damping(self) -> float:
        """The identified pulley damping c_p [N·s/m] (0 without a two-rate fit)."""
        return self.sliding.pulley_damping

    def model_friction(self, controller: str) -> tuple[PulleyFriction | None,
                                                       UnloadingFriction | None]:
        """(loading, unloading) friction a controller uses: ``paper`` — the staircase
        loading fit (Eq. 21 as in the paper); ``improved`` — both sliding branches. A fit
        that cannot compensate (:meth:`FrictionFit.compensation_problem
        <nseca.identify.friction.FrictionFit.compensation_problem>`: on a very stiff, short
        spring the staircase gives a loading fit whose forward map is not monotonic) is
        not used: that controller then runs without that branch's compensation, and the
        ``friction`` experiment reports the fit and why (``compensation_problem``)."""
        if controller == "paper":
            return _safe(self.loading), None
        return self.sliding.model_friction(controller)

    def to_dict(self) -> dict[str, Any]:
        return {"loading": self.loading.to_dict(), "unloading": self.unloading.to_dict(),
                **self.sliding.to_dict()}


def measurable(tension: Any) -> np.ndarray:
    """Which levels' tensions Eq. 20 can be fitted to: finite and within
    :data:`~nseca.identify.friction.TENSION_RANGE` (a level the sensor cannot resolve —
    e.g. a KSF50 zero error on a very stiff spring reads a slack cable as loaded — is
    dropped, not fitted)."""
    t = np.asarray(tension, dtype=float)
    lo, hi = TENSION_RANGE
    with np.errstate(invalid="ignore"):
        return np.isfinite(t) & (t >= lo) & (t <= hi)


def uncompensated(setup: PlantSetup, model: ControllerModel) -> Any:
    """``make(force_per_tick)`` of the ``paper`` loop with no friction model (the
    identification's controller): Eq. 9–12 on the nominal ``model``, no Eq. 21."""

    def make(force: np.ndarray) -> ForceController:
        table = build_table(model, force, isometric_length_reference(force.size), setup.dt,
                            feedforward=False)
        return ForceController(model, table, setup.paper_gains, dt=setup.dt,
                               observer=False, safety=setup.safety(),
                               name="paper-uncompensated")

    return make


def identify(setup: PlantSetup, repeats: int = REPEATS,
             sliding: SlidingIdentification | None = None) -> Identification:
    """Identify the friction on the setup's plant, uncached (module docstring): the
    staircase with ``repeats`` repeats, then the sliding part (:func:`identify_sliding`,
    unless ``sliding`` is given). Use :data:`IDENTIFICATIONS` to compute it once per
    setup."""
    model = setup.nominal_model()
    data = run_staircase(setup, uncompensated(setup, model), repeats)
    lv = np.array(LEVELS)
    part = identify_sliding(setup) if sliding is None else sliding
    a, b = measurable(data.loading), measurable(data.unloading)
    return Identification(loading=fit_friction(lv[a], data.loading[a]),
                          unloading=fit_unloading_friction(lv[:-1][b], data.unloading[b]),
                          sliding_loading=part.sliding_loading,
                          sliding_unloading=part.sliding_unloading,
                          before=data, damping=part.damping)


def identify_sliding(setup: PlantSetup) -> SlidingIdentification:
    """The sliding part alone, uncached (:func:`sliding_branches`, Eq. 20 fitted to each
    static branch): what the ``improved`` controller needs, without the staircase."""
    lv_r, damping = sliding_branches(setup, setup.nominal_model())
    up, down = damping.loading, damping.unloading
    c, d = measurable(up), measurable(down)
    return SlidingIdentification(sliding_loading=fit_friction(lv_r[c], up[c]),
                                 sliding_unloading=fit_unloading_friction(lv_r[d], down[d]),
                                 damping=damping)


def sliding_branches(setup: PlantSetup, model: ControllerModel
                     ) -> tuple[np.ndarray, DampingFit]:
    """The sliding ramp (:func:`run_sliding_ramp`) at its rate r and at
    :data:`SLOW_RAMP`·r; (levels, the pulley damping and static branches they give,
    :func:`~nseca.identify.damping.fit_pulley_damping` with the levers of the nominal
    ``model``'s mechanism)."""
    rate = sliding_rate(setup.profile, model)
    rates = (rate, SLOW_RAMP * rate)
    runs = [run_sliding_ramp(setup, model, rate=r, seed_offset=100 * (j + 1))
            for j, r in enumerate(rates)]
    lv = runs[0][0]
    lever = damping_lever(model.mechanism, lv)
    fit = fit_pulley_damping(lever, rates, [u for _l, u, _d in runs],
                             [d for _l, _u, d in runs])
    return lv, fit


class IdentificationCache:
    """The friction identifications of this process, computed once per setup.

    A full identification takes ten staircases and six ramps (two rates, three each; ≈ 340
    s of plant time), and every controller built on a setup needs a part of it: the
    ``paper`` controller the staircase fits (:meth:`get`), the ``improved`` controller
    only the sliding part (:meth:`sliding`, the six ramps). Each is computed on first use
    and returned afterwards; a full identification reuses a sliding part computed before
    (and :meth:`sliding` the full one's), so a plant never runs a protocol twice.

    Keyed by ``(ExperimentSetup.key, repeats)`` (a sliding part alone: ``(key,
    "sliding")``): the key hashes everything the identification depends on (hardware
    profile, mechanism, true friction, spring-rate error, seed) and nothing else, so two
    setups that differ only in the emulated muscle share one identification, and a run with
    other ``repeats`` gets its own. The cache lives in one process: the workers of ``nseca
    reproduce`` and ``sim.batch`` each identify for themselves, which gives the same
    numbers (the runs are seeded). It is not locked; use it from one thread.
    """

    def __init__(self) -> None:
        self._items: dict[tuple[str, int], Identification] = {}
        self._sliding: dict[str, SlidingIdentification] = {}  # parts with no full one yet

    def get(self, setup: PlantSetup, repeats: int = REPEATS) -> Identification:
        """The identification of ``setup`` with ``repeats`` staircase repeats, computed
        on the first call for this key."""
        key = (setup.key, int(repeats))
        if key not in self._items:
            self._items[key] = identify(setup, repeats, sliding=self._sliding_of(setup.key))
            self._sliding.pop(setup.key, None)
        return self._items[key]

    def sliding(self, setup: PlantSetup) -> SlidingIdentification:
        """The sliding part of ``setup``'s identification (:func:`identify_sliding`),
        computed on the first call unless a full identification has it already."""
        part = self._sliding_of(setup.key)
        if part is None:
            part = self._sliding[setup.key] = identify_sliding(setup)
        return part

    def _sliding_of(self, setup_key: str) -> SlidingIdentification | None:
        full = next((v for k, v in self._items.items() if k[0] == setup_key), None)
        return full.sliding if full is not None else self._sliding.get(setup_key)

    def __iter__(self) -> Iterator[tuple[str, int | str]]:
        """The ``(setup key, repeats)`` pairs identified so far, oldest first, then
        ``(setup key, "sliding")`` of the sliding parts identified alone."""
        return iter((*self._items, *((k, "sliding") for k in self._sliding)))

    def __contains__(self, key: object) -> bool:
        return key in tuple(self)

    def __len__(self) -> int:
        return len(self._items) + len(self._sliding)

    def clear(self) -> None:
        """Forget every identification (the next :meth:`get` computes again)."""
        self._items.clear()
        self._sliding.clear()

    def discard(self, setup_key: str) -> None:
        """Forget the identifications of the setup with key ``setup_key`` (every
        ``repeats``, and its sliding part): what an ensemble does after each plant, so that
        a worker running many plants does not keep each one's staircase logs."""
        for key in [k for k in self._items if k[0] == setup_key]:
            del self._items[key]
        self._sliding.pop(setup_key, None)


#: The process's identification cache: :meth:`ExperimentSetup.identified_model
#: <nseca.sim.experiments.setup.ExperimentSetup.identified_model>`, the ``friction``
#: experiment and the ensembles' ``identification`` read it.
IDENTIFICATIONS = IdentificationCache()
