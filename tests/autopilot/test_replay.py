"""`rov-autopilot replay`: real logs (the simulator's CLI, the vehicle) replay bit for bit; tampering is found.

Two real producers: ``rov-sim run rough-water`` (roll/pitch inputs, sensor dropouts logged as null,
disturbances) and the vehicle (``autopilot.vehicle.Vehicle`` on the SITL plant, driven over MAVLink:
mission upload, AUTO, arming, two parameter changes, ALT_HOLD, disarming) at a loop rate that is not
the stored LOOP_RATE_HZ.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from autopilot.log import RunLogger, load_run
from autopilot.log.reader import Run, TopicData, iter_batches
from autopilot.mavlink.intake import FrameIntake
from autopilot.mavlink.wire import Encoder, mav
from autopilot.replay import COMPARED_FIELDS, STATE_FIELDS, ReplayError, main, replay, replay_file, same_bits
from autopilot.vehicle.arming import MarginCheck
from autopilot.vehicle.sitl_adapter import SitlAdapter
from autopilot.vehicle.vehicle import Vehicle
from autopilot.vocabulary.mission import encode, paper_trajectory
from autopilot.vocabulary.modes import Mode
from autopilot.vocabulary.params import defaults
from autopilot.vocabulary.topics import TOPIC_PARAMS, TOPIC_TICK, TOPIC_TRUTH, TOPICS, Topic
from sim import cli as sim_cli
from sim.sitl import SitlHardware
from tests.mcap_reference import JSON_TOPICS, decoded_messages

Edit = Callable[[str, int, dict[str, Any]], dict[str, Any] | None]


def rewrite(src: Path, dst: Path, edit: Edit | None = None, *, metadata: dict[str, Any] | None = None,
            topics: Mapping[str, Topic] = TOPICS) -> Path:
    """Copy a log message by message (same log times and metadata), through ``edit(topic, i, payload)``.

    ``edit`` returns the payload to write (changed or not) or None to drop it; ``i`` counts per topic.
    """
    run = load_run(src)
    md = {**run.metadata, **(metadata or {})}
    counters: dict[str, int] = {}
    with RunLogger(path=dst, threaded=False, metadata=md, topics=topics) as logger:
        for topic, log_time, decoded in decoded_messages(src):
            i = counters[topic] = counters.get(topic, -1) + 1
            payload = edit(topic, i, decoded) if edit is not None else decoded
            if payload is not None:
                logger.log(topic, payload, log_time)
    return dst


#: One xdist worker runs this module: its module fixtures (simulator and vehicle logs) are built once, not per worker.
pytestmark = pytest.mark.xdist_group("test-replay")


@pytest.fixture(scope="module")
def sim_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("sim")
    assert sim_cli.main(["run", "rough-water", "--out", str(out)]) == 0
    return out / "run.mcap"


@pytest.fixture(scope="module")
def short_log(sim_log: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The first 15 s of the simulator's log (as if cut cleanly there): cheap to copy with changes."""
    return rewrite(sim_log, tmp_path_factory.mktemp("short") / "short.mcap",
                   lambda topic, i, p: None if topic in (TOPIC_TICK, TOPIC_TRUTH) and i >= 1500 else p)


class _Gcs:
    """A ground station's side of one link to the vehicle, in-process."""

    def __init__(self, vehicle: Vehicle) -> None:
        self.vehicle = vehicle
        self.link = vehicle.new_link("test")
        self.encoder = Encoder(255, 190)
        self.intake = FrameIntake()
        self.now = 0.0

    def send(self, msg: Any) -> list[Any]:
        (decoded,) = self.intake.feed(self.encoder.pack(msg))
        out = self.vehicle.handle(decoded, self.link, self.now)
        self.vehicle.drain()
        return out

    def command(self, command: int, *params: float) -> int:
        p = [*params, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0][:7]
        (ack,) = [m for m in self.send(mav.MAVLink_command_long_message(1, 1, command, 0, *p))
                  if m.get_msgId() == mav.MAVLINK_MSG_ID_COMMAND_ACK]
        return int(ack.result)

    def set_mode(self, mode: Mode) -> int:
        return self.command(mav.MAV_CMD_DO_SET_MODE, mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, int(mode))

    def param_set(self, name: str, value: float) -> None:
        self.send(mav.MAVLink_param_set_message(1, 1, name.encode(), value, mav.MAV_PARAM_TYPE_REAL32))

    def upload(self) -> None:
        items = encode(paper_trajectory())
        self.send(mav.MAVLink_mission_count_message(1, 1, len(items), 0))
        for it in items:
            self.send(mav.MAVLink_mission_item_int_message(
                1, 1, it.seq, it.frame, it.command, it.current, it.autocontinue, it.param1, it.param2, it.param3,
                it.param4, int(it.x), int(it.y), it.z, 0))


