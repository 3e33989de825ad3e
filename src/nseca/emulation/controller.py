"""The virtual-muscle controller: activation in, the muscle's force out (paper §4.2, §5.4).

Each control tick, from the :class:`~nseca.interface.SensorSample` only:

1. **length and velocity** of the actuator from the sensors
   (:mod:`nseca.emulation.estimator`: Eq. 18 with the controller's model, filtered) — or,
   with ``end_observer``, from the current-based end observer
   (:mod:`nseca.emulation.end_observer`: motor-current disturbance observer + Kalman
   filter on the end motion), which then also provides the velocity;
2. **Hill force** at that state and this tick's activation
   (:func:`nseca.emulation.hill.hill_total`: F = s_F·(F_CE + F_PE)·cos φ along the
   tendon, force–length and force–velocity, at the fiber length and velocity of the
   actuator map; cos φ = 1 without pennation);
3. the **online reference** of the wrapped :class:`~nseca.control.force.ForceController`:
   its table has one row, written here before its ``step()`` (``table_row`` clamps the
   tick to that row): F_ref = the Hill force; Δl_mt,ref = the length from the sensors
   (Eq. 18, r·θ_m/k_gear + Δl(ξ), filtered) — or, when the controller is told the end
   position (``end_position``, the paper's Fig. 7a Δl_mt,ref for a commanded motion),
   that position, or with ``end_observer`` its estimate x̂_e (treated like a told end:
   the cable stretch enters Δl_ff, and the force controller's stuck estimate relaxes
   towards k_c·(x̂_e − r·θ_m/k_gear − Δl(ξ̂)), ``ForceGains.fusion_time``); and with
   ``feedforward`` the improved terms computed online —
   Δl_ff = Δl(ξ(F_c)) [+ F/k_c with a known end] with F_c the stick-band (play operator)
   spring-side tension of F on the model's loading/unloading branches, and
   i_ff = (F·r/k_gear − nominal motor and reducer friction at the measured motor speed −
   J·θ̈_m)/k_t (Eq. 17, 23). From the sensors the cable stretch F/k_c stays out of both
   Δl_mt,ref and Δl_ff (it cancels in Eq. 18), so the observer's stuck-pulley prediction
   sees no end motion it cannot measure (it holds); the Hill model sees the length with
   the stretch of the force being rendered;
4. the force controller's cascade (force PID → passive displacement → Eq. 18 → position
   loop → current) and its safety supervisor.

Division of labour (as the paper intends): the spring mechanism supplies the passive part
— at motor rest the spring alone gives F_c(Δl_mt) — and the motor winds in (or pays out)
the difference, the active part; the loop simply renders the total.

Limit (measured, see the ``contraction`` experiment): with the end moving and unknown, a
stuck pulley hides the tension from the displacement sensor (T = k_c·(x_end − r·θ_m/k_gear
− Δl(ξ)) with x_end unknown): with Eq. 18 alone the observer holds a stale tension while
the motor moves and the loop limit-cycles across the friction band (RMSE 5.8 N). The
motor current is the sensor that sees T then; the end observer uses it, and is only as
good as the nominal motor model (its docstring).

The controller is a :class:`~nseca.control.pid.CompiledController`: one numba kernel
(:func:`vm_kernel`, :func:`vm_reset`) runs steps 1–4 per tick, so the engine runs it
inside its compiled loop (:func:`nseca.sim.engine.simulate`) like the force controller,
and its Python ``step()`` runs the same kernel (the code a hardware loop runs). Its
vectors nest the parts' layouts: the parameters start with the force controller's
(:data:`VM_PARAMS`), the state with the force controller's (:data:`VM_CONTROL_STATE`),
so the force kernel runs on them unchanged; the force controller's one-row table is a
block of the state (``row``). Its own per-tick table holds the activation and the told
end position (NaN: not told), :data:`VM_TABLE`. The end observer's starting tension
(Eq. 21 at the first displacement reading) is computed in Python from the first sample
before ``reset_kernel`` (:meth:`VirtualMuscleController.prepare`). Diagnostics (RunLog
``ctrl_*``): the force controller's and ``length_est``, ``velocity_est``, ``activation``,
``hill_active``, ``hill_passive``.
"""

