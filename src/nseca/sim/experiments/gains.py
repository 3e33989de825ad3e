"""The gains of the two controller configurations of the experiments (``paper`` and
``improved``, :mod:`nseca.sim.experiments.setup`) and the ``improved`` reference shaping.

They sit below :mod:`.setup` so that the friction identification (:mod:`.identification`),
which runs the uncompensated ``paper`` loop, needs nothing of the setup module.
"""

from __future__ import annotations

from nseca.control.force import ForceGains

#: Gains of the ``paper`` configuration: force PI (m/N, m/(N·s)) tuned on the simulated
#: plant for a fast step without sustained oscillation (see nseca.sim.tuning), and a
#: 30 Hz motor position loop (gains_for_bandwidth).
PAPER_GAINS = ForceGains(kp=5.0e-5, ki=3.0e-3, kd=0.0, pos_kp=0.2314, pos_ki=4.361,
                         pos_kd=1.718e-3, filter_time=0.0)
#: Gains of the ``improved`` configuration: a slow, robust force PI on top of the
#: feedforward (its loop gain is set by the stuck-pulley stiffness, the cable's k_c),
#: a stiffer 40 Hz position loop and a 20 ms observer correction.
IMPROVED_GAINS = ForceGains(kp=1.0e-5, ki=1.5e-3, kd=0.0, pos_kp=0.411, pos_ki=10.3,
                            pos_kd=2.29e-3, filter_time=0.02,
                            pos_derivative_on_error=True)
#: Reference shaping of the ``improved`` configuration (fractions of the motor's no-load
#: speed and of its current-limited acceleration).
SPEED_FRACTION = 0.93
ACCEL_FRACTION = 0.05
