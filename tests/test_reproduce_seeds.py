"""``swarmpc reproduce --seeds K``: claims as fractions of seeds (issue 13, SPEC section 12)."""

from __future__ import annotations

import re
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import pytest

from swarmpc.cli import main
from swarmpc.report.targets import combine_over_seeds, targets_rows

FAST = [
    "--set",
    "simulation.steps=4",
    "--set",
    "solver.iterations=3",
    "--set",
    "solver.population=6",
]


def test_reproduce_example1_over_three_seeds_states_claims_as_fractions(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "rep"
    code = main(["-q", "reproduce", "--out", str(out), "--only", "example1", "--seeds", "3",
                 "--jobs", "2", *FAST])  # fmt: skip
    assert code == 0, capsys.readouterr().err
    runs = sorted(p.name for p in (out / "runs").iterdir())
    assert runs == [f"example1-{a}-s{k}" for a in ("cgwo", "pso") for k in range(3)]
    md = (out / "report.md").read_text(encoding="utf-8")
    claims = [line for line in md.splitlines() if line.startswith("- Example 1:")]
    assert claims and all(re.search(r": (\d) / 3 seeds", c) for c in claims), claims
    comparison = next(c for c in claims if "CGWO converges faster than PSO" in c)
    assert re.search(r"median \S+( s)? vs \S+( s)?, paired Wilcoxon p = [0-9.]+", comparison)
    assert "/ 3 seeds |" in md  # the targets table's verdict column
    assert "inter-quartile band" in md or (out / "figures" / "example1_centre_error.png").is_file()


def _summary(conv: float | None, speed: float) -> Any:
    # Only the fields the Example 1 targets read, as attributes like the typed Summary's.
    uavs = ["uav1", "uav2", "uav3"]
    return SimpleNamespace(
        uavs=uavs,
        tracking=SimpleNamespace(convergence_time_s=conv),
        last_quarter={
            u: SimpleNamespace(mean_speed_mps=speed, mean_yaw_rate_radps=-0.0225) for u in uavs
        },
        links={"uav1-uav2": SimpleNamespace(mean_distance_last_quarter_m=1000.0)},
    )


def test_combine_over_seeds_counts_seeds_and_tests_pairs() -> None:
    cgwo = [30.0, 31.0, None, 29.0]
    pso = [35.0, 33.0, 40.0, 28.0]
    per_seed = [
        targets_rows({"example1-cgwo": _summary(c, 157.5), "example1-pso": _summary(p, 157.5)})
        for c, p in zip(cgwo, pso, strict=True)
    ]
    rows, claims = combine_over_seeds(per_seed)
    line = next(c for c in claims if "CGWO converges faster than PSO" in c)
    # seeds 0 and 1 hold; seed 2 CGWO never converged; seed 3 PSO faster
    assert "2 / 4 seeds" in line
    assert "median 30.5 s vs 34 s" in line
    # differences -5, -2, +inf, +1: ranks 3, 2, 4, 1 -> W+ = 5 of 10, p = 2 * P(W+ <= 5) = 1
    assert "paired Wilcoxon p = 1" in line
    conv_row = next(r for r in rows if r[1].startswith("centre error below 6 m"))
    assert conv_row[5] == "3 / 4 seeds" and conv_row[3] == "median 30.5 s"
