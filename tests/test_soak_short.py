"""A short soak in the suite: 300 triggered steps, no NaN, bounded memory (issue 6).

The long version (20,000 steps, RSS growth after warm-up at most 5 % beyond the log's own
size) is ``benchmarks/soak.py``; its figures are in ``docs/RELIABILITY.md``. Here the budget
is small (P = 10, 5 iterations) and the memory margin generous, since the test shares its
process with the rest of the suite.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path
from types import ModuleType

SOAK_PATH = Path(__file__).resolve().parents[1] / "benchmarks" / "soak.py"


def load_soak() -> ModuleType:
    spec = importlib.util.spec_from_file_location("swarmpc_benchmark_soak", SOAK_PATH)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up while being built
    spec.loader.exec_module(module)
    return module


def test_short_soak_has_no_nan_and_bounded_memory(tmp_path: Path) -> None:
    soak = load_soak()
    report = soak.soak(steps=300, population=10, iterations=5, warmup_fraction=0.2,
                       sample_every=20, write_to=tmp_path / "run")  # fmt: skip
    assert report.non_finite == []
    assert report.solves > 0
    assert report.solves < 3 * 300, "the scenario is meant to be event-triggered"
    # Generous margins: 25 % or 10 MiB after warm-up, beyond what the log itself needs.
    growth_mib = report.rss_end_mib - report.rss_warm_mib - report.log_mib_after_warmup
    assert growth_mib <= max(10.0, 0.25 * report.rss_warm_mib), report
    assert (tmp_path / "run" / "summary.json").is_file()
