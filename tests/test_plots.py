"""Reading run folders, drawing the paper's figures and the formation GIF."""

from __future__ import annotations

import csv
import json
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from matplotlib import _pylab_helpers
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from PIL import Image

from fake_runs import make_fake_run
from swarmpc.errors import SwarmpcError
from swarmpc.io.read import RunData
from swarmpc.viz import figures as plots
from swarmpc.viz.animate import write_animation
from swarmpc.viz.common import save_figure

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, RunData]:
    root = tmp_path_factory.mktemp("runs")
    return {
        "zones": RunData.load(make_fake_run(root, steps=40, zones=True, triggered=True,
                                            folder_name="zones")),
        "circle": RunData.load(make_fake_run(root, steps=40, zones=False, triggered=False,
                                             folder_name="circle")),
        "pso": RunData.load(make_fake_run(root, steps=40, zones=False, triggered=False,
                                          algorithm="pso", seed=3, folder_name="pso")),
        "case_b": RunData.load(make_fake_run(root, steps=40, zones=False, triggered=True,
                                             seed=5, folder_name="case_b")),
    }  # fmt: skip


@pytest.fixture(autouse=True)
def _no_pyplot_figures() -> Iterator[None]:
    """Plotting must never go through pyplot's global figure manager."""
    before = _pylab_helpers.Gcf.get_num_fig_managers()
    yield
    assert _pylab_helpers.Gcf.get_num_fig_managers() == before


# ---- RunData ------------------------------------------------------------------------------


def test_load_shapes_and_values(runs: dict[str, RunData]) -> None:
    run = runs["zones"]
    steps, uavs, links = 40, 3, 2
    assert run.uavs == ("uav1", "uav2", "uav3")
    assert run.time_s.shape == (steps,)
    assert run.positions.shape == (steps, uavs, 2)
    for name in ("heading", "speed", "accel", "yaw_rate", "cost", "solved", "evaluations"):
        assert getattr(run, name).shape == (steps, uavs), name
    assert run.reference.shape == (steps, 2) and run.reference_heading.shape == (steps,)
    assert run.centre.shape == (steps, 2) and run.centre_error.shape == (steps,)
    assert run.links == ("uav1-uav2", "uav2-uav3")
    assert run.link_pairs == (("uav1", "uav2"), ("uav2", "uav3"))
    assert run.distance.shape == run.angle_error.shape == (steps, links)
    assert run.desired_distance.shape == (links,)
    np.testing.assert_allclose(run.desired_distance, 1000.0)
    assert set(run.traces) == set(run.uavs) and run.traces["uav1"].shape == (31,)
    assert len(run.zones) == 2 and run.zones[0].safe_radius == pytest.approx(
        1.5 * run.zones[0].radius
    )
    assert [p.name for p in run.phases] == [f"phase {k}" for k in range(1, 6)]
    assert run.phases[-1].end_s == pytest.approx(20.0)
    assert run.trigger_enabled and run.tracking_threshold_m == 6.0
    assert run.dt_s == pytest.approx(0.5)
    # Cost is NaN exactly where no solve happened; labels only on solves.
    assert np.array_equal(np.isnan(run.cost), ~run.solved)
    assert all(bool(run.triggers[t][a]) == run.solved[t, a]
               for t in range(steps) for a in range(uavs))  # fmt: skip
    assert run.triggers[0][0] == ("E2", "E4")
    np.testing.assert_allclose(run.centre, run.positions.mean(axis=1), atol=1e-3)


def test_arrays_are_read_only(runs: dict[str, RunData]) -> None:
    with pytest.raises(ValueError, match="read-only"):
        runs["circle"].positions[0, 0, 0] = 1.0


def test_untriggered_run_solves_every_step(runs: dict[str, RunData]) -> None:
    run = runs["circle"]
    assert run.solved.all() and not run.zones and not run.phases and not run.trigger_enabled
    assert run.solve_counts() == {"uav1": 40, "uav2": 40, "uav3": 40}


@pytest.mark.parametrize(
    "filename",
    ["scenario.toml", "summary.json", "trajectory.csv", "reference.csv", "centre.csv",
     "links.csv", "traces.csv"],
)  # fmt: skip
def test_missing_file_is_named(tmp_path: Path, filename: str) -> None:
    folder = make_fake_run(tmp_path, steps=6)
    (folder / filename).unlink()
    with pytest.raises(SwarmpcError, match=rf"^{filename}: file is missing"):
        RunData.load(folder)


