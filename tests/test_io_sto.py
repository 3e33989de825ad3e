"""OpenSim .sto/.mot reading and writing (nseca.io.sto).

References: OpenSim's own files in tests/data/opensim (read by us and by OpenSim's
Storage class) and OpenSim 4.6 reading the files we write.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from nseca.errors import FileFormatError, ParameterError
from nseca.io.sto import read_sto, write_sto
from shared_data import OPENSIM_DATA

DATA = OPENSIM_DATA
REF_ACT = DATA / "std_Thelen2003Muscle_arm26_StaticOptimization_activation.sto"
IK_MOT = DATA / "arm26_InverseKinematics.mot"


pytestmark = pytest.mark.usefixtures("opensim_quiet")


def test_reads_opensim_static_optimization_file_like_opensim(data_dir):
    import opensim as osim  # the [test] extra installs it
    table = read_sto(REF_ACT)
    assert table.name == "Static Optimization"
    assert table.header["version"] == "1"
    assert table.in_degrees is False
    assert table.columns == ("time", "TRIlong", "TRIlat", "TRImed", "BIClong", "BICshort", "BRA")
    assert table.data.shape == (121, 7)
    # Independent reference: OpenSim's own Storage reader on the same file. Both parse the
    # same decimal text, so they agree to double rounding (1e-15 relative).
    sto = osim.Storage(str(REF_ACT))
    assert sto.getSize() == 121
    col = osim.ArrayDouble()
    sto.getDataColumn("BIClong", col)
    ref = np.array([col.get(i) for i in range(col.getSize())])
    np.testing.assert_allclose(table.column("BIClong"), ref, rtol=1e-15, atol=0)
    t = osim.ArrayDouble()
    sto.getTimeColumn(t)
    np.testing.assert_allclose(table.time, [t.get(i) for i in range(t.getSize())],
                               rtol=0, atol=1e-15)


def test_reads_simm_motion_header(data_dir):
    table = read_sto(IK_MOT)
    assert table.name == "inverse kinematics"
    assert table.in_degrees is None  # the file does not say
    assert table.data.shape == (121, 12)
    assert "datarows 121" in table.comments
    assert table.time[0] == 0.0 and table.time[-1] == pytest.approx(1.0, abs=1e-12)


def test_written_file_is_read_by_opensim(tmp_path):
    import opensim as osim  # the [test] extra installs it
    t = np.linspace(0, 1, 11)
    data = np.column_stack([t, np.sin(t), 90 * t])
    path = write_sto(tmp_path / "m.mot", ["time", "a", "r_elbow_flex"], data,
                     name="test motion", in_degrees=True, comments=["a comment line"])
    sto = osim.Storage(str(path))
    assert sto.isInDegrees()
    assert sto.getSize() == 11
    col = osim.ArrayDouble()
    sto.getDataColumn("r_elbow_flex", col)
    # 17 significant digits round-trip doubles exactly.
    np.testing.assert_array_equal([col.get(i) for i in range(11)], 90 * t)
    back = read_sto(path)
    assert back.in_degrees is True and back.comments == ("a comment line",)
    np.testing.assert_array_equal(back.data, data)


@settings(deadline=None, max_examples=25)
@given(arrays(np.float64, st.tuples(st.integers(1, 12), st.integers(1, 4)),
              elements=st.floats(-1e6, 1e6, allow_nan=False, allow_infinity=False)),
       st.booleans())
def test_round_trip_is_exact(tmp_path_factory, values, in_degrees):
    n, m = values.shape
    data = np.column_stack([np.arange(n, dtype=float) * 0.01, values])
    cols = ["time"] + [f"/forceset/m{i}/activation" for i in range(m)]
    path = tmp_path_factory.mktemp("sto") / "x.sto"
    write_sto(path, cols, data, in_degrees=in_degrees)
    back = read_sto(path)
    assert back.columns == tuple(cols)
    assert back.in_degrees is in_degrees
    assert int(back.header["nRows"]) == n and int(back.header["nColumns"]) == m + 1
    np.testing.assert_array_equal(back.data, data)  # %.17g is exact for doubles


GOOD = "name\nversion=1\nnRows=2\nnColumns=3\ninDegrees=no\nendheader\ntime\ta\tb\n0 1 2\n1 3 4\n"


@pytest.mark.parametrize(
    ("text", "element", "problem"),
    [
        (GOOD.replace("endheader\n", ""), "endheader", "no 'endheader'"),
        (GOOD.replace("nRows=2", "nRows=3"), "header nRows", "says 3 rows but the file has 2"),
        (GOOD.replace("nColumns=3", "nColumns=4"), "header nColumns", "says 4 columns"),
        (GOOD.replace("nRows=2", "nRows=two"), "line 3: header nRows", "'two' is not an integer"),
        (GOOD.replace("version=1", "version=x"), "line 2: header version", "not an integer"),
        (GOOD.replace("inDegrees=no", "inDegrees=maybe"), "line 5: header inDegrees",
         "'maybe' is not yes/no"),
        (GOOD.replace("0 1 2", "0 1 x"), "line 8, column 'b'", "'x' is not a number"),
        (GOOD.replace("1 3 4", "1 3"), "line 9", "2 values but 3 column labels"),
        (GOOD.replace("time\ta\tb", "time\ta\ta"), "line 7: column labels",
         "duplicate labels ['a']"),
        (GOOD.replace("time\ta\tb", "t\ta\tb"), "line 7: column labels", "expected 'time'"),
        (GOOD.split("time\t")[0], "line 7", "no column labels"),
        (GOOD.replace("0 1 2\n1 3 4\n", ""), "data", "no data rows"),
        ("", "endheader", "not an OpenSim storage file"),
    ],
)
def test_malformed_files_name_file_and_element(tmp_path, text, element, problem):
    path = tmp_path / "bad.sto"
    path.write_text(text)
    with pytest.raises(FileFormatError) as exc:
        read_sto(path)
    msg = str(exc.value)
    assert str(path) in msg
    assert exc.value.element == element
    assert problem in msg


def test_good_text_reads(tmp_path):
    path = tmp_path / "ok.sto"
    path.write_text(GOOD)
    t = read_sto(path)
    np.testing.assert_array_equal(t.data, [[0, 1, 2], [1, 3, 4]])
    assert t.labels == ("a", "b")
    with pytest.raises(FileFormatError, match=r"column 'c'.*not present"):
        t.column("c")


def test_missing_and_binary_files(tmp_path):
    with pytest.raises(FileFormatError, match="does not exist"):
        read_sto(tmp_path / "none.sto")
    p = tmp_path / "bin.sto"
    p.write_bytes(b"\xff\xfe\x00\x81")
    with pytest.raises(FileFormatError, match="not UTF-8"):
        read_sto(p)


@pytest.mark.parametrize(
    ("cols", "data", "field"),
    [
        (["t", "a"], np.zeros((2, 2)), "columns"),
        (["time", "a b"], np.zeros((2, 2)), "columns"),
        (["time", "a"], np.zeros((2, 3)), "data"),
        (["time", "a"], np.array([[0.0, np.nan]]), "data[0, 'a']"),
    ],
)
def test_write_rejects_bad_input(tmp_path, cols, data, field):
    target = tmp_path / "w.sto"
    with pytest.raises(ParameterError) as exc:
        write_sto(target, cols, data)
    assert exc.value.field == field
    assert f"write_sto.{field}" in str(exc.value)
    assert not target.exists()
