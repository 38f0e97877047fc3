"""What a new user reads: typo messages, the terminal summary, the reports' context and captions."""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path
from typing import Any

import pytest

from swarmpc.cli import main
from swarmpc.config.load import parse_scenario
from swarmpc.errors import ScenarioError
from swarmpc.io.summary import Network
from swarmpc.io.summary_text import format_summary
from swarmpc.report.context import command_line, context_lines
from swarmpc.report.document import ReportSection, Table, write_report
from swarmpc.report.sections import CAPTIONS

EXAMPLE1 = Path(__file__).resolve().parents[1] / "src/swarmpc/config/scenarios"


def _generated(formation: dict[str, Any]) -> dict[str, Any]:
    return {
        "name": "typo-v1",
        "simulation": {"dt_s": 0.5, "steps": 4},
        "uav": [{"name": n, "position_m": [0.0, 400.0 * k], "heading_deg": 0.0,
                 "speed_mps": 135.0} for k, n in enumerate(("a", "b"))],
        "reference": {"kind": "line", "start_m": [0.0, 0.0], "heading_deg": 0.0,
                      "speed_mps": 135.0},
        "formation": formation,
    }


def test_a_typo_key_is_named_with_the_key_meant() -> None:
    with pytest.raises(ScenarioError) as caught:
        parse_scenario(_generated({"shape": "line", "spacing": 400.0}))
    text = str(caught.value)
    assert "formation.spacing" in text and "did you mean 'spacing_m'?" in text
    assert "required" not in text  # not the missing key: the unknown one
    with pytest.raises(ScenarioError, match=r"communication\.topolgy.*did you mean 'topology'"):
        parse_scenario({**_generated({"shape": "line", "spacing_m": 400.0}),
                        "communication": {"topolgy": "chain"}})  # fmt: skip


def test_set_with_a_typo_suggests_the_key(capsys: pytest.CaptureFixture[str]) -> None:
    code = main(["validate", str(EXAMPLE1 / "example1-circle-cgwo-v1.toml"),
                 "--set", "formation.spacing=400"])  # fmt: skip
    err = capsys.readouterr().err
    assert code == 2 and "Traceback" not in err
    assert "spacing_m" in err and "did you mean 'spacing_m'?" in err


@pytest.fixture(scope="module")
def summary() -> Any:
    from swarmpc.io.write import run_summary
    from swarmpc.sim.loop import simulate

    scenario = parse_scenario({**_generated({"shape": "line", "spacing_m": 400.0}),
                               "communication": {"topology": "chain"}})  # fmt: skip
    return run_summary(simulate(scenario))


def test_bearing_errors_are_in_degrees_like_the_figure(summary: Any) -> None:
    text = format_summary(summary)
    line = next(line for line in text.splitlines() if "bearing error" in line)
    assert re.search(r"bearing error [0-9.e+-]+ deg \([0-9.]+ rad\)", line), line


def test_a_networked_summary_states_transport_and_losses(summary: Any) -> None:
    assert "network:" not in format_summary(summary)  # in-process, nothing lost: no line
    total = dataclasses.replace(summary.network.total, sent=200, lost=60, late_controls=3)
    net = Network("zenoh", summary.network.per_uav, total, events=("uav2 crashed at t = 1 s",))
    text = format_summary(dataclasses.replace(summary, network=net))
    line = next(line for line in text.splitlines() if line.startswith("network:"))
    assert "zenoh transport" in line and "lost 60 (30.0% of sent)" in line
    assert "late controls 3" in line
    assert "uav2 crashed" in text


def test_the_context_block_says_what_made_the_report() -> None:
    lines = context_lines("9.9", [0, 1], 125.0, "swarmpc reproduce --out r", runs=20, jobs=2)
    text = "\n".join(lines)
    for fragment in ("9.9", "UTC", "core", "Python", "seeds**: 0, 1", "`swarmpc reproduce --out r`",
                     "125 s (2.1 min) for 20 runs in 2 worker processes"):  # fmt: skip
        assert fragment in text, fragment
    assert command_line(["/usr/bin/swarmpc", "reproduce", "--out", "my results"]) == (
        "swarmpc reproduce --out 'my results'"
    )


