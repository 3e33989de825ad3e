"""The command line never loses a user's file and checks everything before it works.

Each case runs the real ``nseca`` console script in a subprocess, in a folder holding a
user's files and an earlier report, and asserts: the exit status (2 for a refused input,
130 for Ctrl-C), exactly one line on stderr naming the flag or file field, no traceback,
and every file in the folder byte-identical afterwards (nothing written, nothing left).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from nseca.errors import ParameterError
from nseca.io.outguard import (
    MARKER,
    OutputLockedError,
    check_output,
    is_nseca_dir,
    is_nseca_file,
    output_lock,
)
from nseca.muscle.osim import BUILTIN_MODELS

NSECA = str(Path(sys.executable).with_name("nseca"))


def snapshot(root: Path) -> dict[str, bytes]:
    """Every file and folder under ``root`` (hidden ones too), with its bytes."""
    out: dict[str, bytes] = {}
    for p in sorted(root.rglob("*")):
        out[str(p.relative_to(root))] = p.read_bytes() if p.is_file() else b"<dir>"
    return out


@pytest.fixture
def home(tmp_path) -> Path:
    """A user's folder: a text file, a folder of documents, an earlier nseca report."""
    root = tmp_path / "work"
    (root / "mydocs").mkdir(parents=True)
    (root / "mydocs" / "thesis.txt").write_text("three years of work\n")
    (root / "afile.txt").write_text("keep me\n")
    rep = root / "good-report"
    rep.mkdir()
    (rep / MARKER).write_text("nseca\n")
    (rep / "summary.json").write_text('{\n  "nseca_version": "0.1.0"\n}\n')
    (root / "truncated.osim").write_text("<?xml version='1.0'?>\n<OpenSimDocument><Model>")
    (root / "bad.toml").write_text("[motor]\ntorque_constant = -1.0\n")
    model = BUILTIN_MODELS["arm26"].read_text()
    i = model.index("<max_isometric_force>")
    j = model.index("</max_isometric_force>", i)
    (root / "strong.osim").write_text(model[:i] + "<max_isometric_force>1e308" + model[j:])
    with open(root / "huge.osim", "wb") as fh:  # sparse: 300 MB without writing them
        fh.write(b"<!--")
        fh.truncate(300 * 2**20)
    rows = "command,measured\n" + "5.0,4.0\n" * 4
    (root / "same.csv").write_text(rows)
    (root / "huge.csv").write_text("command,measured\n2,1.9\n5,4.6\n10,9\n20,18\n1e300,1e300\n")
    return root


def run(args: list[str], cwd: Path, **env: str) -> subprocess.CompletedProcess:
    """Run ``nseca ARGS`` in ``cwd``; HOME (and so caches) lives beside the user's folder."""
    e = dict(os.environ, HOME=str(cwd.parent / "userhome"))
    e.update(env)
    return subprocess.run([NSECA, *args], cwd=cwd, env=e, capture_output=True, text=True,
                          timeout=300, stdin=subprocess.DEVNULL)


def assert_refused(proc: subprocess.CompletedProcess, *needles: str) -> None:
    lines = proc.stderr.splitlines()
    assert proc.returncode == 2, proc.stderr
    assert len(lines) == 1, proc.stderr
    assert "Traceback" not in proc.stderr
    for n in needles:
        assert n in lines[0], lines[0]


