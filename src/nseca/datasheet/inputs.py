"""What a datasheet is computed from: one actuator, a hardware profile and a mechanism design.

:func:`resolve_inputs` takes what a user or the report gives — a design (a
:class:`~nseca.design.DesignResult`, a design file written by ``nseca design … --out``, or
None for the experiments' default, the standard L9 array's group 7 for BIClong, as
``nseca experiment`` uses it) and a profile (a :class:`~nseca.hardware.HardwareProfile`, a
TOML file, a named variant or None for the paper-calibrated twin) — and checks them with
the existing checkers before any work: the design file's and the profile's readers, and
:meth:`ExperimentSetup.check <nseca.sim.experiments.setup.ExperimentSetup.check>` (the
spring sensor must cover the design's spring travel).

The bounds and curves of the datasheet are those of the **nominal actuator**: the
design's mechanism on the profile's nominal parts, with the profile's pulley friction
(the dissipative share β of the paper's Eq. 20 fit, ``path.dissipative_share``) and the
guide rod's Coulomb friction. The simulated experiment (the small-signal Bode sweep) runs
on the experiments' imperfect plant (:class:`~nseca.sim.experiments.setup.ExperimentSetup`:
drawn within the profile's tolerances, with sensor noise), as ``nseca experiment bode``.
"""

from __future__ import annotations

import dataclasses
import os
from dataclasses import dataclass
from pathlib import Path

from nseca.design import DesignResult, evaluate_design, load_design
from nseca.errors import ParameterError
from nseca.hardware import HardwareProfile
from nseca.mechanism import PulleyFriction, TriangularSpringMechanism
from nseca.muscle import Muscle, find_muscle
from nseca.sim.experiments.setup import ExperimentSetup, load_setup

#: How the default design is named in the datasheet.
DEFAULT_DESIGN_METHOD = "L9 group 7 (the experiments' default mechanism)"
DEFAULT_MUSCLE = "BIClong"

DesignSpec = DesignResult | str | os.PathLike[str] | None
ProfileSpec = HardwareProfile | str | os.PathLike[str] | None


@dataclass(frozen=True)
class ActuatorInputs:
    """One actuator, checked: the design and its muscle, the profile, where each came from,
    and the experiments' setup built from them."""

    design: DesignResult
    muscle: Muscle
    profile: HardwareProfile
    setup: ExperimentSetup
    design_source: str
    profile_source: str

    @property
    def mechanism(self) -> TriangularSpringMechanism:
        return self.design.mechanism

    @property
    def friction(self) -> PulleyFriction | None:
        """The nominal actuator's pulley friction: β × the reference fit (module docstring)."""
        ref = self.setup.true_friction
        return None if ref is None else ref.scaled(self.profile.path.dissipative_share)

    @property
    def rod_friction(self) -> float:
        """The guide rod's Coulomb friction [N] (``pulley.coulomb_friction``)."""
        return self.profile.pulley.coulomb_friction

    @property
    def scaled_muscle(self) -> Muscle:
        """The muscle at the design's force scale S (F0' = S·F0): its passive curve is the
        one the mechanism was fitted to."""
        s = self.design.force_scale
        if s == 1.0:
            return self.muscle
        p = dataclasses.replace(self.muscle.params,
                                max_isometric_force=self.muscle.params.max_isometric_force * s)
        return Muscle(p, notes=(*self.muscle.notes, f"force scale S = {s:g}"),
                      source=self.muscle.source)


def _is_path(spec: object) -> bool:
    return isinstance(spec, (str, os.PathLike))


def resolve_inputs(design: DesignSpec = None, profile: ProfileSpec = None, *,
                   osim: str | os.PathLike[str] | None = None) -> ActuatorInputs:
    """The checked inputs of a datasheet (module docstring). Errors are nseca's own: a
    file's :class:`~nseca.errors.FileFormatError` naming the file and the key, a
    :class:`~nseca.errors.ParameterError` naming the field."""
    if design is not None and not (_is_path(design) or isinstance(design, DesignResult)):
        raise ParameterError("design", design, "a DesignResult, a design file or None",
                             owner="write_datasheet")
    if profile is not None and not (_is_path(profile) or isinstance(profile, HardwareProfile)):
        raise ParameterError("profile", profile, "a HardwareProfile, a profile file or None",
                             owner="write_datasheet")
    if osim is not None and design is None:
        raise ParameterError("osim", osim, "given with a design (the design names the muscle "
                             "of the model)", owner="write_datasheet")
    if (design is None or _is_path(design)) and not isinstance(profile, HardwareProfile):
        # files and defaults: the experiments' own loader and its checks
        setup = load_setup(None if profile is None else os.fspath(profile),
                           None if design is None else os.fspath(design),
                           osim=None if osim is None else os.fspath(osim))
    else:
        prof = profile if isinstance(profile, HardwareProfile) else HardwareProfile.resolve(
            None if profile is None else os.fspath(profile))
        d = design if isinstance(design, DesignResult) else (
            None if design is None else load_design(design))
        mech = TriangularSpringMechanism.paper_group7() if d is None else d.mechanism
        name = DEFAULT_MUSCLE if d is None else d.muscle
        muscle: str | Muscle = name if osim is None else find_muscle(name, osim)
        setup = ExperimentSetup(profile=prof, mechanism=mech, muscle=muscle,
                                osim=None if osim is None else os.fspath(osim),
                                force_scale=1.0 if d is None else d.force_scale).check()
    muscle_obj = setup.muscle_model
    if design is None:
        result = evaluate_design(setup.mechanism, muscle_obj, method=DEFAULT_DESIGN_METHOD)
        design_source = "default: " + DEFAULT_DESIGN_METHOD
    elif isinstance(design, DesignResult):
        result, design_source = design, f"design of {design.muscle} ({design.method})"
    else:
        result, design_source = load_design(design), str(Path(design))
    if profile is None:
        profile_source = "default: the paper-calibrated twin (docs/twin.md)"
    elif isinstance(profile, HardwareProfile):
        profile_source = "a HardwareProfile given by the caller"
    else:
        profile_source = str(profile)
    return ActuatorInputs(design=result, muscle=muscle_obj, profile=setup.profile, setup=setup,
                          design_source=design_source, profile_source=profile_source)
