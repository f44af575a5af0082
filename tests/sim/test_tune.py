"""Gain tuning: never below the margin floor, seeded, the same on a cluster as in process."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from autopilot.paramstore import load_param_file
from autopilot.stability.preview import margins_for_params
from sim import campaign, cli, scenario, tune
from sim.batch import Variation

TOML = """
duration_s = 8.0
[trajectory]
[[trajectory.waypoint]]
depth_m = 0.4
ramp_s = 4.0
hold_s = 4.0
"""
SHORT = scenario.parse(TOML, "short-tune.toml")
VARY = "mass=0.3,damping=0.3,buoyancy=0.3"


@pytest.mark.timeout(300)  # ~15 s of CPU; the bound is for a machine shared with other jobs
@pytest.mark.xdist_group("dask-cluster")
def test_cli_tune_writes_parm_and_report_and_a_cluster_finds_the_same_gains(shared_dask_cluster, tmp_path, capsys):
    path = tmp_path / "short-tune.toml"
    path.write_text(TOML)
    out = tmp_path / "tune"
    args = ["tune", str(path), "--plants", "2", "--budget", "7", "--seed", "5", "--workers", "1", "--out", str(out)]
    assert cli.main(args) == 0
    text = capsys.readouterr().out
    assert "| PID_KP |" in text and "phase margin, worst of 2 plants" in text
    report = json.loads((out / "tune.json").read_text())
    assert len(report["history"]) == 7  # the budget: one generation, the preset among them
    tuned = load_param_file(out / "tuned.parm")
    assert set(tuned) == set(tune.GAINS)
    assert (out / "tune.png").read_bytes().startswith(b"\x89PNG")
    assert "| cost J |" in (out / "tune.md").read_text()

    # Never below the floor: recompute the margins of the returned gains independently.
    floor = SHORT.controller_params("extended")["ARM_MARGIN_PM"]
    p = {**SHORT.controller_params("extended"), **tuned}
    assert margins_for_params(p).discrete.pm_deg >= floor
    scales = Variation.parse(VARY).draw(2, 5)
    plants = tune.effective_plants(SHORT, p, scales, 2)
    assert np.all(campaign.margins_for_plants(p, plants) >= floor)
    for cand in report["history"]:
        if cand["feasible"]:
            assert cand["pm_nominal_deg"] >= floor and cand["pm_worst_deg"] >= floor
    best = report["best"]
    assert all(best["cost"] <= c["cost"] for c in report["history"] if c["feasible"])

    # Seeded: the same campaign on a real two-worker cluster returns the same gains and figures.
    with campaign.Engine.open(shared_dask_cluster.address) as eng:
        res = tune.tune(SHORT, n_plants=2, budget=7, seed=5, variation=Variation.parse(VARY), engine=eng)
    assert res.best.gains == pytest.approx(best["gains"], rel=0, abs=0)
    assert res.best.cost == best["cost"]
    assert [c.cost for c in res.history] == [c["cost"] for c in report["history"]]


def test_candidates_below_the_margin_floor_are_never_returned():
    # A floor no gain set of the search box reaches: the preset comes back, flagged, never a failing set.
    res = tune.tune(SHORT, base={"ARM_MARGIN_PM": 89.0}, n_plants=2, budget=7, seed=2)
    assert not any(c.feasible for c in res.history)
    assert res.best is res.preset
    assert "nothing is returned as tuned" in res.statement
    assert all(c.cost >= tune.INFEASIBLE for c in res.history)
    assert all(not math.isfinite(c.pm_worst) or c.pm_worst < 89.0 for c in res.history)


def test_bad_tune_arguments_are_refused(capsys, tmp_path):
    assert cli.main(["tune", "step", "--budget", "1"]) == 1
    assert "--budget" in capsys.readouterr().err
    assert cli.main(["tune", "step", "--vary", "colour=0.2"]) == 1
    assert "cannot vary" in capsys.readouterr().err
    bad = tmp_path / "bad.parm"
    bad.write_text("PID_KP -3\n")
    assert cli.main(["tune", "step", "--params", str(bad)]) == 1
    assert "bad.parm:1" in capsys.readouterr().err
