"""Persisted parameters and parameter files: validation with file:line errors, atomic writes."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time

import pytest
from pymavlink.mavparm import MAVParmDict

from autopilot.paramstore import ParamFileError, ParamStore, load_param_file, save_param_file
from autopilot.vocabulary.params import PARAMS, ParamError, defaults


def test_round_trip_is_exact(tmp_path):
    values = defaults() | {"PID_KP": 8.300000190734863, "L1_GAMMA": 12345.678, "CTL_TYPE": 1.0, "OBS_BETA": 1e-4}
    path = tmp_path / "vehicle.parm"
    save_param_file(path, values)
    assert load_param_file(path) == values
    text = path.read_text()
    assert text.startswith("#") and "CTL_TYPE         1\n" in text  # integers written as integers


def test_reads_what_mavproxy_writes_and_mavproxy_reads_ours(tmp_path, capsys):
    theirs = MAVParmDict()
    theirs["PID_KP"] = 9.25
    theirs["CTL_TYPE"] = 2.0
    theirs["LOOP_RATE_HZ"] = 200.0
    path = tmp_path / "mavproxy.parm"
    theirs.save(str(path))
    assert load_param_file(path) == {"PID_KP": 9.25, "CTL_TYPE": 2.0, "LOOP_RATE_HZ": 200.0}
    ours = tmp_path / "ours.parm"
    save_param_file(ours, defaults() | {"PID_KI": 0.125})
    loaded = MAVParmDict()
    assert loaded.load(str(ours))
    assert loaded["PID_KI"] == 0.125 and len(loaded) == len(PARAMS)


def test_other_dialects_of_the_format(tmp_path):
    path = tmp_path / "mixed.parm"
    path.write_text(textwrap.dedent("""\
        # comment line
        PID_KP,7.5
        PID_KD 11   # trailing comment
        1\t1\tL1_WC\t3.5\t9
        LOOP_RATE_HZ 0xC8

    """))
    assert load_param_file(path) == {"PID_KP": 7.5, "PID_KD": 11.0, "L1_WC": 3.5, "LOOP_RATE_HZ": 200.0}


@pytest.mark.parametrize(("body", "line", "problem"), [
    ("PID_KP 1\nPID_KD nan\n", 2, "PID_KD: NaN is not a valid value"),
    ("PID_KD inf\n", 1, "PID_KD: infinite value refused"),
    ("# x\nPID_KP 99999\n", 2, "PID_KP: 99999 out of range [0, 10000] N/m"),
    ("CTL_TYPE 1.5\n", 1, "CTL_TYPE: 1.5 is not an integer"),
    ("PID_KP abc\n", 1, "PID_KP: 'abc' is not a number"),
    ("PID_KP\n", 1, "expected 'NAME VALUE', found 1 fields"),
    ("PID_KP 1 2 3\n", 1, "expected 'NAME VALUE', found 4 fields"),
    ("NO_SUCH 1\n", 1, "unknown parameter NO_SUCH"),
    ("PID_KP 1\n\nPID_KP 2\n", 3, "PID_KP is already set on line 1"),
])
def test_errors_name_the_file_the_line_and_the_problem(tmp_path, body, line, problem):
    path = tmp_path / "bad.parm"
    path.write_text(body)
    with pytest.raises(ParamFileError) as info:
        load_param_file(path)
    assert str(info.value) == f"{path}:{line}: {problem}"
    assert (info.value.line, info.value.problem) == (line, problem)


def test_unknown_names_can_be_skipped(tmp_path):
    path = tmp_path / "ardusub.parm"
    path.write_text("PID_KP 4\nPILOT_SPEED_UP 50\n")
    assert load_param_file(path, ignore_unknown=True) == {"PID_KP": 4.0}


def test_unreadable_files(tmp_path):
    with pytest.raises(ParamFileError, match="cannot read"):
        load_param_file(tmp_path / "missing.parm")
    binary = tmp_path / "binary.parm"
    binary.write_bytes(b"PID_KP 1\n\xff\xfe\x00")
    with pytest.raises(ParamFileError, match=r":2: not UTF-8"):
        load_param_file(binary)
    nul = tmp_path / "nul.parm"
    nul.write_bytes(b"PID_KP 1\nPID_KD 2\x00\x00")
    with pytest.raises(ParamFileError, match=r":2: contains NUL"):
        load_param_file(nul)


def test_store_starts_from_defaults_and_persists_across_restarts(tmp_path):
    path = tmp_path / "vehicle.parm"
    store = ParamStore(path)
    assert dict(store.load()) == defaults() and not path.exists()
    store.set("PID_KP", 6.5)
    store.update({"CTL_TYPE": 0, "L1_WC": 4.0})
    restarted = ParamStore(path)
    restarted.load()
    assert restarted.values == defaults() | {"PID_KP": 6.5, "CTL_TYPE": 0.0, "L1_WC": 4.0}


def test_a_refused_change_changes_nothing(tmp_path):
    path = tmp_path / "vehicle.parm"
    store = ParamStore(path)
    store.set("PID_KP", 6.5)
    before = path.read_bytes()
    with pytest.raises(ParamError, match="out of range"):
        store.update({"PID_KI": 2.0, "PID_KD": -1.0})
    with pytest.raises(ParamError, match="unknown"):
        store.set("NO_SUCH", 1.0)
    assert path.read_bytes() == before and store.values["PID_KI"] == defaults()["PID_KI"]


def test_a_bad_file_leaves_the_previous_state(tmp_path):
    path = tmp_path / "vehicle.parm"
    store = ParamStore(path)
    store.set("PID_KP", 6.5)
    path.write_text("PID_KP 1e9\n")
    with pytest.raises(ParamFileError, match=r"vehicle.parm:1: PID_KP"):
        store.load()
    assert store.values["PID_KP"] == 6.5


@pytest.mark.parametrize("fail_at", ["write", "fsync", "replace"])
def test_an_interrupted_write_keeps_the_old_file(tmp_path, monkeypatch, fail_at):
    path = tmp_path / "vehicle.parm"
    store = ParamStore(path)
    store.set("PID_KP", 6.5)
    before = path.read_bytes()

    def crash(*args, **kwargs):
        raise OSError(5, f"simulated failure in {fail_at}")

    monkeypatch.setattr(os, fail_at, crash)
    with pytest.raises(OSError, match="simulated"):
        store.set("PID_KP", 7.5)
    monkeypatch.undo()
    assert path.read_bytes() == before and store.values["PID_KP"] == 6.5
    assert load_param_file(path)["PID_KP"] == 6.5
    assert not (tmp_path / ".vehicle.parm.tmp").exists()


def test_a_stale_temporary_file_is_ignored_and_replaced(tmp_path):
    path = tmp_path / "vehicle.parm"
    store = ParamStore(path)
    store.set("PID_KP", 6.5)
    (tmp_path / ".vehicle.parm.tmp").write_text("PID_KP 1e9\ntorn")  # left by a killed writer
    again = ParamStore(path)
    assert again.load()["PID_KP"] == 6.5
    again.set("PID_KD", 3.0)
    assert ParamStore(path).load()["PID_KD"] == 3.0


WRITER = """
import sys
from autopilot.paramstore import ParamStore
store = ParamStore(sys.argv[1])
store.load()
print("ready", flush=True)
i = 0
while True:
    i += 1
    store.update({"PID_KP": float(i % 1000), "PID_KI": float(i % 1000)})
"""


def test_kill_9_during_writes_never_loses_or_corrupts_the_file(tmp_path):
    path = tmp_path / "vehicle.parm"
    ParamStore(path).set("PID_KP", 0.5)
    for delay in (0.05, 0.11, 0.17, 0.23):
        proc = subprocess.Popen([sys.executable, "-c", WRITER, str(path)], stdout=subprocess.PIPE, text=True)
        try:
            assert proc.stdout is not None and proc.stdout.readline().strip() == "ready"
            time.sleep(delay)
        finally:
            proc.send_signal(signal.SIGKILL)
            proc.wait(timeout=10)
            proc.stdout.close()
        values = load_param_file(path)  # raises if the file were torn
        assert set(values) == set(PARAMS)
        # both values are always written together: a mixed pair would be a half-applied write
        assert values["PID_KP"] == values["PID_KI"] or values["PID_KP"] == 0.5
    assert load_param_file(path)["PID_KP"] != 0.5  # the writers really wrote
