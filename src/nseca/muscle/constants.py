"""One muscle's precomputed constants, and the curves bound to them, for the solvers.

:class:`MuscleConstants` is what the vectorized and compiled solvers of this package
(:mod:`nseca.muscle.equilibrium`, :mod:`nseca.muscle._kernels`, the NumPy path of
:meth:`nseca.muscle.model.Muscle.fiber_force`) read: reciprocals and curve constants
computed once from :class:`~nseca.muscle.parameters.MuscleParameters`, and the
unvalidated ("raw") curves of :mod:`nseca.muscle.curves` with those constants filled in.
A :class:`~nseca.muscle.model.Muscle` builds one (``Muscle.constants``); the solvers take
it instead of the muscle, so ``equilibrium`` does not import ``model`` (which imports
``equilibrium``) and nothing outside this module calls the curves' private functions.
"""

from __future__ import annotations

import math

from nseca.muscle import curves
from nseca.muscle.parameters import MuscleParameters


class MuscleConstants:
    """Precomputed constants of one muscle for the vectorized kernels (SI units)."""

    def __init__(self, p: MuscleParameters):
        self.name = p.name
        self.f0 = p.max_isometric_force
        self.lopt = p.optimal_fiber_length
        self.inv_lopt = 1.0 / p.optimal_fiber_length
        self.lts = p.tendon_slack_length
        self.inv_lts = 1.0 / p.tendon_slack_length
        self.h = curves.parallelogram_height(p.optimal_fiber_length,
                                             p.pennation_angle_at_optimal)
        self.phi_max = p.maximum_pennation_angle
        self.sin_max = math.sin(p.maximum_pennation_angle)
        self.cos_max = math.cos(p.maximum_pennation_angle) if self.h > 0.0 else 1.0
        # OpenSim 4.6's shortest fiber (MuscleFixedWidthPennationModel): h/sin φ_max, so 0
        # for a straight muscle with φ_max > 0, and 0.01·l_opt when φ_max = 0.
        self.lmin = curves.minimum_fiber_length(p.optimal_fiber_length,
                                                p.pennation_angle_at_optimal,
                                                p.maximum_pennation_angle)
        self.inv_vmax_lopt = 1.0 / (p.max_contraction_velocity * p.optimal_fiber_length)
        self.gamma = p.kshape_active
        self.inv_gamma = 1.0 / p.kshape_active
        self.kpe = p.kshape_passive
        self.e0m = p.fmax_muscle_strain
        self.kpe_e0 = p.kshape_passive / p.fmax_muscle_strain
        self.inv_em1_kpe = 1.0 / math.expm1(p.kshape_passive)
        self.e_toe, self.k_lin = curves.tendon_toe_constants(p.fmax_tendon_strain)
        self.f_toe = curves.TENDON_F_TOE
        self.k_toe_e = curves.TENDON_K_TOE / self.e_toe
        self.f_toe_c = curves.TENDON_F_TOE / math.expm1(curves.TENDON_K_TOE)
        self.fvk = curves._FvConstants(p.af, p.flen, p.fv_linear_extrap_threshold)
        self.a_min = p.minimum_activation

    # ---- the raw curves with this muscle's constants (no input checks) -----------------
    def active_force_length(self, l_norm):
        """Eq. 5's f_l at ``l_norm`` = l_m/l_opt (``curves.active_force_length``)."""
        return curves._fal_raw(l_norm, self.gamma)

    def active_force_length_slope(self, l_norm):
        """d f_l/d(l_m/l_opt) at ``l_norm``."""
        return curves._dfal_raw(l_norm, self.gamma)

    def passive_force_length(self, l_norm):
        """Thelen's f_PE at ``l_norm`` (``curves.passive_force_length``)."""
        return curves._fpe_raw(l_norm, self.kpe, self.e0m)

    def passive_force_length_slope(self, l_norm):
        """d f_PE/d(l_m/l_opt) at ``l_norm``."""
        return curves._dfpe_raw(l_norm, self.kpe, self.e0m)

    def tendon_force_length(self, strain):
        """Thelen's tendon force/F0 at tendon ``strain`` (``curves.tendon_force_length``)."""
        return curves._fse_raw(strain, self.e_toe, self.k_lin)

    def tendon_force_length_slope(self, strain):
        """d f_SE/dε at tendon ``strain``."""
        return curves._dfse_raw(strain, self.e_toe, self.k_lin)

    def force_velocity(self, v_norm, activation):
        """f_v at normalized fiber velocity ``v_norm`` and ``activation`` (arrays)."""
        return curves._fv_raw(v_norm, activation, self.fvk)

    def force_velocity_inverse(self, fv, activation):
        """Normalized fiber velocity of the force–velocity multiplier ``fv``."""
        return curves._fv_inv_raw(fv, activation, self.fvk)

    def tendon_strain_from_force(self, force):
        """Tendon strain at normalized tendon force ``force`` (≥ 0)."""
        return curves._fse_inv_raw(force, self.e_toe, self.k_lin)

    def cos_pennation(self, fiber_length):
        """cos φ at ``fiber_length`` [m] (Eq. 1, φ limited to φ_max)."""
        return curves._cos_pennation_raw(fiber_length, self.h, self.phi_max)
