"""First-order activation dynamics (Thelen 2003; OpenSim's MuscleFirstOrderActivationDynamicModel).

da/dt = (u − a)/τ(a, u), with τ = τ_act·(0.5 + 1.5·a) while the excitation u exceeds the
activation (activating) and τ = τ_deact/(0.5 + 1.5·a) otherwise; a is first clamped to
[a_min, 1]. Time constants in seconds, activation and excitation dimensionless.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from nseca.errors import ParameterError
from nseca.muscle import _checks as chk

#: A float for scalar input, an array otherwise.
FloatOrArray = float | np.ndarray


def _check_taus(tau_act: object, tau_deact: object, a_min: object) -> tuple[float, float, float]:
    ta = chk.real(None, "tau_act", tau_act, "> 0 s")
    td = chk.real(None, "tau_deact", tau_deact, "> 0 s")
    am = chk.real(None, "minimum_activation", a_min, "in [0, 1)")
    if ta <= 0:
        raise ParameterError("tau_act", ta, "> 0 s")
    if td <= 0:
        raise ParameterError("tau_deact", td, "> 0 s")
    if not 0.0 <= am < 1.0:
        raise ParameterError("minimum_activation", am, "in [0, 1)")
    return ta, td, am


def _rate_raw(a, u, ta, td, am):
    a = np.clip(a, am, 1.0)
    g = 0.5 + 1.5 * a
    tau = np.where(u > a, ta * g, td / g)
    return (u - a) / tau


def activation_derivative(activation: ArrayLike, excitation: ArrayLike, tau_act: float = 0.01,
                          tau_deact: float = 0.04,
                          minimum_activation: float = 0.01) -> FloatOrArray:
    """da/dt [1/s] of the first-order activation dynamics (vectorized).

    ``activation`` and ``excitation`` must lie in [0, 1]; the activation is clamped to
    [``minimum_activation``, 1] as OpenSim does.
    """
    ta, td, am = _check_taus(tau_act, tau_deact, minimum_activation)
    a, s1 = chk.activation(activation)
    u, s2 = chk.activation(excitation, "excitation")
    return chk.out(_rate_raw(a, u, ta, td, am), s1 and s2)


def activation_step(activation: ArrayLike, excitation: ArrayLike, dt: float, tau_act: float = 0.01,
                    tau_deact: float = 0.04, minimum_activation: float = 0.01) -> FloatOrArray:
    """Activation after a step of ``dt`` [s] with the excitation held constant.

    An exponential step toward the excitation with τ taken at the step's midpoint
    (predictor–corrector, second order in ``dt``): stable for any ``dt``, it never
    overshoots the excitation. Vectorized over arrays of muscles; the result is clamped to
    [``minimum_activation``, 1].
    """
    ta, td, am = _check_taus(tau_act, tau_deact, minimum_activation)
    dt = chk.real(None, "dt", dt, "> 0 s")
    if dt <= 0:
        raise ParameterError("dt", dt, "> 0 s")
    a, s1 = chk.activation(activation)
    u, s2 = chk.activation(excitation, "excitation")
    a = np.clip(a, am, 1.0)
    up = u > a

    def tau(x):
        g = 0.5 + 1.5 * np.clip(x, am, 1.0)
        return np.where(up, ta * g, td / g)

    # exponential step toward u with τ frozen at the start, then again with τ at the
    # midpoint of that predictor (second order in dt); clamped to [a_min, 1] as OpenSim.
    pred = u + (a - u) * np.exp(-dt / tau(a))
    out = np.clip(u + (a - u) * np.exp(-dt / tau(0.5 * (a + pred))), am, 1.0)
    return chk.out(out, s1 and s2)


def simulate_activation(time: ArrayLike, excitation: ArrayLike,
                        initial_activation: float | None = None,
                        tau_act: float = 0.01, tau_deact: float = 0.04,
                        minimum_activation: float = 0.01) -> np.ndarray:
    """Activation over ``time`` [s] for a sampled ``excitation`` (held between samples).

    Steps :func:`activation_step` from sample to sample (the ODE is sequential in time;
    the loop is over samples, each step vectorized over any trailing muscle axis of
    ``excitation``, shape (n_samples, ...)). ``initial_activation`` defaults to the
    floor ``minimum_activation``. Returns an array shaped like ``excitation``.
    """
    ta, td, am = _check_taus(tau_act, tau_deact, minimum_activation)
    t, _ = chk.array("time", time)
    if t.ndim != 1 or t.size < 1:
        raise ParameterError("time", t.shape, "a 1-D array of at least one sample")
    if t.size > 1 and not np.all(np.diff(t) > 0):
        raise ParameterError("time", "non-increasing", "strictly increasing")
    u, _ = chk.activation(excitation, "excitation")
    if u.shape[:1] != t.shape:
        raise ParameterError("excitation", u.shape, f"an array with {t.size} rows (one per time)")
    a0 = am if initial_activation is None else initial_activation
    a_prev, _ = chk.activation(a0, "initial_activation")
    out = np.empty_like(u)
    out[0] = np.clip(np.broadcast_to(a_prev, u.shape[1:]), am, 1.0)
    for i in range(1, t.size):
        out[i] = activation_step(out[i - 1], u[i - 1], float(t[i] - t[i - 1]), ta, td, am)
    return out
