"""Musculotendon equilibrium: the fiber length at which fiber and tendon forces balance.

Given the musculotendon length l_mt, the activation a and optionally the musculotendon
lengthening speed v_mt, find the fiber length l_m with (Eq. 1–2, Thelen 2003)

    F0·(a·f_l(l_m)·f_v + f_PE(l_m))·cos φ(l_m) = F0·f_SE(ε),   ε = (l_mt − l_m·cos φ)/l_ts − 1.

*Compliant* tendon: a vectorized safeguarded Newton iteration on l_m inside the bracket
[l_min, l_max] (l_max puts the tendon at its slack length, where the residual is ≥ 0;
l_min is the pennation model's shortest fiber): every state takes a Newton step, and a
step that leaves its bracket is replaced by bisection, so each state converges. With a
speed, the speed is shared between fiber and tendon by their stiffnesses in series, as
OpenSim's ``Thelen2003Muscle::initMuscleState`` does, and f_v follows from the fiber
speed (an outer fixed point: balance at fixed f_v, update f_v, repeat).
*Rigid* tendon (the paper's simplification): l_t = l_ts, l_m·cos φ = l_mt − l_ts.

All states are solved at once: a NumPy sweep over the arrays (each sweep evaluates only
the states not yet converged), or, from :data:`COMPILED_THRESHOLD` states on, the same
iteration compiled per state (:mod:`nseca.muscle._kernels`); there is no Python loop over
states. A state with no equilibrium raises :class:`~nseca.errors.ConvergenceError` naming
it; NaN is never returned.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from nseca.errors import ConvergenceError, ParameterError
from nseca.muscle import _checks as chk
from nseca.muscle.constants import MuscleConstants

#: Force tolerance of the solution, as a fraction of F0 (OpenSim uses 1e-8·F0).
FORCE_TOLERANCE = 1e-10
#: A solution whose residual exceeds this fraction of F0 is an error.
ACCEPT_TOLERANCE = 1e-8
MAX_ITERATIONS = 100
#: At least this many states are solved by the compiled per-state Newton
#: (:mod:`nseca.muscle._kernels`, the same iteration); fewer by the NumPy sweep.
COMPILED_THRESHOLD = 2_000


@dataclass(frozen=True)
class EquilibriumResult:
    """A musculotendon equilibrium (floats for scalar input, arrays otherwise). SI units.

    Attributes
    ----------
    mt_length: musculotendon length l_mt [m]. mt_velocity: its lengthening speed [m/s].
    activation: the activation used, clamped to [minimum_activation, 1].
    tendon: "compliant" or "rigid".
    fiber_length [m], normalized_fiber_length (l_m/l_opt), fiber_velocity [m/s],
    normalized_fiber_velocity (over v_max·l_opt), pennation_angle [rad],
    tendon_length [m], tendon_strain, tendon_force [N],
    active_fiber_force F_CE [N], passive_fiber_force F_PE [N], fiber_force F_CE + F_PE [N]
    (along the fiber; times cos φ it is the tendon force),
    active_force_length_multiplier f_l, force_velocity_multiplier f_v,
    passive_force_multiplier f_PE,
    residual: fiber force along the tendon minus tendon force [N],
    iterations: solver iterations used (0 for the rigid tendon).
    """

    mt_length: Any
    mt_velocity: Any
    activation: Any
    tendon: str
    fiber_length: Any
    normalized_fiber_length: Any
    fiber_velocity: Any
    normalized_fiber_velocity: Any
    pennation_angle: Any
    tendon_length: Any
    tendon_strain: Any
    tendon_force: Any
    active_fiber_force: Any
    passive_fiber_force: Any
    fiber_force: Any
    active_force_length_multiplier: Any
    force_velocity_multiplier: Any
    passive_force_multiplier: Any
    residual: Any
    iterations: int

    def to_dict(self) -> dict[str, Any]:
        """The fields as a dict (arrays stay arrays; :func:`nseca.cli.common.print_json`
        turns them into lists)."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}


def _state_text(c: MuscleConstants, lmt: float, a: float, v: float) -> str:
    return (f"{c.name}: musculotendon length {lmt!r} m, activation {a!r}, "
            f"musculotendon speed {v!r} m/s")