REFUSED = [
    (["reproduce", "--out", "afile.txt"], ("--out", "afile.txt", "existing file")),
    (["reproduce", "--out", "mydocs"], ("--out", "mydocs", "--force")),
    (["reproduce", "--out", "mydocs", "--force", "--seed", "-1"], ("--seed", "-1")),
    (["reproduce", "--out", "."], ("--out", "current directory")),
    (["reproduce", "--out", ".."], ("--out", "never an output")),
    (["reproduce", "--out", "/"], ("--out", "never an output")),
    (["reproduce", "--out", "good-report", "--seed", "-1"], ("--seed", "-1", "[0,")),
    (["reproduce", "--out", "good-report", "--muscle", "Nope"], ("--muscle", "'Nope'")),
    (["reproduce", "--out", "good-report", "--osim", "truncated.osim"], ("truncated.osim",)),
    (["reproduce", "--out", "good-report", "--profile", "bad.toml"],
     ("bad.toml", "torque_constant")),
    (["reproduce", "--out", "good-report", "--muscle", "Nope"], ("--muscle", "'Nope'")),
    (["simulate", "--seed", "-1"], ("--seed", "-1")),
    (["simulate", "--duration", "1e9"], ("--duration", "1e9", "600")),
    (["simulate", "--csv", "afile.txt"], ("--csv", "afile.txt")),
    (["simulate", "--csv", "mydocs"], ("--csv", "existing folder")),
    (["experiment", "step", "--plot", "mydocs"], ("--plot", "mydocs")),
    (["experiment", "step", "--seed", "-3"], ("--seed", "-3")),
    (["design", "BIClong", "--out", "afile.txt"], ("--out", "afile.txt")),
    (["design", "BIClong", "--plot", "mydocs"], ("--plot", "mydocs")),
    (["design", "BIClong", "--starts", "100000"], ("--starts", "100000", "64")),
    (["design", "BIClong", "--envelope", "k_max=-1"], ("--envelope k_max = -1",)),
    (["design", "BIClong", "--range", "abc"], ("--range", "'abc'", "LO:HI")),
    (["muscle", "Nope"], ("NAME", "'Nope'", "--osim")),
    (["muscle", "BIClong", "--plot", "mydocs/thesis.txt"], ("--plot", ".png")),
    (["activation", "--out", "afile.txt"], ("--out", ".csv")),
    (["experiment", "nope"], ("invalid choice",)),
    (["muscle", "TRIlong", "--osim", "strong.osim"], ("strong.osim", "max_isometric_force")),
    (["muscle", "BIClong", "--osim", "huge.osim"], ("huge.osim", "MiB")),
    (["design", "BIClong", "--tradeoff", "--sizes", "1000"], ("--sizes", "1000")),
    (["design", "BIClong", "--tradeoff", "--sizes", "0.03"], ("--sizes", "0.03")),
    (["identify", "friction", "same.csv"], ("same.csv", "distinct")),
    (["identify", "friction", "huge.csv"], ("huge.csv", "1e300", "line 6")),
    (["activation", "--osim", "arm26", "--duration", "0.01"], ("--duration", "0.01")),
    (["activation", "--osim", "arm26", "--from", "-500"], ("--from", "-500", "r_elbow_flex")),
    (["activation", "--osim", "arm26", "--muscle", "Nope"], ("--muscle", "'Nope'")),
]


@pytest.mark.parametrize(("args", "needles"), REFUSED, ids=[" ".join(a) for a, _ in REFUSED])
def test_refused_with_one_line_and_nothing_touched(home, args, needles):
    before = snapshot(home)
    proc = run(args, home)
    assert_refused(proc, *needles)
    assert snapshot(home) == before


def test_a_design_the_sensor_cannot_read_names_the_file_field(home):
    from nseca.design import DesignBounds, optimize_design
    from nseca.muscle import get_muscle

    # the realistic box without the hardware's limits: b = 50 mm, beyond the KSF50's 48 mm
    d = optimize_design(get_muscle("TRIlong"), bounds=DesignBounds.realistic(), seed=0)
    assert d.mechanism.b > 0.048
    d.save(home / "tri.toml")
    before = snapshot(home)
    proc = run(["experiment", "step", "--design", "tri.toml"], home)
    assert_refused(proc, "tri.toml", "mechanism.b", "spring_sensor.stroke")
    assert snapshot(home) == before


