"""The virtual-muscle controller as it was before it was compiled: a Python
:class:`~nseca.interface.Controller` stepped per tick around the numba kernels (the
estimator, the end observer, the Hill force, the wrapped
:class:`~nseca.control.force.ForceController`'s Python ``step``). Kept only as the
reference of tests/test_emulation_compiled.py: the compiled
:class:`~nseca.emulation.VirtualMuscleController` must reproduce its logs. Frozen copy
of src/nseca/emulation/controller.py at commit 07af8d9 (its per-tick kernel ``vm_update``
included); do not use elsewhere."""

from __future__ import annotations

import math
from typing import Any

import numba as nb
import numpy as np

from nseca.control.force import FORCE_STATE, FORCE_TABLE, ForceController, ForceGains
from nseca.control.model import ControllerModel
from nseca.control.reference import FEEDFORWARD_SIGN, FRICTION_SPEED
from nseca.control.safety import SafetyLimits
from nseca.emulation.controller import (
    EO,
    FEEDFORWARD,
    FF,
    FF_POINTS,
    HF,
    VD,
    VM_DIAGNOSTICS,
    VM_OUTPUT,
    VM_STATE,
    VS,
    T,
)
from nseca.emulation.end_observer import (
    OBSERVER_OUTPUT,
    OBSERVER_STATE,
    EndObserverSettings,
    end_observer_update,
)
from nseca.emulation.estimator import (
    ESTIMATOR_OUTPUT,
    ESTIMATOR_STATE,
    EstimatorSettings,
    estimator_update,
)
from nseca.emulation.hill import HILL_FORCES, VirtualMuscle, hill_total
from nseca.errors import ParameterError
from nseca.interface import COMMAND, MotorCommand, SensorSample
from nseca.motor_kernels import motor_friction

_JIT = {"cache": True, "nogil": True, "error_model": "numpy"}
FS = FORCE_STATE.index
OO = OBSERVER_OUTPUT.index
_NEO = ESTIMATOR_OUTPUT.size
_NHF = HILL_FORCES.size
_ROW = 0


@nb.njit(**_JIT)
def _ref_interp_grid(grid, xmax, x):
    n = grid.shape[0]
    if x <= 0.0:
        return grid[0]
    u = x / xmax * (n - 1)
    if u >= n - 1:
        return grid[n - 1]
    j = int(u)
    f = u - j
    return grid[j] + f * (grid[j + 1] - grid[j])


@nb.njit(**_JIT)
def ref_vm_update(es, ep, hc, fh, lo, hi, dl, vm, meas_defl, meas_theta, f_est, x_known, a,
              init, row, diag, v_known=math.nan):
    """One tick of steps 1–3 (module docstring): writes the force controller's table
    ``row`` (:data:`~nseca.control.force.FORCE_TABLE`) and ``diag``
    (:data:`VM_DIAGNOSTICS`). ``vm``: :data:`VM_STATE`, ``fh``: :data:`FEEDFORWARD`."""
    eo = np.zeros(_NEO)
    estimator_update(es, ep, meas_defl, meas_theta, f_est, x_known, init, eo)
    x, v, acc, w = eo[EO.length], eo[EO.velocity], eo[EO.acceleration], eo[EO.motor_speed]
    if v_known == v_known:
        v = v_known
    h = np.zeros(_NHF)
    hill_total(hc, x, v, a, h)
    f = h[HF.total]
    if f < 0.0:
        f = 0.0
    known = x_known == x_known
    row[T.force_ref] = f
    # Eq. 18's total displacement: with a known end its position; from the sensors the
    # length without the cable stretch (the stretch then stays out of Δl_ff too), so the
    # observer's stuck-pulley prediction sees no motion it cannot measure
    row[T.dl_mt_ref] = eo[EO.length_filtered]
    row[T.dl_ff] = 0.0
    row[T.i_ff] = 0.0
    if fh[FF.on] > 0.5:
        flo = _ref_interp_grid(lo, fh[FF.f_max], f)
        fhi = _ref_interp_grid(hi, fh[FF.f_max], f)
        fc = vm[VS.fc_play] if init == 0 else f
        if fc < flo:
            fc = flo
        if fc > fhi:
            fc = fhi
        vm[VS.fc_play] = fc
        row[T.dl_ff] = _ref_interp_grid(dl, fh[FF.fc_max], fc)
        if known:
            row[T.dl_ff] += f / fh[FF.cable_stiffness]
        tau_load = f * fh[FF.rn]
        tau_fric, tau_gear, _s = motor_friction(w, w / fh[FF.friction_speed], tau_load,
                                                fh[FF.viscous], fh[FF.coulomb],
                                                fh[FF.gear_loss], fh[FF.friction_sign])
        alpha = acc / fh[FF.rn]
        row[T.i_ff] = (tau_load - tau_fric - tau_gear - fh[FF.inertia] * alpha) \
            / fh[FF.torque_constant]
    vm[VS.force_prev] = f
    diag[VD.length_est] = x
    diag[VD.velocity_est] = v
    diag[VD.activation] = a
    diag[VD.hill_active] = h[HF.active]
    diag[VD.hill_passive] = h[HF.passive]



