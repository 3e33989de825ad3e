"""One declaration per compiled vector: the named slots of a flat float64 array.

The compiled (numba) kernels pass their data as flat float64 arrays — a plant state, a
parameter vector, a sensor sample, a controller's memory and outputs. A :class:`Layout`
declares such a vector once, by name, and everything else is generated from it:

    PLANT_STATE = Layout("PlantState", ["theta", "omega", "current", ...])
    Y = PLANT_STATE.index           # a namedtuple of ints: Y.theta == 0, Y.omega == 1, ...

    @nb.njit(cache=True)
    def speed(y):
        return y[Y.omega]           # a global namedtuple of ints is a compile-time constant

* ``index`` — the namedtuple of slot offsets, one field per declared field (for a block:
  its first slot), usable inside numba kernels (folded to constants at compile time);
* ``names`` — every slot's name (``"x"``, ``"table[3]"``, ``"pid.kp"`` for nested blocks),
  ``fields`` — the declared fields, ``size`` — the vector's length;
* :meth:`Layout.pack` — a vector from a dict or a dataclass, refusing missing and extra
  names; :meth:`Layout.unpack` — the dict back.

A field is ``"name"`` (one slot), ``("name", n)`` (n slots: a table), ``("name", layout)``
(a nested block: a controller's PID state inside the force controller's state; its
kernels get the block's offset, ``s[S.force_pid + PIDS.integral]``), or a ``Layout``
itself, whose fields are spliced in without a prefix (a controller's outputs start with
the :data:`nseca.interface.COMMAND` fields). :meth:`Layout.extend` is the same splice
with the base first.

numba freezes a global's value when it compiles a kernel, and its on-disk cache is keyed
on the kernel's own source file: a layout edited in another module leaves stale cached
kernels behind (delete the ``*.nbi``/``*.nbc`` files, docs/architecture.md,
"Compiled kernels").
"""

from __future__ import annotations

import dataclasses
import keyword
from collections import namedtuple
from collections.abc import Mapping, Sequence
from typing import Any, Union

import numpy as np

from nseca.errors import ParameterError

#: A field of a layout: a name, (name, slots), (name, nested layout), or a layout to splice.
Field = Union[str, tuple[str, int], tuple[str, "Layout"], "Layout"]


def _check_name(owner: str, name: Any) -> str:
    if not (isinstance(name, str) and name.isidentifier() and not keyword.iskeyword(name)
            and not name.startswith("_")):
        raise ParameterError("field", name, "an identifier not starting with '_'", owner=owner)
    return name