def test_home_is_never_an_output(home):
    # caches (matplotlib's, numba's) live elsewhere here, so any change to home is a write
    before = snapshot(home)
    proc = subprocess.run([NSECA, "reproduce", "--out", str(home), "--force"], cwd=home / "mydocs",
                          env=dict(os.environ, HOME=str(home), MPLCONFIGDIR=str(home.parent),
                                   NSECA_CACHE_DIR=str(home.parent / "cache")),
                          capture_output=True, text=True, timeout=300)
    assert_refused(proc, "home directory")
    assert snapshot(home) == before


def test_a_second_run_on_the_same_out_is_refused(home):
    before = snapshot(home)
    with output_lock(home / "good-report"):  # held by this process, as by a running report
        proc = run(["reproduce", "--out", "good-report"], home)
    assert_refused(proc, "another nseca run", str(os.getpid()))
    assert snapshot(home) == before  # the lock file is gone once released


def _default_sigint() -> None:
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def test_ctrl_c_prints_interrupted_and_leaves_nothing(home):
    before = snapshot(home)
    # a terminal's nseca starts with Ctrl-C at its default; this process may have inherited
    # an ignored SIGINT (a background job, a test runner's worker), which exec would pass
    # on, and Python then installs no KeyboardInterrupt handler: restore the default
    p = subprocess.Popen([NSECA, "reproduce", "--out", "good-report", "--workers", "2"],
                         cwd=home, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         start_new_session=True, stdin=subprocess.DEVNULL,
                         preexec_fn=_default_sigint)
    try:
        deadline = time.monotonic() + 120
        # wait until the run has started its stages (its temporary folder exists)
        while not any(q.name.startswith(".good-report.") and q.is_dir()
                      for q in home.iterdir()):
            assert p.poll() is None, p.communicate()
            assert time.monotonic() < deadline, "the run never started"
            time.sleep(0.1)
        time.sleep(2.0)
        os.killpg(p.pid, signal.SIGINT)  # what a terminal's Ctrl-C does: the whole group
        _, err = p.communicate(timeout=60)
    finally:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
    assert p.returncode == 130, err
    assert "Traceback" not in err
    assert err.splitlines()[-1] == "nseca reproduce: interrupted"
    assert snapshot(home) == before


def test_python_warnings_become_one_line_notes(home):
    proc = run(["design", "BIClong", "--osim", "arm26", "--method", "l9"], home)
    assert proc.returncode == 0, proc.stderr
    notes = proc.stderr.splitlines()
    assert notes, "arm26's OpenSim 4.6 incompatibilities should be noted"
    assert all(line.startswith("nseca design: note: ") for line in notes), notes
    assert ".py:" not in proc.stderr and "Warning" not in proc.stderr


def test_help_has_no_doubled_percent():
    proc = subprocess.run([NSECA, "experiment", "--help"], capture_output=True, text=True,
                          check=True)
    assert "%%" not in proc.stdout and "5 %" in proc.stdout
    proc = subprocess.run([NSECA, "calibrate", "--help"], capture_output=True, text=True,
                          check=True)
    assert "%%" not in proc.stdout and "95 %" in proc.stdout


def test_rewriting_an_nseca_output_is_allowed_and_a_users_file_needs_force(home):
    proc = run(["simulate", "--duration", "0.3", "--csv", "run.csv"], home)
    assert proc.returncode == 0, proc.stderr
    assert is_nseca_file(home / "run.csv")
    assert run(["simulate", "--duration", "0.3", "--csv", "run.csv"], home).returncode == 0
    proc = run(["simulate", "--duration", "0.3", "--csv", "afile.txt", "--force"], home)
    assert proc.returncode == 0, proc.stderr
    assert is_nseca_file(home / "afile.txt")


def test_a_design_file_can_be_rewritten_by_design(home):
    assert run(["design", "BIClong", "--out", "d.toml"], home).returncode == 0
    assert is_nseca_file(home / "d.toml")
    proc = run(["design", "BIClong", "--out", "d.toml", "--starts", "2"], home)
    assert proc.returncode == 0, proc.stderr