from __future__ import annotations

import math
from typing import Any

import numba as nb
import numpy as np

from nseca.control.force import (
    FORCE_OUTPUT,
    FORCE_PARAMS,
    FORCE_STATE,
    FORCE_TABLE,
    ForceController,
    ForceGains,
    force_kernel,
    force_reset,
)
from nseca.control.model import ControllerModel
from nseca.control.pid import CompiledController, M, table_row
from nseca.control.rates import SampledTable
from nseca.control.reference import FEEDFORWARD_SIGN, FRICTION_SPEED
from nseca.control.safety import SafetyLimits
from nseca.emulation.end_observer import (
    OBSERVER_OUTPUT,
    OBSERVER_PARAMS,
    OBSERVER_STATE,
    EndObserverSettings,
    end_observer_update,
)
from nseca.emulation.estimator import (
    ESTIMATOR_OUTPUT,
    ESTIMATOR_PARAMS,
    ESTIMATOR_STATE,
    EstimatorSettings,
    estimator_update,
)
from nseca.emulation.hill import HILL_CONSTANTS, HILL_FORCES, VirtualMuscle, hill_total
from nseca.errors import ParameterError
from nseca.layout import Layout
from nseca.motor_kernels import motor_friction

_JIT = {"cache": True, "nogil": True, "error_model": "numpy"}

#: Grid points of the online feedforward tables.
FF_POINTS = 2049
#: The online feedforward's constants: on (1/0), the model's k_c [N/m], r/k_gear [m/rad],
#: k_t [N·m/A], viscous [N·m·s/rad] and Coulomb [N·m] friction, reducer loss 1/η − 1,
#: J [kg·m²], the tables' largest end and spring-side tensions [N], the friction's ω_ε
#: [rad/s] and smooth sign (:data:`nseca.control.reference.FEEDFORWARD_SIGN`).
FEEDFORWARD = Layout("VirtualMuscleFeedforward", [
    "on", "cable_stiffness", "rn", "torque_constant", "viscous", "coulomb", "gear_loss",
    "inertia", "f_max", "fc_max", "friction_speed", "friction_sign"])
#: The controller's own state: the previous tick's Hill force [N] and the spring-side
#: tension of the play operator [N].
VM_STATE = Layout("VirtualMuscleState", ["force_prev", "fc_play"])
#: Diagnostics added to the force controller's.
VM_DIAGNOSTICS = Layout("VirtualMuscleDiagnostics", [
    "length_est", "velocity_est", "activation", "hill_active", "hill_passive"])
#: The whole output: the force controller's (command and diagnostics), then these.
VM_OUTPUT = Layout("VirtualMuscleOutput", [FORCE_OUTPUT, VM_DIAGNOSTICS])
EXTRA_OUTPUTS = VM_DIAGNOSTICS.fields
#: The compiled controller's per-tick table: the activation and the end position the
#: controller is told [m] (NaN: not told; Eq. 18 or the end observer instead).
VM_TABLE = Layout("VirtualMuscleTable", ["activation", "end_position"])
#: The compiled controller's parameters: the force controller's first (its kernel reads
#: them at their own offsets), then the estimator's, the Hill constants, the online
#: feedforward's constants and its three tables (spring-side tension on the loading and
#: the unloading branch at FF_POINTS end tensions in [0, f_max], Δl at FF_POINTS
#: spring-side tensions in [0, fc_max]), the end observer's parameters, whether it runs
#: (1/0) and its starting tension [N] (:meth:`VirtualMuscleController.prepare`).
VM_PARAMS = Layout("VirtualMuscleParams", [
    FORCE_PARAMS, ("estimator", ESTIMATOR_PARAMS), ("hill", HILL_CONSTANTS),
    ("feedforward", FEEDFORWARD), ("ff_load", FF_POINTS), ("ff_unload", FF_POINTS),
    ("ff_extension", FF_POINTS), ("end_observer", OBSERVER_PARAMS), "end_observer_on",
    "t_init"])
