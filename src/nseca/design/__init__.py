"""nseca.design layer (docs/architecture.md, "nseca.design"): matching a mechanism to a
muscle's passive curve.

- :mod:`~nseca.design.target`: the target, the muscle's passive force against actuator
  extension (fiber-only as in the paper, or the passive compliant musculotendon);
- :mod:`~nseca.design.ranges`: the fit range (from the model's motion, documented fallback);
- :mod:`~nseca.design.motion`: a muscle's lengths as its model moves (OpenSim, or the
  shipped arm26 table without it);
- :mod:`~nseca.design.metrics`: RMSE, maximum error, R², coverage of the range;
- :mod:`~nseca.design.orthogonal`: the paper's L9(3⁴) orthogonal test (§3.3, Table 1);
- :mod:`~nseca.design.optimize`: continuous constrained optimization of k, a, b (and c);
- :mod:`~nseca.design.tradeoff`: best RMSE against the size envelope;
- :mod:`~nseca.design.result`: :class:`DesignResult` and the TOML design file;
- :mod:`~nseca.design.evaluate`: metrics of a given mechanism (e.g. a loaded design);
- :mod:`~nseca.design.scale`: force-scaled designs (S·F_PE), the largest scale the
  hardware matches;
- :mod:`~nseca.design.batch`: every muscle of a model, one row each.
"""

from nseca.design.batch import DesignRow, design_rows
from nseca.design.bounds import DEFAULT_CAPACITY, DesignBounds, parse_envelope
from nseca.design.evaluate import evaluate_design
from nseca.design.metrics import FitMetrics, evaluate_fit, mechanism_force
from nseca.design.motion import MotionSweep, sweep_muscle
from nseca.design.optimize import check_reachable, design_all, fit_mechanism, optimize_design
from nseca.design.orthogonal import (
    L9_ARRAY,
    TABLE1_C,
    TABLE1_LEVELS,
    L9Group,
    L9Result,
    l9_mechanisms,
    l9_test,
)
from nseca.design.ranges import (
    FALLBACK_PASSIVE_FORCE,
    FitRange,
    default_fit_range,
    fallback_extension,
    parse_range,
)
from nseca.design.result import DesignResult, load_design, load_mechanism
from nseca.design.scale import auto_force_scale
from nseca.design.target import TARGETS, passive_force, rest_length
from nseca.design.tradeoff import DEFAULT_SIZES, TradeoffResult, TradeoffRow, size_tradeoff

__all__ = [
    "DEFAULT_CAPACITY",
    "DEFAULT_SIZES",
    "FALLBACK_PASSIVE_FORCE",
    "L9_ARRAY",
    "TABLE1_C",
    "TABLE1_LEVELS",
    "TARGETS",
    "DesignBounds",
    "DesignResult",
    "DesignRow",
    "FitMetrics",
    "FitRange",
    "L9Group",
    "L9Result",
    "MotionSweep",
    "TradeoffResult",
    "TradeoffRow",
    "auto_force_scale",
    "check_reachable",
    "default_fit_range",
    "design_all",
    "design_rows",
    "evaluate_design",
    "evaluate_fit",
    "fallback_extension",
    "fit_mechanism",
    "l9_mechanisms",
    "l9_test",
    "load_design",
    "load_mechanism",
    "mechanism_force",
    "optimize_design",
    "parse_envelope",
    "parse_range",
    "passive_force",
    "rest_length",
    "size_tradeoff",
    "sweep_muscle",
]