@pytest.fixture(scope="module")
def vehicle_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The vehicle's own log: it runs at 100 Hz while its stored LOOP_RATE_HZ says 200 (restart param)."""
    d = tmp_path_factory.mktemp("vehicle")
    logger = RunLogger(d, metadata={"process": "rov-autopilot", "rate_hz": 100.0})
    v = Vehicle({**defaults(), "LOOP_RATE_HZ": 200.0}, rate_hz=100.0, recorder=logger,
                margin_check=MarginCheck(process=False))
    hw = SitlAdapter(SitlHardware("rough-water", seed=3), v.dt)
    v.truth = hw.truth
    gcs = _Gcs(v)
    v.start(0.0)

    def run(seconds: float) -> None:
        for k in range(round(seconds * v.rate_hz)):
            gcs.now += v.dt
            hw.write(*v.tick(hw.read(), gcs.now))
            if k % 50 == 0:
                gcs.send(mav.MAVLink_heartbeat_message(mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0, 0, 3))
            v.poll(gcs.now)
            v.drain()

    run(1.0)
    gcs.upload()
    assert gcs.set_mode(Mode.AUTO) == mav.MAV_RESULT_ACCEPTED
    assert gcs.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1) == mav.MAV_RESULT_ACCEPTED
    run(12.0)
    gcs.param_set("PID_KP", 12.5)
    run(3.0)
    gcs.param_set("L1_GAMMA", 2000.0)
    assert gcs.set_mode(Mode.ALT_HOLD) == mav.MAV_RESULT_ACCEPTED
    run(3.0)
    assert gcs.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 0) == mav.MAV_RESULT_ACCEPTED
    run(1.0)
    stats = logger.close()
    assert stats.dropped == 0 and stats.errors == 0
    return logger.path


def _one_line(capsys: pytest.CaptureFixture[str]) -> str:
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    return err


def test_a_simulator_log_replays_bit_for_bit(sim_log: Path, capsys: pytest.CaptureFixture[str]) -> None:
    run = load_run(sim_log)
    ticks = run.topic(TOPIC_TICK)
    # The log exercises what replay must carry exactly: dropouts (null), attitude, disturbances.
    assert np.isnan(ticks["depth_meas"]).sum() >= 20 and np.abs(ticks["roll"]).max() > 0.05
    assert main([str(sim_log)]) == 0
    out = capsys.readouterr().out
    assert f"{len(ticks)} ticks replayed" in out and "bit for bit" in out


def test_a_vehicle_log_with_arming_modes_and_parameter_changes_replays_bit_for_bit(
        vehicle_log: Path, capsys: pytest.CaptureFixture[str]) -> None:
    run = load_run(vehicle_log)
    ticks = run.topic(TOPIC_TICK)
    assert set(ticks["active"].tolist()) == {False, True}  # disarmed, armed, disarmed again
    assert set(ticks["mode"].tolist()) == {int(Mode.MANUAL), int(Mode.AUTO), int(Mode.ALT_HOLD)}
    assert run.params.initial["LOOP_RATE_HZ"] == 200.0 and ticks["dt"][0] == 0.01
    result = replay(run)
    assert result.first_mismatch() is None
    assert [v for _tick, v in result.param_changes] == [1, 2]
    assert result.loop_rate_hz == 100.0
    assert main([str(vehicle_log)]) == 0
    out = capsys.readouterr().out
    assert "bit for bit; 2 parameter change(s)" in out and "loop rate 100 Hz" in out


