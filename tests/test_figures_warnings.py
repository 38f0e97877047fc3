"""Figures that show what the WARNING lines say, and figures a reader can read.

The closest pair and the slot errors come from the same functions as the summary; the UAVs a
warning names can be found on the ground tracks; titles stay inside the canvas; the final zoom
panel shows the slots and the reference point; log axes reach the data's minimum.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from PIL import Image

from fake_runs import make_fake_run
from swarmpc.io.proximity import closest_pairs, slot_error_series
from swarmpc.io.read import RunData
from swarmpc.viz import figures as plots
from swarmpc.viz.animate import follow_is_better, write_animation
from swarmpc.viz.common import uav_colour, uav_marker
from swarmpc.viz.safety import approaches, named_uavs
from swarmpc.viz.tracks import zoom_steps


@pytest.fixture(scope="module")
def folder(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return make_fake_run(tmp_path_factory.mktemp("w"), steps=30, uavs=14, zones=True)


def _with_close_pair(run: RunData, a: int = 3, b: int = 7, steps: range = range(10, 15)) -> RunData:
    """``run`` with UAV ``b`` moved to 20 m from UAV ``a`` during ``steps``."""
    positions = np.array(run.positions)
    for t in steps:
        positions[t, b] = positions[t, a] + [20.0, 0.0]
    return dataclasses.replace(run, positions=positions)


@pytest.fixture(scope="module")
def close(folder: Path) -> RunData:
    return _with_close_pair(RunData.load(folder))


def _inside_canvas(fig: Figure) -> None:
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    renderer = canvas.get_renderer()
    box = fig.bbox
    texts = [ax.title for ax in fig.axes if ax.get_title()]
    if fig.get_suptitle():
        texts.append(fig._suptitle)  # type: ignore[attr-defined]
    assert texts
    for text in texts:
        extent = text.get_window_extent(renderer)
        assert extent.x0 >= box.x0 - 1 and extent.x1 <= box.x1 + 1, text.get_text()
        assert extent.y0 >= box.y0 - 1 and extent.y1 <= box.y1 + 1, text.get_text()
    for legend in fig.legends:
        extent = legend.get_window_extent(renderer)
        assert extent.x0 >= box.x0 - 1 and extent.x1 <= box.x1 + 1


def test_closest_pairs_names_the_pair_and_the_summary_agrees(close: RunData) -> None:
    closest = closest_pairs(close.track)
    assert closest is not None
    assert closest.distance[12] == pytest.approx(20.0)
    assert (close.uavs[closest.first[12]], close.uavs[closest.second[12]]) == ("uav4", "uav8")
    found = approaches(close)
    assert [(a.pair, round(a.closest_m)) for a in found] == [(("uav4", "uav8"), 20)]
    assert found[0].start_s == pytest.approx(close.time_s[10])
    assert found[0].end_s == pytest.approx(close.time_s[14])


def test_the_separation_figure_draws_both_limits_and_names_the_pair(close: RunData) -> None:
    fig = plots.plot_separation(close)
    ax = fig.axes[0]
    levels = {round(float(line.get_ydata()[0]), 3) for line in ax.get_lines()
              if len(set(np.asarray(line.get_ydata(), dtype=float))) == 1}  # fmt: skip
    assert {100.0, 30.0} <= levels  # min_separation_m and collision_m
    curve = ax.get_lines()[0]
    np.testing.assert_allclose(curve.get_ydata(), closest_pairs(close.track).distance)
    notes = " ".join(t.get_text() for t in ax.texts)
    assert "uav4–uav8" in notes and "20.0 m" in notes
    assert ax.patches or any(c.get_label() == "" for c in ax.collections)  # shaded stretch
    labels = [t.get_text() for legend in fig.legends for t in legend.get_texts()]
    assert any("steps below the minimum" in label for label in labels)
    _inside_canvas(fig)


def test_the_slot_error_figure_is_the_summary_series(folder: Path) -> None:
    run = RunData.load(folder)
    fig = plots.plot_slot_error(run)
    offsets = np.array([run.scenario["formation"]["offsets_m"][u] for u in run.uavs])
    expected = slot_error_series(run.positions, run.reference_heading, offsets)
    drawn = {line.get_label(): line.get_ydata() for line in fig.axes[0].get_lines()}
    worst = [name for name in drawn if name in run.uavs]
    assert len(worst) == 3  # 14 UAVs: the worst three named
    for name in worst:
        np.testing.assert_allclose(drawn[name], expected[:, run.uavs.index(name)])
    assert "median" in drawn
    _inside_canvas(fig)


def test_ground_tracks_final_panel_has_slots_and_reference(folder: Path) -> None:
    run = RunData.load(folder)
    fig = plots.plot_ground_tracks(run)
    final = next(ax for ax in fig.axes if ax.get_title().endswith("(final)"))
    lines = final.get_lines()
    slots = [line for line in lines if line.get_marker() == "o" and line.get_markerfacecolor()
             == "none"]  # fmt: skip
    assert slots and len(slots[0].get_xdata()) == len(run.uavs)
    assert any(line.get_marker() == "x" for line in lines)  # the reference point


def test_uavs_a_warning_names_are_labelled_on_the_tracks(close: RunData) -> None:
    named = named_uavs(close)
    assert {"uav4", "uav8"} <= set(named)
    fig = plots.plot_ground_tracks(close)
    main = fig.axes[0]
    texts = {t.get_text() for t in main.texts}
    assert set(named) <= texts
    assert any("uav4–uav8" in t for t in texts)  # the violation is marked where it happened
    # Their tracks are bold and their colours differ from each other.
    bold = [line for line in main.get_lines() if line.get_linewidth() >= 1.5]
    assert len(bold) >= len(named)
    colours = [uav_colour(close.uavs.index(u)) for u in named]
    assert len(set(colours)) == len(colours)
    # The closest instant is one of the zoomed panels.
    assert any(ax.get_title().endswith("(closest pair)") for ax in fig.axes)
    assert approaches(close)[0].step in zoom_steps(close)


def test_twenty_uavs_get_twenty_colours_and_then_markers() -> None:
    assert len({uav_colour(k) for k in range(20)}) == 20
    assert len({(uav_colour(k), uav_marker(k)) for k in range(100)}) == 100


def test_reference_is_drawn_above_the_tracks(folder: Path) -> None:
    main = plots.plot_ground_tracks(RunData.load(folder)).axes[0]
    reference = next(line for line in main.get_lines() if line.get_label() == "reference")
    tracks = [line for line in main.get_lines() if len(line.get_xdata()) > 20]
    assert all(reference.get_zorder() > t.get_zorder() for t in tracks if t is not reference)


def test_centre_error_log_axis_reaches_the_data_minimum(folder: Path) -> None:
    run = RunData.load(folder)
    error = np.array(run.centre_error)
    error[-5:] = 4e-4
    fig = plots.plot_centre_error(dataclasses.replace(run, centre_error=error))
    ax = fig.axes[0]
    fig.draw_without_rendering()
    assert ax.get_yscale() == "log" and ax.get_ylim()[0] <= 4e-4


@pytest.mark.parametrize("name", ["a-rather-long-scenario-name-v1", "x"])
def test_titles_stay_inside_the_canvas(tmp_path: Path, name: str) -> None:
    long = RunData.load(make_fake_run(tmp_path, steps=12, folder_name="long"))
    long = dataclasses.replace(long, name=name * (1 if name == "x" else 2))
    for make in (plots.plot_centre_error, plots.plot_separation, plots.plot_slot_error,
                 plots.plot_distances, plots.plot_cost):  # fmt: skip
        _inside_canvas(make(long))
    pair = {"example1-cgwo-with-a-long-name": long, "example1-pso-with-a-long-name": long}
    fig = plots.plot_centre_error_comparison(pair)
    _inside_canvas(fig)
    # The legend goes below: the axes use (nearly) the whole width.
    fig.draw_without_rendering()
    assert fig.axes[0].get_position().width > 0.75


def test_any_solve_is_not_hidden_under_a_condition(folder: Path) -> None:
    run = RunData.load(folder)
    counts = plots.plot_triggers(run).axes[1]
    lines = {line.get_label(): line for line in counts.get_lines()}
    solve = lines.pop("any solve")
    assert lines
    assert all(solve.get_linewidth() > 2 * line.get_linewidth() for line in lines.values())


def test_the_animation_is_large_and_follows_a_small_formation(
    folder: Path, tmp_path: Path
) -> None:
    wide = RunData.load(folder)  # 14 UAVs 13 km wide on a 2 km track: the whole track
    assert not follow_is_better(wide)
    small = RunData.load(make_fake_run(tmp_path, steps=200, uavs=3, zones=True,
                                       triggered=False))  # fmt: skip
    assert follow_is_better(small)  # 2 km wide on a 13.5 km track
    path = write_animation(small, tmp_path / "f.gif", max_frames=2)
    with Image.open(path) as image:
        assert image.size[0] >= 800 and image.size[1] >= 600
