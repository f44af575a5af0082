"""Campaigns on Dask: the same seeded result in process and on a real cluster, even when a worker dies."""

from __future__ import annotations

import math
import threading

import numpy as np
import pytest

from autopilot.stability.preview import margins_for_params
from sim import batch, campaign, cli, scenario
from tests.sim.conftest import free_port

SHORT_TOML = """
duration_s = 6.0
[trajectory]
[[trajectory.waypoint]]
depth_m = 0.4
ramp_s = 3.0
hold_s = 3.0
"""
SHORT = scenario.parse(SHORT_TOML, "short.toml")
VARY = batch.Variation.parse("mass=0.3,damping=0.3,buoyancy=0.3")


def chunks(n_runs: int = 12, chunk_size: int = 2) -> list[campaign.Chunk]:
    scales, seeds = VARY.draw(n_runs, 7), list(range(7, 7 + n_runs))
    return campaign.chunks_for(SHORT, "extended", {"PID_KP": 9.0}, scales, seeds, chunk_size=chunk_size)


def assert_same(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> None:
    assert a.keys() == b.keys()
    for k in a:
        np.testing.assert_array_equal(a[k], b[k], err_msg=k)


def test_chunked_campaign_equals_one_vectorized_batch():
    scales, seeds = VARY.draw(6, 3), list(range(3, 9))
    whole = batch.run_vectorized(SHORT, "l1", scales, seeds)
    parts = campaign.Engine.in_process().run(
        campaign.chunks_for(SHORT, "l1", {}, scales, seeds, chunk_size=4))
    assert [p.index for p in parts] == [0, 1]
    assert_same(campaign.merge(parts), whole.summary)


@pytest.mark.timeout(300)  # a few seconds on an idle machine; the bound is for a shared one
def test_campaign_on_a_real_cluster_survives_a_killed_worker_with_the_same_result(dask_cluster):
    work = chunks()
    reference = campaign.merge(campaign.Engine.in_process().run(work))
    killed = threading.Event()
    seen: list[float] = []

    def progress(fraction: float) -> None:
        seen.append(fraction)
        if not killed.is_set():  # the first chunk is back: the others are queued or running
            killed.set()
            dask_cluster.kill_worker(0)

    with campaign.Engine.open(dask_cluster.address) as eng:
        assert "2 worker(s)" in eng.description
        results = eng.run(work, progress)
    assert killed.is_set() and dask_cluster.workers[0].poll() is not None
    assert [r.index for r in results] == list(range(len(work)))
    assert_same(campaign.merge(results), reference)
    assert seen == sorted(seen) and seen[-1] == 1.0 and len(seen) == len(work)


@pytest.mark.timeout(300)
@pytest.mark.xdist_group("dask-cluster")
def test_batch_cli_on_a_scheduler_prints_the_same_table_as_in_process(shared_dask_cluster, tmp_path, capsys):
    path = tmp_path / "short.toml"
    path.write_text(SHORT_TOML)
    common = ["batch", str(path), "--runs", "6", "--seed", "2", "--controller", "l1", "--chunk", "2"]
    assert cli.main([*common, "--workers", "1", "--out", str(tmp_path / "a")]) == 0
    local = capsys.readouterr().out
    assert cli.main([*common, "--scheduler", shared_dask_cluster.address, "--out", str(tmp_path / "b")]) == 0
    remote = capsys.readouterr().out
    assert f"Dask scheduler {shared_dask_cluster.address}" in remote
    table = local.split("\n", 1)[1].rsplit("wrote", 1)[0]
    assert table == remote.split("\n", 1)[1].rsplit("wrote", 1)[0]
    assert (tmp_path / "a" / "batch.csv").read_text() == (tmp_path / "b" / "batch.csv").read_text()


def test_an_unreachable_scheduler_is_a_clear_error():
    address = f"tcp://127.0.0.1:{free_port()}"
    with pytest.raises(OSError, match=f"cannot reach the Dask scheduler at {address}"):
        campaign.Engine.open(address, timeout_s=2.0)


def test_margins_around_the_nominal_plant_are_the_preview_margins():
    p = SHORT.controller_params("extended")
    pm = campaign.margins_for_plants(p, np.array([[p["MDL_MZ"], p["MDL_DZ"]], [p["MDL_MZ"] * 1.3, p["MDL_DZ"]]]))
    assert pm[0] == pytest.approx(margins_for_params(p).discrete.pm_deg, abs=1e-6)
    assert math.isfinite(pm[1]) and pm[1] != pm[0]