def test_one_output_changed_by_one_ulp_is_reported_at_its_tick_and_signal(
        short_log: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    original: dict[str, float] = {}

    def tamper(topic: str, i: int, p: dict[str, Any]) -> dict[str, Any]:
        if topic == TOPIC_TICK and i == 777:
            original["u_pid"] = p["u_pid"]
            p["u_pid"] = math.nextafter(p["u_pid"], math.inf)
        return p

    assert main([str(short_log)]) == 0
    bad = rewrite(short_log, tmp_path / "tampered.mcap", tamper)
    m = replay(load_run(bad)).first_mismatch()
    assert m is not None
    assert (m.tick, m.signal, m.others) == (777, "u_pid", ())
    assert m.replayed == original["u_pid"] and m.logged == math.nextafter(original["u_pid"], math.inf)
    assert main([str(bad)]) == 1
    out = capsys.readouterr().out
    assert "MISMATCH at tick 777" in out and f"u_pid logged {m.logged!r}" in out and f"replayed {m.replayed!r}" in out


def test_a_changed_input_shows_in_the_outputs_from_that_tick(short_log: Path, tmp_path: Path) -> None:
    def tamper(topic: str, i: int, p: dict[str, Any]) -> dict[str, Any]:
        if topic == TOPIC_TICK and i == 500:
            p["depth_meas"] = p["depth_meas"] + 0.001
        return p

    m = replay(load_run(rewrite(short_log, tmp_path / "input.mcap", tamper))).first_mismatch()
    assert m is not None and m.tick == 500 and m.signal == "z_obs"  # the observer sees the reading first


def test_set_reports_how_the_commanded_thrust_would_have_differed(
        vehicle_log: Path, capsys: pytest.CaptureFixture[str]) -> None:
    run = load_run(vehicle_log)
    what = replay(run, {"PID_KP": 4.0})
    diffs = {d.signal: d for d in what.differences()}
    assert diffs["force_cmd"].max_abs > 0.01 and diffs["force_cmd"].rms > 0.0
    active = run.topic(TOPIC_TICK)["active"]
    assert active[diffs["force_cmd"].at_index]  # the largest change is while thrusting, not disarmed
    assert main([str(vehicle_log), "--set", "PID_KP=4"]) == 0
    out = capsys.readouterr().out
    assert "what-if PID_KP=4, open loop" in out and "force_cmd: max |Δ|" in out
    # A parameter the control law does not use changes nothing.
    assert main([str(vehicle_log), "--set", "FS_GCS_TIMEOUT=9"]) == 0
    assert "force_cmd: no difference at any tick" in capsys.readouterr().out


@pytest.mark.parametrize(("args", "message"), [
    (["--set", "NOPE=1"], "NOPE"),
    (["--set", "PID_KP=banana"], "not a number"),
    (["--set", "PID_KP"], "expected NAME=VALUE"),
    (["--set", "L1_WC=1e9"], "L1_WC"),
    (["--set", "LOOP_RATE_HZ=50"], "fixed by the log"),
    (["--closed-loop"], "--closed-loop"),
    (["--bogus"], "unrecognized"),
])
def test_bad_arguments_exit_2_with_one_line(sim_log: Path, args: list[str], message: str,
                                            capsys: pytest.CaptureFixture[str]) -> None:
    assert main([str(sim_log), *args]) == 2
    assert message in _one_line(capsys)


def test_bad_files_exit_2_with_one_line(tmp_path: Path, short_log: Path,
                                       capsys: pytest.CaptureFixture[str]) -> None:
    text = tmp_path / "notes.mcap"
    text.write_text("not a log\n")
    empty = tmp_path / "empty.mcap"
    empty.write_bytes(b"")
    params_only = rewrite(short_log, tmp_path / "params-only.mcap",
                          lambda topic, i, p: p if topic == TOPIC_PARAMS else None)
    gap = rewrite(short_log, tmp_path / "gap.mcap", lambda topic, i, p: None if topic == TOPIC_TICK and i == 300 else p)
    no_params = rewrite(short_log, tmp_path / "no-params.mcap",
                        lambda topic, i, p: None if topic == TOPIC_PARAMS else p)
    late = rewrite(short_log, tmp_path / "late.mcap", lambda topic, i, p: None if topic == TOPIC_TICK and i < 5 else p)
    # (only a JSON log, as older versions wrote, can hold a string where a number belongs)
    garbled = rewrite(short_log, tmp_path / "garbled.mcap",
                      lambda topic, i, p: {**p, "ref": "deep"} if topic == TOPIC_TICK and i == 10 else p,
                      topics=JSON_TOPICS)
    for path, message in [(tmp_path / "missing.mcap", "no such file"), (text, "not an MCAP file"),
                          (empty, "empty file"), (tmp_path, "directory"),
                          (params_only, "no /controller/tick"), (gap, "tick 299 is followed by tick 301"),
                          (no_params, "no /params"), (late, "first logged tick is 5"),
                          (garbled, "message #10 cannot be replayed")]:
        assert main([str(path)]) == 2, path
        assert message in _one_line(capsys), path


def test_a_log_cut_short_replays_the_ticks_it_kept(sim_log: Path, tmp_path: Path,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    data = sim_log.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) // 2])
    n = len(load_run(cut).topic(TOPIC_TICK))
    assert 0 < n < len(load_run(sim_log).topic(TOPIC_TICK))
    assert main([str(cut)]) == 0
    out = capsys.readouterr().out
    assert "no footer" in out and f"{n} ticks replayed" in out


# --- the batch check (autopilot.tickcheck) against stepping through every tick ------------------------

@pytest.fixture(scope="module")
def short_run(short_log: Path) -> Run:
    return load_run(short_log)


def _with_ticks(run: Run, columns: dict[str, np.ndarray]) -> Run:
    ticks = run.topic(TOPIC_TICK)
    data = TopicData(ticks.name, ticks.schema_name, ticks.schema, ticks.log_time_ns, columns=columns)
    return dataclasses.replace(run, topics={**run.topics, TOPIC_TICK: data})


def _same_replay(a: Any, b: Any) -> None:
    ma, mb = a.first_mismatch(), b.first_mismatch()
    assert (ma is None) == (mb is None)
    if ma is not None:
        assert (ma.index, ma.signal, ma.others) == (mb.index, mb.signal, mb.others)
        assert same_bits(ma.logged, mb.logged) and same_bits(ma.replayed, mb.replayed)
    assert a.fields == b.fields and a.param_changes == b.param_changes and a.notes == b.notes
    for f in a.fields:
        assert same_bits(a.replayed[f], b.replayed[f]).all(), f


TAMPERED = ("depth_meas", "ref", "roll", "active", *COMPARED_FIELDS, *STATE_FIELDS)


@settings(max_examples=30, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(field=st.sampled_from(TAMPERED), at=st.integers(0, 1499),
       how=st.sampled_from(["ulp", "nan", "negate", "zero"]))
def test_checking_from_the_logged_state_gives_the_verdict_of_stepping_through_every_tick(
        short_run: Run, field: str, at: int, how: str) -> None:
    run = short_run
    columns = {f: np.array(run.topic(TOPIC_TICK)[f]) for f in run.topic(TOPIC_TICK).fields}
    col = columns[field]
    if col.dtype.kind == "b":
        col[at] = not col[at]
    elif field == "saturated":
        col[at] = {"ulp": 1, "nan": -1, "negate": -col[at], "zero": 0}[how]
    else:
        x = float(col[at])
        col[at] = {"ulp": math.nextafter(x, math.inf), "nan": math.nan, "negate": -x, "zero": 0.0}[how]
    tampered = _with_ticks(run, columns)
    batch, stepped = replay(tampered), replay(tampered, batch=False)
    _same_replay(batch, stepped)
    m = batch.first_mismatch()
    # Stepped: the first tick, then from the mismatch on (the replay has left the logged states).
    assert stepped.stepped == 1500 and batch.stepped <= 1 + (1500 - m.index if m else 0)


def test_logs_are_checked_as_a_batch_and_agree_with_stepping(sim_log: Path, vehicle_log: Path) -> None:
    for path, stepped_at in ((sim_log, 1), (vehicle_log, 3)):  # the first tick, and each parameter change
        run = load_run(path)
        batch, stepped = replay(run), replay(run, batch=False)
        assert batch.first_mismatch() is None and batch.fields == COMPARED_FIELDS + STATE_FIELDS
        assert batch.stepped == stepped_at and stepped.stepped == len(stepped)
        _same_replay(batch, stepped)


def test_a_log_without_the_state_fields_is_replayed_by_stepping(short_log: Path, tmp_path: Path,
                                                                capsys: pytest.CaptureFixture[str]) -> None:
    """Logs written before the state fields were logged still replay, through every tick."""
    tick = TOPICS[TOPIC_TICK]
    older = {**TOPICS, TOPIC_TICK: dataclasses.replace(tick, fields=tuple(f for f in tick.fields
                                                                          if f.group != "state"))}
    path = rewrite(short_log, tmp_path / "older.mcap",
                   lambda topic, i, p: {k: v for k, v in p.items() if k not in STATE_FIELDS}, topics=older)
    run = load_run(path)
    assert not set(STATE_FIELDS) & set(run.topic(TOPIC_TICK).fields)
    result = replay(run)
    assert result.first_mismatch() is None and result.stepped == len(result) == 1500
    assert result.fields == COMPARED_FIELDS
    assert main([str(path)]) == 0
    assert f"all {len(COMPARED_FIELDS)} outputs and internals equal the log bit for bit" in capsys.readouterr().out


hostile_value = st.one_of(st.floats(allow_nan=True, allow_infinity=True),
                          st.sampled_from([0.0, -0.0, 1e308, -1e308, 5e-324, 1e-300]))
NUMERIC_INPUTS = ("dt", "depth_meas", "ref", "ref_rate", "roll", "pitch")


@settings(max_examples=25, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(edits=st.lists(st.tuples(st.sampled_from((*NUMERIC_INPUTS, "active", "params_version", *COMPARED_FIELDS,
                                                 *STATE_FIELDS)),
                                st.integers(0, 1499), hostile_value), min_size=1, max_size=4))
def test_hostile_values_in_any_tick_field_give_the_same_verdict_checked_or_stepped(
        short_run: Run, edits: list[tuple[str, int, float]]) -> None:
    """A log from outside may hold anything: the answer is a replay or one ReplayError, the same either way."""
    columns = {f: np.array(short_run.topic(TOPIC_TICK)[f]) for f in short_run.topic(TOPIC_TICK).fields}
    for field, at, value in edits:
        col = columns[field]
        if col.dtype.kind == "b":
            col[at] = not col[at]
        elif col.dtype.kind == "i":
            col[at] = int(value) % 7 - 3 if math.isfinite(value) else 2
        else:
            col[at] = value
    tampered = _with_ticks(short_run, columns)
    outcomes = []
    for batch in (True, False):
        try:
            outcomes.append(replay(tampered, batch=batch))
        except ReplayError as exc:
            outcomes.append(exc)
    checked, stepped = outcomes
    if isinstance(stepped, ReplayError):
        assert isinstance(checked, ReplayError) and str(checked) == str(stepped)
    else:
        assert not isinstance(checked, ReplayError), checked
        _same_replay(checked, stepped)


def test_a_what_ifs_baseline_is_checked_piece_by_piece_as_stepping_would(sim_log: Path) -> None:
    """With ``--set`` the ticks stream in pieces; the baseline carries the logged state across them."""
    pieces = sum(1 for piece in iter_batches(sim_log, (TOPIC_TICK,)) if len(piece.get(TOPIC_TICK, ())))
    assert pieces > 1
    _run, (base, what) = replay_file(sim_log, [None, {"PID_KP": 9.0}])
    stepped = replay(load_run(sim_log), batch=False)
    assert base.stepped == 1 and what.stepped == len(what) == len(stepped)
    _same_replay(base, stepped)
    assert what.first_mismatch() is not None  # (the what-if against its log: it did change the thrust)
