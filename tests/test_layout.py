"""nseca.layout: one declaration per compiled vector (indices, names, size, pack/unpack,
nested and spliced layouts), and the index namedtuple inside a numba kernel."""

from __future__ import annotations

from dataclasses import dataclass

import numba as nb
import numpy as np
import pytest

from nseca.errors import ParameterError
from nseca.layout import Layout

PID = Layout("Pid", ["kp", "ki", "kd"])
HEAD = Layout("Head", ["current", "enabled"])
CTRL = Layout("Ctrl", ["dt", ("inner", PID), ("outer", PID), ("table", 3), "gain"])
OUT = HEAD.extend("Out", ["force_est", "fault"])
C = CTRL.index
P = PID.index  # kernels see the index namedtuples, not the Layout objects


def test_indices_names_size():
    assert PID.index == (0, 1, 2) and PID.index.kd == 2
    assert PID.size == len(PID) == 3 and PID.fields == ("kp", "ki", "kd")
    assert C.dt == 0 and C.inner == 1 and C.outer == 4 and C.table == 7 and C.gain == 10
    assert CTRL.size == 11
    assert CTRL.names == ("dt", "inner.kp", "inner.ki", "inner.kd", "outer.kp", "outer.ki",
                          "outer.kd", "table[0]", "table[1]", "table[2]", "gain")
    assert type(CTRL.index).__name__ == "Ctrl"


def test_nested_offsets():
    # a composed controller reaches a block's slot by the block's offset + the block's index
    assert C.outer + PID.index.ki == CTRL.offset("outer.ki") == 5
    assert CTRL.offset("table[2]") == 9 and CTRL.offset("gain") == 10
    assert CTRL.slots("outer") == slice(4, 7) and CTRL.block("inner") is PID
    deep = Layout("Deep", ["x", ("ctrl", CTRL)])
    assert deep.offset("ctrl.outer.kd") == 1 + 6
    with pytest.raises(ParameterError):
        CTRL.offset("gain.kp")
    with pytest.raises(ParameterError):
        CTRL.offset("table[3]")
    with pytest.raises(ParameterError):
        CTRL.block("dt")


def test_splice_and_extend():
    assert OUT.fields == ("current", "enabled", "force_est", "fault")
    assert OUT.index.force_est == 2 and OUT.start_of(HEAD) == 0
    meas = Layout("Meas", ["t", PID])
    assert meas.index.kp == 1 and meas.start_of(PID) == 1 and meas.size == 4
    twice = Layout("Twice", [meas, ("again", meas)])
    assert twice.start_of(PID) == 1 and twice.index.again == 4


def test_pack_unpack_roundtrip():
    v = CTRL.pack({"dt": 1e-3, "inner": {"kp": 1.0, "ki": 2.0, "kd": 3.0},
                   "outer": np.array([4.0, 5.0, 6.0]), "table": [7.0, 8.0, 9.0], "gain": True})
    assert v.tolist() == [1e-3, 1, 2, 3, 4, 5, 6, 7, 8, 9, 1.0]
    u = CTRL.unpack(v)
    assert u["inner"] == {"kp": 1.0, "ki": 2.0, "kd": 3.0} and u["gain"] == 1.0
    np.testing.assert_array_equal(u["table"], [7, 8, 9])
    assert np.array_equal(CTRL.pack(u), v)
    out = np.zeros(CTRL.size + 2)
    CTRL.pack(u, out=out[1:-1])
    assert np.array_equal(out[1:-1], v)


def test_pack_from_a_dataclass():
    @dataclass
    class Gains:
        kp: float
        ki: float
        kd: float

    assert PID.pack(Gains(1.0, 0.5, 0.0)).tolist() == [1.0, 0.5, 0.0]


def test_pack_refuses_missing_and_extra_names():
    with pytest.raises(ParameterError, match=r"missing \['kd'\]"):
        PID.pack({"kp": 1.0, "ki": 2.0})
    with pytest.raises(ParameterError, match=r"not in the layout: \['kx'\]"):
        PID.pack({"kp": 1.0, "ki": 2.0, "kd": 0.0, "kx": 1.0})
    with pytest.raises(ParameterError, match="missing"):  # inside a nested block too
        CTRL.pack({"dt": 1.0, "inner": {"kp": 1.0}, "outer": np.zeros(3),
                   "table": np.zeros(3), "gain": 0.0})
    with pytest.raises(ParameterError, match="3 values"):
        CTRL.pack({"dt": 1.0, "inner": np.zeros(3), "outer": np.zeros(3),
                   "table": np.zeros(2), "gain": 0.0})
    with pytest.raises(ParameterError, match="real number"):
        PID.pack({"kp": "1", "ki": 2.0, "kd": 0.0})


def test_bad_declarations_are_refused():
    with pytest.raises(ParameterError, match="declared once"):
        Layout("Dup", ["a", "a"])
    with pytest.raises(ParameterError, match="declared once"):
        Layout("Dup2", ["kp", PID])
    for bad in ("1x", "_x", "class", "a-b"):
        with pytest.raises(ParameterError):
            Layout("Bad", [bad])
    with pytest.raises(ParameterError):
        Layout("Bad", [("t", 0)])
    with pytest.raises(ParameterError):
        Layout("Bad", [("t", True)])


@nb.njit(cache=False)
def _kernel(s, p):
    # offsets from the namedtuple are compile-time constants inside the kernel
    return s[C.outer + P.ki] + p[C.gain] * len(P)


def test_index_is_usable_inside_numba():
    s = np.arange(CTRL.size, dtype=float)
    assert _kernel(s, s) == 5.0 + 10.0 * 3
