"""The sensors' resolutions, as the simulated plant quantizes them, and in cable force.

The least significant bits are the plant's own (:class:`nseca.actuator.Plant`'s sensor
parameters, one source): the KSF50 over its stroke, stroke/(2^bits − 1); the current and
tension converters over ±range, 2·range/(2^bits − 1); the encoder 2π/counts_per_rev of
motor angle, i.e. (2π/counts)·r/k_gear of cable (Eq. 18). In force:

* the spring sensor reads the spring deflection b − ξ, so one LSB is |dF_c/dξ|·LSB of
  tension (Eq. 9–12), larger at large force where the mechanism stiffens;
* one encoder count moves the cable end (motor fixed otherwise) by its cable length, a
  force of K·Δx through the series stiffness K (mechanism and cable);
* one current LSB is k_t·k_gear·η/r of cable force at stall (Eq. 23, 17).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

from nseca.actuator import Plant
from nseca.actuator import kernels as plant_kernels
from nseca.hardware.profile import HardwareProfile
from nseca.mechanism import TriangularSpringMechanism

__all__ = ["Resolutions", "resolutions"]


@dataclass(frozen=True)
class Resolutions:
    """One LSB of each sensor in its own unit and, where it reads force, in N at a small
    and a large force."""

    small_force_n: float
    large_force_n: float
    spring_lsb_m: float
    spring_noise_m: float
    spring_lsb_small_n: float
    spring_lsb_large_n: float
    encoder_rad: float
    encoder_cable_m: float
    encoder_small_n: float
    encoder_large_n: float
    current_lsb_a: float
    current_lsb_n: float
    current_range_a: float
    tension_lsb_n: float
    tension_range_n: float
    tension_precision_n: float

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def resolutions(profile: HardwareProfile, mech: TriangularSpringMechanism,
                small_force: float, large_force: float) -> Resolutions:
    """The resolutions (module docstring) at ``small_force`` and ``large_force`` [N]."""
    plant = Plant(profile, mech, None)
    sp = plant_kernels.SENSOR_PARAMS.unpack(plant.sensor_params)
    xi_s, xi_l = (float(mech.xi_from_tension(f)) for f in (small_force, large_force))
    dfdxi_s, dfdxi_l = (abs(float(mech.dtension_dxi(x))) for x in (xi_s, xi_l))
    k_c = profile.cable.stiffness

    def series(xi: float) -> float:
        return 1.0 / (1.0 / float(mech.tangent_stiffness(xi)) + 1.0 / k_c)

    enc = 2.0 * math.pi / sp["encoder_cpr"]
    enc_cable = enc * profile.wheel.radius / profile.reducer.ratio
    per_amp = (profile.motor.torque_constant * profile.reducer.ratio
               * profile.reducer.efficiency / profile.wheel.radius)
    ts = profile.tension_sensor
    return Resolutions(
        small_force_n=float(small_force), large_force_n=float(large_force),
        spring_lsb_m=sp["spring_lsb"], spring_noise_m=sp["spring_noise"],
        spring_lsb_small_n=dfdxi_s * sp["spring_lsb"],
        spring_lsb_large_n=dfdxi_l * sp["spring_lsb"],
        encoder_rad=enc, encoder_cable_m=enc_cable,
        encoder_small_n=series(xi_s) * enc_cable, encoder_large_n=series(xi_l) * enc_cable,
        current_lsb_a=sp["current_lsb"], current_lsb_n=per_amp * sp["current_lsb"],
        current_range_a=sp["current_range"], tension_lsb_n=sp["tension_lsb"],
        tension_range_n=sp["tension_range"], tension_precision_n=ts.precision * ts.range)
