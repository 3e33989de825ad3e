"""nseca.emulation — the actuator as a virtual muscle (paper §5.4, and the §6 future work).

:class:`VirtualMuscle` (the Hill force the actuator renders, force–length and
force–velocity), :mod:`.estimator` (length and velocity from the sensors, Eq. 18),
:mod:`.end_observer` (the end position and velocity through the motor current),
:class:`VirtualMuscleController` (wraps the force controller with an online reference),
:mod:`.feasibility` (checks a length trajectory against the actuator before a run).
"""

from nseca.emulation.controller import VirtualMuscleController
from nseca.emulation.end_observer import EndObserverSettings, observe_series
from nseca.emulation.estimator import EstimatorSettings, estimate_series
from nseca.emulation.hill import HillForces, VirtualMuscle, hill_total

__all__ = ["EndObserverSettings", "EstimatorSettings", "HillForces", "VirtualMuscle",
           "VirtualMuscleController", "estimate_series", "hill_total", "observe_series"]