def test_captions_say_what_to_see_and_no_internal_references() -> None:
    for name, caption in CAPTIONS.items():
        assert "See:" in caption, name
        assert not re.search(r"SPEC|issue|shared/", caption), name


def test_wide_tables_scroll_instead_of_leaving_the_page(tmp_path: Path) -> None:
    table = Table("wide", tuple(f"a long metric label number {k} [unit]" for k in range(12)),
                  ((*range(12),),))  # fmt: skip
    _, html = write_report(tmp_path, "t", [ReportSection("s", tables=(table,))])
    text = html.read_text(encoding="utf-8")
    assert '<div class="table-wrap"><table>' in text and ".table-wrap { overflow-x: auto;" in text


def test_the_sweep_report_cautions_labels_and_drops_constant_panels(tmp_path: Path) -> None:
    from swarmpc.report.sweep import load_sweep, plan_tasks
    from swarmpc.report.sweep_report import write_sweep_report

    sweep = tmp_path / "grid.toml"
    sweep.write_text(
        'name = "two-by-two"\nscenario = "example1-circle-cgwo-v1"\nseeds = 2\n'
        '[grid]\n"solver.algorithm" = ["cgwo", "pso"]\n',
        encoding="utf-8",
    )
    spec = load_sweep(sweep)
    tasks = plan_tasks(spec)
    out = tmp_path / "out"
    results = {}
    for k, task in enumerate(tasks):
        results[task.key] = ("ok", "", {
            "centre_convergence_s": 30.0 + k, "centre_error_final_rms_m": 0.5 + 0.1 * k,
            "links_max_abs_distance_error_last_quarter_m": 2.0 + k, "solves_total": 12,
            "evaluations_total": 1000 * (k + 1), "wall_time_s": 1.0 + k,
        })  # fmt: skip
        folder = out / "runs" / task.key
        folder.mkdir(parents=True)
        rows = "".join(f"{t},{0.5 * t},0,0,{100.0 / (1 + t + k)}\n" for t in range(8))
        (folder / "centre.csv").write_text("step,time_s,x_m,y_m,error_m\n" + rows)
    md_path, _ = write_sweep_report(out, spec, tasks, results)
    md = md_path.read_text(encoding="utf-8")
    assert "Caution: 2 runs per case." in md and "at least 5 seeds" in md
    # Readable labels (with the runs.csv name beside them), evaluations per run shown.
    assert "| worst link distance error, last quarter [m] |" in md
    assert "worst link distance error, last quarter [m]: `links_max_abs_distance_error" in md
    assert "cost evaluations per run" in md
    # The same in every run: no panel of one dot, said in the text instead.
    assert not (out / "figures" / "solves_total.png").exists()
    assert "solves, all UAVs: 12 in every run" in md
    assert (out / "figures" / "centre_error_over_time.png").is_file()
    assert (out / "figures" / "evaluations_total.png").is_file()


def test_reproduce_off_a_terminal_writes_a_few_plain_lines_and_a_context_block(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    from swarmpc.report import reproduce

    written: dict[str, str] = {}

    def no_run(spec: Any, *args: object, **kwargs: object) -> tuple[str, float]:
        return spec.label, 0.0

    def report(folder: Path, title: str, sections: object, intro_md: str = "") -> tuple[Path, Path]:
        written["intro"] = intro_md
        md, html = folder / "report.md", folder / "report.html"
        md.write_text("# report")
        html.write_text("<p>report</p>")
        return md, html

    # Only the progress and the context are under test: no simulation, no figures.
    monkeypatch.setattr(reproduce, "_run_one", no_run)
    monkeypatch.setattr("swarmpc.report.sections.build_sections", lambda *args: ([], "table"))
    monkeypatch.setattr(reproduce, "write_report", report)
    reproduce.reproduce(tmp_path / "r", jobs=1, show_progress=True, command="swarmpc reproduce")
    err = capsys.readouterr().err  # captured: not a terminal
    lines = err.splitlines()
    assert "\r" not in err and 1 <= len(lines) <= 5, err
    assert all(line.startswith("paper examples: ") for line in lines), err
    assert "100% (10/10 runs" in lines[-1]
    intro = written["intro"]
    assert "**command**: `swarmpc reproduce`" in intro and "**seeds**: 0" in intro
    assert "**wall time**" in intro and "for 10 runs in 1 worker process," in intro
