"""OpenSim storage files: ``.sto`` and ``.mot`` (reading and writing).

The format (OpenSim ``Storage`` and ``TimeSeriesTable``): an optional first line with the
table's name, header lines (``key=value`` pairs such as ``version=1``, ``nRows=121``,
``nColumns=7``, ``inDegrees=no``, plus free text), a line ``endheader``, one line of
tab-separated column labels (the first is ``time``), then one row of numbers per line.
``nColumns`` counts the time column. Angles are in degrees when ``inDegrees=yes``.

:func:`read_sto` checks all of it and raises :class:`~nseca.errors.FileFormatError`
naming the file and the line or element that is wrong; :func:`write_sto` writes a file
OpenSim 4.6 reads (atomically, see :mod:`nseca.io.atomic`).
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from nseca.errors import FileFormatError, ParameterError
from nseca.io.atomic import atomic_write

__all__ = ["StoTable", "read_sto", "write_sto"]

_TRUE = {"yes", "true", "1"}
_FALSE = {"no", "false", "0"}
_INT_KEYS = ("nRows", "nColumns", "datarows", "datacolumns")


@dataclass(frozen=True)
class StoTable:
    """The contents of a ``.sto``/``.mot`` file.

    Attributes:
        name: the table's name (first line), ``""`` when the file has none.
        header: every ``key=value`` header entry, as strings (``version``, ``nRows`` …).
        columns: column labels, the first one being the time column.
        data: ``(n_rows, n_columns)`` float array; column 0 is time [s].
        in_degrees: ``True``/``False`` from ``inDegrees``; ``None`` when the header omits it.
        comments: free-text header lines.
        path: where the table was read from (``None`` if built in memory).
    """

    name: str
    header: Mapping[str, str]
    columns: tuple[str, ...]
    data: np.ndarray
    in_degrees: bool | None = None
    comments: tuple[str, ...] = ()
    path: str | None = field(default=None, compare=False)

    def __post_init__(self) -> None:
        data = np.array(self.data, dtype=float)
        if data.ndim != 2 or data.shape[1] != len(self.columns):
            raise ParameterError("data", data.shape, f"(n_rows, {len(self.columns)})",
                                 owner="StoTable")
        data.setflags(write=False)
        object.__setattr__(self, "data", data)
        object.__setattr__(self, "columns", tuple(self.columns))
        object.__setattr__(self, "header", dict(self.header))

    @property
    def time(self) -> np.ndarray:
        """The time column [s]."""
        return self.data[:, 0]

    @property
    def labels(self) -> tuple[str, ...]:
        """Column labels without the time column."""
        return self.columns[1:]

    def column(self, label: str) -> np.ndarray:
        """One column by label; a missing label raises naming the file and the labels."""
        try:
            return self.data[:, self.columns.index(label)]
        except ValueError:
            raise FileFormatError(self.path or "<table>", f"column {label!r}",
                                  f"not present; columns are {list(self.columns)}") from None

    def to_dict(self) -> dict:
        """Header, labels and columns as plain values (for JSON)."""
        return {"name": self.name, "header": dict(self.header), "in_degrees": self.in_degrees,
                "columns": {c: self.data[:, i] for i, c in enumerate(self.columns)}}


def _parse_bool(path: str, lineno: int, key: str, value: str) -> bool:
    v = value.strip().lower()
    if v in _TRUE:
        return True
    if v in _FALSE:
        return False
    raise FileFormatError(path, f"line {lineno}: header {key}",
                          f"{value!r} is not yes/no")


def read_sto(path: str | os.PathLike[str]) -> StoTable:
    """Read an OpenSim ``.sto``/``.mot`` file (Storage version 1 or TimeSeriesTable).

    Checks: an ``endheader`` line; integer ``nRows``/``nColumns``/``version`` and a yes/no
    ``inDegrees``; column labels present, unique, first is ``time``; every row has as many
    numbers as there are labels; ``nRows`` and ``nColumns`` (when given) match the data.
    Raises :class:`FileFormatError` naming the file and the line/element otherwise.
    """
    p = str(path)
    try:
        text = Path(path).read_text(encoding="utf-8", errors="strict")
    except FileNotFoundError:
        raise FileFormatError(p, "file", "does not exist") from None
    except UnicodeDecodeError as exc:
        raise FileFormatError(p, "file", f"is not UTF-8/ASCII text ({exc.reason})") from None
    except OSError as exc:
        raise FileFormatError(p, "file", f"cannot be read ({exc.strerror})") from None
    lines = text.splitlines()

    end = next((i for i, ln in enumerate(lines) if ln.strip().lower() == "endheader"), None)
    if end is None:
        raise FileFormatError(p, "endheader", "no 'endheader' line: not an OpenSim storage file")

    name = ""
    header: dict[str, str] = {}
    comments: list[str] = []
    in_degrees: bool | None = None
    for i, raw in enumerate(lines[:end]):
        ln = raw.strip()
        lineno = i + 1
        if not ln:
            continue
        if "=" in ln and " " not in ln.split("=", 1)[0].strip():
            key, value = (s.strip() for s in ln.split("=", 1))
            header[key] = value
            if key in ("nRows", "nColumns", "version"):
                try:
                    int(value)
                except ValueError:
                    raise FileFormatError(p, f"line {lineno}: header {key}",
                                          f"{value!r} is not an integer") from None
            elif key == "inDegrees":
                in_degrees = _parse_bool(p, lineno, key, value)
        elif i == 0:
            name = ln
        else:
            comments.append(ln)
            words = ln.split()
            if len(words) == 2 and words[0] in _INT_KEYS:  # SIMM header: "datarows 121"
                try:
                    int(words[1])
                except ValueError:
                    raise FileFormatError(p, f"line {lineno}: header {words[0]}",
                                          f"{words[1]!r} is not an integer") from None

    label_idx = next((i for i in range(end + 1, len(lines)) if lines[i].strip()), None)
    if label_idx is None:
        raise FileFormatError(p, f"line {end + 2}", "no column labels after 'endheader'")
    label_line = lines[label_idx].strip()
    columns = [c.strip() for c in label_line.split("\t")] if "\t" in label_line \
        else label_line.split()
    lineno = label_idx + 1
    if any(not c for c in columns):
        raise FileFormatError(p, f"line {lineno}: column labels", "an empty label")
    if columns[0].lower() != "time":
        raise FileFormatError(p, f"line {lineno}: column labels",
                              f"first label is {columns[0]!r}, expected 'time'")
    dup = sorted({c for c in columns if columns.count(c) > 1})
    if dup:
        raise FileFormatError(p, f"line {lineno}: column labels", f"duplicate labels {dup}")
    ncol = len(columns)

    rows: list[list[float]] = []
    for i in range(label_idx + 1, len(lines)):
        ln = lines[i].strip()
        if not ln:
            continue
        tokens = ln.split()
        if len(tokens) != ncol:
            raise FileFormatError(p, f"line {i + 1}",
                                  f"{len(tokens)} values but {ncol} column labels")
        try:
            rows.append([float(t) for t in tokens])
        except ValueError:
            j = next(j for j, t in enumerate(tokens) if not _is_float(t))
            raise FileFormatError(p, f"line {i + 1}, column {columns[j]!r}",
                                  f"{tokens[j]!r} is not a number") from None
    if not rows:
        raise FileFormatError(p, "data", "no data rows after the column labels")
    data = np.array(rows, dtype=float)

    if "nRows" in header and int(header["nRows"]) != len(rows):
        raise FileFormatError(p, "header nRows",
                              f"says {header['nRows']} rows but the file has {len(rows)}")
    if "nColumns" in header and int(header["nColumns"]) != ncol:
        raise FileFormatError(p, "header nColumns",
                              f"says {header['nColumns']} columns but there are {ncol} labels")
    return StoTable(name=name, header=header, columns=tuple(columns), data=data,
                    in_degrees=in_degrees, comments=tuple(comments), path=p)


def _is_float(token: str) -> bool:
    try:
        float(token)
    except ValueError:
        return False
    return True


def write_sto(path: str | os.PathLike[str], columns: Sequence[str], data: np.ndarray, *,
              name: str = "nseca", in_degrees: bool = False,
              comments: Sequence[str] = (), precision: int = 17) -> Path:
    """Write a Storage (version 1) ``.sto``/``.mot`` file, atomically.

    ``columns`` are the labels, the first being ``time``; ``data`` is
    ``(n_rows, len(columns))``. Values must be finite (OpenSim cannot read NaN back
    reliably). ``precision`` is the number of significant digits. Returns the path.
    """
    cols = [str(c) for c in columns]
    arr = np.asarray(data, dtype=float)
    if not cols or cols[0] != "time":
        raise ParameterError("columns", cols[:1], "a list starting with 'time'", owner="write_sto")
    if any((not c) or any(ch.isspace() for ch in c) for c in cols):
        raise ParameterError("columns", cols, "non-empty labels without whitespace",
                             owner="write_sto")
    if arr.ndim != 2 or arr.shape[1] != len(cols) or arr.shape[0] == 0:
        raise ParameterError("data", arr.shape, f"(n_rows >= 1, {len(cols)})", owner="write_sto")
    if not np.all(np.isfinite(arr)):
        r, c = np.argwhere(~np.isfinite(arr))[0]
        raise ParameterError(f"data[{r}, {cols[c]!r}]", float(arr[r, c]), "finite",
                             owner="write_sto")
    if any(ln.strip().lower() == "endheader" or "\n" in ln for ln in comments) \
            or "\n" in name:
        raise ParameterError("comments", list(comments), "single lines other than 'endheader'",
                             owner="write_sto")
    if not isinstance(precision, int) or not 6 <= precision <= 20:
        raise ParameterError("precision", precision, "an integer in [6, 20]", owner="write_sto")
    fmt = f"%.{precision}g"
    with atomic_write(path) as fh:
        fh.write(f"{name}\nversion=1\nnRows={arr.shape[0]}\nnColumns={arr.shape[1]}\n")
        fh.write(f"inDegrees={'yes' if in_degrees else 'no'}\n")
        for ln in comments:
            fh.write(f"{ln}\n")
        fh.write("endheader\n")
        fh.write("\t".join(cols) + "\n")
        np.savetxt(fh, arr, fmt=fmt, delimiter="\t")
    return Path(path)

