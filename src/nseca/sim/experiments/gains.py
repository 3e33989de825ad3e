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
#: a stiffer 40 Hz position loop and a 20 ms observer correction. The PI (k_p 2e-5 m/N,
#: k_i 3e-3 m/(N·s), twice the nominal-plant tuning's) was chosen on the worst plants of
#: a 64-plant ensemble (seed 0) and checked on another (seed 1): the integral removes the
#: estimate's plant-dependent bias after a step's stop in ≈ 0.1 s (docs/ensembles.md).
IMPROVED_GAINS = ForceGains(kp=2.0e-5, ki=3.0e-3, kd=0.0, pos_kp=0.411, pos_ki=10.3,
                            pos_kd=2.29e-3, filter_time=0.02,
                            pos_derivative_on_error=True)
#: Reference shaping of the ``improved`` configuration (fractions of the motor's no-load
#: speed — the identified motor's, :meth:`ExperimentSetup.model_for
#: <nseca.sim.experiments.setup.ExperimentSetup.model_for>` — and of its current-limited
#: acceleration). 0.1 for the acceleration reaches the command sooner on plants that end
#: below it but overshoots more (64-plant ensembles, seeds 0 and 1: p95 overshoot 1.10 %
#: of the step against 0.88–0.91 % at 0.05; docs/ensembles.md).
SPEED_FRACTION = 0.93
ACCEL_FRACTION = 0.05
