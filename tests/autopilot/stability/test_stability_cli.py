"""`rov-autopilot margins`: the tables beside the paper, JSON rows, plots, and clear errors."""

import json

import pytest

from autopilot.stability.cli import main
from autopilot.stability.tables import CASES

KEYS = {"table", "controller", "gamma", "kp", "ki", "kd", "gm_db", "pm_deg", "paper_gm_db", "paper_pm_deg"}


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_json_rows_have_exactly_the_keys_and_our_values(capsys):
    code, out, err = run(capsys, "--json")
    assert code == 0 and err == ""
    rows = json.loads(out)
    assert len(rows) == len(CASES)
    assert all(set(r) == KEYS for r in rows)
    assert [r["table"] for r in rows] == [c.table for c in CASES]
    for r, c in zip(rows, CASES, strict=True):
        assert r["controller"] == c.controller and r["gamma"] == c.gamma
        assert abs(r["gm_db"] - c.errata_gm_db) <= 0.05 and abs(r["pm_deg"] - c.errata_pm_deg) <= 0.2
        assert (r["paper_gm_db"], r["paper_pm_deg"]) == (c.paper_gm_db, c.paper_pm_deg)
    nominal = rows[0]
    assert nominal["controller"] == "nominal" and nominal["kp"] == nominal["ki"] == nominal["kd"] == 0.0
    # Table V as corrected by ERRATA 4: gain margins in dB, phase margins in degrees.
    assert [(r["paper_gm_db"], r["paper_pm_deg"]) for r in rows if r["table"] == "V"] == [
        (8.9, 101.0), (8.4, 101.0), (8.0, 101.0)]


def test_text_tables_put_ours_beside_the_paper(capsys):
    code, out, _ = run(capsys)
    assert code == 0
    for name in ("I", "II", "III", "IV", "V"):
        assert f"Table {name}:" in out
    assert "6.02 / 6" in out and "99.8 / 99.8" in out  # Table I
    assert "9.12 / 9.1" in out and "105.7 / 106" in out  # Table IV, Kd = 0.3
    assert "8.96 / 8.9" in out  # Table V, Γ = 5000


def test_plot_writes_the_paper_figures(capsys, tmp_path):
    code, _, _ = run(capsys, "--plot", str(tmp_path / "figs"))
    assert code == 0
    names = sorted(p.name for p in (tmp_path / "figs").iterdir())
    assert names == ["fig3.png", "fig4a.png", "fig4b.png", "fig4c.png", "fig5.png"]
    for p in (tmp_path / "figs").iterdir():
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize("argv", [["--bogus"], ["--params"], ["--plot"]])
def test_bad_arguments_exit_2_with_one_line(capsys, argv):
    code, out, err = run(capsys, *argv)
    assert code == 2 and out == ""
    assert len(err.strip().splitlines()) == 1 and err.startswith("rov-autopilot margins: error:")


def test_plot_into_a_file_is_refused(capsys, tmp_path):
    f = tmp_path / "file"
    f.write_text("x")
    code, _, err = run(capsys, "--plot", str(f))
    assert code == 2 and "not a directory" in err


def test_help_exits_0(capsys):
    code, out, _ = run(capsys, "--help")
    assert code == 0 and "--params" in out


def write(tmp_path, text, name="vehicle.parm"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_params_file_reports_continuous_and_sampled_margins(capsys, tmp_path):
    path = write(tmp_path, "# slower loop\nLOOP_RATE_HZ 200\nPID_KP 10\n")
    code, out, err = run(capsys, "--params", str(path))
    assert code == 0 and err == ""
    assert str(path) in out
    assert "continuous" in out and "sampled 200 Hz" in out and "UNSTABLE" not in out


def test_params_file_json_matches_the_preview(capsys, tmp_path):
    from autopilot.stability.preview import margins_for_params

    path = write(tmp_path, "LOOP_RATE_HZ 200\nPID_KP 10\n")
    code, out, _ = run(capsys, "--params", str(path), "--json")
    assert code == 0
    doc = json.loads(out)
    expected = margins_for_params({"LOOP_RATE_HZ": 200, "PID_KP": 10})
    assert doc["rate_hz"] == 200 and doc["ctl_type"] == 2 and doc["warnings"] == []
    assert doc["discrete"]["pm_deg"] == expected.discrete.pm_deg
    assert doc["continuous"]["gm_db"] == expected.continuous.gm_db
    assert doc["discrete"]["stable"] is True


def test_unstable_params_file_exits_1_and_says_so(capsys, tmp_path):
    code, out, _ = run(capsys, "--params", str(write(tmp_path, "PID_KP 5000\n")))
    assert code == 1 and "UNSTABLE" in out


def test_params_file_that_the_vehicle_would_refuse_is_flagged(capsys, tmp_path):
    path = write(tmp_path, "LOOP_RATE_HZ 20\nL1_WC 60\nPID_D_FC 1\n")
    _, out, _ = run(capsys, "--params", str(path))
    assert "warning: L1_WC" in out


@pytest.mark.parametrize("text, problem", [
    ("PID_KP 20\nNOT_A_PARAM 1\n", ":2: unknown parameter NOT_A_PARAM"),
    ("PID_KP fast\n", ":1: PID_KP: 'fast' is not a number"),
    ("PID_KP -3\n", ":1: PID_KP:"),
    ("PID_KP\n", ":1:"),
])
def test_bad_params_file_exits_2_with_one_line(capsys, tmp_path, text, problem):
    path = write(tmp_path, text)
    code, out, err = run(capsys, "--params", str(path))
    assert code == 2 and out == ""
    assert len(err.strip().splitlines()) == 1
    assert err.startswith("rov-autopilot margins: error: ") and f"{path}{problem}" in err


def test_missing_params_file_exits_2(capsys, tmp_path):
    code, _, err = run(capsys, "--params", str(tmp_path / "absent.parm"))
    assert code == 2 and "cannot read" in err and len(err.strip().splitlines()) == 1


def test_params_plot_writes_the_rov_nyquist_plot(capsys, tmp_path):
    code, _, _ = run(capsys, "--params", str(write(tmp_path, "PID_KP 10\n")), "--plot", str(tmp_path / "p"))
    assert code == 0 and (tmp_path / "p" / "rov-nyquist.png").read_bytes()[:4] == b"\x89PNG"
