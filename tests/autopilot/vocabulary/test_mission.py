"""A depth trajectory as a mission and as a QGC WPL 110 file."""

import math

import pytest

from autopilot.vocabulary import mission as m


def test_paper_trajectory_round_trips_through_mission_items():
    wps = m.paper_trajectory()
    items = m.encode(wps)
    assert items[0].command == m.MAV_CMD_NAV_WAYPOINT and items[0].frame == m.MAV_FRAME_GLOBAL
    navs = [it for it in items if it.command == m.MAV_CMD_NAV_WAYPOINT][1:]
    assert [-it.z for it in navs] == [0.8, 0.4, 0.6]  # altitude = −depth
    assert [it.param1 for it in navs] == [100.0, 70.0, 100.0]
    decoded = m.decode(items)
    assert [(w.depth, w.hold) for w in decoded] == [(w.depth, w.hold) for w in wps]
    assert [w.rate for w in decoded] == pytest.approx([w.rate for w in wps])


def test_wpl_file_round_trip():
    items = m.encode(m.paper_trajectory())
    text = m.to_wpl(items)
    assert text.startswith("QGC WPL 110\n")
    assert m.decode(m.from_wpl(text)) == m.decode(items)


def test_single_item_mission_is_an_empty_trajectory():
    assert m.decode([m.MissionItem(0, m.MAV_FRAME_GLOBAL, m.MAV_CMD_NAV_WAYPOINT)]) == []


@pytest.mark.parametrize("bad, code", [
    (m.MissionItem(1, m.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, m.MAV_CMD_NAV_WAYPOINT, z=+0.5), m.MISSION_INVALID_PARAM7),
    (m.MissionItem(1, m.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, m.MAV_CMD_NAV_WAYPOINT, z=-50.0), m.MISSION_INVALID_PARAM7),
    (m.MissionItem(1, m.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, m.MAV_CMD_NAV_WAYPOINT, param1=-1, z=-0.5),
     m.MISSION_INVALID_PARAM1),
    (m.MissionItem(1, m.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, m.MAV_CMD_NAV_WAYPOINT, z=math.nan), m.MISSION_INVALID),
    (m.MissionItem(1, m.MAV_FRAME_MISSION, m.MAV_CMD_DO_CHANGE_SPEED, param1=3, param2=0.0), m.MISSION_INVALID_PARAM2),
    (m.MissionItem(1, m.MAV_FRAME_MISSION, m.MAV_CMD_DO_CHANGE_SPEED, param1=3, param2=9.0), m.MISSION_INVALID_PARAM2),
    (m.MissionItem(1, 10, m.MAV_CMD_NAV_WAYPOINT, z=-0.5), m.MISSION_UNSUPPORTED_FRAME),
    (m.MissionItem(1, m.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, 21, z=-0.5), m.MISSION_UNSUPPORTED),
    (m.MissionItem(2, m.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, m.MAV_CMD_NAV_WAYPOINT, z=-0.5), m.MISSION_INVALID_SEQUENCE),
])
def test_bad_items_are_refused_with_the_right_code(bad, code):
    home = m.MissionItem(0, m.MAV_FRAME_GLOBAL, m.MAV_CMD_NAV_WAYPOINT)
    with pytest.raises(m.MissionError) as err:
        m.decode([home, bad], m.MissionLimits(depth_max=5.0, rate_max=0.5, hold_max=3600.0))
    assert err.value.code == code
    assert err.value.seq == 1


@pytest.mark.parametrize("text, where", [
    ("hello\n", "not a QGC WPL"),
    ("QGC WPL 110\n0\t1\t0\t16\n", ":2: expected 12 fields"),
    ("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\tx\t0\t0\t1\n", ":2:"),
])
def test_bad_wpl_files_name_the_line(text, where):
    with pytest.raises(ValueError, match=where):
        m.from_wpl(text, source="f.waypoints")


def test_waypoints_must_stay_short_of_the_depth_failsafe():
    # A waypoint on DEPTH_MAX would trip the depth failsafe with the first centimetre of overshoot.
    limits = m.MissionLimits.from_params({"DEPTH_MAX": 5.0, "WP_RATE_MAX": 0.5, "WP_HOLD_MAX": 3600.0})
    assert limits.depth_max == pytest.approx(5.0 - m.DEPTH_MARGIN)
    ok = m.encode([m.Waypoint(4.8, 0.1, 1.0)])
    assert m.decode(ok, limits)[0].depth == 4.8
    with pytest.raises(m.MissionError, match=r"outside \[0, 4.8\]") as err:
        m.decode(m.encode([m.Waypoint(5.0, 0.1, 1.0)]), limits)
    assert err.value.code == m.MISSION_INVALID_PARAM7
    assert m.deepest_reference(0.2) == pytest.approx(0.1)  # a shallow limit keeps half of it to dive