def _rewrite_csv(path: Path, edit: Callable[[list[list[str]]], Any]) -> None:
    with path.open(newline="") as handle:
        rows = list(csv.reader(handle))
    edit(rows)
    with path.open("w", newline="") as handle:
        csv.writer(handle).writerows(rows)


def test_malformed_number_names_file_line_and_column(tmp_path: Path) -> None:
    folder = make_fake_run(tmp_path, steps=6)
    _rewrite_csv(folder / "trajectory.csv", lambda rows: rows[2].__setitem__(3, "oops"))
    with pytest.raises(SwarmpcError, match=r"trajectory\.csv: line 3: column 'x_m' has 'oops'"):
        RunData.load(folder)


def test_missing_rows_and_columns_are_errors(tmp_path: Path) -> None:
    folder = make_fake_run(tmp_path, steps=6)
    _rewrite_csv(folder / "reference.csv", lambda rows: rows.pop())
    with pytest.raises(SwarmpcError, match=r"reference\.csv: expected 6 rows"):
        RunData.load(folder)
    folder = make_fake_run(tmp_path, steps=6, folder_name="columns")
    _rewrite_csv(folder / "links.csv", lambda rows: [row.pop() for row in rows])
    with pytest.raises(SwarmpcError, match=r"links\.csv: header lacks column\(s\) angle_error"):
        RunData.load(folder)


def test_bad_json_and_toml_and_folder(tmp_path: Path) -> None:
    folder = make_fake_run(tmp_path, steps=6)
    (folder / "summary.json").write_text("{not json")
    with pytest.raises(SwarmpcError, match=r"summary\.json: not valid JSON"):
        RunData.load(folder)
    (folder / "summary.json").write_text(json.dumps({"name": "x"}))
    (folder / "scenario.toml").write_text("name = ")
    with pytest.raises(SwarmpcError, match=r"scenario\.toml: not valid TOML"):
        RunData.load(folder)
    with pytest.raises(SwarmpcError, match="does not exist"):
        RunData.load(tmp_path / "nowhere")


def test_unknown_uav_in_trajectory(tmp_path: Path) -> None:
    folder = make_fake_run(tmp_path, steps=6)
    _rewrite_csv(folder / "trajectory.csv", lambda rows: rows[1].__setitem__(2, "ghost"))
    with pytest.raises(SwarmpcError, match=r"trajectory\.csv: line 2: UAV 'ghost'"):
        RunData.load(folder)


# ---- figures ------------------------------------------------------------------------------

Maker = Callable[..., Figure]
SINGLE_AXES: list[Maker] = [
    plots.plot_separation,
    plots.plot_slot_error,
    plots.plot_centre_error,
    plots.plot_distances,
    plots.plot_angles,
    plots.plot_cost,
    plots.plot_zone_clearance,
]
MULTI_AXES: list[Maker] = [
    plots.plot_ground_tracks,
    plots.plot_states,
    plots.plot_triggers,
    plots.plot_phase_solves,
]
COMPARISONS: list[Maker] = [
    plots.plot_ground_tracks_comparison,
    plots.plot_centre_error_comparison,
    plots.plot_distances_comparison,
    plots.plot_angles_comparison,
    plots.plot_states_comparison,
    plots.plot_cost_comparison,
    plots.plot_convergence,
    plots.plot_triggers_comparison,
]


@pytest.mark.parametrize("make", SINGLE_AXES + MULTI_AXES, ids=lambda f: f.__name__)
@pytest.mark.parametrize("kind", ["zones", "circle"])
def test_single_run_figures(runs: dict[str, RunData], make: Maker, kind: str) -> None:
    fig = make(runs[kind])
    assert isinstance(fig, Figure)
    fig.draw_without_rendering()
    if make is plots.plot_zone_clearance and not runs[kind].zones:
        assert "no no-fly zones" in fig.axes[0].texts[0].get_text()
        return
    data_axes = [ax for ax in fig.axes if ax.has_data()]
    assert data_axes, "figure draws nothing"
    assert fig.get_suptitle() or all(ax.get_title() for ax in data_axes)
    assert any(ax.get_xlabel() for ax in data_axes)
    for ax in data_axes:
        assert ax.get_ylabel() or any(t.get_text() for t in ax.get_yticklabels())
    assert fig.legends or any(ax.get_legend() for ax in data_axes)