class _Kernel:
    """The equilibrium residual at a fixed f_v, its derivative, and OpenSim's speed split."""

    def __init__(self, c: MuscleConstants, lmt: np.ndarray, a: np.ndarray,
                 v: np.ndarray | None):
        self.c = c
        self.lmt = lmt
        self.a = a
        self.v = v
        self.fv = None  # fixed force–velocity multiplier per state (None: isometric, 1)

    def __call__(self, lce, idx=None, full: bool = False):
        """(residual, d residual/d l_m) normalized to F0, for states ``idx`` (all if None)."""
        c = self.c
        lmt = self.lmt if idx is None else self.lmt[idx]
        a = self.a if idx is None else self.a[idx]
        fv = 1.0 if self.fv is None else (self.fv if idx is None else self.fv[idx])
        h = c.h
        if h > 0.0:
            s = np.minimum(h / lce, c.sin_max)
            cos = np.sqrt(1.0 - s * s)
            dcos = np.where(h / lce < c.sin_max, h * h / (lce * lce * lce * cos), 0.0)
        else:
            cos = 1.0
            dcos = 0.0
        ln = lce * c.inv_lopt
        fal = c.active_force_length(ln)
        dfal = c.active_force_length_slope(ln)
        fpe = c.passive_force_length(ln)
        dfpe = c.passive_force_length_slope(ln)
        tl = lmt - lce * cos
        eps = tl * c.inv_lts - 1.0
        fse = c.tendon_force_length(eps)
        dfse = c.tendon_force_length_slope(eps)
        fm = a * fal * fv + fpe
        r = fm * cos - fse
        dr = (a * fv * dfal + dfpe) * c.inv_lopt * cos + fm * dcos + dfse * c.inv_lts / cos
        if not full:
            return r, dr
        return dict(r=r, cos=cos, dcos=dcos, fal=fal, dfal=dfal, fpe=fpe, dfpe=dfpe, fse=fse,
                    dfse=dfse, fv=fv, tl=tl, eps=eps)

    def split(self, out: dict) -> tuple[np.ndarray, np.ndarray]:
        """(f_v, fiber speed) from OpenSim's speed sharing at the state of ``out``.

        The musculotendon speed is shared by the fiber (along the tendon) and the tendon in
        proportion to their compliances (``Thelen2003Muscle::initMuscleState``); the fiber
        stiffness depends on f_v, so this is iterated to its fixed point.
        """
        c = self.c
        a, v = self.a, self.v
        cos, dcos = out["cos"], out["dcos"]
        kt = out["dfse"] * c.inv_lts
        slack = ~(out["eps"] > 0.0)
        fv = np.ones_like(a) if self.fv is None else self.fv
        for _ in range(4):
            km = ((a * fv * out["dfal"] + out["dfpe"]) * c.inv_lopt * cos
                  + (a * out["fal"] * fv + out["fpe"]) * dcos) * cos
            ksum = km + kt
            small = (np.abs(ksum) <= 1e-12) | slack
            tendon_share = np.where(small, 1.0, km / np.where(small, 1.0, ksum))
            dlce = (v - tendon_share * v) * cos
            fv = c.force_velocity(dlce * c.inv_vmax_lopt, a)
        return fv, dlce


#: Outer iterations between the force balance (at fixed f_v) and the speed split.
OUTER_ITERATIONS = 20


