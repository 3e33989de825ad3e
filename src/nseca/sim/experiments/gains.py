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
#: a 64-plant ensemble (seed 0) and checked on another (seed 1). While the pulley sticks
#: the estimate follows the motor's motion alone (``stuck_coupling`` 0): the KSF50's
#: noise and 12 µm steps put ≈ 1 µm of noise on ξ̂, i.e. ≈ 0.06 N through k_c·(cos α +
#: cos β), which the loop would copy into the tension; a slide too slow for the per-tick
#: test is caught when ξ̂ leaves the sticking point by ``slide_drift`` 8 µm (≈ 6× that
#: noise: at 4 µm noise alone triggers it). docs/ensembles.md has the ensembles.
#: The plan rides the motor's voltage limit: it is shaped at 103 % of the identified
#: no-load speed and waits (``plan_hold`` 0.3 rad of lag, its rows interpolated at its own
#: fractional clock) for a motor that cannot follow, while the position loop's integral
#: tracks the current the driver realizes (``current_track`` ±0.2 A), so nothing winds up
#: during the saturated run and the braking curve is executed as planned.
IMPROVED_GAINS = ForceGains(kp=2.0e-5, ki=3.0e-3, kd=0.0, pos_kp=0.411, pos_ki=10.3,
                            pos_kd=2.29e-3, filter_time=0.02,
                            pos_derivative_on_error=True, stuck_coupling=0.0,
                            slide_drift=8.0e-6, plan_hold=0.3, current_track=0.2)
#: The ``improved`` virtual muscle's gains: those of :data:`IMPROVED_GAINS`, but the stuck
#: estimate follows the corrected ξ̂ (``stuck_coupling`` 1): a moving cable end keeps the
#: pulley creeping at speeds below both slide tests, and the reading is what sees it
#: (64 plants, seed 1: contraction RMSE p95 0.59 N with the coupling, 0.94 N without);
#: and no plan clock: the virtual muscle writes its table row by row as it runs.
VIRTUAL_MUSCLE_GAINS = IMPROVED_GAINS.replace(stuck_coupling=1.0, slide_drift=0.0,
                                              plan_hold=0.0, current_track=0.0)
#: Reference shaping of the ``improved`` configuration (fractions of the motor's no-load
#: speed — the identified motor's, :meth:`ExperimentSetup.model_for
#: <nseca.sim.experiments.setup.ExperimentSetup.model_for>` — and of its current-limited
#: acceleration). Above 1: the plan outruns the motor and waits for it (``plan_hold``
#: above), so the motor runs at its voltage limit like the paper's loop, whatever the
#: identified speed's error (64 plants, seed 1: rise time p95 0.379 s, the paper's
#: 0.380 s; without the plan clock 0.97 was the most the plan could ask: at 0.99 two
#: plants overshot 1.25–1.35 % of the step). 0.1 for the acceleration reaches the
#: command sooner on plants that end below it but overshoots more (docs/ensembles.md).
SPEED_FRACTION = 1.03
ACCEL_FRACTION = 0.05