def test_muscle_plot_is_marked_and_can_be_rewritten(home):
    assert run(["muscle", "BIClong", "--plot", "fig2.png"], home).returncode == 0
    assert is_nseca_file(home / "fig2.png")
    assert run(["muscle", "BIClong", "--plot", "fig2.png"], home).returncode == 0


# -- the guard itself -----------------------------------------------------------------

def test_check_output_rules(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("HOME", str(tmp_path / "h"))
    (tmp_path / "h").mkdir()
    assert check_output("new", flag="--out", kind="dir") == Path("new")
    own = tmp_path / "own"
    own.mkdir()
    with pytest.raises(ParameterError, match="--force"):
        check_output(own, flag="--out", kind="dir")
    assert check_output(own, flag="--out", kind="dir", force=True) == own
    (own / MARKER).write_text("")
    assert is_nseca_dir(own)
    assert check_output(own, flag="--out", kind="dir") == own
    for protected in (".", tmp_path, tmp_path.parent, "/", tmp_path / "h"):
        with pytest.raises(ParameterError, match="never an output"):
            check_output(protected, flag="--out", kind="dir", force=True)
    f = tmp_path / "f.txt"
    f.write_text("user")
    with pytest.raises(ParameterError, match="existing file"):
        check_output(f, flag="--out", kind="dir", force=True)
    with pytest.raises(ParameterError, match="existing folder"):
        check_output(own, flag="--out", kind="file", force=True)
    with pytest.raises(ParameterError, match="parent"):
        check_output(f / "x.toml", flag="--out", kind="file")


def test_signatures(tmp_path):
    cases = {"a.toml": b"# nseca design file\n", "b.csv": b"# nseca-runlog 1\n",
             "c.sto": b"nseca activation profile\nversion=1\n",
             "d.json": b'{\n  "nseca_version": "0.1.0"}', "e.txt": b"my notes on nseca\n",
             "f.png": b"\x89PNG\r\n\x1a\n....tEXtSoftware\x00nseca 0.1.0",
             "g.png": b"\x89PNG\r\n\x1a\n....tEXtSoftware\x00matplotlib"}
    for name, head in cases.items():
        (tmp_path / name).write_bytes(head)
    got = {n: is_nseca_file(tmp_path / n) for n in cases}
    assert got == {"a.toml": True, "b.csv": True, "c.sto": True, "d.json": True,
                   "e.txt": False, "f.png": True, "g.png": False}


def test_lock_is_exclusive_across_processes_and_released(tmp_path):
    target = tmp_path / "rep"
    code = ("import sys, time; from nseca.io.outguard import output_lock\n"
            "with output_lock(sys.argv[1]):\n    print('locked', flush=True); time.sleep(30)\n")
    p = subprocess.Popen([sys.executable, "-c", code, str(target)], stdout=subprocess.PIPE,
                         text=True)
    try:
        assert p.stdout.readline().strip() == "locked"
        with pytest.raises(OutputLockedError, match=str(p.pid)), output_lock(target):
            pass
    finally:
        p.kill()
        p.wait()
    with output_lock(target):  # a dead holder's lock is free again
        pass
    assert list(tmp_path.iterdir()) == []


def test_memory_is_checked_before_allocation():
    from nseca.actuator import HardwareProfile, Plant
    from nseca.control.position import MotorPositionController
    from nseca.sim import simulate

    prof = HardwareProfile.default()
    ctl = MotorPositionController(0.1, 0.0, 0.0, dt=prof.control_period,
                                  current_limit=prof.driver.current_limit, reference=0.0)
    t0 = time.perf_counter()
    with pytest.raises(ParameterError, match=r"duration.*GiB"):
        simulate(Plant(prof), ctl, 1e9)
    assert time.perf_counter() - t0 < 5.0
