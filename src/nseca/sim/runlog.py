"""RunLog: the time series of one simulation (or hardware) run.

Named float columns of equal length plus a metadata dict. :meth:`RunLog.to_csv` writes
a header of ``# key: <json>`` metadata lines, one line of column names, then the rows
with every float in repr precision (shortest round-tripping form), atomically;
:meth:`RunLog.from_csv` reads it back without loss (NaN included).

Columns written by :func:`nseca.sim.engine.simulate` (one row per control tick
t_k = k·dt, k = 0..N; the command of row k is applied over [t_k, t_k+1), the last row's
command is not applied):

===========================  ==============================================================
column                       meaning [unit]
===========================  ==============================================================
t                            time [s]
cmd_current, cmd_enabled     the controller's MotorCommand [A], [1/0]
i_ref                        the driver's current reference after clamping/enable [A]
meas_spring_deflection       KSF50 reading of b − ξ [m] (what the controller saw)
meas_motor_angle             encoder θ_m [rad]
meas_motor_current           driver's current measurement [A]
meas_tension                 BSLS-1 reading [N] (NaN over range)
theta, omega                 true motor angle [rad] and speed [rad/s] (Eq. 18 sense)
current, voltage             true armature current [A], driver output voltage u_a [V]
drv_int                      driver PI integral [A·s]
xi, spring_deflection        true ξ [m] and b − ξ [m]
extension                    Δl(ξ) [m] (Eq. 14)
spring_tension               F_c(ξ) [N]: tension the spring balances (Eq. 9–12)
tension                      true cable tension F [N] ≥ 0 (at the end and the motor)
cable_stretch                e [m] (negative: slack)
x_end, v_end                 cable-end position Δl_mt [m] and velocity [m/s]
e_in                         ∫u_a·i dt [J]
w_out                        work done on the load ∫−F·v_end dt [J]
d_copper, d_motor, d_gear    ∫R i², motor friction and reducer losses [J]
d_pulley                     pulley friction + guide-rod damping losses [J]
stored                       ½Li² + ½Jω² + ½k_c e₊² + ½k(b − ξ)² + ½k_stop ξ₋² [J]
ctrl_<name>                  controller diagnostics (CompiledController.output_names)
===========================  ==============================================================
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from nseca.errors import FileFormatError, ParameterError
from nseca.io.atomic import atomic_write

MAGIC = "# nseca-runlog 1"


def _json_default(obj: Any) -> Any:
    """JSON form of metadata values json cannot write: NumPy scalars/arrays as numbers
    and lists (so they read back as numbers), result objects by ``to_dict()``, else str."""
    if isinstance(obj, (np.generic, np.ndarray)):
        return obj.tolist()
    if hasattr(obj, "to_dict"):
        return obj.to_dict()
    return str(obj)


class RunLog:
    """Named columns (1-D float arrays of equal length) and metadata."""

    def __init__(self, columns: Mapping[str, Iterable[float]],
                 meta: Mapping[str, Any] | None = None) -> None:
        cols: dict[str, np.ndarray] = {}
        n = None
        for name, values in columns.items():
            if not isinstance(name, str) or not name or any(ch in name for ch in ",\n# "):
                raise ParameterError("column", name, "a non-empty name without ',', '#', "
                                     "spaces or newlines", owner="RunLog")
            arr = np.asarray(values, dtype=float).reshape(-1)
            if n is None:
                n = arr.size
            elif arr.size != n:
                raise ParameterError(f"columns[{name!r}]", arr.size, f"length {n}",
                                     owner="RunLog")
            cols[name] = arr
        self.columns = cols
        self.meta = dict(meta or {})

    # -- access ---------------------------------------------------------------------------

    def __getitem__(self, name: str) -> np.ndarray:
        try:
            return self.columns[name]
        except KeyError:
            raise KeyError(f"RunLog has no column {name!r}; columns: {list(self.columns)}") \
                from None

    def __contains__(self, name: str) -> bool:
        return name in self.columns

    def __len__(self) -> int:
        return next(iter(self.columns.values())).size if self.columns else 0

    @property
    def names(self) -> list[str]:
        return list(self.columns)

    @property
    def t(self) -> np.ndarray:
        return self["t"]

    def energy_balance(self) -> dict[str, float]:
        """Energy balance over the run [J]: input, output, dissipation, Δstored and the
        residual input − (output + dissipation + Δstored).

        ``relative_residual`` = residual/input (the measure of docs/conventions.md,
        "Tolerances", for motor-driven runs);
        ``flow`` = |input| + |output| and ``relative_to_flow`` = residual/flow, the
        meaningful scale when the load, not the motor, supplies most of the energy
        (a moving arm back-driving the actuator: the input may then be ≈ 0)."""
        e_in = float(self["e_in"][-1] - self["e_in"][0])
        w_out = float(self["w_out"][-1] - self["w_out"][0])
        diss = sum(float(self[c][-1] - self[c][0])
                   for c in ("d_copper", "d_motor", "d_gear", "d_pulley"))
        d_stored = float(self["stored"][-1] - self["stored"][0])
        resid = e_in - (w_out + diss + d_stored)
        flow = abs(e_in) + abs(w_out)
        return {"input": e_in, "output": w_out, "dissipated": diss, "stored_change": d_stored,
                "residual": resid, "relative_residual": resid / e_in if e_in else float("nan"),
                "flow": flow, "relative_to_flow": resid / flow if flow else float("nan")}

    def to_dict(self) -> dict[str, Any]:
        """Metadata, column names and length (not the data)."""
        return {"meta": self.meta, "columns": self.names, "rows": len(self)}

    # -- CSV ------------------------------------------------------------------------------

    def to_csv(self, path: str | os.PathLike[str]) -> None:
        """Write atomically: ``# nseca-runlog 1``, ``# key: json`` lines, names, rows."""
        names = self.names
        data = np.column_stack([self.columns[n] for n in names]) if names else np.zeros((0, 0))
        for key in self.meta:  # checked before the file is touched
            if not isinstance(key, str) or not key or ": " in key or any(
                    ch in key for ch in "\r\n"):
                raise ParameterError("meta key", key, "a non-empty str without ': ' or "
                                     "line breaks", owner="RunLog.to_csv")
        with atomic_write(path) as fh:
            fh.write(MAGIC + "\n")
            for key, value in self.meta.items():
                fh.write(f"# {key}: {json.dumps(value, allow_nan=True, default=_json_default)}\n")
            fh.write(",".join(names) + "\n")
            for row in data.tolist():
                fh.write(",".join(map(repr, row)) + "\n")

    @classmethod
    def from_csv(cls, path: str | os.PathLike[str]) -> RunLog:
        """Read a file written by :meth:`to_csv`."""
        p = Path(path)
        try:
            text = p.read_text(encoding="utf-8")
        except OSError as exc:
            raise FileFormatError(p, "<file>", str(exc)) from exc
        lines = text.splitlines()
        if not lines or lines[0] != MAGIC:
            raise FileFormatError(p, "line 1", f"expected {MAGIC!r}")
        meta: dict[str, Any] = {}
        i = 1
        while i < len(lines) and lines[i].startswith("# "):
            key, sep, value = lines[i][2:].partition(": ")
            if not sep:
                raise FileFormatError(p, f"line {i + 1}", "expected '# key: json'")
            try:
                meta[key] = json.loads(value)
            except json.JSONDecodeError as exc:
                raise FileFormatError(p, f"line {i + 1} ({key})", f"bad JSON: {exc}") from exc
            i += 1
        if i >= len(lines):
            raise FileFormatError(p, "header", "missing the column-name line")
        names = lines[i].split(",") if lines[i] else []
        rows = []
        for j, line in enumerate(lines[i + 1:], start=i + 2):
            parts = line.split(",")
            if len(parts) != len(names):
                raise FileFormatError(p, f"line {j}", f"{len(parts)} values for "
                                      f"{len(names)} columns")
            try:
                rows.append([float(x) for x in parts])
            except ValueError as exc:
                raise FileFormatError(p, f"line {j}", f"non-numeric value: {exc}") from exc
        data = np.array(rows, dtype=float).reshape(len(rows), len(names))
        return cls({n: data[:, k] for k, n in enumerate(names)}, meta)
