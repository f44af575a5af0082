"""The report's charts (sim.chart) as a reader of the PNG sees them: lines where their values are, on
an axis whose tick marks stand at round values labelled as they are; gaps and dashes as drawn;
whatever the values, an image and no exception."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st
from PIL import Image

from sim import chart

RED = np.array(chart.RED)


def _near(img: np.ndarray, color: np.ndarray, tolerance: int = 60) -> np.ndarray:
    return np.abs(img - color).sum(axis=2) < tolerance


def _chart(t: np.ndarray, y: np.ndarray, *, inverted: bool = False, style: str = "solid",
           width_pt: float = 1.2) -> chart.Chart:
    line = chart.Line(t, y, chart.RED, width_pt, style, "depth")  # type: ignore[arg-type]
    return chart.Chart([chart.Panel([line], "depth z (m)", inverted=inverted)], xlabel="time (s)",
                       size_px=(600, 400))


def _rgb(c: chart.Chart) -> np.ndarray:
    img = c.render()
    assert img.size == c.size_px and img.mode == "RGB"
    return np.asarray(img).astype(int)


@pytest.mark.parametrize("inverted", [False, True])
def test_a_line_is_drawn_where_its_values_are(inverted: bool) -> None:
    t = np.linspace(0.0, 100.0, 400)
    y = 0.5 + 0.5 * (t > 50.0)  # a step from 0.5 m to 1.0 m at t = 50 s
    c = _chart(t, y, inverted=inverted)
    img = _rgb(c)
    red = _near(img, RED)
    for when, depth in ((20.0, 0.5), (80.0, 1.0)):
        x, row = c.to_pixels(0, np.array([when]), np.array([depth]))
        rows = np.flatnonzero(red[:, round(x[0])])
        assert rows.size and abs(rows.mean() - row[0]) < 2.0, (when, rows, row)
    deep_row = np.flatnonzero(red[:, round(c.to_pixels(0, np.array([80.0]), np.array([1.0]))[0][0])]).mean()
    shallow_row = np.flatnonzero(red[:, round(c.to_pixels(0, np.array([20.0]), np.array([0.5]))[0][0])]).mean()
    assert (deep_row > shallow_row) == inverted  # depth, positive down: deeper is lower on the page


def test_tick_marks_stand_at_their_values_inside_the_data_range() -> None:
    t = np.linspace(0.0, 100.0, 50)
    y = np.linspace(-3.0, 7.0, 50)
    c = _chart(t, y)
    img = _rgb(c)
    left = c.boxes()[0][0]
    lo, hi = c.ylim(c.panels[0])
    assert lo < -3.0 and hi > 7.0  # the data with a margin
    ticks = chart.nice_ticks(lo, hi, 8)
    assert list(ticks) == [-2.0, 0.0, 2.0, 4.0, 6.0]  # round values inside the axis
    _, rows = c.to_pixels(0, np.zeros_like(ticks), ticks)
    dark = img[:, left - 3].sum(axis=1) < 150  # the column of the tick marks, left of the frame
    marked = set(np.flatnonzero(dark))
    for row in rows:
        assert round(row) in marked
    assert len(marked) <= 2 * len(ticks)  # nothing else is drawn there
    labels = chart.tick_labels(ticks)
    assert labels[0].startswith("\u2212") and "0" in labels  # typographic minus; zero as "0"


def test_a_gap_in_the_values_stays_a_gap() -> None:
    t = np.linspace(0.0, 100.0, 1001)
    y = np.sin(t / 10.0)
    y[400:600] = np.nan  # 20 s without a reading
    c = _chart(t, y)
    red = _near(_rgb(c), RED)
    x_in, _ = c.to_pixels(0, np.array([45.0, 55.0]), np.zeros(2))
    x_out, _ = c.to_pixels(0, np.array([30.0, 70.0]), np.zeros(2))
    assert not red[:, round(x_in[0]):round(x_in[1])].any()
    assert red[:, round(x_out[0])].any() and red[:, round(x_out[1])].any()


def test_a_dashed_line_is_dashes_and_a_solid_one_is_not() -> None:
    t = np.array([0.0, 100.0])
    y = np.array([1.0, 1.0])
    for style, gaps in (("dashed", True), ("solid", False)):
        c = _chart(t, y, style=style)
        red = _near(_rgb(c), RED, tolerance=200)
        _, row = c.to_pixels(0, t, y)
        x0, _ = c.to_pixels(0, np.array([5.0, 95.0]), y)
        along = red[round(row[0]), round(x0[0]):round(x0[1])]
        changes = np.count_nonzero(np.diff(along.astype(int)))
        if gaps:  # 1.2 pt: dashes of 6.8 px every 9.2 px, over about 450 px
            assert 60 < changes < 140
        else:
            assert along.all()


@given(lo=st.floats(-1e12, 1e12), span=st.floats(1e-9, 1e12), intervals=st.integers(3, 12))
@settings(max_examples=300, deadline=None)
def test_ticks_are_round_values_in_range_evenly_spaced_and_labelled_apart(lo: float, span: float,
                                                                         intervals: int) -> None:
    hi = lo + span
    if span < 1e-6 * abs(lo):  # (beyond a float's digits: tested as hostile input below, not for roundness)
        return
    ticks = chart.nice_ticks(lo, hi, intervals)
    assert 2 <= len(ticks) <= intervals + 1
    step = ticks[1] - ticks[0]
    assert np.allclose(np.diff(ticks), step, rtol=1e-6, atol=0)
    tol = step * 1e-6
    assert ticks[0] >= lo - tol and ticks[-1] <= hi + tol
    mantissa = step / 10.0 ** math.floor(math.log10(step))
    assert min(abs(mantissa - m) for m in (1.0, 2.0, 2.5, 5.0, 10.0)) < 1e-6
    labels = chart.tick_labels(ticks)
    assert len(set(labels)) == len(labels)
    values = [float(label.replace("\u2212", "-")) for label in labels]
    assert np.allclose(values, ticks, rtol=1e-6, atol=step * 1e-3)


_hostile = st.one_of(st.floats(allow_nan=True, allow_infinity=True),
                     st.sampled_from([0.0, -0.0, 1e308, -1e308, 5e-324, math.nan, math.inf, -math.inf]))


@given(t=st.lists(_hostile, max_size=40), y=st.lists(_hostile, max_size=40),
       title=st.text(max_size=40), style=st.sampled_from(["solid", "dashed", "dotted"]),
       events=st.lists(_hostile, max_size=3))
@example(t=[], y=[], title="0" * 17 + "<C%" + "\x1f" * 13, style="solid", events=[])  # (a legend wider than its panel)
@settings(max_examples=150, deadline=None)
def test_any_values_give_an_image_and_nothing_drawn_outside_the_panel(t: list[float], y: list[float], title: str,
                                                                     style: str, events: list[float]) -> None:
    n = min(len(t), len(y))
    line = chart.Line(np.array(t[:n]), np.array(y[:n]), chart.RED, 0.8, style, title or None)  # type: ignore[arg-type]
    c = chart.Chart([chart.Panel([line], title, title=title, corner_text=title, events=events)], xlabel=title,
                    size_px=(400, 300))
    img = _rgb(c)
    left, top, right, bottom = c.boxes()[0]
    red = _near(img, RED, tolerance=120)
    red[int(top) - 2:int(bottom) + 3, int(left) - 2:int(right) + 3] = False
    assert not red.any()


def test_without_matplotlibs_fonts_the_chart_is_drawn_with_pillows(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(chart, "_dejavu", lambda: None)
    chart.font.cache_clear()
    try:
        img = _rgb(_chart(np.arange(10.0), np.arange(10.0)))
        assert (img.sum(axis=2) < 200).sum() > 500  # frame, ticks and their labels
    finally:
        chart.font.cache_clear()


def test_the_png_holds_its_size_resolution_and_metadata(tmp_path) -> None:  # type: ignore[no-untyped-def]
    c = _chart(np.arange(10.0), np.arange(10.0))
    path = c.save(tmp_path / "sub" / "f.png", {"Title": "step: extended ℒ₁ (+PID)", "Description": "x"})
    with Image.open(path) as im:
        assert im.size == (600, 400) and im.format == "PNG"
        assert im.text["Title"] == "step: extended ℒ₁ (+PID)"
        assert round(im.info["dpi"][0]) == 110
