"""Characteristic curves of the Hill-type muscle (paper §2, Eq. 4–8; Thelen 2003; OpenSim).

Every curve is a plain function of NumPy arrays (scalars give floats back), normalized:
lengths to the optimal fiber length l_opt (or strains), velocities to v_max·l_opt,
forces to the maximum isometric force F0. Each comes with its derivative and, where the
curve is monotone, its inverse. The constants are OpenSim 4.6's (Thelen2003Muscle.cpp):
exact tendon-toe constants, not Thelen's rounded 0.609·ε0.

The public functions validate their inputs (NaN, ±inf and out-of-range values raise
:class:`~nseca.errors.ParameterError` naming the argument); the underscored ``_raw``
versions do not; :class:`nseca.muscle.constants.MuscleConstants` binds them to one
muscle's constants for the solvers' loops (the one caller outside this module).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from nseca.errors import ParameterError
from nseca.muscle import _checks as chk

#: A float for scalar input, an array otherwise.
FloatOrArray = float | np.ndarray

# ----------------------------------------------------------------------------------------
# Eq. 4 — activation from a normalized EMG
# ----------------------------------------------------------------------------------------


def _emg_shape(A: object) -> float:
    A = chk.real(None, "A", A, "≤ 0 (Eq. 4: A < 0, A → 0 is linear)")
    if A > 0:
        raise ParameterError("A", A, "≤ 0 (Eq. 4: A < 0; A = 0 is the linear limit)")
    return A


#: Below this |A| Eq. 4 is evaluated as its linear limit φ = u (the difference is
#: at most |A|/8 < 1e-13, while e^A − 1 would underflow for subnormal A).
_LINEAR_A = 1e-12


def activation_from_emg(u: ArrayLike, A: float = -1.0) -> FloatOrArray:
    """Eq. 4: activation φ = (e^{A·u} − 1)/(e^A − 1) of a normalized EMG ``u`` ∈ [0, 1].

    ``A`` ≤ 0 is the nonlinearity (A < 0 in the paper; A = 0 is the linear limit φ = u).
    Computed with ``expm1`` so that small |A| is accurate. Dimensionless.
    """
    A = _emg_shape(A)
    u, scalar = chk.array("u", u)
    chk.in_interval("u", u, 0.0, 1.0)
    phi = u.copy() if abs(A) < _LINEAR_A else np.expm1(A * u) / math.expm1(A)
    return chk.out(phi, scalar)


def activation_from_emg_derivative(u: ArrayLike, A: float = -1.0) -> FloatOrArray:
    """dφ/du of Eq. 4: A·e^{A·u}/(e^A − 1) (1 for A = 0)."""
    A = _emg_shape(A)
    u, scalar = chk.array("u", u)
    chk.in_interval("u", u, 0.0, 1.0)
    d = np.ones_like(u) if abs(A) < _LINEAR_A else A * np.exp(A * u) / math.expm1(A)
    return chk.out(d, scalar)


def emg_from_activation(phi: ArrayLike, A: float = -1.0) -> FloatOrArray:
    """Inverse of Eq. 4: u = ln(1 + φ·(e^A − 1))/A for φ ∈ [0, 1] (u = φ for A = 0)."""
    A = _emg_shape(A)
    phi, scalar = chk.array("activation", phi)
    chk.in_interval("activation", phi, 0.0, 1.0)
    u = phi.copy() if abs(A) < _LINEAR_A else np.log1p(phi * math.expm1(A)) / A
    return chk.out(u, scalar)


# ----------------------------------------------------------------------------------------
# Eq. 5 — active force–length (Gaussian)
# ----------------------------------------------------------------------------------------


def _fal_raw(l_norm, gamma):
    x = l_norm - 1.0
    return np.exp(-(x * x) / gamma)


def _dfal_raw(l_norm, gamma):
    x = l_norm - 1.0
    return -2.0 * x / gamma * np.exp(-(x * x) / gamma)


def _shape(name: str, value: object) -> float:
    v = chk.real(None, name, value, "> 0")
    if v <= 0:
        raise ParameterError(name, v, "> 0")
    return v


def active_force_length(l_norm: ArrayLike, gamma: float = 0.5) -> FloatOrArray:
    """Eq. 5: f_l = exp(−(l_m/l_opt − 1)²/γ); ``l_norm`` = l_m/l_opt, γ = KshapeActive.

    γ = 0.5 (old adults, arm26) or 0.45 (young). Normalized to F0.
    """
    gamma = _shape("gamma", gamma)
    x, scalar = chk.array("l_norm", l_norm)
    return chk.out(_fal_raw(x, gamma), scalar)


def active_force_length_derivative(l_norm: ArrayLike, gamma: float = 0.5) -> FloatOrArray:
    """d f_l/d(l_m/l_opt) of Eq. 5: −2(l_norm − 1)/γ · f_l."""
    gamma = _shape("gamma", gamma)
    x, scalar = chk.array("l_norm", l_norm)
    return chk.out(_dfal_raw(x, gamma), scalar)


# ----------------------------------------------------------------------------------------
# Eq. 8 (corrected) — passive force–length, Thelen 2003 / OpenSim
# ----------------------------------------------------------------------------------------


def _fpe_raw(l_norm, k_pe, strain):
    z = np.maximum(l_norm - 1.0, 0.0)
    return np.expm1(k_pe * z / strain) / math.expm1(k_pe)


def _dfpe_raw(l_norm, k_pe, strain):
    z = l_norm - 1.0
    d = (k_pe / strain) * np.exp(k_pe * np.maximum(z, 0.0) / strain) / math.expm1(k_pe)
    return np.where(z > 0.0, d, 0.0)


def passive_force_length(l_norm: ArrayLike, k_pe: float = 4.0, strain: float = 0.6) -> FloatOrArray:
    """Thelen's passive curve (the corrected Eq. 8), normalized to F0.

    f_PE = (exp(k_PE·(l_norm − 1)/ε0) − 1)/(exp(k_PE) − 1) for l_norm > 1, else 0, where
    ``l_norm`` = l_m/l_opt, ``k_pe`` = KshapePassive and ``strain`` = ε0 = FmaxMuscleStrain
    (f_PE = 1 at l_norm = 1 + ε0). The paper's Eq. 8 drops the "− 1" of the numerator,
    which would give a force at rest; this is OpenSim's form.
    """
    k_pe = _shape("k_pe", k_pe)
    strain = _shape("strain", strain)
    x, scalar = chk.array("l_norm", l_norm)
    return chk.out(_fpe_raw(x, k_pe, strain), scalar)


def passive_force_length_derivative(l_norm: ArrayLike, k_pe: float = 4.0,
                                    strain: float = 0.6) -> FloatOrArray:
    """d f_PE/d(l_m/l_opt): (k_PE/ε0)·exp(k_PE(l_norm − 1)/ε0)/(exp(k_PE) − 1), 0 for l_norm ≤ 1.

    (One-sided at l_norm = 1, as OpenSim: 0 there.)
    """
    k_pe = _shape("k_pe", k_pe)
    strain = _shape("strain", strain)
    x, scalar = chk.array("l_norm", l_norm)
    return chk.out(_dfpe_raw(x, k_pe, strain), scalar)


def passive_force_length_inverse(force: ArrayLike, k_pe: float = 4.0,
                                 strain: float = 0.6) -> FloatOrArray:
    """Normalized fiber length at which the passive force is ``force`` (≥ 0, units of F0).

    l_norm = 1 + (ε0/k_PE)·ln(1 + f·(exp(k_PE) − 1)); 1 for f = 0 (the curve is 0 for
    every l_norm ≤ 1, this returns the rest length l_opt).
    """
    k_pe = _shape("k_pe", k_pe)
    strain = _shape("strain", strain)
    f, scalar = chk.array("force", force)
    bad = ~(f >= 0)
    if bad.any():
        raise ParameterError("force", float(f[bad].flat[0]) if f.ndim else float(f),
                             "≥ 0 (normalized passive force)")
    return chk.out(1.0 + (strain / k_pe) * np.log1p(f * math.expm1(k_pe)), scalar)


# ----------------------------------------------------------------------------------------
# Tendon force–strain, Thelen 2003 with OpenSim's exact toe constants
# ----------------------------------------------------------------------------------------

#: Toe-region shape factor k_toe and the normalized force F_toe where the toe ends.
TENDON_K_TOE = 3.0
TENDON_F_TOE = 0.33


def tendon_toe_constants(strain_at_f0: float = 0.033) -> tuple[float, float]:
    """(ε_toe, k_lin) of the tendon curve for ε0 = ``strain_at_f0`` (FmaxTendonStrain).

    ε_toe = 99·ε0·e³/(166·e³ − 67) (exactly; Thelen rounds it to 0.609·ε0) and
    k_lin = 0.67/(ε0 − ε_toe), which make the curve C¹ at ε_toe and reach 1 at ε0.
    """
    e0 = _shape("strain_at_f0", strain_at_f0)
    e3 = math.exp(3.0)
    e_toe = 99.0 * e0 * e3 / (166.0 * e3 - 67.0)
    k_lin = 0.67 / (e0 - e_toe)
    return e_toe, k_lin


def _fse_raw(strain, e_toe, k_lin):
    x = np.asarray(strain, dtype=float)
    toe = (TENDON_F_TOE / math.expm1(TENDON_K_TOE)) * np.expm1(
        TENDON_K_TOE * np.clip(x, 0.0, e_toe) / e_toe)
    lin = k_lin * (x - e_toe) + TENDON_F_TOE
    return np.where(x > e_toe, lin, np.where(x > 0.0, toe, 0.0))


def _dfse_raw(strain, e_toe, k_lin):
    x = np.asarray(strain, dtype=float)
    toe = (TENDON_F_TOE / math.expm1(TENDON_K_TOE)) * (TENDON_K_TOE / e_toe) * np.exp(
        TENDON_K_TOE * np.clip(x, 0.0, e_toe) / e_toe)
    return np.where(x > e_toe, k_lin, np.where(x > 0.0, toe, 0.0))


def _fse_inv_raw(force, e_toe, k_lin):
    f = np.asarray(force, dtype=float)
    toe = (e_toe / TENDON_K_TOE) * np.log1p(
        np.clip(f, 0.0, TENDON_F_TOE) * math.expm1(TENDON_K_TOE) / TENDON_F_TOE)
    lin = e_toe + (f - TENDON_F_TOE) / k_lin
    return np.where(f > TENDON_F_TOE, lin, toe)


def tendon_force_length(strain: ArrayLike, strain_at_f0: float = 0.033) -> FloatOrArray:
    """Tendon force f_SE (units of F0) at tendon ``strain`` ε = l_t/l_ts − 1 (Thelen 2003).

    0 for ε ≤ 0; F_toe/(e^{k_toe} − 1)·(exp(k_toe·ε/ε_toe) − 1) in the toe 0 < ε ≤ ε_toe;
    k_lin·(ε − ε_toe) + F_toe beyond, with k_toe = 3, F_toe = 0.33 and the exact ε_toe,
    k_lin of :func:`tendon_toe_constants`. f_SE(ε0) = 1.
    """
    e_toe, k_lin = tendon_toe_constants(strain_at_f0)
    x, scalar = chk.array("strain", strain)
    return chk.out(_fse_raw(x, e_toe, k_lin), scalar)


def tendon_force_length_derivative(strain: ArrayLike, strain_at_f0: float = 0.033) -> FloatOrArray:
    """d f_SE/dε of :func:`tendon_force_length` (0 for ε ≤ 0, k_lin beyond ε_toe)."""
    e_toe, k_lin = tendon_toe_constants(strain_at_f0)
    x, scalar = chk.array("strain", strain)
    return chk.out(_dfse_raw(x, e_toe, k_lin), scalar)


def tendon_strain_from_force(force: ArrayLike, strain_at_f0: float = 0.033) -> FloatOrArray:
    """Inverse of :func:`tendon_force_length`: the strain ε ≥ 0 carrying ``force`` ≥ 0 (F0).

    ε = (ε_toe/k_toe)·ln(1 + f(e^{k_toe} − 1)/F_toe) for f ≤ F_toe, ε_toe + (f − F_toe)/k_lin
    beyond; 0 for f = 0 (the slack tendon's strain is any ε ≤ 0).
    """
    e_toe, k_lin = tendon_toe_constants(strain_at_f0)
    f, scalar = chk.array("force", force)
    bad = ~(f >= 0)
    if bad.any():
        raise ParameterError("force", float(f[bad].flat[0]) if f.ndim else float(f),
                             "≥ 0 (normalized tendon force)")
    return chk.out(_fse_inv_raw(f, e_toe, k_lin), scalar)


# ----------------------------------------------------------------------------------------
# Eq. 6 — force–velocity
# ----------------------------------------------------------------------------------------


def _hill_raw(v, a_s, f_m):
    d = a_s * (f_m - 1.0) / (2.0 + 2.0 * a_s)
    vc = np.minimum(v, 0.0)
    ve = np.maximum(v, 0.0)
    con = np.maximum((1.0 + vc) / (1.0 - vc / a_s), 0.0)
    ecc = (f_m * ve + d) / (ve + d)
    return np.where(v > 0.0, ecc, con)


def _dhill_raw(v, a_s, f_m):
    d = a_s * (f_m - 1.0) / (2.0 + 2.0 * a_s)
    vc = np.minimum(v, 0.0)
    ve = np.maximum(v, 0.0)
    q = 1.0 - vc / a_s
    con = np.where(vc > -1.0, (1.0 + 1.0 / a_s) / (q * q), 0.0)
    ecc = d * (f_m - 1.0) / ((ve + d) ** 2)
    return np.where(v > 0.0, ecc, con)


def _fv_checks(a_s: object, f_m: object, a_s_name: str, f_m_name: str) -> tuple[float, float]:
    a_s = _shape(a_s_name, a_s)
    f_m = chk.real(None, f_m_name, f_m, "> 1")
    if f_m <= 1.0:
        raise ParameterError(f_m_name, f_m, "> 1 (maximum normalized lengthening force)")
    return a_s, f_m


def force_velocity_hill(v_norm: ArrayLike, a_s: float = 0.25, f_m: float = 1.8) -> FloatOrArray:
    """Eq. 6 as printed: the force–velocity factor f_v at normalized velocity ``v_norm``.

    Concentric (v_n ≤ 0, shortening negative): (1 + v_n)/(1 − v_n/A_s), 0 below v_n = −1;
    eccentric (v_n > 0): (f_M·v_n + d)/(v_n + d), d = A_s(f_M − 1)/(2 + 2A_s). ``v_norm`` is
    the fiber velocity over v_max·l_opt; A_s = 0.25; f_M = 1.4 young, 1.8 old. No
    activation scaling and no extrapolation (see :func:`force_velocity` for OpenSim's form).
    """
    a_s, f_m = _fv_checks(a_s, f_m, "a_s", "f_m")
    v, scalar = chk.array("v_norm", v_norm)
    return chk.out(_hill_raw(v, a_s, f_m), scalar)


def force_velocity_hill_derivative(v_norm: ArrayLike, a_s: float = 0.25,
                                   f_m: float = 1.8) -> FloatOrArray:
    """d f_v/dv_n of :func:`force_velocity_hill` (0 below v_n = −1)."""
    a_s, f_m = _fv_checks(a_s, f_m, "a_s", "f_m")
    v, scalar = chk.array("v_norm", v_norm)
    return chk.out(_dhill_raw(v, a_s, f_m), scalar)


class _FvConstants:
    """Constants of OpenSim's force–velocity curve for one (A_f, f_len, threshold)."""

    __slots__ = ("af", "c", "d", "flen", "fv0", "slope", "w0")

    def __init__(self, af: float, flen: float, threshold: float):
        self.af = af
        self.flen = flen
        self.c = 2.0 + 2.0 / af
        self.d = (flen - 1.0) / self.c
        self.fv0 = threshold * flen
        self.w0 = (self.fv0 - 1.0) * self.d / (flen - self.fv0)
        bp = (flen - self.fv0) / self.d
        #: dw/df_v of the eccentric branch at the threshold (Thelen's Eq. 6 extrapolated).
        self.slope = 1.0 / bp + (self.fv0 - 1.0) / (self.d * bp * bp)


def _vscale(activation):
    """Activation-scaled maximum velocity factor (0.25 + 0.75·a) (Thelen 2003, OpenSim)."""
    return 0.25 + 0.75 * activation


def _fv_raw(v_norm, activation, k: _FvConstants):
    w = v_norm / _vscale(activation)
    wc = np.clip(w, -1.0, 0.0)
    con = (1.0 + wc) / (1.0 - wc / k.af)
    we = np.clip(w, 0.0, k.w0)
    ecc = (k.flen * we + k.d) / (we + k.d)
    ext = k.fv0 + (w - k.w0) / k.slope
    return np.where(w <= 0.0, con, np.where(w < k.w0, ecc, ext))


def _dfv_raw(v_norm, activation, k: _FvConstants):
    s = _vscale(activation)
    w = v_norm / s
    wc = np.clip(w, -1.0, 0.0)
    q = 1.0 - wc / k.af
    con = np.where(w > -1.0, (1.0 + 1.0 / k.af) / (q * q), 0.0)
    we = np.clip(w, 0.0, k.w0)
    ecc = k.d * (k.flen - 1.0) / ((we + k.d) ** 2)
    dw = np.where(w <= 0.0, con, np.where(w < k.w0, ecc, 1.0 / k.slope))
    return dw / s


def _fv_inv_raw(fv, activation, k: _FvConstants):
    fc = np.minimum(fv, 1.0)
    con = (fc - 1.0) / (1.0 + fc / k.af)
    fe = np.clip(fv, 1.0, k.fv0)
    ecc = (fe - 1.0) * k.d / (k.flen - fe)
    ext = k.w0 + k.slope * (fv - k.fv0)
    w = np.where(fv <= 1.0, con, np.where(fv < k.fv0, ecc, ext))
    return w * _vscale(activation)


def _fv_params(af, flen, threshold) -> _FvConstants:
    af, flen = _fv_checks(af, flen, "af", "flen")
    threshold = chk.real(None, "threshold", threshold, f"in ({1 / flen:g}, 1)")
    if not 1.0 / flen < threshold < 1.0:
        raise ParameterError("threshold", threshold, f"in (1/flen, 1) = ({1 / flen:g}, 1)")
    return _FvConstants(af, flen, threshold)


def force_velocity(v_norm: ArrayLike, activation: ArrayLike = 1.0, af: float = 0.25,
                   flen: float = 1.4,
                   threshold: float = 0.95) -> FloatOrArray:
    """OpenSim's Thelen2003Muscle force–velocity multiplier f_v(v_n, a) (Eq. 6 extended).

    ``v_norm`` is the fiber velocity over v_max·l_opt (lengthening positive) and the
    maximum velocity is scaled with activation: w = v_n/(0.25 + 0.75·a). Then
    f_v = (1 + w)/(1 − w/A_f) for −1 < w ≤ 0 (0 below −1), (f_len·w + d)/(w + d) with
    d = (f_len − 1)/(2 + 2/A_f) for 0 < w while f_v < ``threshold``·f_len, and the tangent
    line of that branch beyond (OpenSim's linear extrapolation past 0.95·f_M). With a = 1
    and no extrapolation this is :func:`force_velocity_hill` with A_s = A_f, f_M = f_len.
    OpenSim defines the curve through its inverse (``calcdlceN``); this is its exact forward.
    """
    k = _fv_params(af, flen, threshold)
    v, s1 = chk.array("v_norm", v_norm)
    a, s2 = chk.activation(activation)
    return chk.out(_fv_raw(v, a, k), s1 and s2)


def force_velocity_derivative(v_norm: ArrayLike, activation: ArrayLike = 1.0, af: float = 0.25,
                              flen: float = 1.4,
                              threshold: float = 0.95) -> FloatOrArray:
    """∂f_v/∂v_n of :func:`force_velocity` (0 for w < −1; the extrapolation slope beyond)."""
    k = _fv_params(af, flen, threshold)
    v, s1 = chk.array("v_norm", v_norm)
    a, s2 = chk.activation(activation)
    return chk.out(_dfv_raw(v, a, k), s1 and s2)


def force_velocity_inverse(fv: ArrayLike, activation: ArrayLike = 1.0, af: float = 0.25,
                           flen: float = 1.4,
                           threshold: float = 0.95) -> FloatOrArray:
    """Normalized fiber velocity v_n at which :func:`force_velocity` equals ``fv`` ≥ 0.

    This is OpenSim's ``calcdlceN`` divided by a·f_l (the curve does not depend on f_l).
    f_v = 0 gives the maximum shortening velocity −(0.25 + 0.75·a).
    """
    k = _fv_params(af, flen, threshold)
    f, s1 = chk.array("fv", fv)
    a, s2 = chk.activation(activation)
    bad = ~(f >= 0)
    if bad.any():
        raise ParameterError("fv", float(f[bad].flat[0]) if f.ndim else float(f),
                             "≥ 0 (force–velocity multiplier)")
    return chk.out(_fv_inv_raw(f, a, k), s1 and s2)


# ----------------------------------------------------------------------------------------
# Eq. 1–2 — pennation with constant fiber thickness (parallelogram of fixed height)
# ----------------------------------------------------------------------------------------


def parallelogram_height(optimal_fiber_length: float, pennation_angle_at_optimal: float) -> float:
    """h = l_opt·sin φ0 [m], the constant thickness of the fixed-width pennation model."""
    return optimal_fiber_length * math.sin(pennation_angle_at_optimal)


def minimum_fiber_length(optimal_fiber_length: float, pennation_angle_at_optimal: float,
                         maximum_pennation_angle: float) -> float:
    """Shortest fiber [m] of the fixed-width model: h/sin φ_max (0 for a straight muscle).

    OpenSim 4.6 clamps the fiber length to this value (MuscleFixedWidthPennationModel).
    """
    h = parallelogram_height(optimal_fiber_length, pennation_angle_at_optimal)
    if maximum_pennation_angle <= 0.0:
        return 0.01 * optimal_fiber_length
    return h / math.sin(maximum_pennation_angle)


def _cos_pennation_raw(fiber_length, h, phi_max):
    """cos φ of Eq. 1 with sin φ = h/l_m, φ limited to φ_max (OpenSim's fixed-width model)."""
    if h == 0.0:
        return np.ones_like(np.asarray(fiber_length, dtype=float))
    s = h / np.maximum(fiber_length, 1e-300)
    s = np.minimum(s, math.sin(phi_max))
    return np.sqrt(1.0 - s * s)


def pennation_angle(fiber_length: ArrayLike, optimal_fiber_length: float,
                    pennation_angle_at_optimal: float,
                    maximum_pennation_angle: float = math.acos(0.1)) -> FloatOrArray:
    """Pennation angle φ [rad] at ``fiber_length`` [m] with constant thickness (Eq. 1–2).

    sin φ = l_opt·sin φ0 / l_m, limited to φ_max (OpenSim's default acos 0.1 = 84.26°).
    """
    h = parallelogram_height(optimal_fiber_length, pennation_angle_at_optimal)
    lm, scalar = chk.array("fiber_length", fiber_length)
    chk.positive("fiber_length", lm, "m")
    c = _cos_pennation_raw(lm, h, maximum_pennation_angle)
    return chk.out(np.arccos(np.clip(c, -1.0, 1.0)), scalar)
