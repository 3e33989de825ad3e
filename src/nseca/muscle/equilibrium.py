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

The shortest fiber l_min is OpenSim 4.6's (``MuscleFixedWidthPennationModel``): h/sin φ_max
with h = l_opt·sin φ0 (so 0 for a straight muscle), 0.01·l_opt if φ_max = 0. Where the
fiber force along the tendon exceeds the tendon force even at l_min (a short, strongly
pennated muscle near tendon slack), or where l_mt − l_ts ≤ l_min·cos φ_max (no fiber
fits), there is no balance: the state is *clamped* at the bound as OpenSim's
``Thelen2003Muscle`` clamps it (``initMuscleState``'s ``Warning_FiberAtLowerBound``, then
``calcFiberVelocityInfo`` and ``calcMuscleDynamicsInfo``): the fiber at l_min, φ = φ_max
(0 when straight), the tendon at l_mt − l_min·cos φ_max carrying F0·f_SE, and, unless the
tendon force asks the fiber to lengthen (only possible with a lengthening speed), no fiber
velocity, f_v = 1 and no active or total fiber force (:class:`EquilibriumResult`
``clamped``/``bound``). With a speed this is decided in each outer iteration, at that
iteration's f_v; a state whose outer iteration alternates between the bound and a balance
above it (the split at l_min asks for a shortening that unloads the fiber) is returned at
the bound.