@pytest.mark.parametrize("make", SINGLE_AXES, ids=lambda f: f.__name__)
def test_single_axes_figures_draw_into_given_axes(runs: dict[str, RunData], make: Maker) -> None:
    host = Figure()
    ax = host.add_subplot()
    assert make(runs["zones"], ax=ax) is host
    assert ax.get_title() or ax.get_ylabel()


@pytest.mark.parametrize("make", COMPARISONS, ids=lambda f: f.__name__)
def test_comparison_figures(runs: dict[str, RunData], make: Maker) -> None:
    fig = make({"CGWO": runs["circle"], "PSO": runs["pso"], "Case B": runs["case_b"]})
    assert isinstance(fig, Figure)
    fig.draw_without_rendering()
    assert "CGWO" in fig.get_suptitle() or any("CGWO" in ax.get_title() for ax in fig.axes)


def test_phase_condition_counts_match_summary(runs: dict[str, RunData]) -> None:
    from swarmpc.viz.triggers import phase_condition_counts

    run = runs["zones"]
    phases, labels, steps, solves, conditions = phase_condition_counts(run)
    per_phase = run.summary["solves"]["uav1"]["per_phase"]
    for q, phase in enumerate(phases):
        assert steps[q] == per_phase[phase.name]["steps"]
        assert solves[0, q] == per_phase[phase.name]["total"]
        for c, label in enumerate(labels):
            assert conditions[0, q, c] == per_phase[phase.name]["per_condition"].get(label, 0)


def test_save_run_figures_writes_expected_set(runs: dict[str, RunData], tmp_path: Path) -> None:
    zones = plots.save_run_figures(runs["zones"], tmp_path / "zones", dpi=40)
    names = {p.stem for p in zones}
    assert names == {"ground_tracks", "centre_error", "distances", "angles", "states", "cost",
                     "separation", "slot_error", "convergence", "zone_clearance", "triggers",
                     "phase_solves"}  # fmt: skip
    circle = plots.save_run_figures(runs["circle"], tmp_path / "circle", dpi=40)
    assert {p.stem for p in circle} == names - {"zone_clearance", "triggers", "phase_solves"}
    for path in zones + circle:
        assert path.parent.name == "figures" and path.suffix == ".png"
        assert path.read_bytes()[:8] == PNG_MAGIC
    leftovers = [p.name for p in (tmp_path / "zones" / "figures").iterdir() if p.name[0] == "."]
    assert leftovers == []
    assert plots.run_figure_names(runs["zones"]) == [p.stem for p in zones]


def test_save_figure_replaces_atomically(tmp_path: Path) -> None:
    fig = Figure(figsize=(2, 2))
    fig.add_subplot().plot([0, 1])
    target = tmp_path / "figures" / "x.png"
    save_figure(fig, target)
    save_figure(fig, target)
    assert [p.name for p in target.parent.iterdir()] == ["x.png"]


def test_animation_is_a_gif(runs: dict[str, RunData], tmp_path: Path) -> None:
    path = write_animation(runs["zones"], tmp_path / "anim" / "formation.gif", fps=10,
                           max_frames=6, trail_s=5.0, dpi=40)  # fmt: skip
    with Image.open(path) as image:
        assert image.format == "GIF"
        assert getattr(image, "n_frames", 1) == 6
    assert [p.name for p in path.parent.iterdir()] == ["formation.gif"]


# ---- readability: legends, many UAVs, grids -----------------------------------------------


@pytest.fixture(scope="module")
def many(tmp_path_factory: pytest.TempPathFactory) -> RunData:
    root = tmp_path_factory.mktemp("many")
    return RunData.load(make_fake_run(root, steps=30, uavs=14, zones=True, triggered=True))


def _overlaps(a: Any, b: Any) -> bool:
    return bool(a.x0 < b.x1 - 1 and b.x0 < a.x1 - 1 and a.y0 < b.y1 - 1 and b.y0 < a.y1 - 1)