def solve(m: Any, mt_length: ArrayLike, activation: ArrayLike, velocity: ArrayLike = 0.0,
          tendon: str = "compliant") -> EquilibriumResult:
    """Equilibrium of muscle ``m`` (see the module docstring); inputs broadcast together.

    ``m`` is the muscle's :class:`~nseca.muscle.constants.MuscleConstants` (what
    :meth:`nseca.muscle.Muscle.equilibrium` passes) or anything with a ``constants``
    attribute holding them (a :class:`~nseca.muscle.Muscle`).

    ``activation`` in [0, 1] is clamped to [minimum_activation, 1]; ``velocity`` is the
    musculotendon lengthening speed [m/s]. With a speed (compliant tendon), the force
    balance is solved at a fixed f_v, f_v is updated from the speed split at the new fiber
    length, and this repeats until f_v settles (|Δf_v| ≤ 1e-12; at the kink of the passive
    stiffness at l_opt the split is discontinuous and f_v keeps the last value): the
    returned forces always balance, and f_v and the fiber speed always agree with Eq. 6.
    """
    if tendon not in ("compliant", "rigid"):
        raise ParameterError("tendon", tendon, "'compliant' or 'rigid'")
    lmt_in, s1 = chk.array("mt_length", mt_length)
    chk.positive("mt_length", lmt_in, "m")
    a_in, s2 = chk.activation(activation)
    v_in, s3 = chk.array("velocity", velocity)
    scalar = s1 and s2 and s3
    lmt_b, a_b, v_b = np.broadcast_arrays(lmt_in, a_in, v_in)
    shape = lmt_b.shape
    lmt = lmt_b.ravel().astype(float, copy=True)
    c = m if isinstance(m, MuscleConstants) else m.constants
    a = np.clip(a_b.ravel(), c.a_min, 1.0)
    v = v_b.ravel().astype(float, copy=True)
    use_v = bool(np.any(v != 0.0))

    # Shortest fiber length along the tendon; below it there is no fiber.
    lat_max = lmt - c.lts
    no_fiber = lat_max <= c.lmin * c.cos_max
    if no_fiber.any():
        i = int(np.flatnonzero(no_fiber)[0])
        raise ConvergenceError(
            f"no equilibrium for {_state_text(c, float(lmt[i]), float(a[i]), float(v[i]))}: "
            f"the musculotendon is no longer than the tendon slack length {c.lts!r} m plus "
            "the shortest fiber along the tendon, so no fiber length fits")
    hi = np.sqrt(lat_max * lat_max + c.h * c.h)

    kern = _Kernel(c, lmt, a, v if use_v else None)
    if tendon == "rigid":
        lce = hi
        iterations = 0
        out = kern(lce, full=True)
        cos = np.broadcast_to(out["cos"], lce.shape)
        dlce = v * cos
        fv = c.force_velocity(dlce * c.inv_vmax_lopt, a) if use_v else np.ones_like(lce)
        fm = a * out["fal"] * fv + out["fpe"]
        tl = np.full_like(lce, c.lts)
        eps = np.zeros_like(lce)
        tendon_f = fm * cos * c.f0
        residual = np.zeros_like(lce)
    else:
        iterations = 0
        outer = OUTER_ITERATIONS if use_v else 1
        for _ in range(outer):
            lce, it = _balance(c, kern, hi)
            iterations += it
            out = kern(lce, full=True)
            if not use_v:
                break
            fv_new, _dl = kern.split(out)
            settled = kern.fv is not None and np.max(np.abs(fv_new - kern.fv)) <= 1e-12
            if settled:
                break
            kern.fv = fv_new
        _accept(c, kern, lce, out["r"], iterations)
        cos = np.broadcast_to(out["cos"], lce.shape)
        fv = np.broadcast_to(out["fv"], lce.shape)
        dlce = (c.force_velocity_inverse(fv, a) / c.inv_vmax_lopt if use_v
                else np.zeros_like(lce))
        fm = a * out["fal"] * fv + out["fpe"]
        tl = out["tl"]
        eps = out["eps"]
        tendon_f = out["fse"] * c.f0
        residual = out["r"] * c.f0
    phi = np.arccos(np.clip(cos, -1.0, 1.0))

    def shaped(x):
        x = np.broadcast_to(x, lce.shape).reshape(shape)
        return float(x) if scalar else np.array(x)

    return EquilibriumResult(
        mt_length=shaped(lmt), mt_velocity=shaped(v), activation=shaped(a), tendon=tendon,
        fiber_length=shaped(lce), normalized_fiber_length=shaped(lce * c.inv_lopt),
        fiber_velocity=shaped(dlce), normalized_fiber_velocity=shaped(dlce * c.inv_vmax_lopt),
        pennation_angle=shaped(phi), tendon_length=shaped(tl), tendon_strain=shaped(eps),
        tendon_force=shaped(tendon_f), active_fiber_force=shaped(a * out["fal"] * fv * c.f0),
        passive_fiber_force=shaped(out["fpe"] * c.f0), fiber_force=shaped(fm * c.f0),
        active_force_length_multiplier=shaped(out["fal"]), force_velocity_multiplier=shaped(fv),
        passive_force_multiplier=shaped(out["fpe"]), residual=shaped(residual),
        iterations=int(iterations),
    )