#: The compiled controller's state: the force controller's first, then the estimator's,
#: its own (:data:`VM_STATE`), the end observer's and its last output, the force
#: controller's one-row table (:data:`~nseca.control.force.FORCE_TABLE`, written every
#: tick) and the diagnostics of the last tick (:data:`VM_DIAGNOSTICS`).
VM_CONTROL_STATE = Layout("VirtualMuscleControlState", [
    FORCE_STATE, ("estimator", ESTIMATOR_STATE), ("vm", VM_STATE),
    ("end_observer", OBSERVER_STATE), ("observer_out", OBSERVER_OUTPUT),
    ("row", FORCE_TABLE), ("diag", VM_DIAGNOSTICS)])
FF = FEEDFORWARD.index
VS = VM_STATE.index
VD = VM_DIAGNOSTICS.index
FS = FORCE_STATE.index
T = FORCE_TABLE.index
EO = ESTIMATOR_OUTPUT.index
OO = OBSERVER_OUTPUT.index
HF = HILL_FORCES.index
VP = VM_PARAMS.index
VC = VM_CONTROL_STATE.index
VT = VM_TABLE.index
_NEO = ESTIMATOR_OUTPUT.size
_NHF = HILL_FORCES.size
_NVD = VM_DIAGNOSTICS.size
_NFT = FORCE_TABLE.size
#: Slot ranges (start, end) of the blocks in the parameter and state vectors.
_EP = (VP.estimator, VP.estimator + ESTIMATOR_PARAMS.size)
_HC = (VP.hill, VP.hill + HILL_CONSTANTS.size)
_FH = (VP.feedforward, VP.feedforward + FEEDFORWARD.size)
_LO = (VP.ff_load, VP.ff_load + FF_POINTS)
_HI = (VP.ff_unload, VP.ff_unload + FF_POINTS)
_DL = (VP.ff_extension, VP.ff_extension + FF_POINTS)
_OP = (VP.end_observer, VP.end_observer + OBSERVER_PARAMS.size)
_ES = (VC.estimator, VC.estimator + ESTIMATOR_STATE.size)
_VM = (VC.vm, VC.vm + VM_STATE.size)
_OS = (VC.end_observer, VC.end_observer + OBSERVER_STATE.size)
_OO = (VC.observer_out, VC.observer_out + OBSERVER_OUTPUT.size)
_RW = (VC.row, VC.row + _NFT)
_DG = (VC.diag, VC.diag + _NVD)
#: Where the diagnostics go in the output (after the force controller's outputs).
_OUT_DIAG = FORCE_OUTPUT.size


