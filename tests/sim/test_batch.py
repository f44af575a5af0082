"""Batch runs: vectorized, scalar and fanned-out batches agree; reports."""

import numpy as np
import pytest

from sim import batch, scenario

SHORT = scenario.parse("""
duration_s = 30.0
[trajectory]
[[trajectory.waypoint]]
depth_m = 0.6
ramp_s = 15.0
hold_s = 15.0
[[impact]]
t_s = 22.0
displacement_m = 0.08
""", "short.toml")
VARY = batch.Variation.parse("mass=0.3,damping=0.3,buoyancy=0.3")


def test_vectorized_batch_reproduces_one_run_at_a_time():
    scales, seeds = VARY.draw(4, 5), [5, 6, 7, 8]
    vec = batch.run_vectorized(SHORT, "extended", scales, seeds, decimate=1)
    one = batch.run_scalar(SHORT, "extended", scales, seeds)
    for key, values in one.summary.items():
        np.testing.assert_allclose(vec.summary[key], values, rtol=0, atol=1e-12, err_msg=key)


def test_fanned_out_batch_equals_the_in_process_batch():
    scales, seeds = VARY.draw(6, 2), list(range(2, 8))
    local = batch.run_batch(SHORT, "l1", scales, seeds, workers=1)
    fanned = batch.run_batch(SHORT, "l1", scales, seeds, workers=2)
    for key, values in local.summary.items():
        np.testing.assert_array_equal(fanned.summary[key], values, err_msg=key)


def test_plant_draws_depend_on_the_seed_only_and_stay_in_range():
    a, b = VARY.draw(500, 1), VARY.draw(500, 1)
    assert all(np.array_equal(a[k], b[k]) for k in a)
    assert all(v.min() >= 0.7 and v.max() <= 1.3 for v in a.values())
    assert not np.array_equal(a["mass"], VARY.draw(500, 2)["mass"])


@pytest.mark.parametrize("text, problem", [
    ("mass=0.3,volume=0.1", "cannot vary 'volume'"),
    ("mass", "not NAME=FRACTION"),
    ("mass=lots", "not a number"),
    ("damping=1.5", "must be in [0, 1)"),
])
def test_bad_variations_are_refused(text, problem):
    with pytest.raises(ValueError) as err:
        batch.Variation.parse(text)
    assert problem in str(err.value)


def test_table_and_csv_cover_every_run_and_controller(tmp_path):
    scales, seeds = VARY.draw(3, 1), [1, 2, 3]
    results = [batch.run_vectorized(SHORT, c, scales, seeds) for c in ("pid", "extended")]
    table = batch.percentile_table(results)
    assert "p50" in table and table.count("extended") == len(batch.TABLE_ROWS)  # SHORT has an impact
    rows = batch.write_csv(results, tmp_path / "b.csv").read_text().splitlines()
    assert len(rows) == 1 + 2 * 3
    assert rows[0].startswith("controller,run,seed,buoyancy_scale,damping_scale,mass_scale,settling_time_s")
