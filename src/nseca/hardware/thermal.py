"""The motor winding's two-node thermal model (winding, housing) and the currents it allows.

Nodes: the winding (temperature T_w, heat capacity C_w) and the housing (T_h, C_h), the
winding–housing resistance R_th1 and the housing–ambient resistance R_th2 (the
profile's :class:`~nseca.hardware.profile.ThermalParams`). As in motor datasheets the
time constants are τ_w = C_w·R_th1 and τ_h = C_h·R_th2, so C_w = τ_w/R_th1 and
C_h = τ_h/R_th2. The heat is the copper loss of Eq. 22's resistance at the current i,
with copper's temperature coefficient α about the temperature T_ref at which the profile
gives R (``thermal.resistance_temperature``, 25 °C by default)::

    P(T_w) = R·(1 + α·(T_w − T_ref))·i²
    C_w·dT_w/dt = P(T_w) − (T_w − T_h)/R_th1
    C_h·dT_h/dt = (T_w − T_h)/R_th1 − (T_h − T_a)/R_th2

In excess temperatures θ = T − T_a the system is linear, θ' = A·θ + b with

    A = [[(g − 1/R_th1)/C_w, 1/(R_th1·C_w)], [1/(R_th1·C_h), −(1/R_th1 + 1/R_th2)/C_h]],
    b = [p0/C_w, 0],   p0 = R·(1 + α·(T_a − T_ref))·i²,   g = α·R·i².

**Steady state** (θ' = 0): θ_w = p0·(R_th1 + R_th2)/(1 − g·(R_th1 + R_th2)) (thermal
runaway when g·(R_th1 + R_th2) ≥ 1). Setting T_w = T_max gives the **continuous
current** in closed form,

    I_cont = √((T_max − T_a)/(R(T_max)·(R_th1 + R_th2))),   R(T_max) = R·(1 + α·(T_max − T_ref)),

the resistance taken at the hot winding (α = 0: at T_ref).

**Step response from ambient** (θ(0) = 0, the current switched on at t = 0): with the
eigenvalues λ1 ≠ λ2 of A (real and distinct: A's off-diagonal entries are positive) and
φ_k(t) = (e^{λ_k·t} − 1)/λ_k (= t for λ_k = 0), the Laplace transform of the step
response inverts to

    θ_w(t) = b1·((λ1 − a22)·φ1(t) − (λ2 − a22)·φ2(t))/(λ1 − λ2)
    θ_h(t) = b1·a21·(φ1(t) − φ2(t))/(λ1 − λ2)

which holds whether or not a steady state exists. A is a Metzler matrix and b ≥ 0, so the
response rises monotonically: the **hold time** t(i) at which T_w reaches T_max is the one
root of θ_w(t) = T_max − T_a (bracketed, then Brent's method to 1e-13 relative), and
infinite for i ≤ I_cont. :func:`current_for_duration` inverts it: the current that
reaches T_max after exactly a given time, from ambient. ``tests/test_thermal.py`` checks
the closed form against scipy's ``solve_ivp`` (rtol 1e-10).

The model is the motor's alone: the driver's and the gearhead's losses, the magnets'
k_t falling with temperature and forced cooling are not in it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike
from scipy.optimize import brentq

from nseca.errors import ParameterError
from nseca.hardware.profile import HardwareProfile

__all__ = ["ThermalModel"]

_XTOL = 1e-13
#: hold times beyond this [s] (≈ 30 000 years) are reported as unlimited
_LONGEST = 1e12


@dataclass(frozen=True)
class ThermalModel:
    """The two-node winding/housing model of one motor (module docstring): resistances
    [K/W], time constants [s], temperatures [°C], the winding resistance ``resistance``
    [Ω] at ``resistance_temperature`` and copper's coefficient ``alpha`` [1/K]."""

    r_th1: float
    r_th2: float
    tau_w: float
    tau_h: float
    t_max: float
    t_ambient: float
    resistance: float
    resistance_temperature: float = 25.0
    alpha: float = 0.0

    def __post_init__(self) -> None:
        for name in ("r_th1", "r_th2", "tau_w", "tau_h", "resistance"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ParameterError(name, v, "a finite number > 0", owner="ThermalModel")
        if not self.t_max > self.t_ambient:
            raise ParameterError("t_max", self.t_max, f"> the ambient {self.t_ambient:g} °C",
                                 owner="ThermalModel")
        if not (math.isfinite(self.alpha) and self.alpha >= 0):
            raise ParameterError("alpha", self.alpha, "a finite number ≥ 0", owner="ThermalModel")

    @classmethod
    def from_profile(cls, profile: HardwareProfile) -> ThermalModel:
        """The model of ``profile``'s motor: its ``thermal`` group and ``motor.resistance``."""
        th = profile.thermal
        return cls(r_th1=th.winding_housing_resistance, r_th2=th.housing_ambient_resistance,
                   tau_w=th.winding_time_constant, tau_h=th.housing_time_constant,
                   t_max=th.max_winding_temperature, t_ambient=th.ambient_temperature,
                   resistance=profile.motor.resistance,
                   resistance_temperature=th.resistance_temperature,
                   alpha=th.copper_coefficient)

    # -- constants ------------------------------------------------------------------------

    @property
    def c_w(self) -> float:
        """Winding heat capacity C_w = τ_w/R_th1 [J/K]."""
        return self.tau_w / self.r_th1

    @property
    def c_h(self) -> float:
        """Housing heat capacity C_h = τ_h/R_th2 [J/K]."""
        return self.tau_h / self.r_th2

    def resistance_at(self, temperature: float) -> float:
        """Winding resistance R(T) = R·(1 + α·(T − T_ref)) [Ω] at ``temperature`` [°C]."""
        return self.resistance * (1.0 + self.alpha * (temperature - self.resistance_temperature))

    @property
    def hot_resistance(self) -> float:
        """R(T_max) [Ω]: the resistance of the winding at its temperature limit."""
        return self.resistance_at(self.t_max)

    @property
    def continuous_current(self) -> float:
        """I_cont = √((T_max − T_a)/(R(T_max)·(R_th1 + R_th2))) [A] (module docstring)."""
        return math.sqrt((self.t_max - self.t_ambient)
                         / (self.hot_resistance * (self.r_th1 + self.r_th2)))

    def _system(self, current: float) -> tuple[np.ndarray, float]:
        """(A, b1) of θ' = A·θ + b at ``current`` [A] (module docstring)."""
        i2 = float(current) ** 2
        p0 = self.resistance_at(self.t_ambient) * i2
        g = self.alpha * self.resistance * i2
        a = np.array([[(g - 1.0 / self.r_th1) / self.c_w, 1.0 / (self.r_th1 * self.c_w)],
                      [1.0 / (self.r_th1 * self.c_h),
                       -(1.0 / self.r_th1 + 1.0 / self.r_th2) / self.c_h]])
        return a, p0 / self.c_w

    def derivatives(self, t: float, temps: ArrayLike, current: float) -> np.ndarray:
        """d(T_w, T_h)/dt [K/s] of the two-node model (the right-hand side a numerical
        integrator takes; ``t`` unused: the current is constant)."""
        tw, th = np.asarray(temps, dtype=float)
        p = self.resistance_at(tw) * float(current) ** 2
        q = (tw - th) / self.r_th1
        return np.array([(p - q) / self.c_w, (q - (th - self.t_ambient) / self.r_th2) / self.c_h])

    # -- steady state and step response ---------------------------------------------------

    def steady_temperature(self, current: float) -> float:
        """Winding temperature [°C] the ``current`` [A] settles at; inf on thermal runaway."""
        i2 = float(current) ** 2
        rsum = self.r_th1 + self.r_th2
        den = 1.0 - self.alpha * self.resistance * i2 * rsum
        if den <= 0:
            return math.inf
        return self.t_ambient + self.resistance_at(self.t_ambient) * i2 * rsum / den

    def step_response(self, current: float, t: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """(T_w, T_h) [°C] at times ``t`` [s] ≥ 0 after ``current`` [A] is switched on
        with both nodes at ambient (closed form, module docstring)."""
        tt = np.asarray(t, dtype=float)
        a, b1 = self._system(current)
        tr, det = a[0, 0] + a[1, 1], a[0, 0] * a[1, 1] - a[0, 1] * a[1, 0]
        root = math.sqrt((a[0, 0] - a[1, 1]) ** 2 + 4.0 * a[0, 1] * a[1, 0])
        # λ2 < 0 always (tr − root ≤ 2·a22 < 0); λ1 = det/λ2 without the cancellation of
        # (tr + root)/2 when |λ1| ≪ |λ2| (a slow housing); λ1 = 0 exactly at the runaway edge
        lam2 = 0.5 * (tr - root)
        lam1 = det / lam2

        def phi(lam: float) -> np.ndarray:
            return tt.copy() if lam == 0.0 else np.expm1(lam * tt) / lam

        p1, p2 = phi(lam1), phi(lam2)
        tw = b1 * ((lam1 - a[1, 1]) * p1 - (lam2 - a[1, 1]) * p2) / (lam1 - lam2)
        th = b1 * a[1, 0] * (p1 - p2) / (lam1 - lam2)
        return self.t_ambient + tw, self.t_ambient + th

    def winding_temperature(self, current: float, t: ArrayLike) -> np.ndarray:
        """T_w [°C] at times ``t`` [s] from ambient (:meth:`step_response`)."""
        return self.step_response(current, t)[0]

    # -- the limits -----------------------------------------------------------------------

    def hold_time(self, current: float) -> float:
        """How long [s] ``current`` [A] may flow, starting from ambient, before the winding
        reaches T_max; inf at or below the continuous current."""
        i = abs(float(current))
        if not math.isfinite(i):
            raise ParameterError("current", current, "a finite current in A",
                                 owner="ThermalModel.hold_time")
        if i <= self.continuous_current:
            return math.inf

        def excess(t: float) -> float:
            return float(self.winding_temperature(i, t)) - self.t_max

        hi = self.tau_w
        while excess(hi) < 0:
            hi *= 2.0
            if hi > _LONGEST:  # a current within rounding of I_cont
                return math.inf
        return float(brentq(excess, 0.0, hi, xtol=1e-300, rtol=_XTOL, maxiter=500))

    def current_for_duration(self, duration: float) -> float:
        """The current [A] that brings the winding from ambient to T_max in exactly
        ``duration`` [s] (> 0): what the motor may deliver for that long. Above
        I_cont, decreasing towards it as the duration grows."""
        d = float(duration)
        if not (math.isfinite(d) and d > 0):
            raise ParameterError("duration", duration, "a finite time > 0 s",
                                 owner="ThermalModel.current_for_duration")
        lo = self.continuous_current

        def excess(i: float) -> float:
            return float(self.winding_temperature(i, d)) - self.t_max

        hi = 2.0 * lo
        while excess(hi) < 0:
            hi *= 2.0
        return float(brentq(excess, lo, hi, xtol=1e-300, rtol=_XTOL, maxiter=500))