@nb.njit(**_JIT)
def _interp_grid(grid, xmax, x):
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
def vm_update(es, ep, hc, fh, lo, hi, dl, vm, meas_defl, meas_theta, f_est, x_known, a,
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
        flo = _interp_grid(lo, fh[FF.f_max], f)
        fhi = _interp_grid(hi, fh[FF.f_max], f)
        fc = vm[VS.fc_play] if init == 0 else f
        if fc < flo:
            fc = flo
        if fc > fhi:
            fc = fhi
        vm[VS.fc_play] = fc
        row[T.dl_ff] = _interp_grid(dl, fh[FF.fc_max], fc)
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


@nb.njit(**_JIT)
def _vm_inputs(meas, state, params, table, k, init):
    """Steps 1–3 of one tick (module docstring) on the compiled vectors: the end observer
    (if on), then :func:`vm_update`, which writes the force controller's table row (the
    state's ``row`` block) and the diagnostics (its ``diag`` block). An invalid reading
    keeps the row (the safety supervisor releases)."""
    d = meas[M.spring_deflection]
    th = meas[M.motor_angle]
    if not (d == d and th == th):
        return
    r = table_row(table, k)
    x_known = table[r, VT.end_position]
    v_known = math.nan
    if params[VP.end_observer_on] > 0.5:
        i = meas[M.motor_current]
        if i != i:
            i = 0.0
        t_obs = math.nan if init else state[FS.tension_est]
        oo = state[_OO[0]:_OO[1]]
        end_observer_update(state[_OS[0]:_OS[1]], params[_OP[0]:_OP[1]], d, th, i,
                            params[VP.t_init], init, oo, t_obs, state[FS.sliding],
                            math.nan if init else state[_VM[0] + VS.force_prev])
        x_known = oo[OO.position]
        v_known = oo[OO.velocity]
    vm = state[_VM[0]:_VM[1]]
    vm_update(state[_ES[0]:_ES[1]], params[_EP[0]:_EP[1]], params[_HC[0]:_HC[1]],
              params[_FH[0]:_FH[1]], params[_LO[0]:_LO[1]], params[_HI[0]:_HI[1]],
              params[_DL[0]:_DL[1]], vm, d, th, vm[VS.force_prev], x_known,
              table[r, VT.activation], init, state[_RW[0]:_RW[1]], state[_DG[0]:_DG[1]],
              v_known)


@nb.njit(**_JIT)
def vm_kernel(t, k, meas, state, params, table, out):
    """One tick of the virtual-muscle controller (module docstring, steps 1–4): the online
    reference into the force controller's one-row table, then the force controller's
    kernel (:func:`nseca.control.force.force_kernel`) on the same vectors; ``out`` =
    :data:`VM_OUTPUT`."""
    _vm_inputs(meas, state, params, table, k, 0)
    force_kernel(t, k, meas, state, params, state[_RW[0]:_RW[1]].reshape((1, _NFT)), out)
    for q in range(_NVD):
        out[_OUT_DIAG + q] = state[_DG[0] + q]


@nb.njit(**_JIT)
def vm_reset(t, k, meas, state, params, table):
    """Start at rest on the first sample (the state zeroed before): the reference twice —
    F without the cable stretch, then the length with it —, then the force controller's
    bumpless start (:func:`nseca.control.force.force_reset`) on that reference."""
    for q in range(_ES[0], _ES[1]):
        state[q] = 0.0
    for q in range(_VM[0], _VM[1]):
        state[q] = 0.0
    for q in range(_DG[0], _DG[1]):
        state[q] = math.nan
    _vm_inputs(meas, state, params, table, k, 1)  # F without the cable stretch ...
    _vm_inputs(meas, state, params, table, k, 1)  # ... then the length with it
    force_reset(t, k, meas, state, params, state[_RW[0]:_RW[1]].reshape((1, _NFT)))


def _activation_series(activation: Any, owner: str) -> np.ndarray:
    a = np.ascontiguousarray(activation, dtype=float)
    if a.ndim != 1 or a.size < 1:
        raise ParameterError("activation", a.shape, "a 1-D per-tick array", owner=owner)
    bad = ~np.isfinite(a) | (a < 0.0) | (a > 1.0)
    if bad.any():
        i = int(np.argmax(bad))
        raise ParameterError(f"activation[{i}]", float(a[i]), "in [0, 1]", owner=owner)
    return a


def _held(x: np.ndarray, n: int) -> np.ndarray:
    """``x`` extended to ``n`` ticks by holding its last value (what clamping the tick
    to its own length reads)."""
    if x.size >= n:
        return x
    return np.concatenate([x, np.full(n - x.size, x[-1])])


class VirtualMuscleController(CompiledController):
    """The actuator as a virtual muscle (module docstring): a compiled
    :class:`~nseca.interface.Controller` (:class:`~nseca.control.pid.CompiledController`).

    Parameters
    ----------
    muscle:
        the :class:`~nseca.emulation.hill.VirtualMuscle` to render.
    activation:
        activation per control tick (tick k = round(t/dt); the last value holds after
        the end), each in [0, 1]; or use ``emg=`` instead.
    model:
        the controller's :class:`~nseca.control.model.ControllerModel`.
    gains:
        :class:`~nseca.control.force.ForceGains` of the wrapped force controller.
    dt:
        control period [s].
    observer, feedforward:
        the ``improved`` configuration uses both; ``paper`` neither (Eq. 21 estimate,
        no feedforward).
    safety:
        :class:`~nseca.control.safety.SafetyLimits`.
    estimator:
        :class:`~nseca.emulation.estimator.EstimatorSettings`.
    emg:
        normalized EMG u ∈ [0, 1] per tick instead of ``activation`` (Eq. 4 with the
        muscle's ``emg_shape``).
    end_position:
        the end position per tick if the controller is told it (the paper's Fig. 7a; the
        last value holds after the end).
    end_observer:
        :class:`~nseca.emulation.end_observer.EndObserverSettings`: estimate the end from
        the motor current (ignored with ``end_position``); ``None``: Eq. 18 only.
    """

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
        self.activation = _activation_series(activation, own)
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
        if end_observer is not None and end_position is None and gains.fusion_time == 0.0:
            gains = gains.replace(fusion_time=end_observer.fusion_time)
        # the force controller builds (and validates) the parameters of the cascade; its
        # own table and state are not used (they are blocks of this controller's vectors)
        self.force = ForceController(model, np.zeros((1, FORCE_TABLE.size)), gains, dt=dt,
                                     observer=observer, safety=safety, name=name)
        self.model = model
        self.end_observer = end_observer if end_position is None else None
        params = VM_PARAMS.pack({
            **FORCE_PARAMS.unpack(self.force.params),
            "estimator": self.estimator.params(model, float(dt)),
            "hill": np.asarray(muscle.kernel_constants(), dtype=float),
            **self._feedforward(model),
            "end_observer": (self.end_observer.params(model, float(dt))
                             if self.end_observer is not None else OBSERVER_PARAMS.zeros()),
            "end_observer_on": self.end_observer is not None, "t_init": 0.0}, owner=own)
        n = max(self.activation.size, 1 if self.end_position is None
                else self.end_position.size)
        table = np.empty((n, VM_TABLE.size))
        table[:, VT.activation] = _held(self.activation, n)
        table[:, VT.end_position] = (math.nan if self.end_position is None
                                     else _held(self.end_position, n))
        super().__init__(vm_kernel, vm_reset, params, VM_CONTROL_STATE, float(dt),
                         SampledTable(table, float(dt)), output_names=VM_OUTPUT)
        self.diagnostic_names = self.output_names

    def _feedforward(self, model: ControllerModel) -> dict[str, Any]:
        """The online feedforward's constants and tables (step 3 of the module
        docstring): Eq. 19–20's branches F_c(T) and Eq. 14's Δl(ξ(F_c))."""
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
        return {"feedforward": fh,
                "ff_load": np.clip(model.load_spring_side(fg), 0.0, fcmax),
                "ff_unload": np.clip(model.unload_spring_side(fg), 0.0, fcmax),
                "ff_extension": model.extension_for_spring_tension(
                    np.linspace(0.0, fcmax, FF_POINTS))}

    def initial_tension(self, spring_deflection: float) -> float:
        """The end observer's starting tension [N]: Eq. 21 (loading branch) at the first
        displacement reading (0 for an invalid reading)."""
        d = spring_deflection
        if d != d:
            return 0.0
        mech = self.model.mechanism
        xi = min(max(mech.b - float(d), 0.0), mech.b)
        fc = float(mech.tension(xi))
        return float(self.model.end_tension_loading(fc))

    def prepare(self, meas: np.ndarray) -> None:
        """Before ``reset_kernel``, from the first sample (the
        :data:`~nseca.interface.MEASUREMENT` vector): the end observer's starting tension
        (:meth:`initial_tension`), kept in the parameters (``t_init``)."""
        self.params[VP.t_init] = self.initial_tension(float(meas[M.spring_deflection]))

    def describe(self) -> dict[str, Any]:
        return {"name": self.name, "muscle": self.muscle.to_dict(),
                "feedforward": self.feedforward, "estimator": self.estimator.to_dict(),
                "force_controller": self.force.describe()}