def _balance(c: MuscleConstants, kern: _Kernel, hi: np.ndarray) -> tuple[np.ndarray, int]:
    """Fiber lengths balancing the forces at the kernel's fixed f_v (NumPy or compiled)."""
    if hi.size >= COMPILED_THRESHOLD:
        from nseca.muscle import _kernels

        fv = np.ones_like(hi) if kern.fv is None else kern.fv
        return _kernels.equilibrium_fiber_length(
            c, kern.lmt, kern.a, fv, max(c.lmin, 1e-9 * c.lopt), FORCE_TOLERANCE,
            1e-15 * c.lopt, MAX_ITERATIONS)
    return _newton(c, kern, hi)


def _newton(c: MuscleConstants, kern: _Kernel, hi: np.ndarray) -> tuple[np.ndarray, int]:
    """Safeguarded Newton on all states at once; returns (fiber length, iterations).

    Each state keeps a bracket [lo, hi] with residual < 0 at lo and ≥ 0 at hi; a Newton
    step that leaves the bracket (or is not finite) is replaced by bisection. Only the
    states not yet converged are evaluated in each sweep.
    """
    n = hi.size
    lo = np.full(n, max(c.lmin, 1e-9 * c.lopt))
    # At hi the tendon is slack: the residual is the fiber force along the tendon, ≥ 0.
    r_hi, _ = kern(hi)
    done = r_hi <= FORCE_TOLERANCE
    # First guess: the tendon carries the fiber force at hi (one fixed-point step).
    eps_g = c.tendon_strain_from_force(np.maximum(r_hi, 0.0))
    lat = kern.lmt - c.lts * (1.0 + eps_g)
    guess = np.sqrt(np.maximum(lat, 0.0) ** 2 + c.h * c.h)
    inside = (guess > lo) & (guess < hi)
    x = np.where(done, hi, np.where(inside, guess, 0.5 * (lo + hi)))
    hi = hi.copy()
    active = np.flatnonzero(~done)
    it = 0
    xtol = 1e-15 * c.lopt
    while active.size and it < MAX_ITERATIONS:
        it += 1
        xa = x[active]
        r, dr = kern(xa, active)
        conv = np.abs(r) <= FORCE_TOLERANCE
        neg = r < 0.0
        lo_a = np.where(neg, xa, lo[active])
        hi_a = np.where(neg, hi[active], xa)
        lo[active] = lo_a
        hi[active] = hi_a
        conv |= (hi_a - lo_a) <= xtol
        with np.errstate(divide="ignore", invalid="ignore"):
            step = xa - r / dr
        ok = np.isfinite(step) & (step > lo_a) & (step < hi_a)
        x[active] = np.where(conv, xa, np.where(ok, step, 0.5 * (lo_a + hi_a)))
        active = active[~conv]
    return x, it


def _accept(c: MuscleConstants, kern: _Kernel, x: np.ndarray, r: np.ndarray,
            it: int) -> None:
    """Raise ConvergenceError naming the first state whose residual is not small."""
    fail = ~(np.abs(r) <= ACCEPT_TOLERANCE)
    if not fail.any():
        return
    i = int(np.flatnonzero(fail)[0])
    vi = float(kern.v[i]) if kern.v is not None else 0.0
    state = _state_text(c, float(kern.lmt[i]), float(kern.a[i]), vi)
    lo = max(c.lmin, 1e-9 * c.lopt)
    r_lo, _ = kern(np.array([lo]), np.array([i]))
    if r_lo[0] >= 0.0:
        raise ConvergenceError(
            f"no equilibrium for {state}: the fiber force exceeds the tendon force even at "
            f"the shortest fiber {lo!r} m (musculotendon too short for this activation)")
    raise ConvergenceError(
        f"equilibrium did not converge for {state}: residual {float(r[i]) * c.f0!r} N "
        f"after {it} iterations (fiber length {float(x[i])!r} m)")