class PythonVirtualMuscle:
    """Today's (before compilation) per-tick Python composition, frozen."""

    def __init__(self, muscle: VirtualMuscle, activation: Any = None, *,
                 model: ControllerModel, gains: ForceGains, dt: float,
                 observer: bool = False, feedforward: bool = False,
                 safety: SafetyLimits | None = None,
                 estimator: EstimatorSettings | None = None, emg: Any = None,
                 end_position: Any = None, end_observer: EndObserverSettings | None = None,
                 name: str = "virtual_muscle") -> None:
        own = "VirtualMuscleController"
        if not isinstance(muscle, VirtualMuscle):
            raise ParameterError("muscle", muscle, "a VirtualMuscle", owner=own)
        if (activation is None) == (emg is None):
            raise ParameterError("activation/emg", None, "exactly one of activation= or emg=",
                                 owner=own)
        if emg is not None:
            u = np.ascontiguousarray(emg, dtype=float)
            bad = ~np.isfinite(u) | (u < 0.0) | (u > 1.0)
            if u.ndim != 1 or bad.any():
                i = int(np.argmax(bad)) if u.ndim == 1 else 0
                raise ParameterError(f"emg[{i}]", float(u.ravel()[i]), "in [0, 1]", owner=own)
            activation = np.asarray(muscle.activation_from_emg(u), dtype=float)
        self.activation = np.ascontiguousarray(activation, dtype=float)
        self.muscle = muscle
        self.end_position = None
        if end_position is not None:
            xe = np.ascontiguousarray(end_position, dtype=float)
            if xe.ndim != 1 or xe.size < 1 or not np.all(np.isfinite(xe)):
                raise ParameterError("end_position", xe.shape, "a 1-D per-tick array of "
                                     "finite positions [m]", owner=own)
            self.end_position = xe
        self.estimator = EstimatorSettings() if estimator is None else estimator
        self.feedforward = bool(feedforward)
        self.name = name
        self.dt = float(dt)
        if end_observer is not None and end_position is None and gains.fusion_time == 0.0:
            gains = gains.replace(fusion_time=end_observer.fusion_time)
        self.force = ForceController(model, np.zeros((1, FORCE_TABLE.size)), gains, dt=dt,
                                     observer=observer, safety=safety, name=name)
        self.model = model
        self._ep = self.estimator.params(model, self.dt)
        self._hc = np.ascontiguousarray(muscle.kernel_constants(), dtype=float)
        self._setup_feedforward(model)
        self._es = ESTIMATOR_STATE.zeros()
        self._vm = VM_STATE.zeros()
        self._diag = VM_DIAGNOSTICS.zeros()
        self.diagnostic_names = VM_OUTPUT.fields[COMMAND.size:]
        self._n = self.activation.size
        self.end_observer = end_observer if end_position is None else None
        if self.end_observer is not None:
            self._op = self.end_observer.params(model, self.dt)
            self._os = OBSERVER_STATE.zeros()
            self._oo = OBSERVER_OUTPUT.zeros()

    def _setup_feedforward(self, model: ControllerModel) -> None:
        fcmax = model.max_spring_tension
        fmax = 1.5 * fcmax
        fh = FEEDFORWARD.pack({
            "on": self.feedforward, "cable_stiffness": model.cable_stiffness,
            "rn": model.wheel_radius / model.gear_ratio,
            "torque_constant": model.torque_constant, "viscous": model.motor_viscous,
            "coulomb": model.motor_coulomb, "gear_loss": 1.0 / model.gear_efficiency - 1.0,
            "inertia": model.inertia, "f_max": fmax, "fc_max": fcmax,
            "friction_speed": FRICTION_SPEED, "friction_sign": FEEDFORWARD_SIGN},
            owner="VirtualMuscleController")
        fg = np.linspace(0.0, fmax, FF_POINTS)
        self._lo = np.ascontiguousarray(
            np.clip(model.load_spring_side(fg), 0.0, fcmax), dtype=float)
        self._hi = np.ascontiguousarray(
            np.clip(model.unload_spring_side(fg), 0.0, fcmax), dtype=float)
        self._dl = np.ascontiguousarray(
            model.extension_for_spring_tension(np.linspace(0.0, fcmax, FF_POINTS)),
            dtype=float)
        self._fh = fh

    # -- Controller protocol --------------------------------------------------------
    def _activation_at(self, t: float) -> float:
        k = math.floor(t / self.dt + 0.5)
        return float(self.activation[min(max(k, 0), self._n - 1)])

    def _update(self, sample: SensorSample, init: int) -> None:
        d, th = sample.spring_deflection, sample.motor_angle
        if not (d == d and th == th):
            return  # invalid reading: keep the row; the safety supervisor releases
        x_known = self._known(sample.t)
        v_known = math.nan
        if self.end_observer is not None:
            i = sample.motor_current
            i = 0.0 if i != i else float(i)
            fs = self.force.state
            t_obs = math.nan if init else float(fs[FS.tension_est])
            end_observer_update(self._os, self._op, float(d), float(th), i,
                                self._t0, init, self._oo, t_obs, float(fs[FS.sliding]),
                                math.nan if init else float(self._vm[VS.force_prev]))
            x_known, v_known = float(self._oo[OO.position]), float(self._oo[OO.velocity])
        ref_vm_update(self._es, self._ep, self._hc, self._fh, self._lo, self._hi, self._dl,
                  self._vm, float(d), float(th), self._f_est(init), x_known,
                  self._activation_at(sample.t), init,
                  self.force.table[_ROW], self._diag, v_known)

    def _known(self, t: float) -> float:
        if self.end_position is None:
            return math.nan
        k = math.floor(t / self.dt + 0.5)
        return float(self.end_position[min(max(k, 0), self.end_position.size - 1)])

    def _f_est(self, init: int) -> float:
        """The tension the cable stretch of Eq. 18 uses: the force controller's estimate
        of the previous tick (its reference at the first tick)."""
        return float(self._vm[VS.force_prev])

    def _initial_tension(self, sample: SensorSample) -> float:
        """The end observer's starting tension: Eq. 21 (loading branch) at the first
        displacement reading."""
        d = sample.spring_deflection
        if d != d:
            return 0.0
        mech = self.model.mechanism
        xi = min(max(mech.b - float(d), 0.0), mech.b)
        fc = float(mech.tension(xi))
        return float(self.model.end_tension_loading(fc))

    def reset(self, sample: SensorSample) -> None:
        self._es[:] = 0.0
        self._vm[:] = 0.0
        self._diag[:] = math.nan
        self._t0 = self._initial_tension(sample)
        self._update(sample, 1)  # F without the cable stretch ...
        self._update(sample, 1)  # ... then the length with it
        self.force.reset(sample)

    def step(self, sample: SensorSample) -> MotorCommand:
        self._update(sample, 0)
        return self.force.step(sample)

    def last_diagnostics(self) -> tuple[float, ...]:
        return self.force.last_diagnostics() + tuple(float(x) for x in self._diag)

    def describe(self) -> dict[str, Any]:
        return {"name": self.name, "muscle": self.muscle.to_dict(),
                "feedforward": self.feedforward, "estimator": self.estimator.to_dict(),
                "force_controller": self.force.describe()}