@pytest.mark.parametrize("make", SINGLE_AXES + MULTI_AXES, ids=lambda f: f.__name__)
@pytest.mark.parametrize("kind", ["zones", "many"])
def test_legends_cover_no_axes_and_no_title(
    runs: dict[str, RunData], many: RunData, make: Maker, kind: str
) -> None:
    run = many if kind == "many" else runs[kind]
    fig = make(run)
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    renderer = canvas.get_renderer()
    assert not any(ax.get_legend() for ax in fig.axes), "a legend inside the axes"
    texts = [ax.title for ax in fig.axes if ax.get_title()]
    if fig.get_suptitle():
        texts.append(fig._suptitle)  # type: ignore[attr-defined]
    for legend in fig.legends:
        box = legend.get_window_extent(renderer)
        for ax in fig.axes:
            if ax.has_data():
                assert not _overlaps(box, ax.get_window_extent(renderer)), make.__name__
        for text in texts:
            assert not _overlaps(box, text.get_window_extent(renderer)), text.get_text()
        # Never taller than the figure (a legend of 100 UAVs would be).
        assert box.height <= fig.bbox.height


@pytest.mark.parametrize("make", SINGLE_AXES + MULTI_AXES, ids=lambda f: f.__name__)
def test_many_uavs_are_summarised(many: RunData, make: Maker) -> None:
    fig = make(many)
    labels = [text.get_text() for legend in fig.legends for text in legend.get_texts()]
    assert len([label for label in labels if label in many.uavs]) <= 3  # the worst few only
    assert len(labels) <= 16
    if make in (plots.plot_states, plots.plot_cost, plots.plot_zone_clearance):
        assert "median" in labels and any(label.startswith("min–max of 14") for label in labels)
        drawn = {line.get_label() for ax in fig.axes for line in ax.get_lines()}
        assert 0 < len(drawn & set(many.uavs)) <= 3
    if make in (plots.plot_triggers, plots.plot_phase_solves):
        assert len([ax for ax in fig.axes if ax.has_data()]) <= 2


def test_convergence_wraps_into_a_grid(tmp_path: Path) -> None:
    run = RunData.load(make_fake_run(tmp_path, steps=8, uavs=8, zones=False, triggered=False))
    fig = plots.plot_convergence({"CGWO": run})
    width, height = fig.get_size_inches()
    assert width < 14 and height > 5  # 4 columns, 2 rows, not one 8-panel strip
    rows = {round(ax.get_position().y0, 3) for ax in fig.axes if ax.has_data()}
    assert len(rows) == 2


def test_convergence_of_many_uavs_is_one_panel(many: RunData) -> None:
    fig = plots.plot_convergence({"CGWO": many})
    assert len([ax for ax in fig.axes if ax.has_data()]) == 1


def test_angle_band_only_with_triggering(runs: dict[str, RunData]) -> None:
    def bands(run: RunData) -> int:
        return sum(1 for patch in plots.plot_angles(run).axes[0].patches)

    assert runs["zones"].trigger_enabled and bands(runs["zones"]) >= 1
    assert not runs["circle"].trigger_enabled and bands(runs["circle"]) == 0


def test_ground_tracks_of_a_long_line_are_not_a_thin_strip(many: RunData) -> None:
    fig = plots.plot_ground_tracks(many)
    fig.draw_without_rendering()
    main, *zooms = [ax for ax in fig.axes if ax.has_data()]
    box = main.get_window_extent()
    assert box.height >= 0.3 * box.width  # the panel fills its place (data limits grow instead)
    assert len(zooms) == 5 and zooms[-1].get_title().endswith("(final)")
    low, high = zooms[0].get_xlim()
    assert high - low < 0.2 * 1e3 * np.ptp(many.track[..., 0])  # zoomed on the formation


def test_tracks_end_at_the_final_state(runs: dict[str, RunData]) -> None:
    run = runs["zones"]
    assert run.track.shape == (run.steps + 1, len(run.uavs), 2)
    np.testing.assert_array_equal(run.track[-1], run.final_positions)
    assert not np.array_equal(run.final_positions, run.positions[-1])


def test_a_folder_without_the_final_row_still_loads(tmp_path: Path) -> None:
    folder = make_fake_run(tmp_path, steps=6)
    _rewrite_csv(folder / "trajectory.csv", lambda rows: rows.__delitem__(slice(-3, None)))
    run = RunData.load(folder)
    assert run.steps == 6
    np.testing.assert_array_equal(run.final_positions, run.positions[-1])


def test_a_partial_final_state_is_an_error(tmp_path: Path) -> None:
    folder = make_fake_run(tmp_path, steps=6)
    _rewrite_csv(folder / "trajectory.csv", lambda rows: rows.__delitem__(-1))
    with pytest.raises(SwarmpcError, match="one final-state row per UAV at step 6"):
        RunData.load(folder)
