"""Calibrate the twin to evidence (docs/twin.md): the paper's reported results or a
rig's logs → a hardware profile with fitted values, intervals and residuals."""

from nseca.calibrate.fit import (
    DEFAULT_PARAMETERS,
    PARAMETERS,
    Calibration,
    Interval,
    Parameter,
    calibrate,
)
from nseca.calibrate.targets import Target, TargetSet, load_targets
from nseca.calibrate.twin import METRICS, evaluate

__all__ = ["DEFAULT_PARAMETERS", "METRICS", "PARAMETERS", "Calibration", "Interval",
           "Parameter", "Target", "TargetSet", "calibrate", "evaluate", "load_targets"]
