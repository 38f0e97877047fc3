"""docs/recipes.md runs as written: every file it shows is written, every ``swarmpc`` command
and Python block is run in order in an empty folder, with ``simulation.steps`` cut short."""

from __future__ import annotations

import contextlib
import io
import os
import re
import shlex
from pathlib import Path

import pytest

from swarmpc.cli import main

DOC = Path(__file__).resolve().parents[1] / "docs" / "recipes.md"
STEPS = 8  # steps of every run (the recipes' files say 800)
_BLOCK = re.compile(r"(?:<!-- file: (?P<file>[\w.-]+) -->\n)?```(?P<lang>\w+)\n(?P<body>.*?)```",
                    re.S)  # fmt: skip


def _blocks() -> list[tuple[str, str | None, str]]:
    text = DOC.read_text(encoding="utf-8")
    return [(m["lang"], m["file"], m["body"]) for m in _BLOCK.finditer(text)]


def _command(line: str) -> list[str]:
    argv = shlex.split(line)[1:]
    if argv[0] == "run":
        argv += ["--set", f"simulation.steps={STEPS}"]
    if argv[0] == "animate":
        argv += ["--fps", "2"]
    return argv


@pytest.mark.slow  # about 20 s of CPU: four short runs (one with IPOPT), figures, an animation
def test_every_recipe_runs_as_written(tmp_path, monkeypatch):
    pytest.importorskip("casadi")  # the comparison runs IPOPT
    pytest.importorskip("pandas")
    pytest.importorskip("pyarrow")
    monkeypatch.chdir(tmp_path)
    blocks = _blocks()
    assert {lang for lang, _, _ in blocks} == {"toml", "sh", "python"}
    commands = 0
    for lang, name, body in blocks:
        if lang == "toml":
            assert name, "a TOML block of the recipes names its file"
            Path(name).write_text(body, encoding="utf-8")
        elif lang == "sh":
            for line in body.splitlines():
                if not line.strip():
                    continue
                assert line.startswith("swarmpc "), line
                with contextlib.redirect_stdout(io.StringIO()):
                    assert main(_command(line)) == 0, line
                commands += 1
        else:
            with contextlib.redirect_stdout(io.StringIO()):
                exec(compile(body, str(DOC), "exec"), {"__name__": "recipe"})
    assert commands == 10
    assert (tmp_path / "runs" / "zones" / "figures" / "ground_tracks.png").stat().st_size > 1000
    for stem in ("centre_error", "closest_pair", "slot_error", "solves", "cost", "solve_time"):
        assert (tmp_path / "runs" / "compare" / f"compare_{stem}.png").stat().st_size > 1000
    table = (tmp_path / "runs" / "compare" / "metrics.csv").read_text().splitlines()
    assert [row.split(",")[1] for row in table] == ["algorithm", "cgwo", "ipopt"]
    assert sorted(os.listdir(tmp_path / "runs" / "cgwo" / "parquet")) == [
        "centre.parquet", "links.parquet", "reference.parquet", "traces.parquet",
        "trajectory.parquet"]  # fmt: skip


def test_the_zones_recipe_is_the_shipped_scenario():
    from swarmpc.config.load import load_scenario

    (body,) = [b for _, name, b in _blocks() if name == "zones.toml"]
    shipped = load_scenario("mission20-waypoints-polygon-v1")
    import tomllib

    assert load_scenario(tomllib.loads(body)) == shipped
    assert any(z.is_polygon for z in shipped.no_fly_zones)
    assert any(z.moving for z in shipped.no_fly_zones)