All states are solved at once: a NumPy sweep over the arrays (each sweep evaluates only
the states not yet converged), or, from :data:`COMPILED_THRESHOLD` states to balance on,
the same iteration compiled per state (:mod:`nseca.muscle._kernels`; the clamped states
are decided in NumPy before and not passed); there is no Python loop over states.
:class:`~nseca.errors.ConvergenceError` (naming the state) is raised only if the iteration
does not converge; NaN is never returned.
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
    iterations: solver iterations used (0 for the rigid tendon),
    clamped: the fiber is held at its shortest length l_min and does not move (OpenSim's
    ``isFiberStateClamped``; bool, or bool array),
    bound: which bound holds it: "" when not clamped, "maximum_pennation_angle" for a
    pennated muscle (at l_min the fixed-width model is at φ_max), "minimum_fiber_length"
    for a straight one (str, or str array).

    At a clamped state (what OpenSim 4.6's Thelen2003Muscle reports there): fiber_length
    = l_min, pennation_angle = φ_max (0 when straight), tendon_length = l_mt − l_min·cos
    φ_max, tendon_force = F0·f_SE of that (0 when slack; the rigid tendon is slack there),
    passive_fiber_force = F0·f_PE(l_min/l_opt), fiber_velocity = 0, f_v = 1, and
    active_fiber_force = fiber_force = 0 (the fiber develops no force: so fiber_force is
    not F_CE + F_PE there). residual = F0·((a·f_l·f_v + f_PE)·cos φ − f_SE) from the
    reported multipliers: the fiber force along the tendon at the bound minus the tendon
    force, i.e. the force the bound carries (≥ 0). A state at l_min whose tendon force
    asks the fiber to lengthen (f_v = (f_SE/cos φ − f_PE)/(a·f_l) > 1, possible only with a
    lengthening speed) is not clamped: that f_v, its fiber velocity, balanced forces.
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
    clamped: Any
    bound: Any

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
        # d cos φ/d l_m at l_min as OpenSim's Thelen2003Muscle::calcDFmATDlce has it there
        # (h²/(l³·cos φ_max)); 0 when φ_max = π/2 (cos φ_max = 0: no fiber force along it)
        self.dcos_min = (c.h * c.h / (c.lmin ** 3 * c.cos_max)
                         if c.h > 0.0 and c.cos_max > 0.0 else 0.0)

    def __call__(self, lce, idx=None, full: bool = False):
        """(residual, d residual/d l_m) normalized to F0, for states ``idx`` (all if None)."""
        c = self.c
        lmt = self.lmt if idx is None else self.lmt[idx]
        a = self.a if idx is None else self.a[idx]
        fv = 1.0 if self.fv is None else (self.fv if idx is None else self.fv[idx])
        h = c.h
        if h > 0.0:
            q = h / lce
            s = np.minimum(q, c.sin_max)
            cos = np.sqrt(1.0 - s * s)
            dcos = np.divide(h * h, lce * lce * lce * cos, out=np.zeros_like(lce),
                             where=q < c.sin_max)
            at = lce <= c.lmin
            if at.any():  # at the bound φ = φ_max exactly (MuscleFixedWidthPennationModel)
                cos = np.where(at, c.cos_max, cos)
                dcos = np.where(at, self.dcos_min, dcos)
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
        if not full:
            with np.errstate(divide="ignore", invalid="ignore"):  # cos φ_max = 0 at l_min
                dr = ((a * fv * dfal + dfpe) * c.inv_lopt * cos + fm * dcos
                      + dfse * c.inv_lts / cos)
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
    returned forces balance, and f_v and the fiber speed agree with Eq. 6, except at a
    clamped state (``clamped``; see :class:`EquilibriumResult`), which is returned as
    OpenSim 4.6 reports it instead of raising. Raises
    :class:`~nseca.errors.ConvergenceError` only if the iteration does not converge.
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
    n = lmt.size
    c = m if isinstance(m, MuscleConstants) else m.constants
    a = np.clip(a_b.ravel(), c.a_min, 1.0)
    v = v_b.ravel().astype(float, copy=True)
    use_v = bool(np.any(v != 0.0))

    # Longest fiber: the tendon at its slack length. Where even the shortest fiber along
    # the tendon, l_min·cos φ_max, does not fit in l_mt − l_ts, the fiber is at its bound.
    lat_max = lmt - c.lts
    lat_min = c.lmin * c.cos_max
    no_fiber = ~(lat_max > lat_min)
    hi = np.sqrt(np.maximum(lat_max, lat_min) ** 2 + c.h * c.h)
    lmin = np.full(n, c.lmin)

    kern = _Kernel(c, lmt, a, v if use_v else None)
    if tendon == "rigid":
        at_bound = no_fiber
        lce = np.where(at_bound, lmin, hi)
        iterations = 0
        out = kern(lce, full=True)
        cos = np.array(np.broadcast_to(out["cos"], (n,)))
        dlce = v * cos
        fv = c.force_velocity(dlce * c.inv_vmax_lopt, a) if use_v else np.ones(n)
        fal, fpe = out["fal"], out["fpe"]
        tl = np.where(at_bound, out["tl"], c.lts)
        eps = np.where(at_bound, out["eps"], 0.0)
        fse = np.where(at_bound, out["fse"], (a * fal * fv + fpe) * cos)
    else:
        # the residual at l_min, (a·f_l·f_v + f_PE)·cos φ_max − f_SE, has all but f_v fixed
        ln_min = np.array([c.lmin * c.inv_lopt])
        fal_min = float(c.active_force_length(ln_min)[0])
        fpe_min = float(c.passive_force_length(ln_min)[0])
        fse_min = c.tendon_force_length((lmt - c.lmin * c.cos_max) * c.inv_lts - 1.0)
        iterations = 0
        outer = OUTER_ITERATIONS if use_v else 1
        visited = np.zeros(n, dtype=bool)  # held at l_min in some outer iteration
        for k in range(outer):
            # the fiber is held at l_min where its force along the tendon exceeds the
            # tendon's there (at this iteration's f_v), or where no fiber fits
            fv_k = 1.0 if kern.fv is None else kern.fv
            r_lo = (a * fal_min * fv_k + fpe_min) * c.cos_max - fse_min
            at_bound = no_fiber | (r_lo > 0.0)
            visited |= at_bound
            free = np.flatnonzero(~at_bound)
            lce = lmin.copy()
            if free.size:
                lce[free], it = _balance(c, kern, hi[free], None if free.size == n else free)
                iterations += it
            out = kern(lce, full=True)
            if not use_v:
                break
            fv_new, _dl = kern.split(out)
            moving = (np.abs(fv_new - kern.fv) > 1e-12 if kern.fv is not None
                      else np.ones(n, dtype=bool))
            if not moving.any() or k == outer - 1:
                break  # f_v stays the one the balance used
            kern.fv = fv_new
        if use_v:
            # A state whose f_v alternates between the bound and a balance above it (the
            # split at l_min asks for a shortening that unloads the fiber, the balance
            # then asks for none): the bound, where OpenSim's state needs no split
            # (isFiberStateClamped or the tendon pulling the fiber longer).
            flip = moving & visited & ~at_bound
            if flip.any():
                at_bound = at_bound | flip
                lce[flip] = c.lmin
                free = np.flatnonzero(~at_bound)
                out = kern(lce, full=True)
        _accept(c, kern, lce, out["r"], iterations, free)
        cos = np.array(np.broadcast_to(out["cos"], (n,)))
        fv = np.array(np.broadcast_to(out["fv"], (n,)), dtype=float)
        dlce = (c.force_velocity_inverse(fv, a) / c.inv_vmax_lopt if use_v
                else np.zeros(n))
        fal, fpe = out["fal"], out["fpe"]
        tl, eps, fse = out["tl"], out["eps"], out["fse"]

    clamped = np.zeros(n, dtype=bool)
    phi = np.arccos(np.clip(cos, -1.0, 1.0))
    if at_bound.any():
        _at_bound(c, at_bound, a, cos, fal, fpe, fse, fv, dlce, clamped)
        phi[at_bound] = c.phi_max if c.h > 0.0 else 0.0
    fm = a * fal * fv + fpe
    residual = (fm * cos - fse) * c.f0
    active = a * fal * fv * c.f0
    fiber_f = fm * c.f0
    active[clamped] = 0.0  # OpenSim: a clamped fiber develops no force
    fiber_f[clamped] = 0.0
    label = "maximum_pennation_angle" if c.h > 0.0 and c.phi_max > 0.0 else "minimum_fiber_length"
    bound = np.zeros(n, dtype=f"<U{len(label)}")  # "" everywhere
    bound[clamped] = label

    def shaped(x, kind=float):
        x = np.broadcast_to(x, (n,)).reshape(shape)
        return kind(x) if scalar else np.array(x)

    return EquilibriumResult(
        mt_length=shaped(lmt), mt_velocity=shaped(v), activation=shaped(a), tendon=tendon,
        fiber_length=shaped(lce), normalized_fiber_length=shaped(lce * c.inv_lopt),
        fiber_velocity=shaped(dlce), normalized_fiber_velocity=shaped(dlce * c.inv_vmax_lopt),
        pennation_angle=shaped(phi), tendon_length=shaped(tl), tendon_strain=shaped(eps),
        tendon_force=shaped(fse * c.f0), active_fiber_force=shaped(active),
        passive_fiber_force=shaped(fpe * c.f0), fiber_force=shaped(fiber_f),
        active_force_length_multiplier=shaped(fal), force_velocity_multiplier=shaped(fv),
        passive_force_multiplier=shaped(fpe), residual=shaped(residual),
        iterations=int(iterations), clamped=bool(clamped[0]) if scalar else clamped.reshape(shape),
        bound=str(bound[0]) if scalar else bound.reshape(shape),
    )


def _at_bound(c: MuscleConstants, at: np.ndarray, a, cos, fal, fpe, fse, fv: np.ndarray,
              dlce: np.ndarray, clamped: np.ndarray) -> None:
    """OpenSim's state at the fiber's lower bound, for the states ``at`` (in place).

    ``Thelen2003Muscle::calcFiberVelocityInfo`` inverts the balance for f_v,
    a·f_l·f_v = f_SE/cos φ − f_PE; the fiber is *clamped* (``isFiberStateClamped``) when
    the fiber velocity of that f_v is ≤ 0, i.e. f_SE ≤ (a·f_l + f_PE)·cos φ: then f_v = 1
    and the fiber does not move. Otherwise (the tendon pulls it longer) that f_v and its
    fiber velocity stand, and the forces balance.
    """
    cb, afl, fpe_b, fse_b = cos[at], (a * fal)[at], fpe[at], fse[at]
    cl = fse_b <= (afl + fpe_b) * cb
    fv_b = np.where(cl, 1.0, (fse_b / np.where(cl, 1.0, cb) - fpe_b)
                    / np.where(afl > 0.0, afl, 1.0))
    fv[at] = fv_b
    dlce[at] = np.where(cl, 0.0, c.force_velocity_inverse(fv_b, a[at]) / c.inv_vmax_lopt)
    clamped[at] = cl


def _balance(c: MuscleConstants, kern: _Kernel, hi: np.ndarray,
             idx: np.ndarray | None) -> tuple[np.ndarray, int]:
    """Fiber lengths balancing the forces of states ``idx`` (all if None) at the kernel's
    fixed f_v (NumPy or compiled); the residual at l_min is < 0 for each of them."""
    if hi.size >= COMPILED_THRESHOLD:
        from nseca.muscle import _kernels

        def pick(x):
            return x if idx is None else x[idx]

        fv = np.ones_like(hi) if kern.fv is None else pick(kern.fv)
        return _kernels.equilibrium_fiber_length(
            c, pick(kern.lmt), pick(kern.a), fv, c.lmin, FORCE_TOLERANCE, 1e-15 * c.lopt,
            MAX_ITERATIONS)
    return _newton(c, kern, hi, idx)


def _newton(c: MuscleConstants, kern: _Kernel, hi: np.ndarray,
            idx: np.ndarray | None) -> tuple[np.ndarray, int]:
    """Safeguarded Newton on the states ``idx`` at once; returns (fiber length, iterations).

    Each state keeps a bracket [lo, hi] with residual < 0 at lo = l_min and ≥ 0 at hi; a
    Newton step that leaves the bracket (or is not finite) is replaced by bisection. Only
    the states not yet converged are evaluated in each sweep.
    """
    n = hi.size
    lo = np.full(n, c.lmin)
    # At hi the tendon is slack: the residual is the fiber force along the tendon, ≥ 0.
    r_hi, _ = kern(hi, idx)
    done = r_hi <= FORCE_TOLERANCE
    # First guess: the tendon carries the fiber force at hi (one fixed-point step).
    eps_g = c.tendon_strain_from_force(np.maximum(r_hi, 0.0))
    lmt = kern.lmt if idx is None else kern.lmt[idx]
    lat = lmt - c.lts * (1.0 + eps_g)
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
        r, dr = kern(xa, active if idx is None else idx[active])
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


def _accept(c: MuscleConstants, kern: _Kernel, x: np.ndarray, r: np.ndarray, it: int,
            free: np.ndarray) -> None:
    """Raise ConvergenceError naming the first balanced state (``free``) whose residual is
    not small (the clamped states are not balanced by design)."""
    fail = free[~(np.abs(r[free]) <= ACCEPT_TOLERANCE)]
    if not fail.size:
        return
    i = int(fail[0])
    vi = float(kern.v[i]) if kern.v is not None else 0.0
    state = _state_text(c, float(kern.lmt[i]), float(kern.a[i]), vi)
    raise ConvergenceError(
        f"equilibrium did not converge for {state}: residual {float(r[i]) * c.f0!r} N "
        f"after {it} iterations (fiber length {float(x[i])!r} m)")