class Layout:
    """The named slots of a flat float64 vector (module docstring).

    Parameters
    ----------
    name:
        the vector's name (an identifier: also the name of the ``index`` namedtuple).
    fields:
        the fields in order: ``"name"``, ``("name", n)``, ``("name", layout)`` or a
        ``Layout`` to splice in.
    """

    def __init__(self, name: str, fields: Sequence[Field]) -> None:
        _check_name("Layout", name)
        self.name = name
        # (field, offset, slots, nested layout or None)
        entries: list[tuple[str, int, int, Layout | None]] = []
        splices: dict[str, int] = {}
        offset = 0
        for f in fields:
            if isinstance(f, Layout):
                splices[f.name] = offset
                for sub, off in f._splices.items():
                    splices.setdefault(sub, offset + off)
                entries.extend((n, offset + o, s, lay) for n, o, s, lay in f._entries)
                offset += f.size
                continue
            if isinstance(f, str):
                entries.append((_check_name(name, f), offset, 1, None))
                offset += 1
                continue
            if not (isinstance(f, tuple) and len(f) == 2):
                raise ParameterError("field", f, "a name, (name, slots), (name, layout) or a "
                                     "Layout", owner=name)
            fname, spec = _check_name(name, f[0]), f[1]
            if isinstance(spec, Layout):
                entries.append((fname, offset, spec.size, spec))
                offset += spec.size
            elif isinstance(spec, (int, np.integer)) and not isinstance(spec, bool) and spec >= 1:
                entries.append((fname, offset, int(spec), None))
                offset += int(spec)
            else:
                raise ParameterError(f"{fname} slots", spec, "an integer ≥ 1 or a Layout",
                                     owner=name)
        seen: set[str] = set()
        for fname, *_ in entries:
            if fname in seen:
                raise ParameterError("field", fname, "declared once", owner=name)
            seen.add(fname)
        self._entries = tuple(entries)
        self._by_name = {e[0]: e for e in entries}
        self._splices = splices
        self.size = offset
        self.fields: tuple[str, ...] = tuple(e[0] for e in entries)
        self.index = namedtuple(name, self.fields)(*(e[1] for e in entries))
        names: list[str] = []
        for fname, _off, slots, lay in entries:
            if lay is not None:
                names.extend(f"{fname}.{n}" for n in lay.names)
            elif slots == 1:
                names.append(fname)
            else:
                names.extend(f"{fname}[{i}]" for i in range(slots))
        self.names: tuple[str, ...] = tuple(names)

    # -- structure ------------------------------------------------------------------

    def __len__(self) -> int:
        return self.size

    def __repr__(self) -> str:
        return f"Layout({self.name!r}, {list(self.fields)!r})"

    def extend(self, name: str, fields: Sequence[Field]) -> Layout:
        """A new layout: this one's fields first, then ``fields``."""
        return Layout(name, [self, *fields])

    def _entry(self, field: str) -> tuple[str, int, int, Layout | None]:
        try:
            return self._by_name[field]
        except KeyError:
            raise ParameterError("field", field, f"one of {list(self.fields)}",
                                 owner=self.name) from None

    def offset(self, name: str) -> int:
        """Slot of a field (a block's first slot) or of a slot name from :attr:`names`
        (``"pid.kp"``, ``"table[3]"``)."""
        if name in self._by_name:
            return self._by_name[name][1]
        head, dot, rest = name.partition(".")
        if dot:
            _f, off, _s, lay = self._entry(head)
            if lay is None:
                raise ParameterError("field", name, f"{head!r} is not a nested block",
                                     owner=self.name)
            return off + lay.offset(rest)
        if name.endswith("]") and "[" in name:
            head, _, i = name[:-1].partition("[")
            _f, off, slots, lay = self._entry(head)
            if lay is None and i.isdigit() and int(i) < slots:
                return off + int(i)
        raise ParameterError("slot", name, f"one of {list(self.names)}", owner=self.name)

    def slots(self, field: str) -> slice:
        """The slice of ``field`` in the vector."""
        _f, off, slots, _lay = self._entry(field)
        return slice(off, off + slots)

    def block(self, field: str) -> Layout:
        """The nested layout of block ``field``."""
        lay = self._entry(field)[3]
        if lay is None:
            raise ParameterError("field", field, "a nested block", owner=self.name)
        return lay

    def start_of(self, spliced: Layout) -> int:
        """First slot of a layout spliced into this one."""
        try:
            return self._splices[spliced.name]
        except KeyError:
            raise ParameterError("spliced layout", spliced.name,
                                 f"one of {sorted(self._splices)}", owner=self.name) from None

    # -- vectors --------------------------------------------------------------------

    def zeros(self) -> np.ndarray:
        """A zero vector of this layout."""
        return np.zeros(self.size)

    def pack(self, values: Mapping[str, Any] | Any, out: np.ndarray | None = None,
             owner: str | None = None) -> np.ndarray:
        """The vector of ``values`` — a mapping or a dataclass instance with exactly the
        layout's fields (a missing or an extra name is refused): numbers (bools as 1/0)
        for one-slot fields, arrays of the right length for tables, an array or a
        mapping/dataclass for nested blocks. Written into ``out`` if given."""
        own = owner or self.name
        if dataclasses.is_dataclass(values) and not isinstance(values, type):
            values = {f.name: getattr(values, f.name) for f in dataclasses.fields(values)}
        if not isinstance(values, Mapping):
            raise ParameterError("values", type(values).__name__, "a mapping or a dataclass",
                                 owner=own)
        missing = [f for f in self.fields if f not in values]
        extra = [k for k in values if k not in self._by_name]
        if missing or extra:
            raise ParameterError(
                "values", sorted(values), f"exactly the fields {list(self.fields)}"
                + (f" (missing {missing})" if missing else "")
                + (f" (not in the layout: {extra})" if extra else ""), owner=own)
        if out is None:
            out = np.zeros(self.size)
        elif out.shape != (self.size,):
            raise ParameterError("out", out.shape, f"shape ({self.size},)", owner=own)
        for fname, off, slots, lay in self._entries:
            v = values[fname]
            if lay is not None and (isinstance(v, Mapping) or (
                    dataclasses.is_dataclass(v) and not isinstance(v, type))):
                lay.pack(v, out=out[off:off + slots], owner=f"{own}.{fname}")
            elif lay is None and slots == 1:
                if isinstance(v, (bool, np.bool_)):
                    v = 1.0 if v else 0.0
                if not isinstance(v, (int, float, np.integer, np.floating)):
                    raise ParameterError(fname, v, "a real number", owner=own)
                out[off] = float(v)
            else:
                arr = np.asarray(v, dtype=float)
                if arr.shape != (slots,):
                    raise ParameterError(fname, arr.shape, f"{slots} values", owner=own)
                out[off:off + slots] = arr
        return out

    def unpack(self, vector: Any) -> dict[str, Any]:
        """The fields of ``vector``: floats, arrays (tables) and dicts (nested blocks)."""
        v = np.asarray(vector, dtype=float)
        if v.shape != (self.size,):
            raise ParameterError("vector", v.shape, f"shape ({self.size},)", owner=self.name)
        out: dict[str, Any] = {}
        for fname, off, slots, lay in self._entries:
            if lay is not None:
                out[fname] = lay.unpack(v[off:off + slots])
            elif slots == 1:
                out[fname] = float(v[off])
            else:
                out[fname] = v[off:off + slots].copy()
        return out

    def describe(self) -> list[tuple[str, int, int]]:
        """(field, first slot, slots) per field, in order."""
        return [(f, off, slots) for f, off, slots, _lay in self._entries]

